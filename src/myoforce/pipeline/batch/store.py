"""The batch's output folder: layout, records of finished work, staging and locks.

::

    OUT/.myoforce-outputs.json                                         (the batch's folder record)
    OUT/batch_summary.csv, OUT/batch_summary.json, OUT/group_report.html
    OUT/<subject>/scaled_model.osim, OUT/<subject>/scale_record.json   (subjects with a static trial)
    OUT/<subject>/<trial>/...                                          (as myoforce run writes them)
    OUT/<subject>/<trial>/.myoforce-outputs.json                       (written last: the trial is done)
    OUT/.staging/<subject>/<trial>/                                    (a trial being computed)
    OUT/.staging/<subject>/<trial>.lock                                (held while it is computed)

Ownership follows :mod:`myoforce.pipeline.folders`, with one record per folder. A trial folder is
its run's: the run's record (command ``run``, the files it wrote) with a ``batch`` entry (input
checksums, configuration, myoforce version and the key made of them). The batch folder's own record
(command ``batch``) lists the batch's files (summary, group report, the subjects' scaling), not those
of the trial folders, which their records own. A batch writes only into an empty folder or an earlier
batch's; it replaces a trial folder only when that folder holds nothing but its run's files (anything
else: :class:`~myoforce.pipeline.folders.OutputFolderError` for that trial, nothing removed).

A trial is computed into its staging folder; its record is written into it last, then the folder
replaces the finished one in two renames. A finished trial is therefore never partly overwritten:
until the new folder is complete the old one stays where it was, and :func:`recover` puts back the
newest complete folder when the batch was killed between the two renames. A trial is *done* when
its folder's record has the key the manifest gives now (:func:`trial_record`).
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import shutil
from pathlib import Path

from ...errors import MyoforceError
from ..folders import RECORD, FolderClaim, OutputFolderError, claim_folder

__all__ = ["RECORD", "SCALE_RECORD", "STAGING", "sha256_file", "digest", "read_record", "write_record",
           "trial_record", "check_replaceable", "claim_batch_folder", "commit_batch_folder", "trial_dir",
           "staging_dir", "publish", "recover", "file_lock", "BatchLockedError"]

SCALE_RECORD = "scale_record.json"
STAGING = ".staging"
_REPLACED = ".replaced"


class BatchLockedError(MyoforceError):
    """Another batch is writing into the same output folder."""


def sha256_file(path) -> str:
    """SHA-256 of a file's bytes (hex)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def digest(obj) -> str:
    """SHA-256 (hex) of plain data, as canonical JSON (sorted keys)."""
    return hashlib.sha256(json.dumps(obj, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def read_record(folder, name: str = RECORD) -> dict | None:
    """The record in ``folder`` (None when missing or unreadable: then the work is not done)."""
    try:
        return json.loads((Path(folder) / name).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def write_record(folder, record: dict, name: str = SCALE_RECORD) -> Path:
    from ..outputs import write_json

    return write_json(Path(folder) / name, record)


def trial_record(folder) -> dict | None:
    """The ``batch`` entry of a trial folder's run record (None: not a finished batch trial)."""
    rec = read_record(folder)
    entry = rec.get("batch") if isinstance(rec, dict) and rec.get("command") == "run" else None
    return entry if isinstance(entry, dict) else None


def check_replaceable(final: Path) -> None:
    """Raise :class:`~myoforce.pipeline.folders.OutputFolderError` when the existing trial folder
    ``final`` holds anything but its run's files (those its record lists, and the record): the batch
    would lose them by replacing the folder."""
    if not final.exists():
        return
    if not final.is_dir():
        raise OutputFolderError(final, "exists and is a file; a trial's outputs are a folder")
    rec = read_record(final)
    owned = set(rec.get("files", [])) if isinstance(rec, dict) and rec.get("command") == "run" else set()
    other = sorted(p.relative_to(final).as_posix() for p in final.rglob("*")
                   if (p.is_file() or p.is_symlink()) and p.name != RECORD and p.relative_to(final).as_posix() not in owned)
    if other:
        raise OutputFolderError(final, f"holds {len(other)} file(s) no myoforce run wrote (e.g. {other[0]}); the batch replaces a trial folder only when it holds "
                                       "nothing but a run's outputs: move them away")


def claim_batch_folder(out: Path, manifest_source: str) -> None:
    """Take ``out`` for a batch (:mod:`myoforce.pipeline.folders`): an absent or empty folder, whose record
    is written at once (so that a killed batch is resumed), or an earlier batch's folder, taken as it is.

    Raises
    ------
    OutputFolderError
        ``out`` holds anything else (a run's outputs, other files).
    """
    rec = read_record(out)
    if isinstance(rec, dict) and rec.get("command") == "batch":
        return
    claim_folder(out, "batch").commit(manifest=manifest_source)


def commit_batch_folder(out: Path, manifest_source: str, trial_folders) -> Path:
    """Record the batch's own files in ``out``'s record: all but the trial folders' (their records own
    them), the staging area and the lock."""
    def files(folder: Path) -> set[str]:
        return {p.relative_to(out).as_posix() for p in folder.rglob("*") if p.is_file() or p.is_symlink()}

    others = {".batch.lock"} | (files(out / STAGING) if (out / STAGING).is_dir() else set())
    for d in trial_folders:
        if Path(d).is_dir():
            others |= files(Path(d))
    return FolderClaim(out, "batch", before=others).commit(
        manifest=manifest_source, trials=sorted(Path(d).relative_to(out).as_posix() for d in trial_folders))


def trial_dir(out, subject: str, trial: str) -> Path:
    return Path(out) / subject / trial


def staging_dir(out, subject: str, trial: str) -> Path:
    return Path(out) / STAGING / subject / trial


def publish(staged: Path, final: Path) -> None:
    """Move the complete ``staged`` folder to ``final``, replacing a previous one (two renames) that
    holds only its run's files (:func:`check_replaceable`)."""
    check_replaceable(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    replaced = staged.with_name(staged.name + _REPLACED)
    if replaced.exists():
        shutil.rmtree(replaced)
    if final.exists():
        os.rename(final, replaced)
    os.rename(staged, final)
    if replaced.exists():
        shutil.rmtree(replaced)


def recover(out) -> list[str]:
    """Tidy ``OUT/.staging`` after a killed batch; returns what was done (one line each).

    A complete staged folder (its record written) whose final folder is missing is moved into
    place; a replaced folder whose final folder is missing is put back; everything else there is
    an unfinished computation and is removed. Locked entries (a trial still being computed by a
    worker of a killed batch) are left alone.
    """
    root = Path(out) / STAGING
    done = []
    if not root.is_dir():
        return done
    for sub in sorted(p for p in root.iterdir() if p.is_dir()):
        for entry in sorted(p for p in sub.iterdir() if p.is_dir()):
            name = entry.name.removesuffix(_REPLACED)
            final = Path(out) / sub.name / name
            with file_lock(sub / f"{name}.lock", blocking=False) as got:
                if not got:
                    continue
                if entry.name.endswith(_REPLACED):
                    if not final.exists() and not (sub / name / RECORD).is_file():
                        final.parent.mkdir(parents=True, exist_ok=True)
                        os.rename(entry, final)
                        done.append(f"restored {sub.name}/{name}")
                    else:
                        shutil.rmtree(entry)
                elif (entry / RECORD).is_file() and not final.exists():
                    final.parent.mkdir(parents=True, exist_ok=True)
                    os.rename(entry, final)
                    done.append(f"completed {sub.name}/{name}")
                else:
                    shutil.rmtree(entry)
                    done.append(f"removed unfinished {sub.name}/{name}")
    return done


@contextlib.contextmanager
def file_lock(path, *, blocking: bool = True):
    """An exclusive ``flock`` on ``path`` (created); yields True when held (False: ``blocking=False``
    and another process holds it). The kernel releases it when its process dies, so a killed
    worker or client never leaves a stale lock. The holder writes its pid into the file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
        except BlockingIOError:
            yield False
            return
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())  # who holds it (for people, and for the kill test)
        try:
            yield True
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)
