"""dynamic-inverse on the Rajagopal walk: myoforce vs OpenSim Moco's MocoInverse, timed in one run.

Run:  python benchmarks/bench_dynamic_inverse.py [--skip-moco] [--skip-moco-emg] [--no-emg]
                                                 [--no-fbp-check] [--out DIR]
      python benchmarks/bench_dynamic_inverse.py --schemes      (Hermite-Simpson vs trapezoidal)

The problem is the stored MocoInverse configuration of
../shared/data/opensim-rajagopal-walk-emg (PROVENANCE.md, opensim-results/moco_inverse_summary.json):
subject_walk_scaled.osim with mtp welded, rigid tendons, DeGrooteFregly2016 muscles (active
force-length width x1.5, no passive fiber force), function-based paths, pelvis residuals
250 N*m / 50 N with controls in [-1, 1], reserves of 1 N*m on the other muscle-driven
coordinates, 0.48-1.61 s, mesh interval 0.02 s (57 intervals, Hermite-Simpson, 115 points),
tolerances 1e-3. Both sides are timed as whole solves from files:

* Moco: ModelProcessor (the operators above) -> MocoInverse -> solve() (MocoInverse's own
  set-up: model processing, kinematics splines, problem, CasADi transcription with finite
  differences; then IPOPT).
* myoforce: load the model, the coordinates' quintic spline at Moco's 115 collocation times,
  inverse dynamics (OpenSim's InverseDynamicsSolver with the GRF), musculotendon geometry (the
  model's OpenSim paths, our geometry stage), MuscleProblem, ``make_solver("dynamic-inverse",
  ...).solve(problem)`` (the CasADi worker is started inside that time).

Differences between the two problems, each measured and printed: myoforce evaluates the model's
own OpenSim paths, Moco its polynomial fits (FunctionBasedPathSet); myoforce balances the inverse
dynamics of its own spline (no filter), Moco its implicit multibody residual with GCV splines.
With ``--fbp-check`` (default) myoforce is also solved on the function-based-path geometry
(computed through OpenSim on Moco's processed model, not timed), which isolates the geometry's
share of the activation difference.

With EMG (default): the stored MocoInverseWithEMG configuration (MocoControlTrackingGoal,
weight 50, soleus_r, gasmed_r, gaslat_r, tibant_r, EMG scaled by 0.77/0.87/0.37) against
``dynamic-inverse-emg`` with the same fixed scales and weight, and with its scale factors
estimated. ``--skip-moco-emg`` uses the stored MocoInverseWithEMG solution and timing (labelled
"stored") instead of running it (~525 s). Prints wall times, ratios, activation RMS differences,
and Pearson r of excitations with the EMG per muscle. The machine load (``os.getloadavg``) is
printed with the timings.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DATA = Path(os.environ.get("MYOFORCE_SHARED_DATA", HERE.parents[1] / "shared" / "data")) / "opensim-rajagopal-walk-emg"
MODEL = DATA / "subject_walk_scaled.osim"
COORDINATES = DATA / "coordinates.sto"
GRF = DATA / "grf_walk.mot"
GRF_XML = DATA / "grf_walk.xml"
FBP = DATA / "subject_walk_scaled_FunctionBasedPathSet.xml"
EMG = DATA / "electromyography.sto"
STORED = DATA / "opensim-results"

T0, T1, MESH_INTERVAL, TOLERANCE = 0.48, 1.61, 0.02, 1e-3
RESIDUAL_FORCES = {"pelvis_tilt": 250.0, "pelvis_list": 250.0, "pelvis_rotation": 250.0,
                   "pelvis_tx": 50.0, "pelvis_ty": 50.0, "pelvis_tz": 50.0}
#: the EMG channels tracked by the Moco example, their muscles and Perry & Burnfield scale factors
TRACKED = {"soleus_r": ("soleus", 0.77), "gasmed_r": ("gastrocnemius", 0.87),
           "gaslat_r": ("gastrocnemius", 0.87), "tibant_r": ("tibialis_anterior", 0.37)}
#: EMG channel -> muscles compared (the mapping of moco_inverse_summary.json)
EMG_PAIRS = {
    "soleus": ("soleus_r",), "gastrocnemius": ("gasmed_r", "gaslat_r"), "tibialis_anterior": ("tibant_r",),
    "medial_hamstrings": ("semimem_r", "semiten_r"), "biceps_femoris": ("bflh_r", "bfsh_r"),
    "vastus_lateralis": ("vaslat_r",), "vastus_medius": ("vasmed_r",), "rectus_femoris": ("recfem_r",),
    "gluteus_maximus": ("glmax1_r", "glmax2_r", "glmax3_r"), "gluteus_medius": ("glmed1_r", "glmed2_r", "glmed3_r"),
}
#: what the acceptance of issue 14 names: calf, tibialis anterior, hamstrings
ACCEPTANCE_PAIRS = ("soleus~soleus_r", "gastrocnemius~gasmed_r", "gastrocnemius~gaslat_r",
                    "tibialis_anterior~tibant_r", "medial_hamstrings~semimem_r", "medial_hamstrings~semiten_r")
#: options of dynamic-inverse that make it MocoInverse's problem (the model's Millard muscles
#: carry the same l_opt, l_TS, F_max, tau_act/deact 0.01/0.04 s, fiber damping 0.01 and minimum
#: activation 0.01 that ModOpReplaceMusclesWithDeGrooteFregly2016 copies)
MOCO_OPTIONS = dict(tendon="rigid", active_force_width_scale=1.5, passive_fiber_force=False,
                    transcription="hermite-simpson", tolerance=TOLERANCE)


def load() -> str:
    la = os.getloadavg()
    return f"load average {la[0]:.2f}, {la[1]:.2f}, {la[2]:.2f} ({os.cpu_count()} CPUs)"


def grid_times() -> np.ndarray:
    """Moco's collocation times: 57 Hermite-Simpson intervals on 0.48-1.61 s with their midpoints."""
    from myoforce.optimal_control.mesh import mesh_from_interval

    return mesh_from_interval(T0, T1, MESH_INTERVAL, "hermite-simpson").grid


