"""A differentiable skeletal model on CasADi, generated from a :class:`MultibodyDefinition`.

The body poses are built symbolically (CasADi SX) from the joints' spatial transforms, exactly as
OpenSim composes them (``X_G,child = X_G,parent X_PF X_FM(q) X_CM^-1``, with the CustomJoint
functions of the coordinates evaluated as OpenSim evaluates them). The equations of motion are
then written in projection form (Kane's equations, equivalent to recursive Newton-Euler for a
tree), evaluated by virtual power (the gradient in ``qd`` of ``sum_b F_b . v_b + M_b . omega_b``
with the bodies' forces held fixed) and forward directional derivatives, then a CSE pass:

    tau = sum_b  J_b(q)^T m_b (a_b - g)  +  Jw_b(q)^T (I_b alpha_b + omega_b x I_b omega_b)

with ``a_b = J_b qdd + (d/dq (J_b qd)) qd`` the acceleration of body b's centre of mass,
``omega_b = Jw_b qd`` its angular velocity (from ``dR_b/dt R_b^T``), ``alpha_b`` its angular
acceleration and ``I_b`` its inertia about the centre of mass in ground. This is inverse dynamics
``tau = M(q) qdd + c(q, qd)`` (gravity included); ``M(q)`` is its Jacobian in ``qdd``, forward
dynamics solves ``M qdd = tau + tau_ext - c``, and the implicit form used by direct collocation
(accelerations as controls) is the residual ``ID(q, qd, qdd) - tau - tau_ext = 0``. An external
force ``F`` at a ground point ``P`` and a couple ``T`` on body b add
``tau_ext = J_o^T F + Jw_b^T ((P - o_b) x F + T)`` (``o_b`` the body origin), as OpenSim's
ExternalForce does.

Everything here imports CasADi inside functions: call the public ``evaluate_*`` functions through
:func:`myoforce.backends.call_with_casadi` from a process that holds OpenSim.

References
----------
Kane TR, Levinson DA. Dynamics: Theory and Applications. McGraw-Hill, 1985.
Featherstone R. Rigid Body Dynamics Algorithms. Springer, 2008 (equivalence with the recursive
Newton-Euler algorithm).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..backends import import_casadi
from ..model.multibody import MultibodyDefinition, PointDefinition, ScalarFunction

__all__ = ["SkeletalModel", "build_skeletal_model", "evaluate_inverse_dynamics", "evaluate_points",
           "evaluate_mass_matrix", "evaluate_forward_dynamics", "ExternalLoad"]


@dataclass(frozen=True)
class ExternalLoad:
    """A force applied to a body at a point, both given in ground, and a couple (all per frame).

    force : ndarray of shape (n_frames, 3), N; point : (n_frames, 3), m; torque : (n_frames, 3), N*m.
    A NaN point is allowed where the force is zero (swing).
    """

    body: str
    force: np.ndarray
    point: np.ndarray
    torque: np.ndarray


def _scalar(ca, f: ScalarFunction, x):
    """CasADi expression of ``f`` at ``x`` (SX), matching ScalarFunction.evaluate."""
    if f.kind == "constant":
        return ca.SX(float(f.coefficients[0]))
    if f.kind == "polynomial":
        out = ca.SX(0.0)
        for c in f.coefficients:
            out = out * x + float(c)
        return out
    xk, c = np.asarray(f.knots, dtype=float), np.asarray(f.coefficients, dtype=float)
    expr = c[-1, 0] + (x - xk[-1]) * c[-1, 1]  # above the last knot: linear with the end slope
    for k in range(xk.size - 2, -1, -1):
        dx = x - xk[k]
        piece = c[k, 0] + dx * (c[k, 1] + dx * (c[k, 2] + dx * c[k, 3]))
        expr = ca.if_else(x <= xk[k + 1], piece, expr)
    below = c[0, 0] + (x - xk[0]) * c[0, 1]
    return ca.if_else(x < xk[0], below, expr)


def _rotation(ca, axis: np.ndarray, angle):
    """Rotation matrix about the unit ``axis`` by ``angle`` (Rodrigues)."""
    k = ca.SX(np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]]))
    return ca.SX.eye(3) + ca.sin(angle) * k + (1 - ca.cos(angle)) * (k @ k)


def _vee(ca, w):
    return ca.vertcat(w[2, 1], w[0, 2], w[1, 0])


class SkeletalModel:
    """CasADi functions of one multibody definition (built in a process that can load CasADi).

    Attributes
    ----------
    definition : MultibodyDefinition
    n : int
        Number of coordinates.
    inverse_dynamics : casadi.Function
        ``(q, qd, qdd) -> tau`` (n,), generalized forces (N*m, N) without external loads.
    mass_matrix : casadi.Function
        ``q -> M`` (n, n).
    bias : casadi.Function
        ``(q, qd) -> c`` (n,): Coriolis, centrifugal and gravity terms (``ID(q, qd, 0)``).
    """

    def __init__(self, definition: MultibodyDefinition):
        ca = import_casadi()
        self.definition = definition
        n = definition.n_coordinates
        self.n = n
        q, qd, qdd = ca.SX.sym("q", n), ca.SX.sym("qd", n), ca.SX.sym("qdd", n)
        self._q, self._qd, self._qdd = q, qd, qdd
        rot: dict[int, object] = {-1: ca.SX.eye(3)}
        pos: dict[int, object] = {-1: ca.SX.zeros(3)}
        for j in definition.joints:
            r_fm, p_fm = ca.SX.eye(3), ca.SX.zeros(3)
            for ax in j.axes:
                x = q[ax.coordinate] if ax.coordinate is not None else ca.SX(0.0)
                value = _scalar(ca, ax.function, x)
                if ax.kind == "rotation":
                    r_fm = r_fm @ _rotation(ca, ax.axis, value)
                else:
                    p_fm = p_fm + value * ca.SX(ax.axis)
            po, co = j.parent_offset, j.child_offset
            r_f = rot[j.parent] @ ca.SX(po[:3, :3])
            p_f = pos[j.parent] + rot[j.parent] @ ca.SX(po[:3, 3])
            r_m = r_f @ r_fm
            p_m = p_f + r_f @ p_fm
            r_cm_inv = co[:3, :3].T
            rot[j.child] = r_m @ ca.SX(r_cm_inv)
            pos[j.child] = p_m - rot[j.child] @ ca.SX(co[:3, 3])
        self._rot, self._pos = rot, pos
        g = ca.SX(np.asarray(definition.gravity, dtype=float))
        self._jw = {}
        # virtual power: tau = d/d(qd) of sum_b (F_b . v_b + M_b . omega_b) with the body's
        # inertial-minus-gravity force F_b and moment M_b held fixed (= J_b^T F_b + Jw_b^T M_b),
        # velocities and accelerations by forward directional derivatives, then a CSE pass
        power, frozen, values = 0, [], []
        for b, body in enumerate(definition.bodies):
            r, o = rot[b], pos[b]
            com = o + r @ ca.SX(body.mass_center)
            v = ca.jtimes(com, q, qd)
            a = ca.jtimes(v, q, qd) + ca.jtimes(com, q, qdd)
            rdot = ca.reshape(ca.jtimes(ca.reshape(r, 9, 1), q, qd), 3, 3)
            omega = _vee(ca, rdot @ r.T)
            alpha = ca.jtimes(omega, q, qd) + ca.jtimes(omega, qd, qdd)
            inertia = r @ ca.SX(body.inertia) @ r.T
            f_b, m_b = ca.SX.sym(f"force_{b}", 3), ca.SX.sym(f"moment_{b}", 3)
            power = power + ca.dot(f_b, v) + ca.dot(m_b, omega)
            frozen += [f_b, m_b]
            values += [body.mass * (a - g), inertia @ alpha + ca.cross(omega, inertia @ omega)]
        tau = ca.substitute([ca.gradient(power, qd)], frozen, values)[0]
        tau = ca.cse(tau)
        self.inverse_dynamics = ca.Function("inverse_dynamics", [q, qd, qdd], [tau], ["q", "qd", "qdd"], ["tau"])
        mass = ca.jacobian(tau, qdd)
        self.mass_matrix = ca.Function("mass_matrix", [q], [mass], ["q"], ["M"])
        self.bias = ca.Function("bias", [q, qd], [ca.substitute(tau, qdd, ca.SX.zeros(n))], ["q", "qd"], ["c"])

    def _angular(self, ca, b: int):
        if b not in self._jw:
            r = self._rot[b]
            rdot = ca.reshape(ca.jtimes(ca.reshape(r, 9, 1), self._q, self._qd), 3, 3)
            omega = _vee(ca, rdot @ r.T)
            self._jw[b] = (omega, ca.jacobian(omega, self._qd))
        return self._jw[b]

    # ----------------------------------------------------------------------------------------- #

    def body_pose(self, body: str):
        """casadi.Function ``q -> (R (3, 3), origin (3,))`` of body ``body`` in ground."""
        ca = import_casadi()
        b = self.definition.body_index(body)
        return ca.Function(f"pose_{body}", [self._q], [self._rot[b], self._pos[b]], ["q"], ["R", "origin"])

    def point_positions(self, points: Sequence[PointDefinition], name: str = "point_positions"):
        """casadi.Function ``q -> position`` (3, n_points) of points fixed in their bodies, in ground."""
        ca = import_casadi()
        cols = [self._pos[p.body] + self._rot[p.body] @ ca.SX(np.asarray(p.location, dtype=float))
                for p in points]
        x = ca.horzcat(*cols) if cols else ca.SX.zeros(3, 0)
        return ca.Function(name, [self._q], [x], ["q"], ["position"])

    def points(self, points: Sequence[PointDefinition], name: str = "points"):
        """casadi.Function ``(q, qd, qdd) -> (position, velocity, acceleration)``, each (3, n_points),
        of points fixed in their bodies, in ground."""
        ca = import_casadi()
        q, qd, qdd = self._q, self._qd, self._qdd
        cols = [self._pos[p.body] + self._rot[p.body] @ ca.SX(np.asarray(p.location, dtype=float))
                for p in points]
        x = ca.horzcat(*cols) if cols else ca.SX.zeros(3, 0)
        flat = ca.reshape(x, -1, 1)
        jac = ca.jacobian(flat, q)
        v = jac @ qd
        a = jac @ qdd + ca.jacobian(v, q) @ qd
        n = len(points)
        return ca.Function(name, [q, qd, qdd], [x, ca.reshape(v, 3, n), ca.reshape(a, 3, n)],
                           ["q", "qd", "qdd"], ["position", "velocity", "acceleration"])

    def body_motion(self, body: str):
        """casadi.Function ``(q, qd) -> (R (3, 3), origin (3,), origin velocity (3,), angular velocity (3,))``
        of body ``body`` in ground."""
        ca = import_casadi()
        b = self.definition.body_index(body)
        omega, _ = self._angular(ca, b)
        o = self._pos[b]
        v = ca.jtimes(o, self._q, self._qd)
        return ca.Function(f"motion_{body}", [self._q, self._qd], [self._rot[b], o, v, omega],
                           ["q", "qd"], ["R", "origin", "velocity", "angular_velocity"])

    def body_point(self, body: str):
        """casadi.Function ``(q, qd, location) -> (position, velocity)`` (3,) of a point of ``body``
        whose location (3,) m in the body frame is itself an input (e.g. an identified contact point)."""
        ca = import_casadi()
        b = self.definition.body_index(body)
        r = ca.SX.sym("location", 3)
        x = self._pos[b] + self._rot[b] @ r
        v = ca.jacobian(x, self._q) @ self._qd
        return ca.Function(f"point_{body}", [self._q, self._qd, r], [x, v], ["q", "qd", "location"],
                           ["position", "velocity"])

    def external_generalized_force(self, body: str):
        """casadi.Function ``(q, force, point, torque) -> tau_ext`` (n,): the generalized forces of a
        force (3,) N at a ground point (3,) m and a couple (3,) N*m applied to ``body``."""
        ca = import_casadi()
        b = self.definition.body_index(body)
        q = self._q
        f, p, t = ca.SX.sym("force", 3), ca.SX.sym("point", 3), ca.SX.sym("torque", 3)
        o = self._pos[b]
        jo = ca.jacobian(o, q)
        _, jw = self._angular(ca, b)
        tau = jo.T @ f + jw.T @ (ca.cross(p - o, f) + t)
        # jw depends on q only (omega is linear in qd)
        tau = ca.substitute(tau, self._qd, ca.SX.zeros(self.n))
        return ca.Function(f"external_{body}", [q, f, p, t], [tau], ["q", "force", "point", "torque"], ["tau_ext"])

    def external_loads_generalized(self, q: np.ndarray, loads: Sequence[ExternalLoad]) -> np.ndarray:
        """Generalized forces (n_frames, n) of per-frame loads at the given coordinates (NumPy)."""
        total = np.zeros((q.shape[0], self.n))
        for load in loads:
            fn = self.external_generalized_force(load.body).map(q.shape[0])
            point = np.where(np.isfinite(load.point), load.point, 0.0)
            force = np.where(np.isfinite(load.force), load.force, 0.0)
            torque = np.where(np.isfinite(load.torque), load.torque, 0.0)
            total += np.asarray(fn(q.T, force.T, point.T, torque.T)).T
        return total


def build_skeletal_model(definition: MultibodyDefinition) -> SkeletalModel:
    """:class:`SkeletalModel` of ``definition`` (call where CasADi can be imported)."""
    return SkeletalModel(definition)


def _frames(*arrays):
    out = [np.atleast_2d(np.asarray(a, dtype=float)) for a in arrays]
    n = out[0].shape[0]
    for a in out:
        if a.shape[0] != n:
            raise ValueError(f"arrays must share the number of frames (axis 0), got {[x.shape for x in out]}")
    return out


def evaluate_inverse_dynamics(definition: MultibodyDefinition, q, qd, qdd,
                              loads: Sequence[ExternalLoad] = ()) -> np.ndarray:
    """Generalized forces ``tau = M qdd + c - tau_ext`` (n_frames, n_coordinates), N*m or N.

    Parameters
    ----------
    q, qd, qdd : ndarray of shape (n_frames, n_coordinates)
        rad, m; rad/s, m/s; rad/s^2, m/s^2 in ``definition.coordinates`` order.
    loads : sequence of ExternalLoad
        External forces (e.g. ground reactions), subtracted as OpenSim's inverse dynamics does.
    """
    q, qd, qdd = _frames(q, qd, qdd)
    model = SkeletalModel(definition)
    tau = np.asarray(model.inverse_dynamics.map(q.shape[0])(q.T, qd.T, qdd.T)).T
    if loads:
        tau = tau - model.external_loads_generalized(q, loads)
    return tau


def evaluate_points(definition: MultibodyDefinition, points: Sequence[PointDefinition], q, qd, qdd):
    """Positions, velocities, accelerations of body-fixed points, each (n_frames, n_points, 3) in
    ground (m, m/s, m/s^2)."""
    q, qd, qdd = _frames(q, qd, qdd)
    fn = SkeletalModel(definition).points(points)
    n, k = q.shape[0], len(points)
    out = []
    for r in fn.map(n)(q.T, qd.T, qdd.T):
        out.append(np.asarray(r).reshape(3, n, k).transpose(1, 2, 0))
    return tuple(out)


def evaluate_mass_matrix(definition: MultibodyDefinition, q) -> np.ndarray:
    """Mass matrices (n_frames, n, n), kg*m^2 / kg."""
    (q,) = _frames(q)
    fn = SkeletalModel(definition).mass_matrix
    return np.stack([np.asarray(fn(qi)) for qi in q])


def evaluate_forward_dynamics(definition: MultibodyDefinition, q, qd, tau,
                              loads: Sequence[ExternalLoad] = ()) -> np.ndarray:
    """Accelerations ``qdd = M^-1 (tau + tau_ext - c)`` (n_frames, n_coordinates)."""
    q, qd, tau = _frames(q, qd, tau)
    model = SkeletalModel(definition)
    rhs = tau - np.asarray(model.bias.map(q.shape[0])(q.T, qd.T)).T
    if loads:
        rhs = rhs + model.external_loads_generalized(q, loads)
    return np.stack([np.linalg.solve(np.asarray(model.mass_matrix(qi)), ri) for qi, ri in zip(q, rhs)])
