"""Our muscle-driven coordinate tracking against MocoTrack on Moco's 2-D walking tracking problem
(example2DWalking's ``gaitTracking``: gait10dof18musc as 2D_gait.osim, half a gait cycle, 50 mesh
intervals, symmetry, coordinate values and speeds tracked with weight 10, control effort 10, GRF
tracking), both timed in this one run, the ratio printed.

    python benchmarks/bench_track_moco2d.py [--intervals 50] [--skip-moco]

Both sides solve the same problem on the same model file, reference (referenceCoordinates.sto,
6 Hz low-pass as Moco's TabOpLowPassFilter(6)), time span (0-0.47008941 s), bounds (the example's
state bounds) and tolerances (IPOPT 1e-4 convergence and constraint): ours is
myoforce.optimal_control.coordinate_tracking (trapezoidal collocation, implicit skeleton, polynomial
geometry fitted to OpenSim, rigid tendon), Moco's its MocoCasADiSolver (Hermite-Simpson, explicit
skeleton through Simbody, the model's DeGrooteFregly2016 muscles). Tracking error: RMSE of every
rotational coordinate against the reference (deg) and of the GRF (x, y) against referenceGRF.sto
(N). Shared data: ../shared/data/opensim-gait10dof18musc/moco-example2DWalking.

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

ROOT = Path(__file__).resolve().parents[1]
T_END = 0.47008941  # example2DWalking's half gait cycle


def data_dir() -> Path:
    env = os.environ.get("MYOFORCE_SHARED_DATA")
    return (Path(env) if env else ROOT.parent / "shared" / "data") / "opensim-gait10dof18musc" / "moco-example2DWalking"


BOUNDS_DEG = {"pelvis_tilt": (-20, -10), "hip_flexion_l": (-10, 60), "hip_flexion_r": (-10, 60),
              "knee_angle_l": (-50, 0), "knee_angle_r": (-50, 0), "ankle_angle_l": (-15, 25),
              "ankle_angle_r": (-15, 25), "lumbar": (0, 20)}
BOUNDS_M = {"pelvis_tx": (0.0, 1.0), "pelvis_ty": (0.75, 1.25)}


def bounds() -> dict:
    """The example's state bounds (rad, m)."""
    return {**{k: (np.deg2rad(a), np.deg2rad(b)) for k, (a, b) in BOUNDS_DEG.items()}, **BOUNDS_M}


def prepare(n_intervals: int):
    """(MusculoskeletalModel, CoordinateTrackingData, reference GRF (n_nodes, 2 feet, 3))."""
    from myoforce.io.sto import read_sto
    from myoforce.model.geometry import coordinate_label_to_name
    from myoforce.model.geometry_fit import fit_polynomial_geometry
    from myoforce.model.ik import differentiate_coordinates
    from myoforce.model.multibody import contact_spheres, coordinate_actuators, multibody_definition
    from myoforce.model.muscle_parameters import read_muscle_parameters
    from myoforce.model.osim import load_model
    from myoforce.optimal_control.coordinate_tracking import CoordinateTrackingData
    from myoforce.optimal_control.gait_nlp import MusculoskeletalModel, mirror_indices
    from myoforce.optimal_control.muscle_dynamics import muscle_set

    d = data_dir()
    model = load_model(d / "2D_gait.osim")
    defn = multibody_definition(model)
    ref = read_sto(d / "referenceCoordinates.sto")
    labels = tuple(coordinate_label_to_name(lab) for lab in ref.labels)
    units = tuple("rad" if defn.rotational[defn.coordinate_index(lab)] else "m" for lab in labels)
    # the file's times are not exactly uniform; the 6 Hz low-pass needs a uniform grid
    ref = ref.with_values(ref.values, labels=labels, units=units,
                          time=np.linspace(ref.time[0], ref.time[-1], ref.n_frames))
    kin = differentiate_coordinates(ref.select(list(defn.coordinates)), lowpass=6.0)
    nodes = np.linspace(0.0, T_END, n_intervals + 1)
    interp = lambda ts: np.column_stack([np.interp(nodes, ts.time, ts.values[:, k]) for k in range(ts.n_channels)])
    q, qd = interp(kin.coordinates), interp(kin.speeds)
    grf = read_sto(d / "referenceGRF.sto")
    g = np.stack([np.column_stack([np.interp(nodes, grf.time, grf.channel(f"ground_force_{s}_v{a}")) for a in "xyz"])
                  for s in "rl"], axis=1)
    perm = mirror_indices(list(defn.coordinates))
    full = kin.coordinates.values
    motion = kin.coordinates.with_values(np.vstack([full, full[:, perm]]), time=np.arange(2 * full.shape[0]) * 0.01)
    geo = fit_polynomial_geometry(model, motion, margin=np.deg2rad(10))
    mm = MusculoskeletalModel(defn, geo, muscle_set(read_muscle_parameters(model)), coordinate_actuators(model),
                              contact_spheres(model))
    return mm, CoordinateTrackingData(nodes, defn.coordinates, q, qd, ("calcn_r", "calcn_l"), g), g