# ---------------------------------------------------------------------------------------- myoforce
def myoforce_problem(times, *, geometry=None, emg=False):
    """The MuscleProblem at ``times`` from the files (model load, spline, ID, geometry).

    ``geometry``: a MusculotendonGeometry to use instead of computing the model's (the
    function-based-path check).
    """
    from scipy.interpolate import make_interp_spline

    from myoforce.data import JointMoments, Kinematics, TimeSeries
    from myoforce.model.geometry import musculotendon_geometry
    from myoforce.model.id import (floating_base_coordinates, independent_generalized_forces, inverse_dynamics,
                                   read_kinematics)
    from myoforce.model.muscle_parameters import read_muscle_parameters
    from myoforce.model.osim import load_model
    from myoforce.solvers import CoordinateActuatorSpec, MuscleProblem, model_coordinate_actuators

    steps = {}
    t = time.perf_counter()
    model = load_model(MODEL)
    steps["model load"] = time.perf_counter() - t
    t = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # mtp held at its default (welded in Moco's model)
        q_file = read_kinematics(COORDINATES, model, missing_coordinates="default").coordinates
    spline = make_interp_spline(q_file.time, q_file.values, k=5, axis=0)
    ts = lambda v, suffix, name: TimeSeries(times, v, q_file.labels, tuple(u + suffix for u in q_file.units), name=name)
    kin = Kinematics(ts(spline(times), "", "coordinates"), ts(spline.derivative(1)(times), "/s", "speeds"),
                     ts(spline.derivative(2)(times), "/s^2", "accelerations"))
    steps["kinematics"] = time.perf_counter() - t
    t = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        jm = inverse_dynamics(model, kin, grf=GRF, external_loads_xml=GRF_XML, missing_coordinates="default")
    moments, _ = independent_generalized_forces(model.opensim_model, jm.moments, kin.coordinates)
    steps["inverse dynamics"] = time.perf_counter() - t
    t = time.perf_counter()
    if geometry is None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            geometry = musculotendon_geometry(model, kin, missing_coordinates="default", cache=False)
    steps["geometry"] = time.perf_counter() - t
    t = time.perf_counter()
    params = read_muscle_parameters(model)
    base = floating_base_coordinates(model)
    acts = list(model_coordinate_actuators(model.opensim_model, base))     # lumbar, arms: 50, [-1, 1]
    acts += [CoordinateActuatorSpec(f"residual_{c}", c, f, -1.0, 1.0, kind="residual")
             for c, f in RESIDUAL_FORCES.items()]
    actuated = {a.coordinate for a in acts}
    tracked = tuple(c for c in (x.rsplit("_moment", 1)[0].rsplit("_force", 1)[0] for x in moments.labels)
                    if not c.startswith("mtp_angle"))                      # mtp welded in Moco's model
    spanned = [c for c in geometry.coordinates if c in tracked and c not in actuated]
    acts += [CoordinateActuatorSpec(f"reserve_{c}", c, 1.0) for c in spanned]
    emg_ts = None
    if emg:
        from myoforce.io.sto import read_sto
        from myoforce.optimal_control.mesh import interpolate

        raw = read_sto(EMG, rotational=())
        emg_ts = TimeSeries(times, interpolate(raw.time, raw.values, times), raw.labels, "1", name="emg")
    problem = MuscleProblem(joint_moments=JointMoments(moments), geometry=geometry, muscles=params, kinematics=kin,
                            actuators=tuple(acts), emg=emg_ts, floating_base=base, coordinates=tracked)
    steps["problem"] = time.perf_counter() - t
    return problem, steps


