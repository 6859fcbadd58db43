"""Cohort wall time: ``myoforce batch`` (2 workers) vs one ``myoforce run`` process per trial vs
OpenSim 4.6's IK + ID + SO + JointReaction tools, one process per trial.

Run:  python benchmarks/bench_batch.py [--equinus N] [--gc5 N] [--work DIR] [--keep]
      (default: every trial: the 10 equinus trials and the 5 GC5-PS trials)

Trials (shared data, PROVENANCE.md of each):
* equinus-gait-moissenet2019: every normal* and equinus* C3D; the built-in example model
  (``myoforce.examples.example_model_path()``) scaled to static01_out.c3d;
* knee-grand-challenge-GC5-PS: every PS_ngait_og_ss* C3D with model/GC5.osim (scaled by the study),
  its 15 EMG channels mapped as in tests/test_pipeline_run_gc5.py (benchmarks/batch_gc5_emg.toml).
The manifest is that of benchmarks/batch_equinus_gc5.toml (written with absolute paths, and for a
subset with --equinus/--gc5).
One method, ``so-opensim`` (OpenSim's StaticOptimization criterion: sum of squared activations with
the muscles' force-length-velocity), so that all three compute the same kind of solution.

Timed, each as whole processes from start to exit (``time.perf_counter`` around ``subprocess.run``):
1. ``myoforce batch MANIFEST --out DIR --workers 2``: every trial (subject scaled once), per-trial
   reports, summary, group report. Per trial = wall time / number of trials.
2. the same command again, nothing changed: the skip time.
2b. the batch again into a new folder with ``trial_report = false`` (every file of each trial but its
   report.html; the group report is written): compared with OpenSim's tools, which write no report.
3. one ``myoforce run`` process per trial, one after the other, with the same configuration
   (``--static`` for the equinus trials: each run scales, as it does without a batch).
4. OpenSim: per trial one ``python`` process that runs InverseKinematicsTool, InverseDynamicsTool,
   AnalyzeTool + StaticOptimization and AnalyzeTool + JointReaction from setup files written like
   those of opensim-gait2392-subject01 (the scaled model of each subject; the IK tasks of the GC5
   study, database_IK_Tasks.xml, and every marker of the example model at weight 1; coordinates
   low-passed at 6 Hz by the tools; activation exponent 2, muscle physiology on; reserve
   CoordinateActuators where the batch adds them: 1 N*m on every muscle-spanned coordinate of the
   example model with no actuator, its pelvis residuals at 1000; GC5.osim's own 19 actuators).
   The inputs OpenSim cannot read from a C3D are written beforehand and not timed: the TRC
   (equinus: moved onto the planar model's sagittal plane, as myoforce does; GC5: the dataset's own
   .trc of the same trial), the GRF .mot and its ExternalLoads .xml (plates assigned to the feet and
   low-passed at 6 Hz by ``myoforce.contact``, as in the GC5 harness). The scaling is not timed for
   OpenSim (done once per subject, by the batch).

Prints per-trial wall times, the ratios (run / batch, OpenSim / batch) and ``uptime`` before and after
(the machine's load matters: the lead re-runs it on a quiet machine for the numbers that count).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
SHARED = Path(os.environ.get("MYOFORCE_SHARED_DATA", HERE.parents[1] / "shared" / "data"))
EQUINUS = SHARED / "equinus-gait-moissenet2019"
GC5 = SHARED / "knee-grand-challenge-GC5-PS"
METHOD = "so-opensim"

#: the GC5 subject's run configuration (EMG mapping), shared with the acceptance manifest
GC5_CONFIG = HERE / "batch_gc5_emg.toml"


def _uptime() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()


def _timed(cmd, **kw) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, **kw)
    return time.perf_counter() - t0, proc


def _trials(n_equinus: int | None, n_gc5: int | None):
    eq = sorted(EQUINUS.glob("normal*_out.c3d")) + sorted(EQUINUS.glob("equinus*_out.c3d"))
    gc = sorted(GC5.glob("PS_ngait_og_ss*.c3d"), key=lambda p: int(p.stem.split("ss")[1]))
    return eq[:n_equinus] if n_equinus is not None else eq, gc[:n_gc5] if n_gc5 is not None else gc


def write_manifest(work: Path, eq, gc, *, trial_report: bool = True) -> Path:
    text = [f'name = "equinus + GC5-PS benchmark"\nmethods = ["{METHOD}"]\n'
            f'trial_report = {str(trial_report).lower()}\n']
    if eq:
        text.append(f'[[subject]]\nname = "equinus"\nmodel = "builtin:example"\nstatic = "{EQUINUS / "static01_out.c3d"}"\n'
                    'side = "r"\nconfig = { emg = { above_nyquist = "clip" } }\n')
        text += [f'[[subject.trial]]\ntrial = "{p}"\n' for p in eq]
    if gc:
        text.append(f'[[subject]]\nname = "GC5"\nmodel = "{GC5 / "model" / "GC5.osim"}"\nside = "l"\n'
                    f'config = "{GC5_CONFIG}"\n')
        text += [f'[[subject.trial]]\ntrial = "{p}"\n' for p in gc]
    path = work / ("batch.toml" if trial_report else "batch_no_trial_reports.toml")
    path.write_text("".join(text))
    return path


# ----------------------------------------------------------------------------------- OpenSim's tools
def _reserve_actuators(model_path: Path, out: Path) -> Path | None:
    """CoordinateActuators where the batch's problem has reserves (none when the model has its own)."""
    from myoforce.backends import import_opensim
    from myoforce.model.osim import floating_base_coordinates, load_model

    osim = import_opensim()
    m = load_model(model_path)
    om = m.opensim_model
    acts = om.getActuators()
    if any(osim.CoordinateActuator.safeDownCast(acts.get(i)) is not None for i in range(acts.getSize())):
        return None  # GC5.osim: the study's 19 actuators
    base = set(floating_base_coordinates(om))
    fs = osim.ForceSet()
    for c in m.coordinates:
        if c.locked or c.constrained:
            continue
        a = osim.CoordinateActuator(c.name)
        a.setName(f"{c.name}_reserve")
        a.setOptimalForce(1000.0 if c.name in base else 1.0)
        a.setMinControl(-float("inf"))
        a.setMaxControl(float("inf"))
        fs.cloneAndAppend(a)
    fs.printToXML(str(out))
    return out


