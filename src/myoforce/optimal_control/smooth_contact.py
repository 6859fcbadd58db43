"""Smooth sphere-on-ground contact forces on CasADi (OpenSim's SmoothSphereHalfSpaceForce).

The model of Serrancolí et al. (2019), as Simbody's ``SmoothSphereHalfSpaceForceImpl::calcForce``
computes it (OpenSim 4.6), for a sphere of radius ``r`` fixed in a body and the ground half space
with normal ``n`` (pointing into the ground):

* indentation ``δ = r + n · (c - p0)`` (sphere centre ``c``, a ground point ``p0``);
* contact point ``P = c + r n - δ/2 n``, its velocity ``v`` as a point of the sphere's body,
  normal velocity ``v_n = v · n`` and tangential velocity ``v_t = v - v_n n``;
* Hertz force ``f_H = 4/3 k sqrt(r k) (δ² + cf)^(3/4)`` with ``k = E^(2/3) / 2``, smoothed
  ``f_H (1/2 + tanh(b_d δ)/2)``; Hunt–Crossley ``f_HC = f_H (1 + 3/2 c_d v_n)``, smoothed by
  ``(1/2 + tanh(b_v (v_n + 2 / (3 c_d)))/2)``;
* friction ``f_f = f_HC (min(v_rel, 1) (μ_d + 2 (μ_s - μ_d) / (1 + v_rel²)) + μ_v |v_t|)`` with
  ``|v_t| = sqrt(v_t² + cf)``, ``v_rel = |v_t| / v_trans``;
* the force on the sphere's body at ``P``: ``-(f_HC n + f_f v_t / |v_t|)``.

The test (tests/optimal_control/test_track_smooth_contact.py) compares it with OpenSim's own force
at random states.

References
----------
Serrancolí G, Falisse A, Dembia C, Vantilt J, Tanghe K, Lefeber D, Jonkers I, De Schutter J,
De Groote F. Subject-exoskeleton contact model calibration leads to accurate interaction force
predictions. IEEE Trans Neural Syst Rehabil Eng 27:1597-1605, 2019.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..backends import import_casadi
from ..model.multibody import ContactSphereDefinition

__all__ = ["sphere_force", "contact_functions", "evaluate_contact_forces"]


def sphere_force(sphere: ContactSphereDefinition, centre, velocity_at):
    """(force on the sphere's body (3,), application point (3,)) in ground, CasADi.

    Parameters
    ----------
    centre : CasADi (3,)
        The sphere centre in ground.
    velocity_at : callable
        ``velocity_at(point)`` -> the velocity in ground of the body point at ``point`` (3,).
    """
    ca = import_casadi()
    n = ca.DM(np.asarray(sphere.plane_normal, dtype=float))
    r = float(sphere.radius)
    cf = float(sphere.constant_contact_force)
    depth = r + ca.dot(n, centre - ca.DM(np.asarray(sphere.plane_point, dtype=float)))
    point = centre + r * n - 0.5 * depth * n
    v = velocity_at(point)
    vn = ca.dot(v, n)
    vt = v - vn * n
    k = 0.5 * float(sphere.stiffness) ** (2.0 / 3.0)
    fh = (4.0 / 3.0) * k * np.sqrt(r * k) * (ca.sqrt(depth ** 2 + cf)) ** 1.5
    fh = fh * (0.5 + 0.5 * ca.tanh(float(sphere.hertz_smoothing) * depth))
    c = float(sphere.dissipation)
    fhc = fh * (1.0 + 1.5 * c * vn)
    fhc = fhc * (0.5 + 0.5 * ca.tanh(float(sphere.hunt_crossley_smoothing) * (vn + 2.0 / (3.0 * c))))
    vslip = ca.sqrt(ca.sumsqr(vt) + cf)
    vrel = vslip / float(sphere.transition_velocity)
    mu_s, mu_d = float(sphere.static_friction), float(sphere.dynamic_friction)
    ff = fhc * (ca.fmin(vrel, 1.0) * (mu_d + 2.0 * (mu_s - mu_d) / (1.0 + vrel * vrel))
                + float(sphere.viscous_friction) * vslip)
    force_on_ground = fhc * n + ff * vt / vslip
    return -force_on_ground, point


def contact_functions(skeletal, spheres: Sequence[ContactSphereDefinition]):
    """casadi.Function ``(q, qd) -> (forces (3, n_spheres), points (3, n_spheres), tau (n,))``.

    ``forces`` act on the spheres' bodies at ``points`` (ground frame, N and m); ``tau`` are their
    generalized forces.
    """
    ca = import_casadi()
    defn = skeletal.definition
    n = defn.n_coordinates
    q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    forces, points = [], []
    tau = ca.SX.zeros(n)
    for s in spheres:
        body = defn.bodies[s.body].name
        rot, origin, v_o, omega = skeletal.body_motion(body)(q, qd)
        centre = origin + rot @ ca.DM(np.asarray(s.location, dtype=float))
        force, point = sphere_force(s, centre, lambda p: v_o + ca.cross(omega, p - origin))
        forces.append(force)
        points.append(point)
        tau = tau + skeletal.external_generalized_force(body)(q, force, point, ca.DM.zeros(3))
    fx = ca.horzcat(*forces) if forces else ca.SX.zeros(3, 0)
    px = ca.horzcat(*points) if points else ca.SX.zeros(3, 0)
    return ca.Function("contact", [q, qd], [fx, px, tau], ["q", "qd"], ["forces", "points", "tau"])


def evaluate_contact_forces(definition, spheres: Sequence[ContactSphereDefinition], q, qd):
    """NumPy in, NumPy out: forces (n_frames, n_spheres, 3) N, points (same) m, tau (n_frames, n)."""
    from .skeletal import SkeletalModel

    q = np.atleast_2d(np.asarray(q, dtype=float))
    qd = np.atleast_2d(np.asarray(qd, dtype=float))
    fn = contact_functions(SkeletalModel(definition), spheres).map(q.shape[0])
    f, p, t = fn(q.T, qd.T)
    k = len(spheres)
    shape = lambda x: np.asarray(x).reshape(3, q.shape[0], k).transpose(1, 2, 0) if k else np.zeros((q.shape[0], 0, 3))
    return shape(f), shape(p), np.asarray(t).T