def run_myoforce(method, options, *, geometry=None, emg=False):
    """(solution, step times, total wall s, warnings, CPU s); CPU = this process's CPU time plus
    the CasADi worker's CPU time in the NLP build and IPOPT (its other work is not counted)."""
    from myoforce.solvers import make_solver

    t0, c0 = time.perf_counter(), time.process_time()
    problem, steps = myoforce_problem(grid_times(), geometry=geometry, emg=emg)
    t = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        solution = make_solver(method, **options).solve(problem)
    steps["solve"] = time.perf_counter() - t
    total = time.perf_counter() - t0
    cpu = time.process_time() - c0 + sum(v for k, v in solution.timing.items() if k.endswith("_cpu"))
    return solution, steps, total, [str(w.message) for w in caught], cpu


# -------------------------------------------------------------------------------------------- Moco
def moco_model_processor(osim):
    mp = osim.ModelProcessor(str(MODEL))
    mp.append(osim.ModOpReplaceJointsWithWelds(osim.StdVectorString(["mtp_r", "mtp_l"])))
    mp.append(osim.ModOpAddExternalLoads(str(GRF_XML)))
    mp.append(osim.ModOpIgnoreTendonCompliance())
    mp.append(osim.ModOpReplaceMusclesWithDeGrooteFregly2016())
    mp.append(osim.ModOpIgnorePassiveFiberForcesDGF())
    mp.append(osim.ModOpScaleActiveFiberForceCurveWidthDGF(1.5))
    mp.append(osim.ModOpReplacePathsWithFunctionBasedPaths(str(FBP)))
    mp.append(osim.ModOpAddResiduals(250.0, 50.0, 1.0))
    mp.append(osim.ModOpAddReserves(1.0))
    return mp


def moco_inverse(osim):
    inverse = osim.MocoInverse()
    inverse.setModel(moco_model_processor(osim))
    inverse.setKinematics(osim.TableProcessor(str(COORDINATES)))
    inverse.set_initial_time(T0)
    inverse.set_final_time(T1)
    inverse.set_mesh_interval(MESH_INTERVAL)
    inverse.set_kinematics_allow_extra_columns(True)
    inverse.set_convergence_tolerance(TOLERANCE)
    inverse.set_constraint_tolerance(TOLERANCE)
    return inverse


