"""The hostile-input fuzz harness (benchmarks/fuzz_inputs.py), fixed seed and time-boxed.

The suite runs the fast targets (every reader, ``myoforce info``, ``emg``, ``id``, ``solve``,
``contact``) for 120 cases or 240 s, whichever comes first, and requires every failure count of
the harness to be 0 (docs/robustness.md). The acceptance run (2000 cases over every reader and
command) and the release check are commands in docs/robustness.md, not tests: they take hours.
The harness's own checks are tested here too, on hand-made outcomes, so that a check that could
not fail would be noticed.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
HARNESS = REPO / "benchmarks" / "fuzz_inputs.py"


def _harness():
    if "fuzz_inputs" in sys.modules:
        return sys.modules["fuzz_inputs"]
    spec = importlib.util.spec_from_file_location("fuzz_inputs", HARNESS)
    module = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(HARNESS.parent))
    sys.modules["fuzz_inputs"] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def test_checks_detect_each_problem(tmp_path):
    fz = _harness()
    (tmp_path / "out").mkdir()
    (tmp_path / "in.sto").write_text("x")
    before = fz._hashes(tmp_path)
    case = {"api": False, "operator": "t_cell_bad"}

    def kinds(res, name="in.sto"):
        return {p[0] for p in fz.classify(case, res, name, None, tmp_path, before)}

    base = {"returncode": 1, "stdout": "", "maxrss": 0, "timed_out": False, "seconds": 1.0}
    ok = dict(base, stderr="myoforce id: error: in.sto: line 3: NaN (InputFileError)\n")
    assert kinds(ok) == set()
    assert kinds(dict(base, returncode=-11, stderr="")) >= {"signal"}
    assert kinds(dict(ok, timed_out=True, returncode=-9)) >= {"hang"}
    assert kinds(dict(ok, maxrss=3 * 1024 ** 3)) == {"memory"}
    assert kinds(dict(base, stderr="myoforce id: error: in.sto: bad (ValueError)\n")) == {"untyped_error"}
    assert kinds(dict(base, stderr="Traceback (most recent call last):\n  File x\nKeyError: 'a'\n")) >= {"untyped_error"}
    assert kinds(dict(base, stderr="myoforce id: error: other.sto: bad (InputFileError)\n")) == {"error_no_file"}
    assert "error_multiline" in kinds(dict(base, stderr="myoforce id: error: in.sto: x Thrown at a.cpp:3 (ModelError)\n"))
    assert kinds(dict(ok, stderr=ok["stderr"] + "[info] OpenSim log line\n")) == {"stderr_noise"}
    (tmp_path / "out" / "partial.sto").write_text("x")
    assert kinds(ok) == {"partial_output"}
    (tmp_path / "out" / "partial.sto").write_text("t\nendheader\ntime\ta\n0\tNaN\n")
    assert kinds(dict(base, returncode=0, stderr="")) == {"nonfinite_output"}
    (tmp_path / "out" / "partial.sto").write_text("t\nnan=marker not visible\nendheader\ntime\ta\n0\tNaN\n")
    assert kinds(dict(base, returncode=0, stderr="")) == set()
    (tmp_path / "out" / "partial.sto").unlink()
    (tmp_path / "out" / "s.json").write_text('{"a": Infinity}')
    assert kinds(dict(base, returncode=0, stderr="")) == {"nonfinite_output"}
    (tmp_path / "out" / "s.json").unlink()
    # exit 3 (incomplete, myoforce.cli.status): outputs written, the reason the last stderr line
    last = "myoforce solve: incomplete: 1 of 126 frames unsolved (--max-failed-frames 0)\n"
    (tmp_path / "out" / "forces.sto").write_text("t\nendheader\ntime\ta\n0\t1\n")
    assert kinds(dict(base, returncode=3, stderr="myoforce solve: warning: x\n" + last)) == set()
    assert kinds(dict(base, returncode=3, stderr=last + "myoforce solve: warning: x\n")) == {"untyped_error"}
    assert kinds(dict(base, returncode=3, stderr="")) == {"untyped_error"}
    (tmp_path / "out" / "forces.sto").write_text("t\nendheader\ntime\ta\n0\tinf\n")
    assert kinds(dict(base, returncode=3, stderr=last)) == {"nonfinite_output"}
    (tmp_path / "out" / "forces.sto").unlink()
    (tmp_path / "in.sto").write_text("changed")
    assert kinds(ok) == {"input_modified"}


def test_silent_wrong_result_check():
    fz = _harness()
    base = {"shape": [10, 3], "maxabs": 1.0, "t0": 0.0, "t1": 1.0, "nan_fraction": 0.0, "nonfinite": False}
    assert fz._series_differ(dict(base), base) is None
    assert "max |v|" in fz._series_differ(dict(base, maxabs=1000.0), base)  # a unit read 1000x off
    assert "time" in fz._series_differ(dict(base, t0=2.0, t1=3.0), base)     # a shifted time base
    case = {"operator": "c_param_value"}
    res = {"stdout": json.dumps({"series": dict(base), "plates": 0})}
    assert {p[0] for p in fz.api_problems(case, res, {"series": base, "plates": 2})} == {"silent_bad"}
    case = {"operator": "t_cell_bad"}  # a data cell changed: different data are expected
    assert fz.api_problems(case, {"stdout": json.dumps({"series": dict(base, maxabs=9e9)})}, {"series": base}) == []


def test_fuzz_run_fixed_seed_time_boxed(shared_data, tmp_path):
    shared_data("opensim-gait2392-subject01")  # skips (or fails under CI=true) without the data
    data = shared_data("equinus-gait-moissenet2019").parent
    env = dict(os.environ, PYTHONPATH=str(REPO / "src"), MYOFORCE_SHARED_DATA=str(data))
    proc = subprocess.run(
        [sys.executable, str(HARNESS), "--cases", "120", "--seed", "1", "--quick", "--jobs", "2",
         "--time-budget", "240", "--work", str(tmp_path / "work"), "--keep", str(tmp_path / "failures")],
        capture_output=True, text=True, env=env, timeout=1500)
    summary = proc.stdout
    assert "fuzz_inputs:" in summary, proc.stderr[-3000:]
    assert proc.returncode == 0, summary + proc.stderr[-3000:]
    fz = _harness()
    counts = {line.rsplit(None, 1)[0].strip(): line.rsplit(None, 1)[1] for line in summary.splitlines()
              if line.strip() and line.rsplit(None, 1)[0].strip() in fz.LABELS.values()}
    assert len(counts) == len(fz.PROBLEMS) and all(v == "0" for v in counts.values()), summary
    assert "BASELINE FAILURES" not in summary, summary
    n_cases = int(summary.split()[1])
    assert n_cases >= 30, summary  # the time box leaves enough cases to mean something
