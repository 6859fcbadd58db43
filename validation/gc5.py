"""Knee Grand Challenge GC5 (subject PS) validation harness: model knee contact force vs eTibia.

The harness behind ``validation/gc5_knee_contact.py`` (the command-line script) and
``tests/validation/test_gc5_knee_contact.py``; it lives beside them in the repository, not in the
library. Everything here composes public myoforce functions (the muscle problem is
:func:`myoforce.pipeline.build_problem`, as in ``myoforce solve`` and ``myoforce run``); the only extra
step is OpenSim's own
StaticOptimization (AnalyzeTool), run for ``so-opensim`` (the reference tool's own answer; since
myoforce's ``so-opensim`` covers Millard2012EquilibriumMuscle it can be solved in-process too, see
docs/solvers.md). OpenSim is given a copy of the IK file with the patella coordinates in radians:
the dataset writes the coupled coordinates ``knee_angle_*_beta`` in degrees like the rotational
ones, and OpenSim converts only rotational coordinates, which put the patella 57x too far.

Pipeline per trial (all choices are stated in docs/validation.md):

1. coordinates: the dataset's OpenSim IK (``*_kinematics.mot``, re-zeroed at left foot strike),
   zero-lag Butterworth low-pass ``LOWPASS`` Hz (2nd order per pass), coupled patella coordinate
   from its constraint;
2. inverse dynamics with the GRF ``*_kinetics.mot`` (plates assigned to the feet by COP
   proximity; forces and torques low-passed at the same cut-off);
3. musculotendon geometry (OpenSim), muscle parameters of the model;
4. muscle forces by each method with the model's own 19 CoordinateActuators (lumbar actuators,
   pelvis residuals, hip/knee/ankle reserves: the actuators the source study solved with);
5. knee load = OpenSim JointReaction equivalent (:func:`myoforce.contact.joint_reaction_forces`)
   of ``walker_knee_l`` on ``tibia_l`` in the ``tibia_l`` frame; its magnitude is compared with
   eTibia ``F_total_magnitude``, the two-point compartment split with ``F_medial``/``F_lateral``;
6. time normalisation: left foot strike to the next left foot strike from the C3D events,
   moved to the file clock with the TRC ``OrigDataStartFrame``; 101 samples, linear interpolation.
"""

from __future__ import annotations

import hashlib
import json
import time as _time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "DATASET", "TRIALS", "BODY_WEIGHT", "LOWPASS", "KNEE", "MYOFORCE_METHODS", "N_SAMPLES", "KNEE_GROUPS",
    "PreparedTrial", "POLICY_KW", "default_cache", "trial_paths", "gait_cycle", "prepare_trial",
    "solve_myoforce", "reserve_info", "opensim_static_optimization", "coupled_in_radians", "read_opensim_forces", "knee_contact",
    "opensim_kinematics", "compare", "dump_json", "contributions", "normalize_knee", "EMG_METHODS", "emg_trial",
    "solve_emg_method",
]

DATASET = "knee-grand-challenge-GC5-PS"
TRIALS = ("ss1", "ss3", "ss8", "ss9", "ss11")
#: Body weight used by the source study (analyze_JRFs.m: 75 kg x 9.81 m/s^2, PROVENANCE.md), N.
BODY_WEIGHT = 75.0 * 9.81
LOWPASS = 6.0
KNEE = "walker_knee_l"
#: Methods myoforce solves in-process; "so-opensim" is OpenSim's own StaticOptimization.
MYOFORCE_METHODS = ("so-I", "so-II", "so-III", "so-IV")
#: Methods that read a calibrated EMG-driven model (``--emg-params``): the muscle problem of
#: :func:`myoforce.pipeline.emg_driven.emg_driven_problem` (every muscle, one unbounded reserve per
#: coordinate: the moment error), the contact loads of :func:`myoforce.pipeline.emg_driven.emg_driven_contact`.
EMG_METHODS = ("emg-driven", "emg-assisted")
N_SAMPLES = 101


