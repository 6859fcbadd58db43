"""``myoforce run`` and ``myoforce demo``: every stage on one trial, the method comparison and its report.

``run_pipeline`` composes the stages of DESIGN.md §1 (gait events, EMG envelopes, scaling, inverse
kinematics, inverse dynamics, musculotendon geometry, every requested method on the one problem of
:func:`~myoforce.pipeline.problem.build_problem`, joint contact forces, the validation metrics) and
writes (:func:`write_outputs`)::

    DIR/report.html, DIR/metrics.json, DIR/emg_envelopes.sto, DIR/kinematics.sto, DIR/marker_errors.sto (IK),
    DIR/joint_moments.sto, DIR/<method>/{activations,forces,contact_forces}.sto, DIR/<method>/solution.json

Every stage appends a :class:`~myoforce.data.ProvenanceStep`. A method that fails is kept in the
result as *failed* with its message; it never stops the run and is never hidden.
"""

from __future__ import annotations

import json
import platform
import time as _time
from pathlib import Path

import numpy as np

from ..data import Events, Kinematics, ProvenanceStep, TimeSeries
from .config import GRAVITY, RunConfig
from .cycles import choose_sides, model_sides
from .folders import FolderClaim, claim_folder
from .flags import partial_body_reason
from .gait_events import peak_ground_reaction, run_events
from .inputs import trial_inputs
from .metrics import compute_metrics
from .outputs import jsonable, write_json, write_solution
from .problem import ActuatorPolicy, build_problem, check_coordinate_columns
from .progress import Progress
from .results import MethodResult, RunResult
from .stages import (body_mass, contact_stage, dynamics_stage, emg_envelopes, geometry_stage,
                     kinematics_stage, model_frame, muscle_kinematics, scale_stage, solve_method)

__all__ = ["run_pipeline", "run_record", "run_demo", "write_outputs", "versions", "DEMO_ID_NOTE"]


def versions() -> dict[str, str]:
    """Versions of myoforce, Python, OpenSim, NumPy, SciPy, ezc3d, matplotlib (as installed)."""
    from importlib import metadata

    from .. import __version__

    out = {"myoforce": __version__, "python": platform.python_version(), "platform": platform.platform()}
    for pkg in ("opensim", "numpy", "scipy", "ezc3d", "matplotlib"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in name)


def write_outputs(result: RunResult, out: Path, *, report_html: bool = True) -> None:
    """The files of a run (module docstring), each written atomically, the report last (``report_html=False``:
    every file but report.html)."""
    from ..io.sto import write_sto
    from ..report.html import write_report
    from .report import report_content

    out.mkdir(parents=True, exist_ok=True)
    write_sto(out / "kinematics.sto", result.kinematics.coordinates)
    write_sto(out / "joint_moments.sto", result.joint_moments.moments)
    if result.emg is not None:
        write_sto(out / "emg_envelopes.sto", result.emg)
    errors = result.kinematics.marker_errors
    if errors is not None:  # as myoforce ik names them, so that myoforce report DIR finds them
        write_sto(out / "marker_errors.sto", errors.with_values(errors.values, name="Marker errors (m)"))
    for res in result.methods:
        if res.solution is None:
            continue
        d = out / _safe(res.method)
        write_solution(d, res.solution, inputs={"run": str(out), "method": res.method})
        if res.contact is not None and res.contact.forces is not None:
            write_sto(d / "contact_forces.sto", res.contact.forces)
    content = report_content(result)  # adds the gait cycles, EMG on/off and plausibility flags to the metrics
    write_json(out / "metrics.json", result.metrics)
    if report_html:
        write_report(out / "report.html", content)


def run_record(result: RunResult) -> dict:
    """What a run's folder record (:mod:`myoforce.pipeline.folders`) says besides its files."""
    return {"trial": result.metrics["trial"], "model": result.model_path, "methods": list(result.config.methods)}


