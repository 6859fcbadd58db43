"""``myoforce predict-gait`` as one function: a 2-D predictive gait cycle of a model at a prescribed speed.

:func:`run_predict_gait`:

1. loads the model (default: the built-in sagittal model), its coordinate actuators and smooth
   foot contacts; a model without contact spheres gets the heel and forefoot spheres of Moco's
   2-D walking model on its foot body (:data:`FOOT_SPHERES`; both models share gait2392's foot
   frame);
2. reads the initial guess (coordinates of one gait cycle, .sto/.mot; default for the built-in
   model: its synthetic example cycle), fits the polynomial musculotendon geometry to OpenSim over
   the guess's range of motion (and its left/right mirror for a half cycle) widened by 10 deg;
3. solves :func:`myoforce.optimal_control.gait_prediction.solve_gait_prediction` in the CasADi
   worker: no kinematics tracked, periodicity (a half cycle mirrored for a two-legged model, a full
   cycle with pelvis generalized forces for the one-legged built-in model), the average speed, effort
   (excitations and actuator controls cubed) per distance walked;
4. compares the predicted joint angles with a reference gait (``reference``, default the guess):
   Pearson r and RMSE per rotational coordinate after normalizing both to the cycle;
5. writes kinematics, speeds, excitations, activations, forces, the foot contact forces and
   ``prediction.json`` (atomic files, units in every header).
"""

from __future__ import annotations

import time as _time
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..data import TimeSeries
from ..errors import InputFileError, ModelError

__all__ = ["PredictRun", "run_predict_gait", "FOOT_SPHERES", "foot_spheres", "compare_with_reference",
           "guess_bounds", "BOUND_MARGIN"]

#: Moco's example2DWalking model (2D_gait.osim, OpenSim 4.6; Dembia et al. 2020): heel and forefoot
#: SmoothSphereHalfSpaceForce in calcn_r's frame: (location m, radius m); stiffness 3067776 N/m^2,
#: dissipation 2 s/m, friction 0.8/0.8/0.5, transition velocity 0.2 m/s; the ground normal -y.
FOOT_SPHERES = {"heel": ((0.031307527581931796, 0.010435842527310599, 0.0), 0.035),
                "front": ((0.1774093214, -0.0156537626, 0.0052179227), 0.015)}


def foot_spheres(definition, body: str):
    """The :data:`FOOT_SPHERES` on ``body`` as ContactSphereDefinitions."""
    from ..model.multibody import ContactSphereDefinition

    names = [b.name for b in definition.bodies]
    if body not in names:
        raise ModelError(f"model {definition.name!r} has no body {body!r} for the foot contact spheres")
    return tuple(ContactSphereDefinition(f"contact_{k}_{body}", names.index(body), np.array(loc), r,
                                         np.array([0.0, -1.0, 0.0]), np.zeros(3), 3067776.0, 2.0, 0.8, 0.8, 0.5,
                                         0.2) for k, (loc, r) in FOOT_SPHERES.items())


#: Default coordinate bounds of a prediction: the guess's range widened by these (rad; m). Moco's
#: 2-D predictive example bounds its states likewise; without bounds an effort-minimizing one-leg
#: model whose pelvis forces are cheap tilts its pelvis by 60 deg (10 intervals, built-in model).
BOUND_MARGIN = {"rotational": np.deg2rad(15.0), "translational": 0.1}


def guess_bounds(definition, guess: TimeSeries) -> dict:
    """Coordinate -> (low, high): the guess's range widened by :data:`BOUND_MARGIN`; the forward
    translation is left to the model's range (it must grow with the speed)."""
    from ..optimal_control.gait_nlp import forward_coordinate

    fwd = forward_coordinate(definition)
    out = {}
    for k, c in enumerate(definition.coordinates):
        if k == fwd:
            continue
        m = BOUND_MARGIN["rotational" if definition.rotational[k] else "translational"]
        out[c] = (float(guess.values[:, k].min() - m), float(guess.values[:, k].max() + m))
    return out


