"""The transcription of full-dynamics gait problems: variables, dynamics, contact and periodicity.

One transcription for every full-dynamics problem of this package (torque-driven tracking,
muscle-driven tracking of markers, EMG and ground reactions, tracking of coordinates with smooth
foot contact, predictive gait): :class:`GaitTranscription` builds, on a CasADi ``Opti``,

* states at the nodes: ``q``, ``qd``; with muscles, activations ``a`` (and normalized tendon
  forces ``f̃_T`` with an elastic tendon); controls: accelerations ``qdd`` (implicit dynamics),
  excitations ``e`` (and ``df̃_T/dt``), coordinate-actuator controls, pelvis (floating-base)
  generalized forces and joint reserves where asked;
* trapezoidal collocation of ``q' = qd``, ``qd' = qdd``, ``a' = f(a, e)`` (and ``f̃_T' = df̃_T/dt``)
  on a mesh with fixed node times or a free duration;
* the skeletal dynamics at every node, ``ID(q, qd, qdd) = R(q)^T F_mt + B u + tau_base +
  tau_reserve + sum of the external loads``, with the external loads added by the problem:
  ground-reaction controls at given points (:meth:`ground_reaction`), a foot point held on the
  ground (:meth:`point_contact`), smooth sphere contacts (:meth:`smooth_contact`);
* periodicity (:meth:`periodicity`): the last node equals the first, or a left/right mirror of
  it (a half gait cycle), with the velocities equal or mapped through a contact impulse (the
  impact of the next foot strike).

The problems (:mod:`.muscle_tracking`, :mod:`.tracking`, :mod:`.coordinate_tracking`,
:mod:`.gait_prediction`) add their costs with :meth:`mean` (the trapezoidal mean over the cycle)
and solve with :meth:`solve`.

References
----------
Betts JT. Practical Methods for Optimal Control and Estimation Using Nonlinear Programming, 2nd ed.
SIAM, 2010 (trapezoidal collocation).
De Groote F, Kinney AL, Rao AV, Fregly BJ (2016). Evaluation of direct collocation optimal control
problem formulations for solving the muscle redundancy problem. Ann Biomed Eng 44:2922-2936.
"""

from __future__ import annotations

import sys
import time as _time
from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import numpy as np

from ..backends import import_casadi
from ..errors import ModelError
from ..model.geometry_fit import PolynomialGeometry
from ..model.multibody import ContactSphereDefinition, CoordinateActuatorDefinition, MultibodyDefinition
from .muscle_dynamics import TENDONS, MuscleSet

__all__ = ["CoordinateActuatorDefinition", "MusculoskeletalModel", "GaitTranscription", "IpoptResult",
           "ground_coordinates", "forward_coordinate", "mirror_indices", "muscle_node_function", "SCALE"]

#: Variable scales (the NLP variables are these quantities divided by the scale).
SCALE = {"qd": 5.0, "qdd": 50.0, "tau": 100.0, "grf": 500.0, "dft": 10.0, "impulse": 10.0}


@dataclass(frozen=True)
class MusculoskeletalModel:
    """What the CasADi side needs of a model (plain arrays; pickles to the worker).

    definition : MultibodyDefinition
    geometry : PolynomialGeometry or None
        On ``definition.coordinates``, its muscles in ``muscles.names`` order.
    muscles : MuscleSet or None
    actuators : tuple of CoordinateActuatorDefinition
    contact_spheres : tuple of ContactSphereDefinition
    """

    definition: MultibodyDefinition
    geometry: PolynomialGeometry | None = None
    muscles: MuscleSet | None = None
    actuators: tuple[CoordinateActuatorDefinition, ...] = ()
    contact_spheres: tuple[ContactSphereDefinition, ...] = ()

    def __post_init__(self):
        if (self.geometry is None) != (self.muscles is None):
            raise ValueError("MusculoskeletalModel: give both geometry and muscles, or neither")
        if self.geometry is not None:
            if tuple(self.geometry.coordinates) != tuple(self.definition.coordinates):
                raise ValueError(f"geometry coordinates {self.geometry.coordinates} differ from the model's "
                                 f"{self.definition.coordinates}")
            if tuple(self.geometry.muscle_names) != tuple(self.muscles.names):
                raise ValueError(f"geometry muscles {self.geometry.muscle_names} differ from {self.muscles.names}")
        for a in self.actuators:
            self.definition.coordinate_index(a.coordinate)

    @property
    def n_muscles(self) -> int:
        return 0 if self.muscles is None else self.muscles.n_muscles


