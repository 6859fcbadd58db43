"""Scaling a generic OpenSim model to a subject from a static trial, with OpenSim's ScaleTool parts.

The two steps of OpenSim's ScaleTool run in order on a copy of the generic model:

1. ``ModelScaler``: measurement-based scale factors (ratios of experimental to model marker-pair
   distances, averaged over the static time range) applied to the bodies, then the masses scaled
   to the subject mass (distribution preserved when the setup says so).
2. ``MarkerPlacer``: one inverse-kinematics frame on the averaged static markers, then the model
   markers moved onto the experimental ones.

The static markers come from a Trial, a TimeSeries or a TRC/C3D file and are put into OpenSim's
y-up frame by :func:`myoforce.model.osim.load_markers` (one recorded rotation), then handed to
OpenSim as a temporary TRC file in metres.

References
----------
Delp SL et al. (2007) OpenSim: open-source software to create and analyze dynamic simulations of
movement. IEEE Trans Biomed Eng 54(11):1940-1950.
"""

from __future__ import annotations

import itertools
import math
import tempfile
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

import numpy as np

from ..backends import import_opensim
from ..data.trial import ProvenanceStep
from ..errors import DataQualityWarning, InputFileError, ModelError
from ..io.atomic import atomic_write
from .osim import (OsimModel, as_model, check_opensim_xml, load_markers, markers_to_table, opensim_message,
                   quiet_opensim)

__all__ = ["ScaleReport", "scale_model", "uniform_measurement"]


@dataclass(frozen=True)
class ScaleReport:
    """What scaling did.

    Attributes
    ----------
    scale_factors : mapping of str to ndarray of shape (3,)
        Body -> scale factors along the body's x, y, z axes (dimensionless).
    marker_errors : mapping of str to float, m
        Distance between each model marker (scaled model, before marker placement) and the
        averaged experimental marker in the static pose found by the marker placer, as OpenSim's
        ScaleTool reports them.
    marker_rms : float, m
    marker_max : float, m
    worst_marker : str
    static_pose : mapping of str to float, rad or m
        The coordinates of the static pose.
    mass : float, kg
        Total mass of the scaled model.
    missing_markers : tuple of str
        Marker-placer markers absent from the static trial.
    provenance : tuple of ProvenanceStep
    """

    scale_factors: Mapping[str, np.ndarray]
    marker_errors: Mapping[str, float]
    marker_rms: float
    marker_max: float
    worst_marker: str
    static_pose: Mapping[str, float]
    mass: float
    missing_markers: tuple[str, ...] = ()
    provenance: tuple[ProvenanceStep, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "scale_factors", MappingProxyType(dict(self.scale_factors)))
        object.__setattr__(self, "marker_errors", MappingProxyType(dict(self.marker_errors)))
        object.__setattr__(self, "static_pose", MappingProxyType(dict(self.static_pose)))

    def summary(self) -> str:
        """A few lines for a terminal."""
        lines = [f"scaled model mass {self.mass:.3f} kg",
                 f"marker error RMS {self.marker_rms * 1000:.1f} mm, max {self.marker_max * 1000:.1f} mm "
                 f"({self.worst_marker})"]
        for body, f in self.scale_factors.items():
            lines.append(f"  {body:<14s} {f[0]:.4f} {f[1]:.4f} {f[2]:.4f}")
        return "\n".join(lines)


def _pairs_in_setup(setup: Path) -> list[tuple[str, list[tuple[str, str]]]]:
    """(measurement name, marker pairs) of a ScaleTool setup already checked by
    :func:`~myoforce.model.osim.check_opensim_xml`."""
    try:
        root = ET.parse(setup).getroot()
    except ET.ParseError as exc:  # pragma: no cover - the XML check parsed it already
        raise InputFileError(setup, f"is not well-formed XML ({exc})") from None
    out = []
    for meas in root.iter("Measurement"):
        if (meas.findtext("apply") or "true").strip().lower() == "false":
            continue
        pairs = []
        for mp in meas.iter("MarkerPair"):
            names = (mp.findtext("markers") or "").split()
            if len(names) == 2:
                pairs.append((names[0], names[1]))
        out.append((meas.get("name", ""), pairs))
    return out


