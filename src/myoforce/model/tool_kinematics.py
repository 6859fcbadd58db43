"""Coordinates and speeds prepared as OpenSim's tools prepare them (AnalyzeTool, StaticOptimization).

OpenSim's InverseDynamicsTool and AnalyzeTool read a coordinates file with ``Storage``, convert
degrees with the model (only Rotational coordinates), optionally ``pad`` + ``lowpassIIR`` it, and
evaluate a quintic ``GCVSplineSet`` and its derivative at the solve times.
:func:`opensim_tool_kinematics` does the same (in NumPy/SciPy by default, equal to OpenSim to
~1e-12), so that a muscle problem built from files equals the one OpenSim's tools solve.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["opensim_tool_kinematics", "spline_kinematics"]


def opensim_tool_kinematics(osim_model, path, times, *, lowpass=None, engine="numpy"):
    """Coordinates and speeds at ``times`` prepared as OpenSim's tools prepare them.

    OpenSim's own ``Storage`` reads the file and converts degrees to radians with the model,
    then, with ``lowpass``, ``Storage.pad(n/2)`` + ``Storage.lowpassIIR(lowpass)`` (a resampling
    at the smallest time step with quintic GCV splines when the steps are not uniform, then the
    3rd-order Butterworth IIR run forward and backward), and a quintic ``GCVSplineSet`` evaluated
    with its first derivative at ``times``.

    Parameters
    ----------
    osim_model : opensim.Model
        Initialized model (coordinate names, motion types, degree conversion).
    path : str or os.PathLike
        Coordinates file (.mot/.sto).
    times : numpy.ndarray, shape (n_frames,), s
        Where to evaluate.
    lowpass : float, optional
        Cutoff of ``lowpassIIR``, Hz.
    engine : {"numpy", "opensim"}, default "numpy"
        ``"opensim"`` runs ``lowpassIIR`` and ``GCVSplineSet`` in OpenSim; ``"numpy"`` runs the
        same algorithms in NumPy/SciPy (``Signal::LowpassIIR`` transcribed; a GCV spline with zero
        error variance, OpenSim's default, is the natural interpolating spline of degree 5,
        i.e. 3rd and 4th derivatives zero at both ends), about 0.1 s faster on a gait trial and
        equal to the OpenSim engine to ~1e-12 (tests/solvers/test_solver_speed.py). Times outside
        the (padded) data are evaluated by OpenSim in both engines (its extrapolation differs).

    Returns
    -------
    Kinematics
        Accelerations are finite differences (``numpy.gradient``) of the speeds; no solver here
        uses them (the joint moments come from a file).
    """
    import numpy as np

    from ..backends import import_opensim
    from ..data import Kinematics, TimeSeries
    from ..errors import ChannelError, InputFileError

    from ..io.sto import read_sto
    from .osim import opensim_message

    if engine not in ("numpy", "opensim"):
        raise ValueError(f"engine must be 'numpy' or 'opensim', got {engine!r}")
    osim = import_opensim()
    read_sto(path, rotational=())  # a regular file on a sane time grid, no NaN, before OpenSim reads it
    try:
        st = osim.Storage(str(path))
    except Exception as exc:  # OpenSim raises RuntimeError with its own message
        raise InputFileError(path, f"OpenSim cannot read the coordinates file ({opensim_message(exc)})") from None
    if st.isInDegrees():
        osim_model.getSimbodyEngine().convertDegreesToRadians(st)
    if lowpass is not None:
        if not lowpass > 0:
            raise ValueError(f"--lowpass must be > 0 Hz, got {lowpass}")
        st.pad(st.getSize() // 2)
    labels = [st.getColumnLabels().get(i) for i in range(1, st.getColumnLabels().getSize())]
    times = np.asarray(times, dtype=float)
    evaluate = None
    if engine == "numpy" and st.getSize() >= 12:
        evaluate = _numpy_tool_splines(osim.Storage(st), labels, times, lowpass)
    if evaluate is None:
        if lowpass is not None:
            st.lowpassIIR(float(lowpass))
        splines = osim.GCVSplineSet(5, st)
        d1 = osim.StdVectorInt([0])

        def evaluate(label):
            f = splines.get(label)
            v = np.array([[f.calcValue(x), f.calcDerivative(d1, x)] for x in (osim.Vector(1, t) for t in times)])
            return v[:, 0], v[:, 1]
    return _model_kinematics(osim_model, labels, evaluate, times, path)


def spline_kinematics(coordinates, times=None):
    """Coordinates and speeds at ``times`` from sampled coordinates, as :func:`opensim_tool_kinematics`
    prepares an unfiltered file: OpenSim's quintic GCV spline with zero error variance (the natural
    interpolating quintic) and its first derivative.

    A muscle problem built from coordinates in memory (``myoforce run``) thus sees the same speeds
    as one built from the same coordinates written to a file and read back (``myoforce solve``).

    Parameters
    ----------
    coordinates : TimeSeries
        Shape (n_frames, n_coordinates), rad or m, at least 6 frames.
    times : ndarray of shape (n_times,), s, optional
        Where to evaluate (inside the data); default the samples themselves.

    Returns
    -------
    Kinematics
        Accelerations are finite differences (``numpy.gradient``) of the speeds.
    """
    import numpy as np

    from ..data import Kinematics, ProvenanceStep, TimeSeries

    t = np.asarray(coordinates.time, dtype=float)
    times = t if times is None else np.asarray(times, dtype=float)
    if t.size < 6:
        raise ValueError(f"{coordinates.name or 'coordinates'}: a quintic spline needs at least 6 frames, got {t.size}")
    if times.size and (times.min() < t[0] - 1e-12 or times.max() > t[-1] + 1e-12):
        raise ValueError(f"times {times.min():.6g}-{times.max():.6g} s outside the coordinates "
                         f"{t[0]:.6g}-{t[-1]:.6g} s")
    spline = _natural_quintic(t, np.asarray(coordinates.values, dtype=float))
    q, u = spline(times), spline(times, 1)
    ud = np.gradient(u, times, axis=0) if len(times) > 1 else np.zeros_like(u)
    units = list(coordinates.units)
    ts = lambda v, suffix: TimeSeries(times, v, list(coordinates.labels), [x + suffix for x in units],
                                      name="coordinates" + suffix)
    step = ProvenanceStep("spline_kinematics", {
        "speeds": "first derivative of the natural interpolating quintic spline (OpenSim GCVSpline, "
                  "error variance 0)", "source": coordinates.name or "coordinates"})
    return Kinematics(ts(q, ""), ts(u, "/s"), ts(ud, "/s^2"), provenance=(step,))


def _model_kinematics(osim_model, labels, evaluate, times, path):
    import numpy as np

    from ..data import Kinematics, TimeSeries
    from ..errors import ChannelError

    cs = osim_model.getCoordinateSet()
    names, units, q, u, ud = [], [], [], [], []
    for i in range(cs.getSize()):
        c = cs.get(i)
        nm = c.getName()
        label = nm if nm in labels else next((x for x in labels if x.endswith(f"/{nm}/value")), None)
        if label is None:
            if c.get_locked():
                continue
            raise ChannelError(f"{path}: no column for model coordinate {nm!r}")
        value, speed = evaluate(label)
        rot = c.getMotionType() == 1
        names.append(nm)
        units.append("rad" if rot else "m")
        q.append(value); u.append(speed)
        ud.append(np.gradient(speed, times) if len(times) > 1 else np.zeros(len(times)))
    ts = lambda v, suffix: TimeSeries(times, np.column_stack(v), names,
                                       [x + suffix for x in units], name="coordinates" + suffix)
    return Kinematics(ts(q, ""), ts(u, "/s"), ts(ud, "/s^2"))


# Quintic Hermite basis on s in [0, 1] (coefficients of s^0 ... s^5): the value, h x derivative and
# h^2 x second derivative at s = 0, then the same at s = 1.
_HERMITE5 = np.array([
    [1, 0, 0, -10, 15, -6], [0, 1, 0, -6, 8, -3], [0, 0, 0.5, -1.5, 1.5, -0.5],
    [0, 0, 0, 10, -15, 6], [0, 0, 0, -4, 7, -3], [0, 0, 0, 0.5, -1, 0.5]])


def _basis_derivative(k: int, s: float) -> np.ndarray:
    """k-th derivative (in s) of the six quintic Hermite basis polynomials at ``s``."""
    p = np.arange(6)
    fall = np.array([math.prod(range(q - k + 1, q + 1)) if q >= k else 0 for q in p], dtype=float)
    powers = np.where(p >= k, float(s) ** np.clip(p - k, 0, None), 0.0)
    return _HERMITE5 @ (fall * powers)


def _natural_quintic(x, y):
    """OpenSim's ``GCVSpline(5, ..., errorVariance=0)``: the natural interpolating quintic spline
    (3rd and 4th derivatives zero at both ends), in NumPy.

    The spline is C4: per knot the unknowns are its first and second derivatives; matching the 3rd and
    4th derivatives at every interior knot and the natural conditions at the ends give a block
    tridiagonal system (2 x 2 blocks), solved by block elimination for every column at once.
    Equal to SciPy's ``make_interp_spline(k=5)`` with these end conditions to ~1e-14 (tested); written
    here so that the solve path does not import ``scipy.interpolate`` (0.3-0.7 s of start-up).

    Returns
    -------
    callable ``(times, nu=0)`` -> values (``nu=0``) or first derivatives (``nu=1``) at ``times``.
    """
    t = np.asarray(x, dtype=float)
    yv = np.asarray(y, dtype=float)
    y2 = yv.reshape(t.size, -1)
    n, m = y2.shape
    if n < 6:
        raise ValueError(f"a quintic spline needs at least 6 samples, got {n}")
    h = np.diff(t)
    ends = {(k, s): _basis_derivative(k, s) for k in (3, 4) for s in (0.0, 1.0)}
    A, B, C = np.zeros((n, 2, 2)), np.zeros((n, 2, 2)), np.zeros((n, 2, 2))
    R = np.zeros((n, 2, m))

    def part(i, k, s):
        """Derivative k of interval i at its end s: (on knot i, on knot i+1, constant)."""
        D, sc = ends[(k, s)], 1.0 / h[i] ** k
        return (np.array([D[1] * h[i], D[2] * h[i] ** 2]) * sc, np.array([D[4] * h[i], D[5] * h[i] ** 2]) * sc,
                (D[0] * y2[i] + D[3] * y2[i + 1]) * sc)

    for row, k in enumerate((3, 4)):
        left, right, const = part(0, k, 0.0)            # natural start: derivative k of interval 0 is 0
        B[0, row], C[0, row], R[0, row] = left, right, -const
        left, right, const = part(n - 2, k, 1.0)        # natural end
        A[n - 1, row], B[n - 1, row], R[n - 1, row] = left, right, -const
        for i in range(1, n - 1):                       # interior knots: left interval at s=1 = right at s=0
            l1, r1, c1 = part(i - 1, k, 1.0)
            l2, r2, c2 = part(i, k, 0.0)
            A[i, row], B[i, row], C[i, row], R[i, row] = l1, r1 - l2, -r2, c2 - c1
    Cp, Rp = np.zeros_like(C), np.zeros_like(R)
    inv = np.linalg.inv(B[0])
    Cp[0], Rp[0] = inv @ C[0], inv @ R[0]
    for i in range(1, n):
        inv = np.linalg.inv(B[i] - A[i] @ Cp[i - 1])
        Cp[i], Rp[i] = inv @ C[i], inv @ (R[i] - A[i] @ Rp[i - 1])
    X = np.zeros((n, 2, m))
    X[-1] = Rp[-1]
    for i in range(n - 2, -1, -1):
        X[i] = Rp[i] - Cp[i] @ X[i + 1]
    d, e = X[:, 0], X[:, 1]

    def evaluate(times, nu: int = 0):
        tq = np.asarray(times, dtype=float)
        i = np.clip(np.searchsorted(t, tq, side="right") - 1, 0, n - 2)
        hi = h[i][:, None]
        s = (tq - t[i]) / h[i]
        if nu == 0:
            P, scale = np.stack([s ** p for p in range(6)], axis=1), 1.0
        elif nu == 1:
            P = np.stack([p * s ** (p - 1) if p else np.zeros_like(s) for p in range(6)], axis=1)
            scale = 1.0 / hi
        else:
            raise ValueError(f"nu must be 0 or 1, got {nu}")
        Bq = P @ _HERMITE5.T
        out = (Bq[:, [0]] * y2[i] + Bq[:, [1]] * hi * d[i] + Bq[:, [2]] * hi ** 2 * e[i]
               + Bq[:, [3]] * y2[i + 1] + Bq[:, [4]] * hi * d[i + 1] + Bq[:, [5]] * hi ** 2 * e[i + 1]) * scale
        return out.reshape((tq.size,) + yv.shape[1:])

    return evaluate


def _numpy_tool_splines(st, labels, times, cutoff):
    """NumPy/SciPy twin of ``Storage.lowpassIIR`` + ``GCVSplineSet(5)``; returns label -> (q, qdot)."""
    import numpy as np

    from ..backends import import_opensim
    from ..signal.filters import lowpass

    osim = import_opensim()
    arr = osim.ArrayDouble()
    st.getTimeColumn(arr)
    t = np.array(arr.getAsVector().to_numpy(), dtype=float)
    cols = list(labels)
    y = np.empty((t.size, len(cols)))
    for j in range(len(cols)):  # data column j is label j (time excluded); by index: every row
        arr = osim.ArrayDouble()
        st.getDataColumn(j, arr)
        y[:, j] = arr.getAsVector().to_numpy()
    if cutoff is not None:
        dtmin = float(st.getMinTimeStep())
        avg = (t[-1] - t[0]) / (len(t) - 1)
        if avg - dtmin > np.finfo(float).eps:  # Storage::resample(dtmin, 5): x += dx from min to max
            grid = []
            x = t[0]
            while x <= t[-1]:
                grid.append(x)
                x += dtmin
            grid = np.array(grid)
            y = _natural_quintic(t, y)(grid)
            t = grid
        y = lowpass(y, float(cutoff), 1.0 / dtmin, method="opensim_iir")
    if times.size and (times.min() < t[0] or times.max() > t[-1]):
        return None  # extrapolation: GCVSPL's differs from a B-spline's; let OpenSim evaluate
    spline = _natural_quintic(t, y)
    values, speeds = spline(times), spline(times, 1)
    index = {c: j for j, c in enumerate(cols)}
    return lambda label: (values[:, index[label]], speeds[:, index[label]])