def ground_coordinates(definition: MultibodyDefinition) -> list[int]:
    """Indices of the coordinates of the joints to ground (the floating base: the pelvis)."""
    out = []
    for j in definition.joints:
        if j.parent == -1:
            out += [a.coordinate for a in j.axes if a.coordinate is not None]
    return sorted(set(out))


def forward_coordinate(definition: MultibodyDefinition) -> int | None:
    """The base translation along ground x (the walking direction), or None."""
    for j in definition.joints:
        if j.parent != -1:
            continue
        for a in j.axes:
            if a.kind == "translation" and a.coordinate is not None:
                axis = j.parent_offset[:3, :3] @ a.axis
                if abs(axis[0]) > 0.99:
                    return a.coordinate
    return None


def mirror_indices(names: Sequence[str]) -> list[int]:
    """For each name, the index of its left/right partner (``_r`` <-> ``_l``), or itself."""
    out = []
    for n in names:
        partner = n[:-2] + "_l" if n.endswith("_r") else n[:-2] + "_r" if n.endswith("_l") else n
        out.append(names.index(partner) if partner in names else names.index(n))
    return out


def muscle_node_function(model: MusculoskeletalModel, tendon: str = "rigid"):
    """casadi.Function of one node: (q, qd, a, s[, ft, dft]) -> (tau (n,), F_mt (m,)[, residual (m,)]).

    ``s`` scales each muscle's strength; ``tau = R(q)^T F_mt`` with the polynomial moment arms.
    """
    from .muscle_dynamics import elastic_tendon_residual, rigid_tendon_force
    from .muscle_geometry import geometry_functions

    ca = import_casadi()
    n, m = model.definition.n_coordinates, model.n_muscles
    q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    a, s = ca.SX.sym("a", m), ca.SX.sym("s", m)
    lengths, velocities, arms = geometry_functions(model.geometry)(q, qd)
    if tendon == "rigid":
        force = s * rigid_tendon_force(model.muscles, lengths, velocities, a)
        return ca.Function("muscles", [q, qd, a, s], [arms.T @ force, force])
    ft, dft = ca.SX.sym("ft", m), ca.SX.sym("dft", m)
    res = elastic_tendon_residual(model.muscles, lengths, velocities, a, ft, dft)
    force = s * ca.DM(model.muscles.max_isometric_force) * ft
    return ca.Function("muscles", [q, qd, a, s, ft, dft], [arms.T @ force, force, res])


@dataclass(frozen=True)
class IpoptResult:
    """IPOPT's outcome: status, iterations, times (s), and the value function of the solution."""

    success: bool
    status: str
    iterations: int
    solve_time: float
    build_time: float
    value: Callable


