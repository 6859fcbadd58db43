"""The batch's output folder: layout, records of finished work, staging and locks.

::

    OUT/batch_summary.csv, OUT/batch_summary.json, OUT/group_report.html
    OUT/<subject>/scaled_model.osim, OUT/<subject>/scale_record.json   (subjects with a static trial)
    OUT/<subject>/<trial>/...                                          (as myoforce run writes them)
    OUT/<subject>/<trial>/batch_record.json                            (written last: the trial is done)
    OUT/.staging/<subject>/<trial>/                                    (a trial being computed)
    OUT/.staging/<subject>/<trial>.lock                                (held while it is computed)

A trial is computed into its staging folder; its record (input checksums, configuration, myoforce
version and the key made of them) is written into it last, then the folder replaces the finished one
in two renames. A finished trial is therefore never partly overwritten: until the new folder is
complete the old one stays where it was, and :func:`recover` puts back the newest complete folder
when the batch was killed between the two renames. A trial is *done* when its folder's record has
the key the manifest gives now.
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

__all__ = ["RECORD", "SCALE_RECORD", "STAGING", "sha256_file", "digest", "read_record", "write_record",
           "trial_dir", "staging_dir", "publish", "recover", "file_lock", "BatchLockedError"]

RECORD = "batch_record.json"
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


def write_record(folder, record: dict, name: str = RECORD) -> Path:
    from ..outputs import write_json

    return write_json(Path(folder) / name, record)


def trial_dir(out, subject: str, trial: str) -> Path:
    return Path(out) / subject / trial


def staging_dir(out, subject: str, trial: str) -> Path:
    return Path(out) / STAGING / subject / trial


def publish(staged: Path, final: Path) -> None:
    """Move the complete ``staged`` folder to ``final``, replacing a previous one (two renames)."""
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