def run_pipeline(model, trial=None, *, out, markers=None, grf=None, external_loads=None, kinematics=None,
                 static=None, config: RunConfig | None = None, reference_contact=None,
                 id_note: str | None = None, progress: bool | None = True, overwrite: bool = False,
                 ignore_extra_coordinates: bool = False, scaled=None, session=None, report_html: bool = True,
                 claim: FolderClaim | None = None) -> RunResult:
    """Run every stage on one trial and write the report and its files into ``out``.

    Parameters
    ----------
    model : str or os.PathLike
        The ``.osim`` model (generic when ``static`` is given, then scaled first); its profile
        (``<model>.myoforce.toml``, docs/model_profile.md) is applied when present.
    trial : Trial or str or os.PathLike, optional
        The gait trial: a ``.c3d`` (markers, force plates, EMG, events) or ``.trc`` file, or a Trial.
    out : str or os.PathLike
        Output folder (created).
    markers, grf, external_loads, kinematics : optional
        The other input forms (:func:`~myoforce.pipeline.inputs.trial_inputs`): TRC markers, a GRF
        ``.mot``/``.sto`` and its ExternalLoads ``.xml``; given kinematics (a ``.mot``, or a
        Kinematics object: IK is skipped).
    static : str or os.PathLike, optional
        Static trial: scale the model with OpenSim's ScaleTool first.
    config : RunConfig, optional
    reference_contact : str, os.PathLike or TimeSeries, optional
        Measured contact force (N) to compare with (``.sto``/``.mot``).
    id_note : str, optional
        A sentence about the inverse dynamics put in the report (the demo explains its ID).
    progress : bool or None, default True
        A progress bar on stderr over stages and methods (None: when stderr is a terminal).
    overwrite : bool, default False
        ``out`` may hold an earlier run's outputs, which are replaced (exactly the files that run
        wrote, :mod:`myoforce.pipeline.folders`); without it a non-empty ``out`` is refused.
    ignore_extra_coordinates : bool, default False
        Given kinematics with coordinates the model lacks: drop them (warned) instead of refusing the file.
    scaled : (path, ProvenanceStep), optional
        ``model`` already scaled to ``static`` (what :func:`~myoforce.pipeline.stages.scale_stage`
        returned): used instead of scaling again, its step recorded (``myoforce batch`` scales each
        subject once). The profile is still ``model``'s.
    session : ModelSession, optional
        Keeps the loaded model and its geometry set-up between runs in one process
        (:class:`~myoforce.pipeline.session.ModelSession`); None: loaded for this run.
    report_html : bool, default True
        Write report.html (``myoforce batch`` with ``trial_report = false`` writes every other file).
    claim : FolderClaim, optional
        ``out`` already claimed by the caller, who commits it when it has finished the folder, with
        :func:`run_record` and its own entries (``myoforce batch``: the trial's input checksums,
        docs/batch.md); ``overwrite`` is then not used. None: claimed here, committed at the end.

    Returns
    -------
    RunResult
    """
    from ..io.sto import read_sto
    from ..model.id import read_kinematics
    from ..model.muscle_parameters import read_muscle_parameters
    from ..model.osim import load_model
    from ..model.profile import read_model_profile

    config = config or RunConfig()
    out = Path(out)
    own_claim = claim is None
    if own_claim:
        claim = claim_folder(out, "run", overwrite=overwrite)
    bar = Progress(8 + len(config.methods) * 2, "myoforce", enabled=progress)
    seconds: dict[str, float] = {}
    steps: list[ProvenanceStep] = []
    notes: list[str] = [id_note] if id_note else []

    def timed(name, fn, *a, **k):
        t0 = _time.perf_counter()
        try:
            return fn(*a, **k)
        finally:
            seconds[name] = round(_time.perf_counter() - t0, 4)
            bar(name)

    try:
        inputs = timed("read trial", trial_inputs, trial, markers=markers, grf=grf, external_loads=external_loads,
                       kinematics=kinematics)
        trial = inputs.trial
        steps.extend(trial.provenance)
        profile = read_model_profile(model)
        if profile.source:
            steps.append(ProvenanceStep("model_profile", profile.as_dict()))
        trial = model_frame(trial, profile)
        if trial.provenance and trial.provenance[-1].step == "sagittal_plane_frame":
            steps.append(trial.provenance[-1])
        grf_source = trial if inputs.grf is inputs.trial else inputs.grf
        model_path = str(model)
        if scaled is not None:
            model_path, step = str(scaled[0]), scaled[1]
            steps.append(step)
            bar("scale (given)")
        elif static is not None:
            model_path, step = timed("scale", scale_stage, model, static, out, config, trial.subject.mass, profile)
            model_path = str(model_path)
            steps.append(step)
        else:
            bar("scale (skipped)")
        m = session.load_model(model_path) if session is not None else load_model(model_path)
        legs = model_sides(m.body_names, m.muscle_names)
        if config.side not in (None, "auto"):
            choose_sides(config.side, legs, Events(), (0.0, 1.0))  # a side the model has no leg for fails now
        steps.append(ProvenanceStep("model", {"path": model_path, "name": m.name, "muscles": len(m.muscle_names),
                                              "coordinates": len(m.coordinate_names), "mass_kg": m.mass}))
        given = inputs.kinematics
        if given is None:
            raw_kin, kin = timed("inverse kinematics", kinematics_stage, m, trial, config)
        elif isinstance(given, Kinematics):  # given in memory (the demo): used as it is
            raw_kin = kin = given
            bar("kinematics given")
            steps.append(ProvenanceStep("kinematics", {"source": "given (IK skipped)"}))
        else:
            check_coordinate_columns(given, m.coordinate_names, ignore_extra=ignore_extra_coordinates)
            raw_kin = read_kinematics(given, m)
            kin = muscle_kinematics(raw_kin, config)
            bar("kinematics given")
            steps.append(ProvenanceStep("kinematics", {"source": f"{given} (IK skipped)"}))
        id_lowpass = None if isinstance(given, Kinematics) else config.id_lowpass_hz
        moments = timed("inverse dynamics", dynamics_stage, m, raw_kin, grf_source, config,
                        external_loads=inputs.external_loads, lowpass=id_lowpass)
        kin = _crop(kin, moments.time)
        events, step = timed("events", run_events, trial, grf_source, external_loads=inputs.external_loads,
                             moments=moments)
        steps.append(step)
        _add_steps(steps, kin.provenance)       # IK (and the filter of the muscle-stage kinematics)
        _add_steps(steps, moments.provenance)   # ID's own filter, external loads, inverse dynamics
        geo = timed("geometry", geometry_stage, m, kin, moments,
                    loaded=session.geometry_setup(m) if session is not None else None)
        steps.append(ProvenanceStep("musculotendon_geometry", {
            "function": "myoforce.model.geometry.musculotendon_geometry", "muscles": len(geo.muscles),
            "coordinates": list(geo.coordinates)}))
        emg, mapping, step = timed("emg envelopes", emg_envelopes, trial, geo.muscles, kin.time, config, profile)
        steps.append(step)
        if emg is None and trial.emg is not None and "skipped" in step.parameters:
            notes.append(f"No EMG envelopes: {step.parameters['skipped']}.")
        policy = ActuatorPolicy(model_actuators=config.model_actuators, actuators_file=config.actuators_file,
                                reserve_optimal_force=config.reserve_optimal_force)
        problem, report = build_problem(m.opensim_model, kin, moments, geo, read_muscle_parameters(m), emg=emg,
                                        policy=policy, source=inputs.source)
        steps.append(ProvenanceStep("muscle_problem", report.as_dict()))
        mass, why = body_mass(trial, m, profile)
        if why:
            notes.append(why)
        body_weight = float(mass) * GRAVITY
        grf_lowpass = None if isinstance(given, Kinematics) else config.id_lowpass_hz
        results = []
        for method in config.methods:
            res = solve_method(method, problem)
            bar(method)
            steps.append(ProvenanceStep(f"solve {method}", {
                "status": res.status, "seconds": round(res.seconds, 4),
                "options": dict(res.solution.options) if res.solution is not None else {},
                "message": res.message}))
            if res.solution is not None:
                t0 = _time.perf_counter()
                contact = contact_stage(m, kin, res.solution, grf_source, config, body_weight, moments=moments,
                                        external_loads=inputs.external_loads, grf_lowpass=grf_lowpass)
                seconds[f"contact {method}"] = round(_time.perf_counter() - t0, 4)
                res = MethodResult(res.method, res.status, res.message, res.seconds, res.solution, contact)
            bar(f"contact {method}")
            results.append(res)
        contact_status = sorted({r.contact.status for r in results if r.contact is not None})
        steps.append(ProvenanceStep("joint_contact_forces", {
            "function": "myoforce.contact.joint_reaction_forces", "status": contact_status,
            "frame": config.contact_frame, "accelerations": "forward (as OpenSim JointReaction)",
            "joints": "every joint but the floating base's",
            "external_loads": ("the trial's force plates, assigned to the feet as in inverse dynamics"
                               if inputs.external_loads is None else inputs.external_loads),
            "grf_lowpass_hz": grf_lowpass,
            "applied_forces": "muscle forces + the actuators of each solution (per coordinate); inverse-dynamics "
                              "generalized forces on the coordinates the muscles do not track (floating base "
                              "without residuals); 0 for the model's own non-muscle actuators",
            "body_weight_N": body_weight}))
        reference = None
        if reference_contact is not None:
            reference = reference_contact if isinstance(reference_contact, TimeSeries) else read_sto(reference_contact)
            steps.append(ProvenanceStep("reference_contact", {"source": str(getattr(reference_contact, "name", reference_contact))}))
        metrics = timed("metrics", compute_metrics, results, emg, geo, moments, config, body_weight, reference)
        steps.append(ProvenanceStep("metrics", {"module": "myoforce.validation.metrics", **metrics["settings"]}))
        metrics.update({
            "trial": inputs.source or "built-in synthetic example trial", "model": model_path,
            "inputs": inputs.describe,
            "emg_mapping": {k: list(v) for k, v in mapping.items()},
            "events": [{"time_s": float(t), "label": lab, "side": c} for t, lab, c in zip(events.times, events.labels, events.contexts)],
            "config": config.as_dict(), "versions": versions(), "stage_seconds": seconds, "notes": notes,
        })
        result = RunResult(config=config, model_path=model_path, trial_source=metrics["trial"], events=events,
                           kinematics=kin, joint_moments=moments, geometry=geo, emg=emg, emg_mapping=mapping,
                           methods=tuple(results), reference_contact=reference, body_weight=body_weight,
                           metrics=metrics, provenance=tuple(steps), stage_seconds=seconds, notes=tuple(notes), out=out,
                           legs=legs, peak_grf=peak_ground_reaction(grf_source),
                           partial_body=partial_body_reason(profile))
        metrics["provenance"] = [jsonable(s.as_dict()) for s in steps]
        timed("report", write_outputs, result, out, report_html=report_html)
        if own_claim:
            claim.commit(**run_record(result))
        return result
    except BaseException:
        if own_claim:
            claim.abandon()
        raise
    finally:
        bar.close()