class GaitTranscription:
    """The variables, dynamics and collocation constraints of one gait problem (module docstring).

    Parameters
    ----------
    model : MusculoskeletalModel
    n_nodes : int
        Mesh nodes (intervals + 1).
    time : ndarray of shape (n_nodes,), s, optional
        Fixed node times. Otherwise a uniform mesh of free duration within ``duration_bounds``.
    duration_bounds : (float, float), s, optional
    tendon : {"rigid", "elastic"}
    base_forces : bool
        Generalized forces on the floating-base coordinates (the pelvis "residuals").
    reserve_force : float, N*m
        Reserve generalized force on every other coordinate (``reserve_force * control``,
        control unbounded); 0 for none.
    strengths : (float, float) or None
        Bounds of one strength (maximum isometric force) scale per muscle, a parameter; None
        keeps the model's strengths.
    coordinate_bounds : (n, 2) array, optional
        Default: the model ranges widened by 10 deg (0.5 m).
    """

    def __init__(self, model: MusculoskeletalModel, n_nodes: int, *, time=None, duration_bounds=None,
                 tendon: str = "rigid", base_forces: bool = True, reserve_force: float = 0.0,
                 strengths: tuple[float, float] | None = None, coordinate_bounds=None):
        if tendon not in TENDONS:
            raise ValueError(f"tendon must be one of {TENDONS}, got {tendon!r}")
        if n_nodes < 3:
            raise ValueError(f"a gait problem needs at least 3 nodes, got {n_nodes}")
        if (time is None) == (duration_bounds is None):
            raise ValueError("give either the node times or the duration bounds")
        from .skeletal import SkeletalModel

        ca = import_casadi()
        self.ca = ca
        self.t_build = _time.perf_counter()
        self.model = model
        defn = model.definition
        self.definition = defn
        self.skel = SkeletalModel(defn)
        self.n, self.nn, self.m = defn.n_coordinates, int(n_nodes), model.n_muscles
        n, nn, m = self.n, self.nn, self.m
        self.opti = opti = ca.Opti()
        self.base = ground_coordinates(defn)
        self.joint = [k for k in range(n) if k not in self.base]
        self.forward = forward_coordinate(defn)
        self.tendon = tendon
        # time grid: fixed, or uniform with a free duration T
        if time is not None:
            t = np.asarray(time, dtype=float).ravel()
            if t.size != nn or np.any(np.diff(t) <= 0):
                raise ValueError(f"time must be {nn} increasing node times")
            self.time = t
            self.duration = float(t[-1] - t[0])
            self.h = ca.DM(np.diff(t))
            self.T = None
            w = np.zeros(nn)
            w[:-1] += 0.5 * np.diff(t)
            w[1:] += 0.5 * np.diff(t)
            self.weights = w / self.duration
        else:
            lo, hi = map(float, duration_bounds)
            self.T = opti.variable()
            opti.subject_to(opti.bounded(lo, self.T, hi))
            self.time = None
            self.duration = self.T
            self.h = ca.repmat(self.T / (nn - 1), nn - 1, 1)
            w = np.full(nn, 1.0 / (nn - 1))
            w[[0, -1]] *= 0.5
            self.weights = w
        self.Q = opti.variable(n, nn)
        self.QD = SCALE["qd"] * opti.variable(n, nn)
        self.QDD = SCALE["qdd"] * opti.variable(n, nn)
        bounds = (np.column_stack([defn.ranges[:, 0] - np.where(defn.rotational, np.deg2rad(10), 0.5),
                                   defn.ranges[:, 1] + np.where(defn.rotational, np.deg2rad(10), 0.5)])
                  if coordinate_bounds is None else np.asarray(coordinate_bounds, dtype=float))
        for k in range(n):
            if np.isfinite(bounds[k]).all():
                opti.subject_to(opti.bounded(bounds[k, 0], self.Q[k, :], bounds[k, 1]))
        self.coordinate_bounds = bounds
        self.constraints: dict[str, tuple] = {}
        self.external = []
        # muscles
        self.A = self.E = self.FT = self.DFT = self.S = None
        if m:
            ms = model.muscles
            amin = ca.repmat(ca.DM(np.asarray(ms.minimum_activation, dtype=float)), 1, nn)
            self.A = opti.variable(m, nn)
            self.E = opti.variable(m, nn)
            opti.subject_to(opti.bounded(amin, self.A, 1))
            opti.subject_to(opti.bounded(amin, self.E, 1))
            if tendon == "elastic":
                self.FT = opti.variable(m, nn)
                self.DFT = SCALE["dft"] * opti.variable(m, nn)
                opti.subject_to(opti.bounded(0, self.FT, 5))
                opti.subject_to(opti.bounded(-50, self.DFT, 50))
            if strengths is not None:
                lo_s, hi_s = map(float, strengths)
                if not 0 < lo_s <= 1 <= hi_s:
                    raise ValueError(f"strength bounds must satisfy 0 < low <= 1 <= high, got {strengths}")
                self.S = opti.variable(m)
                opti.subject_to(opti.bounded(lo_s, self.S, hi_s))
        # actuators, base forces, reserves
        self.U = None
        if model.actuators:
            self.U = opti.variable(len(model.actuators), nn)
            for i, a in enumerate(model.actuators):
                if np.isfinite(a.min_control) or np.isfinite(a.max_control):
                    opti.subject_to(opti.bounded(a.min_control, self.U[i, :], a.max_control))
        self.TB = SCALE["tau"] * opti.variable(len(self.base), nn) if base_forces and self.base else None
        self.reserve_force = float(reserve_force)
        self.TR = self.reserve_force * opti.variable(len(self.joint), nn) if reserve_force > 0 and self.joint else None
        self._collocation()

    # ------------------------------------------------------------------------------------- #

    def _trapezoid(self, x, xdot):
        ca = self.ca
        hm = ca.repmat(self.h.T, x.shape[0], 1)
        return x[:, 1:] - x[:, :-1] - 0.5 * hm * (xdot[:, 1:] + xdot[:, :-1])

    def _constrain(self, name: str, expr, scale: float = 1.0, nodes=None):
        """``expr / scale == 0`` recorded under ``name`` for the violation report.

        ``nodes``: the node of each column of ``expr`` (default: every node when it has n_nodes
        columns, the interval's first node when it has n_nodes - 1, the last node otherwise).
        """
        self.opti.subject_to(expr / scale == 0)
        cols = expr.shape[1]
        if nodes is None:
            nodes = (np.arange(self.nn) if cols == self.nn else np.arange(self.nn - 1) if cols == self.nn - 1
                     else np.full(cols, self.nn - 1))
        self.constraints[name] = (expr, np.asarray(nodes, dtype=int))

    def _collocation(self):
        ca = self.ca
        self._constrain("q defects (rad, m)", self._trapezoid(self.Q, self.QD))
        self._constrain("qd defects (rad/s, m/s)", self._trapezoid(self.QD, self.QDD), SCALE["qd"])
        if self.m:
            from .muscle_dynamics import activation_rate

            a_s, e_s = ca.SX.sym("a", self.m), ca.SX.sym("e", self.m)
            rate = ca.Function("activation_rate", [a_s, e_s], [activation_rate(self.model.muscles, a_s, e_s)])
            self._constrain("activation defects (1)", self._trapezoid(self.A, rate.map(self.nn)(self.A, self.E)))
            if self.FT is not None:
                self._constrain("tendon force defects (1)", self._trapezoid(self.FT, self.DFT))

    def muscle_function(self):
        """:func:`muscle_node_function` of this problem's model and tendon."""
        return muscle_node_function(self.model, self.tendon)

    # ----------------------------------------------------------------------- external loads

    def ground_reaction(self, body: str, nodes, point, torque):
        """Ground-reaction controls (x, y) on ``body`` at the given nodes, acting at ``point``.

        Parameters
        ----------
        nodes : ndarray of bool, shape (n_nodes,)
            Where the force may be non-zero.
        point : CasADi or ndarray of shape (3, n_nodes), m
            Application point in ground (where ``nodes``).
        torque : ndarray of shape (3, n_nodes), N*m
            Free moment added where ``nodes``.

        Returns
        -------
        F : CasADi (3, n_nodes) N, the force (zero outside ``nodes``); the variables (2, n_active).
        """
        ca = self.ca
        nodes = np.asarray(nodes, dtype=bool)
        var = SCALE["grf"] * self.opti.variable(2, int(nodes.sum()))
        cols, j = [], 0
        for k in range(self.nn):
            if nodes[k]:
                cols.append(ca.vertcat(var[:, j], 0))
                j += 1
            else:
                cols.append(ca.MX.zeros(3, 1))
        F = ca.horzcat(*cols)
        ext = self.skel.external_generalized_force(body).map(self.nn)
        tq = ca.DM(np.where(nodes[None, :], np.asarray(torque, dtype=float), 0.0))
        self.external.append(ext(self.Q, F, point, tq))
        return F, var

    def point_contact(self, body: str, nodes: Sequence[int], *, location_bounds: float = 0.3):
        """One point of ``body`` (its location identified) held at one ground position (identified).

        The position (x, y) is constrained at every node of ``nodes`` and the velocity at the first
        one only: with trapezoidal collocation of ``q``, a zero velocity at every node as well would
        over-determine the point's motion (its position is a nonlinear function of ``q``) and make the
        accelerations and forces oscillate from node to node.

        Returns
        -------
        position : CasADi (3, n_nodes), the point in ground at every node
        location, ground : the (2,) variables (in the body frame; on the ground)
        """
        ca = self.ca
        pt = self.skel.body_point(body)
        R_C = self.opti.variable(2)
        P_C = self.opti.variable(2)
        loc = ca.vertcat(R_C, 0)
        pos, vel = pt.map(self.nn)(self.Q, self.QD, ca.repmat(loc, 1, self.nn))
        nodes = [int(k) for k in nodes]
        self._constrain("contact position (m)", pos[:2, nodes] - ca.repmat(P_C, 1, len(nodes)), nodes=nodes)
        self._constrain("contact velocity (m/s)", vel[:2, nodes[0]], SCALE["qd"], nodes=[nodes[0]])
        self.opti.subject_to(self.opti.bounded(-location_bounds, R_C, location_bounds))
        self._contact = (body, loc, nodes)
        self.contact_velocity = vel
        return pos, R_C, P_C

    def smooth_contact(self):
        """The model's contact spheres: forces (3, n_spheres * n_nodes; node-major) on the feet and
        their application points, CasADi; their generalized forces are added to the dynamics."""
        from .smooth_contact import contact_functions

        if not self.model.contact_spheres:
            raise ModelError(f"model {self.definition.name!r} has no contact spheres")
        fn = contact_functions(self.skel, self.model.contact_spheres).map(self.nn)
        forces, points, tau = fn(self.Q, self.QD)
        self.external.append(tau)
        return forces, points

    # --------------------------------------------------------------------------- dynamics

    def dynamics(self):
        """Add the skeletal dynamics at every node (call after every external load).

        Returns
        -------
        dict with the muscle-tendon forces ``F_mt`` (m, n_nodes) N, ``tau_muscles`` (n, n_nodes)
        and the actuator generalized forces, as CasADi expressions.
        """
        ca = self.ca
        n, nn = self.n, self.nn
        applied = ca.MX.zeros(n, nn)
        out = {}
        if self.m:
            fn = self.muscle_function().map(nn)
            S = ca.repmat(self.S if self.S is not None else ca.DM.ones(self.m), 1, nn)
            if self.FT is not None:
                tau_m, F_mt, res = fn(self.Q, self.QD, self.A, S, self.FT, self.DFT)
                self._constrain("tendon equilibrium (1)", res)
            else:
                tau_m, F_mt = fn(self.Q, self.QD, self.A, S)
            applied = applied + tau_m
            out.update(F_mt=F_mt, tau_muscles=tau_m)
        if self.U is not None:
            B = np.zeros((n, len(self.model.actuators)))
            for i, a in enumerate(self.model.actuators):
                B[self.definition.coordinate_index(a.coordinate), i] = a.optimal_force
            out["tau_actuators"] = ca.DM(B) @ self.U
            applied = applied + out["tau_actuators"]
        if self.TB is not None:
            B = np.zeros((n, len(self.base)))
            B[self.base, np.arange(len(self.base))] = 1.0
            applied = applied + ca.DM(B) @ self.TB
        if self.TR is not None:
            B = np.zeros((n, len(self.joint)))
            B[self.joint, np.arange(len(self.joint))] = 1.0
            applied = applied + ca.DM(B) @ self.TR
        for ext in self.external:
            applied = applied + ext
        residual = self.skel.inverse_dynamics.map(nn)(self.Q, self.QD, self.QDD) - applied
        self._constrain("dynamics (N*m, N)", residual, SCALE["tau"])
        return out

    # ------------------------------------------------------------------------ periodicity

    def periodicity(self, *, mirror: bool = False, impact: bool = False, states: bool = True):
        """The last node equals the first (``mirror``: its left/right mirror, for a half cycle).

        Every coordinate except the forward translation, the activations, tendon forces and (with
        ``states``) actuator controls; velocities equal, or with ``impact`` mapped through an
        impulse at the :meth:`point_contact` point: ``M(q_0) (qd_0 - qd_N) = J_c(q_0)^T Λ``
        (the point's zero velocity at node 0 is already a contact constraint, so it is not
        imposed twice).
        """
        ca = self.ca
        n = self.n
        names = list(self.definition.coordinates)
        perm = mirror_indices(names) if mirror else list(range(n))
        keep = [k for k in range(n) if k != self.forward]
        qN = ca.vertcat(*[self.Q[perm[k], -1] for k in keep])
        self._constrain("periodicity q (rad, m)", qN - self.Q[keep, 0])
        if self.m:
            mp = mirror_indices(list(self.model.muscles.names)) if mirror else list(range(self.m))
            aN = ca.vertcat(*[self.A[mp[i], -1] for i in range(self.m)])
            self._constrain("periodicity activations (1)", aN - self.A[:, 0])
            if self.FT is not None:
                fN = ca.vertcat(*[self.FT[mp[i], -1] for i in range(self.m)])
                self._constrain("periodicity tendon forces (1)", fN - self.FT[:, 0])
        if states and self.U is not None:
            acts = [a.name for a in self.model.actuators]
            up = mirror_indices(acts) if mirror else list(range(len(acts)))
            uN = ca.vertcat(*[self.U[up[i], -1] for i in range(len(acts))])
            self._constrain("periodicity actuator controls (1)", uN - self.U[:, 0])
        qdN = ca.vertcat(*[self.QD[perm[k], -1] for k in range(n)])
        if impact:
            body, loc, nodes = self._contact
            if 0 not in nodes:
                raise ValueError("the impact map needs the contact at the first node")
            Lam = SCALE["impulse"] * self.opti.variable(2)
            qs, qds, ls = ca.SX.sym("q", n), ca.SX.sym("qd", n), ca.SX.sym("loc", 3)
            p_s, _ = self.skel.body_point(body)(qs, qds, ls)
            jac = ca.Function("contact_jacobian", [qs, ls], [ca.jacobian(p_s[:2], qs)])
            jump = self.skel.mass_matrix(self.Q[:, 0]) @ (self.QD[:, 0] - qdN) - jac(self.Q[:, 0], loc).T @ Lam
            self._constrain("impact (N*m*s, N*s)", jump, SCALE["impulse"])
            self.impulse = Lam
            return Lam
        self._constrain("periodicity qd (rad/s, m/s)", qdN - self.QD[:, 0], SCALE["qd"])
        return None

    # ------------------------------------------------------------------------------ cost

    def mean(self, expr):
        """The trapezoidal mean over the cycle of ``expr`` (rows summed), CasADi scalar."""
        ca = self.ca
        return ca.sum2(ca.sum1(expr) * ca.DM(self.weights[None, :]))

    def rate(self, x):
        """The mean over the cycle of the squared rates ``((x_{k+1} - x_k) / h_k)^2`` (rows summed):
        penalizes node-to-node oscillation of controls, which trapezoidal collocation leaves free."""
        ca = self.ca
        hm = ca.repmat(self.h.T, x.shape[0], 1)
        d = (x[:, 1:] - x[:, :-1]) / hm
        w = np.full(self.nn - 1, 1.0 / (self.nn - 1))
        return ca.sum2(ca.sum1(d ** 2) * ca.DM(w[None, :]))

    # ----------------------------------------------------------------------------- solve

    def solve(self, cost, initial: Mapping, *, tolerance: float = 1e-6, constraint_tolerance: float | None = None,
              max_iterations: int = 1000, print_level: int = 0, progress: bool = False,
              cost_scale: float = 1.0) -> IpoptResult:
        """Minimize ``cost_scale * cost`` with IPOPT from ``initial`` ({variable expression: value}).

        ``success`` only for IPOPT's "Solve_Succeeded"; otherwise ``value`` evaluates the last iterate.
        """
        opti = self.opti
        for var, value in initial.items():
            if value is not None:
                opti.set_initial(var, value)
        opti.minimize(cost_scale * cost)
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=int(max_iterations), desc="IPOPT", unit="it", file=sys.stderr, leave=False)
            opti.callback(lambda i: bar.update(1))
        ipopt = {"tol": tolerance, "max_iter": int(max_iterations), "print_level": int(print_level),
                 "linear_solver": "mumps", "mu_strategy": "adaptive", "sb": "yes"}
        if constraint_tolerance is not None:
            ipopt["constr_viol_tol"] = constraint_tolerance
        opti.solver("ipopt", {"print_time": False, "expand": False}, ipopt)
        build = _time.perf_counter() - self.t_build
        t0 = _time.perf_counter()
        try:
            sol = opti.solve()
            value, stats = sol.value, sol.stats()
        except RuntimeError:
            value, stats = opti.debug.value, opti.stats()
        finally:
            if bar is not None:
                bar.close()
        status = str(stats.get("return_status", "unknown"))
        return IpoptResult(status == "Solve_Succeeded", status, int(stats.get("iter_count", -1)),
                           _time.perf_counter() - t0, build, value)

    def violations(self, value) -> dict[str, np.ndarray]:
        """Max |violation| per constraint group and node, shape (n_nodes,), in the group's unit.

        Collocation defects are given at the first node of their interval, periodicity and the
        impact at the last node.
        """
        out = {}
        for name, (expr, nodes) in self.constraints.items():
            v = np.abs(np.asarray(value(expr), dtype=float).reshape(expr.shape, order="F"))
            per = np.zeros(self.nn)
            np.maximum.at(per, nodes, v.max(axis=0))
            out[name] = per
        return out

    def values(self, value, expr, rows: int) -> np.ndarray:
        """``expr`` (rows, n_nodes) at the solution as an array (n_nodes, rows)."""
        return np.asarray(value(expr), dtype=float).reshape((rows, -1), order="F").T