def _moco_arrays(solution):
    t = np.asarray(solution.getTimeMat()).reshape(-1)
    states = np.asarray(solution.getStatesTrajectoryMat())
    controls = np.asarray(solution.getControlsTrajectoryMat())
    return {"time": t, "states": states, "state_names": list(solution.getStateNames()),
            "controls": controls, "control_names": list(solution.getControlNames()),
            "success": bool(solution.success()), "status": solution.getStatus(),
            "iterations": int(solution.getNumIterations()), "objective": float(solution.getObjective())}


def run_moco(with_emg: bool):
    from myoforce.backends import import_opensim

    osim = import_opensim()
    t0, c0 = time.perf_counter(), time.process_time()
    inverse = moco_inverse(osim)
    if not with_emg:
        # keep the MocoInverseSolution alive: getMocoSolution() returns a reference into it
        inverse_solution = inverse.solve()
        solution = inverse_solution.getMocoSolution()
    else:
        study = inverse.initialize()
        problem = study.updProblem()
        tracking = osim.MocoControlTrackingGoal("emg_tracking")
        tracking.setWeight(50.0)
        ref = osim.TimeSeriesTable(str(EMG))
        for channel, factor in (("soleus", 0.77), ("gastrocnemius", 0.87), ("tibialis_anterior", 0.37)):
            col = ref.updDependentColumn(channel)
            for i in range(ref.getNumRows()):
                col[i] = factor * col[i]
        tracking.setReference(osim.TableProcessor(ref))
        for muscle, (channel, _) in TRACKED.items():
            tracking.setReferenceLabel(f"/forceset/{muscle}", channel)
        problem.addGoal(tracking)
        solution = study.solve()
    total, cpu = time.perf_counter() - t0, time.process_time() - c0
    out = _moco_arrays(solution)  # while the owner of `solution` is alive
    out["total_s"], out["cpu_s"] = total, cpu
    return out


def stored_moco(name: str):
    from myoforce.io.sto import read_sto, read_sto_header

    sto = read_sto(STORED / name, rotational=())
    header = read_sto_header(STORED / name)
    return sto, header


def moco_activations(moco, muscles):
    """(time, activations (n, n_muscles), excitations (n, n_muscles)) from a run or a stored file."""
    if isinstance(moco, dict):
        sn, cn = moco["state_names"], moco["control_names"]
        a = np.column_stack([moco["states"][:, sn.index(f"/forceset/{m}/activation")] for m in muscles])
        u = np.column_stack([moco["controls"][:, cn.index(f"/forceset/{m}")] for m in muscles])
        return moco["time"], a, u
    a = np.column_stack([moco.channel(f"/forceset/{m}/activation") for m in muscles])
    u = np.column_stack([moco.channel(f"/forceset/{m}") for m in muscles])
    return moco.time, a, u


# ---------------------------------------------------------------------------------------- metrics
def emg_correlations(time_s, excitations, muscles) -> dict:
    """Pearson r of excitations with the EMG envelopes interpolated at ``time_s`` (summary.json's pairs)."""
    from myoforce.io.sto import read_sto
    from myoforce.optimal_control.mesh import interpolate

    raw = read_sto(EMG, rotational=())
    emg = interpolate(raw.time, raw.values, time_s)
    out = {}
    for channel, names in EMG_PAIRS.items():
        e = emg[:, raw.labels.index(channel)]
        for m in names:
            u = excitations[:, muscles.index(m)]
            out[f"{channel}~{m}"] = float(np.corrcoef(e, u)[0, 1])
    return out


def rms(a, b) -> float:
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))