def _add_steps(steps: list, new) -> None:
    """Append the steps of ``new`` that are not in ``steps`` yet (compared by content)."""
    seen = {json.dumps(jsonable(s.as_dict()), sort_keys=True) for s in steps}
    for s in new:
        key = json.dumps(jsonable(s.as_dict()), sort_keys=True)
        if key not in seen:
            steps.append(s)
            seen.add(key)


def _crop(kin: Kinematics, time: np.ndarray) -> Kinematics:
    if kin.time.shape == time.shape and np.allclose(kin.time, time, atol=1e-9, rtol=0):
        return kin
    keep = np.isin(np.round(kin.time, 9), np.round(time, 9))
    cut = lambda ts: None if ts is None else ts.with_values(ts.values[keep], time=ts.time[keep])
    return Kinematics(cut(kin.coordinates), cut(kin.speeds), cut(kin.accelerations), cut(kin.marker_errors),
                      provenance=kin.provenance)


DEMO_ID_NOTE = (
    "Demo: kinematics are the synthetic example kinematics (IK skipped). Inverse dynamics is computed "
    "with OpenSim from the synthetic ground reaction on the one-legged example model. The hip, knee "
    "and ankle moments are sound (they depend only on the leg's segments below each joint and the "
    "ground reaction), but the pelvis residuals are large and meaningless: the model has no trunk "
    "and no left leg. The pelvis coordinates are therefore not tracked by the muscles. The example "
    "model has no hip-flexor muscle except rectus femoris, so hip-flexion moments beyond its reach "
    "are taken by the hip reserve actuator (reported in the table). "
    "The contact forces of this demo are implausible (about 5 body weights at the hip and 6 at the knee) "
    "and flagged as such: the synthetic joint angles do not keep the stance foot planted (while the "
    "ground reaction exceeds half the body weight the heel marker moves 20 cm forward and the foot "
    "sinks up to 5 cm below the floor), and the ground reaction, placed relative to that moving foot, "
    "acts in front of the hip and knee in late stance. The inverse-dynamics peaks are then 2.2 N·m/kg "
    "at the hip and 1.4 N·m/kg at the knee, about twice those of normal walking, and the muscle and "
    "contact forces follow. The demo exercises the pipeline; it is not a plausible subject."
)


def run_demo(out="myoforce-demo", *, methods=None, progress: bool | None = True, overwrite: bool = False) -> RunResult:
    """Zero-input run: the built-in example model and synthetic trial, every registered method.

    Parameters
    ----------
    out : str or os.PathLike, default "myoforce-demo"
    methods : sequence of str, optional
        Default: every method of the registry but those that need a calibrated EMG-driven model
        (``solvers.registry.NEEDS_CALIBRATION``).
    progress : bool or None
    overwrite : bool
        Replace an earlier demo's outputs in ``out``.

    Returns
    -------
    RunResult
        ``result.report_path`` is the HTML report.
    """
    from ..examples import example_model_path, example_trial
    from ..solvers.registry import NEEDS_CALIBRATION, SOLVERS

    trial, kin = example_trial()
    default = tuple(m for m in SOLVERS if m not in NEEDS_CALIBRATION)  # the demo has no calibration
    config = RunConfig(methods=tuple(methods) if methods else default, id_lowpass_hz=None,
                       ik_lowpass_hz=None, source="built-in demo configuration")
    return run_pipeline(example_model_path(), trial, out=out, config=config, kinematics=kin,
                        id_note=DEMO_ID_NOTE, progress=progress, overwrite=overwrite)