def default_cache() -> Path:
    """Where prepared trials and OpenSim SO runs are cached by default: /tmp/myoforce_validation_cache."""
    return Path("/tmp/myoforce_validation_cache")


def trial_paths(data: Path, trial: str) -> dict[str, Path]:
    stem = data / f"PS_ngait_og_{trial}"
    return {"c3d": stem.with_suffix(".c3d"), "trc": stem.with_suffix(".trc"),
            "ik": Path(f"{stem}_kinematics.mot"), "grf": Path(f"{stem}_kinetics.mot")}


def _digest(*paths: Path, extra: str = "") -> str:
    h = hashlib.sha256(extra.encode())
    for p in paths:
        h.update(Path(p).read_bytes())
    return h.hexdigest()[:16]


#: The actuators the source study solved with: the model's own 19 CoordinateActuators (lumbar actuators,
#: pelvis residuals, hip/knee/ankle reserves), no added reserves.
POLICY_KW = {"model_actuators": True, "reserve_optimal_force": None}


def gait_cycle(paths: dict[str, Path]) -> tuple[float, float]:
    """Left foot strike -> next left foot strike, on the kinematics/GRF file clock (s)."""
    from myoforce.io.c3d import read_c3d
    from myoforce.io.trc import read_trc_header

    trial = read_c3d(paths["c3d"])
    fs = np.sort(trial.events.select("Foot Strike", context="Left"))
    if fs.size < 2:
        raise ValueError(f"{paths['c3d']}: need two left foot strikes, found {fs.size}")
    h = read_trc_header(paths["trc"])
    offset = (float(h["OrigDataStartFrame"]) - 1.0) / float(h.get("OrigDataRate") or h["DataRate"])
    return float(fs[0] - offset), float(fs[1] - offset)


@dataclass
class PreparedTrial:
    name: str
    kinematics: object        # Kinematics incl. the coupled patella coordinates
    joint_moments: object     # JointMoments (all coordinates)
    geometry: object          # MusculotendonGeometry
    cycle: tuple[float, float]
    seconds: float


def prepare_trial(model, data: Path, trial: str, *, cache: Path | None = None, lowpass: float = LOWPASS):
    """Kinematics, inverse dynamics, geometry and gait cycle of one trial (pickled in ``cache``)."""
    from myoforce.data import Kinematics
    from myoforce.model.geometry import musculotendon_geometry
    from myoforce.model.id import enforce_coupled_coordinates, inverse_dynamics, read_kinematics

    paths = trial_paths(data, trial)
    key = _digest(Path(model.path), paths["ik"], paths["grf"], extra=f"prepare-v1 lowpass={lowpass}")
    file = None if cache is None else Path(cache) / f"{Path(model.path).stem}_{trial}_{key}.npz"
    if file is not None and file.is_file():
        return _load(file, trial)
    t0 = _time.perf_counter()
    kin = enforce_coupled_coordinates(model, read_kinematics(paths["ik"], model, lowpass=lowpass))
    jm = inverse_dynamics(model, paths["ik"], grf=paths["grf"], lowpass=lowpass)
    # geometry: the coupled (dependent) coordinates are recomputed from their constraints
    ind = [c for c in kin.coordinates.labels if not c.endswith("_beta")]
    kg = Kinematics(kin.coordinates.select(ind), kin.speeds.select(ind), kin.accelerations.select(ind))
    geo = musculotendon_geometry(model, kg)
    prep = PreparedTrial(trial, kin, jm, geo, gait_cycle(paths), _time.perf_counter() - t0)
    if file is not None:
        _save(file, prep)
    return prep


_SERIES = {"q": ("kinematics", "coordinates"), "u": ("kinematics", "speeds"), "a": ("kinematics", "accelerations"),
           "id": ("joint_moments", "moments"), "l": ("geometry", "lengths"), "v": ("geometry", "velocities")}


