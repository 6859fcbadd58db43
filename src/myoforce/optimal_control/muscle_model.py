"""The muscle model of a muscle-redundancy optimal control problem, assembled from :mod:`myoforce.muscle`.

Nothing here is new physics: every curve, the tendon dynamics and the activation dynamics are
the functions of :mod:`myoforce.muscle`. This module decides *which* of them a problem uses per
muscle and evaluates them column-wise on matrices of shape (n_points, n_muscles), NumPy or CasADi:

* tendon ``"rigid"``: F = a F_act + F_pas with F_act = F_max f_L(l̃_M) f_V(ṽ_M) cos φ and
  F_pas = F_max (f_P(l̃_M) + β ṽ_M) cos φ from the rigid-tendon fiber kinematics. With prescribed
  kinematics both are known numbers at every collocation point, so the force is linear in the
  activation (:func:`rigid_tendon_strength`).
* tendon ``"elastic"``: De Groote et al. (2016)'s implicit formulation — state f̃_T (normalized
  tendon force), control ḟ̃_T, path constraint f̃_T − F̃_M cos φ = 0
  (:func:`myoforce.muscle.tendon_force_state_residual`); F = F_max f̃_T.
* activation: :class:`myoforce.muscle.ActivationDynamicsDeGroote2016` with each muscle's time
  constants, or none (a = u).

Muscles whose curve constants differ (tendon strain, active-curve width ...) form groups; each
group is evaluated with its own curve objects and the columns are put back in muscle order.

References
----------
.. [1] De Groote F, Kinney AL, Rao AV, Fregly BJ (2016). Evaluation of direct collocation optimal
   control problem formulations for solving the muscle redundancy problem. Ann Biomed Eng
   44(10):2922-2936. doi:10.1007/s10439-016-1591-9
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..muscle import (
    ActivationDynamicsDeGroote2016,
    FiberForceLengthActiveDeGroote2016,
    FiberForceLengthPassiveDeGroote2016,
    FiberForceVelocityDeGroote2016,
    MuscleCurves,
    TendonForceLengthDeGroote2016,
    rigid_tendon_fiber_kinematics,
    tendon_force_state_residual,
)
from .collocation import is_casadi

__all__ = ["ZeroPassiveForce", "CurveGroup", "ActivationGroup", "degroote_curve_groups", "activation_groups",
           "rigid_tendon_strength", "tendon_equilibrium_residual", "activation_derivative", "by_groups"]

#: DeGrooteFregly2016Muscle defaults (OpenSim 4.6) used where a muscle's extras lack the constant
DEFAULT_TENDON_STRAIN = 0.049
DEFAULT_PASSIVE_STRAIN = 0.6
DEFAULT_ACTIVATION_TIME_CONSTANT = 0.015
DEFAULT_DEACTIVATION_TIME_CONSTANT = 0.060


@dataclass(frozen=True)
class ZeroPassiveForce:
    """A passive force-length curve that is zero everywhere (OpenSim's ``ignore_passive_fiber_force``)."""

    def __call__(self, normalized_fiber_length):
        return 0.0 * normalized_fiber_length

    def derivative(self, normalized_fiber_length):
        return 0.0 * normalized_fiber_length


@dataclass(frozen=True, eq=False)
class CurveGroup:
    """Muscles (column indices) that share one set of curves and one fiber damping."""

    columns: tuple[int, ...]
    curves: MuscleCurves
    fiber_damping: float


@dataclass(frozen=True, eq=False)
class ActivationGroup:
    """Muscles (column indices) that share one activation-dynamics model."""

    columns: tuple[int, ...]
    dynamics: ActivationDynamicsDeGroote2016


def _per_muscle(extras, key, default, n):
    v = np.asarray(extras[key], dtype=float) if key in extras else np.full(n, np.nan)
    return np.where(np.isfinite(v), v, default)


def _groups(keys: np.ndarray) -> list[np.ndarray]:
    _, inverse = np.unique(keys, axis=0, return_inverse=True)
    inverse = np.asarray(inverse).reshape(-1)
    return [np.flatnonzero(inverse == g) for g in np.unique(inverse)]


def degroote_curve_groups(muscles, *, active_force_width_scale=None, passive_fiber_force=True,
                          fiber_damping=None) -> tuple[CurveGroup, ...]:
    """De Groote (2016) curves per muscle, constants from the muscles' extras where they have them.

    Parameters
    ----------
    muscles : MuscleParameters
    active_force_width_scale : float, optional
        Default: each muscle's ``active_force_width_scale`` extra, else 1.
    passive_fiber_force : bool
        False: no passive fiber force (OpenSim's ``ModOpIgnorePassiveFiberForcesDGF``).
    fiber_damping : float, optional
        Default: each muscle's ``fiber_damping`` extra, else 0.

    The tendon strain at one normalized force and the passive strain come from the extras
    ``tendon_strain_at_max_isometric_force`` and ``passive_fiber_strain_at_max_isometric_force``
    (0.049 and 0.6 otherwise), as OpenSim's ``ModOpReplaceMusclesWithDeGrooteFregly2016`` copies
    them.
    """
    n = muscles.n_muscles
    ex = muscles.extras
    width = (_per_muscle(ex, "active_force_width_scale", 1.0, n) if active_force_width_scale is None
             else np.full(n, float(active_force_width_scale)))
    tendon = _per_muscle(ex, "tendon_strain_at_max_isometric_force", DEFAULT_TENDON_STRAIN, n)
    passive = _per_muscle(ex, "passive_fiber_strain_at_max_isometric_force", DEFAULT_PASSIVE_STRAIN, n)
    damping = (_per_muscle(ex, "fiber_damping", 0.0, n) if fiber_damping is None
               else np.full(n, float(fiber_damping)))
    out = []
    for idx in _groups(np.column_stack([width, tendon, passive, damping])):
        i = idx[0]
        curves = MuscleCurves(
            active_force_length=FiberForceLengthActiveDeGroote2016(width_scale=float(width[i])),
            passive_force_length=(FiberForceLengthPassiveDeGroote2016(strain_at_one_norm_force=float(passive[i]))
                                  if passive_fiber_force else ZeroPassiveForce()),
            force_velocity=FiberForceVelocityDeGroote2016(),
            tendon_force_length=TendonForceLengthDeGroote2016(strain_at_one_norm_force=float(tendon[i])),
        )
        out.append(CurveGroup(tuple(int(x) for x in idx), curves, float(damping[i])))
    return tuple(out)


def activation_groups(muscles, *, activation_time_constant=None, deactivation_time_constant=None,
                      tanh_steepness=0.1) -> tuple[ActivationGroup, ...]:
    """De Groote (2016) activation dynamics per muscle, time constants from the extras by default.

    Defaults: each muscle's ``activation_time_constant``/``deactivation_time_constant`` extra,
    else 0.015/0.060 s (DeGrooteFregly2016Muscle).
    """
    n = muscles.n_muscles
    ex = muscles.extras
    ta = (_per_muscle(ex, "activation_time_constant", DEFAULT_ACTIVATION_TIME_CONSTANT, n)
          if activation_time_constant is None else np.full(n, float(activation_time_constant)))
    td = (_per_muscle(ex, "deactivation_time_constant", DEFAULT_DEACTIVATION_TIME_CONSTANT, n)
          if deactivation_time_constant is None else np.full(n, float(deactivation_time_constant)))
    out = []
    for idx in _groups(np.column_stack([ta, td])):
        i = idx[0]
        out.append(ActivationGroup(tuple(int(x) for x in idx), ActivationDynamicsDeGroote2016(
            activation_time_constant=float(ta[i]), deactivation_time_constant=float(td[i]),
            tanh_steepness=float(tanh_steepness))))
    return tuple(out)


def by_groups(groups, func, *matrices):
    """``func(group, *column_blocks)`` per group, reassembled in muscle (column) order.

    ``matrices`` are NumPy arrays or CasADi matrices of shape (n_points, n_muscles); ``func``
    returns one block of shape (n_points, len(group.columns)).
    """
    blocks, order = [], []
    for g in groups:
        cols = list(g.columns)
        blocks.append(func(g, *[x[:, cols] for x in matrices]))
        order.extend(cols)
    inverse = np.argsort(np.asarray(order))
    if any(is_casadi(b) for b in blocks):
        from ..backends import import_casadi

        ca = import_casadi()
        return ca.horzcat(*blocks)[:, [int(i) for i in inverse]]
    return np.hstack(blocks)[:, inverse]


def _subset(params: dict, cols):
    """The parameters of columns ``cols``: NumPy vectors, or CasADi rows (1, n_muscles) of a
    calibration's symbolic lengths."""
    cols = list(cols)
    return {k: (v[:, cols] if is_casadi(v) else np.asarray(v)[cols]) for k, v in params.items()}


def rigid_tendon_strength(groups, lengths, velocities, *, max_isometric_force, optimal_fiber_length,
                          tendon_slack_length, pennation_angle_at_optimal, max_contraction_velocity):
    """Active strength and passive force of rigid-tendon muscles, N (NumPy).

    Returns
    -------
    active : ndarray of shape (n_points, n_muscles), N
        F_max f_L(l̃_M) f_V(ṽ_M) cos φ: the force at full activation minus ``passive``.
    passive : ndarray of shape (n_points, n_muscles), N
        F_max (f_P(l̃_M) + β ṽ_M) cos φ.
    """
    params = dict(optimal_fiber_length=optimal_fiber_length, tendon_slack_length=tendon_slack_length,
                  pennation_angle_at_optimal=pennation_angle_at_optimal,
                  max_contraction_velocity=max_contraction_velocity)
    fmax = np.asarray(max_isometric_force, dtype=float)

    def active(g, lmt, vmt):
        k = rigid_tendon_fiber_kinematics(lmt, vmt, **_subset(params, g.columns))
        c = g.curves
        return fmax[list(g.columns)] * c.active_force_length(k.normalized_fiber_length) \
            * c.force_velocity(k.normalized_fiber_velocity, 1.0) * k.cos_pennation_angle

    def passive(g, lmt, vmt):
        k = rigid_tendon_fiber_kinematics(lmt, vmt, **_subset(params, g.columns))
        c = g.curves
        return fmax[list(g.columns)] * (c.passive_force_length(k.normalized_fiber_length)
                                        + g.fiber_damping * k.normalized_fiber_velocity) * k.cos_pennation_angle

    lmt = np.asarray(lengths, dtype=float)
    vmt = np.asarray(velocities, dtype=float)
    return by_groups(groups, active, lmt, vmt), by_groups(groups, passive, lmt, vmt)


def tendon_equilibrium_residual(groups, normalized_tendon_force, normalized_tendon_force_derivative,
                                activation, lengths, velocities, *, optimal_fiber_length,
                                tendon_slack_length, pennation_angle_at_optimal, max_contraction_velocity):
    """f̃_T − F̃_M cos φ per point and muscle (1), the implicit tendon dynamics (NumPy or CasADi).

    Parameters
    ----------
    normalized_tendon_force, normalized_tendon_force_derivative, activation : (n_points, n_muscles)
        1, 1/s, 1.
    lengths, velocities : ndarray of shape (n_points, n_muscles), m and m/s
    """
    params = dict(optimal_fiber_length=optimal_fiber_length, tendon_slack_length=tendon_slack_length,
                  pennation_angle_at_optimal=pennation_angle_at_optimal,
                  max_contraction_velocity=max_contraction_velocity)
    lmt, vmt = lengths, velocities
    if is_casadi(normalized_tendon_force) or is_casadi(activation):
        from ..backends import import_casadi

        ca = import_casadi()
        lmt, vmt = (x if is_casadi(x) else ca.DM(np.asarray(x, dtype=float)) for x in (lengths, velocities))

    def residual(g, ft, dft, a, l, v):
        return tendon_force_state_residual(ft, dft, a, l, v, curves=g.curves, fiber_damping=g.fiber_damping,
                                           **_subset(params, g.columns))

    return by_groups(groups, residual, normalized_tendon_force, normalized_tendon_force_derivative, activation,
                     lmt, vmt)


def activation_derivative(groups, activation, excitation):
    """da/dt per point and muscle, 1/s (NumPy or CasADi), each group with its own dynamics."""
    return by_groups(groups, lambda g, a, u: g.dynamics.derivative(a, u), activation, excitation)
