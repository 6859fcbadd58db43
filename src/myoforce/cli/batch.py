"""``myoforce batch``: every trial of a cohort manifest on dask.distributed, resumable, with a group report.

    myoforce batch MANIFEST.toml --out DIR [--workers N] [--scheduler tcp://host:port] [--no-progress]

writes DIR/<subject>/<trial>/ (as myoforce run), DIR/batch_summary.{csv,json} and DIR/group_report.html.
A rerun skips the trials that are done and unchanged. Exit status: 0 when every trial is done, else the
number of failed trials (at most 125); 1 with an error line when the batch cannot run at all.
Everything it does is :func:`myoforce.pipeline.batch.run_batch` (one Python call).
"""

from __future__ import annotations

__all__ = ["add_parser", "run", "MAX_EXIT"]

#: The exit status is the number of failed trials, capped here (126-255 mean other things to shells).
MAX_EXIT = 125


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("batch", help="a cohort manifest on dask.distributed: resumable, group report",
                              description=__doc__.split("\n\n")[0])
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
    return min(result.n_failed, MAX_EXIT)