def prepare_opensim(work: Path, batch_out: Path, eq, gc) -> list[Path]:
    """One folder per trial with the TRC, GRF .mot, ExternalLoads .xml and the four setup files."""
    from myoforce.backends import import_opensim
    from myoforce.contact import prepare_external_loads
    from myoforce.io.c3d import read_c3d
    from myoforce.io.sto import read_sto
    from myoforce.io.trc import write_trc
    from myoforce.model.osim import load_model
    from myoforce.model.profile import read_model_profile
    from myoforce.pipeline.stages import model_frame
    from myoforce.examples import example_model_path

    osim = import_opensim()
    folders = []
    subjects = []
    if eq:
        subjects.append(("equinus", batch_out / "equinus" / "scaled_model.osim", eq))
    if gc:
        subjects.append(("GC5", GC5 / "model" / "GC5.osim", gc))
    profile = read_model_profile(example_model_path())
    for subject, model_path, trials in subjects:
        model = load_model(model_path)
        acts = _reserve_actuators(model_path, work / f"{subject}_reserves.xml")
        for c3d in trials:
            name = c3d.stem
            d = work / "opensim" / subject / name
            d.mkdir(parents=True, exist_ok=True)
            ik_kin = read_sto(batch_out / subject / name / "kinematics.sto", rotational=())
            if subject == "equinus":
                trial = model_frame(read_c3d(c3d), profile)
                trc = d / "markers.trc"
                write_trc(trc, trial.markers)
                loads = prepare_external_loads(model, ik_kin, trial, None, d, lowpass=6.0, threshold=20.0,
                                               assignment=None, lab_to_opensim="auto")
                tasks = osim.IKTaskSet()
                for mk in model.marker_names:
                    t = osim.IKMarkerTask()
                    t.setName(mk)
                    t.setWeight(1.0)
                    t.setApply(True)
                    tasks.cloneAndAppend(t)
                tasks.printToXML(str(d / "ik_tasks.xml"))
                task_file = d / "ik_tasks.xml"
            else:
                stem = name  # PS_ngait_og_ssN
                trc = GC5 / f"{stem}.trc"
                loads = prepare_external_loads(model, read_sto(GC5 / f"{stem}_kinematics.mot"),
                                               GC5 / f"{stem}_kinetics.mot", None, d, lowpass=6.0, threshold=20.0,
                                               assignment=None, lab_to_opensim="auto")
                task_file = GC5 / "model" / "database_IK_Tasks.xml"
            _write_setups(osim, d, Path(model_path), trc, Path(loads.xml), task_file, acts)
            folders.append(d)
    return folders


