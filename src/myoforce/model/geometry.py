"""Musculotendon lengths, lengthening velocities and moment arms over a motion.

:func:`musculotendon_geometry` evaluates an OpenSim model's muscle paths at every frame of a
:class:`~myoforce.data.Kinematics`:

* lengths from the path (``realizePosition`` + ``GeometryPath.getLength``), so via points,
  conditional and moving path points and wrapping surfaces are OpenSim's own;
* moment arms ``r_k = -dl/dq_k`` of wrap-free paths from OpenSim's unit-tension equivalent forces
  (``GeometryPath.addInEquivalentForces`` mapped to generalized forces by the system Jacobian
  transpose, plus the coupled part for CoordinateCouplerConstraint drivers): the exact derivative,
  one product per group of muscles that share no coordinate and no velocity realization. Paths for
  which OpenSim's forces are not exact (a moving path point sharing its body with another point,
  ...; none in gait2392 or the Rajagopal-based models) use the path's lengthening speed with a unit
  generalized speed of coordinate ``k`` instead. Paths with wrapping surfaces use central
  differences of the path length (see docs/geometry.md for why);
* velocities ``v = -sum_k r_k qdot_k`` from the same moment arms and the kinematics' speeds.

Results are cached in memory (and optionally on disk) by the model's content and the kinematics'
arrays.
"""

from __future__ import annotations

import hashlib
import os
import warnings
from collections import OrderedDict
from itertools import repeat
from pathlib import Path
from typing import Literal, Sequence

import numpy as np

from ..backends import import_opensim
from ..data import Kinematics, MusculotendonGeometry, TimeSeries
from ..data.limits import check_kinematics
from ..errors import ChannelError, DataQualityWarning, InputDataError, InputFileError
from ._geometry_topology import ModelTopology, analyze_model
from .muscle_parameters import _model_digest, _opensim_model_of, load_model_copy, model_muscles

__all__ = ["musculotendon_geometry", "musculotendon_lengths", "clear_geometry_cache",
           "coordinate_label_to_name", "moment_arm_units"]

#: Step of the central differences of path length used for muscles that wrap, rad or m. The
#: truncation error is ~h^2/6 * l''' (< 1e-9 m for l''' < 0.1 m/rad^3) and the rounding error
#: ~1e-16 m / h (< 1e-10 m), both far below the 1e-4 m tolerance of the moment arms.
WRAP_DIFFERENCE_STEP = 1e-5

_MEMORY_CACHE: "OrderedDict[str, MusculotendonGeometry]" = OrderedDict()
_MEMORY_CACHE_SIZE = 8
_FORMAT_VERSION = "1"


def clear_geometry_cache() -> None:
    """Empty the in-memory cache of :func:`musculotendon_geometry`."""
    _MEMORY_CACHE.clear()


def coordinate_label_to_name(label: str) -> str:
    """Coordinate name of a kinematics column: ``knee_angle_r`` or ``/jointset/knee_r/knee_angle_r/value``."""
    if label.startswith("/"):
        parts = [p for p in label.split("/") if p]
        if len(parts) >= 2 and parts[-1] in ("value", "speed"):
            return parts[-2]
        return parts[-1]
    return label


def moment_arm_units(geometry_or_model_rotational: Sequence[bool]) -> tuple[str, ...]:
    """Unit of each moment-arm column: ``"m"`` (per rad) for rotational, ``"1"`` for translational."""
    return tuple("m" if r else "1" for r in geometry_or_model_rotational)