@dataclass(frozen=True, eq=False)
class PredictRun:
    """What :func:`run_predict_gait` computed and wrote (``solution``: a PredictionSolution)."""

    out: Path
    model: str
    solution: Any
    comparison: Mapping[str, Any]
    files: Mapping[str, Path] = field(default_factory=dict)
    timing: Mapping[str, float] = field(default_factory=dict)


def _read_coordinates(path, definition) -> TimeSeries:
    from ..io.sto import read_sto
    from ..model.geometry import coordinate_label_to_name

    path = Path(path)
    if not path.is_file():
        raise InputFileError(path, "not found (a .sto/.mot of coordinates)")
    rot = {c for c, r in zip(definition.coordinates, definition.rotational) if r}
    with warnings.catch_warnings():  # the labels only (a Moco file names its columns by path)
        warnings.simplefilter("ignore")
        raw = read_sto(path, in_degrees=False)
    ts = read_sto(path, rotational=[lab for lab in raw.labels if coordinate_label_to_name(lab) in rot])
    labels = [coordinate_label_to_name(lab) for lab in ts.labels]
    keep = [i for i, lab in enumerate(labels) if lab in definition.coordinates]
    missing = [c for c in definition.coordinates if c not in labels]
    if missing:
        raise InputFileError(path, f"lacks the model coordinates {missing}")
    values = ts.values[:, keep]
    names = [labels[i] for i in keep]
    order = [names.index(c) for c in definition.coordinates]
    units = tuple("rad" if r else "m" for r in definition.rotational)
    return TimeSeries(ts.time, values[:, order], tuple(definition.coordinates), units, name=path.name)


def compare_with_reference(solution, reference: TimeSeries, rotational, half_cycle: bool) -> dict:
    """Pearson r and RMSE (deg) per rotational coordinate, both normalized to the (half) cycle.

    The reference is resampled to the prediction's nodes over its own duration (0-100 % of its
    span); the forward translation is left out (it grows with time). For a full cycle also
    ``aligned``: the joints' mean r and RMSE at the circular shift of the prediction that fits best.
    """
    from ..validation.metrics import pearson_r, rmse

    s = np.linspace(0.0, 1.0, solution.q.shape[0])
    tr = (reference.time - reference.time[0]) / (reference.time[-1] - reference.time[0])
    out = {}
    for k, c in enumerate(solution.coordinates):
        if not rotational[k]:
            continue
        ref = np.interp(s, tr, reference.values[:, k])
        out[c] = {"r": float(pearson_r(solution.q[:, k], ref)), "rmse_deg": float(np.degrees(rmse(solution.q[:, k], ref)))}
    joints = [c for c in out if not c.startswith("pelvis")]
    result = {"per_coordinate": out, "mean_r": float(np.mean([out[c]["r"] for c in joints])),
              "mean_rmse_deg": float(np.mean([out[c]["rmse_deg"] for c in joints])),
              "half_cycle": bool(half_cycle)}
    if not half_cycle:
        # a full periodic cycle has no anchored start: also the circular shift (whole nodes, the
        # duplicate last node dropped) that maximizes the joints' mean r, and the figures there
        idx = [k for k, c in enumerate(solution.coordinates) if c in joints]
        q = solution.q[:-1]
        refs = np.column_stack([np.interp(s, tr, reference.values[:, k]) for k in idx])[:-1]
        best = max(range(q.shape[0]), key=lambda sh: np.mean([pearson_r(np.roll(q[:, k], -sh), refs[:, j])
                                                              for j, k in enumerate(idx)]))
        shifted = np.roll(q, -best, axis=0)
        result["aligned"] = {"shift_fraction": float(best / q.shape[0]),
                             "mean_r": float(np.mean([pearson_r(shifted[:, k], refs[:, j]) for j, k in enumerate(idx)])),
                             "mean_rmse_deg": float(np.mean([np.degrees(rmse(shifted[:, k], refs[:, j]))
                                                             for j, k in enumerate(idx)]))}
    return result


