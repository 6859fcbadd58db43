"""``myoforce batch`` end to end on a LocalCluster of 2 workers: the built-in synthetic trial, one
equinus trial (built-in model scaled once to static01) and one corrupt trial, one cheap method.

Oracles: ``myoforce run`` on the same trial (the batch must write the same files), hashlib on the
input files (the records), the manifest (which trial is corrupt), and for the kill-and-resume test
the uninterrupted batch itself. Outputs are compared byte for byte (.sto) or as JSON with the
wall-clock timings removed and the output folder written as a placeholder: nothing else may differ.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from myoforce.cli import main
from myoforce.pipeline.batch import run_batch
from myoforce.pipeline.batch.store import RECORD, file_lock

_DATA = "equinus-gait-moissenet2019"
_STO = ("kinematics.sto", "joint_moments.sto", "emg_envelopes.sto", "so-II/activations.sto", "so-II/forces.sto",
        "so-II/contact_forces.sto")
#: wall-clock fields: the only content allowed to differ between two computations of one trial
_TIMING = {"stage_seconds", "compute_time_s", "seconds", "timing_s", "wall_seconds", "finished", "worker"}


def _manifest(d: Path, corrupt: Path | None, example_config: str = "") -> str:
    text = f"""
name = "test cohort"
methods = ["so-II"]

[[subject]]
name = "example"
model = "builtin:example"
{example_config}
[[subject.trial]]
builtin = "synthetic"

[[subject]]
name = "equinus"
model = "builtin:example"
static = "{d / 'static01_out.c3d'}"
side = "r"
config = {{ emg = {{ above_nyquist = "clip" }} }}
[[subject.trial]]
trial = "{d / 'normal01_out.c3d'}"
"""
    if corrupt is not None:
        text += f'[[subject.trial]]\ntrial = "{corrupt}"\n'
    return text


def _cli(args):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(args)
    return rc, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def batch(shared_data, tmp_path_factory):
    d = shared_data(_DATA)
    tmp = tmp_path_factory.mktemp("batch")
    corrupt = tmp / "corrupt_out.c3d"
    corrupt.write_bytes(b"this is not a c3d file" * 40)
    manifest = tmp / "batch.toml"
    manifest.write_text(_manifest(d, corrupt))
    out = tmp / "out"
    rc, stdout, stderr = _cli(["batch", str(manifest), "--out", str(out), "--workers", "2"])
    return {"tmp": tmp, "d": d, "out": out, "rc": rc, "stdout": stdout, "stderr": stderr, "manifest": manifest}


def _summary(out: Path) -> list[dict]:
    with open(out / "batch_summary.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def _normalized(path: Path, folders: dict[str, str]):
    text = path.read_text(encoding="utf-8")
    for folder, name in folders.items():
        text = text.replace(folder, name)

    def strip(x):
        if isinstance(x, dict):
            return {k: strip(v) for k, v in x.items() if k not in _TIMING}
        if isinstance(x, list):
            return [strip(v) for v in x]
        return x

    return strip(json.loads(text))


def test_the_corrupt_trial_fails_alone_and_the_exit_status_counts_it(batch):
    assert batch["rc"] == 3, batch["stderr"]  # myoforce.cli.status.INCOMPLETE; the last line says how many
    assert batch["stderr"].rstrip().splitlines()[-1] == \
        "myoforce batch: incomplete: 1 of 3 trials failed (batch_summary.csv)"
    rows = {(r["subject"], r["trial"]): r for r in _summary(batch["out"])}
    bad = rows[("equinus", "corrupt_out")]
    assert bad["trial_status"] == "failed" and bad["error_type"] == "InputFileError"
    assert "corrupt_out.c3d" in bad["error"]
    assert "failed: equinus/corrupt_out: InputFileError" in batch["stderr"]
    for key in (("example", "synthetic"), ("equinus", "normal01_out")):
        assert rows[key]["trial_status"] == "ok" and rows[key]["method_status"] == "ok"
        assert int(rows[key]["frames_solved"]) == int(rows[key]["n_frames"]) > 100
    doc = json.loads((batch["out"] / "batch_summary.json").read_text())
    assert doc["counts"] == {"ok": 2, "skipped": 0, "failed": 1}
    assert not (batch["out"] / "equinus" / "corrupt_out").exists()
    # progress over the whole batch on stderr
    assert "3/3 done" not in batch["stderr"] and "2/3 done, 1 failed, 0 remaining" in batch["stderr"]


def test_each_record_holds_the_input_checksums_config_and_version(batch):
    from myoforce import __version__

    run = json.loads((batch["out"] / "equinus" / "normal01_out" / RECORD).read_text())
    assert run["command"] == "run" and "so-II/forces.sto" in run["files"]  # the trial folder is its run's
    rec = run["batch"]
    trial = batch["d"] / "normal01_out.c3d"
    assert rec["inputs"]["trial"] == {"path": str(trial), "sha256": hashlib.sha256(trial.read_bytes()).hexdigest()}
    assert rec["myoforce"] == __version__ and rec["config"]["methods"] == ["so-II"]
    assert rec["config"]["emg_above_nyquist"] == "clip"
    scale = json.loads((batch["out"] / "equinus" / "scale_record.json").read_text())
    static = batch["d"] / "static01_out.c3d"
    assert scale["static"]["sha256"] == hashlib.sha256(static.read_bytes()).hexdigest()
    assert rec["scale"] == scale["key"]


def test_a_batch_trial_is_what_myoforce_run_writes(batch):
    """The same trial through ``myoforce run --static`` (its own scaling, no session)."""
    d, out = batch["d"], batch["out"]
    config = batch["tmp"] / "run.toml"
    config.write_text('methods = ["so-II"]\n[emg]\nabove_nyquist = "clip"\n[trial]\nside = "r"\n')
    run_out = batch["tmp"] / "run"
    rc, _, _ = _cli(["run", "--model", _example_model(), "--trial", str(d / "normal01_out.c3d"),
                     "--static", str(d / "static01_out.c3d"), "--config", str(config), "--out", str(run_out),
                     "--no-progress"])
    assert rc == 0
    trial = out / "equinus" / "normal01_out"
    for name in _STO:
        assert (trial / name).read_bytes() == (run_out / name).read_bytes(), name
    # metrics.json: the scaled model is the subject's (batch) or the run's own; the configuration's
    # source names the manifest or run.toml; nothing else differs
    a = _normalized(trial / "metrics.json", {str(out / "equinus"): "<SUBJECT>", str(batch["manifest"]): "<CONFIG>"})
    b = _normalized(run_out / "metrics.json", {str(run_out): "<SUBJECT>", str(config): "<CONFIG>"})
    a["config"].pop("source"), b["config"].pop("source")
    assert a == b
    sa = _normalized(trial / "so-II" / "solution.json", {})
    sb = _normalized(run_out / "so-II" / "solution.json", {})
    assert sa["inputs"].pop("run") == str(trial) and sb["inputs"].pop("run") == str(run_out)
    assert sa == sb
    assert (trial / "report.html").read_text().rstrip().endswith("</html>")


def test_a_batch_trial_folder_is_its_runs_under_the_folder_rules(batch, tmp_path):
    """``--overwrite`` (myoforce.pipeline.folders) removes exactly what a run owns: of a batch trial
    folder, everything — its record lists every file, the batch's entry included in the record."""
    import shutil

    from myoforce.pipeline.folders import claim_folder

    copy = tmp_path / "trial"
    shutil.copytree(batch["out"] / "equinus" / "normal01_out", copy)
    claim_folder(copy, "run", overwrite=True)
    assert not any(copy.iterdir())