def _write_setups(osim, d: Path, model: Path, trc: Path, loads_xml: Path, tasks: Path, actuators) -> None:
    from myoforce.io.trc import read_trc

    markers = read_trc(trc)
    t0, t1 = float(markers.time[0]), float(markers.time[-1])
    ik = osim.InverseKinematicsTool()
    ik.setName("trial")
    ik.set_model_file(str(model))
    ik.set_marker_file(str(trc))
    ik.set_IKTaskSet(osim.IKTaskSet(str(tasks)))
    ik.setStartTime(t0)
    ik.setEndTime(t1)
    ik.set_output_motion_file(str(d / "ik.mot"))
    ik.set_results_directory(str(d))
    ik.printToXML(str(d / "setup_ik.xml"))
    idt = osim.InverseDynamicsTool()
    idt.setName("trial")
    idt.setModelFileName(str(model))
    idt.setCoordinatesFileName(str(d / "ik.mot"))
    idt.setExternalLoadsFileName(str(loads_xml))
    idt.setLowpassCutoffFrequency(6.0)
    idt.setStartTime(t0)
    idt.setEndTime(t1)
    idt.setResultsDir(str(d))
    idt.setOutputGenForceFileName("id.sto")
    idt.printToXML(str(d / "setup_id.xml"))
    for kind in ("so", "jr"):
        tool = osim.AnalyzeTool()
        tool.setName(kind)
        tool.setModelFilename(str(model))
        tool.setCoordinatesFileName(str(d / "ik.mot"))
        tool.setLowpassCutoffFrequency(6.0)
        tool.setExternalLoadsFileName(str(loads_xml))
        tool.setResultsDir(str(d))
        tool.setInitialTime(t0)
        tool.setFinalTime(t1)
        tool.setReplaceForceSet(False)
        if actuators is not None:
            files = osim.ArrayStr()
            files.append(str(actuators))
            tool.setForceSetFiles(files)
        if kind == "so":
            a = osim.StaticOptimization()
            a.setName("SO")
            a.setActivationExponent(2)
            a.setUseModelForceSet(True)
            a.setUseMusclePhysiology(True)
        else:
            a = osim.JointReaction()
            a.setName("JR")
            a.setForcesFileName(str(d / "so_SO_force.sto"))
            names = osim.ArrayStr()
            names.append("all")
            a.setJointNames(names)
            on = osim.ArrayStr()
            on.append("child")
            a.setOnBody(on)
            a.setInFrame(on)
        a.setStartTime(t0)
        a.setEndTime(t1)
        tool.getAnalysisSet().cloneAndAppend(a)
        tool.printToXML(str(d / f"setup_{kind}.xml"))


OPENSIM_TRIAL = """
import os, sys
import opensim as osim
osim.Logger.setLevelString("error")
osim.Logger.removeFileSink()
os.chdir(sys.argv[1])
assert osim.InverseKinematicsTool("setup_ik.xml").run()
assert osim.InverseDynamicsTool("setup_id.xml").run()
assert osim.AnalyzeTool("setup_so.xml").run()
assert osim.AnalyzeTool("setup_jr.xml").run()
"""


