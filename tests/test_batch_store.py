"""The batch folder's safety (myoforce.pipeline.batch.store): publication of a staged trial folder in
two renames and the tidy-up of a batch killed at any point of it. Pure file-system cases, each
built by hand as a kill would leave it."""

from __future__ import annotations

import multiprocessing

import json

import pytest

from myoforce.pipeline.batch.store import (RECORD, claim_batch_folder, commit_batch_folder, file_lock, publish,
                                           recover, staging_dir, trial_dir, trial_record)
from myoforce.pipeline.folders import OutputFolderError


def _folder(path, text: str, record: bool = True):
    """A trial folder as a run writes it: forces.sto, then (finished) the run's record listing it."""
    path.mkdir(parents=True)
    (path / "forces.sto").write_text(text)
    if record:
        (path / RECORD).write_text(json.dumps({"command": "run", "files": ["forces.sto"], "batch": {"key": text}}))
    return path


def test_publish_replaces_a_finished_folder_only_with_a_complete_one(tmp_path):
    final = trial_dir(tmp_path, "s", "t")
    _folder(final, "old")
    staged = _folder(staging_dir(tmp_path, "s", "t"), "new")
    publish(staged, final)
    assert (final / "forces.sto").read_text() == "new" and not staged.exists()
    assert not staged.with_name("t.replaced").exists()
    assert trial_record(final) == {"key": "new"}


def test_publish_never_replaces_a_folder_holding_files_its_run_did_not_write(tmp_path):
    # folders' rule: only what a run recorded as its own is replaced; a user's file stops the batch
    final = _folder(trial_dir(tmp_path, "s", "t"), "old")
    (final / "my_notes.txt").write_text("mine")
    staged = _folder(staging_dir(tmp_path, "s", "t"), "new")
    with pytest.raises(OutputFolderError, match="my_notes.txt"):
        publish(staged, final)
    assert (final / "my_notes.txt").read_text() == "mine" and (final / "forces.sto").read_text() == "old"
    assert staged.is_dir()  # nothing moved
    (final / RECORD).unlink()  # a folder without a run's record is not a run's at all
    (final / "my_notes.txt").unlink()
    with pytest.raises(OutputFolderError, match="forces.sto"):
        publish(staged, final)


def test_the_batch_folder_is_an_empty_one_or_an_earlier_batchs(tmp_path):
    other = tmp_path / "other"
    other.mkdir()
    (other / "data.c3d").write_text("x")
    with pytest.raises(OutputFolderError, match="other files"):
        claim_batch_folder(other, "m.toml")
    assert sorted(p.name for p in other.iterdir()) == ["data.c3d"]
    out = tmp_path / "out"
    claim_batch_folder(out, "m.toml")                    # new: recorded at once (a killed batch resumes)
    assert json.loads((out / RECORD).read_text())["command"] == "batch"
    (out / "batch_summary.csv").write_text("s")
    _folder(trial_dir(out, "s", "t"), "done")
    claim_batch_folder(out, "m.toml")                    # an earlier batch's: taken as it is
    commit_batch_folder(out, "m.toml", [trial_dir(out, "s", "t")])
    rec = json.loads((out / RECORD).read_text())
    # the batch owns its summary; the trial folder's files are its run's (their own record)
    assert rec["files"] == ["batch_summary.csv"] and rec["trials"] == ["s/t"]


def test_recover_completes_a_move_cut_between_the_two_renames(tmp_path):
    # killed after the old folder was moved aside and before the new one was moved in
    staged = _folder(staging_dir(tmp_path, "s", "t"), "new")
    _folder(staged.with_name("t.replaced"), "old")
    assert recover(tmp_path) == ["completed s/t"]
    assert (trial_dir(tmp_path, "s", "t") / "forces.sto").read_text() == "new"
    assert not any(p.is_dir() for p in (tmp_path / ".staging" / "s").iterdir())


def test_recover_puts_back_a_finished_folder_whose_replacement_never_completed(tmp_path):
    _folder(staging_dir(tmp_path, "s", "t").with_name("t.replaced"), "old")
    _folder(staging_dir(tmp_path, "s", "t"), "half", record=False)  # the new one, unfinished
    done = recover(tmp_path)
    assert "restored s/t" in done and "removed unfinished s/t" in done
    assert (trial_dir(tmp_path, "s", "t") / "forces.sto").read_text() == "old"


def test_recover_removes_unfinished_work_and_keeps_finished_folders(tmp_path):
    final = _folder(trial_dir(tmp_path, "s", "a"), "done")
    _folder(staging_dir(tmp_path, "s", "b"), "half", record=False)
    assert recover(tmp_path) == ["removed unfinished s/b"]
    assert (final / "forces.sto").read_text() == "done" and not trial_dir(tmp_path, "s", "b").exists()


def _hold(lock, ready, release):
    with file_lock(lock):
        ready.set()
        release.wait(30)


def test_recover_leaves_a_trial_that_a_live_worker_is_computing(tmp_path):
    staged = _folder(staging_dir(tmp_path, "s", "t"), "half", record=False)
    ctx = multiprocessing.get_context("spawn")
    ready, release = ctx.Event(), ctx.Event()
    p = ctx.Process(target=_hold, args=(staged.with_name("t.lock"), ready, release))
    p.start()
    try:
        assert ready.wait(60)
        assert recover(tmp_path) == [] and staged.is_dir()   # its lock is held: not touched
        assert staged.with_name("t.lock").read_text().split()[0] == str(p.pid)
    finally:
        release.set()
        p.join(30)
    assert recover(tmp_path) == ["removed unfinished s/t"]   # the worker is gone: its work is unfinished