def musculotendon_geometry(
    model,
    kinematics: Kinematics,
    *,
    muscles: Sequence[str] | None = None,
    coordinates: Sequence[str] | None = None,
    missing_coordinates: Literal["error", "default"] = "error",
    flag_window: float = np.deg2rad(1.0),
    cache: bool = True,
    cache_dir: str | os.PathLike | None = None,
) -> MusculotendonGeometry:
    """Musculotendon lengths, velocities and moment arms of a model over a motion.

    Parameters
    ----------
    model : str, os.PathLike, opensim.Model or OsimModel
        The musculoskeletal model (not modified; a copy is evaluated).
    kinematics : Kinematics
        Coordinates (rad or m) and speeds (rad/s or m/s) named after the model's coordinates
        (``knee_angle_r``; OpenSim paths ``/jointset/knee_r/knee_angle_r/value`` are accepted).
        Values of coordinates that a CoordinateCouplerConstraint makes dependent are recomputed
        from their constraint (a DataQualityWarning says so when the given ones differ by more
        than 1e-6).
    muscles : sequence of str, optional
        Muscles to evaluate, in this order. Default: every muscle, in model order.
    coordinates : sequence of str, optional
        Moment-arm columns, in this order. Default: the unlocked, independent coordinates that at
        least one of ``muscles`` spans, in model order.
    missing_coordinates : {"error", "default"}, default "error"
        What to do with unlocked model coordinates absent from ``kinematics``: raise, or hold them
        at their default value (with a DataQualityWarning). Locked coordinates always take their
        default value and coupled ones their constraint's value.
    flag_window : float, default 1 degree (0.01745 rad)
        Frames where a spanned coordinate within ``flag_window`` (rad; the same number in m for
        translational coordinates) of its value would switch a conditional path point or a
        wrapping surface on or off are marked in ``flagged``.
    cache : bool, default True
        Reuse a result for the same model content, kinematics arrays and options in this process.
    cache_dir : path, optional
        Also store results there as ``geometry-<key>.npz`` and reuse them across processes.

    Returns
    -------
    MusculotendonGeometry
        ``lengths`` (m) and ``velocities`` (m/s, positive when lengthening) with one channel per
        muscle, ``moment_arms`` of shape (n_frames, n_muscles, n_coordinates) in m for rotational
        (per rad) and dimensionless for translational coordinates, exactly 0 where a muscle does
        not span a coordinate, and ``flagged`` of shape (n_frames, n_muscles).

    Raises
    ------
    TypeError
        ``kinematics`` is not a Kinematics.
    ChannelError
        ``kinematics`` has coordinates the model lacks, model coordinates are missing from it, or
        ``muscles``/``coordinates`` name things the model does not have.
    ValueError
        Units that are not rad / m, NaN coordinates, bad options.

    Notes
    -----
    The moment arm is ``r = -dl/dq`` (Sherman, Seth & Delp 2013): the generalized force of a unit
    tension. For a coordinate ``q_i`` that drives a coupled coordinate ``q_d = f(q_i)`` it includes
    the coupled part, ``-(dl/dq_i + dl/dq_d f'(q_i))``, as OpenSim's ``computeMomentArm`` does.

    References
    ----------
    .. [1] Sherman MA, Seth A, Delp SL (2013). What is a moment arm? Calculating muscle
       effectiveness in biomechanical models using generalized coordinates. Proc ASME IDETC,
       DETC2013-13633.
    .. [2] Delp SL, Loan JP, Hoy MG, Zajac FE, Topp EL, Rosen JM (1990). An interactive
       graphics-based model of the lower extremity to study orthopaedic surgical procedures.
       IEEE Trans Biomed Eng 37:757-767.
    """
    if not isinstance(kinematics, Kinematics):
        raise TypeError(f"kinematics must be a myoforce.data.Kinematics, got {type(kinematics).__name__}")
    if missing_coordinates not in ("error", "default"):
        raise ValueError(f"missing_coordinates must be 'error' or 'default', got {missing_coordinates!r}")
    flag_window = float(flag_window)
    if not np.isfinite(flag_window) or flag_window < 0:
        raise ValueError(f"flag_window must be a finite number >= 0 (rad), got {flag_window}")
    check_kinematics(kinematics)

    digest = _digest(model)
    key = _cache_key(digest, kinematics, muscles, coordinates, missing_coordinates, flag_window)
    if cache and key in _MEMORY_CACHE:
        _MEMORY_CACHE.move_to_end(key)
        return _MEMORY_CACHE[key]
    disk_file = Path(cache_dir) / f"geometry-{key[:32]}.npz" if cache_dir is not None else None
    if disk_file is not None and disk_file.is_file():
        result = _load_npz(disk_file)
    else:
        result = _compute(model, kinematics, muscles, coordinates, missing_coordinates, flag_window)
        if disk_file is not None:
            _save_npz(disk_file, result)
    if cache:
        _MEMORY_CACHE[key] = result
        while len(_MEMORY_CACHE) > _MEMORY_CACHE_SIZE:
            _MEMORY_CACHE.popitem(last=False)
    return result


def musculotendon_lengths(
    model,
    coordinates: TimeSeries,
    *,
    muscles: Sequence[str] | None = None,
    missing_coordinates: Literal["error", "default"] = "default",
) -> TimeSeries:
    """Musculotendon lengths only, at the poses of a coordinates TimeSeries.

    Cheaper than :func:`musculotendon_geometry` (no moment arms) and meant for many poses, e.g. a
    grid over a range of motion. Coordinates absent from ``coordinates`` are held at their default
    values by default; coupled coordinates follow their constraint.

    Parameters
    ----------
    model : str, os.PathLike, opensim.Model or OsimModel
    coordinates : TimeSeries
        Shape (n_poses, n_given), rad or m, labelled with model coordinate names. ``time`` is only
        a pose index for this function.
    muscles : sequence of str, optional
        Default: every muscle in model order.
    missing_coordinates : {"error", "default"}, default "default"

    Returns
    -------
    TimeSeries
        Shape (n_poses, n_muscles), m.
    """
    return LengthEvaluator(model).lengths(coordinates, muscles=muscles, missing_coordinates=missing_coordinates)


