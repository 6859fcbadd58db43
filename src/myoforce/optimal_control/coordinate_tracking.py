"""Muscle-driven tracking of coordinates and ground reactions with smooth foot contact (Moco's MocoTrack
2-D walking problem, on our transcription).

The problem (:class:`~myoforce.optimal_control.gait_nlp.GaitTranscription` with the model's
contact spheres, no pelvis forces): states ``q, qd``, activations; controls ``qdd``, excitations and
the model's coordinate actuators; trapezoidal collocation on the reference's time span; the
ground reaction is the sum of the smooth sphere contacts of each foot; cost (trapezoidal mean over
the cycle):

* ``coordinate_weight * sum (q - q_ref)^2 + speed_weight * sum (qd - qd_ref)^2`` (rad, m);
* ``grf_weight * sum |F_foot - F_ref|^2`` over the feet (x, y; N);
* ``effort_weight * (sum e^2 + sum u^2)`` (excitations and actuator controls, as MocoTrack's
  control effort goal);
* a small ``acceleration_weight * sum qdd^2``;

and, for a half gait cycle, symmetry: the last node is the left/right mirror of the first
(everything but the forward translation), as the Moco example's ``MocoPeriodicityGoal``.

References
----------
Dembia CL, Bianco NA, Falisse A, Hicks JL, Delp SL. OpenSim Moco: Musculoskeletal optimal control.
PLoS Comput Biol 16:e1008493, 2020 (example2DWalking).
Falisse A, Serrancolí G, Dembia CL, Gillis J, De Groote F. Algorithmic differentiation improves the
computational efficiency of OpenSim-based trajectory optimization of human movement. PLoS ONE
14:e0217730, 2019.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from ..backends import import_casadi
from .gait_nlp import GaitTranscription, MusculoskeletalModel

__all__ = ["CoordinateTrackingData", "CoordinateTrackingOptions", "CoordinateTrackingSolution",
           "solve_coordinate_tracking", "foot_forces"]


@dataclass(frozen=True)
class CoordinateTrackingData:
    """The reference of a coordinate-tracking problem at the mesh nodes.

    time : (n_nodes,) s; coordinates : the model's; q, qd : (n_nodes, n_coordinates) rad, m and
    their rates; grf_bodies : the feet (bodies carrying contact spheres) in the order of ``grf``;
    grf : (n_nodes, n_feet, 3) N, in ground.
    """

    time: np.ndarray
    coordinates: tuple[str, ...]
    q: np.ndarray
    qd: np.ndarray
    grf_bodies: tuple[str, ...]
    grf: np.ndarray

    @property
    def n_nodes(self) -> int:
        return int(self.time.size)


@dataclass(frozen=True)
class CoordinateTrackingOptions:
    """Options of :func:`solve_coordinate_tracking` (weights per unit squared, means over the cycle).

    coordinate_weight, speed_weight : per rad^2 (m^2) and (rad/s)^2: 10 (MocoTrack's states global
    weight in the Moco example); grf_weight : per N^2; effort_weight : 10 (the example's control
    effort); half_cycle : symmetry of the last node with the first (mirrored); bounds : coordinate
    name -> (low, high) (rad, m), as the example's state bounds.
    """

    coordinate_weight: float = 10.0
    speed_weight: float = 10.0
    grf_weight: float = 1e-4
    effort_weight: float = 10.0
    acceleration_weight: float = 1e-6
    half_cycle: bool = True
    bounds: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    tendon: str = "rigid"
    tolerance: float = 1e-4
    constraint_tolerance: float = 1e-4
    max_iterations: int = 1000
    print_level: int = 0
    progress: bool = False


@dataclass(frozen=True)
class CoordinateTrackingSolution:
    """Result on the reference's nodes: q, qd, qdd (n_nodes, n); excitations, activations, forces
    (n_nodes, n_muscles); controls (n_nodes, n_actuators); grf (n_nodes, n_feet, 3) N; success
    only for "Solve_Succeeded"; violations by constraint group and node."""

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
    grf: np.ndarray
    success: bool
    status: str
    iterations: int
    solve_time: float
    build_time: float
    objective_terms: Mapping[str, float]
    violations: Mapping[str, np.ndarray]


def foot_forces(model: MusculoskeletalModel, forces, bodies) -> list:
    """Per foot body, the sum over its spheres of the contact forces (CasADi (3, n_nodes)).

    ``forces``: (3, n_spheres * n_nodes) node-major, from :meth:`GaitTranscription.smooth_contact`.
    """
    ca = import_casadi()
    k = len(model.contact_spheres)
    names = [model.definition.bodies[s.body].name for s in model.contact_spheres]
    out = []
    for b in bodies:
        idx = [i for i, nm in enumerate(names) if nm == b]
        total = 0
        for i in idx:
            total = total + forces[:, i::k]
        out.append(total if idx else ca.MX.zeros(3, forces.shape[1] // max(k, 1)))
    return out


def solve_coordinate_tracking(model: MusculoskeletalModel, data: CoordinateTrackingData,
                              options: CoordinateTrackingOptions = CoordinateTrackingOptions(),
                              guess: Mapping[str, np.ndarray] | None = None) -> CoordinateTrackingSolution:
    """Solve the coordinate-tracking problem (module docstring) with IPOPT.

    ``guess``: optional ``{"q", "qd", "qdd", "activations"}`` arrays (n_nodes, ...); default: the
    reference kinematics, activations 0.1.
    """
    ca = import_casadi()
    defn = model.definition
    if tuple(data.coordinates) != tuple(defn.coordinates):
        raise ValueError(f"data coordinates {data.coordinates} differ from the model's {defn.coordinates}")
    bounds = None
    if options.bounds:
        b = np.column_stack([defn.ranges[:, 0] - np.where(defn.rotational, np.deg2rad(10), 0.5),
                             defn.ranges[:, 1] + np.where(defn.rotational, np.deg2rad(10), 0.5)])
        for name, (lo, hi) in options.bounds.items():
            b[defn.coordinate_index(name)] = (lo, hi)
        bounds = b
    tr = GaitTranscription(model, data.n_nodes, time=data.time, tendon=options.tendon, base_forces=False,
                           coordinate_bounds=bounds)
    n, nn, m = tr.n, tr.nn, tr.m
    forces, _ = tr.smooth_contact()
    dyn = tr.dynamics()
    tr.periodicity(mirror=options.half_cycle)
    feet = foot_forces(model, forces, data.grf_bodies)
    terms = {
        "coordinates": options.coordinate_weight * tr.mean((tr.Q - ca.DM(data.q.T)) ** 2),
        "speeds": options.speed_weight * tr.mean((tr.QD - ca.DM(data.qd.T)) ** 2),
        "grf": options.grf_weight * sum(tr.mean((f[:2, :] - ca.DM(data.grf[:, i, :2].T)) ** 2)
                                         for i, f in enumerate(feet)),
        "accelerations": options.acceleration_weight * tr.mean(tr.QDD ** 2),
    }
    effort = tr.mean(tr.E ** 2) if m else 0
    if tr.U is not None:
        effort = effort + tr.mean(tr.U ** 2)
    terms["effort"] = options.effort_weight * effort
    g = dict(guess or {})
    initial = {tr.Q: g.get("q", data.q).T, tr.QD: g.get("qd", data.qd).T}
    if "qdd" in g:
        initial[tr.QDD] = g["qdd"].T
    if m:
        a0 = g.get("activations", np.full((nn, m), 0.1))
        initial[tr.A] = a0.T
        initial[tr.E] = g.get("excitations", a0).T
    res = tr.solve(sum(terms.values()), initial, tolerance=options.tolerance,
                   constraint_tolerance=options.constraint_tolerance, max_iterations=options.max_iterations,
                   print_level=options.print_level, progress=options.progress)
    val = res.value
    grf = np.stack([tr.values(val, f, 3) for f in feet], axis=1)
    n_act = len(model.actuators)
    return CoordinateTrackingSolution(
        data.time, data.coordinates, tuple(model.muscles.names) if m else (), tr.values(val, tr.Q, n),
        tr.values(val, tr.QD, n), tr.values(val, tr.QDD, n), tr.values(val, tr.E, m) if m else np.zeros((nn, 0)),
        tr.values(val, tr.A, m) if m else np.zeros((nn, 0)),
        tr.values(val, dyn["F_mt"], m) if m else np.zeros((nn, 0)),
        tr.values(val, tr.U, n_act) if n_act else np.zeros((nn, 0)), grf, res.success, res.status, res.iterations,
        res.solve_time, res.build_time, {k: float(val(v)) for k, v in terms.items()}, tr.violations(val))
