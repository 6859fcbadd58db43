"""Muscle forces and activation dynamics of a full-dynamics problem, from :mod:`myoforce.muscle`.

Nothing here is new physics, and no muscle model is assembled twice: the curve and activation
groups of :mod:`.muscle_model` (the muscle-redundancy problem's: De Groote et al. 2016 curves with
each muscle's constants, :class:`~myoforce.muscle.ActivationDynamicsDeGroote2016`, De Groote's
implicit tendon residual) are evaluated on CasADi symbols at one node (a row of shape
(1, n_muscles)); the problems map them over the mesh.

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
from ..muscle import MuscleCurves, rigid_tendon_fiber_kinematics
from .muscle_model import (activation_derivative, activation_groups, by_groups, degroote_curve_groups,
                           tendon_equilibrium_residual)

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

    @property
    def extras(self) -> dict[str, np.ndarray]:
        """The per-muscle constants under :class:`~myoforce.data.MuscleParameters`' extras keys (what
        :func:`~myoforce.optimal_control.muscle_model.degroote_curve_groups` and
        :func:`~myoforce.optimal_control.muscle_model.activation_groups` read)."""
        return {"activation_time_constant": self.activation_time_constant,
                "deactivation_time_constant": self.deactivation_time_constant,
                "tendon_strain_at_max_isometric_force": self.tendon_strain,
                "passive_fiber_strain_at_max_isometric_force": self.passive_strain,
                "active_force_width_scale": self.active_width_scale, "fiber_damping": self.fiber_damping}

    def fiber_parameters(self) -> dict[str, np.ndarray]:
        """The fiber and tendon lengths, pennation and velocity, as keyword arrays."""
        return dict(optimal_fiber_length=self.optimal_fiber_length, tendon_slack_length=self.tendon_slack_length,
                    pennation_angle_at_optimal=self.pennation_angle_at_optimal,
                    max_contraction_velocity=self.max_contraction_velocity)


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
    """The De Groote (2016) curves of muscle ``i`` with its constants (its :mod:`.muscle_model` group)."""
    for g in degroote_curve_groups(muscles):
        if i in g.columns:
            return g.curves
    raise IndexError(f"muscle index {i} out of range for {muscles.n_muscles} muscles")


def _row(ca, x, m):
    """A CasADi column (m, 1) or row as a row (1, m), the layout of :mod:`.muscle_model`."""
    return x.T if x.shape[0] == m and x.shape[1] == 1 and m != 1 else x


def rigid_tendon_force(muscles: MuscleSet, lengths, velocities, activations):
    """Musculotendon forces with a rigid tendon at full strength, N (CasADi column, n_muscles).

    ``lengths`` m, ``velocities`` m/s (lengthening positive), ``activations`` 1: CasADi columns.
    ``F = F_max (a f_L f_V + f_P + β ṽ_M) cos φ`` with the curves of each muscle's group.
    """
    ca = import_casadi()
    m = muscles.n_muscles
    fmax = np.asarray(muscles.max_isometric_force, dtype=float)
    params = muscles.fiber_parameters()

    def force(g, lmt, vmt, a):
        cols = list(g.columns)
        k = rigid_tendon_fiber_kinematics(lmt, vmt, **{key: v[cols] for key, v in params.items()})
        c = g.curves
        lm, vm = k.normalized_fiber_length, k.normalized_fiber_velocity
        fm = a * c.active_force_length(lm) * c.force_velocity(vm) + c.passive_force_length(lm) + g.fiber_damping * vm
        return ca.DM(fmax[cols][None, :]) * fm * k.cos_pennation_angle

    rows = by_groups(degroote_curve_groups(muscles), force, _row(ca, lengths, m), _row(ca, velocities, m),
                     _row(ca, activations, m))
    return rows.T


def elastic_tendon_residual(muscles: MuscleSet, lengths, velocities, activations, tendon_forces,
                            tendon_force_derivatives):
    """De Groote's implicit tendon dynamics ``f̃_T - F̃_M cos φ`` (CasADi column, n_muscles, 1).

    ``tendon_forces`` normalized (1), ``tendon_force_derivatives`` 1/s; the musculotendon force is
    ``F_max f̃_T`` (:func:`~myoforce.optimal_control.muscle_model.tendon_equilibrium_residual`).
    """
    ca = import_casadi()
    m = muscles.n_muscles
    r = tendon_equilibrium_residual(degroote_curve_groups(muscles), _row(ca, tendon_forces, m),
                                    _row(ca, tendon_force_derivatives, m), _row(ca, activations, m),
                                    _row(ca, lengths, m), _row(ca, velocities, m), **muscles.fiber_parameters())
    return r.T


def activation_rate(muscles: MuscleSet, activations, excitations):
    """da/dt (CasADi column, n_muscles, 1/s) of De Groote's smooth activation dynamics per muscle
    (:func:`~myoforce.optimal_control.muscle_model.activation_derivative`)."""
    ca = import_casadi()
    m = muscles.n_muscles
    return activation_derivative(activation_groups(muscles), _row(ca, activations, m), _row(ca, excitations, m)).T
