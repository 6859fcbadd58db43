"""Muscle forces and activation dynamics of a full-dynamics problem, from :mod:`myoforce.muscle`.

Nothing here is new physics. Per muscle, the De Groote et al. (2016) curves
(:mod:`myoforce.muscle.curves_degroote2016`) with the muscle's own constants, the constant-width
pennation geometry and the rigid or elastic tendon of :mod:`myoforce.muscle.tendon`, and the smooth
activation dynamics :class:`~myoforce.muscle.ActivationDynamicsDeGroote2016` are evaluated on CasADi
symbols at one node; the problems map them over the mesh.

* rigid tendon: ``F = s F_max (a f_L(l̃_M) f_V(ṽ_M) + f_P(l̃_M) + β ṽ_M) cos φ`` along the tendon,
  with the fiber kinematics of :func:`~myoforce.muscle.rigid_tendon_fiber_kinematics`;
* elastic tendon (De Groote et al. 2016, formulation with the normalized tendon force ``f̃_T`` as
  state and its derivative as control): ``F = s F_max f̃_T`` and the path constraint
  ``f̃_T - F̃_M cos φ = 0`` of :func:`~myoforce.muscle.tendon_force_state_residual`;
* ``s`` is the muscle's strength (maximum isometric force) scale factor, a parameter of the problem.

:class:`MuscleSet` holds the per-muscle numbers as plain arrays (it pickles to the CasADi worker);
:func:`muscle_set` builds it from :class:`~myoforce.data.MuscleParameters`.

References
----------
De Groote F, Kinney AL, Rao AV, Fregly BJ (2016). Evaluation of direct collocation optimal control
problem formulations for solving the muscle redundancy problem. Ann Biomed Eng 44:2922-2936.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..backends import import_casadi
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

__all__ = ["MuscleSet", "muscle_set", "muscle_curves", "rigid_tendon_force", "elastic_tendon_residual",
           "activation_rate", "TENDONS"]

#: Tendon models of :func:`muscle_set`'s problems.
TENDONS = ("rigid", "elastic")


@dataclass(frozen=True)
class MuscleSet:
    """Per-muscle numbers of the De Groote (2016) muscle model, as arrays of shape (n_muscles,).

    Attributes
    ----------
    names : tuple of str
    max_isometric_force : N
    optimal_fiber_length, tendon_slack_length : m
    pennation_angle_at_optimal : rad
    max_contraction_velocity : optimal fiber lengths per second
    activation_time_constant, deactivation_time_constant : s
    minimum_activation : 1
        Lower bound of activations and excitations.
    tendon_strain : 1
        Tendon strain at one normalized force (elastic tendon).
    passive_strain : 1
        Passive fiber strain at one normalized force.
    active_width_scale : 1
    fiber_damping : 1
    """

    names: tuple[str, ...]
    max_isometric_force: np.ndarray
    optimal_fiber_length: np.ndarray
    tendon_slack_length: np.ndarray
    pennation_angle_at_optimal: np.ndarray
    max_contraction_velocity: np.ndarray
    activation_time_constant: np.ndarray
    deactivation_time_constant: np.ndarray
    minimum_activation: np.ndarray
    tendon_strain: np.ndarray
    passive_strain: np.ndarray
    active_width_scale: np.ndarray
    fiber_damping: np.ndarray

    @property
    def n_muscles(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        return self.names.index(name)


def _extra(parameters, key: str, default: float) -> np.ndarray:
    n = parameters.n_muscles
    v = np.asarray(parameters.extras[key], dtype=float) if key in parameters.extras else np.full(n, np.nan)
    return np.where(np.isfinite(v), v, default)


def muscle_set(parameters, *, fiber_damping: float | None = None) -> MuscleSet:
    """The :class:`MuscleSet` of a model's :class:`~myoforce.data.MuscleParameters`.

    Constants come from the muscles' extras where the model has them (a Thelen2003Muscle's
    activation time constants, tendon strain ``FmaxTendonStrain``, passive strain
    ``FmaxMuscleStrain`` and minimum activation; a DeGrooteFregly2016Muscle's own), otherwise the
    OpenSim 4.6 DeGrooteFregly2016Muscle defaults: 0.015/0.060 s, 0.049, 0.6, width scale 1,
    fiber damping 0, minimum activation 0.01.

    Parameters
    ----------
    parameters : MuscleParameters
    fiber_damping : float, optional
        Replaces every muscle's fiber damping.
    """
    n = parameters.n_muscles
    damping = _extra(parameters, "fiber_damping", 0.0) if fiber_damping is None else np.full(n, float(fiber_damping))
    return MuscleSet(
        tuple(parameters.names), np.asarray(parameters.max_isometric_force, dtype=float),
        np.asarray(parameters.optimal_fiber_length, dtype=float), np.asarray(parameters.tendon_slack_length, dtype=float),
        np.asarray(parameters.pennation_angle_at_optimal, dtype=float),
        np.asarray(parameters.max_contraction_velocity, dtype=float),
        _extra(parameters, "activation_time_constant", 0.015), _extra(parameters, "deactivation_time_constant", 0.060),
        _extra(parameters, "minimum_activation", 0.01),
        _extra(parameters, "tendon_strain_at_max_isometric_force", 0.049),
        _extra(parameters, "passive_fiber_strain_at_max_isometric_force", 0.6),
        _extra(parameters, "active_force_width_scale", 1.0), damping,
    )


def muscle_curves(muscles: MuscleSet, i: int) -> MuscleCurves:
    """The De Groote (2016) curves of muscle ``i`` with its constants."""
    return MuscleCurves(
        active_force_length=FiberForceLengthActiveDeGroote2016(width_scale=float(muscles.active_width_scale[i])),
        passive_force_length=FiberForceLengthPassiveDeGroote2016(strain_at_one_norm_force=float(muscles.passive_strain[i])),
        force_velocity=FiberForceVelocityDeGroote2016(),
        tendon_force_length=TendonForceLengthDeGroote2016(strain_at_one_norm_force=float(muscles.tendon_strain[i])),
    )


def _params(muscles: MuscleSet, i: int) -> dict:
    return dict(optimal_fiber_length=float(muscles.optimal_fiber_length[i]),
                tendon_slack_length=float(muscles.tendon_slack_length[i]),
                pennation_angle_at_optimal=float(muscles.pennation_angle_at_optimal[i]),
                max_contraction_velocity=float(muscles.max_contraction_velocity[i]))


def rigid_tendon_force(muscles: MuscleSet, lengths, velocities, activations):
    """Musculotendon forces with a rigid tendon at full strength, N (CasADi column, n_muscles).

    ``lengths`` m, ``velocities`` m/s (lengthening positive), ``activations`` 1: CasADi columns.
    """
    ca = import_casadi()
    rows = []
    for i in range(muscles.n_muscles):
        c = muscle_curves(muscles, i)
        k = rigid_tendon_fiber_kinematics(lengths[i], velocities[i], **_params(muscles, i))
        lm, vm = k.normalized_fiber_length, k.normalized_fiber_velocity
        fm = activations[i] * c.active_force_length(lm) * c.force_velocity(vm) + c.passive_force_length(lm) \
            + float(muscles.fiber_damping[i]) * vm
        rows.append(float(muscles.max_isometric_force[i]) * fm * k.cos_pennation_angle)
    return ca.vertcat(*rows)


def elastic_tendon_residual(muscles: MuscleSet, lengths, velocities, activations, tendon_forces,
                            tendon_force_derivatives):
    """De Groote's implicit tendon dynamics ``f̃_T - F̃_M cos φ`` (CasADi column, n_muscles, 1).

    ``tendon_forces`` normalized (1), ``tendon_force_derivatives`` 1/s; the musculotendon force is
    ``F_max f̃_T``.
    """
    ca = import_casadi()
    rows = []
    for i in range(muscles.n_muscles):
        rows.append(tendon_force_state_residual(
            tendon_forces[i], tendon_force_derivatives[i], activations[i], lengths[i], velocities[i],
            curves=muscle_curves(muscles, i), fiber_damping=float(muscles.fiber_damping[i]), **_params(muscles, i)))
    return ca.vertcat(*rows)


def activation_rate(muscles: MuscleSet, activations, excitations):
    """da/dt (CasADi column, n_muscles, 1/s) of De Groote's smooth activation dynamics per muscle."""
    ca = import_casadi()
    rows = []
    for i in range(muscles.n_muscles):
        dyn = ActivationDynamicsDeGroote2016(activation_time_constant=float(muscles.activation_time_constant[i]),
                                             deactivation_time_constant=float(muscles.deactivation_time_constant[i]))
        rows.append(dyn.derivative(activations[i], excitations[i]))
    return ca.vertcat(*rows)