def uniform_measurement(osim, body: str, pairs):
    """An ``opensim.Measurement`` named ``body`` over the marker ``pairs`` (iterable of (a, b)),
    applied to ``body`` uniformly (axes X Y Z)."""
    meas = osim.Measurement()
    meas.setName(body)
    meas.setApply(True)
    for a, b in pairs:
        meas.getMarkerPairSet().cloneAndAppend(osim.MarkerPair(a, b))
    bs = osim.BodyScale()
    bs.setName(body)
    axes = osim.ArrayStr()
    for ax in ("X", "Y", "Z"):
        axes.append(ax)
    bs.setAxisNames(axes)
    meas.getBodyScaleSet().cloneAndAppend(bs)
    return meas


def _auto_tool(osim, model: OsimModel, trial_markers: set[str]):
    """A ScaleTool with one measurement per body: all pairs of the body's markers present in the
    trial, scaling the body uniformly (X Y Z); the marker placer tracks every such marker."""
    tool = osim.ScaleTool()
    ms = tool.getModelScaler()
    ms.setApply(True)
    order = osim.ArrayStr()
    order.append("measurements")
    ms.setScalingOrder(order)
    by_body: dict[str, list[str]] = {}
    for mk in model.markers:
        if mk.name in trial_markers:
            by_body.setdefault(mk.body, []).append(mk.name)
    unscaled = []
    for body in model.body_names:
        names = by_body.get(body, [])
        if len(names) < 2:
            unscaled.append(body)
            continue
        ms.addMeasurement(uniform_measurement(osim, body, itertools.islice(itertools.combinations(names, 2), 10)))
    if unscaled:
        warnings.warn(f"scaling without a setup: bodies with fewer than 2 trial markers keep their size: "
                      f"{unscaled}", DataQualityWarning, stacklevel=3)
    mp = tool.getMarkerPlacer()
    mp.setApply(True)
    tasks = mp.getIKTaskSet()
    for mk in model.markers:
        if mk.name in trial_markers:
            task = osim.IKMarkerTask()
            task.setName(mk.name)
            task.setApply(True)
            task.setWeight(1.0)
            tasks.cloneAndAppend(task)
    return tool