def _save(file: Path, prep: PreparedTrial) -> None:
    from myoforce.io.atomic import atomic_write

    arrays = {"cycle": np.array(prep.cycle), "seconds": np.array(prep.seconds),
              "moment_arms": prep.geometry.moment_arms, "geo_coordinates": np.array(prep.geometry.coordinates),
              "residual_labels": np.array(prep.joint_moments.residuals.labels)}
    for k, (a, b) in _SERIES.items():
        ts = getattr(getattr(prep, a), b)
        arrays.update({f"{k}_time": ts.time, f"{k}_values": ts.values, f"{k}_labels": np.array(ts.labels),
                       f"{k}_units": np.array(ts.units), f"{k}_meta": np.array([ts.frame, ts.name])})
    if prep.geometry.flagged is not None:
        arrays["flagged"] = prep.geometry.flagged
    file.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(file, "wb") as fh:
        np.savez(fh, **arrays)


def _load(file: Path, trial: str) -> PreparedTrial:
    from myoforce.data import JointMoments, Kinematics, MusculotendonGeometry, TimeSeries

    with np.load(file, allow_pickle=False) as z:
        ts = {k: TimeSeries(z[f"{k}_time"], z[f"{k}_values"], [str(x) for x in z[f"{k}_labels"]],
                            [str(x) for x in z[f"{k}_units"]], frame=str(z[f"{k}_meta"][0]),
                            name=str(z[f"{k}_meta"][1])) for k in _SERIES}
        kin = Kinematics(ts["q"], ts["u"], ts["a"])
        jm = JointMoments(ts["id"], ts["id"].select([str(x) for x in z["residual_labels"]]))
        geo = MusculotendonGeometry(ts["l"], ts["v"], z["moment_arms"], tuple(str(x) for x in z["geo_coordinates"]),
                                    z["flagged"] if "flagged" in z else None)
        return PreparedTrial(trial, kin, jm, geo, tuple(float(x) for x in z["cycle"]), float(z["seconds"]))


def solve_myoforce(model, prep: PreparedTrial, method: str):
    """Muscle + actuator forces (TimeSeries in the forces.sto layout) and a reserve summary."""
    from myoforce.model.muscle_parameters import read_muscle_parameters
    from myoforce.pipeline import ActuatorPolicy, build_problem
    from myoforce.pipeline.outputs import solution_tables
    from myoforce.solvers import make_solver

    # locked subtalar/mtp dropped, the patella's generalized force folded onto the knee (as
    # `myoforce solve` and `myoforce run` do; docs/decisions.md)
    problem, _ = build_problem(model.opensim_model, prep.kinematics, prep.joint_moments, prep.geometry,
                               read_muscle_parameters(model), policy=ActuatorPolicy(**POLICY_KW),
                               source=f"GC5 {prep.name}")
    t0 = _time.perf_counter()
    sol = make_solver(method).solve(problem)
    seconds = _time.perf_counter() - t0
    _, forces = solution_tables(sol)
    info = {"solve_s": seconds, "frames_solved": int(np.sum(sol.success)), "n_frames": int(sol.n_frames)}
    info.update(reserve_info(forces, prep))
    return forces, info


def reserve_info(forces, prep: PreparedTrial) -> dict:
    """Peak |left-knee reserve| (N*m) and peak |ID knee moment| (N*m) over the cycle."""
    t = forces.time
    c0, c1 = prep.cycle
    inside = (t >= c0 - 1e-9) & (t <= c1 + 1e-9)
    out = {}
    for lab in forces.labels:
        if lab == "knee_angle_l_coordAct":
            out["knee_l_reserve_peak_Nm"] = float(np.max(np.abs(forces.channel(lab)[inside])))
    m = prep.joint_moments.moments
    tm = m.time
    im = (tm >= c0 - 1e-9) & (tm <= c1 + 1e-9)
    out["knee_l_id_moment_peak_Nm"] = float(np.max(np.abs(m.channel("knee_angle_l")[im])))
    return out


