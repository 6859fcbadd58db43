"""Muscle-driven tracking of markers, EMG and ground reactions over one gait cycle (Moissenet et al. 2019).

The problem, transcribed by trapezoidal collocation on the node grid of a
:class:`~myoforce.optimal_control.tracking.TrackingData`:

* states at the nodes: ``q, qd`` and the muscle activations ``a`` (and, with an elastic tendon,
  the normalized tendon forces ``f̃_T``); controls: the accelerations ``qdd`` (implicit skeletal
  dynamics), the excitations ``e`` (and ``df̃_T/dt``), the pelvis generalized forces (standing in
  for the missing leg and trunk), optional joint reserves, and the sagittal ground reaction in the
  measured stance; parameters: one strength (maximum isometric force) scale per muscle, and in the
  contact mode the contact point in the foot and on the ground;
* dynamics at every node: ``ID(q, qd, qdd) - R(q)^T F_mt - tau_pelvis - tau_reserve - J^T F = 0``
  (:mod:`.skeletal`, geometry from :mod:`.muscle_geometry`, forces from :mod:`.muscle_dynamics`),
  activation dynamics (De Groote 2016) by collocation, and the tendon equilibrium when elastic;
* phases: stance (the measured contact) and swing; in the contact mode one foot point stays on
  the ground over the stance, and the cycle ends with the impact of the next foot strike, whose
  velocity jump maps the last node to the first (``M(q) (qd_0 - qd_N) = J_c^T Λ``, an impulse
  ``Λ`` at the contact point); periodicity: ``q`` (except the forward pelvis translation),
  activations, tendon forces and (through the impact, or directly) the velocities;
* cost (trapezoidal mean over the cycle): sagittal marker errors, excitation vs EMG of the EMG
  muscles, excitations of the other muscles (least squares), GRF errors, small regularization
  of the pelvis forces, reserves and accelerations, and the strengths' distance from 1.

Weights and units are stated in :class:`MuscleTrackingOptions` and docs/optimal_control.md.

:func:`solve_muscle_tracking` runs where CasADi can be loaded (call it through
:func:`myoforce.backends.call_with_casadi`). Its initial guess is the torque-driven solution of
:func:`~myoforce.optimal_control.tracking.solve_tracking` (kinematics, GRF, contact point) and a
static optimization of the same muscle model on it (:func:`static_optimization_guess`).

References
----------
Moissenet F, Bélaise C, Piche E, Michaud B, Begon M. An optimization method tracking EMG, ground
reactions forces, and marker trajectories for musculo-tendon forces estimation in equinus gait.
Front Neurorobot 13:48, 2019.
De Groote F, Kinney AL, Rao AV, Fregly BJ (2016). Evaluation of direct collocation optimal control
problem formulations for solving the muscle redundancy problem. Ann Biomed Eng 44:2922-2936.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from ..backends import import_casadi
from ..errors import ModelError
from .gait_nlp import SCALE, GaitTranscription, MusculoskeletalModel, muscle_node_function
from .muscle_dynamics import TENDONS, MuscleSet

__all__ = ["MuscleTrackingOptions", "MuscleTrackingSolution", "solve_muscle_tracking", "TrackedCycle", "track_cycle",
           "static_optimization_guess", "EMG_WEIGHT", "ACTIVATION_WEIGHT"]

#: EMG tracking weight per %^2 (Moissenet et al. 2019 give w_e = 1 without units; 30 per %^2 here, chosen
#: on the calibration trial normal01, docs/optimal_control.md).
EMG_WEIGHT = 30.0
#: Least-squares weight on the excitations of muscles without EMG (w_L = 1; in % here).
ACTIVATION_WEIGHT = 1.0

@dataclass(frozen=True)
class MuscleTrackingOptions:
    """Options of :func:`solve_muscle_tracking` (cost units: markers mm, excitations %, forces N).

    mode : {"contact", "measured_grf"}
        ``"contact"`` (the paper's): one foot point (location in the foot and on the ground
        identified) stays on the ground over the contact nodes, position and velocity
        constrained; the GRF controls act there. ``"measured_grf"``: at the measured centre of
        pressure with the measured free moment.
    tendon : {"rigid", "elastic"}
        ``"rigid"`` (default): the paper's model has no tendon compliance; with a rigid tendon the
        problem has no tendon states and converges in fewer iterations. ``"elastic"``: De Groote
        2016's normalized tendon force states.
    track_emg : bool
        False: every muscle gets the least-squares excitation term (the paper's comparison).
    (the marker weights, 1/mm^2, are the data's: 30, foot markers 50, Moissenet et al. 2019)
    emg_weight : float, 1/%^2
        30 (the paper's w_e = 1 in unstated units; chosen on the calibration trial normal01).
    activation_weight : float, 1/%^2
        1 (w_L), on the excitations of the muscles without EMG.
    grf_weight : float, 1/N^2
        20 (the paper's w_R = 0.05 in unstated units; chosen on normal01).
    residual_weight : float, 1/N^2
        On the pelvis generalized forces (N, N*m).
    reserve_force : float, N*m
        0: no joint reserves (the paper). Otherwise a reserve torque on every joint coordinate,
        ``reserve_weight`` per (N*m)^2.
    reserve_weight : float
    acceleration_weight : float, 1/(rad/s^2)^2
    jerk_weight : float, 1/(rad/s^3)^2
    excitation_rate_weight : float, 1/(%/s)^2
        On the node-to-node rates of the accelerations and excitations, which trapezoidal
        collocation leaves free to oscillate.
    strength_bounds : (float, float)
        Bounds of the strength (maximum isometric force) scale factors: (0.2, 5), chosen on normal01
        (with (0.5, 2) the EMG of the triceps surae and the vasti cannot be followed: CC 76 % vs 80 %).
    strength_weight : float
        On ``sum (s - 1)^2`` (not divided by the duration).
    periodic : bool
        Periodicity of q (except the forward pelvis translation), activations, tendon forces and
        velocities (through the impact map in the contact mode).
    impact : bool
        Contact mode with the contact at the first node: the last node's velocities map to the
        first through a contact impulse (otherwise they are equal).
    contact_margins, still_speed
        As :class:`~myoforce.optimal_control.tracking.TrackingOptions`.
    tolerance, constraint_tolerance : float
        IPOPT ``tol`` and ``constr_viol_tol``.
    max_iterations, print_level : int
    progress : bool
        A progress bar of IPOPT's iterations on stderr.
    """

    mode: str = "contact"
    tendon: str = "rigid"
    marker_unit: float = 1e3
    excitation_unit: float = 100.0
    track_emg: bool = True
    emg_weight: float = EMG_WEIGHT
    activation_weight: float = ACTIVATION_WEIGHT
    grf_weight: float = 20.0
    residual_weight: float = 0.01
    reserve_force: float = 0.0
    reserve_weight: float = 1.0
    acceleration_weight: float = 1e-5
    jerk_weight: float = 1e-6
    excitation_rate_weight: float = 1e-6
    strength_bounds: tuple[float, float] = (0.2, 5.0)
    strength_weight: float = 10.0
    periodic: bool = True
    impact: bool = True
    contact_margins: tuple[float, float] | str = "still"
    still_speed: float = 0.1
    tolerance: float = 1e-6
    constraint_tolerance: float = 1e-6
    max_iterations: int = 1000
    print_level: int = 0
    progress: bool = False
    cost_scale: float = 1e-3


@dataclass(frozen=True)
class MuscleTrackingSolution:
    """Result of :func:`solve_muscle_tracking`, on the data's node grid.

    q, qd, qdd : (n_nodes, n_coordinates); excitations, activations, forces : (n_nodes, n_muscles)
    (1, 1, N along the tendon); tendon_forces : normalized (elastic) or None; pelvis_forces :
    (n_nodes, n_base) N, N*m; reserves : (n_nodes, n_joint) N*m or None; grf_force, grf_point,
    grf_torque : (n_nodes, 3); markers : (n_nodes, n_markers, 3) m; strengths : (n_muscles,)
    scale factors; contact_nodes : the nodes where the contact point is held (contact mode);
    success only for IPOPT's "Solve_Succeeded"; violations : per constraint
    group, (n_nodes or n_intervals,) max |violation| in the group's unit, with ``phase`` saying
    which nodes are stance.
    """

    time: np.ndarray
    coordinates: tuple[str, ...]
    muscles: tuple[str, ...]
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    excitations: np.ndarray
    activations: np.ndarray
    forces: np.ndarray
    tendon_forces: np.ndarray | None
    pelvis_forces: np.ndarray
    base_coordinates: tuple[str, ...]
    reserves: np.ndarray | None
    grf_force: np.ndarray
    grf_point: np.ndarray
    grf_torque: np.ndarray
    markers: np.ndarray
    strengths: np.ndarray
    success: bool
    status: str
    iterations: int
    solve_time: float
    build_time: float
    objective: float
    objective_terms: Mapping[str, float]
    violations: Mapping[str, np.ndarray]
    stance: np.ndarray
    options: MuscleTrackingOptions = field(default_factory=MuscleTrackingOptions)
    contact_location: np.ndarray | None = None
    contact_ground: np.ndarray | None = None
    impulse: np.ndarray | None = None
    emg_muscles: tuple[str, ...] = ()
    contact_nodes: np.ndarray | None = None

    def violation_report(self, limit: float = 1e-4, worst: int = 5) -> str:
        """The largest constraint violations by group, phase and node (one line each)."""
        lines = []
        for group, v in self.violations.items():
            v = np.asarray(v, dtype=float)
            bad = np.flatnonzero(v > limit)
            if not bad.size:
                continue
            order = bad[np.argsort(-v[bad])][:worst]
            where = ", ".join(f"node {k} ({'stance' if k < self.stance.size and self.stance[k] else 'swing'}, "
                              f"t={self.time[min(k, self.time.size - 1)]:.3f} s) {v[k]:.2g}" for k in order)
            lines.append(f"{group}: {bad.size} above {limit:g}; worst {where}")
        return "\n".join(lines)


def _emg_pairs(data, muscles: MuscleSet) -> list[tuple[int, int]]:
    """(emg column, muscle index) of every EMG-tracked muscle."""
    pairs = []
    if data.emg is None:
        return pairs
    for c, channel in enumerate(data.emg_labels):
        for name in data.emg_mapping.get(channel, ()):
            if name in muscles.names:
                pairs.append((c, muscles.index(name)))
    return pairs


def static_optimization_guess(model: MusculoskeletalModel, time, q, qd, tau, *, reserve_weight: float = 1e3):
    """Activations (n_nodes, n_muscles) minimizing ``sum a^2`` with ``R^T F(a) = tau`` at every node.

    The same muscle model as the tracking problem (rigid tendon, De Groote curves, polynomial
    geometry), with a reserve per coordinate penalized by ``reserve_weight`` per (N*m)^2 so that
    every node is feasible. Used as the initial guess of the activations and excitations.

    Parameters
    ----------
    q, qd : ndarray of shape (n_nodes, n_coordinates)
    tau : ndarray of shape (n_nodes, n_coordinates)
        Joint generalized forces to produce (entries of coordinates no muscle spans are ignored).

    Returns
    -------
    activations : ndarray of shape (n_nodes, n_muscles)
    reserves : ndarray of shape (n_nodes, n_coordinates), N*m
    """
    ca = import_casadi()
    ms = model.muscles
    q, qd, tau = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, qd, tau))
    nn, m = q.shape[0], ms.n_muscles
    spanned = sorted({k for mp in model.geometry.muscles for k in mp.coordinates})
    fn = muscle_node_function(model, "rigid").map(nn)
    A = ca.SX.sym("a", m, nn)
    R = ca.SX.sym("r", len(spanned), nn)
    tau_m = fn(ca.DM(q.T), ca.DM(qd.T), A, ca.DM.ones(m, nn))[0]  # affine in A at the given (q, qd)
    g = (tau_m[spanned, :] + R - ca.DM(tau[:, spanned].T)) / SCALE["tau"]
    x = ca.veccat(A, R)
    obj = ca.sumsqr(A) + reserve_weight * ca.sumsqr(R) / SCALE["tau"] ** 2
    solver = ca.nlpsol("static_optimization", "ipopt", {"x": x, "f": obj, "g": ca.vec(g)},
                       {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-8}})
    lo = np.repeat(np.asarray(ms.minimum_activation, dtype=float)[:, None], nn, axis=1)
    lbx = np.concatenate([lo.ravel(order="F"), np.full(len(spanned) * nn, -np.inf)])
    ubx = np.concatenate([np.ones(m * nn), np.full(len(spanned) * nn, np.inf)])
    x0 = np.concatenate([np.full(m * nn, 0.1), np.zeros(len(spanned) * nn)])
    res = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=0, ubg=0)
    xv = np.asarray(res["x"]).ravel()
    out_a = xv[:m * nn].reshape(nn, m)
    out_r = np.zeros_like(tau)
    out_r[:, spanned] = xv[m * nn:].reshape(nn, len(spanned))
    return out_a, out_r




def _check(model: MusculoskeletalModel, data, guess, options: MuscleTrackingOptions) -> None:
    if model.muscles is None:
        raise ModelError(f"model {model.definition.name!r}: the muscle-driven problem needs muscles")
    if tuple(data.coordinates) != tuple(model.definition.coordinates):
        raise ValueError(f"data coordinates {data.coordinates} differ from the model's {model.definition.coordinates}")
    if options.mode not in ("contact", "measured_grf"):
        raise ValueError(f"MuscleTrackingOptions.mode must be 'contact' or 'measured_grf', got {options.mode!r}")
    if options.tendon not in TENDONS:
        raise ValueError(f"MuscleTrackingOptions.tendon must be one of {TENDONS}, got {options.tendon!r}")
    if guess.q.shape != data.q.shape:
        raise ValueError(f"the guess has {guess.q.shape[0]} nodes, the data {data.q.shape[0]}")


def solve_muscle_tracking(model: MusculoskeletalModel, data, guess, options: MuscleTrackingOptions = MuscleTrackingOptions(),
                          *, activations_guess=None) -> MuscleTrackingSolution:
    """Solve the muscle-driven tracking problem (module docstring) with IPOPT.

    Parameters
    ----------
    model : MusculoskeletalModel
        With muscles and their polynomial geometry.
    data : TrackingData
        With ``emg`` (n_nodes, n_channels), normalized, when EMG is tracked.
    guess : TrackingSolution
        The torque-driven solution on the same nodes (same mode).
    options : MuscleTrackingOptions
    activations_guess : ndarray of shape (n_nodes, n_muscles), optional
        Default: :func:`static_optimization_guess` on the guess's kinematics and joint torques.

    Returns
    -------
    MuscleTrackingSolution
        ``success`` only for IPOPT's "Solve_Succeeded"; otherwise the last iterate, its status and
        the violations by constraint group and node.
    """
    _check(model, data, guess, options)
    from .tracking import ground_reaction_model, marker_cost, marker_positions

    ca = import_casadi()
    ms = model.muscles
    tr = GaitTranscription(model, data.n_nodes, time=data.time, tendon=options.tendon, base_forces=True,
                           reserve_force=options.reserve_force, strengths=options.strength_bounds)
    n, nn, m = tr.n, tr.nn, tr.m
    contact = options.mode == "contact"
    start = None if guess.contact_location is None else (guess.contact_location, guess.contact_ground)
    grf = ground_reaction_model(tr, data, options.mode, options.contact_margins, options.still_speed, start)
    F, point, torque = grf["F"], grf["point"], grf["torque"]
    dyn = tr.dynamics()
    impulse = None
    if options.periodic:
        impulse = tr.periodicity(impact=contact and options.impact and bool(grf["on"][0]))

    # cost: trapezoidal means over the cycle (units in MuscleTrackingOptions)
    j_markers, markers_fn = marker_cost(tr, data, options.marker_unit)
    terms = {"markers": j_markers}
    pairs = _emg_pairs(data, ms) if options.track_emg else []
    tracked = sorted({i for _, i in pairs})
    untracked = [i for i in range(m) if i not in tracked]
    u = options.excitation_unit
    if pairs:
        emg = np.nan_to_num(np.asarray(data.emg, dtype=float))
        rows = ca.vertcat(*[tr.E[i, :] - ca.DM(emg[:, c][None, :]) for c, i in pairs])
        terms["emg"] = options.emg_weight * tr.mean((u * rows) ** 2)
    if untracked:
        terms["excitations"] = options.activation_weight * tr.mean((u * tr.E[untracked, :]) ** 2)
    terms["grf"] = options.grf_weight * tr.mean((F[:2, :] - ca.DM(data.grf_force[:, :2].T)) ** 2)
    terms["pelvis"] = options.residual_weight * tr.mean(tr.TB ** 2)
    if tr.TR is not None:
        terms["reserves"] = options.reserve_weight * tr.mean(tr.TR ** 2)
    terms["accelerations"] = options.acceleration_weight * tr.mean(tr.QDD ** 2)
    terms["smoothness"] = options.jerk_weight * tr.rate(tr.QDD) + options.excitation_rate_weight * tr.rate(u * tr.E)
    terms["strengths"] = options.strength_weight * ca.sumsqr(tr.S - 1)

    # initial guess: the torque-driven solution and a static optimization on it
    if activations_guess is None:
        activations_guess, _ = static_optimization_guess(model, data.time, guess.q, guess.qd, guess.tau)
    a0 = np.clip(np.asarray(activations_guess, dtype=float), np.asarray(ms.minimum_activation), 1.0)
    stance = np.asarray(data.stance, dtype=bool)
    initial = {tr.Q: guess.q.T, tr.QD: guess.qd.T, tr.QDD: guess.qdd.T, tr.A: a0.T, tr.E: a0.T,
               tr.S: np.ones(m), tr.TB: guess.tau[:, tr.base].T}
    if stance.any():
        initial[grf["F_var"]] = guess.grf_force[stance, :2].T
    if contact:
        initial[grf["location"]] = grf["location0"][:2]
        initial[grf["ground"]] = grf["ground0"][:2]
    if tr.FT is not None:
        initial[tr.FT] = a0.T
    res = tr.solve(sum(terms.values()), initial, tolerance=options.tolerance,
                   constraint_tolerance=options.constraint_tolerance, max_iterations=options.max_iterations,
                   print_level=options.print_level, progress=options.progress, cost_scale=options.cost_scale)
    val = res.value
    q = tr.values(val, tr.Q, n)
    markers = marker_positions(markers_fn, q, len(data.marker_names))
    extra = {}
    if contact:
        extra = {"contact_location": np.append(np.asarray(val(grf["location"])).ravel(), 0.0),
                 "contact_ground": np.asarray(val(grf["ground"])).ravel(), "contact_nodes": np.flatnonzero(grf["on"])}
        if impulse is not None:
            extra["impulse"] = np.asarray(val(impulse)).ravel()
    return MuscleTrackingSolution(
        data.time, data.coordinates, ms.names, q, tr.values(val, tr.QD, n), tr.values(val, tr.QDD, n),
        tr.values(val, tr.E, m), tr.values(val, tr.A, m), tr.values(val, dyn["F_mt"], m),
        tr.values(val, tr.FT, m) if tr.FT is not None else None, tr.values(val, tr.TB, len(tr.base)),
        tuple(model.definition.coordinates[k] for k in tr.base), tr.values(val, tr.TR, len(tr.joint)) if tr.TR is not None else None,
        tr.values(val, F, 3), tr.values(val, point, 3), np.asarray(torque).T.copy(), markers, np.asarray(val(tr.S)).ravel(),
        res.success, res.status, res.iterations, res.solve_time, res.build_time, float(val(sum(terms.values()))),
        {k: float(val(v)) for k, v in terms.items()}, tr.violations(val), stance, options,
        emg_muscles=tuple(ms.names[i] for i in tracked), **extra)


@dataclass(frozen=True)
class TrackedCycle:
    """The three solutions of :func:`track_cycle`: the torque-driven warm start, the static-optimization
    activations on it (the muscles' initial guess) and the muscle-driven result."""

    torque: object
    initial_activations: np.ndarray
    muscle: MuscleTrackingSolution


def track_cycle(model: MusculoskeletalModel, data, options: MuscleTrackingOptions = MuscleTrackingOptions(),
                torque_options=None) -> TrackedCycle:
    """Torque-driven tracking, static optimization on it, then the muscle-driven problem (one worker call).

    ``torque_options`` (TrackingOptions) default to the muscle problem's mode and contact window.
    """
    from .tracking import TrackingOptions, solve_tracking

    if torque_options is None:
        torque_options = TrackingOptions(mode=options.mode, contact_margins=options.contact_margins,
                                         still_speed=options.still_speed)
    torque = solve_tracking(model.definition, data, torque_options)
    a0, _ = static_optimization_guess(model, data.time, torque.q, torque.qd, torque.tau)
    muscle = solve_muscle_tracking(model, data, torque, options, activations_guess=a0)
    return TrackedCycle(torque, a0, muscle)
