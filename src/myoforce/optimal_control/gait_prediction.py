"""Predictive gait: a periodic walking cycle at a prescribed speed that minimizes effort (no kinematics tracked).

The problem (:class:`~myoforce.optimal_control.gait_nlp.GaitTranscription` with a free duration and
the model's smooth foot-ground contact):

* states ``q, qd``, activations; controls ``qdd``, excitations, the model's coordinate actuators
  and, for a partial-body model, the pelvis generalized forces (standing in for the missing leg and
  trunk, as in the tracking problem);
* periodicity: a full cycle returns to its first node; a half cycle of a two-legged model ends in
  the left/right mirror of its first node (every coordinate but the forward translation,
  activations, actuator controls, velocities);
* average speed ``(x_N - x_0) / T = v`` (an endpoint constraint, as Moco's MocoAverageSpeedGoal);
* cost, per distance walked (Moco's example2DWalking predictive problem: effort cubed, divided by
  the displacement; Falisse et al. 2019): ``effort_weight * (sum |e|^3 + sum |u|^3)`` over the cycle
  divided by the distance, plus ``residual_weight`` on the pelvis forces (N, N*m) squared and a
  small ``acceleration_weight`` on ``qdd^2`` (smoothness).

The calibration paper's prediction problem is stated only as "effort" in the text we have; this is
the effort criterion chosen here (docs/optimal_control.md).

References
----------
Falisse A, Serrancolí G, Dembia CL, Gillis J, Jonkers I, De Groote F. Rapid predictive simulations
with complex musculoskeletal models suggest that diverse healthy and pathological human gaits can
emerge from similar control strategies. J R Soc Interface 16:20190402, 2019.
Dembia CL, Bianco NA, Falisse A, Hicks JL, Delp SL. OpenSim Moco: Musculoskeletal optimal control.
PLoS Comput Biol 16:e1008493, 2020.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from ..backends import import_casadi
from .coordinate_tracking import foot_forces
from .gait_nlp import GaitTranscription, MusculoskeletalModel

__all__ = ["PredictionOptions", "PredictionSolution", "solve_gait_prediction"]


@dataclass(frozen=True)
class PredictionOptions:
    """Options of :func:`solve_gait_prediction`.

    speed : m/s; n_intervals : mesh intervals; duration_bounds : (s, s) of the (half) cycle;
    half_cycle : mirror periodicity (two legs) instead of a full cycle; effort_weight : on the
    cubed excitations and actuator controls per metre; residual_weight : per N^2 (N*m^2) on the
    pelvis forces of a partial-body model (``base_forces``); bounds : coordinate -> (low, high).
    """

    speed: float = 1.2
    n_intervals: int = 50
    duration_bounds: tuple[float, float] = (0.4, 0.6)
    half_cycle: bool = True
    base_forces: bool = False
    effort_weight: float = 10.0
    residual_weight: float = 1e-4
    acceleration_weight: float = 1e-6
    bounds: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    feet: tuple[str, ...] = ()
    tendon: str = "rigid"
    tolerance: float = 1e-4
    constraint_tolerance: float = 1e-4
    max_iterations: int = 1000
    print_level: int = 0
    progress: bool = False


@dataclass(frozen=True)
class PredictionSolution:
    """Result: time (n_nodes,) s from 0; q, qd, qdd (n_nodes, n); excitations, activations, forces
    (n_nodes, n_muscles); controls (n_nodes, n_actuators); pelvis_forces (n_nodes, n_base) or
    None; grf (n_nodes, n_feet, 3) N; duration s; speed m/s; success only for "Solve_Succeeded"."""

    time: np.ndarray
    coordinates: tuple[str, ...]
    muscles: tuple[str, ...]
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    excitations: np.ndarray
    activations: np.ndarray
    forces: np.ndarray
    controls: np.ndarray
    pelvis_forces: np.ndarray | None
    grf: np.ndarray
    feet: tuple[str, ...]
    duration: float
    speed: float
    success: bool
    status: str
    iterations: int
    solve_time: float
    build_time: float
    objective_terms: Mapping[str, float]
    violations: Mapping[str, np.ndarray]


def _smooth_abs_cubed(ca, x):
    return (x * x + 1e-6) ** 1.5


def solve_gait_prediction(model: MusculoskeletalModel, guess: Mapping[str, np.ndarray],
                          options: PredictionOptions = PredictionOptions()) -> PredictionSolution:
    """Solve the predictive problem (module docstring) from ``guess``.

    Parameters
    ----------
    guess : mapping
        ``"time"`` (n,) s of a (half) cycle and ``"q"`` (n, n_coordinates), optionally ``"qd"``,
        ``"activations"`` (n, n_muscles) and ``"controls"``; resampled to the mesh (its duration
        is the guess of the duration).
    """
    ca = import_casadi()
    defn = model.definition
    if not model.contact_spheres:
        raise ValueError(f"model {defn.name!r} has no contact spheres: predictive gait needs foot contact")
    if not options.speed > 0:
        raise ValueError(f"speed must be > 0 m/s, got {options.speed}")
    nn = int(options.n_intervals) + 1
    bounds = None
    if options.bounds:
        b = np.column_stack([defn.ranges[:, 0] - np.where(defn.rotational, np.deg2rad(10), 0.5),
                             defn.ranges[:, 1] + np.where(defn.rotational, np.deg2rad(10), 0.5)])
        for name, (lo, hi) in options.bounds.items():
            b[defn.coordinate_index(name)] = (lo, hi)
        bounds = b
    tr = GaitTranscription(model, nn, duration_bounds=options.duration_bounds, tendon=options.tendon,
                           base_forces=options.base_forces, coordinate_bounds=bounds)
    n, m = tr.n, tr.m
    if tr.forward is None:
        raise ValueError(f"model {defn.name!r}: no forward (ground x) translation for the speed constraint")
    forces, _ = tr.smooth_contact()
    dyn = tr.dynamics()
    tr.periodicity(mirror=options.half_cycle)
    distance = tr.Q[tr.forward, -1] - tr.Q[tr.forward, 0]
    tr.opti.subject_to(distance - options.speed * tr.T == 0)
    effort = tr.mean(_smooth_abs_cubed(ca, tr.E)) if m else 0
    if tr.U is not None:
        effort = effort + tr.mean(_smooth_abs_cubed(ca, tr.U))
    # the integral over the cycle divided by the distance walked: mean * T / (v T)
    terms = {"effort": options.effort_weight * effort / options.speed,
             "accelerations": options.acceleration_weight * tr.mean(tr.QDD ** 2)}
    if tr.TB is not None:
        terms["pelvis"] = options.residual_weight * tr.mean(tr.TB ** 2)
    # the guess, resampled to the mesh
    t_g = np.asarray(guess["time"], dtype=float)
    t_g = t_g - t_g[0]
    duration = float(np.clip(t_g[-1], *options.duration_bounds))
    nodes = np.linspace(0.0, t_g[-1], nn)
    interp = lambda a: np.column_stack([np.interp(nodes, t_g, np.asarray(a)[:, j]) for j in range(np.asarray(a).shape[1])])
    q0 = interp(guess["q"])
    qd0 = interp(guess["qd"]) if "qd" in guess else np.gradient(q0, nodes, axis=0)
    initial = {tr.Q: q0.T, tr.QD: qd0.T, tr.QDD: np.gradient(qd0, nodes, axis=0).T, tr.T: duration}
    if m:
        a0 = interp(guess["activations"]) if "activations" in guess else np.full((nn, m), 0.1)
        initial[tr.A] = np.clip(a0, 0.01, 1).T
        initial[tr.E] = np.clip(a0, 0.01, 1).T
    if tr.U is not None and "controls" in guess:
        initial[tr.U] = interp(guess["controls"]).T
    res = tr.solve(sum(terms.values()), initial, tolerance=options.tolerance,
                   constraint_tolerance=options.constraint_tolerance, max_iterations=options.max_iterations,
                   print_level=options.print_level, progress=options.progress)
    val = res.value
    feet = options.feet or tuple(dict.fromkeys(defn.bodies[s.body].name for s in model.contact_spheres))
    grf = np.stack([tr.values(val, f, 3) for f in foot_forces(model, forces, feet)], axis=1)
    T = float(val(tr.T))
    q = tr.values(val, tr.Q, n)
    n_act = len(model.actuators)
    return PredictionSolution(
        np.linspace(0.0, T, nn), defn.coordinates, tuple(model.muscles.names) if m else (), q,
        tr.values(val, tr.QD, n), tr.values(val, tr.QDD, n), tr.values(val, tr.E, m) if m else np.zeros((nn, 0)),
        tr.values(val, tr.A, m) if m else np.zeros((nn, 0)), tr.values(val, dyn["F_mt"], m) if m else np.zeros((nn, 0)),
        tr.values(val, tr.U, n_act) if n_act else np.zeros((nn, 0)),
        tr.values(val, tr.TB, len(tr.base)) if tr.TB is not None else None, grf, feet, T,
        float((q[-1, tr.forward] - q[0, tr.forward]) / T), res.success, res.status, res.iterations, res.solve_time,
        res.build_time, {k: float(val(v)) for k, v in terms.items()}, tr.violations(val))
