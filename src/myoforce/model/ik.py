"""Inverse kinematics on an OpenSim model: generalized coordinates that best fit marker trajectories.

The solve is OpenSim's own :class:`opensim.InverseKinematicsSolver` (the engine of the
InverseKinematicsTool): for every frame it minimizes the weighted sum of squared distances between
model and experimental markers plus the weighted squared errors of coordinate tasks, warm-started
from the previous frame. Speeds and accelerations are then obtained by differentiating the
coordinates, after an optional zero-lag low-pass filter that is recorded in the provenance.
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..backends import import_opensim
from ..data.kinematics import Kinematics
from ..data.timeseries import TimeSeries
from ..data.trial import ProvenanceStep
from ..errors import DataQualityWarning, InputFileError, ModelError
from ..data.limits import check_series
from ..signal.filters import lowpass as lowpass_filter
from .osim import (OsimModel, as_model, check_opensim_xml, load_markers, markers_to_table, opensim_message,
                   quiet_opensim)

__all__ = ["IKTasks", "read_ik_tasks", "inverse_kinematics", "differentiate_coordinates", "check_coordinate_ranges"]


@dataclass(frozen=True)
class IKTasks:
    """Weights of an inverse-kinematics problem.

    Attributes
    ----------
    marker_weights : mapping of str to float
        Marker name -> weight (dimensionless). Only these markers are tracked.
    coordinate_tasks : mapping of str to tuple (value or None, weight)
        Coordinate name -> (target value in rad or m, weight); ``None`` means the model's default
        value of that coordinate.
    source : str
        Where the tasks came from ("defaults" or the XML path).
    """

    marker_weights: Mapping[str, float]
    coordinate_tasks: Mapping[str, tuple[float | None, float]]
    source: str = "defaults"


def _float(text: str | None, default: float, where: str, path=None) -> float:
    if text is None or not text.strip():
        return default
    try:
        value = float(text.strip())
    except ValueError:
        value = None
    if value is None or not np.isfinite(value):
        if path is not None:
            raise InputFileError(path, f"{where}: expected a finite number, found {text.strip()!r}")
        raise ValueError(f"{where}: expected a finite number, found {text.strip()!r}")
    return value


def read_ik_tasks(path) -> IKTasks:
    """Read the IK tasks of an OpenSim ``IKTaskSet`` file or of an InverseKinematicsTool setup.

    Tasks with ``<apply>false</apply>`` and weight 0 are left out. ``IKCoordinateTask`` value types
    ``default_value`` (the model default) and ``manual_value`` (``<value>``, in the model's
    internal units: rad or m) are supported; ``from_file`` is refused.

    Raises
    ------
    InputFileError
        If the file is missing, not XML, or holds no IK task.
    """
    p = Path(path)
    if not p.exists() and not p.is_symlink():
        raise InputFileError(p, "IK tasks file not found")
    check_opensim_xml(p, "IK tasks file")
    try:
        root = ET.parse(p).getroot()
    except ET.ParseError as exc:  # pragma: no cover - checked just above
        raise InputFileError(p, f"not valid XML: {exc}") from None
    markers: dict[str, float] = {}
    coords: dict[str, tuple[float | None, float]] = {}
    found = 0
    for el in root.iter():
        if el.tag not in ("IKMarkerTask", "IKCoordinateTask"):
            continue
        found += 1
        name = el.get("name", "")
        where = f"{el.tag} {name!r}"
        apply = (el.findtext("apply") or "true").strip().lower() != "false"
        weight = _float(el.findtext("weight"), 0.0, where, p)
        if not apply or weight <= 0:
            continue
        if el.tag == "IKMarkerTask":
            markers[name] = weight
        else:
            kind = (el.findtext("value_type") or "default_value").strip()
            if kind == "default_value":
                coords[name] = (None, weight)
            elif kind == "manual_value":
                coords[name] = (_float(el.findtext("value"), 0.0, where, p), weight)
            else:
                raise InputFileError(p, f"{el.tag} {name!r}: value_type {kind!r} is not supported "
                                        "(use default_value or manual_value)")
    if found == 0:
        raise InputFileError(p, "no IKMarkerTask or IKCoordinateTask found (expected an IKTaskSet "
                                "or an InverseKinematicsTool setup)")
    return IKTasks(markers, coords, str(p))


def _coerce_tasks(tasks) -> IKTasks | None:
    if tasks is None or isinstance(tasks, IKTasks):
        return tasks
    if isinstance(tasks, (str, Path)):
        return read_ik_tasks(tasks)
    if isinstance(tasks, Mapping):
        return IKTasks({str(k): float(v) for k, v in tasks.items()}, {}, "mapping")
    raise TypeError(f"tasks must be None, an IKTasks, a path to an IK tasks XML or a mapping "
                    f"marker -> weight; got {type(tasks).__name__}")


def _select_markers(model: OsimModel, markers: TimeSeries, tasks: IKTasks | None,
                    min_markers: int | None) -> tuple[dict[str, float], list[str], list[str]]:
    """Weights of the markers to track; the model markers missing from the trial; ignored ones."""
    model_markers = set(model.marker_names)
    trial_markers = set(markers.labels)
    if tasks is None:
        wanted = {m: 1.0 for m in model.marker_names}
    else:
        not_in_model = sorted(set(tasks.marker_weights) - model_markers)
        if not_in_model:
            warnings.warn(f"IK tasks ({tasks.source}) name markers that the model does not have; "
                          f"ignored: {not_in_model}", DataQualityWarning, stacklevel=3)
        wanted = {m: w for m, w in tasks.marker_weights.items() if m in model_markers}
    missing = sorted(m for m in wanted if m not in trial_markers or np.isnan(markers.channel(m)).all())
    used = {m: w for m, w in wanted.items() if m not in missing}
    if missing:
        warnings.warn(
            f"{len(missing)} model marker(s) to track are absent from the trial {markers.name!r} "
            f"(or never visible) and are left out: {missing}", DataQualityWarning, stacklevel=3)
    n_free = sum(1 for c in model.coordinates if not c.locked and not c.constrained)
    n_coord_tasks = len(tasks.coordinate_tasks) if tasks is not None else 0
    need = min_markers if min_markers is not None else max(3, math.ceil((n_free - n_coord_tasks) / 3))
    if len(used) < need:
        raise ModelError(
            f"only {len(used)} marker(s) of model {model.label!r} can be tracked in trial {markers.name!r} "
            f"(need at least {need}: 3 equations per marker for {n_free} free coordinates); missing: "
            f"{missing}; trial markers: {sorted(trial_markers)[:20]}")
    ignored = sorted(trial_markers - set(used))
    return used, missing, ignored


def check_coordinate_ranges(model: OsimModel, coordinates: TimeSeries, *, tolerance: float = 1e-6,
                            action: str = "warn") -> list[str]:
    """Coordinates that leave the model's range; warn (``action="warn"``) or raise ModelError.

    Parameters
    ----------
    tolerance : float, rad or m
        Excursions up to this are accepted (numerical noise of the solver).

    Returns
    -------
    list of str
        One message per offending coordinate.
    """
    msgs = []
    for i, name in enumerate(coordinates.labels):
        try:
            c = model.coordinate(name)
        except ModelError:
            continue
        lo, hi = c.range
        q = coordinates.values[:, i]
        below, above = np.nanmin(q) < lo - tolerance, np.nanmax(q) > hi + tolerance
        if below or above:
            bad = np.flatnonzero((q < lo - tolerance) | (q > hi + tolerance))
            scale, unit = (180 / np.pi, "deg") if c.unit == "rad" else (1.0, "m")
            msgs.append(
                f"{name}: {len(bad)} frame(s) outside the model range [{lo * scale:.4g}, {hi * scale:.4g}] {unit} "
                f"(min {np.nanmin(q) * scale:.4g}, max {np.nanmax(q) * scale:.4g} {unit}; first at "
                f"t = {coordinates.time[bad[0]]:.4g} s)")
    if msgs and action == "warn":
        warnings.warn("coordinates out of range: " + "; ".join(msgs), DataQualityWarning, stacklevel=2)
    elif msgs and action == "raise":
        raise ModelError("coordinates out of range: " + "; ".join(msgs))
    return msgs


def _uniform_step(time: np.ndarray) -> float:
    """The sampling step; time stamps rounded in the file (TRC ``0.017, 0.033``) are accepted
    as a uniform grid when every stamp is within 25 % of a step from it."""
    if time.size < 2:
        raise ValueError("need at least 2 frames to differentiate")
    dt = (time[-1] - time[0]) / (time.size - 1)
    grid = time[0] + dt * np.arange(time.size)
    if np.max(np.abs(time - grid)) > 0.25 * dt:
        raise ValueError(
            f"samples are not uniformly spaced in time (max deviation {np.max(np.abs(time - grid)):.4g} s "
            f"from a {dt:.4g} s grid); resample them first")
    return float(dt)


def differentiate_coordinates(coordinates: TimeSeries, *, lowpass: float | None = None,
                              filter_order: int = 2, marker_errors: TimeSeries | None = None,
                              provenance: Sequence[ProvenanceStep] = ()) -> Kinematics:
    """Kinematics (q, dq/dt, d2q/dt2) from sampled coordinates.

    Parameters
    ----------
    coordinates : TimeSeries
        Shape (n_frames, n_coordinates), rad or m, uniformly sampled (stamps rounded in a file are
        accepted, see Notes).
    lowpass : float or None, Hz
        Cut-off of a zero-lag Butterworth low-pass applied to the coordinates before
        differentiation (the returned coordinates are the filtered ones;
        :func:`myoforce.signal.lowpass` with edges padded over three cutoff periods). None: no filter.
    filter_order : int, default 2
        Order of each pass; forward and backward passes make the effective order ``2 * order``.

    Notes
    -----
    Derivatives are those of an interpolating quintic spline (scipy ``make_interp_spline``, k=5)
    through the samples on a uniform grid of step ``(t[-1] - t[0]) / (n - 1)``; the output keeps
    the input time stamps.
    """
    from scipy.interpolate import make_interp_spline

    dt = _uniform_step(coordinates.time)
    q = np.array(coordinates.values, dtype=float)
    if np.isnan(q).any():
        bad = [coordinates.labels[i] for i in np.flatnonzero(np.isnan(q).any(axis=0))]
        raise ValueError(f"coordinates contain NaN (channels {bad}); cannot differentiate")
    steps = list(provenance)
    if lowpass is not None:
        q = lowpass_filter(q, float(lowpass), 1.0 / dt, order=filter_order, padding="cutoff_periods")
        steps.append(ProvenanceStep("lowpass_coordinates", {
            "filter": "butterworth", "order_per_pass": filter_order, "passes": 2,
            "effective_order": 2 * filter_order, "cutoff_hz": float(lowpass), "zero_lag": True}))
    n = q.shape[0]
    grid = dt * np.arange(n)
    k = min(5, n - 1 if (n - 1) % 2 == 1 else n - 2)
    spline = make_interp_spline(grid, q, k=max(k, 1), axis=0)
    qd = spline.derivative(1)(grid)
    qdd = spline.derivative(2)(grid) if k >= 2 else np.zeros_like(q)
    steps.append(ProvenanceStep("differentiate_coordinates", {"method": f"interpolating spline k={k}",
                                                               "step_s": dt}))
    units = coordinates.units
    coords = coordinates.with_values(q, nan_policy="forbid")
    speeds = coordinates.with_values(qd, units=tuple(u + "/s" for u in units), name="speeds")
    accs = coordinates.with_values(qdd, units=tuple(u + "/s^2" for u in units), name="accelerations")
    return Kinematics(coords, speeds, accs, marker_errors, provenance=tuple(steps))


def inverse_kinematics(model, markers, *, tasks=None, lowpass: float | None = None,
                       time_range: tuple[float, float] | None = None, lab_to_opensim="auto",
                       accuracy: float = 1e-5, constraint_weight: float = math.inf,
                       min_markers: int | None = None) -> Kinematics:
    """Inverse kinematics with OpenSim's InverseKinematicsSolver.

    Parameters
    ----------
    model : OsimModel or path
        The (scaled) model; its markers are matched by name to the trial's.
    markers : Trial, TimeSeries or path (.trc, .c3d)
        Experimental marker trajectories, m. See :func:`myoforce.model.osim.load_markers` for how
        they are brought into OpenSim's frame.
    tasks : None, IKTasks, path or mapping of str to float
        Marker weights and coordinate tasks. None: every model marker present in the trial with
        weight 1 and no coordinate task. A path is read by :func:`read_ik_tasks` (an IKTaskSet
        file or an InverseKinematicsTool setup).
    lowpass : float or None, Hz
        Low-pass cut-off applied to the coordinates before differentiating (recorded).
    time_range : (float, float) or None, s
        Frames within this interval only.
    lab_to_opensim : {"auto", "z-up", "y-up"} or ndarray of shape (3, 3)
        Rotation of the markers into OpenSim's frame (recorded).
    accuracy : float
        Solver accuracy (OpenSim's default 1e-5).
    constraint_weight : float
        ``inf``: kinematic constraints enforced exactly (OpenSim's default).
    min_markers : int or None
        Fewest markers to proceed with; default ``max(3, ceil(n_free_coordinates / 3))``.

    Returns
    -------
    Kinematics
        ``coordinates`` (n_frames, n_coordinates) in rad or m, every model coordinate in
        CoordinateSet order; ``speeds``, ``accelerations``; ``marker_errors`` (n_frames, n_markers),
        m, the distance between each tracked model marker and its experimental position (NaN when
        the marker is missing in that frame).

    Raises
    ------
    ModelError
        Too few trial markers match the model.

    Warns
    -----
    DataQualityWarning
        Model markers missing from the trial, coordinates leaving the model's ranges.
    """
    osim = import_opensim()
    m = as_model(model)
    ts, rot, record = load_markers(markers, lab_to_opensim)
    if record["source"] and record["source"] not in ("TimeSeries", "Trial"):
        ts = ts.with_values(ts.values, name=Path(record["source"]).name)  # messages name the file
    check_series(ts, ts.name or record["source"] or "markers", allow_nan=True, what="marker")
    if time_range is not None:
        ts = ts.between(*time_range)
    task_set = _coerce_tasks(tasks)
    weights, missing, ignored = _select_markers(m, ts, task_set, min_markers)
    names = [x for x in ts.labels if x in weights]
    ts_used = ts.select(names)
    visible = np.isfinite(ts_used.values).all(axis=2).sum(axis=1)
    need = min_markers if min_markers is not None else 3
    thin = np.flatnonzero(visible < need)
    if thin.size:
        raise ModelError(
            f"{thin.size} frame(s) of trial {ts.name!r} have fewer than {need} visible tracked markers (first at "
            f"t = {ts_used.time[thin[0]]:.4g} s with {visible[thin[0]]}); fill the gaps (myoforce.signal) or "
            "choose a time_range without them")

    model_os = m.fresh(initialize=False)  # initialized once, just below
    with quiet_opensim(osim):
        state = model_os.initSystem()
    weight_set = osim.SetMarkerWeights()
    for name in names:
        weight_set.cloneAndAppend(osim.MarkerWeight(name, float(weights[name])))
    mref = osim.MarkersReference(markers_to_table(ts_used), weight_set)
    crefs = osim.SimTKArrayCoordinateReference()
    coord_record = {}
    if task_set is not None:
        for cname, (value, w) in task_set.coordinate_tasks.items():
            info = m.coordinate(cname)
            target = info.default_value if value is None else float(value)
            ref = osim.CoordinateReference(cname, osim.Constant(target))
            ref.setWeight(float(w))
            crefs.push_back(ref)
            coord_record[cname] = {"value": target, "weight": float(w)}
    solver = osim.InverseKinematicsSolver(model_os, mref, crefs, float(constraint_weight))
    solver.setAccuracy(float(accuracy))

    cs = model_os.getCoordinateSet()
    coords = [cs.get(i) for i in range(cs.getSize())]
    n_frames = ts_used.n_frames
    q = np.empty((n_frames, len(coords)))
    err = np.full((n_frames, len(names)), np.nan)
    index_of = {name: j for j, name in enumerate(names)}
    errs = osim.SimTKArrayDouble()
    with quiet_opensim(osim):
        for i, t in enumerate(ts_used.time):
            state.setTime(float(t))
            try:
                if i == 0:
                    solver.assemble(state)
                else:
                    solver.track(state)
            except RuntimeError as exc:
                raise ModelError(f"OpenSim's IK failed at t = {t:.4g} s (frame {i} of {ts.name!r}, "
                                 f"{visible[i]} visible tracked markers, model {str(m.path or m.name)!r}): "
                                 f"{opensim_message(exc)}") from None
            for j, c in enumerate(coords):
                q[i, j] = c.getValue(state)
            solver.computeCurrentMarkerErrors(errs)
            for k in range(solver.getNumMarkersInUse()):
                err[i, index_of[solver.getMarkerNameForIndex(k)]] = errs.getElt(k)

    labels = [c.getName() for c in coords]
    units = [m.coordinate(x).unit for x in labels]
    q_ts = TimeSeries(ts_used.time, q, labels, units, frame="opensim", name="coordinates")
    err_ts = TimeSeries(ts_used.time, err, names, "m", frame="opensim", name="marker_errors",
                        missing="marker not visible in that frame")
    check_coordinate_ranges(m, q_ts)
    step = ProvenanceStep("inverse_kinematics", {
        "engine": "opensim.InverseKinematicsSolver", "model": str(m.path), "markers": record["source"],
        "lab_to_opensim": rot.tolist(), "tasks": task_set.source if task_set else "defaults (all markers, weight 1)",
        "marker_weights": {n: float(weights[n]) for n in names}, "coordinate_tasks": coord_record,
        "missing_markers": missing, "ignored_trial_markers": ignored, "accuracy": accuracy,
        "constraint_weight": constraint_weight,
        "time_range": [float(ts_used.time[0]), float(ts_used.time[-1])]})
    return differentiate_coordinates(q_ts, lowpass=lowpass, marker_errors=err_ts, provenance=(step,))


def marker_error_summary(kinematics: Kinematics) -> dict[str, np.ndarray]:
    """Per-frame ``rms`` and ``max`` marker error (m) over the markers visible in each frame,
    and ``total_squared`` (m^2, unweighted), as OpenSim's IK reports them."""
    if kinematics.marker_errors is None:
        raise ValueError("these Kinematics carry no marker errors (not from inverse_kinematics)")
    e = np.asarray(kinematics.marker_errors.values)
    with np.errstate(invalid="ignore"):
        return {"total_squared": np.nansum(e ** 2, axis=1), "rms": np.sqrt(np.nanmean(e ** 2, axis=1)),
                "max": np.nanmax(e, axis=1)}
