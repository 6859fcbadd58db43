"""``myoforce batch``: cohorts of subjects and trials on dask.distributed, resumable, with a group report.

=========================  ==========================================================
:func:`run_batch`          plan, compute (LocalCluster or a running scheduler), summarize
:func:`load_manifest`      the TOML manifest, validated (:mod:`.manifest`)
:mod:`.plan`               the jobs and their records (input checksums, configuration, version)
:mod:`.store`              the batch folder: records, staging, atomic publication, locks
:mod:`.worker`             what a worker runs (one trial = ``myoforce run``'s pipeline)
:mod:`.summary`            batch_summary.csv / batch_summary.json
:mod:`.group`              the group report's numbers (drawn by :mod:`myoforce.report.group`)
=========================  ==========================================================

See ``docs/batch.md``.
"""

from .engine import BatchProgress, BatchResult, run_batch
from .manifest import Manifest, SubjectSpec, TrialSpec, load_manifest, parse_manifest

__all__ = ["run_batch", "BatchResult", "BatchProgress", "load_manifest", "parse_manifest", "Manifest",
           "SubjectSpec", "TrialSpec"]
