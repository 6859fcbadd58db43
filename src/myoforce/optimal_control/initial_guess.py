"""Initial guess of a muscle-redundancy OCP: static optimization at every collocation point (NumPy).

At each collocation point, minimize sum a^p + w_act sum |c|^p subject to the generalized-force
equality with F = a F_act + F_pas (the rigid-tendon strength of the problem's curves; for an
elastic tendon this is the rigid approximation with the tendon at slack length), with the
batched dual solver of the static family (:func:`myoforce.solvers.static_optimization.solve_box_qp`).
For the rigid tendon without activation dynamics this *is* the solution; otherwise IPOPT starts
from a point that meets the path constraints, with excitation = activation and, for the
elastic tendon, the equilibrium tendon force of those activations
(:func:`myoforce.muscle.elastic_tendon_equilibrium`) and its finite-difference derivative.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..errors import ConvergenceWarning
from ..muscle import elastic_tendon_equilibrium
from ..solvers.static_optimization import solve_box_qp
from .muscle_model import activation_derivative
from .problem import NORMALIZED_TENDON_FORCE_BOUNDS, TENDON_FORCE_DERIVATIVE_SCALE, ActuatorSet, InitialGuess

__all__ = ["static_initial_guess", "excitations_for"]


def excitations_for(activation_groups, time, activations, lower, upper, *, iterations: int = 40) -> np.ndarray:
    """Excitations that make the activation dynamics reproduce ``activations`` (NumPy).

    da/dt from the activations by finite differences (``numpy.gradient``); then, per point and
    muscle, the excitation u in [lower, upper] with f(a, u) = da/dt by bisection (f increases
    with u); a rate that no admissible excitation gives takes the nearer bound.

    Parameters
    ----------
    activation_groups : tuple of ActivationGroup
    time : ndarray of shape (n_points,), s
    activations : ndarray of shape (n_points, n_muscles), 1
    lower : ndarray of shape (n_muscles,); upper : float
    """
    a = np.asarray(activations, dtype=float)
    t = np.asarray(time, dtype=float)
    target = np.gradient(a, t, axis=0) if t.size > 1 else np.zeros_like(a)
    lo = np.broadcast_to(np.asarray(lower, dtype=float), a.shape).copy()
    hi = np.full_like(a, float(upper))
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        below = activation_derivative(activation_groups, a, mid) < target
        lo = np.where(below, mid, lo)
        hi = np.where(below, hi, mid)
    return 0.5 * (lo + hi)


def static_initial_guess(*, time, generalized_forces, moment_arms, lengths, velocities, actuators: ActuatorSet,
                         active_strength, passive_force, min_activation, max_activation, exponent,
                         actuator_weight, tendon, curve_groups=None, muscle_parameters=None,
                         activation_groups=None) -> InitialGuess:
    """The static-optimization initial guess on one phase's collocation points.

    Parameters
    ----------
    time : ndarray of shape (n_grid,), s
    generalized_forces : ndarray of shape (n_grid, n_coordinates), N*m or N
    moment_arms : ndarray of shape (n_grid, n_muscles, n_coordinates), m
    lengths, velocities : ndarray of shape (n_grid, n_muscles), m and m/s
    actuators : ActuatorSet
    active_strength, passive_force : ndarray of shape (n_grid, n_muscles), N
        Rigid-tendon force at full activation minus passive, and passive force.
    min_activation : ndarray of shape (n_muscles,); max_activation : float
    exponent, actuator_weight : float
    tendon : {"rigid", "elastic"}
    curve_groups, muscle_parameters
        Elastic tendon only: the curves (tuple of CurveGroup) and a dict of the parameter
        arrays (``max_isometric_force`` ... ``max_contraction_velocity``).
    activation_groups : tuple of ActivationGroup, optional
        With activation dynamics: the excitations of the guess are :func:`excitations_for` the
        static activations (else equal to them).
    """
    R = np.asarray(moment_arms, dtype=float)
    n_g, n_m, n_c = R.shape
    strength = np.maximum(np.asarray(active_strength, dtype=float), 0.0)
    passive = np.asarray(passive_force, dtype=float)
    n_a = actuators.n_actuators
    Am = np.einsum("gmc,gm->gcm", R, strength)
    if n_a:
        Aa = (actuators.coordinate_map * actuators.optimal_force[:, None]).T
        A = np.concatenate([Am, np.broadcast_to(Aa, (n_g,) + Aa.shape)], axis=2)
    else:
        A = Am
    b = np.asarray(generalized_forces, dtype=float) - np.einsum("gmc,gm->gc", R, passive)
    lo = np.concatenate([np.asarray(min_activation, dtype=float), actuators.lower])
    hi = np.concatenate([np.full(n_m, float(max_activation)), actuators.upper])
    w = np.concatenate([np.ones(n_m), np.full(n_a, float(actuator_weight))])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        x, _, _ = solve_box_qp(A, b, w, lo, hi, float(exponent))
    a = np.clip(x[:, :n_m], lo[:n_m], hi[:n_m])
    c = x[:, n_m:]
    u = a.copy() if activation_groups is None else excitations_for(activation_groups, time, a, lo[:n_m], max_activation)
    if tendon != "elastic":
        return InitialGuess(activations=a, excitations=u, actuator_controls=c)
    ft = np.zeros_like(a)
    mp = muscle_parameters
    for g in curve_groups:
        cols = list(g.columns)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            eq = elastic_tendon_equilibrium(
                a[:, cols], lengths[:, cols], velocities[:, cols], curves=g.curves, fiber_damping=g.fiber_damping,
                normalized_tendon_force_bounds=NORMALIZED_TENDON_FORCE_BOUNDS,
                **{k: np.asarray(v)[cols] for k, v in mp.items()})
        ft[:, cols] = eq.normalized_tendon_force
    ft = np.clip(np.nan_to_num(ft, nan=0.0), *NORMALIZED_TENDON_FORCE_BOUNDS)
    t = np.asarray(time, dtype=float)
    dft = np.gradient(ft, t, axis=0) if t.size > 1 else np.zeros_like(ft)
    control = np.clip(dft / TENDON_FORCE_DERIVATIVE_SCALE, -1.0, 1.0)
    return InitialGuess(activations=a, excitations=u, actuator_controls=c, tendon_forces=ft,
                        tendon_force_derivatives=control)
