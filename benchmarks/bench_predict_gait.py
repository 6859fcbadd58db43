"""``predict-gait`` against Moco's 2-D predictive walking example (example2DWalking's ``gaitPrediction``)
on the same model, both timed in this one run, the ratio printed; and the built-in model.

    python benchmarks/bench_predict_gait.py [--intervals 50] [--skip-moco] [--skip-builtin]

Moco's problem (OpenSim 4.6, MocoStudy from the shared files, as example2DWalking.py):
2D_gait.osim, half a gait cycle of free duration in [0.4, 0.6] s, symmetry (the last state the
left/right mirror of the first; pelvis_tx free), average speed 1.2 m/s, effort = 10 x the controls
cubed divided by the displacement, the example's state bounds, 50 mesh intervals, IPOPT 1e-4, its
guess the ``gaitTracking`` solution (MocoTrack, as the example). Ours: the same problem
(myoforce.optimal_control.gait_prediction: trapezoidal collocation, polynomial geometry, rigid
tendon, smooth sphere contact equal to OpenSim's), its guess our own coordinate-tracking solution
of the same tracking problem (benchmarks/bench_track_moco2d.py). Both tracking steps are timed too.

Joint angles are compared with the experimental half cycle (referenceCoordinates.sto): Pearson r
and RMSE per rotational coordinate after normalizing both to the half cycle.

The built-in model (one leg, pelvis generalized forces standing in for the other leg and trunk):
``myoforce predict-gait --speed 1.3`` from its synthetic example cycle, compared with that cycle.

The machine is shared while this is written: times are indicative; the lead reruns it quietly.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_track_moco2d as tm  # noqa: E402

SPEED = 1.2


def moco_predict(out_dir: Path, guess_file: Path, n_intervals: int):
    """Moco's gaitPrediction (example2DWalking.py): (solution, wall s)."""
    from myoforce.backends import import_opensim

    osim = import_opensim()
    d = tm.data_dir()
    cwd = os.getcwd()
    os.chdir(out_dir)
    try:
        study = osim.MocoStudy()
        study.setName("gaitPrediction")
        problem = study.updProblem()
        mp = osim.ModelProcessor(str(d / "2D_gait.osim"))
        problem.setModelProcessor(mp)
        tm.add_symmetry(osim, problem, mp)
        speed = osim.MocoAverageSpeedGoal("speed")
        speed.set_desired_average_speed(SPEED)
        problem.addGoal(speed)
        effort = osim.MocoControlGoal("effort", 10)
        effort.setExponent(3)
        effort.setDivideByDisplacement(True)
        problem.addGoal(effort)
        problem.setTimeBounds(0, [0.4, 0.6])
        for c, (lo, hi) in tm.bounds().items():
            problem.setStateInfo(f"/jointset/{tm.JOINTS[c]}/{c}/value", [float(lo), float(hi)])
        solver = study.initCasADiSolver()
        solver.set_num_mesh_intervals(n_intervals)
        solver.set_verbosity(0)
        solver.set_optim_solver("ipopt")
        solver.set_optim_convergence_tolerance(1e-4)
        solver.set_optim_constraint_tolerance(1e-4)
        solver.set_optim_max_iterations(1000)
        solver.setGuessFile(str(guess_file))
        t0 = time.perf_counter()
        solution = study.solve()
        wall = time.perf_counter() - t0
        solution.unseal()
        return solution, wall
    finally:
        os.chdir(cwd)


