"""``myoforce batch``: every trial of a manifest on dask.distributed, resumable, with a group report.

:func:`run_batch` plans the work (:mod:`.plan`: what is done already is skipped), submits one scale
task per subject that needs it and one task per trial to a Dask cluster — a ``LocalCluster`` of
``workers`` processes, or the scheduler at ``scheduler`` (the same code path) — shows the progress of
the whole batch on stderr, and writes the cohort summary (CSV and JSON) and the group report.

The workers must see the batch folder at the same path as the client (one machine, or a shared
file system): they write the trial folders there themselves. Workers started by hand need one
thread each and non-daemonic processes when a method runs CasADi (``docs/batch.md``).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from .manifest import Manifest, load_manifest
from .plan import Plan, make_plan
from .store import (SCALE_RECORD, BatchLockedError, claim_batch_folder, commit_batch_folder, file_lock, read_record,
                    recover)

__all__ = ["run_batch", "BatchResult", "BatchProgress"]


@dataclass
class BatchResult:
    """What :func:`run_batch` did (``rows``: one per trial, see :mod:`.summary`)."""

    out: Path
    n_trials: int
    n_skipped: int
    n_computed: int
    n_failed: int
    seconds: float
    rows: list = field(default_factory=list)
    summary_csv: Path | None = None
    summary_json: Path | None = None
    report: Path | None = None
    recovered: list = field(default_factory=list)

    @property
    def failed(self) -> list:
        return [r for r in self.rows if r["status"] == "failed"]


class BatchProgress:
    """One line on stderr per finished trial: done / failed / remaining over the whole batch, time left.

    The time left is the wall time elapsed per trial computed so far in this run (so with every
    worker's parallel work in it) times the trials remaining.
    """

    def __init__(self, total: int, skipped: int, *, enabled: bool = True, stream=None):
        self.total, self.done, self.failed = total, skipped, 0
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()
        self.computed = 0
        if enabled and skipped:
            self._print(f"{skipped} trial(s) done already and unchanged: skipped")

    def _print(self, text: str) -> None:
        # progress lines on the stream the caller gave (stderr by default), not a print in library code
        self.stream.write(f"myoforce batch: {text}\n")
        self.stream.flush()

    def update(self, label: str, status: str, seconds: float) -> None:
        if status == "failed":
            self.failed += 1
        else:
            self.done += 1
        self.computed += 1
        remaining = self.total - self.done - self.failed
        elapsed = time.perf_counter() - self.t0
        left = elapsed / self.computed * remaining if remaining else 0.0
        if self.enabled:
            self._print(f"{self.done}/{self.total} done, {self.failed} failed, {remaining} remaining; "
                        f"{_clock(elapsed)} elapsed, ~{_clock(left)} left  [{label}: {status}, {seconds:.1f} s]")

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.t0


def _clock(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


def run_batch(manifest, out, *, workers: int | None = None, scheduler: str | None = None,
              progress: bool = True, group_report: bool = True) -> BatchResult:
    """Run every trial of ``manifest`` into ``out`` (skipping those done and unchanged).

    Parameters
    ----------
    manifest : Manifest or str or os.PathLike
        A :class:`~myoforce.pipeline.batch.manifest.Manifest` or its TOML file.
    out : str or os.PathLike
        The batch folder (created); layout in :mod:`myoforce.pipeline.batch.store`.
    workers : int, optional
        Worker processes of the LocalCluster (default 2; ignored with ``scheduler``).
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:port``): its workers compute the trials.
    progress : bool, default True
        Progress lines on stderr.
    group_report : bool, default True
        Write ``group_report.html``.

    Returns
    -------
    BatchResult
        ``n_failed`` trials failed (each row says why); the others are done.

    Raises
    ------
    InputFileError
        An invalid manifest (nothing is computed).
    OutputFolderError
        ``out`` holds files that are not an earlier batch's (:mod:`myoforce.pipeline.folders`).
    BatchLockedError
        Another batch is writing into ``out``.
    """
    from .summary import summary_rows, write_summary

    t_start = time.perf_counter()
    if not isinstance(manifest, Manifest):
        manifest = load_manifest(manifest)
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    out = Path(out).resolve()
    claim_batch_folder(out, manifest.source)
    with file_lock(out / ".batch.lock", blocking=False) as held:
        if not held:
            raise BatchLockedError(f"{out}: another myoforce batch is writing into this folder")
        recovered = recover(out)
        plan = make_plan(manifest, out)
        n_workers = 2 if workers is None else workers
        bar = BatchProgress(len(plan.trials), len(plan.done), enabled=progress)
        outcomes = {}
        if plan.todo:
            outcomes = _compute(plan, scheduler=scheduler, workers=n_workers, bar=bar)
        workers_info = outcomes.pop("__workers__", [])
        rows = summary_rows(plan, outcomes)
        report, report_key = None, _report_key(rows)
        if group_report:
            from .group import write_group_report

            report = out / "group_report.html"
            previous = read_record(out, "batch_summary.json") or {}
            if not (report.is_file() and previous.get("group_report_key") == report_key):
                report = write_group_report(out, manifest, rows)
        csv_path, json_path = write_summary(out, manifest, rows, seconds=time.perf_counter() - t_start,
                                            extra={"group_report_key": report_key if group_report else None,
                                                   "workers": workers_info})
        commit_batch_folder(out, manifest.source, [job.folder for job in plan.trials])
    n_failed = sum(r["status"] == "failed" for r in rows)
    return BatchResult(out, len(plan.trials), len(plan.done), len(outcomes), n_failed,
                       time.perf_counter() - t_start, rows, csv_path, json_path, report, recovered)


#: Dask configuration of the LocalCluster's workers (docs/batch.md gives the same for workers started
#: by hand): non-daemonic, so that a worker may start the CasADi worker process (myoforce.backends);
#: without the statistical profiler, whose thread samples the stack every 10 ms and so takes the GIL
#: from a trial's many short Python calls (the synthetic trial with its report took 6.4-7.0 CPU s
#: on a worker with it, 4.7-5.5 s without, 4.1-5.0 s in a plain process: one measurement on the loaded
#: 2-core machine); the memory and system monitors at a slower pace for the same reason.
WORKER_CONFIG = {"distributed.worker.daemon": False, "distributed.worker.profile.enabled": False,
                 "distributed.worker.memory.monitor-interval": "1s", "distributed.admin.system-monitor.interval": "2s"}


def _report_key(rows: list) -> str:
    """What the group report is made of: every trial's key, status and error (and the version)."""
    from ... import __version__
    from .store import digest

    return digest([__version__, [[r["key"], r["status"] == "failed", r.get("error")] for r in rows]])