def opensim_static_optimization(model, data: Path, trial: str, folder: Path, *, lowpass: float = LOWPASS):
    """OpenSim 4.6 AnalyzeTool + StaticOptimization (activation exponent 2, muscle physiology on,
    every frame, the model's own force set) on the IK file; external loads as in our ID.

    Returns the path of ``<folder>/gc5_so_SO_force.sto`` (reused when present with the same key)
    and the seconds OpenSim took (None when reused). Use :func:`read_opensim_forces` to read it
    on the IK frames (OpenSim may write frames of its padded coordinates past the IK end).
    """
    from myoforce.backends import import_opensim
    from myoforce.contact import prepare_external_loads
    from myoforce.model.id import read_kinematics
    from myoforce.model.osim import quiet_opensim

    osim = import_opensim()
    paths = trial_paths(data, trial)
    folder = Path(folder)
    key = _digest(Path(model.path), paths["ik"], paths["grf"], extra=f"opensim-so-v2 lowpass={lowpass}")
    out = folder / f"{Path(model.path).stem}_{trial}_{key}_opensim_so"
    force = out / "gc5_so_SO_force.sto"
    if force.is_file():
        return force, None
    out.mkdir(parents=True, exist_ok=True)
    ik = coupled_in_radians(paths["ik"], model, out / "ik_coupled_in_radians.mot")
    kin = read_kinematics(paths["ik"], model, lowpass=lowpass)
    loads = prepare_external_loads(model, kin.coordinates, paths["grf"], None, out, lowpass=lowpass,
                                   threshold=20.0, assignment=None, lab_to_opensim="auto")
    tool = osim.AnalyzeTool()
    tool.setName("gc5_so")
    tool.setModelFilename(str(Path(model.path).resolve()))
    tool.setCoordinatesFileName(str(ik.resolve()))
    tool.setLowpassCutoffFrequency(float(lowpass))
    tool.setExternalLoadsFileName(str(loads.xml))
    tool.setResultsDir(str(out))
    from myoforce.io.sto import read_sto

    ik_time = read_sto(paths["ik"], rotational=()).time
    tool.setInitialTime(float(ik_time[0]))
    tool.setFinalTime(float(ik_time[-1]))  # SO is per frame: the end only limits the frames solved
    tool.setReplaceForceSet(False)
    so = osim.StaticOptimization()
    so.setName("SO")
    so.setActivationExponent(2)
    so.setUseModelForceSet(True)
    so.setUseMusclePhysiology(True)
    so.setStepInterval(1)
    tool.getAnalysisSet().cloneAndAppend(so)
    setup = out / "setup_so.xml"
    tool.printToXML(str(setup))
    t0 = _time.perf_counter()
    with quiet_opensim(osim):
        osim.AnalyzeTool(str(setup), True).run()
    return force, _time.perf_counter() - t0


def coupled_in_radians(ik: Path, model, out: Path) -> Path:
    """A copy of an ``inDegrees=yes`` coordinates file whose coupled angles are in radians.

    OpenSim's tools convert only coordinates of motion type Rotational from degrees; a coupled
    angle (the GC5 patella ``knee_angle_*_beta``) written in degrees would be read as radians.
    Other columns are copied as text. A file in radians is returned unchanged (its own path).
    """
    lines = Path(ik).read_text().splitlines()
    end = next(i for i, x in enumerate(lines) if x.strip().lower() == "endheader")
    if not any(x.strip().lower() == "indegrees=yes" for x in lines[:end]):
        return Path(ik)
    cols = lines[end + 1].split("\t")
    # OpenSim's own motion type decides its conversion; among its "coupled" coordinates, those
    # that turn a body (not only translate one, like gait2392's pelvis_tx) are angles
    cs = model.opensim_model.getCoordinateSet()
    coupled = {c.name for c in model.coordinates
               if int(cs.get(c.name).getMotionType()) == 3 and c.motion_type != "translational"}
    idx = [j for j, c in enumerate(cols) if c in coupled]
    rows = []
    for line in lines[end + 2:]:
        if not line.strip():
            continue
        v = line.split("\t") if "\t" in line else line.split()
        for j in idx:
            v[j] = repr(float(np.radians(float(v[j]))))
        rows.append("\t".join(v))
    from myoforce.io.atomic import atomic_write

    with atomic_write(out) as fh:
        fh.write("\n".join(lines[:end + 2] + rows) + "\n")
    return Path(out)