def add_symmetry(osim, problem, model_processor):
    """example2DWalking's MocoPeriodicityGoal: right/left states swapped at the end, the rest equal
    (pelvis_tx free), activations swapped, the lumbar actuator's control equal."""
    symmetry = osim.MocoPeriodicityGoal("symmetryGoal")
    problem.addGoal(symmetry)
    model = model_processor.process()
    model.initSystem()
    names = model.getStateVariableNames()
    for i in range(model.getNumStateVariables()):
        s = str(names.getitem(i))
        if s.startswith("/jointset"):
            if "_r" in s:
                symmetry.addStatePair(osim.MocoPeriodicityGoalPair(s, s.replace("_r", "_l")))
            if "_l" in s:
                symmetry.addStatePair(osim.MocoPeriodicityGoalPair(s, s.replace("_l", "_r")))
            if not ("_r" in s or "_l" in s or "pelvis_tx/value" in s):
                symmetry.addStatePair(osim.MocoPeriodicityGoalPair(s))
        if s.endswith("/activation"):
            if "_r" in s:
                symmetry.addStatePair(osim.MocoPeriodicityGoalPair(s, s.replace("_r", "_l")))
            if "_l" in s:
                symmetry.addStatePair(osim.MocoPeriodicityGoalPair(s, s.replace("_l", "_r")))
    symmetry.addControlPair(osim.MocoPeriodicityGoalPair("/lumbarAct"))
    return symmetry


def moco_track(out_dir: Path, n_intervals: int):
    """MocoTrack as example2DWalking.py's gaitTracking (OpenSim 4.6): (solution, wall s)."""
    from myoforce.backends import import_opensim

    osim = import_opensim()
    d = data_dir()
    cwd = os.getcwd()
    os.chdir(out_dir)  # Moco writes its files relative to the working directory
    try:
        track = osim.MocoTrack()
        track.setName("gaitTracking")
        tp = osim.TableProcessor(str(d / "referenceCoordinates.sto"))
        tp.append(osim.TabOpLowPassFilter(6))
        mp = osim.ModelProcessor(str(d / "2D_gait.osim"))
        track.setModel(mp)
        track.setStatesReference(tp)
        track.set_states_global_tracking_weight(10.0)
        track.set_allow_unused_references(True)
        track.set_track_reference_position_derivatives(True)
        track.set_apply_tracked_states_to_guess(True)
        track.set_initial_time(0.0)
        track.set_final_time(T_END)
        study = track.initialize()
        problem = study.updProblem()
        add_symmetry(osim, problem, mp)
        effort = osim.MocoControlGoal.safeDownCast(problem.updGoal("control_effort"))
        effort.setWeight(10)
        cr, cl = osim.StdVectorString(), osim.StdVectorString()
        cr.append("contactHeel_r")
        cr.append("contactFront_r")
        cl.append("contactHeel_l")
        cl.append("contactFront_l")
        ct = osim.MocoContactTrackingGoal("contact", 1)
        ct.setExternalLoadsFile(str(d / "referenceGRF.xml"))
        ct.addContactGroup(cr, "Right_GRF")
        ct.addContactGroup(cl, "Left_GRF")
        ct.setProjection("plane")
        ct.setProjectionVector(osim.Vec3(0, 0, 1))
        problem.addGoal(ct)
        for c, (lo, hi) in bounds().items():
            problem.setStateInfo(f"/jointset/{JOINTS[c]}/{c}/value", [float(lo), float(hi)])
        solver = osim.MocoCasADiSolver.safeDownCast(study.updSolver())
        solver.set_num_mesh_intervals(n_intervals)
        solver.set_verbosity(0)
        solver.set_optim_solver("ipopt")
        solver.set_optim_convergence_tolerance(1e-4)
        solver.set_optim_constraint_tolerance(1e-4)
        solver.set_optim_max_iterations(1000)
        t0 = time.perf_counter()
        solution = study.solve()
        wall = time.perf_counter() - t0
        solution.unseal()
        return solution, wall
    finally:
        os.chdir(cwd)


