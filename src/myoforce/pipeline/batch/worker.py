"""What a Dask worker runs: scale a subject once, compute one trial (``myoforce run``'s pipeline).

Each worker process keeps one :class:`~myoforce.pipeline.session.ModelSession` (its loaded models and
their geometry set-up) across the trials it is given, and, through :mod:`myoforce.backends`, one
CasADi worker process for the CasADi computations of every trial. A worker computes one trial at a
time (a process-wide lock: OpenSim is not thread-safe), whatever its number of threads.

A trial that raises is returned as *failed* with its error type and message; it never raises here,
so the other trials go on and Dask does not retry it. A worker that dies mid-trial is Dask's to
handle: the trial is given to another worker (its staging folder is cleared first).
"""

from __future__ import annotations

import os
import shutil
import threading
import time
import warnings
from pathlib import Path

from ...data import ProvenanceStep
from ..folders import claim_folder
from ..run import run_record
from .plan import ScaleJob, TrialJob
from .store import SCALE_RECORD, check_replaceable, file_lock, publish, read_record, staging_dir, trial_record, write_record

__all__ = ["scale_subject", "run_trial", "worker_session", "worker_info"]

_SESSION = None
_LOCK = threading.Lock()


def worker_session():
    """This process's :class:`~myoforce.pipeline.session.ModelSession` (made on first use)."""
    global _SESSION
    if _SESSION is None:
        from ..session import ModelSession

        _SESSION = ModelSession()
    return _SESSION


def worker_info(casadi: bool = False) -> dict:
    """This worker process: ``pid``, its session's ``model_loads`` and ``model_reuses`` and, with
    ``casadi=True``, ``casadi_pid``: the process that runs its CasADi computations (started when
    there is none yet; with OpenSim loaded it is the persistent worker of ``myoforce.backends``)."""
    session = worker_session()
    info = {"pid": os.getpid(), "model_loads": session.loads, "model_reuses": session.reuses}
    if casadi:
        from ...backends import call_with_casadi, import_opensim

        import_opensim()
        info["casadi_pid"] = call_with_casadi(os.getpid)
    return info


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())[:1000] or type(exc).__name__


def scale_subject(job: ScaleJob) -> dict:
    """Scale the subject's model once (``OUT/<subject>/scaled_model.osim`` and its record).

    Returns the scale record (``path``, provenance ``step``) or ``{"error": ..., "error_type": ...}``.
    """
    from ...model.profile import read_model_profile
    from ..stages import scale_stage

    folder = job.folder
    with _LOCK, file_lock(Path(job.out) / ".staging" / job.subject / "scale.lock"):
        have = read_record(folder, SCALE_RECORD)
        if have and have.get("key") == job.key and Path(have.get("path", "")).is_file():
            return have
        t0 = time.perf_counter()
        try:
            folder.mkdir(parents=True, exist_ok=True)
            profile = read_model_profile(job.model)
            model = job.model if job.marker_set is None else _with_marker_set(job.model, job.marker_set)
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                path, step = scale_stage(model, job.static, folder, job.config, job.mass, profile)
        except Exception as exc:  # reported for every trial of the subject
            return {"error": _one_line(exc), "error_type": type(exc).__name__}
        record = dict(job.record, key=job.key, path=str(path), step=step.as_dict(),
                      seconds=round(time.perf_counter() - t0, 3),
                      warnings=sorted({f"{w.category.__name__}: {w.message}" for w in caught}))
        write_record(folder, record, SCALE_RECORD)
        return record


def _with_marker_set(model_path: str, marker_set: str):
    """The model with the markers of an OpenSim MarkerSet file (same names replaced, others added)."""
    from ...backends import import_opensim
    from ...model.osim import OsimModel, quiet_opensim, read_osim_file

    osim = import_opensim()
    om = read_osim_file(model_path)
    with quiet_opensim(osim):
        om.updateMarkers(osim.MarkerSet(str(marker_set)))
    return OsimModel(om, model_path)