def read_opensim_forces(force_file: Path, ik: Path):
    """OpenSim SO forces restricted to the IK file's time span (TimeSeries, N and N*m)."""
    from myoforce.contact.joint_reaction import read_forces
    from myoforce.io.sto import read_sto

    f = read_forces(force_file)
    t = read_sto(ik, rotational=()).time
    keep = (f.time >= t[0] - 1e-6) & (f.time <= t[-1] + 1e-6)
    return type(f)(f.time[keep], f.values[keep], list(f.labels), list(f.units), frame=f.frame, name=f.name)


def knee_contact(model, kinematics, forces, grf: Path, cycle, *, lowpass: float = LOWPASS) -> dict:
    """Left-knee load on the tibia in the tibial frame, time-normalised (101 samples, N).

    Returns a dict of arrays: ``magnitude`` |F|, ``axial`` -F_y (compression along the tibial
    long axis), ``medial``, ``lateral`` (two-point frontal-plane split, d = 40 mm) and the
    reaction moment magnitude ``moment`` (N*m).
    """
    from myoforce.contact import joint_reaction_forces, knee_compartment_forces

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # lift-off (negative compartment) warnings are reported as numbers
        cf = joint_reaction_forces(model, kinematics, forces, external_loads=grf, grf_lowpass=lowpass,
                                   joints=[KNEE], frame="child")
        comp = knee_compartment_forces(cf)
    return normalize_knee(cf, comp, cycle)


def normalize_knee(cf, comp, cycle) -> dict:
    """The curves of :func:`knee_contact` from ContactForces ``cf`` (knee on the tibia, tibial frame)
    and its compartments ``comp``, time-normalised over ``cycle`` (101 samples)."""
    F = cf.force(KNEE)
    M = cf.moment(KNEE)
    t = cf.loads.time
    s = np.linspace(cycle[0], cycle[1], N_SAMPLES)
    if s[0] < t[0] - 1e-6 or s[-1] > t[-1] + 1.5 / 120:
        raise ValueError(f"cycle {cycle} outside the kinematics {t[0]:.4f}-{t[-1]:.4f} s")
    s = np.clip(s, t[0], t[-1])  # the last strike may fall up to a sample after the last IK frame
    norm = lambda x: np.interp(s, t, x)
    return {"magnitude": norm(np.linalg.norm(F, axis=1)), "axial": norm(-F[:, 1]),
            "medial": norm(comp.channel(f"{KNEE}_medial_force")),
            "lateral": norm(comp.channel(f"{KNEE}_lateral_force")),
            "moment": norm(np.linalg.norm(M, axis=1))}


def opensim_kinematics(model, ik: Path, times, lowpass: float = LOWPASS):
    """Coordinates prepared as OpenSim's AnalyzeTool prepared them for its SO run."""
    from myoforce.model.tool_kinematics import opensim_tool_kinematics

    return opensim_tool_kinematics(model.opensim_model, ik, np.asarray(times, float), lowpass=lowpass)


def compare(est: np.ndarray, ref: np.ndarray, body_weight: float = BODY_WEIGHT) -> dict:
    """Pearson r, RMSE (N, %BW), error at the measured peak (%), peak-to-peak error (%), peaks (N),
    and the maximum cross-correlation within +-10 % of the cycle with its lag (% cycle; negative:
    the model leads the measurement)."""
    from myoforce.validation import max_cross_correlation, pearson_r, relative_peak_error, rmse

    e = float(rmse(est, ref))
    xc = max_cross_correlation(est, ref, rate=1.0, max_lag=10.0)  # one sample per % of cycle, +-10 %
    return {"r": float(pearson_r(est, ref)), "rmse_N": e, "rmse_pBW": 100.0 * e / body_weight,
            "error_at_measured_peak_pct": float(relative_peak_error(est, ref)),
            "peak_to_peak_error_pct": float(100.0 * (np.max(est) - np.max(ref)) / np.max(ref)),
            "peak_model_N": float(np.max(est)), "peak_measured_N": float(np.max(ref)),
            "measured_peak_percent_cycle": float(np.argmax(ref) * 100.0 / (len(ref) - 1)),
            "max_xcorr_within_10pct": float(xc.value), "xcorr_lag_pct_cycle": float(xc.lag)}