def moco_errors(solution, data, ref_grf, out_dir: Path):
    """(coordinate RMSE deg per rotational coordinate, GRF RMSE N) of a Moco solution on our nodes."""
    from myoforce.backends import import_opensim
    from myoforce.io.sto import read_sto

    osim = import_opensim()
    d = data_dir()
    model = osim.Model(str(d / "2D_gait.osim"))
    model.initSystem()
    t = np.asarray(solution.getTimeMat()).ravel()
    q = np.column_stack([np.interp(data.time, t, np.asarray(solution.getStateMat(p)).ravel())
                         for p in [f"/jointset/{_joint(model, c)}/{c}/value" for c in data.coordinates]])
    cr, cl = osim.StdVectorString(), osim.StdVectorString()
    for s in ("contactHeel_r", "contactFront_r"):
        cr.append(s)
    for s in ("contactHeel_l", "contactFront_l"):
        cl.append(s)
    table = osim.createExternalLoadsTableForGait(model, solution, cr, cl)
    path = out_dir / "moco_grf.sto"
    osim.STOFileAdapter.write(table, str(path))
    g = read_sto(path)
    grf = np.stack([np.column_stack([np.interp(data.time, g.time, g.channel(f"ground_force_{s}_v{a}")) for a in "xyz"])
                    for s in "rl"], axis=1)
    return q, grf


def _joint(model, coordinate):
    return model.getCoordinateSet().get(coordinate).getJoint().getName()


#: The joint of each coordinate of 2D_gait.osim (Moco's state paths /jointset/<joint>/<coordinate>).
JOINTS = {"pelvis_tilt": "groundPelvis", "pelvis_tx": "groundPelvis", "pelvis_ty": "groundPelvis",
          "hip_flexion_l": "hip_l", "hip_flexion_r": "hip_r", "knee_angle_l": "knee_l", "knee_angle_r": "knee_r",
          "ankle_angle_l": "ankle_l", "ankle_angle_r": "ankle_r", "lumbar": "lumbar"}


def _joint_name(coordinate):
    return JOINTS[coordinate]


def errors(q, grf, data, ref_grf, rotational):
    e = np.degrees(np.sqrt(np.mean((q - data.q)[:, rotational] ** 2, axis=0)))
    return e, float(np.sqrt(np.mean((grf[:, :, :2] - ref_grf[:, :, :2]) ** 2)))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--intervals", type=int, default=50)
    parser.add_argument("--skip-moco", action="store_true")
    args = parser.parse_args()

    from myoforce.backends import call_with_casadi, import_opensim
    from myoforce.optimal_control.coordinate_tracking import CoordinateTrackingOptions, solve_coordinate_tracking

    import_opensim()
    out = Path(tempfile.mkdtemp(prefix="bench_track_moco2d_"))
    t0 = time.perf_counter()
    mm, data, ref_grf = prepare(args.intervals)
    t_prep = time.perf_counter() - t0
    rot = np.asarray(mm.definition.rotational, dtype=bool)
    t0 = time.perf_counter()
    sol = call_with_casadi(solve_coordinate_tracking, mm, data, CoordinateTrackingOptions(bounds=bounds()))
    t_ours = time.perf_counter() - t0
    e_ours, g_ours = errors(sol.q, sol.grf, data, ref_grf, rot)
    names = [c for c, r in zip(mm.definition.coordinates, rot) if r]
    print(f"ours:  {sol.status}, {sol.iterations} iterations, IPOPT {sol.solve_time:.1f} s, call {t_ours:.1f} s "
          f"(+ {t_prep:.1f} s geometry fit and reference); coordinate RMSE {np.mean(e_ours):.2f} deg "
          f"({', '.join(f'{n} {v:.2f}' for n, v in zip(names, e_ours))}); GRF RMSE {g_ours:.1f} N", flush=True)
    if args.skip_moco:
        return 0
    msol, t_moco = moco_track(out, args.intervals)
    status = msol.getStatus()
    q_m, grf_m = moco_errors(msol, data, ref_grf, out)
    e_m, g_m = errors(q_m, grf_m, data, ref_grf, rot)
    print(f"Moco:  {status}, {msol.getNumIterations()} iterations, solve {t_moco:.1f} s "
          f"(solver {msol.getSolverDuration():.1f} s); coordinate RMSE {np.mean(e_m):.2f} deg "
          f"({', '.join(f'{n} {v:.2f}' for n, v in zip(names, e_m))}); GRF RMSE {g_m:.1f} N")
    print(f"time ratio Moco / ours (solve): {t_moco / t_ours:.2f}; with our geometry fit: "
          f"{t_moco / (t_ours + t_prep):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