def compare(q, coordinates, rotational, ref_time, ref_q):
    """(mean r, mean RMSE deg) over the joints (not the pelvis), per-coordinate dict."""
    s = np.linspace(0, 1, q.shape[0])
    tr = (ref_time - ref_time[0]) / (ref_time[-1] - ref_time[0])
    per = {}
    for k, c in enumerate(coordinates):
        if rotational[k]:
            ref = np.interp(s, tr, ref_q[:, k])
            per[c] = (float(np.corrcoef(q[:, k], ref)[0, 1]), float(np.degrees(np.sqrt(np.mean((q[:, k] - ref) ** 2)))))
    joints = [c for c in per if not c.startswith("pelvis")]
    return float(np.mean([per[c][0] for c in joints])), float(np.mean([per[c][1] for c in joints])), per


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--intervals", type=int, default=50)
    parser.add_argument("--skip-moco", action="store_true")
    parser.add_argument("--skip-builtin", action="store_true")
    args = parser.parse_args()

    from myoforce.backends import call_with_casadi, import_opensim
    from myoforce.optimal_control.coordinate_tracking import CoordinateTrackingOptions, solve_coordinate_tracking
    from myoforce.optimal_control.gait_prediction import PredictionOptions, solve_gait_prediction

    import_opensim()
    out = Path(tempfile.mkdtemp(prefix="bench_predict_gait_"))
    mm, data, _ = tm.prepare(args.intervals)
    rot = np.asarray(mm.definition.rotational, dtype=bool)
    coords = mm.definition.coordinates
    t0 = time.perf_counter()
    trk = call_with_casadi(solve_coordinate_tracking, mm, data, CoordinateTrackingOptions(bounds=tm.bounds()))
    t_trk = time.perf_counter() - t0
    guess = {"time": data.time, "q": trk.q, "qd": trk.qd, "activations": trk.activations, "controls": trk.controls}
    opts = PredictionOptions(speed=SPEED, n_intervals=args.intervals, duration_bounds=(0.4, 0.6), half_cycle=True,
                             bounds=tm.bounds())
    t0 = time.perf_counter()
    pred = call_with_casadi(solve_gait_prediction, mm, guess, opts)
    t_pred = time.perf_counter() - t0
    r, e, per = compare(pred.q, coords, rot, data.time, data.q)
    print(f"ours: tracking guess {trk.status} {trk.iterations} it {t_trk:.1f} s; prediction {pred.status}, "
          f"{pred.iterations} iterations, {t_pred:.1f} s (IPOPT {pred.solve_time:.1f} s); duration "
          f"{pred.duration:.3f} s, speed {pred.speed:.3f} m/s; vs experimental: mean r {r:.2f}, RMSE {e:.1f} deg ("
          + ", ".join(f"{c} r {v[0]:.2f} {v[1]:.1f} deg" for c, v in per.items()) + ")", flush=True)
    if not args.skip_moco:
        tsol, t_mtrk = tm.moco_track(out, args.intervals)
        guess_file = out / "gaitTracking_solution.sto"
        tsol.write(str(guess_file))
        msol, t_m = moco_predict(out, guess_file, args.intervals)
        t = np.asarray(msol.getTimeMat()).ravel()
        model_paths = {c: f"/jointset/{tm.JOINTS[c]}/{c}/value" for c in coords}
        qm = np.column_stack([np.asarray(msol.getStateMat(model_paths[c])).ravel() for c in coords])
        rm, em, perm = compare(qm, coords, rot, data.time, data.q)
        print(f"Moco: tracking guess {tsol.getStatus()} {tsol.getNumIterations()} it {t_mtrk:.1f} s; prediction "
              f"{msol.getStatus()}, {msol.getNumIterations()} iterations, {t_m:.1f} s; duration {t[-1] - t[0]:.3f} s; "
              f"vs experimental: mean r {rm:.2f}, RMSE {em:.1f} deg ("
              + ", ".join(f"{c} r {v[0]:.2f} {v[1]:.1f} deg" for c, v in perm.items()) + ")")
        print(f"time ratio Moco / ours: prediction {t_m / t_pred:.2f}; tracking + prediction "
              f"{(t_mtrk + t_m) / (t_trk + t_pred):.2f}")
    if not args.skip_builtin:
        from myoforce.pipeline.predict_gait import run_predict_gait

        t0 = time.perf_counter()
        run = run_predict_gait(out=out / "builtin", speed=1.3, n_intervals=args.intervals, progress=False)
        s, c = run.solution, run.comparison
        print(f"built-in model: {s.status}, {s.iterations} iterations, {time.perf_counter() - t0:.1f} s "
              f"(IPOPT {s.solve_time:.1f} s); vs its synthetic cycle: mean r {c['mean_r']:.2f}, RMSE "
              f"{c['mean_rmse_deg']:.1f} deg (" + ", ".join(f"{k} r {v['r']:.2f} {v['rmse_deg']:.1f} deg"
                                                            for k, v in c["per_coordinate"].items()) + ")")
    return 0


if __name__ == "__main__":
    sys.exit(main())