def dump_json(obj, path: Path) -> None:
    from myoforce.io.atomic import atomic_write

    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path) as fh:
        json.dump(obj, fh, indent=2)


#: Muscle groups of the left knee for the contribution analysis (Rajagopal 2015 names).
KNEE_GROUPS = {
    "quadriceps": ("vasmed_l", "vaslat_l", "vasint_l", "recfem_l"),
    "hamstrings": ("bflh_l", "bfsh_l", "semimem_l", "semiten_l"),
    "gastrocnemius": ("gasmed_l", "gaslat_l"),
    "other knee muscles": ("grac_l", "sart_l", "tfl_l"),
}


def contributions(model, kinematics, forces, grf: Path, cycle, *, lowpass: float = LOWPASS) -> dict:
    """Axial (-F_y, N) left-knee contact force per source, time-normalised (101 samples).

    At a fixed state the reaction is linear in the applied forces (forward accelerations are
    linear in them too), so F(all) = F(none) + sum_g [F(g alone) - F(none)] exactly, with
    "none" = every muscle force zero (external loads, gravity, inertia, actuators). Groups:
    :data:`KNEE_GROUPS`, then every other muscle ("muscles not crossing the knee").
    """
    from myoforce.data import TimeSeries

    muscles = [lab for lab in forces.labels if not lab.endswith("_coordAct") and not lab.startswith("lumbar_")]
    groups = dict(KNEE_GROUPS)
    grouped = {m for g in groups.values() for m in g}
    groups["muscles not crossing the knee"] = tuple(m for m in muscles if m not in grouped)

    def only(keep):
        v = np.array(forces.values, dtype=float)
        for j, lab in enumerate(forces.labels):
            if lab in muscles and lab not in keep:
                v[:, j] = 0.0
        return TimeSeries(forces.time, v, list(forces.labels), list(forces.units), name="subset")

    base = knee_contact(model, kinematics, only(()), grf, cycle, lowpass=lowpass)["axial"]
    out = {"external loads, inertia, actuators": base}
    for g, names in groups.items():
        out[g] = knee_contact(model, kinematics, only(set(names)), grf, cycle, lowpass=lowpass)["axial"] - base
    return out


def emg_trial(model, data: Path, trial: str, params):
    """The EMG-driven prediction of one trial and its whole-model muscle problem.

    ``myoforce emg-driven predict``'s preparation (:func:`myoforce.pipeline.emg_driven.predict_emg_driven`:
    C3D EMG envelopes, IK and GRF files, the time offset from the TRC) with the calibrated
    ``params``; the problem: :func:`myoforce.pipeline.emg_driven.emg_driven_problem` with every muscle.
    Returns (EMGDrivenPredictionResult, MuscleProblem).
    """
    from myoforce.pipeline.emg_driven import emg_driven_problem, predict_emg_driven

    res = predict_emg_driven(params, trial_paths(data, trial)["c3d"], model=model)
    problem, _ = emg_driven_problem(model, res.prepared)
    return res, problem


def solve_emg_method(model, res, problem, method: str, params, cycle, **options):
    """(knee curves as :func:`knee_contact`, MuscleSolution) of an EMG method on :func:`emg_trial`'s problem."""
    from myoforce.pipeline.emg_driven import emg_driven_contact
    from myoforce.solvers import make_solver

    sol = make_solver(method, parameters=params, **options).solve(problem)
    jc = emg_driven_contact(model, res.prepared, problem, sol, joints=[KNEE],
                            lowpass=params.options.get("lowpass_hz", LOWPASS))
    return normalize_knee(jc.contact, jc.compartments, cycle), sol