def fbp_geometry(kin_times):
    """Lengths, velocities and moment arms of Moco's function-based paths at ``kin_times`` (OpenSim API)."""
    from scipy.interpolate import make_interp_spline

    from myoforce.backends import import_opensim
    from myoforce.data import MusculotendonGeometry, TimeSeries
    from myoforce.model.id import read_kinematics
    from myoforce.model.osim import load_model

    osim = import_opensim()
    mp = osim.ModelProcessor(str(MODEL))
    mp.append(osim.ModOpReplacePathsWithFunctionBasedPaths(str(FBP)))
    m = mp.process()
    s = m.initSystem()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        q_file = read_kinematics(COORDINATES, load_model(MODEL), missing_coordinates="default").coordinates
    spline = make_interp_spline(q_file.time, q_file.values, k=5, axis=0)
    q, qd = spline(kin_times), spline.derivative(1)(kin_times)
    cs = m.getCoordinateSet()
    muscles = m.getMuscles()
    names = tuple(muscles.get(i).getName() for i in range(muscles.getSize()))
    paths = [osim.FunctionBasedPath.safeDownCast(muscles.get(i).getPath()) for i in range(muscles.getSize())]
    coords = [cs.get(i) for i in range(cs.getSize()) if not cs.get(i).isConstrained(s)]
    free = [c.getName() for c in coords]
    col = [q_file.labels.index(c) for c in free]
    L = np.zeros((kin_times.size, len(names)))
    R = np.zeros((kin_times.size, len(names), len(free)))
    for f in range(kin_times.size):
        for c, j in zip(coords, col):
            c.setValue(s, float(q[f, j]), False)
        m.assemble(s)
        m.realizePosition(s)
        for i, p in enumerate(paths):
            L[f, i] = p.getLength(s)
            for k, c in enumerate(coords):
                R[f, i, k] = p.computeMomentArm(s, c)
    V = -np.einsum("fmc,fc->fm", R, qd[:, col])
    return MusculotendonGeometry(TimeSeries(kin_times, L, names, "m"), TimeSeries(kin_times, V, names, "m/s"), R,
                                 tuple(free))


def scheme_study() -> None:
    """Hermite-Simpson vs trapezoidal on MocoInverse's problem (our geometry): accuracy against a 4x
    finer Hermite-Simpson solution at Moco's 115 points, iterations and IPOPT time (docs/optimal_control.md)."""
    from myoforce.solvers import make_solver

    coarse = grid_times()
    fine = np.linspace(T0, T1, 4 * (coarse.size - 1) + 1)     # every 4th point is one of Moco's
    p_coarse, _ = myoforce_problem(coarse)
    p_fine, _ = myoforce_problem(fine)
    runs = {
        "Hermite-Simpson, 57 intervals (115 points)": (p_coarse, dict(transcription="hermite-simpson")),
        "trapezoidal, 114 intervals (115 points)": (p_coarse, dict(transcription="trapezoidal")),
        "trapezoidal, 57 intervals (58 points)": (p_coarse, dict(transcription="trapezoidal",
                                                                 mesh_interval=MESH_INTERVAL)),
        "Hermite-Simpson, 228 intervals (457 points)": (p_fine, dict(transcription="hermite-simpson")),
    }
    moco, _ = stored_moco("MocoInverse_solution.sto")
    sols = {}
    for label, (p, kw) in runs.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sols[label] = make_solver("dynamic-inverse", **dict(MOCO_OPTIONS, **kw)).solve(p)
    reference = sols["Hermite-Simpson, 228 intervals (457 points)"]
    a_ref = reference.activations.values[::4]
    _, a_moco, _ = moco_activations(moco, list(reference.muscles))
    print(f"transcriptions on MocoInverse's problem [{load()}]:")
    for label, s in sols.items():
        t = s.timing
        a = s.activations.values
        extra = "" if a.shape[0] != a_ref.shape[0] else f", activations RMS vs 457-point HS {rms(a, a_ref):.4f}"
        at_moco = a if a.shape[0] == a_moco.shape[0] else a[::4]
        print(f"  {label:<44s} {s.details['iterations']:3d} iterations, objective "
              f"{s.details['total_objective']:.5f}, IPOPT {t['nlp_solve']:.2f} s (CPU {t['nlp_solve_cpu']:.2f} s)"
              f"{extra}, vs Moco {rms(at_moco, a_moco):.4f}")


