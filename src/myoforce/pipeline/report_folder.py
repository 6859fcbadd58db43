"""``myoforce report DIR``: the report of a folder of stage outputs, built like the report of ``myoforce run``.

**Discovery** (docs/report.md, "myoforce report DIR"). Every ``.sto``/``.mot`` directly in ``DIR`` is
recognised by its contents, not its file name (the stage commands write wherever ``--out`` says):

==================  ===============================================================================
kind                recognised by
==================  ===============================================================================
kinematics          table name ``Coordinates`` (``myoforce ik``, ``myoforce run``, OpenSim's IK tool)
moments             table name ``inverse_dynamics`` or ``Inverse Dynamics Generalized Forces``
                    (``myoforce run``, ``myoforce id``, OpenSim's ID tool)
EMG envelopes       table name starting ``emg envelopes`` (``myoforce emg``, ``myoforce run``)
marker errors       table name ``Marker errors (m)`` (``myoforce ik``)
contact forces      columns ``<joint>_on_<body>_in_<frame>_fx`` (``myoforce contact``, OpenSim
                    JointReaction); in a solution folder, its ``contact_forces.sto``
solution            a folder (``DIR`` itself or a sub-folder) holding ``solution.json``,
                    ``activations.sto`` and ``forces.sto`` (``pipeline.outputs.write_solution``:
                    ``myoforce solve``, each method of ``myoforce run``)
==================  ===============================================================================

Two files of one kind are an error naming both (choose one with the matching option). A file of no
kind is listed in the report's provenance as ignored. **At least one** of them is needed; each
section of the report is drawn from what is there.

Besides the files: the model (``--model``, else the ``model`` of a ``solution.json``'s inputs, else
a run's ``metrics.json``) gives the muscles, the legs, the moment arms of the muscle moments and
the plate-to-foot assignment; the events come from ``--trial`` (a C3D: its events and plates), or
``--grf`` (+ ``--external-loads``), else from a run's ``metrics.json``; the body mass from
``--mass``, else the C3D, a run's ``metrics.json``, the model profile, the model. A top-level
contact file belongs to the only solution (with several, to none: it is drawn as ``contact``).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..data import Events, JointMoments, ProvenanceStep, TimeSeries, Trial
from ..errors import InputFileError
from ..io.files import read_input_bytes
from .config import GRAVITY, RunConfig

__all__ = ["FolderFiles", "discover", "run_report", "read_solution_folder", "read_contact_loads"]

_CONTACT_COLUMN = re.compile(r"^(?P<joint>.+)_on_(?P<body>.+)_in_(?P<frame>.+)_fx$")
_NAMES = {"kinematics": ("coordinates",), "moments": ("inverse_dynamics", "inverse dynamics generalized forces"),
          "marker_errors": ("marker errors (m)", "marker_errors")}


@dataclass
class FolderFiles:
    """What :func:`discover` found in a folder (paths), and the files it ignored (with why)."""

    folder: Path
    kinematics: Path | None = None
    moments: Path | None = None
    emg: Path | None = None
    marker_errors: Path | None = None
    contact: Path | None = None
    solutions: list[Path] = field(default_factory=list)
    metrics: Path | None = None
    ignored: list[tuple[str, str]] = field(default_factory=list)

    def as_dict(self) -> dict:
        s = lambda p: None if p is None else str(p)  # noqa: E731
        return {"folder": str(self.folder), "kinematics": s(self.kinematics), "moments": s(self.moments),
                "emg": s(self.emg), "marker_errors": s(self.marker_errors), "contact": s(self.contact),
                "solutions": [str(p) for p in self.solutions], "metrics": s(self.metrics),
                "ignored": [{"file": f, "why": w} for f, w in self.ignored]}


def _read_json(path: Path):
    """The JSON content of an output file read back (regular file, bounded size); InputFileError
    naming it when it is not JSON."""
    try:
        return json.loads(read_input_bytes(path, "JSON file"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputFileError(path, f"cannot read ({exc})") from None


def _kind(path: Path) -> tuple[str | None, str]:
    from ..io.sto import read_sto_header

    try:
        head = read_sto_header(path)
    except InputFileError as exc:
        return None, f"not an OpenSim table ({exc})"
    name = str(head.get("name", "")).strip().lower()
    if any(_CONTACT_COLUMN.match(x) for x in head["labels"][1:]):
        return "contact", ""
    for kind, names in _NAMES.items():
        if name in names:
            return kind, ""
    if name.startswith("emg envelopes") or name.endswith("envelope"):
        return "emg", ""
    return None, f"table {name!r} is none of the kinds a report reads"


def _is_solution(folder: Path) -> bool:
    return all((folder / f).is_file() for f in ("solution.json", "activations.sto", "forces.sto"))


def discover(folder, *, kinematics=None, moments=None, emg=None) -> FolderFiles:
    """The stage outputs of ``folder`` (module docstring); the given paths replace what is found.

    Raises
    ------
    InputFileError
        ``folder`` is not a folder; two files of one kind; nothing to report.
    """
    d = Path(folder)
    if not d.is_dir():
        raise InputFileError(d, "not a folder (myoforce report DIR takes the folder of stage outputs)")
    found = FolderFiles(d)
    given = {"kinematics": kinematics, "moments": moments, "emg": emg}
    seen: dict[str, list[Path]] = {}
    for p in sorted(d.iterdir()):
        if p.is_file() and p.suffix.lower() in (".sto", ".mot"):
            kind, why = _kind(p)
            if kind is None:
                found.ignored.append((p.name, why))
            elif given.get(kind) is None:
                seen.setdefault(kind, []).append(p)
        elif p.is_dir() and _is_solution(p):
            found.solutions.append(p)
    if _is_solution(d):
        found.solutions.insert(0, d)
    for kind, paths in seen.items():
        if len(paths) > 1:
            option = {"kinematics": "--kinematics", "moments": "--moments", "emg": "--emg"}.get(kind, "")
            raise InputFileError(d, f"{len(paths)} {kind} files: {', '.join(p.name for p in paths)}; keep one"
                                    + (f" or choose with {option}" if option else ""))
        setattr(found, kind, paths[0])
    for kind, p in given.items():
        if p is not None:
            if not Path(p).is_file():
                raise InputFileError(p, f"{kind} file not found")
            setattr(found, kind, Path(p))
    if (d / "metrics.json").is_file():
        found.metrics = d / "metrics.json"
    if not (found.kinematics or found.moments or found.emg or found.contact or found.solutions):
        raise InputFileError(d, "nothing to report: no kinematics, inverse-dynamics moments, EMG envelopes, "
                                "contact forces or solution folder (solution.json + activations.sto + forces.sto)")
    return found


# --------------------------------------------------------------------------- readers
def read_contact_loads(path, body_weight: float | None = None):
    """A joint reaction loads file (``<joint>_on_<body>_in_<frame>_{f,m,p}{x,y,z}``) as ContactForces."""
    from ..contact import ContactForces
    from ..io.sto import read_sto

    ts = read_sto(path, rotational=())
    joints, bodies, frames, cols = [], [], [], []
    for lab in ts.labels:
        m = _CONTACT_COLUMN.match(lab)
        if m:
            root = lab[:-3]
            joints.append(m["joint"]), bodies.append(m["body"]), frames.append(m["frame"])
            cols += [f"{root}_{k}{a}" for k in "fmp" for a in "xyz"]
    missing = [c for c in cols if c not in ts.labels]
    if missing:
        raise InputFileError(path, f"joint reaction columns missing: {missing[:6]}")
    frame = "ground" if all(f == "ground" for f in frames) else "child"
    return ContactForces(ts.select(cols), tuple(joints), tuple(bodies), tuple(frames), frame,
                         float(body_weight) if body_weight else 1.0)


def read_solution_folder(folder, *, model=None):
    """A solution folder (``pipeline.outputs.write_solution``) as a MuscleSolution.

    Muscles are the model's (or, without a model, every column not an actuator of solution.json's
    problem and not named ``*_reserve``); the actuators' generalized forces become the reserve
    moments of their coordinate (``<coordinate>_reserve``, or a model CoordinateActuator's coordinate).
    The constraint violation is not stored in the folder: it is NaN.
    """
    from ..io.sto import read_sto
    from ..solvers.solution import MuscleSolution

    d = Path(folder)
    info = _read_json(d / "solution.json")
    act = read_sto(d / "activations.sto", rotational=())
    frc = read_sto(d / "forces.sto", rotational=())
    actuators = {a for v in (info.get("problem") or {}).get("actuators", {}).values() for a in v}
    coord_of = {}
    if model is not None:
        muscles = [x for x in act.labels if x in set(model.muscle_names)]
        from ..backends import import_opensim

        osim = import_opensim()
        acts = model.opensim_model.getActuators()
        for i in range(acts.getSize()):
            a = acts.get(i)
            if a.getConcreteClassName() == "CoordinateActuator":
                coord_of[a.getName()] = osim.CoordinateActuator.safeDownCast(a).get_coordinate()
    else:
        muscles = [x for x in act.labels if x not in actuators and not x.endswith("_reserve")]
    for lab in frc.labels:
        if lab.endswith("_reserve") and lab not in coord_of:
            coord_of[lab] = lab[: -len("_reserve")]
    others = [x for x in frc.labels if x not in muscles]
    coords = list(dict.fromkeys(coord_of[x] for x in others if x in coord_of))
    res = np.zeros((frc.n_frames, len(coords)))
    units = []
    for j, c in enumerate(coords):
        for x in others:
            if coord_of.get(x) == c:
                res[:, j] += frc.channel(x)
        units.append(next(frc.unit(x) for x in others if coord_of.get(x) == c))
    n = act.n_frames
    success = np.asarray(info.get("success", [True] * n), dtype=bool)
    status = np.asarray(info.get("status", [0] * n), dtype=int)
    objective = np.asarray([np.nan if x is None else x for x in info.get("objective", [None] * n)], dtype=float)
    if success.shape[0] != n:
        raise InputFileError(d / "solution.json", f"{success.shape[0]} frames, activations.sto has {n}")
    rm = TimeSeries(act.time, res, coords, units or "N*m", name="reserve moments")
    ctl = act.select([x for x in act.labels if x not in muscles]) if len(muscles) < act.n_channels else None
    af = frc.select(others) if others else None
    return MuscleSolution(
        excitations=act.select(muscles), activations=act.select(muscles), forces=frc.select(muscles),
        reserve_moments=rm, actuator_controls=ctl, actuator_forces=af,
        constraint_violation=rm.with_values(np.full(res.shape, np.nan)), success=success, status=status,
        message=str(info.get("message", "")), objective=objective, solver=str(info.get("method", d.name)),
        options=info.get("options", {}), timing=info.get("timing_s", {}), coordinates=tuple(info.get("coordinates", ())),
        dropped=tuple(info.get("dropped_coordinates", ())))


def _provenance_json(path: Path | None) -> list[dict]:
    if path is None:
        return []
    p = path.with_name(path.name + ".provenance.json")
    try:
        return json.loads(p.read_text(encoding="utf-8")) if p.is_file() else []
    except (OSError, json.JSONDecodeError):
        return []


def _model_path(model, files: FolderFiles, run_metrics: dict) -> str | None:
    if model is not None:
        return str(model)
    for s in files.solutions:
        try:
            m = json.loads((s / "solution.json").read_text(encoding="utf-8")).get("inputs", {}).get("model")
        except (OSError, json.JSONDecodeError):
            m = None
        if m and Path(m).is_file():
            return str(m)
    m = run_metrics.get("model")
    return str(m) if m and Path(str(m)).is_file() else None


def _on_grid(ts: TimeSeries, time: np.ndarray) -> TimeSeries:
    if ts.time.shape == time.shape and np.allclose(ts.time, time, atol=1e-9, rtol=0):
        return ts
    if time[0] < ts.time[0] - 1e-6 or time[-1] > ts.time[-1] + 1e-6:
        keep = (time >= ts.time[0] - 1e-6) & (time <= ts.time[-1] + 1e-6)
        time = time[keep]
    vals = np.column_stack([np.interp(time, ts.time, ts.values[:, j]) for j in range(ts.n_channels)])
    return ts.with_values(vals, time=time)


# --------------------------------------------------------------------------- the workflow
def run_report(folder, *, out=None, model=None, trial=None, grf=None, external_loads=None, side=None,
               mass: float | None = None, kinematics=None, moments=None, emg=None,
               config: RunConfig | None = None, overwrite: bool = False):
    """Build the report of a folder of stage outputs (module docstring) and write it.

    Parameters
    ----------
    folder : str or os.PathLike
    out : str or os.PathLike, optional
        The report (default ``folder/report.html``); its numbers go to ``<out stem>_metrics.json``
        beside it (``metrics.json`` of a run folder is never overwritten).
    model : str or os.PathLike, optional
        The ``.osim`` model (default: the one the folder's solutions or run name, when it exists).
    trial : str or os.PathLike, optional
        A C3D (events, force plates, subject mass) of the trial.
    grf, external_loads : str or os.PathLike, optional
        A GRF ``.mot``/``.sto`` (and its ExternalLoads XML): gait events from the vertical force per foot.
    side : {"r", "l", "both", "auto"}, optional
    mass : float, optional, kg
    kinematics, moments, emg : str or os.PathLike, optional
        Files to use instead of what discovery finds.
    config : RunConfig, optional
        Metric settings (``max_lag_s``, ``onoff_threshold``) and the EMG mapping.
    overwrite : bool
        Replace an existing report file.

    Returns
    -------
    (Path, ReportContent)
        The report written and its content.
    """
    from ..io.c3d import read_c3d
    from ..io.sto import read_sto
    from ..report.html import write_report
    from .cycles import model_sides
    from .flags import partial_body_reason
    from .gait_events import peak_ground_reaction, run_events
    from .metrics import compute_metrics
    from .outputs import jsonable, write_json
    from .problem import moment_coordinates
    from .report import MethodData, ReportInputs, build_content
    from .results import ContactResult, MethodResult
    from .run import versions

    config = config or RunConfig()
    if side is not None:
        config = config.replace(side=side)
    files = discover(folder, kinematics=kinematics, moments=moments, emg=emg)
    out = Path(out) if out is not None else files.folder / "report.html"
    if out.exists() and not overwrite:
        raise FileExistsError(f"{out} exists; pass --overwrite to replace it, or --out another file")
    if out.suffix.lower() not in (".html", ".htm"):
        raise ValueError(f"{out}: the report is an .html file")
    metrics_out = out.with_name(out.stem + "_metrics.json")
    run_metrics = _read_json(files.metrics) if files.metrics else {}
    steps = [ProvenanceStep("report_folder", files.as_dict())]
    notes: list[str] = []
    model_path = _model_path(model, files, run_metrics)
    m = profile = None
    if model_path is not None:
        from ..model.osim import load_model
        from ..model.profile import read_model_profile

        m = load_model(model_path)
        profile = read_model_profile(model_path)
        steps.append(ProvenanceStep("model", {"path": model_path, "muscles": len(m.muscle_names)}))
    else:
        notes.append("No model (give --model): muscles' moments are not drawn, the legs are taken from the muscle "
                     "names, and gait events need --trial or --grf with --external-loads.")
    # ------------------------------------------------------------------ tables
    kin_ts = None
    if files.kinematics is not None:
        if m is not None:
            from ..model.id import read_kinematics

            kin_ts = read_kinematics(files.kinematics, m, missing_coordinates="default").coordinates
        else:
            kin_ts = read_sto(files.kinematics)
    mom_ts = None
    if files.moments is not None:
        raw = read_sto(files.moments, rotational=())
        mom_ts = raw.with_values(raw.values, labels=moment_coordinates(raw))
    marker_errors = read_sto(files.marker_errors, rotational=()) if files.marker_errors is not None else None
    # ------------------------------------------------------------------ trial, events, body mass
    c3d = read_c3d(trial) if trial is not None and Path(trial).suffix.lower() == ".c3d" else None
    body_mass, how = None, ""
    if mass is not None:
        body_mass, how = float(mass), "given (--mass)"
    elif c3d is not None and c3d.subject.mass:
        body_mass, how = float(c3d.subject.mass), f"the subject mass of {trial}"
    elif run_metrics.get("settings", {}).get("body_weight_N"):
        body_mass, how = float(run_metrics["settings"]["body_weight_N"]) / GRAVITY, "the run's metrics.json"
    elif m is not None:
        stated = profile.body_mass(m.mass) if profile is not None else None
        body_mass, how = (stated[0], "the model profile") if stated else (float(m.mass), "the model's mass")
    if body_mass is None:
        notes.append("Body mass unknown (give --mass): moments are in N·m, contact forces in N.")
    else:
        notes.append(f"Body mass {body_mass:.1f} kg ({how}).")
    body_weight = None if body_mass is None else body_mass * GRAVITY
    events = Events()
    grf_source = None
    if c3d is not None or grf is not None:
        grf_source = (c3d if grf is None else grf) if c3d is not None else str(grf)
        record = _id_record(files, m, kin_ts, grf_source, external_loads)
        if record is not None and record.get("mode") == "automatic":
            steps.append(ProvenanceStep("plate_assignment", {
                "function": "myoforce.model.external_loads.assign_plates (on the kinematics file)", **record}))
        events, step = run_events(c3d if c3d is not None else Trial(source=str(grf)), grf_source,
                                  external_loads=external_loads, loads_record=record)
        steps.append(step)
    elif run_metrics.get("events"):
        ev = run_metrics["events"]
        events = Events([e["time_s"] for e in ev], [e["label"] for e in ev], [e["side"] for e in ev],
                        [e.get("source", "run") for e in ev])
        steps.append(ProvenanceStep("gait_events", {"source": f"the events of the run ({files.metrics})"}))
    else:
        steps.append(ProvenanceStep("gait_events", {"source": "none (give --trial T.c3d or --grf GRF.mot)"}))
        notes.append("No gait events (give --trial T.c3d, or --grf with --external-loads): no stance shading and no "
                     "gait-cycle plots.")
    # ------------------------------------------------------------------ solutions
    results, datas = [], []
    geometry_cache = {}
    for sdir in files.solutions:
        sol = read_solution_folder(sdir, model=m)
        seconds = float(sol.timing.get("total", sol.timing.get("solve", 0.0)) or 0.0)
        n_ok = int(np.count_nonzero(sol.success))
        status = "ok" if n_ok == sol.n_frames else ("partial" if n_ok else "failed")
        cpath = sdir / "contact_forces.sto"
        if not cpath.is_file() and files.contact is not None and len(files.solutions) == 1:
            cpath = files.contact
        contact = None
        if cpath.is_file():
            cf = read_contact_loads(cpath, body_weight)
            contact = ContactResult("ok", f"from {cpath}", cf, body_weight)
        res = MethodResult(sol.solver, status, sol.message, seconds, sol, contact)
        results.append(res)
        tau = None
        if m is not None and kin_ts is not None and mom_ts is not None:
            key = tuple(np.round(sol.time, 9))
            if key not in geometry_cache:
                geometry_cache[key] = _geometry(m, kin_ts, mom_ts, sol.time)
            geo = geometry_cache[key]
            if geo is not None:
                tau = sol.muscle_moments(geo, [mom_ts.unit(c) if c in mom_ts.labels else "N*m" for c in geo.coordinates])
        datas.append(MethodData(sol.solver, status, sol.message, seconds, sol.activations, sol.success, tau,
                                sol.reserve_moments, None if contact is None else "ok",
                                None if contact is None else contact.message,
                                None if contact is None else contact.contact.time,
                                {} if contact is None else contact.contact.resultants))
    if files.contact is not None and len(files.solutions) != 1:
        cf = read_contact_loads(files.contact, body_weight)
        results.append(MethodResult("contact", "ok", f"from {files.contact}", 0.0, None,
                                    ContactResult("ok", f"from {files.contact}", cf, body_weight)))
        datas.append(MethodData("contact", "ok", f"from {files.contact}", 0.0, contact_status="ok",
                                contact_time=cf.time, contact_resultants=cf.resultants))
    # ------------------------------------------------------------------ EMG
    emg_ts = None
    if files.emg is not None:
        raw = read_sto(files.emg, rotational=())
        emg_ts = _emg_on_muscles(raw, m, profile, config, results, kin_ts)
    grid_geo = next(iter(geometry_cache.values()), None)
    metrics = compute_metrics(results, emg_ts, grid_geo, None if mom_ts is None else JointMoments(mom_ts),
                              config, body_weight)
    metrics.update({"trial": str(trial or grf or files.folder), "model": model_path, "inputs": files.as_dict(),
                    "events": [{"time_s": float(t), "label": lab, "side": c, "source": s}
                               for t, lab, c, s in zip(events.times, events.labels, events.contexts, events.sources)],
                    "config": config.as_dict(), "versions": versions(), "notes": notes,
                    "provenance": [jsonable(s.as_dict()) for s in steps]})
    legs = model_sides(m.body_names if m is not None else (),
                       m.muscle_names if m is not None else [x for d in datas if d.activations is not None
                                                            for x in d.activations.labels])
    residual_forces = None
    if mom_ts is not None:
        base = [c for c in mom_ts.labels if re.match(r"^pelvis_t[xyz]$", c)]
        if m is not None:
            from ..model.osim import floating_base_coordinates

            base = [c for c in floating_base_coordinates(m.opensim_model) if c in mom_ts.labels and mom_ts.unit(c) == "N"]
        residual_forces = mom_ts.select(base) if base else None
    inputs = ReportInputs(
        trial_source=str(trial or grf or files.folder), model_path=model_path or "(no model)", events=events,
        legs=legs, side=config.side, kinematics=kin_ts, moments=mom_ts,
        coordinates=tuple(grid_geo.coordinates) if grid_geo is not None else (),
        emg=emg_ts, methods=tuple(datas), body_weight=body_weight, mass=body_mass, metrics=metrics,
        notes=tuple(notes), marker_errors=marker_errors, residual_forces=residual_forces,
        peak_grf=peak_ground_reaction(grf_source) if grf_source is not None else None,
        partial_body=partial_body_reason(profile) if profile is not None else None,
        onoff_threshold=config.onoff_threshold, origin=f"myoforce report {files.folder}")
    content = build_content(inputs)
    write_json(metrics_out, metrics)
    write_report(out, content)
    _record_in_folder(out.parent, [out, metrics_out])
    return out, content


def _record_in_folder(folder: Path, written) -> None:
    """A report written into a folder claimed by a run (``.myoforce-outputs.json``, pipeline/folders.py)
    becomes that run's: a later ``--overwrite`` of the run removes it with the rest, so that a report
    never outlives the results it was drawn from."""
    from ..io.atomic import atomic_write
    from .folders import RECORD

    record = folder / RECORD
    if not record.is_file():
        return
    try:
        data = json.loads(record.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return  # an unreadable record is the run's problem (claim_folder says so); the report is written
    files = list(data.get("files", []))
    for p in written:
        rel = Path(p).resolve().relative_to(folder.resolve()).as_posix()
        if rel not in files:
            files.append(rel)
    data["files"] = files
    with atomic_write(record) as fh:
        json.dump(data, fh, indent=1, default=str)


def _id_record(files: FolderFiles, model, kin_ts, grf, external_loads) -> dict | None:
    """Which foot each plate contact is on: the ExternalLoads XML, the ``external_loads`` step of the
    moments' provenance file (``myoforce id``), or the automatic assignment on the kinematics."""
    if external_loads is not None:
        return None  # run_events reads the XML
    for s in _provenance_json(files.moments):
        if s.get("step") == "external_loads":
            return dict(s.get("parameters", {}))
    if model is None or kin_ts is None:
        return None
    import warnings

    from ..model.external_loads import assign_plates, plates_from_mot, plates_from_trial

    plates = plates_from_trial(grf) if isinstance(grf, Trial) else plates_from_mot(Path(grf))
    # the assignment only names the foot of a contact no trial event names: its warnings (a plate not
    # applied) are about inverse dynamics, not the report; a contact it leaves unnamed is warned about
    # by run_events ("of unknown foot"). They are kept in the record (the provenance step plate_assignment).
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assignments = assign_plates(model, kin_ts, plates)
    return {"mode": "automatic", "assignments": [a.__dict__ for a in assignments],
            "warnings": [str(w.message) for w in caught]}


def _geometry(m, q: TimeSeries, moments: TimeSeries, time: np.ndarray):
    """Moment arms on the solution's frames (coordinates splined as ``myoforce solve`` evaluates them)."""
    from ..model.tool_kinematics import spline_kinematics
    from .stages import geometry_stage

    if time[0] < q.time[0] - 1e-6 or time[-1] > q.time[-1] + 1e-6:
        return None
    kin = spline_kinematics(q, np.asarray(time))
    return geometry_stage(m, kin, JointMoments(_on_grid(moments, np.asarray(time))))


def _emg_on_muscles(raw: TimeSeries, model, profile, config: RunConfig, results, kin_ts) -> TimeSeries | None:
    """EMG envelopes per model muscle (channel mapping as ``myoforce run``) on the solutions' frames."""
    from .stages import resolve_emg_mapping

    muscles = set(model.muscle_names) if model is not None else {
        x for r in results if r.solution is not None for x in r.solution.activations.labels}
    if profile is None:
        from ..model.profile import ModelProfile

        profile = ModelProfile()
    mapping = resolve_emg_mapping(raw.labels, muscles, config, profile)
    if not mapping:
        return None
    grid = next((r.solution.time for r in results if r.solution is not None), None)
    if grid is None:
        grid = kin_ts.time if kin_ts is not None else raw.time
    labels, cols, units = [], [], []
    for ch, ms in mapping.items():
        for mu in ms:
            if mu not in labels:
                labels.append(mu), cols.append(raw.channel(ch)), units.append(raw.unit(ch))
    # as myoforce run: an envelope is a magnitude, low-pass ringing below 0 is set to 0
    ts = TimeSeries(raw.time, np.maximum(np.column_stack(cols), 0.0), labels, units, name="emg envelopes")
    return _on_grid(ts, np.asarray(grid))