# -------------------------------------------------------------------------------------------- main
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--equinus", type=int, default=None, metavar="N", help="first N equinus trials (default all 10)")
    ap.add_argument("--gc5", type=int, default=None, metavar="N", help="first N GC5-PS trials (default all 5)")
    ap.add_argument("--work", type=Path, default=None, help="work folder (default: a new temporary one)")
    ap.add_argument("--keep", action="store_true", help="keep the work folder")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    eq, gc = _trials(args.equinus, args.gc5)
    trials = eq + gc
    if not trials:
        print("no trials found (shared data missing?)", file=sys.stderr)
        return 1
    work = args.work or Path(tempfile.mkdtemp(prefix="bench_batch_"))
    work.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, PYTHONPATH=str(HERE.parent / "src") + os.pathsep + os.environ.get("PYTHONPATH", ""))
    myoforce = [sys.executable, "-m", "myoforce"]
    up = [_uptime()]
    print(f"{len(trials)} trials ({len(eq)} equinus, {len(gc)} GC5-PS), method {METHOD}; work {work}")
    print(f"uptime before: {up[0]}")
    try:
        manifest = write_manifest(work, eq, gc)
        out = work / "batch"
        t_batch, p = _timed([*myoforce, "batch", str(manifest), "--out", str(out), "--workers", "2", "--no-progress"],
                            env=env)
        if p.returncode != 0:
            print(p.stdout, p.stderr, file=sys.stderr)
            print(f"myoforce batch exited {p.returncode}", file=sys.stderr)
            return 1
        t_skip, p = _timed([*myoforce, "batch", str(manifest), "--out", str(out), "--workers", "2", "--no-progress"],
                           env=env)
        skipped = json.loads((out / "batch_summary.json").read_text())["counts"]["skipped"]
        lean = write_manifest(work, eq, gc, trial_report=False)
        t_lean, p = _timed([*myoforce, "batch", str(lean), "--out", str(work / "batch_lean"), "--workers", "2",
                            "--no-progress"], env=env)
        if p.returncode != 0:
            print(p.stdout, p.stderr, file=sys.stderr)
            return 1
        t_run = []
        for c3d in trials:
            is_eq = c3d.parent == EQUINUS
            cmd = [*myoforce, "run", "--trial", str(c3d), "--out", str(work / "run" / c3d.stem), "--no-progress"]
            if is_eq:
                from myoforce.examples import example_model_path

                cfg = work / "equinus.toml"
                cfg.write_text(f'methods = ["{METHOD}"]\n[emg]\nabove_nyquist = "clip"\n')
                cmd += ["--model", str(example_model_path()), "--static", str(EQUINUS / "static01_out.c3d"),
                        "--config", str(cfg)]
            else:
                cmd += ["--model", str(GC5 / "model" / "GC5.osim"), "--config", str(GC5_CONFIG)]
            t, p = _timed(cmd, env=env)
            if p.returncode != 0:
                print(p.stderr, file=sys.stderr)
                return 1
            t_run.append(t)
        folders = prepare_opensim(work, out, eq, gc)
        t_os = []
        for d in folders:
            t, p = _timed([sys.executable, "-c", OPENSIM_TRIAL, str(d)])
            if p.returncode != 0:
                print(p.stderr[-2000:], file=sys.stderr)
                print(f"OpenSim's tools failed on {d}", file=sys.stderr)
                return 1
            t_os.append(t)
        up.append(_uptime())
    finally:
        if not args.keep and args.work is None:
            shutil.rmtree(work, ignore_errors=True)
    n = len(trials)
    per_batch = t_batch / n
    print("\nper-trial wall time (s):")
    print(f"{'trial':<28}{'myoforce run':>14}{'OpenSim tools':>15}")
    for c3d, a, b in zip(trials, t_run, t_os):
        print(f"{c3d.stem:<28}{a:14.2f}{b:15.2f}")
    mean_run, mean_os = sum(t_run) / n, sum(t_os) / n
    per_lean = t_lean / n
    print(f"\nmyoforce batch, 2 workers, per-trial reports (the files myoforce run writes): {t_batch:.1f} s for {n} "
          f"trials = {per_batch:.2f} s per trial")
    print(f"myoforce batch, 2 workers, trial_report = false (every file but each trial's report.html; the group "
          f"report is written): {t_lean:.1f} s = {per_lean:.2f} s per trial")
    print(f"myoforce run, one process per trial: {mean_run:.2f} s per trial -> {mean_run / per_batch:.1f}x the batch "
          f"with reports ({mean_run / per_lean:.1f}x without)")
    print(f"OpenSim IK+ID+SO+JR, one process per trial (writes no report): {mean_os:.2f} s per trial -> "
          f"{mean_os / per_lean:.1f}x the batch without trial reports ({mean_os / per_batch:.1f}x with them)")
    print(f"second batch run, nothing changed: {t_skip:.2f} s ({skipped} of {n} trials skipped)")
    print(f"uptime after: {up[-1]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