def _cost(job) -> float:
    """A rough relative cost of a trial, only to order the submissions."""
    size = lambda p: Path(p).stat().st_size if p and Path(p).is_file() else 1
    return float(size(job.model)) * float(sum(size(f) for f in job.trial.files().values()) or 1)


def _client(scheduler: str | None, workers: int):
    """A distributed Client of the scheduler at ``scheduler``, or of a new LocalCluster."""
    import logging

    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        return Client(scheduler, timeout="30s"), None
    with dask.config.set(WORKER_CONFIG):
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.ERROR)
    return Client(cluster), cluster


def _compute(plan: Plan, *, scheduler, workers: int, bar: BatchProgress) -> dict:
    """Submit the scale and trial tasks, wait for them; returns {label: outcome}."""
    from distributed import as_completed

    from .worker import run_trial, scale_subject, worker_info

    client, cluster = _client(scheduler, workers)
    try:
        scale_of = {}
        for job in plan.scales:
            if plan.scale_needed(job):
                scale_of[job.subject] = client.submit(scale_subject, job, key=f"scale-{job.subject}-{job.key[:12]}",
                                                      pure=False, priority=10)
            else:
                scale_of[job.subject] = read_record(job.folder, SCALE_RECORD)
        futures = {}
        # longest first (a guess: model file size x input file sizes), so that no long trial is left
        # for the end while the other workers idle
        order = sorted(plan.todo, key=_cost, reverse=True)
        for i, job in enumerate(order):
            f = client.submit(run_trial, job, scale_of.get(job.subject), pure=False, priority=-i,
                              key=f"trial-{job.subject}-{job.trial.name}-{job.key[:12]}")
            futures[f] = job
        outcomes = {}
        for f in as_completed(futures):
            job = futures[f]
            try:
                res = f.result()
            except Exception as exc:  # the task itself died (e.g. its worker was killed too often)
                res = {"subject": job.subject, "trial": job.trial.name, "status": "failed", "seconds": 0.0,
                       "error_type": type(exc).__name__, "error": " ".join(str(exc).split())[:1000]}
            outcomes[job.label] = res
            bar.update(job.label, "failed" if res["status"] == "failed" else "ok", res.get("seconds", 0.0))
        try:  # what each worker kept: its loaded models (ModelSession counts), for the summary
            outcomes["__workers__"] = sorted(client.run(worker_info).values(), key=lambda w: w["pid"])
        except Exception as exc:  # a worker gone at the end does not make the batch fail
            outcomes["__workers__"] = [{"error": f"{type(exc).__name__}: {exc}"}]
        return outcomes
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