class LengthEvaluator:
    """One loaded copy of a model that evaluates musculotendon lengths at many poses (private)."""

    def __init__(self, model):
        self._osim = import_opensim()
        self.model, self.state, self.label, _ = load_model_copy(model)
        self._muscles = model_muscles(self.model)
        cs = self.model.getCoordinateSet()
        self._coords = [cs.get(i) for i in range(cs.getSize())]

    def lengths(self, coordinates: TimeSeries, *, muscles=None, missing_coordinates="default") -> TimeSeries:
        if not isinstance(coordinates, TimeSeries):
            raise TypeError(f"coordinates must be a TimeSeries, got {type(coordinates).__name__}")
        chosen = _select_muscles(self._muscles, muscles, self.label)
        topo = analyze_model(self._osim, self.model, self.state, chosen)
        q, _ = _model_coordinates(self._osim, topo, coordinates, missing_coordinates, self.label)
        paths = [mu.getPath() for mu in chosen]
        out = np.empty((q.shape[0], len(chosen)))
        for f in range(q.shape[0]):
            _set_pose(self._coords, self.state, q[f])
            self.model.realizePosition(self.state)
            for i, p in enumerate(paths):
                out[f, i] = p.getLength(self.state)
        return TimeSeries(coordinates.time, out, tuple(mu.getName() for mu in chosen), "m", frame="model",
                          name="musculotendon lengths")


def _select_muscles(all_muscles, muscles, label):
    if isinstance(muscles, str):
        raise TypeError(f"muscles must be a sequence of names, got the string {muscles!r}")
    by_name = {mu.getName(): mu for mu in all_muscles}
    if muscles is None:
        chosen = list(all_muscles)
    else:
        absent = [x for x in muscles if x not in by_name]
        if absent:
            raise ChannelError(f"{label}: muscles {absent} are not in the model ({len(by_name)} muscles)")
        chosen = [by_name[x] for x in muscles]
    if not chosen:
        raise ChannelError(f"{label}: no muscles to evaluate (the model has {len(all_muscles)})")
    return chosen


# --------------------------------------------------------------------------- caching
def _digest(model) -> str:
    if isinstance(model, (str, os.PathLike)):
        path = Path(model)
        if not path.is_file():
            raise InputFileError(path, "model file does not exist")
        return hashlib.sha256(path.read_bytes()).hexdigest()
    import_opensim()
    inner, _label, _path = _opensim_model_of(model)
    return _model_digest(inner)


def _cache_key(digest, kin: Kinematics, muscles, coordinates, missing, window) -> str:
    h = hashlib.sha256()
    h.update(f"{_FORMAT_VERSION}|{digest}|{missing}|{window!r}|".encode())
    h.update(repr(None if muscles is None else tuple(muscles)).encode())
    h.update(repr(None if coordinates is None else tuple(coordinates)).encode())
    for ts in (kin.coordinates, kin.speeds):
        h.update(repr((ts.labels, ts.units)).encode())
        h.update(np.ascontiguousarray(ts.time).tobytes())
        h.update(np.ascontiguousarray(ts.values).tobytes())
    return h.hexdigest()


def _save_npz(path: Path, g: MusculotendonGeometry) -> None:
    from ..io.atomic import atomic_write

    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path, "wb") as fh:
        np.savez(fh, time=g.time, lengths=g.lengths.values, velocities=g.velocities.values,
                 moment_arms=g.moment_arms, flagged=g.flagged, muscles=np.array(g.muscles),
                 coordinates=np.array(g.coordinates))


def _load_npz(path: Path) -> MusculotendonGeometry:
    with np.load(path, allow_pickle=False) as z:
        muscles = tuple(str(x) for x in z["muscles"])
        return MusculotendonGeometry(
            lengths=TimeSeries(z["time"], z["lengths"], muscles, "m", frame="model", name="musculotendon lengths"),
            velocities=TimeSeries(z["time"], z["velocities"], muscles, "m/s", frame="model",
                                  name="musculotendon velocities"),
            moment_arms=z["moment_arms"],
            coordinates=tuple(str(x) for x in z["coordinates"]),
            flagged=z["flagged"],
        )


# --------------------------------------------------------------------------- evaluation
def _compute(model, kin, muscles, coordinates, missing, window) -> MusculotendonGeometry:
    m, state, label, _ = load_model_copy(model)
    return _compute_loaded(m, state, label, kin, muscles, coordinates, missing, window)