def _example_model() -> str:
    from myoforce.examples import example_model_path

    return str(example_model_path())


def test_a_rerun_skips_what_is_done_and_redoes_what_changed(batch):
    import shutil

    d, tmp = batch["d"], batch["tmp"]
    out = tmp / "rerun"  # a copy: the batch's own folder stays the uninterrupted reference
    shutil.copytree(batch["out"], out)
    done = tmp / "done.toml"
    done.write_text(_manifest(d, None))
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file() and ".staging" not in p.parts}
    t0 = time.perf_counter()
    res = run_batch(done, out, workers=2, progress=False)
    assert (res.n_skipped, res.n_computed, res.n_failed) == (2, 0, 0)
    # nothing of a finished trial is rewritten; without work no cluster is started
    for p, mtime in before.items():
        if p.parent != out:
            assert p.stat().st_mtime_ns == mtime, p
    assert time.perf_counter() - t0 < 120  # generous: it reads and hashes a few files
    # a changed configuration of one subject: that subject's trial is computed again, the other is not
    changed = tmp / "changed.toml"
    changed.write_text(_manifest(d, None, 'config = { metrics = { onoff_threshold = 0.25 } }'))
    old_key = json.loads((out / "example" / "synthetic" / RECORD).read_text())["batch"]["key"]
    res = run_batch(changed, out, workers=1, progress=False)
    assert (res.n_skipped, res.n_computed, res.n_failed) == (1, 1, 0)
    new = json.loads((out / "example" / "synthetic" / RECORD).read_text())["batch"]
    assert new["key"] != old_key and new["config"]["onoff_threshold"] == 0.25
    metrics = json.loads((out / "example" / "synthetic" / "metrics.json").read_text())
    assert metrics["settings"]["onoff_threshold"] == 0.25
    assert (out / "equinus" / "normal01_out" / "metrics.json").stat().st_mtime_ns == \
        before[out / "equinus" / "normal01_out" / "metrics.json"]


def test_a_second_batch_into_the_same_folder_is_refused(batch):
    from myoforce.pipeline.batch.store import BatchLockedError

    with file_lock(batch["out"] / ".batch.lock"):
        with pytest.raises(BatchLockedError, match="another myoforce batch"):
            run_batch(batch["manifest"], batch["out"], progress=False)