def run_predict_gait(*, out, model=None, speed: float = 1.2, n_intervals: int = 50, guess=None, reference=None,
                     half_cycle: bool | None = None, duration_bounds=None, bounds: Mapping | None = None,
                     max_iterations: int = 1000, overwrite: bool = False, progress: bool | None = None,
                     options: Mapping[str, Any] | None = None) -> PredictRun:
    """Predict one gait cycle of ``model`` at ``speed`` (module docstring) and write the results.

    Parameters
    ----------
    out : output folder (claimed; ``overwrite`` replaces an earlier run's files)
    model : .osim path, optional (default: the built-in sagittal model)
    speed : m/s
    n_intervals : mesh intervals
    guess : .sto/.mot of coordinates (one cycle or half cycle), optional for the built-in model
    reference : .sto/.mot of the experimental gait to compare with (default: the guess)
    half_cycle : bool, optional
        Default: True when the model has left and right legs.
    duration_bounds : (s, s), optional
        Default: the guess's duration +- 25 %.
    bounds : coordinate -> (low, high) rad or m, optional
        Default: :func:`guess_bounds` (the guess's range widened by 15 deg, 0.1 m).
    options : further PredictionOptions fields

    Returns
    -------
    PredictRun
    """
    import sys

    from ..backends import call_with_casadi
    from ..model.geometry_fit import fit_polynomial_geometry
    from ..model.multibody import contact_spheres, coordinate_actuators, multibody_definition
    from ..model.muscle_parameters import read_muscle_parameters
    from ..model.osim import load_model
    from ..optimal_control.gait_nlp import MusculoskeletalModel, ground_coordinates, mirror_indices
    from ..optimal_control.gait_prediction import PredictionOptions, solve_gait_prediction
    from ..optimal_control.muscle_dynamics import muscle_set
    from .folders import claim_folder

    if not speed > 0:
        raise ValueError(f"--speed must be > 0 m/s, got {speed}")
    t0 = _time.perf_counter()
    timing = {}
    builtin = model is None
    if builtin:
        from ..examples import example_model_path

        model = example_model_path()
    model_path = Path(model)
    claim = claim_folder(out, "predict-gait", overwrite=overwrite)
    out = claim.folder
    try:
        osim = load_model(model_path)
        defn = multibody_definition(osim)
        spheres = contact_spheres(osim)
        if not spheres:
            feet = [b.name for b in defn.bodies if b.name in ("calcn_r", "foot_r")]
            if not feet:
                raise ModelError(f"{model_path}: no contact spheres and no calcn_r/foot_r body to put them on")
            spheres = foot_spheres(defn, feet[0])
        two_legs = any(c.endswith("_l") for c in defn.coordinates)
        half = two_legs if half_cycle is None else bool(half_cycle)
        if guess is None:
            if not builtin:
                raise InputFileError(model_path, "predict-gait needs --guess (coordinates of a gait cycle) for "
                                                 "a model other than the built-in one")
            from ..examples import example_trial

            _, kin = example_trial()
            g = kin.coordinates.select(list(defn.coordinates))
        else:
            g = _read_coordinates(guess, defn)
        ref = g if reference is None else _read_coordinates(reference, defn)
        motion = g
        if half:
            perm = mirror_indices(list(defn.coordinates))
            motion = TimeSeries(np.arange(2 * g.n_frames) * 0.01, np.vstack([g.values, g.values[:, perm]]), g.labels,
                                g.units)
        t1 = _time.perf_counter()
        geometry = fit_polynomial_geometry(osim, motion, margin=np.deg2rad(10))
        timing["geometry_fit"] = _time.perf_counter() - t1
        mm = MusculoskeletalModel(defn, geometry, muscle_set(read_muscle_parameters(osim)),
                                  coordinate_actuators(osim), tuple(spheres))
        duration = float(g.time[-1] - g.time[0])
        if bounds is None:
            bounds = guess_bounds(defn, g)
        opts = PredictionOptions(speed=float(speed), n_intervals=int(n_intervals), half_cycle=half,
                                 base_forces=not two_legs,
                                 duration_bounds=tuple(duration_bounds) if duration_bounds else
                                 (0.75 * duration, 1.25 * duration),
                                 bounds=dict(bounds or {}), max_iterations=int(max_iterations),
                                 progress=sys.stderr.isatty() if progress is None else bool(progress))
        if options:
            opts = replace(opts, **dict(options))
        t1 = _time.perf_counter()
        sol = call_with_casadi(solve_gait_prediction, mm, {"time": g.time, "q": g.values}, opts)
        timing["optimal_control"] = _time.perf_counter() - t1
        comparison = compare_with_reference(sol, ref, defn.rotational, half)
        files = _write(out, sol, defn, mm, opts, comparison, timing, str(model_path),
                       [defn.coordinates[k] for k in ground_coordinates(defn)])
        timing["total"] = _time.perf_counter() - t0
        claim.commit(model=str(model_path), success=bool(sol.success))
        return PredictRun(out, str(model_path), sol, comparison, files, timing)
    except BaseException:
        claim.abandon()
        raise