def geometry_of_loaded_model(m, state, kinematics: Kinematics, *, label: str = "model",
                             flag_window: float = np.deg2rad(1.0), coordinates=None) -> MusculotendonGeometry:
    """:func:`musculotendon_geometry` of an initialized model the caller owns (no copy, no cache).

    For pipelines that have already loaded a private copy (``load_model_copy``): the model is
    not modified, but ``state`` is (its coordinates and speeds are overwritten). Every muscle,
    missing coordinates an error; ``coordinates`` as in :func:`musculotendon_geometry` (default:
    the coordinates some muscle spans).
    """
    if not isinstance(kinematics, Kinematics):
        raise TypeError(f"kinematics must be a myoforce.data.Kinematics, got {type(kinematics).__name__}")
    check_kinematics(kinematics)
    return _compute_loaded(m, state, label, kinematics, None, coordinates, "error", float(flag_window))


def _velocity_groups(topo: ModelTopology, ks, spanning) -> list[list[int]]:
    """Coordinates whose moment arms one velocity realization can give together.

    The path lengthening speed is linear in the generalized speeds, ``ldot = -sum_k r_k u_k``, so
    unit speeds on several coordinates at once give each muscle's moment arm about each of them
    exactly, provided no muscle read for one coordinate of the group spans another (then its
    speed holds only that coordinate's term). Coordinates that drive a coupler are kept alone (their
    unit speed also moves the dependent coordinate). Greedy colouring in the given order.
    """
    coupled = {k for c in topo.couplers for k in c.independent} | {c.dependent for c in topo.couplers}
    groups: list[list[int]] = []
    for k in ks:
        if spanning[k].size == 0:
            continue
        if k in coupled:
            groups.append([k])
            continue
        for g in groups:
            if g[0] in coupled:
                continue
            # disjoint: no muscle spans k and a member of g (spans includes every dependence)
            if not (topo.spans[:, k][:, None] & topo.spans[:, g]).any():
                g.append(k)
                break
        else:
            groups.append([k])
    return groups


def _force_groups(topo: ModelTopology, rows) -> list[list[int]]:
    """Muscles whose unit-tension generalized forces one Jacobian-transpose product can give together.

    A path's generalized forces are zero (to rounding) about every coordinate it does not span, so
    the forces of muscles that span pairwise disjoint sets of coordinates (couplers included: a
    spanned dependent coordinate makes its drivers spanned too) can be summed and still be read
    apart. Greedy colouring in the given order; gait2392 needs 27 groups (27 muscles cross the
    right hip).
    """
    groups: list[list[int]] = []
    used: list[int] = []  # bit masks of the coordinates each group spans
    masks = [int(sum(1 << int(k) for k in np.flatnonzero(topo.spans[i]))) for i in rows]
    for i, mask in zip(rows, masks):
        for j, u in enumerate(used):
            if not mask & u:
                groups[j].append(int(i))
                used[j] = u | mask
                break
        else:
            groups.append([int(i)])
            used.append(mask)
    return groups


