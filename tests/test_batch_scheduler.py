"""``myoforce batch --scheduler``: a real Dask scheduler and worker started on localhost with the
``dask scheduler`` / ``dask worker`` commands (as a lab's cluster would be), the batch submitted to
it through the same code path as the LocalCluster. Also checks that such a worker keeps its CasADi
worker process (myoforce.backends.call_with_casadi) from one task to the next.

One worker process, one thread, non-daemonic (DASK_DISTRIBUTED__WORKER__DAEMON=False, docs/batch.md),
the built-in synthetic trial and one cheap method keep it short.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from myoforce.pipeline.batch import run_batch
from myoforce.pipeline.batch.store import RECORD

_SRC = Path(__file__).resolve().parents[1] / "src"


def _dask() -> str:
    exe = shutil.which("dask") or str(Path(sys.executable).with_name("dask"))
    if not Path(exe).exists():
        pytest.fail("the dask command (dask[distributed], a dependency of myoforce) is not installed")
    return exe


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("scheduler")
    env = dict(os.environ, PYTHONPATH=str(_SRC), DASK_DISTRIBUTED__WORKER__DAEMON="False",
               DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED="False")
    file = tmp / "scheduler.json"
    procs = [subprocess.Popen([_dask(), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(file)], env=env, cwd=tmp, start_new_session=True,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        t0 = time.perf_counter()
        while not file.is_file() and time.perf_counter() - t0 < 120:
            time.sleep(0.2)
        address = json.loads(file.read_text())["address"]
        procs.append(subprocess.Popen([_dask(), "worker", "--scheduler-file", str(file), "--nworkers", "1",
                                       "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1"], env=env, cwd=tmp,
                                      start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(address, timeout="60s") as client:
            client.wait_for_workers(1, timeout=180)
        yield {"address": address, "tmp": tmp}
    finally:
        for p in reversed(procs):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGTERM)
        for p in reversed(procs):
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=30)


def test_a_batch_runs_on_an_existing_scheduler(cluster):
    tmp = cluster["tmp"]
    manifest = tmp / "batch.toml"
    # the synthetic trial twice under two names: one worker computes both with one loaded model
    manifest.write_text('methods = ["so-II"]\n[[subject]]\nname = "example"\nmodel = "builtin:example"\n'
                        '[[subject.trial]]\nbuiltin = "synthetic"\n[[subject.trial]]\nbuiltin = "synthetic"\n'
                        'name = "again"\n')
    res = run_batch(manifest, tmp / "out", scheduler=cluster["address"], progress=False)
    assert (res.n_computed, res.n_failed) == (2, 0), res.rows
    workers = json.loads((tmp / "out" / "batch_summary.json").read_text())["workers"]
    assert len(workers) == 1 and workers[0]["pid"] != os.getpid()
    assert (workers[0]["model_loads"], workers[0]["model_reuses"]) == (1, 1)
    trial = tmp / "out" / "example" / "synthetic"
    assert (trial / "so-II" / "forces.sto").is_file() and (trial / RECORD).is_file()
    # computed by the scheduler's worker, not in this process
    rec = json.loads((trial / "metrics.json").read_text())
    assert rec["methods"]["so-II"]["status"] == "ok"
    assert res.report is not None and res.report.is_file()


def test_a_worker_keeps_its_casadi_process_between_tasks(cluster):
    from distributed import Client

    from myoforce.pipeline.batch.worker import worker_info

    with Client(cluster["address"], timeout="60s") as client:
        first = client.submit(worker_info, True, pure=False).result(timeout=300)
        second = client.submit(worker_info, True, pure=False).result(timeout=300)
    assert first["pid"] == second["pid"]                # one worker process
    assert first["casadi_pid"] != first["pid"]          # CasADi ran in its own process (OpenSim is loaded)
    assert second["casadi_pid"] == first["casadi_pid"]  # and that process was reused