def run_trial(job: TrialJob, scale: dict | None = None) -> dict:
    """Compute one trial into its staging folder and publish it; never raises.

    Returns
    -------
    dict
        ``status`` ("ok", "done" when another process finished it meanwhile, or "failed"),
        ``seconds`` (wall time on the worker), ``worker`` (pid), and ``error_type``/``error``
        when failed.
    """
    t0 = time.perf_counter()
    final = job.folder
    staged = staging_dir(job.out, job.subject, job.trial.name)
    base = {"subject": job.subject, "trial": job.trial.name, "worker": os.getpid()}
    with _LOCK, file_lock(staged.with_name(staged.name + ".lock")):
        have = trial_record(final)
        if have is not None and have.get("key") == job.key:
            return dict(base, status="done", seconds=0.0)
        if staged.exists():
            shutil.rmtree(staged)
        if scale is not None and "error" in scale:  # the subject's scaling failed: each of its trials says so
            return dict(base, status="failed", seconds=0.0, error_type=scale["error_type"],
                        error=f"scaling subject {job.subject!r} failed: {scale['error']}")
        try:
            check_replaceable(final)  # before computing: a folder with other files is never replaced
            claim = claim_folder(staged, "run")
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                result = _pipeline(job, scale, staged, claim)
            _name_final_folder(staged, final)
            seconds = round(time.perf_counter() - t0, 3)
            failed = [r.method for r in result.methods if r.status == "failed"]
            # the run's record, with the batch's entry, written last: the staged folder is complete
            claim.commit(**run_record(result), batch=dict(
                job.record, key=job.key, seconds=seconds,
                warnings=sorted({f"{w.category.__name__}: {w.message}" for w in caught})))
            publish(staged, final)
        except Exception as exc:
            shutil.rmtree(staged, ignore_errors=True)
            return dict(base, status="failed", seconds=round(time.perf_counter() - t0, 3),
                        error_type=type(exc).__name__, error=_one_line(exc))
    return dict(base, status="ok", seconds=seconds, failed_methods=failed)


def _pipeline(job: TrialJob, scale: dict | None, out: Path, claim):
    """``run_pipeline`` on the trial with the subject's scaled model and this worker's session."""
    from dataclasses import replace

    from ..inputs import trial_inputs
    from ..run import DEMO_ID_NOTE, run_pipeline

    t = job.trial
    kinematics, id_note = t.kinematics, None
    if t.builtin is not None:
        from ...examples import example_trial

        trial, kinematics = example_trial()
        id_note = DEMO_ID_NOTE
    elif job.mass is not None:  # the manifest's body mass replaces the file's
        trial = trial_inputs(t.trial, markers=t.markers, grf=t.grf, external_loads=t.external_loads,
                             kinematics=t.kinematics).trial
    else:
        trial = t.trial
    if job.mass is not None:
        trial = replace(trial, subject=replace(trial.subject, mass=job.mass))
    scaled = None
    if scale is not None:
        scaled = (scale["path"], ProvenanceStep(scale["step"]["step"], scale["step"]["parameters"]))
    markers = t.markers if trial is None or isinstance(trial, str) else None  # a Trial holds its markers
    return run_pipeline(job.model, trial, out=out, markers=markers, grf=t.grf, external_loads=t.external_loads,
                        kinematics=kinematics, static=job.static, config=job.config,
                        reference_contact=t.reference_contact, id_note=id_note, progress=False, scaled=scaled,
                        session=worker_session(), report_html=job.trial_report, claim=claim)


def _name_final_folder(staged: Path, final: Path) -> None:
    """solution.json names the run folder it was written in: the final one, not the staging one."""
    import json

    from ..outputs import write_json

    for sol in staged.glob("*/solution.json"):
        data = json.loads(sol.read_text(encoding="utf-8"))
        inputs = data.get("inputs") or {}
        if inputs.get("run") == str(staged):
            inputs["run"] = str(final)
            write_json(sol, data)