def _compute_loaded(m, state, label, kin, muscles, coordinates, missing, window,
                    method: Literal["forces", "speeds"] = "forces") -> MusculotendonGeometry:
    """The geometry of an initialized model (``state`` is overwritten).

    ``method`` (private) chooses how the moment arms of wrap-free paths are computed: ``"forces"``
    (default) from OpenSim's unit-tension equivalent forces where that is exact
    (``ModelTopology.force_exact``), the lengthening-speed method for the other wrap-free paths;
    ``"speeds"`` the lengthening-speed method for all of them (the method before 2026-12-13, kept
    as the reference of tests/model/test_geometry_fast.py). Wrapping paths use central differences
    either way.
    """
    if method not in ("forces", "speeds"):
        raise ValueError(f"method must be 'forces' or 'speeds', got {method!r}")
    osim = import_opensim()
    chosen = _select_muscles(model_muscles(m), muscles, label)
    topo = analyze_model(osim, m, state, chosen)
    q, qdot = _model_coordinates(osim, topo, kin, missing, label)
    columns = _columns(topo, coordinates, label)

    cs = m.getCoordinateSet()
    coord_objs = [cs.get(i) for i in range(cs.getSize())]
    paths = [osim.GeometryPath.safeDownCast(mu.getPath()) for mu in chosen]
    independent = ~topo.dependent
    active = np.flatnonzero(topo.spans.any(axis=0) & independent)  # coordinates to differentiate
    extra = [k for k in columns if topo.dependent[k]]               # partials on request only
    n_f, n_m, n_c = q.shape[0], len(chosen), len(coord_objs)
    lengths = np.empty((n_f, n_m))
    arms = np.zeros((n_f, n_m, n_c))
    nu = state.getNU()
    smooth = ~topo.has_wrap
    by_force = smooth & topo.force_exact if method == "forces" else np.zeros(n_m, dtype=bool)
    by_speed = smooth & ~by_force
    spanning = {k: np.flatnonzero(topo.spans[:, k] & by_speed) for k in list(active) + extra}
    wrapping = {k: np.flatnonzero(topo.spans[:, k] & topo.has_wrap) for k in list(active) + extra}
    flagged = np.zeros((n_f, n_m), dtype=bool)
    for sw in topo.switches:
        near = (np.abs(q[:, sw.coordinate] - sw.low) <= window) | (np.abs(q[:, sw.coordinate] - sw.high) <= window)
        flagged[near, sw.muscle] = True

    # one velocity realization per group of coordinates no muscle spans two of (see
    # _velocity_groups); each muscle of the group read once per spanned coordinate
    groups = _velocity_groups(topo, list(active) + extra, spanning)
    group_key = tuple
    group_rows, group_cols, group_reads = {}, {}, []
    for g in groups:
        rows = np.concatenate([spanning[k] for k in g])
        cols = np.concatenate([np.full(spanning[k].size, k) for k in g])
        group_rows[group_key(g)], group_cols[group_key(g)] = rows, cols
        group_reads.append((g, [paths[i] for i in rows]))
    # the SWIG functions behind GeometryPath.getLengtheningSpeed/getLength, called directly: the
    # Python wrapper layer is ~15 % of the geometry time (33 000 calls on a gait trial)
    speed_of, length_of = _path_functions(osim)
    set_pose = _pose_setter(osim, coord_objs, state)
    # unit speeds of a group that drives no coupler are the same at every frame: built once
    drives_coupler = {k for c in topo.couplers for k in c.independent}
    fixed_u = [None if drives_coupler.intersection(g) else
               osim.Vector.createFromMat(np.bincount(topo.u_index[list(g)], minlength=nu).astype(float))
               for g, _reads in group_reads]
    zero_u = osim.Vector(nu, 0.0)
    forces = _EquivalentForces(osim, m, state, topo, paths, np.flatnonzero(by_force), list(active) + extra)
    for f in range(n_f):
        set_pose(q[f])
        m.realizePosition(state)
        lengths[f] = list(map(length_of, paths, repeat(state)))
        if forces.rows.size:
            forces.frame(q[f], arms[f])
        for (group, reads), u_fixed in zip(group_reads, fixed_u):
            if u_fixed is not None:
                state.setU(u_fixed)
            else:
                u = np.zeros(nu)
                for k in group:
                    u[topo.u_index[k]] = 1.0
                    if independent[k]:
                        for c in topo.couplers:
                            if k in c.independent:
                                grad = c.gradient(osim, q[f, list(c.independent)])
                                u[topo.u_index[c.dependent]] += grad[c.independent.index(k)]
                state.setU(osim.Vector.createFromMat(u))
            m.realizeVelocity(state)
            speeds = [-speed_of(p, state) for p in reads]
            arms[f, group_rows[group_key(group)], group_cols[group_key(group)]] = speeds
        if group_reads:
            state.setU(zero_u)
        if topo.has_wrap.any():
            _wrap_frame(osim, m, state, topo, coord_objs, paths, q[f], list(active) + extra, wrapping,
                        arms[f], flagged[f], window)
    velocities = -np.einsum("fmc,fc->fm", arms[:, :, independent], qdot[:, independent])
    time = kin.time
    names = tuple(mu.getName() for mu in chosen)
    _check_finite_geometry(label, kin, names, lengths, arms)
    return MusculotendonGeometry(
        lengths=TimeSeries(time, lengths, names, "m", frame="model", name="musculotendon lengths"),
        velocities=TimeSeries(time, velocities, names, "m/s", frame="model", name="musculotendon velocities"),
        moment_arms=arms[:, :, columns],
        coordinates=tuple(topo.coordinate_names[k] for k in columns),
        flagged=flagged,
    )


def _check_finite_geometry(label, kin, names, lengths, arms) -> None:
    """A non-finite length or moment arm comes from the model or the kinematics (a path point or
    wrap object that cannot be evaluated at that pose): an error naming both, the muscle and the
    time, before any consumer turns it into NaN forces."""
    for what, values in (("length", lengths), ("moment arm", arms)):
        bad = ~np.isfinite(values)
        if bad.any():
            idx = tuple(int(x) for x in np.argwhere(bad)[0])
            f, j = idx[0], idx[1]
            raise InputDataError(f"musculotendon {what} of muscle {names[j]!r} is {float(values[idx])!r} "
                                 f"at t = {float(kin.time[f]):.6g} s (model {label}, kinematics "
                                 f"{kin.coordinates.name or 'kinematics'!r}); check the muscle's path in the model and "
                                 "the pose at that time")