def scale_model(model, static, *, setup=None, mass: float | None = None, out_path,
                lab_to_opensim="auto", time_range: tuple[float, float] | None = None,
                preserve_mass_distribution: bool | None = None) -> tuple[Path, ScaleReport]:
    """Scale a generic model to a subject with OpenSim's ModelScaler and MarkerPlacer.

    Parameters
    ----------
    model : OsimModel or path
        The generic model. The setup's ``GenericModelMaker/model_file`` is ignored; its
        ``marker_set_file`` (relative to the setup) is added to the model when given.
    static : Trial, TimeSeries or path (.trc, .c3d)
        The static trial, m.
    setup : path, optional
        An OpenSim ScaleTool setup XML (measurement set with marker pairs, scale set, marker
        placer tasks, time ranges, subject mass). Without one, every body with at least two trial
        markers is scaled uniformly from all pairs of its markers, and every matched marker is
        placed with weight 1 (see docs/model_layer.md).
    mass : float, optional, kg
        Subject mass; overrides the setup's. None and no setup: the generic mass is kept.
    out_path : path
        The scaled ``.osim`` to write (atomically).
    lab_to_opensim : {"auto", "z-up", "y-up"} or ndarray of shape (3, 3)
        Rotation of the static markers into OpenSim's frame.
    time_range : (float, float), optional, s
        Frames of the static trial to average; default the setup's, else the whole trial.
    preserve_mass_distribution : bool, optional
        Default: the setup's (True without a setup).

    Returns
    -------
    path : pathlib.Path
        ``out_path``.
    report : ScaleReport

    Raises
    ------
    ModelError
        A marker pair of the measurement set is absent from the static trial, or OpenSim fails.
    """
    osim = import_opensim()
    m = as_model(model)
    out_path = Path(out_path)
    if not out_path.parent.is_dir():
        raise FileNotFoundError(f"{out_path}: output folder {out_path.parent} does not exist")
    if mass is not None and not (isinstance(mass, (int, float)) and mass > 0 and math.isfinite(mass)):
        raise ValueError(f"mass must be a positive number of kg, got {mass!r}")
    ts, rot, record = load_markers(static, lab_to_opensim)
    trial_markers = {x for x in ts.labels if not np.isnan(ts.channel(x)).all()}

    if setup is not None:
        setup = check_opensim_xml(setup, "ScaleTool setup file")
        if not any(True for _ in ET.parse(setup).getroot().iter("ScaleTool")):
            raise InputFileError(setup, "holds no <ScaleTool> element; expected an OpenSim ScaleTool setup")
        try:
            with quiet_opensim(osim):
                tool = osim.ScaleTool(str(setup))
        except Exception as exc:
            raise InputFileError(setup, f"OpenSim cannot read this ScaleTool setup: {opensim_message(exc)}") from None
        setup_dir = setup.resolve().parent
        for meas, pairs in _pairs_in_setup(setup):
            absent = sorted({x for pair in pairs for x in pair} - trial_markers)
            if absent:
                raise ModelError(f"{setup}: measurement {meas!r} uses markers absent from the static trial "
                                 f"{record['source']!r}: {absent}")
    else:
        tool = None

    with tempfile.TemporaryDirectory(prefix="myoforce_scale_") as tmp:
        tmpdir = Path(tmp)
        generic = m.fresh(initialize=False)
        marker_set_path = None
        if tool is not None:
            marker_file = tool.getGenericModelMaker().getMarkerSetFileName()
            if marker_file and marker_file != "Unassigned":
                mpath = Path(marker_file) if Path(marker_file).is_absolute() else setup_dir / marker_file
                if not mpath.exists() and not mpath.is_symlink():
                    raise InputFileError(setup, f"marker_set_file {marker_file!r} not found at {mpath}")
                check_opensim_xml(mpath, "marker set file")
                try:
                    with quiet_opensim(osim):
                        marker_set = osim.MarkerSet(str(mpath))
                except Exception as exc:
                    raise InputFileError(mpath, f"OpenSim cannot read this MarkerSet: {opensim_message(exc)}") from None
                if marker_set.getSize() == 0:
                    raise InputFileError(mpath, f"holds no Marker (the marker_set_file of setup {setup}); expected "
                                                "an OpenSim MarkerSet")
                with quiet_opensim(osim):
                    generic.updateMarkerSet(marker_set)
                marker_set_path = mpath
        with quiet_opensim(osim):
            generic.initSystem()
        model_markers = {generic.getMarkerSet().get(i).getName() for i in range(generic.getMarkerSet().getSize())}
        matched = model_markers & trial_markers
        if len(matched) < 3:
            raise ModelError(
                f"only {len(matched)} marker(s) of model {m.label!r} (after the setup's marker set) are in the "
                f"static trial {record['source']!r}; scaling needs markers on the model (give a setup with a "
                f"marker_set_file) named as in the trial. Model markers: {sorted(model_markers)[:15]}; "
                f"trial markers: {sorted(trial_markers)[:15]}")
        if tool is None:
            tool = _auto_tool(osim, _Described(generic, model_markers, m), trial_markers)
        if ts.n_frames == 1:
            # OpenSim's ModelScaler/MarkerPlacer average markers over a non-empty time interval; a
            # single-frame static is repeated 10 ms later, which leaves that average unchanged
            ts = ts.with_values(np.concatenate([ts.values, ts.values]),
                                time=np.array([ts.time[0], ts.time[0] + 0.01]))
            record["single_frame_repeated"] = True
        trc = tmpdir / "static.trc"
        osim.TRCFileAdapter.write(markers_to_table(ts), str(trc))

        ms, mp = tool.getModelScaler(), tool.getMarkerPlacer()
        t_data = (float(ts.time[0]), float(ts.time[-1]))
        tr = time_range
        if tr is None and setup is not None:
            r = ms.getTimeRange()
            tr = (float(r.get(0)), float(r.get(1)))
        if tr is None or not (tr[0] < tr[1]):
            tr = t_data
        tr = (max(tr[0], t_data[0]), min(tr[1], t_data[1]))
        if not tr[0] <= tr[1]:
            raise ValueError(f"time_range does not overlap the static trial ({t_data[0]}-{t_data[1]} s)")
        arr = osim.ArrayDouble()
        arr.append(tr[0])
        arr.append(tr[1])
        subject_mass = mass if mass is not None else (tool.getSubjectMass() if setup is not None else -1.0)
        if preserve_mass_distribution is not None:
            ms.setPreserveMassDist(bool(preserve_mass_distribution))
        elif setup is None:
            ms.setPreserveMassDist(True)
        # OpenSim prefixes every file name with the subject folder: work in tmpdir, relative names
        subject_dir = str(tmpdir) + "/"
        ms.setMarkerFileName(trc.name)
        ms.setTimeRange(arr)
        ms.setOutputModelFileName("Unassigned")
        scale_file = tmpdir / "scale_set.xml"
        ms.setOutputScaleFileName(scale_file.name)
        mp.setMarkerFileName(trc.name)
        mp.setTimeRange(arr)
        placed = tmpdir / "scaled.osim"
        mp.setOutputModelFileName(placed.name)
        pose_file = tmpdir / "static_pose.mot"
        mp.setOutputMotionFileName(pose_file.name)
        mp.setOutputMarkerFileName("Unassigned")
        coord_file = mp.getCoordinateFileName()
        if setup is not None and coord_file.strip() and coord_file.strip() != "Unassigned":
            src = Path(coord_file.strip())
            src = src if src.is_absolute() else setup.resolve().parent / src
            if not src.exists() and not src.is_symlink():
                raise InputFileError(setup, f"MarkerPlacer coordinate_file {coord_file!r} not found at {src}")
            from ..io.sto import read_sto

            read_sto(src)  # a regular, bounded file on a sane grid before OpenSim's Storage reads it
            (tmpdir / src.name).write_bytes(src.read_bytes())  # OpenSim reads it from the subject folder
            mp.setCoordinateFileName(src.name)

        task_markers = []
        tasks = mp.getIKTaskSet()
        for i in range(tasks.getSize()):
            t = tasks.get(i)
            if t.getApply() and t.getWeight() > 0 and osim.IKMarkerTask.safeDownCast(t) is not None:
                task_markers.append(t.getName())
        missing = tuple(sorted(x for x in task_markers if x in model_markers and x not in trial_markers))
        if missing:
            warnings.warn(f"{len(missing)} marker-placer marker(s) absent from the static trial "
                          f"{record['source']!r} are left out: {list(missing)}", DataQualityWarning, stacklevel=2)
        where = f"{setup}: " if setup is not None else ""
        if marker_set_path is not None:
            where = f"{where}(marker set {marker_set_path}) "
        if not (math.isfinite(float(subject_mass)) and (float(subject_mass) > 0 or float(subject_mass) == -1.0)):
            raise InputFileError(setup, f"subject mass {float(subject_mass)!r} kg; expected a positive mass")
        with quiet_opensim(osim):
            try:
                ok = ms.getApply() and ms.processModel(generic, subject_dir, float(subject_mass))
            except Exception as exc:  # OpenSim's multi-line RuntimeError
                raise ModelError(f"{where}OpenSim's ModelScaler failed on model {m.label!r} with static "
                                 f"{record['source']!r}: {opensim_message(exc)}") from None
            if ms.getApply() and not ok:
                raise ModelError(f"{where}OpenSim's ModelScaler failed on model {m.label!r} with static "
                                 f"{record['source']!r}")
            generic.initSystem()
            before = osim.Model(generic)
            before.initSystem()
            if mp.getApply():
                try:
                    ok = mp.processModel(generic, subject_dir)
                except Exception as exc:
                    raise ModelError(f"{where}OpenSim's MarkerPlacer failed on model {m.label!r} with static "
                                     f"{record['source']!r}: {opensim_message(exc)}") from None
                if not ok:
                    raise ModelError(f"{where}OpenSim's MarkerPlacer failed on model {m.label!r}")
            else:
                generic.printToXML(str(placed))
        if not placed.is_file():
            generic.printToXML(str(placed))
        factors = _read_scale_set(osim, scale_file) if scale_file.is_file() else {}
        factors = {b: f for b, f in factors.items() if b in m.body_names}  # not ground, *_offset frames
        pose = _static_pose(osim, mp, before)
        errors = _marker_errors(osim, before, pose, ts.between(*tr), [x for x in task_markers
                                                                      if x in model_markers and x in trial_markers])
        text = placed.read_text()
        with atomic_write(out_path) as fh:
            fh.write(text)
    scaled_mass = float(sum(before.getBodySet().get(i).getMass() for i in range(before.getBodySet().getSize())))
    vals = np.array(list(errors.values())) if errors else np.array([np.nan])
    worst = max(errors, key=errors.get) if errors else ""
    step = ProvenanceStep("scale_model", {
        "engine": "opensim.ModelScaler + opensim.MarkerPlacer", "generic_model": str(m.path),
        "setup": str(setup) if setup is not None else "automatic (all marker pairs per body)",
        "static": record["source"], "lab_to_opensim": rot.tolist(), "time_range": list(tr),
        "subject_mass": float(subject_mass), "output": str(out_path)})
    report = ScaleReport(factors, errors, float(np.sqrt(np.mean(vals ** 2))), float(np.max(vals)), worst,
                         pose, scaled_mass, missing, (step,))
    return out_path, report


