"""Hostile-input fuzz harness: corrupted inputs through every reader and every ``myoforce`` command.

    python benchmarks/fuzz_inputs.py --cases 2000 --seed 1            # the acceptance run
    python benchmarks/fuzz_inputs.py --cases 150 --seed 1 --quick      # what the test suite runs
    python benchmarks/fuzz_inputs.py --cases 20000 --seed 7 --jobs 4   # release check (docs/robustness.md)

Each case takes one target (a reader called as ``benchmarks/fuzz_api.py`` does, or a command run as
a user runs it, ``myoforce <command> ...``), copies its valid inputs from the shared data into a
scratch folder, corrupts one of them with a mutation of ``benchmarks/fuzz_mutations.py`` (chosen
by a random generator seeded from ``--seed`` and the case number, so a case is reproducible on
its own) and runs the target in a subprocess with a time limit (a hang is killed) and an
address-space limit (``resource.setrlimit``). It then checks the promise of docs/robustness.md:

* no signal (a native crash), no hang, no peak memory above 2 GB;
* a failure is exactly one error line ``myoforce <command>: error: <message> (<Class>)`` whose class
  is one of myoforce's errors and whose message names the corrupted file and is not an OpenSim
  dump; no other output on stderr than one-line warnings;
* an exit-0 run writes no non-finite value that its file does not declare (``nan=`` header line),
  and a reader that accepts a file whose metadata only were corrupted returns the same data as
  for the original file (no silent wrong result);
* inputs are unchanged (SHA-256 before and after) and a failed run leaves no output file.

It prints a summary and exits 1 when any check failed. Failing cases are kept, with a
``repro.sh``, in ``--keep`` (default ``/tmp/myoforce-fuzz/failures``).
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import hashlib
import json
import math
import os
import random
import re
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import fuzz_mutations as fm  # noqa: E402

REPO = HERE.parent
MEMORY_LIMIT = 2 * 1024 ** 3          # peak RSS above this is "memory growth"
ADDRESS_SPACE = 8 * 1024 ** 3         # RLIMIT_AS of a case: a runaway allocation fails there
TYPED = {"MyoforceError", "InputDataError", "InputFileError", "ChannelError", "ModelError", "BackendConflictError",
         "PlateAssignmentError", "SolverError", "OutputError"}
#: C3D parameters that calibrate analog channels: a value the reader accepts changes the analogs legitimately
CALIBRATION = ("ANALOG:OFFSET", "ANALOG:SCALE", "ANALOG:GEN_SCALE")
DUMP_MARKERS = ("Thrown at", "SimTK Exception thrown", "In Object", "Traceback (most recent call last)")
PROBLEMS = ("signal", "hang", "memory", "untyped_error", "error_no_file", "error_multiline", "stderr_noise",
            "nonfinite_output", "silent_bad", "input_modified", "partial_output")
LABELS = {
    "signal": "signals (native crashes)", "hang": "hangs (time limit)", "memory": "memory growth > 2 GB",
    "untyped_error": "untyped errors", "error_no_file": "errors not naming the corrupted file",
    "error_multiline": "multi-line / dump errors", "stderr_noise": "other output on stderr",
    "nonfinite_output": "exit-0 runs with non-finite outputs", "silent_bad": "silent wrong results (readers)",
    "input_modified": "inputs modified", "partial_output": "partial outputs after a failure",
}


# ----------------------------------------------------------------------------- targets
@dataclass
class Target:
    name: str
    inputs: dict                 # role -> list of candidate source paths (relative to the data folder or cache)
    argv: list                   # with {role} placeholders; "myoforce" first for a command
    mutable: tuple
    weight: float = 1.0
    timeout: float = 150.0
    extra: dict = field(default_factory=dict)   # role -> (source, name) copied unchanged (files next to inputs)
    quick: bool = True           # part of the --quick (test-suite) selection


G = "opensim-gait2392-subject01"
GR = f"{G}/opensim-results"
E = "equinus-gait-moissenet2019"
C = "knee-grand-challenge-GC5-PS"


def targets() -> list[Target]:
    api = [sys.executable, str(HERE / "fuzz_api.py")]
    return [
        Target("api read_c3d", {"file": [f"{E}/static01_out.c3d", f"{E}/normal01_out.c3d", f"{C}/PS_ngait_og_ss1.c3d"]},
               api + ["read_c3d", "{file}"], ("file",), 4.0, 60),
        Target("api read_trc", {"file": [f"{G}/subject01_walk1.trc", f"{G}/subject01_static.trc", f"{C}/PS_ngait_og_ss1.trc"]},
               api + ["read_trc", "{file}"], ("file",), 2.0, 60),
        Target("api read_sto", {"file": [f"{GR}/subject01_walk1_ik.mot", f"{G}/subject01_walk1_grf.mot",
                                         f"{GR}/subject01_walk1_id.sto", f"{C}/PS_ngait_og_ss1_kinetics.mot"]},
               api + ["read_sto", "{file}"], ("file",), 2.0, 60),
        Target("api read_analog_csv", {"file": ["cache:subject01_walk1_grf.csv"]},
               api + ["read_analog_csv", "{file}"], ("file",), 1.0, 60),
        Target("api load_model", {"file": [f"{GR}/subject01_simbody_scaled_here.osim", f"{C}/model/GC5.osim"]},
               api + ["load_model", "{file}"], ("file",), 1.5, 90),
        Target("api read_muscle_parameters", {"file": [f"{G}/gait2392_thelen2003muscle.osim"]},
               api + ["read_muscle_parameters", "{file}"], ("file",), 0.5, 90),
        Target("api read_ik_tasks", {"file": [f"{G}/subject01_Setup_IK.xml"]},
               api + ["read_ik_tasks", "{file}"], ("file",), 0.5, 60),
        Target("api read_actuators_xml", {"file": [f"{G}/gait2392_SO_Residual_Actuators.xml"]},
               api + ["read_actuators_xml", "{file}"], ("file",), 0.5, 60),
        Target("info", {"file": [f"{E}/normal01_out.c3d", f"{G}/subject01_walk1.trc", f"{GR}/subject01_walk1_ik.mot"]},
               ["myoforce", "info", "{file}"], ("file",), 1.5, 60),
        Target("emg", {"c3d": [f"{E}/normal01_out.c3d"]},
               ["myoforce", "emg", "{c3d}", "--preset", "hp30_lp6_o4", "--normalize", "peak", "--out", "out/emg.sto"],
               ("c3d",), 1.0, 90),
        Target("scale", {"model": [f"{G}/gait2392_thelen2003muscle.osim"], "static": [f"{G}/subject01_static.trc"],
                         "setup": [f"{G}/subject01_Setup_Scale.xml"], "markerset": [f"{G}/gait2392_Scale_MarkerSet.xml"]},
               ["myoforce", "scale", "--model", "{model}", "--static", "{static}", "--setup", "{setup}",
                "--out", "out/scaled.osim"], ("model", "static", "setup", "markerset"), 1.0, 150, quick=False),
        Target("ik", {"model": [f"{GR}/subject01_simbody_scaled_here.osim"], "markers": [f"{G}/subject01_walk1.trc"],
                      "tasks": [f"{G}/subject01_Setup_IK.xml"]},
               ["myoforce", "ik", "--model", "{model}", "--markers", "{markers}", "--tasks", "{tasks}",
                "--time-range", "0.6", "0.8", "--out", "out/ik.mot"], ("model", "markers", "tasks"), 1.0, 150,
               quick=False),
        Target("id", {"model": [f"{GR}/subject01_simbody_scaled_here.osim"], "kinematics": [f"{GR}/subject01_walk1_ik.mot"],
                      "grf": [f"{G}/subject01_walk1_grf.mot"], "loads": [f"{G}/subject01_walk1_grf.xml"]},
               ["myoforce", "id", "--model", "{model}", "--kinematics", "{kinematics}", "--grf", "{grf}",
                "--external-loads", "{loads}", "--lowpass", "6", "--out", "out/id.sto"],
               ("model", "kinematics", "grf", "loads"), 1.2, 150),
        Target("geometry", {"model": [f"{GR}/subject01_simbody_scaled_here.osim"],
                            "kinematics": [f"{GR}/subject01_walk1_ik.mot"]},
               ["myoforce", "geometry", "--model", "{model}", "--kinematics", "{kinematics}", "--out", "out/geo"],
               ("model", "kinematics"), 0.8, 150, quick=False),
        Target("solve", {"model": [f"{GR}/subject01_simbody_scaled_here.osim"], "kinematics": [f"{GR}/subject01_walk1_ik.mot"],
                         "moments": [f"{GR}/subject01_walk1_id.sto"], "actuators": [f"{G}/gait2392_SO_Residual_Actuators.xml"]},
               ["myoforce", "solve", "--model", "{model}", "--kinematics", "{kinematics}", "--moments", "{moments}",
                "--method", "so-II", "--lowpass", "6", "--actuators", "{actuators}", "--out", "out/so", "--no-progress"],
               ("model", "kinematics", "moments", "actuators"), 1.2, 150),
        Target("contact", {"model": [f"{GR}/subject01_simbody_scaled_here.osim"], "kinematics": [f"{GR}/subject01_walk1_ik.mot"],
                           "forces": [f"{GR}/subject01_walk1_StaticOptimization_force.sto"],
                           "grf": [f"{G}/subject01_walk1_grf.mot"], "loads": [f"{G}/subject01_walk1_grf.xml"],
                           "actuators": [f"{G}/gait2392_SO_Residual_Actuators.xml"]},
               ["myoforce", "contact", "--model", "{model}", "--kinematics", "{kinematics}", "--forces", "{forces}",
                "--grf", "{grf}", "--external-loads", "{loads}", "--actuators", "{actuators}", "--lowpass", "6",
                "--out", "out/contact.sto"], ("model", "kinematics", "forces", "grf", "loads", "actuators"), 1.2, 150),
        Target("run", {"model": ["cache:example_model.osim"], "trial": [f"{E}/normal01_out.c3d"],
                       "static": [f"{E}/static01_out.c3d"]},
               ["myoforce", "run", "--model", "{model}", "--trial", "{trial}", "--static", "{static}",
                "--methods", "so-II", "--out", "out/run", "--no-progress"], ("trial", "static", "model"), 0.3, 300,
               extra={"profile": "cache:example_model.myoforce.toml", "setup": "cache:example_model_scale_setup.xml"},
               quick=False),
        Target("emg-driven predict", {"params": ["cache:params.json"], "trial": [f"{C}/PS_ngait_og_ss9.c3d"]},
               ["myoforce", "emg-driven", "predict", "--params", "{params}", "--trial", "{trial}", "--out", "out/pred"],
               ("params", "trial", "kinematics", "kinetics", "trc"), 0.3, 300,
               extra={"kinematics": f"{C}/PS_ngait_og_ss9_kinematics.mot", "kinetics": f"{C}/PS_ngait_og_ss9_kinetics.mot",
                      "trc": f"{C}/PS_ngait_og_ss9.trc"}, quick=False),
        Target("emg-driven calibrate", {"model": [f"{C}/model/GC5.osim"], "trial": [f"{C}/PS_ngait_og_ss1.c3d"]},
               ["myoforce", "emg-driven", "calibrate", "--model", "{model}", "--trials", "{trial}", "--coordinates",
                "knee_angle_l", "--delays", "20", "--starts", "1", "--out", "out/params.json"],
               ("trial", "kinematics", "kinetics", "model"), 0.08, 400,
               extra={"kinematics": f"{C}/PS_ngait_og_ss1_kinematics.mot", "kinetics": f"{C}/PS_ngait_og_ss1_kinetics.mot",
                      "trc": f"{C}/PS_ngait_og_ss1.trc"}, quick=False),
    ]


# ----------------------------------------------------------------------------- running one process
def _limits():
    os.setsid()
    resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))


def run_process(argv, cwd, timeout, env) -> dict:
    """Run ``argv`` with limits; returncode (negative: signal), stdout, stderr, peak RSS (bytes),
    whether it was killed at the time limit, wall time."""
    t0 = time.monotonic()
    p = subprocess.Popen(argv, cwd=cwd, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, preexec_fn=_limits)
    out, err = [], []

    def drain(stream, sink):
        while True:
            chunk = stream.read(65536)
            if not chunk:
                break
            if sum(len(c) for c in sink) < 1 << 20:
                sink.append(chunk)

    readers = [threading.Thread(target=drain, args=(p.stdout, out), daemon=True),
               threading.Thread(target=drain, args=(p.stderr, err), daemon=True)]
    for r in readers:
        r.start()
    timed_out = False
    while True:
        pid, status, usage = os.wait4(p.pid, os.WNOHANG)
        if pid:
            break
        if time.monotonic() - t0 > timeout:
            timed_out = True
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            pid, status, usage = os.wait4(p.pid, 0)
            break
        time.sleep(0.05)
    try:  # a grandchild (the CasADi worker) may outlive a killed child
        os.killpg(p.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    for r in readers:
        r.join(timeout=5)
    p.returncode = -os.WTERMSIG(status) if os.WIFSIGNALED(status) else os.WEXITSTATUS(status)
    return {"returncode": p.returncode, "stdout": b"".join(out).decode("utf-8", "replace"),
            "stderr": b"".join(err).decode("utf-8", "replace"), "maxrss": usage.ru_maxrss * 1024,
            "timed_out": timed_out, "seconds": time.monotonic() - t0}


# ----------------------------------------------------------------------------- checks
def _hashes(folder: Path) -> dict:
    out = {}
    for p in sorted(folder.rglob("*")):
        if "out" in p.relative_to(folder).parts[:1]:
            continue
        if p.is_symlink() or not p.is_file():
            out[str(p.relative_to(folder))] = "special:" + ("link" if p.is_symlink() else "other")
            continue
        out[str(p.relative_to(folder))] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def _table_nonfinite(path: Path) -> str | None:
    """Why an output table holds an undeclared non-finite value, or None."""
    text = path.read_text(errors="replace")
    lines = text.splitlines()
    declared = False
    start = 0
    if path.suffix.lower() in (".sto", ".mot"):
        end = next((i for i, ln in enumerate(lines) if ln.strip().lower() == "endheader"), None)
        if end is None:
            return "no endheader"
        declared = any(ln.startswith("nan=") and ln[4:].strip() for ln in lines[:end])
        start = end + 2
    elif path.suffix.lower() == ".csv":
        start = 2
    elif path.suffix.lower() == ".trc":
        start = 5
        declared = True  # TRC: NaN is a marker not visible (the format's own convention)
    for k, ln in enumerate(lines[start:], start + 1):
        for tok in re.split(r"[\t,\s]+", ln.strip()):
            low = tok.lower()
            if low in ("inf", "-inf", "+inf", "infinity", "-infinity"):
                return f"line {k}: {tok}"
            if low in ("nan", "-nan") and not declared:
                return f"line {k}: NaN without a nan= header line"
    return None


def _json_nonfinite(path: Path) -> str | None:
    bad = []
    try:
        json.loads(path.read_text(errors="replace"), parse_constant=lambda c: bad.append(c))
    except json.JSONDecodeError as exc:
        return f"not valid JSON ({exc})"
    return f"{bad[0]} in JSON" if bad else None


def output_problems(out: Path) -> list[str]:
    found = []
    for p in sorted(out.rglob("*")):
        if not p.is_file():
            continue
        why = None
        suffix = p.suffix.lower()
        if suffix in (".sto", ".mot", ".csv", ".trc"):
            why = _table_nonfinite(p)
        elif suffix == ".json":
            why = _json_nonfinite(p)
        elif suffix == ".osim":
            try:
                from myoforce.io.files import check_xml_file

                check_xml_file(p, "model output")
            except Exception as exc:  # noqa: BLE001 - any refusal is a finding
                why = str(exc)
        if why:
            found.append(f"{p.relative_to(out)}: {why}")
    return found


INCOMPLETE = 3  # myoforce.cli.status.INCOMPLETE
INCOMPLETE_LINE = re.compile(r"^myoforce \S+(?: \S+)?: incomplete: .+$")
ERROR_LINE = re.compile(r"^myoforce (\S+(?: \S+)?): (internal )?error: (.*) \((\w+)\)(; this is a bug.*)?$")


def classify(case: dict, res: dict, mutated_name: str, baseline: dict | None, folder: Path, before: dict) -> list:
    problems = []
    rc = res["returncode"]
    if res["timed_out"]:
        problems.append(("hang", f"killed after {res['seconds']:.0f} s"))
    elif rc < 0:
        problems.append(("signal", f"signal {-rc} ({signal.Signals(-rc).name if -rc in signal.Signals._value2member_map_ else '?'})"))
    if res["maxrss"] > MEMORY_LIMIT:
        problems.append(("memory", f"peak RSS {res['maxrss'] / 1e9:.2f} GB"))
    lines = [ln for ln in res["stderr"].splitlines() if ln.strip()]
    errors = [ln for ln in lines if ": error:" in ln or ": internal error:" in ln]
    # warnings: "myoforce <command>: warning: ..." (and "warning: ..." as some commands print a solver's
    # summary); anything else (a traceback, a native library's log) is noise
    others = [ln for ln in lines if ln not in errors and not re.match(r"^(myoforce \S+(?: \S+)?: )?warning: ", ln)]
    incomplete = [ln for ln in lines if INCOMPLETE_LINE.match(ln)]
    if rc == INCOMPLETE and not res["timed_out"]:
        # outputs written but work left undone (a failed frame is reported, not dropped): the reason
        # is the last stderr line; the outputs must be as finite as an exit-0 run's
        if errors or len(incomplete) != 1 or lines[-1] != incomplete[0]:
            problems.append(("untyped_error", f"exit 3 without one final 'incomplete:' line; stderr ends "
                                              f"{res['stderr'][-300:]!r}"))
        others = [ln for ln in others if ln not in incomplete]
        if others:
            problems.append(("stderr_noise", others[0][:200]))
        for why in output_problems(folder / "out"):
            problems.append(("nonfinite_output", why))
    elif rc > 0 and not res["timed_out"]:
        if len(errors) != 1:
            problems.append(("error_multiline" if len(errors) > 1 else "untyped_error",
                             f"{len(errors)} error lines; stderr ends {res['stderr'][-300:]!r}"))
        else:
            m = ERROR_LINE.match(errors[0])
            if not m or m.group(2) or m.group(4) not in TYPED:
                problems.append(("untyped_error", errors[0][:300]))
            else:
                message = m.group(3)
                if mutated_name not in message:
                    problems.append(("error_no_file", errors[0][:300]))
                if len(message) > 2000 or any(d in message for d in DUMP_MARKERS):
                    problems.append(("error_multiline", errors[0][:300]))
        if others:
            problems.append(("stderr_noise", others[0][:200]))
        files = [p for p in (folder / "out").rglob("*") if p.is_file()]
        if files:
            problems.append(("partial_output", ", ".join(str(p.relative_to(folder)) for p in files[:5])))
    elif rc == 0:
        if others:
            problems.append(("stderr_noise", others[0][:200]))
        for why in output_problems(folder / "out"):
            problems.append(("nonfinite_output", why))
        if case["api"]:
            # a reader that reported a repair (a warning line) has not changed its data silently
            warned = any(re.match(r"^myoforce \S+: warning: ", ln) for ln in lines)
            problems += api_problems(case, res, None if warned else baseline)
    after = _hashes(folder)
    changed = [k for k, v in before.items() if after.get(k) != v]
    if changed:
        problems.append(("input_modified", ", ".join(changed[:5])))
    return problems


def _series_differ(a, b) -> str | None:
    if a is None or b is None:
        return None if a is b else f"series present {a is not None} vs baseline {b is not None}"
    if a["shape"] != b["shape"]:
        return f"shape {a['shape']} vs baseline {b['shape']}"
    if b["maxabs"] > 0 and not (0.1 <= a["maxabs"] / b["maxabs"] <= 10):
        return f"max |v| {a['maxabs']:.6g} vs baseline {b['maxabs']:.6g}"
    span = (b["t1"] or 0) - (b["t0"] or 0)
    tol = max(1e-6, 0.01 * span)
    if b["t0"] is not None and (abs(a["t0"] - b["t0"]) > tol or abs(a["t1"] - b["t1"]) > tol):
        return f"time {a['t0']:.6g}-{a['t1']:.6g} s vs baseline {b['t0']:.6g}-{b['t1']:.6g} s"
    if a["nan_fraction"] > b["nan_fraction"] + 0.5:
        return f"NaN fraction {a['nan_fraction']:.2f} vs baseline {b['nan_fraction']:.2f}"
    return None


def api_problems(case, res, baseline) -> list:
    try:
        summary = json.loads(res["stdout"].strip().splitlines()[-1])
    except (json.JSONDecodeError, IndexError):
        return [("untyped_error", f"no summary printed: {res['stdout'][-200:]!r}")]
    found = []
    for key, value in summary.items():
        items = value if isinstance(value, list) else [value]
        if key == "nonfinite" and value:
            found.append(("nonfinite_output", "reader returned a non-finite value"))
        for item in items:
            if isinstance(item, dict) and item.get("nonfinite"):
                found.append(("nonfinite_output", f"{key}: non-finite value without a declared meaning"))
    if baseline is not None and case["operator"] in fm.METADATA_MUTATIONS:
        # a relabelled channel legitimately changes which channels are recognised as EMG
        series_keys = ("markers", "analogs", "series") if case["operator"] == "c_param_string" else \
            ("markers", "analogs", "emg", "series")
        if case["operator"] == "c_param_value" and case.get("mutation", "").startswith(CALIBRATION):
            # a calibration within the format's range (ANALOG:OFFSET 32767, SCALE -1) is applied as the
            # C3D format defines it: the reader cannot tell it from a real one (docs/robustness.md)
            series_keys = tuple(k for k in series_keys if k not in ("analogs", "emg"))
        for key in series_keys:
            if key in summary or key in baseline:
                why = _series_differ(summary.get(key), baseline.get(key))
                if why:
                    found.append(("silent_bad", f"{key}: {why}"))
        for key in ("plates", "events", "bodies", "coordinates", "muscles", "actuators", "markers"):
            if isinstance(baseline.get(key), int) and summary.get(key) != baseline.get(key):
                found.append(("silent_bad", f"{key}: {summary.get(key)} vs baseline {baseline.get(key)}"))
    return found


# ----------------------------------------------------------------------------- cases
def _resolve(source: str, data: Path, cache: Path) -> Path:
    return cache / source[6:] if source.startswith("cache:") else data / source


def copy_inputs(target: Target, folder: Path, pick, data: Path, cache: Path) -> dict:
    """A fresh ``folder`` with ``out/`` and the target's inputs (``pick(role, sources)`` chooses one
    source per role) and extra files; returns role -> file name."""
    if folder.exists():
        shutil.rmtree(folder)
    (folder / "out").mkdir(parents=True)
    names = {}
    for role, sources in target.inputs.items():
        src = _resolve(pick(role, sources), data, cache)
        shutil.copy(src, folder / src.name)
        names[role] = src.name
    for role, source in target.extra.items():
        src = _resolve(source, data, cache)
        shutil.copy(src, folder / src.name)
        names[role] = src.name
    return names


def build_case(index: int, seed: int, tlist, weights, data: Path, cache: Path, root: Path) -> dict:
    rng = random.Random(f"{seed}:{index}")
    target = rng.choices(tlist, weights=weights)[0]
    folder = root / f"case{index:05d}"
    names = copy_inputs(target, folder, lambda role, sources: rng.choice(sources), data, cache)
    if target.name == "scale":  # the setup names its marker set file; keep the names consistent
        names["markerset"] = "gait2392_Scale_MarkerSet.xml"
    role = rng.choice([r for r in target.mutable if r in names])
    path = folder / names[role]
    blob, operator, desc = fm.mutate(rng, path.read_bytes(), names[role])
    if operator == "special":
        desc = fm.make_special(path, desc)
    else:
        path.write_bytes(blob)
    argv = [a.format(**names) if "{" in a else a for a in target.argv]
    return {"index": index, "target": target.name, "role": role, "file": names[role], "operator": operator,
            "mutation": desc, "argv": argv, "folder": str(folder), "timeout": target.timeout,
            "api": target.argv[0] == sys.executable, "variant": names.get("file", "")}


def run_case(case: dict, env, baselines: dict) -> dict:
    folder = Path(case["folder"])
    before = _hashes(folder)
    res = run_process(case["argv"], folder, case["timeout"], env)
    baseline = baselines.get((case["target"], case["variant"]))
    problems = classify(case, res, case["file"], baseline, folder, before)
    case.update({"returncode": res["returncode"], "seconds": round(res["seconds"], 2),
                 "maxrss_mb": round(res["maxrss"] / 1e6, 1), "problems": problems,
                 "stderr": res["stderr"][-2000:], "stdout": res["stdout"][-1000:]})
    return case


def keep_failure(case: dict, keep: Path) -> None:
    dest = keep / f"case{case['index']:05d}"
    if dest.exists():
        shutil.rmtree(dest)
    folder = Path(case["folder"])
    dest.mkdir(parents=True)
    mutated = folder / case["file"]
    if mutated.is_file() and not mutated.is_symlink() and mutated.stat().st_size < 50_000_000:
        shutil.copy(mutated, dest / case["file"])
    (dest / "case.json").write_text(json.dumps(case, indent=1, default=str))
    argv = " ".join(f"'{a}'" if " " in a else a for a in case["argv"])
    (dest / "repro.sh").write_text(
        "#!/bin/sh\n# " + f"{case['target']}: {case['role']} {case['file']}: {case['mutation']}\n"
        f"# problems: {case['problems']}\n# inputs: the unmutated files come from the shared data; the case folder "
        f"was {case['folder']}\ncd {case['folder']} && {argv}\n")


def prepare_cache(data: Path, cache: Path, env, tlist) -> None:
    """Inputs derived once from the shared data: a GRF CSV, the example model, EMG-driven parameters."""
    cache.mkdir(parents=True, exist_ok=True)
    code = (
        "import sys, shutil\n"
        "from myoforce.io import read_sto, write_csv\n"
        "from myoforce.examples import example_model_path\n"
        f"ts = read_sto(r'{data / G / 'subject01_walk1_grf.mot'}')\n"
        f"write_csv(r'{cache / 'subject01_walk1_grf.csv'}', ts)\n"
        f"shutil.copy(example_model_path(), r'{cache / 'example_model.osim'}')\n"
        "try:  # the example model's profile and scale setup beside the copy (the pipeline reads them there)\n"
        "    from myoforce.examples.profile import write_example_profile\n"
        f"    write_example_profile(r'{cache / 'example_model.osim'}')\n"
        "except ImportError:\n"
        "    pass\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, env=env)
    if any(t.name == "emg-driven predict" for t in tlist) and not (cache / "params.json").is_file():
        folder = Path(tempfile.mkdtemp(prefix="calib_", dir=cache))
        for name in ("PS_ngait_og_ss1.c3d", "PS_ngait_og_ss1_kinematics.mot", "PS_ngait_og_ss1_kinetics.mot",
                     "PS_ngait_og_ss1.trc"):
            shutil.copy(data / C / name, folder / name)
        subprocess.run(["myoforce", "emg-driven", "calibrate", "--model", str(data / C / "model" / "GC5.osim"),
                        "--trials", "PS_ngait_og_ss1.c3d", "--coordinates", "knee_angle_l", "--delays", "20",
                        "--starts", "1", "--out", str(cache / "params.json")], cwd=folder, env=env, check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def baseline_runs(tlist, data, cache, root, env) -> tuple[dict, list]:
    """Every target once on its unmutated inputs (each variant for readers): must succeed with finite
    outputs; the reader summaries are the reference for the silent-wrong-result check."""
    summaries, failures = {}, []
    for t in tlist:
        variants = t.inputs.get("file", [None]) if t.argv[0] == sys.executable else [None]
        for variant in variants:
            folder = root / f"baseline_{re.sub(r'[^A-Za-z0-9]+', '_', t.name)}_{len(summaries)}"
            names = copy_inputs(t, folder, lambda role, sources: variant if (variant and role == "file") else sources[0],
                                data, cache)
            argv = [a.format(**names) if "{" in a else a for a in t.argv]
            res = run_process(argv, folder, t.timeout * 2, env)
            bad = output_problems(folder / "out")
            # exit 3: the valid trial has frames a method leaves unsolved (reported): still a baseline
            if res["returncode"] not in (0, INCOMPLETE) or bad:
                failures.append(f"{t.name} {names}: exit {res['returncode']} {bad} {res['stderr'][-400:]!r}")
            elif t.argv[0] == sys.executable:
                summaries[(t.name, names["file"])] = json.loads(res["stdout"].strip().splitlines()[-1])
            shutil.rmtree(folder, ignore_errors=True)
    return summaries, failures


def demo_check(root, env) -> str | None:
    """``myoforce demo`` takes no input file: it is run once, and must exit 0 with finite outputs."""
    folder = root / "demo"
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    res = run_process(["myoforce", "demo", "--out", "out", "--methods", "so-II", "--no-progress"], folder, 600, env)
    bad = output_problems(folder / "out") if (folder / "out").exists() else ["no output"]
    shutil.rmtree(folder, ignore_errors=True)
    if res["returncode"] != 0 or bad:
        return f"demo: exit {res['returncode']} {bad} {res['stderr'][-300:]!r}"
    return None


def find_data(arg) -> Path:
    if arg:
        return Path(arg)
    env = os.environ.get("MYOFORCE_SHARED_DATA")
    return Path(env) if env else (REPO / ".." / "shared" / "data").resolve()


def summarize(results, seconds, args, tlist, baseline_failures, demo) -> tuple[str, int]:
    counts = {k: 0 for k in PROBLEMS}
    for r in results:
        for kind in {p[0] for p in r["problems"]}:
            counts[kind] += 1
    n_err = sum(1 for r in results if r["returncode"] > 0 and r["returncode"] != INCOMPLETE and not r["problems"])
    n_ok = sum(1 for r in results if r["returncode"] == 0 and not r["problems"])
    n_incomplete = sum(1 for r in results if r["returncode"] == INCOMPLETE and not r["problems"])
    lines = [f"fuzz_inputs: {len(results)} cases, seed {args.seed}, {len(tlist)} targets, "
             f"{seconds:.0f} s ({args.jobs} jobs)"]
    if baseline_failures:
        lines.append(f"  BASELINE FAILURES ({len(baseline_failures)}): " + "; ".join(baseline_failures)[:2000])
    if demo:
        lines.append(f"  DEMO FAILURE: {demo}")
    for k in PROBLEMS:
        lines.append(f"  {LABELS[k]:<40s} {counts[k]}")
    lines.append(f"  {'typed one-line errors (ok)':<40s} {n_err}")
    lines.append(f"  {'exit 0 with finite outputs (ok)':<40s} {n_ok}")
    lines.append(f"  {'exit 3, incomplete, reported (ok)':<40s} {n_incomplete}")
    lines.append(f"  {'inputs unchanged':<40s} {'yes' if counts['input_modified'] == 0 else 'NO'}")
    lines.append(f"  {'no partial output after a failure':<40s} {'yes' if counts['partial_output'] == 0 else 'NO'}")
    per = {}
    for r in results:
        d = per.setdefault(r["target"], [0, 0, 0])
        d[0] += 1
        d[1 if not r["problems"] else 2] += 1
    lines.append("  per target (cases / clean / with problems):")
    for name, (n, clean, bad) in sorted(per.items()):
        lines.append(f"    {name:<28s} {n:5d} {clean:5d} {bad:5d}")
    peak = max((r["maxrss_mb"] for r in results), default=0.0)
    lines.append(f"  peak memory of a case: {peak:.0f} MB; slowest case: "
                 f"{max((r['seconds'] for r in results), default=0):.1f} s")
    failed = sum(counts.values()) + len(baseline_failures) + (1 if demo else 0)
    return "\n".join(lines), (1 if failed else 0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="only the fast targets (readers, info, emg, id, solve, contact)")
    ap.add_argument("--targets", default=None, help="comma-separated target names (default: all)")
    ap.add_argument("--time-budget", type=float, default=None, help="stop starting cases after this many seconds")
    ap.add_argument("--data", default=None, help="shared data folder (default $MYOFORCE_SHARED_DATA or ../shared/data)")
    ap.add_argument("--work", default=None, help="scratch folder (default a new folder in $TMPDIR)")
    ap.add_argument("--keep", default="/tmp/myoforce-fuzz/failures", help="where failing cases are kept")
    ap.add_argument("--skip-baseline", action="store_true", help="do not run the unmutated baselines and the demo")
    ap.add_argument("--report", default=None, help="also write every case as JSON lines here")
    ap.add_argument("--first", type=int, default=0, help="index of the first case (to rerun one case: --first K --cases 1)")
    args = ap.parse_args(argv)

    data = find_data(args.data)
    if not data.is_dir():
        print(f"fuzz_inputs: shared data folder {data} not found (set MYOFORCE_SHARED_DATA)", file=sys.stderr)
        return 2
    root = Path(args.work) if args.work else Path(tempfile.mkdtemp(prefix="myoforce-fuzz-"))
    root.mkdir(parents=True, exist_ok=True)
    cache = root / "cache"
    env = dict(os.environ)
    env.setdefault("PYTHONPATH", str(REPO / "src"))
    env["OMP_NUM_THREADS"] = env.get("OMP_NUM_THREADS", "1")
    env["OPENBLAS_NUM_THREADS"] = env.get("OPENBLAS_NUM_THREADS", "1")
    tlist = targets()
    if args.quick:
        tlist = [t for t in tlist if t.quick]
    if args.targets:
        wanted = {x.strip() for x in args.targets.split(",")}
        tlist = [t for t in tlist if t.name in wanted]
    weights = [t.weight for t in tlist]
    t0 = time.monotonic()
    prepare_cache(data, cache, env, tlist)
    baselines, baseline_failures, demo = {}, [], None
    if not args.skip_baseline:
        baselines, baseline_failures = baseline_runs(tlist, data, cache, root, env)
        if not args.quick and not args.targets:
            demo = demo_check(root, env)
    keep = Path(args.keep)
    results = []
    lock = threading.Lock()

    def one(i):
        if args.time_budget and time.monotonic() - t0 > args.time_budget:
            return None
        case = build_case(i, args.seed, tlist, weights, data, cache, root)
        done = run_case(case, env, baselines)
        if done["problems"]:
            with lock:
                keep_failure(done, keep)
        shutil.rmtree(done["folder"], ignore_errors=True)
        return done

    with cf.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        futures = [pool.submit(one, i) for i in range(args.first, args.first + args.cases)]
        for fut in cf.as_completed(futures):
            r = fut.result()
            if r is None:
                continue
            results.append(r)
            if r["problems"]:
                print(f"case {r['index']} {r['target']} {r['role']} {r['file']} [{r['mutation']}]: "
                      f"{r['problems'][0][0]}: {r['problems'][0][1][:200]}", file=sys.stderr, flush=True)
    results.sort(key=lambda r: r["index"])
    if args.report:
        with open(args.report, "w") as fh:
            for r in results:
                fh.write(json.dumps(r, default=str) + "\n")
    text, status = summarize(results, time.monotonic() - t0, args, tlist, baseline_failures, demo)
    print(text)
    if not args.work:
        shutil.rmtree(root, ignore_errors=True)
    return status


if __name__ == "__main__":
    sys.exit(main())