class _EquivalentForces:
    """Moment arms of wrap-free paths from OpenSim's unit-tension generalized forces (private).

    At a realized position, ``GeometryPath.addInEquivalentForces(state, 1, F_body, f_mob)`` gives
    the body forces (and moving-point mobility forces) of a unit tension, and
    ``SimbodyMatterSubsystem.multiplyBySystemJacobianTranspose`` maps them to generalized forces
    ``g = J^T F_body + f_mob``. By virtual work, ``g_k = -dl/dq_k = r_k``: the same exact
    derivative as the lengthening speed with a unit generalized speed (Sherman et al. 2013), and
    the way OpenSim applies muscle tension. It needs no velocity realization, and one product per
    group of muscles that share no coordinate (:func:`_force_groups`) instead of one speed
    evaluation per muscle and coordinate: on gait2392, 27 products and 92 force evaluations per
    frame instead of 4 velocity realizations and 262 speed evaluations.

    The body forces are accumulated over the groups of a frame and never cleared (allocating a
    zero vector costs as much as a product); group ``j``'s generalized forces are the difference
    of the running sums after groups ``j`` and ``j-1`` (rounding ~1e-16 of the sum, < 1e-15 m).
    For a coordinate ``k`` that drives a coupled coordinate ``d = f(q_k)`` the moment arm includes
    the coupled part, ``g_k + f'(q_k) g_d``, as in the lengthening-speed method.
    """

    def __init__(self, osim, m, state, topo: ModelTopology, paths, rows, ks):
        self.osim, self.state, self.topo = osim, state, topo
        self.rows = np.asarray(rows, dtype=int)
        self.nu = state.getNU()
        if not self.rows.size:
            return
        self.matter = m.getMatterSubsystem()
        self.n_bodies = None  # mobilized bodies incl. ground: from the system Jacobian at the first frame
        sim, simbody = osim.simulation._simulation, osim.simbody._simbody
        # the bindings' own functions, called directly (as _path_functions): ~0.3 us less per call
        self._add = getattr(sim, "AbstractGeometryPath_addInEquivalentForces", None) or \
            (lambda p, s, t, b, f: p.addInEquivalentForces(s, t, b, f))  # pragma: no cover
        self._jt = getattr(simbody, "SimbodyMatterSubsystem_multiplyBySystemJacobianTranspose", None) or \
            (lambda mat, s, b, g: mat.multiplyBySystemJacobianTranspose(s, b, g))  # pragma: no cover
        raw = getattr(simbody, "VectorBaseDouble__to_numpy", None)
        self._np = raw if raw is not None else (lambda v, n: v.to_numpy())  # pragma: no cover
        self._zero = osim.SpatialVec(osim.Vec3(0.0), osim.Vec3(0.0))
        self._gen = osim.Vector(self.nu, 0.0)
        groups = _force_groups(topo, self.rows)
        ks = np.asarray(ks, dtype=int)
        moving = {i for i in self.rows if _has_moving_point(osim, paths[i])}
        self.group_paths = [[paths[i] for i in g] for g in groups]
        self.group_moving = [bool(moving.intersection(g)) for g in groups]
        cells = [(j, i, k) for j, g in enumerate(groups) for i in g for k in ks if topo.spans[i, k]]
        self.cell_group = np.array([c[0] for c in cells], dtype=int)
        self.cell_row = np.array([c[1] for c in cells], dtype=int)
        self.cell_col = np.array([c[2] for c in cells], dtype=int)
        self.cell_u = topo.u_index[self.cell_col]
        # couplers: r_k += f'(q_k) g_d for the cells of an independent k that drives dependent d
        self.coupled = []
        dependent = topo.dependent
        for c in topo.couplers:
            for pos, k in enumerate(c.independent):
                sel = np.flatnonzero((self.cell_col == k) & ~dependent[k])
                if sel.size:
                    self.coupled.append((c, pos, sel, topo.u_index[c.dependent]))
        self.any_moving = any(self.group_moving)
        self._no_mobility = np.zeros(self.nu)

    def frame(self, q_frame, arms_f) -> None:
        """Fill ``arms_f[rows, spanned coordinates]`` at the pose already realized in ``state``."""
        osim, state, add, jt, to_np, nu = self.osim, self.state, self._add, self._jt, self._np, self.nu
        if self.n_bodies is None:
            jac = osim.Matrix()
            self.matter.calcSystemJacobian(state, jac)  # (6 n_bodies, n_u), needs Stage::Position
            self.n_bodies = jac.nrow() // 6
        body = osim.VectorOfSpatialVec(self.n_bodies, self._zero)
        mobility = osim.Vector(nu, 0.0)
        gen, matter = self._gen, self.matter
        sums, mobs = [], []
        mob = self._no_mobility
        for group, has_moving in zip(self.group_paths, self.group_moving):
            for p in group:
                add(p, state, 1.0, body, mobility)
            jt(matter, state, body, gen)
            sums.append(to_np(gen, nu))
            if has_moving:  # mobility forces come from moving path points only
                mob = to_np(mobility, nu)
            mobs.append(mob)
        g = np.array(sums)
        if self.any_moving:
            g += np.array(mobs)
        g[1:] -= g[:-1].copy()  # running sums -> each group's own generalized forces
        values = g[self.cell_group, self.cell_u]
        for c, pos, sel, u_dep in self.coupled:
            grad = c.gradient(osim, q_frame[list(c.independent)])[pos]
            values[sel] += grad * g[self.cell_group[sel], u_dep]
        arms_f[self.cell_row, self.cell_col] = values