def _write(out: Path, sol, defn, mm, opts, comparison, timing, model, base) -> dict[str, Path]:
    from dataclasses import asdict

    from ..io.sto import write_sto
    from .outputs import write_json

    files = {}
    t = sol.time
    coords = list(sol.coordinates)
    units = ["rad" if r else "m" for r in defn.rotational]

    def sto(name, values, labels, u, title, **kw):
        write_sto(out / name, TimeSeries(t, np.asarray(values, dtype=float), tuple(labels), tuple(u), name=title), **kw)
        files[name] = out / name

    sto("kinematics.sto", sol.q, coords, units, "Coordinates (predicted)", in_degrees=True)
    sto("speeds.sto", sol.qd, coords, [u + "/s" for u in units], "Speeds (predicted)", in_degrees=True)
    mus = list(sol.muscles)
    if mus:
        sto("excitations.sto", sol.excitations, mus, ["1"] * len(mus), "Excitations")
        sto("activations.sto", sol.activations, mus, ["1"] * len(mus), "Activations")
        sto("forces.sto", sol.forces, mus, ["N"] * len(mus), "Musculotendon forces")
    if sol.controls.shape[1]:
        names = [a.name for a in mm.actuators]
        sto("controls.sto", sol.controls, names, ["1"] * len(names), "Coordinate actuator controls")
    if sol.pelvis_forces is not None:
        sto("pelvis_forces.sto", sol.pelvis_forces, [f"{c}_pelvis_force" for c in base],
            ["N*m" if defn.rotational[defn.coordinate_index(c)] else "N" for c in base], "Pelvis generalized forces")
    grf = sol.grf.reshape(sol.grf.shape[0], -1)
    labels = [f"{f}_force_v{a}" for f in sol.feet for a in "xyz"]
    sto("grf.sto", grf, labels, ["N"] * len(labels), "Foot-ground contact forces (smooth spheres)")
    summary = {"model": model, "success": sol.success, "status": sol.status, "iterations": sol.iterations,
               "solve_time_s": sol.solve_time, "build_time_s": sol.build_time, "duration_s": sol.duration,
               "speed_m_per_s": sol.speed, "objective_terms": dict(sol.objective_terms),
               "max_violations": {k: float(np.max(v)) for k, v in sol.violations.items()},
               "comparison_with_reference": comparison, "options": asdict(opts), "timing_s": dict(timing)}
    files["prediction.json"] = write_json(out / "prediction.json", summary)
    return files