class _Described:
    """Minimal view of a model with markers added from a marker-set file (for _auto_tool)."""

    def __init__(self, om, marker_names, base: OsimModel):
        from .osim import MarkerInfo
        ms = om.getMarkerSet()
        self.markers = tuple(MarkerInfo(ms.get(i).getName(), ms.get(i).getParentFrameName().rsplit("/", 1)[-1],
                                        (0.0, 0.0, 0.0)) for i in range(ms.getSize()))
        self.body_names = base.body_names


def _read_scale_set(osim, path: Path) -> dict[str, np.ndarray]:
    out = {}
    ss = osim.ScaleSet(str(path))
    for i in range(ss.getSize()):
        s = ss.get(i)
        v = s.getScaleFactors()
        out[s.getSegmentName()] = np.array([v.get(0), v.get(1), v.get(2)])
    return out


def _static_pose(osim, mp, model) -> dict[str, float]:
    """Coordinates of the marker placer's static pose (last row of its output storage)."""
    sto = mp.getOutputStorage()
    labels = sto.getColumnLabels()
    names = [labels.get(i) for i in range(labels.getSize())]
    row = sto.getStateVector(sto.getSize() - 1).getData()
    values = {}
    for k in range(row.getSize()):
        label = names[k + 1]
        if label.startswith("/jointset/"):  # states labels /jointset/<joint>/<coordinate>/value
            parts = label.split("/")
            if parts[-1] != "value":
                continue
            label = parts[-2]
        values[label] = row.get(k)
    degrees = sto.isInDegrees()
    cs = model.getCoordinateSet()
    pose = {}
    for i in range(cs.getSize()):
        c = cs.get(i)
        if c.getName() in values:
            v = values[c.getName()]
            if degrees and c.getMotionType() == 1:
                v = math.radians(v)
            pose[c.getName()] = float(v)
    return pose


def _marker_errors(osim, model, pose: Mapping[str, float], markers, names) -> dict[str, float]:
    state = model.initSystem()
    cs = model.getCoordinateSet()
    for name, v in pose.items():
        cs.get(name).setValue(state, v, False)
    model.realizePosition(state)
    mean = np.nanmean(markers.values, axis=0)
    out = {}
    for name in names:
        p = model.getMarkerSet().get(name).getLocationInGround(state)
        e = mean[markers.index(name)]
        out[name] = float(np.linalg.norm(np.array([p.get(0), p.get(1), p.get(2)]) - e))
    return out