def _has_moving_point(osim, path) -> bool:
    pps = path.getPathPointSet()
    return any(osim.MovingPathPoint.safeDownCast(pps.get(k)) is not None for k in range(pps.getSize()))


def _path_functions(osim):
    """(speed(path, state), length(path, state)): the bindings' own functions, else the methods."""
    lib = getattr(getattr(osim, "simulation", None), "_simulation", None)
    speed = getattr(lib, "GeometryPath_getLengtheningSpeed", None)
    length = getattr(lib, "GeometryPath_getLength", None)
    if speed is None or length is None:  # pragma: no cover - other binding layouts
        return (lambda p, s: p.getLengtheningSpeed(s)), (lambda p, s: p.getLength(s))
    return speed, length


def _pose_setter(osim, coord_objs, state):
    """A function q_frame -> None that poses ``state``: one ``setQ`` of the whole vector.

    Equivalent to ``Coordinate.setValue(state, v, False)`` for every coordinate (which sets that
    coordinate's generalized coordinate), found by probing which entry of Q each coordinate
    writes; checked against ``Coordinate.getValue`` on first use. Falls back to ``setValue`` per
    coordinate when a coordinate does not map to one Q entry or the check fails.
    """
    base = np.array(state.getQ().to_numpy(), dtype=float)
    index = []
    probe = osim.State(state)
    for c in coord_objs:
        old = c.getValue(probe)
        c.setValue(probe, old + 0.123456789, False)
        changed = np.flatnonzero(np.array(probe.getQ().to_numpy(), dtype=float) != base)
        c.setValue(probe, old, False)
        if changed.size != 1:
            return lambda q_frame: _set_pose(coord_objs, state, q_frame)
        index.append(int(changed[0]))
    index = np.array(index)
    checked = []

    def set_pose(q_frame):
        qv = base.copy()
        qv[index] = q_frame
        state.setQ(osim.Vector.createFromMat(qv))
        if not checked:
            got = np.array([c.getValue(state) for c in coord_objs])
            if not np.allclose(got, q_frame, rtol=0, atol=1e-12):
                raise RuntimeError("geometry: Q-vector posing disagrees with Coordinate.getValue")  # pragma: no cover
            checked.append(True)

    return set_pose


def _set_pose(coord_objs, state, q_frame) -> None:
    for c, v in zip(coord_objs, q_frame):
        c.setValue(state, float(v), False)


def _wrap_frame(osim, m, state, topo, coord_objs, paths, q_frame, ks, wrapping, arms_f, flagged_f, window):
    """Moment arms of wrapping paths by central differences, and wrap on/off flags, at one frame."""
    h = WRAP_DIFFERENCE_STEP
    wrap_idx = np.flatnonzero(topo.has_wrap)
    m.realizePosition(state)
    base_pattern = {i: paths[i].getCurrentPath(state).getSize() for i in wrap_idx}

    def lengths_at(k, dq, idx):
        q = q_frame.copy()
        q[k] += dq
        for c in topo.couplers:
            if k in c.independent:
                q[c.dependent] = c.value(osim, q[list(c.independent)])
        _set_pose(coord_objs, state, q)
        m.realizePosition(state)
        return [(paths[i].getLength(state), paths[i].getCurrentPath(state).getSize()) for i in idx]

    for k in ks:
        idx = wrapping[k]
        if idx.size == 0:
            continue
        plus, minus = lengths_at(k, h, idx), lengths_at(k, -h, idx)
        for j, i in enumerate(idx):
            arms_f[i, k] = -(plus[j][0] - minus[j][0]) / (2 * h)
        if window > 0:
            for dq in (window, -window):
                for j, (_l, n_points) in zip(idx, lengths_at(k, dq, idx)):
                    if n_points != base_pattern[j]:
                        flagged_f[j] = True
    _set_pose(coord_objs, state, q_frame)