# ------------------------------------------------------------------------------------------- main
def _line(label, seconds, extra=""):
    print(f"  {label:<44s} {seconds:8.2f} s {extra}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--skip-moco", action="store_true", help="use the stored MocoInverse solution; no Moco timing")
    ap.add_argument("--skip-moco-emg", action="store_true",
                    help="use the stored MocoInverseWithEMG solution and timing (524.76 s) instead of running it")
    ap.add_argument("--no-emg", action="store_true", help="skip the EMG-tracking part")
    ap.add_argument("--no-fbp-check", action="store_true", help="skip the function-based-path geometry check")
    ap.add_argument("--out", default="/tmp/myoforce-bench", help="folder for bench_dynamic_inverse.json")
    ap.add_argument("--schemes", action="store_true",
                    help="only compare Hermite-Simpson and trapezoidal (with a 4x finer reference; no Moco run)")
    args = ap.parse_args(argv)
    if not DATA.is_dir():
        print(f"dataset not found: {DATA} (set MYOFORCE_SHARED_DATA)", file=sys.stderr)
        return 2
    from myoforce.backends import import_opensim

    import_opensim()  # OpenSim in this process: CasADi runs in the spawned worker, as in `myoforce solve`
    if args.schemes:
        scheme_study()
        return 0
    report = {"load_before": os.getloadavg()}
    summary = json.loads((STORED / "moco_inverse_summary.json").read_text())
    print(f"dynamic-inverse vs MocoInverse, Rajagopal walk {T0}-{T1} s, mesh {MESH_INTERVAL} s; {load()}")

    # --- without EMG: myoforce first (cold: worker spawned inside its time), then Moco
    sol, steps, total, warns, cpu = run_myoforce("dynamic-inverse", MOCO_OPTIONS)
    muscles = list(sol.muscles)
    print("myoforce dynamic-inverse (whole solve from files):")
    for k, v in steps.items():
        _line(k, v)
    _line("total", total, f"(CPU {cpu:.2f} s, this process + worker NLP) [{load()}]")
    print(f"  IPOPT: {sol.details['ipopt_status']}, {sol.details['iterations']} iterations, objective "
          f"{sol.details['total_objective']:.4f} (Moco stored: {summary['moco_inverse']['objective']:.4f}); "
          f"{int(sol.success.sum())}/{sol.n_frames} frames solved; NLP {sol.details['n_variables']} variables, "
          f"{sol.details['n_constraints']} constraints; build {sol.timing.get('nlp_build', float('nan')):.2f} s, "
          f"IPOPT {sol.timing.get('nlp_solve', float('nan')):.2f} s")
    report["myoforce"] = {"steps_s": steps, "total_s": total, "cpu_s": cpu, "status": sol.details["ipopt_status"],
                          "iterations": sol.details["iterations"], "objective": sol.details["total_objective"],
                          "frames_solved": int(sol.success.sum()), "warnings": warns}
    if args.skip_moco:
        moco_sto, _ = stored_moco("MocoInverse_solution.sto")
        moco = moco_sto
        moco_total = summary["moco_inverse"]["init_s"] + summary["moco_inverse"]["solve_s"]
        print(f"MocoInverse: STORED solution and timing (not run here): {moco_total:.2f} s")
    else:
        moco = run_moco(False)
        moco_total = moco["total_s"]
        print("MocoInverse (whole solve: ModelProcessor, MocoInverse.solve()):")
        _line("total", moco_total, f"(CPU {moco['cpu_s']:.2f} s, all its threads) [{load()}]")
        print(f"  {moco['status']}, {moco['iterations']} iterations, objective {moco['objective']:.4f}")
        print(f"CPU ratio Moco / myoforce: {moco['cpu_s'] / cpu:.1f}x")
        report["moco_cpu_s"] = moco["cpu_s"]
    tm, am, um = moco_activations(moco, muscles)
    a = sol.activations.values
    np.testing.assert_allclose(tm, sol.time, atol=1e-9)
    d_act = rms(a, am)
    print(f"ratio Moco / myoforce: {moco_total / total:.1f}x{' (stored Moco time)' if args.skip_moco else ''}")
    print(f"activations RMS difference vs MocoInverse: {d_act:.4f} (max |diff| {np.max(np.abs(a - am)):.3f}; "
          f"80 muscles x {a.shape[0]} times)")
    stored_sto, _ = stored_moco("MocoInverse_solution.sto")
    _, a_stored, _ = moco_activations(stored_sto, muscles)
    print(f"  (vs the stored MocoInverse solution: {rms(a, a_stored):.4f}; this run's Moco vs stored: "
          f"{rms(am, a_stored):.4f})")
    report.update(moco_total_s=moco_total, moco_stored=args.skip_moco, ratio=moco_total / total,
                  activation_rms=d_act, activation_rms_stored=rms(a, a_stored))

    r_ours = emg_correlations(sol.time, sol.excitations.values, muscles)
    r_moco = emg_correlations(tm, um, muscles)
    report["emg_r_no_tracking"] = {"myoforce": r_ours, "moco": r_moco}

    # --- problem differences: geometry (OpenSim paths vs Moco's function-based paths)
    if not args.no_fbp_check:
        t = time.perf_counter()
        geo_fbp = fbp_geometry(sol.time)
        t_fbp = time.perf_counter() - t
        prob, _ = myoforce_problem(sol.time)
        geo = prob.geometry
        order = [geo_fbp.muscles.index(m) for m in geo.muscles]
        cols = [geo_fbp.coordinates.index(c) for c in geo.coordinates if not c.startswith("mtp")]
        mine = [j for j, c in enumerate(geo.coordinates) if not c.startswith("mtp")]
        dl = geo.lengths.values - geo_fbp.lengths.values[:, order]
        dr = geo.moment_arms[:, :, mine] - geo_fbp.moment_arms[:, order][:, :, cols]
        worst_l = np.argsort(-np.sqrt(np.mean(dl ** 2, axis=0)))[:3]
        print(f"geometry, OpenSim paths vs function-based paths (OpenSim API, {t_fbp:.1f} s, not timed): "
              f"length RMS {np.sqrt(np.mean(dl ** 2)) * 1e3:.2f} mm (largest "
              + ", ".join(f"{geo.muscles[i]} {np.sqrt(np.mean(dl[:, i] ** 2)) * 1e3:.1f} mm" for i in worst_l)
              + f"), moment arms about the tracked coordinates RMS {np.sqrt(np.mean(dr ** 2)) * 1e3:.2f} mm "
              f"(max {np.max(np.abs(dr)) * 1e3:.1f} mm)")
        sol_f, steps_f, total_f, _, _ = run_myoforce("dynamic-inverse", MOCO_OPTIONS, geometry=geo_fbp)
        d_f = rms(sol_f.activations.values, am)
        print(f"myoforce on the function-based-path geometry (same geometry as Moco): activations RMS vs Moco "
              f"{d_f:.4f}, {sol_f.details['ipopt_status']}, {sol_f.details['iterations']} iterations, objective "
              f"{sol_f.details['total_objective']:.4f}; whole solve without geometry {total_f:.2f} s")
        report["fbp_check"] = {"length_rms_m": float(np.sqrt(np.mean(dl ** 2))),
                               "moment_arm_rms_m": float(np.sqrt(np.mean(dr ** 2))),
                               "activation_rms_vs_moco": d_f, "objective": sol_f.details["total_objective"]}

    print("Pearson r, excitations vs EMG without tracking (myoforce | Moco this run | Moco stored):")
    stored_r = summary["emg_shape_correlation_no_emg_tracking"]
    for key in r_ours:
        print(f"  {key:<32s} {r_ours[key]:6.3f} | {r_moco[key]:6.3f} | {stored_r.get(key, float('nan')):6.3f}")

    if not args.no_emg:
        emg_map = {m: ch for m, (ch, _) in TRACKED.items()}
        fixed = {m: f for m, (_, f) in TRACKED.items()}
        runs = {}
        variants = [("fixed scales 0.77/0.87/0.37", dict(emg_scale=fixed), None), ("estimated scales", {}, None)]
        if not args.no_fbp_check:
            variants.append(("fixed scales, function-based-path geometry", dict(emg_scale=fixed), geo_fbp))
        for label, opts, geom in variants:
            s_e, st_e, tot_e, w_e, cpu_e = run_myoforce("dynamic-inverse-emg", dict(
                MOCO_OPTIONS, emg_map=emg_map, emg_weight=50.0, **opts), emg=True, geometry=geom)
            runs[label] = (s_e, tot_e)
            print(f"myoforce dynamic-inverse-emg, {label}: total {tot_e:.2f} s (CPU {cpu_e:.2f} s) [{load()}], "
                  f"{s_e.details['ipopt_status']}, {s_e.details['iterations']} iterations, objective "
                  f"{s_e.details['total_objective']:.4f}"
                  + (f", scales {s_e.details['parameters']}" if not opts else ""))
        if args.skip_moco_emg:
            moco_e, _ = stored_moco("MocoInverseWithEMG_solution.sto")
            # the summary stores the solve time only; the no-EMG run's set-up (init_s) is added
            moco_e_total = summary["moco_inverse_with_emg"]["solve_s"] + summary["moco_inverse"]["init_s"]
            print(f"MocoInverseWithEMG: STORED solution and timing (not run here, --skip-moco-emg): "
                  f"{moco_e_total:.2f} s (stored solve {summary['moco_inverse_with_emg']['solve_s']:.2f} s + "
                  f"the no-EMG run's set-up {summary['moco_inverse']['init_s']:.2f} s)")
        else:
            moco_e = run_moco(True)
            moco_e_total = moco_e["total_s"]
            print(f"MocoInverseWithEMG (whole solve): {moco_e_total:.2f} s (CPU {moco_e['cpu_s']:.2f} s) [{load()}], "
                  f"{moco_e['status']}, {moco_e['iterations']} iterations, objective {moco_e['objective']:.4f}")
        te, ae, ue = moco_activations(moco_e, muscles)
        r_moco_e = emg_correlations(te, ue, muscles)
        report["emg"] = {"moco_total_s": moco_e_total, "moco_stored": args.skip_moco_emg, "moco_r": r_moco_e}
        for label, (s_e, tot_e) in runs.items():
            r_e = emg_correlations(s_e.time, s_e.excitations.values, muscles)
            timed = "function-based" not in label   # its geometry came precomputed: no whole-solve time
            print(f"with EMG tracking ({label}): "
                  + (f"ratio Moco / myoforce {moco_e_total / tot_e:.1f}x" if timed else "not timed (geometry given)")
                  + f"{' (stored Moco time)' if args.skip_moco_emg and timed else ''}; activations RMS vs "
                  f"Moco-with-EMG {rms(s_e.activations.values, ae):.4f}")
            report["emg"][label] = {"total_s": tot_e, "ratio": moco_e_total / tot_e, "r": r_e,
                                    "parameters": dict(s_e.details["parameters"]),
                                    "activation_rms": rms(s_e.activations.values, ae)}
        print("Pearson r, excitations vs EMG WITH tracking (myoforce " + " | myoforce ".join(runs) + " | Moco"
              f"{' stored' if args.skip_moco_emg else ' this run'} | Moco without tracking):")
        for key in r_moco_e:
            vals = [report["emg"][lab]["r"][key] for lab in runs]
            mark = " *" if key in ACCEPTANCE_PAIRS else ""
            print(f"  {key:<32s} " + " | ".join(f"{v:6.3f}" for v in vals)
                  + f" | {r_moco_e[key]:6.3f} | {r_moco[key]:6.3f}{mark}")
        print("  (* calf, tibialis anterior, hamstrings: the pairs named by the acceptance of issue 14)")
    report["load_after"] = os.getloadavg()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from myoforce.io.atomic import atomic_write

    with atomic_write(out / "bench_dynamic_inverse.json") as fh:
        fh.write(json.dumps(report, indent=2, default=float))
    print(f"written {out / 'bench_dynamic_inverse.json'}; {load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