# ------------------------------------------------------------------------------------ kill and resume
def _held(lock: Path) -> int | None:
    """The pid in ``lock`` when a process holds it, else None."""
    if not lock.is_file():
        return None
    with file_lock(lock, blocking=False) as free:
        if free:
            return None
    try:
        return int(lock.read_text().split()[0])
    except (ValueError, IndexError):
        return None


def _wait_for_a_running_trial(out: Path, proc, timeout: float = 600.0) -> tuple[Path, int]:
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < timeout:
        assert proc.poll() is None, "the batch ended before a trial could be interrupted"
        for lock in sorted((out / ".staging").glob("*/*.lock")) if (out / ".staging").is_dir() else ():
            if lock.name == "scale.lock":
                continue
            pid = _held(lock)
            if pid is not None and pid != proc.pid:
                return lock, pid
        time.sleep(0.1)
    raise AssertionError("no trial started")


def test_killing_worker_and_client_then_rerunning_gives_the_uninterrupted_outputs(batch):
    d, tmp = batch["d"], batch["tmp"]
    manifest = tmp / "kill.toml"
    manifest.write_text(_manifest(d, None))
    out = tmp / "killed"
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1] / "src"))
    proc = subprocess.Popen([sys.executable, "-m", "myoforce", "batch", str(manifest), "--out", str(out),
                             "--workers", "2", "--no-progress"], env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        lock, worker = _wait_for_a_running_trial(out, proc)
        os.kill(worker, signal.SIGKILL)             # a worker dies mid-trial
        t0 = time.perf_counter()
        while _held(lock) == worker and time.perf_counter() - t0 < 30:
            time.sleep(0.05)
        _wait_for_a_running_trial(out, proc)        # the batch goes on (the trial is given again)
        os.kill(proc.pid, signal.SIGKILL)           # then the client dies mid-trial too
        proc.wait(timeout=30)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)     # what the killed client had started
        proc.wait(timeout=30)
        if proc.stderr:
            proc.stderr.close()
    unfinished = [p for p in (out / "example" / "synthetic", out / "equinus" / "normal01_out")
                  if not (p / RECORD).is_file()]
    assert unfinished, "both trials finished before the client was killed: nothing was resumed"
    res = run_batch(manifest, out, workers=2, progress=False)
    # each unfinished trial is computed again, unless the client died between its record and its
    # publication: then the rerun's tidy-up completes it (res.recovered says so)
    completed = sum(line.startswith("completed") for line in res.recovered)
    assert res.n_failed == 0 and res.n_computed + completed == len(unfinished) and res.n_skipped == 2 - res.n_computed
    ref = batch["out"]
    for trial in ("example/synthetic", "equinus/normal01_out"):
        for name in _STO:
            assert (out / trial / name).read_bytes() == (ref / trial / name).read_bytes(), f"{trial}/{name}"
        folders = {str(out): "<OUT>"}
        for name in ("metrics.json", "so-II/solution.json"):
            a = _normalized(out / trial / name, folders)
            b = _normalized(ref / trial / name, {str(ref): "<OUT>"})
            a.get("config", {}).pop("source", None), b.get("config", {}).pop("source", None)
            assert a == b, f"{trial}/{name}"
    assert not any(p.is_dir() for p in (out / ".staging").glob("*/*")), "staging left behind"


# ------------------------------------------------------------------------------------ the group report
def test_the_group_report_opens_in_headless_chromium(batch, chromium):
    import base64
    import re

    report = batch["out"] / "group_report.html"
    text = report.read_text(encoding="utf-8")
    for ref in re.findall(r'(?:src|href)=["\']([^"\']+)', text):
        assert ref.startswith(("data:", "#")), ref  # self-contained
    dom = subprocess.run([*chromium, f"--user-data-dir={batch['tmp'] / 'chromium'}", "--virtual-time-budget=5000",
                          "--dump-dom", report.resolve().as_uri()], check=True, capture_output=True, timeout=180,
                         text=True).stdout
    assert 'data-loaded="yes"' in dom
    imgs = re.findall(r"<img\b[^>]*>", dom)
    assert len(imgs) == 3  # activations (one method), moments, contact forces
    for tag in imgs:
        data = base64.b64decode(re.search(r'src="data:image/png;base64,([^"]+)"', tag).group(1))
        header = (int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big"))
        size = re.search(r'data-decoded="(\d+)x(\d+)"', tag)
        assert size and (int(size.group(1)), int(size.group(2))) == header  # decoded by the browser
    # the failed trial is named with its error; both subjects are in the per-subject table
    assert "1 of 3 trials failed" in dom and "InputFileError" in dom
    table = re.search(r"<table id=\"subject-table\">.*?</table>", dom, re.S).group(0)
    assert ">equinus<" in table and ">example<" in table