def _model_coordinates(osim, topo: ModelTopology, kin, missing, label):
    """Coordinates and speeds in model order, shape (n_frames, n_coordinates), SI.

    ``kin`` is a Kinematics, or a coordinates TimeSeries (speeds then taken as zero).
    """
    if isinstance(kin, TimeSeries):
        kin = Kinematics(kin, kin.with_values(np.zeros_like(kin.values), units=[u + "/s" for u in kin.units]),
                         kin.with_values(np.zeros_like(kin.values), units=[u + "/s^2" for u in kin.units]))
    names = topo.coordinate_names
    index = {n: i for i, n in enumerate(names)}
    given = {}
    unknown = []
    for j, lab in enumerate(kin.coordinates.labels):
        name = coordinate_label_to_name(lab)
        if name not in index:
            unknown.append(lab)
        else:
            given[index[name]] = j
    if unknown:
        raise ChannelError(
            f"kinematics has coordinates the model {label} lacks: {unknown[:10]}"
            f"{' ...' if len(unknown) > 10 else ''} (model has {len(names)}: {', '.join(names[:8])}, ...)"
        )
    n_f = kin.coordinates.n_frames
    q = np.tile(topo.default_values, (n_f, 1))
    qdot = np.zeros((n_f, len(names)))
    vals, speeds = kin.coordinates.values, kin.speeds.values
    for k, j in given.items():
        expected = "rad" if topo.rotational[k] else "m"
        for ts, unit in ((kin.coordinates, expected), (kin.speeds, expected + "/s")):
            if topo.dependent[k] and ts.units[j] in ("rad", "m", "rad/s", "m/s"):
                # a coupled coordinate (OpenSim motion type "coupled", e.g. knee_angle_r_beta) has
                # no unit of its own; its values are recomputed from the coupler below anyway
                continue
            if ts.units[j] != unit:
                raise ValueError(
                    f"kinematics channel {ts.labels[j]!r}: expected unit {unit!r} for a "
                    f"{'rotational' if topo.rotational[k] else 'translational'} coordinate, got {ts.units[j]!r}"
                )
        if np.isnan(vals[:, j]).any() or np.isnan(speeds[:, j]).any():
            bad = int(np.flatnonzero(np.isnan(vals[:, j]) | np.isnan(speeds[:, j]))[0])
            raise ValueError(f"kinematics channel {kin.coordinates.labels[j]!r} has NaN (first at frame {bad})")
        q[:, k] = vals[:, j]
        qdot[:, k] = speeds[:, j]
    dependent = topo.dependent
    absent = [names[k] for k in range(len(names)) if k not in given and not topo.locked[k] and not dependent[k]]
    if absent:
        if missing == "error":
            raise ChannelError(
                f"model {label} coordinates {absent} are missing from the kinematics "
                "(pass missing_coordinates='default' to hold them at their default values)"
            )
        warnings.warn(f"coordinates {absent} are missing from the kinematics; held at their default values",
                      DataQualityWarning, stacklevel=3)
    for c in topo.couplers:
        indep = list(c.independent)
        new_q = np.array([c.value(osim, q[f, indep]) for f in range(n_f)])
        new_u = np.array([c.gradient(osim, q[f, indep]) @ qdot[f, indep] for f in range(n_f)])
        if c.dependent in given:
            diff = float(np.max(np.abs(new_q - q[:, c.dependent])))
            if diff > 1e-6:
                warnings.warn(
                    f"coordinate {names[c.dependent]!r} in the kinematics differs from its constraint "
                    f"{c.name!r} by up to {diff:.4g} (rad or m"
                    f"{'; over 1: a file that writes it in degrees?' if diff > 1.0 else ''}); the constraint's "
                    "value is used",
                    DataQualityWarning, stacklevel=3,
                )
        q[:, c.dependent] = new_q
        qdot[:, c.dependent] = new_u
    return q, qdot


def _columns(topo: ModelTopology, coordinates, label) -> list[int]:
    names = topo.coordinate_names
    if coordinates is None:
        keep = topo.spans.any(axis=0) & ~topo.dependent & ~topo.locked
        return [int(k) for k in np.flatnonzero(keep)]
    if isinstance(coordinates, str):
        raise TypeError(f"coordinates must be a sequence of names, got the string {coordinates!r}")
    index = {n: i for i, n in enumerate(names)}
    absent = [c for c in coordinates if c not in index]
    if absent:
        raise ChannelError(f"coordinates {absent} are not in the model {label} ({len(names)} coordinates)")
    if len(set(coordinates)) != len(coordinates):
        raise ValueError(f"coordinates has duplicates: {list(coordinates)}")
    return [index[c] for c in coordinates]
