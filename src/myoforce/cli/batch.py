"""``myoforce batch``: every trial of a cohort manifest on dask.distributed, resumable, with a group report.

    myoforce batch MANIFEST.toml --out DIR [--workers N] [--scheduler tcp://host:port] [--no-progress]

writes DIR/<subject>/<trial>/ (as myoforce run), DIR/batch_summary.{csv,json} and DIR/group_report.html.
A rerun skips the trials that are done and unchanged. Exit status (myoforce.cli.status): 0 when every
trial is done and complete; 3 (incomplete) when trials failed or methods failed inside trials, the last
line on stderr saying how many; 1 with an error line when the batch cannot run at all.
Everything it does is :func:`myoforce.pipeline.batch.run_batch` (one Python call).
"""

from __future__ import annotations

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("batch", help="a cohort manifest on dask.distributed: resumable, group report",
                              description="Every trial of a cohort manifest on dask.distributed (a local cluster or "
                                          "--scheduler), resumable, with a cohort summary and a group report.")
    p.add_argument("manifest", metavar="MANIFEST.toml", help="the batch manifest (docs/batch.md)")
    p.add_argument("--out", required=True, metavar="DIR", help="batch folder (created; a rerun resumes it)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the local Dask cluster (default 2)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="address of a running Dask scheduler, e.g. tcp://10.0.0.5:8786 (instead of a local cluster)")
    p.add_argument("--no-progress", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=run)


def run(args) -> int:
    import sys

    from ..pipeline.batch import run_batch
    from .status import OK, incomplete

    if args.workers is not None and args.scheduler is not None:
        raise ValueError("--workers is for the local cluster; with --scheduler the cluster's workers are used")
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be at least 1, got {args.workers}")
    result = run_batch(args.manifest, args.out, workers=args.workers, scheduler=args.scheduler,
                       progress=not args.no_progress)
    ok = sum(r["status"] == "ok" for r in result.rows)
    print(f"{result.n_trials} trials: {ok} computed, {result.n_skipped} skipped (done, unchanged), "
          f"{result.n_failed} failed; {result.seconds:.1f} s")
    print(f"summary: {result.summary_csv}")
    if result.report is not None:
        print(f"group report: {result.report}")
    for r in result.failed:
        print(f"myoforce batch: failed: {r['subject']}/{r['trial']}: {r.get('error_type')}: {r.get('error')}",
              file=sys.stderr)
    methods = [f"{r['subject']}/{r['trial']} {m}" for r in result.rows if r["status"] != "failed"
               for m, e in (r.get("methods") or {}).items() if e.get("status") == "failed"]
    for name in methods:
        print(f"myoforce batch: method failed: {name} (see the trial's report)", file=sys.stderr)
    if not result.n_failed and not methods:
        return OK
    reason = [f"{result.n_failed} of {result.n_trials} trials failed"] if result.n_failed else []
    reason += [f"{len(methods)} method(s) failed inside finished trials"] if methods else []
    return incomplete("batch", "; ".join(reason) + " (batch_summary.csv)")
