"""Musculotendon state from kinematics: rigid tendon, elastic-tendon equilibrium, time-stepping forms.

The fiber and the tendon are in series along the musculotendon path; the pennation is the
constant-thickness model of :mod:`myoforce.muscle.pennation` (l_M sin φ = w, l_MT = l_T + l_M cos φ),
so l_M = sqrt((l_MT - l_T)² + w²), cos φ = (l_MT - l_T) / l_M and, differentiating
l_M² = (l_MT - l_T)² + w², v_M = (v_MT - v_T) cos φ.

All functions broadcast NumPy arrays of shape ``(n_frames, n_muscles)`` against per-muscle
parameters of shape ``(n_muscles,)``; the rigid-tendon kinematics, fiber force and the
time-stepping forms also accept CasADi SX/MX (see :func:`myoforce.muscle._math.param`).

References
----------
.. [1] Zajac FE (1989). Muscle and tendon: properties, models, scaling, and application to
   biomechanics and motor control. Crit Rev Biomed Eng 17(4):359-411.
.. [2] De Groote F, Kinney AL, Rao AV, Fregly BJ (2016). Evaluation of direct collocation
   optimal control problem formulations for solving the muscle redundancy problem. Ann Biomed
   Eng 44(10):2922-2936. doi:10.1007/s10439-016-1591-9
.. [3] Millard M, Uchida T, Seth A, Delp SL (2013). Flexing computational muscle: modeling and
   simulation of musculotendon dynamics. J Biomech Eng 135(2):021005. doi:10.1115/1.4023390
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _math as m
from ..errors import ConvergenceWarning
from .pennation import (
    cos_pennation_angle,
    fiber_length_and_cosine,
    fiber_width,
    minimum_fiber_length,
)

__all__ = [
    "MuscleCurves",
    "FiberKinematics",
    "ElasticTendonEquilibrium",
    "parameter_arrays",
    "rigid_tendon_fiber_kinematics",
    "normalized_fiber_force",
    "elastic_tendon_fiber_kinematics",
    "elastic_tendon_equilibrium",
    "tendon_force_state_derivative",
    "tendon_force_state_residual",
    "fiber_length_state_derivative",
]

@dataclass(frozen=True)
class MuscleCurves:
    """The four normalized curves of one Hill-type model, passed to the functions of this module.

    Parameters
    ----------
    active_force_length : callable
        f_L(l̃_M), e.g. :class:`~.curves_degroote2016.FiberForceLengthActiveDeGroote2016`.
    passive_force_length : callable
        f_P(l̃_M).
    force_velocity : object
        ``force_velocity(ṽ_M, activation)`` -> f_V and ``force_velocity.inverse(f_V, activation)``
        -> ṽ_M (activation is ignored by activation-independent curves).
    tendon_force_length : object
        ``tendon_force_length(l̃_T)`` -> f_T, with ``.inverse`` and ``.derivative``.
    """

    active_force_length: Any
    passive_force_length: Any
    force_velocity: Any
    tendon_force_length: Any

    @classmethod
    def de_groote_2016(cls, **fields) -> "MuscleCurves":
        """The De Groote et al. (2016) set with OpenSim 4.6 DeGrooteFregly2016Muscle defaults.

        Keyword arguments replace whole curves (``tendon_force_length=TendonForceLengthDeGroote2016(
        strain_at_one_norm_force=0.06)``).
        """
        from . import curves_degroote2016 as c

        return cls._with_defaults(c.FiberForceLengthActiveDeGroote2016, c.FiberForceLengthPassiveDeGroote2016,
                                  c.FiberForceVelocityDeGroote2016, c.TendonForceLengthDeGroote2016, fields)

    @classmethod
    def thelen_2003(cls, **fields) -> "MuscleCurves":
        """The Thelen (2003) set with OpenSim 4.6 Thelen2003Muscle defaults."""
        from . import curves_thelen2003 as c

        return cls._with_defaults(c.FiberForceLengthActiveThelen2003, c.FiberForceLengthPassiveThelen2003,
                                  c.FiberForceVelocityThelen2003, c.TendonForceLengthThelen2003, fields)

    @classmethod
    def _with_defaults(cls, active, passive, velocity, tendon, fields) -> "MuscleCurves":
        """The four curve classes with their published defaults, some replaced by ``fields``."""
        curves = dict(active_force_length=active(), passive_force_length=passive(), force_velocity=velocity(),
                      tendon_force_length=tendon())
        curves.update(fields)
        return cls(**curves)

    @classmethod
    def from_opensim(cls, muscle) -> "MuscleCurves":
        """The curves of an OpenSim ``Thelen2003Muscle`` or ``DeGrooteFregly2016Muscle``, with its constants.

        gait2392, for example, sets KshapeActive 0.5, KshapePassive 4, Af 0.3, Flen 1.8 and
        FmaxTendonStrain 0.033 on every muscle, not OpenSim's defaults.

        Parameters
        ----------
        muscle : opensim.Muscle
            A muscle of a model (``model.getMuscles().get(i)``); it is down-cast here.

        Raises
        ------
        ModelError
            For other muscle classes, or a DeGrooteFregly2016Muscle with
            ``ignore_passive_fiber_force`` set.
        """
        from ..backends import import_opensim
        from ..errors import ModelError
        from .curves_degroote2016 import (
            FiberForceLengthActiveDeGroote2016, FiberForceLengthPassiveDeGroote2016,
            FiberForceVelocityDeGroote2016, TendonForceLengthDeGroote2016,
        )
        from .curves_thelen2003 import (
            FiberForceLengthActiveThelen2003, FiberForceLengthPassiveThelen2003,
            FiberForceVelocityThelen2003, TendonForceLengthThelen2003,
        )

        osim = import_opensim()
        name, cls_name = muscle.getName(), muscle.getConcreteClassName()
        if cls_name == "Thelen2003Muscle":
            t = osim.Thelen2003Muscle.safeDownCast(muscle)
            return cls(
                active_force_length=FiberForceLengthActiveThelen2003(kshape_active=t.get_KshapeActive()),
                passive_force_length=FiberForceLengthPassiveThelen2003(
                    kshape_passive=t.get_KshapePassive(), strain_at_one_norm_force=t.get_FmaxMuscleStrain()),
                force_velocity=FiberForceVelocityThelen2003(
                    af=t.get_Af(), flen=t.get_Flen(), fv_linear_extrap_threshold=t.get_fv_linear_extrap_threshold()),
                tendon_force_length=TendonForceLengthThelen2003(strain_at_one_norm_force=t.get_FmaxTendonStrain()),
            )
        if cls_name == "DeGrooteFregly2016Muscle":
            d = osim.DeGrooteFregly2016Muscle.safeDownCast(muscle)
            if d.get_ignore_passive_fiber_force():
                raise ModelError(f"muscle {name!r}: ignore_passive_fiber_force=true is not supported "
                                 f"(expected a passive force-length curve)")
            return cls(
                active_force_length=FiberForceLengthActiveDeGroote2016(width_scale=d.get_active_force_width_scale()),
                passive_force_length=FiberForceLengthPassiveDeGroote2016(
                    strain_at_one_norm_force=d.get_passive_fiber_strain_at_one_norm_force()),
                force_velocity=FiberForceVelocityDeGroote2016(),
                tendon_force_length=TendonForceLengthDeGroote2016(
                    strain_at_one_norm_force=d.get_tendon_strain_at_one_norm_force()),
            )
        raise ModelError(f"muscle {name!r} is a {cls_name}; MuscleCurves.from_opensim supports "
                         f"Thelen2003Muscle and DeGrooteFregly2016Muscle")


@dataclass(frozen=True, eq=False)
class FiberKinematics:
    """Fiber and tendon kinematics of each muscle at each frame.

    Attributes
    ----------
    fiber_length : ndarray of shape (n_frames, n_muscles), m
    fiber_velocity : ndarray of shape (n_frames, n_muscles), m/s
        Positive when lengthening.
    normalized_fiber_length : ndarray of shape (n_frames, n_muscles), 1
        ``fiber_length / optimal_fiber_length``.
    normalized_fiber_velocity : ndarray of shape (n_frames, n_muscles), 1
        ``fiber_velocity / (max_contraction_velocity * optimal_fiber_length)``.
    pennation_angle : ndarray of shape (n_frames, n_muscles), rad
    cos_pennation_angle : ndarray of shape (n_frames, n_muscles), 1
    tendon_length : ndarray of shape (n_frames, n_muscles), m
    tendon_velocity : ndarray of shape (n_frames, n_muscles), m/s

    With CasADi inputs the attributes are CasADi expressions of the input's shape.
    """

    fiber_length: Any
    fiber_velocity: Any
    normalized_fiber_length: Any
    normalized_fiber_velocity: Any
    pennation_angle: Any
    cos_pennation_angle: Any
    tendon_length: Any
    tendon_velocity: Any


def parameter_arrays(muscles) -> dict:
    """The keyword arguments of this module's functions from a :class:`~myoforce.data.MuscleParameters`.

    Returns
    -------
    dict
        ``optimal_fiber_length`` (m), ``tendon_slack_length`` (m),
        ``pennation_angle_at_optimal`` (rad), ``max_contraction_velocity`` (optimal fiber
        lengths per second), each an ndarray of shape (n_muscles,).
    """
    return {
        "optimal_fiber_length": np.asarray(muscles.optimal_fiber_length, dtype=float),
        "tendon_slack_length": np.asarray(muscles.tendon_slack_length, dtype=float),
        "pennation_angle_at_optimal": np.asarray(muscles.pennation_angle_at_optimal, dtype=float),
        "max_contraction_velocity": np.asarray(muscles.max_contraction_velocity, dtype=float),
    }


def _check_rigid_inputs(lmt, lopt, lts):
    if m.is_symbolic(lmt, lopt, lts):
        return
    if np.any(~np.isfinite(lmt)):
        raise ValueError("musculotendon_length must be finite (found NaN or inf)")
    if np.any(np.asarray(lopt) <= 0):
        raise ValueError(f"optimal_fiber_length must be > 0, got {np.asarray(lopt)}")
    if np.any(np.asarray(lts) < 0):
        raise ValueError(f"tendon_slack_length must be >= 0, got {np.asarray(lts)}")


def rigid_tendon_fiber_kinematics(musculotendon_length, musculotendon_velocity, *,
                                  optimal_fiber_length, tendon_slack_length,
                                  pennation_angle_at_optimal, max_contraction_velocity,
                                  maximum_pennation_angle=None) -> FiberKinematics:
    """Fiber length and velocity with an inextensible tendon (l_T = l_TS, v_T = 0).

    l_M = sqrt((l_MT - l_TS)² + (l_opt sin φ₀)²), cos φ = (l_MT - l_TS) / l_M,
    v_M = v_MT cos φ.

    Parameters
    ----------
    musculotendon_length : array_like of shape (n_frames, n_muscles), m
    musculotendon_velocity : array_like of shape (n_frames, n_muscles), m/s
        Lengthening speed of the musculotendon path.
    optimal_fiber_length : array_like of shape (n_muscles,), m
    tendon_slack_length : array_like of shape (n_muscles,), m
    pennation_angle_at_optimal : array_like of shape (n_muscles,), rad
    max_contraction_velocity : array_like of shape (n_muscles,), optimal fiber lengths per second
    maximum_pennation_angle : float, array_like of shape (n_muscles,) or None, rad
        If given, the fiber length along the tendon is clamped so that the fiber is never shorter
        than :func:`~myoforce.muscle.pennation.minimum_fiber_length` (OpenSim's
        MuscleFixedWidthPennationModel clamp; use ``OPENSIM_MAXIMUM_PENNATION_ANGLE`` to
        reproduce Thelen2003Muscle). The default ``None`` applies no clamp (smooth, for CasADi;
        the optimal fiber and tendon slack lengths may then be CasADi expressions too).

    Returns
    -------
    FiberKinematics
        All fields of shape (n_frames, n_muscles).

    Notes
    -----
    A path shorter than the tendon slack length gives ``cos φ <= 0`` without a clamp: the
    rigid-tendon model has no meaningful fiber state there.
    """
    lmt = m.asarray(musculotendon_length)
    vmt = m.asarray(musculotendon_velocity)
    _check_rigid_inputs(lmt, optimal_fiber_length, tendon_slack_length)
    lopt = m.param(optimal_fiber_length, lmt)
    lts = m.param(tendon_slack_length, lmt)
    width = fiber_width(optimal_fiber_length, pennation_angle_at_optimal, lmt)
    vmax = m.param(max_contraction_velocity, lmt)
    along = lmt - lts
    if maximum_pennation_angle is None:
        lm, cos_phi = fiber_length_and_cosine(along, width)
    else:  # OpenSim's MuscleFixedWidthPennationModel::calcFiberLength: the minimum length below its projection
        lmin = minimum_fiber_length(optimal_fiber_length, pennation_angle_at_optimal, maximum_pennation_angle)
        along_min = m.param(lmin * np.cos(maximum_pennation_angle), lmt)
        clamped = along < along_min
        along = m.fmax(along, along_min)
        lm, cos_phi = fiber_length_and_cosine(along, width)
        lm = m.where(clamped, 0.0 * lm + m.param(lmin, lmt), lm)
        cos_phi = along / lm
    vm = vmt * cos_phi
    return FiberKinematics(
        fiber_length=lm,
        fiber_velocity=vm,
        normalized_fiber_length=lm / lopt,
        normalized_fiber_velocity=vm / (vmax * lopt),
        pennation_angle=m.arcsin(width / lm),
        cos_pennation_angle=cos_phi,
        tendon_length=0.0 * lmt + lts,
        tendon_velocity=0.0 * vmt,
    )


# ------------------------------------------------------------------------------ elastic tendon

def normalized_fiber_force(activation, normalized_fiber_length, normalized_fiber_velocity, *,
                           curves: MuscleCurves, fiber_damping=0.0):
    """Fiber force along the fiber divided by the maximum isometric force.

    F̃_M = a f_L(l̃_M) f_V(ṽ_M) + f_P(l̃_M) + B ṽ_M (B = ``fiber_damping``, OpenSim's
    DeGrooteFregly2016Muscle ``fiber_damping``).

    Parameters
    ----------
    activation : array_like or CasADi, 1
    normalized_fiber_length : array_like or CasADi, 1
    normalized_fiber_velocity : array_like or CasADi, 1
    curves : MuscleCurves
    fiber_damping : float or array_like of shape (n_muscles,), 1

    Returns
    -------
    ndarray or CasADi expression of the broadcast shape, 1
    """
    a = m.asarray(activation)
    l = m.asarray(normalized_fiber_length)
    v = m.asarray(normalized_fiber_velocity)
    damping = m.param(fiber_damping, v)
    return (a * curves.active_force_length(l) * curves.force_velocity(v, a)
            + curves.passive_force_length(l) + damping * v)


def _params(like, optimal_fiber_length, tendon_slack_length, pennation_angle_at_optimal,
            max_contraction_velocity):
    symbolic_lopt = m.is_symbolic(optimal_fiber_length)  # calibrated l_opt: a CasADi row like ``like``
    return (m.param(optimal_fiber_length, like), m.param(tendon_slack_length, like),
            m.param(fiber_width(optimal_fiber_length, pennation_angle_at_optimal,
                                like if symbolic_lopt else None), like),
            m.param(max_contraction_velocity, like))


def _fiber_from_tendon_force(ft, lmt, optimal_fiber_length, tendon_slack_length, pennation_angle_at_optimal,
                             max_contraction_velocity, curves):
    """The fiber held by a tendon of normalized force ``ft``: l̃_T = f_T⁻¹(f̃_T), l_T = l_TS l̃_T and
    l_M, cos φ from the fiber length along the tendon l_MT - l_T.

    Returns (l_opt, l_TS, w, v_max, l̃_T, l_T, l_M, cos φ), the parameters shaped like the inputs."""
    lopt, lts, width, vmax = _params(ft if m.is_symbolic(ft) else lmt, optimal_fiber_length,
                                     tendon_slack_length, pennation_angle_at_optimal, max_contraction_velocity)
    lt_norm = curves.tendon_force_length.inverse(ft)
    lt = lts * lt_norm
    lm, cos_phi = fiber_length_and_cosine(lmt - lt, width)
    return lopt, lts, width, vmax, lt_norm, lt, lm, cos_phi


def elastic_tendon_fiber_kinematics(normalized_tendon_force, musculotendon_length,
                                    musculotendon_velocity, normalized_tendon_force_derivative=0.0, *,
                                    optimal_fiber_length, tendon_slack_length,
                                    pennation_angle_at_optimal, max_contraction_velocity,
                                    curves: MuscleCurves) -> FiberKinematics:
    """Fiber kinematics implied by a normalized tendon force and its time derivative.

    l̃_T = f_T⁻¹(f̃_T), l_T = l_TS l̃_T, l_M = sqrt((l_MT - l_T)² + w²);
    v_T = l_TS (df̃_T/dt) / f_T'(l̃_T), v_M = (v_MT - v_T) cos φ.
    This is the kinematics of De Groote et al. (2016)'s formulation with tendon force as the
    state (OpenSim's DeGrooteFregly2016Muscle in implicit mode).

    Parameters
    ----------
    normalized_tendon_force : array_like or CasADi of shape (n_frames, n_muscles), 1
    musculotendon_length : array_like or CasADi of shape (n_frames, n_muscles), m
    musculotendon_velocity : array_like or CasADi of shape (n_frames, n_muscles), m/s
    normalized_tendon_force_derivative : array_like or CasADi, 1/s, default 0
    optimal_fiber_length, tendon_slack_length : array_like of shape (n_muscles,), m
    pennation_angle_at_optimal : array_like of shape (n_muscles,), rad
    max_contraction_velocity : array_like of shape (n_muscles,), optimal fiber lengths per second
    curves : MuscleCurves

    Returns
    -------
    FiberKinematics
    """
    ft = m.asarray(normalized_tendon_force)
    lmt = m.asarray(musculotendon_length)
    vmt = m.asarray(musculotendon_velocity)
    dft = m.asarray(normalized_tendon_force_derivative)
    lopt, lts, width, vmax, lt_norm, lt, lm, cos_phi = _fiber_from_tendon_force(
        ft, lmt, optimal_fiber_length, tendon_slack_length, pennation_angle_at_optimal, max_contraction_velocity,
        curves)
    tendon = curves.tendon_force_length
    if not m.is_symbolic(dft) and np.all(dft == 0.0):
        vt = 0.0 * lt  # also at a slack tendon, whose stiffness (Thelen 2003) is zero
    else:
        vt = lts * dft / tendon.derivative(lt_norm)
    vm = (vmt - vt) * cos_phi
    return FiberKinematics(
        fiber_length=lm, fiber_velocity=vm, normalized_fiber_length=lm / lopt,
        normalized_fiber_velocity=vm / (vmax * lopt), pennation_angle=m.arcsin(width / lm),
        cos_pennation_angle=cos_phi, tendon_length=lt, tendon_velocity=vt,
    )


def tendon_force_state_residual(normalized_tendon_force, normalized_tendon_force_derivative,
                                activation, musculotendon_length, musculotendon_velocity, *,
                                optimal_fiber_length, tendon_slack_length,
                                pennation_angle_at_optimal, max_contraction_velocity,
                                curves: MuscleCurves, fiber_damping=0.0):
    """Implicit tendon dynamics with normalized tendon force as state: the equilibrium residual.

    r = f̃_T - F̃_M cos φ, with the fiber state from :func:`elastic_tendon_fiber_kinematics`
    and F̃_M from :func:`normalized_fiber_force`. r = 0 is the path constraint of De Groote et
    al. (2016)'s formulation 3; it equals OpenSim 4.6's
    ``DeGrooteFregly2016Muscle::calcEquilibriumResidual`` (which is normalized as well).

    Returns
    -------
    ndarray or CasADi expression of shape (n_frames, n_muscles), 1 (normalized by F_max)
    """
    k = elastic_tendon_fiber_kinematics(
        normalized_tendon_force, musculotendon_length, musculotendon_velocity,
        normalized_tendon_force_derivative, optimal_fiber_length=optimal_fiber_length,
        tendon_slack_length=tendon_slack_length, pennation_angle_at_optimal=pennation_angle_at_optimal,
        max_contraction_velocity=max_contraction_velocity, curves=curves)
    fm = normalized_fiber_force(activation, k.normalized_fiber_length, k.normalized_fiber_velocity,
                                curves=curves, fiber_damping=fiber_damping)
    return m.asarray(normalized_tendon_force) - fm * k.cos_pennation_angle


def tendon_force_state_derivative(normalized_tendon_force, activation, musculotendon_length,
                                  musculotendon_velocity, *, optimal_fiber_length,
                                  tendon_slack_length, pennation_angle_at_optimal,
                                  max_contraction_velocity, curves: MuscleCurves):
    """Explicit tendon dynamics with normalized tendon force as state: d f̃_T / dt.

    From f̃_T: l̃_T = f_T⁻¹(f̃_T), the fiber geometry, f_V = (f̃_T / cos φ - f_P) / (a f_L),
    ṽ_M = f_V⁻¹(f_V), v_T = v_MT - v_M / cos φ and d f̃_T/dt = f_T'(l̃_T) v_T / l_TS
    (De Groote et al. 2016, formulation 1; OpenSim's DeGrooteFregly2016Muscle in explicit mode,
    which likewise has no fiber damping in this form).

    Activation and f_L must be > 0 (the force-velocity inversion divides by a f_L).

    Returns
    -------
    ndarray or CasADi expression of shape (n_frames, n_muscles), 1/s
    """
    ft = m.asarray(normalized_tendon_force)
    a = m.asarray(activation)
    lmt = m.asarray(musculotendon_length)
    vmt = m.asarray(musculotendon_velocity)
    lopt, lts, _w, vmax, lt_norm, _lt, lm, cos_phi = _fiber_from_tendon_force(
        ft, lmt, optimal_fiber_length, tendon_slack_length, pennation_angle_at_optimal, max_contraction_velocity,
        curves)
    tendon = curves.tendon_force_length
    l_norm = lm / lopt
    fv = (ft / cos_phi - curves.passive_force_length(l_norm)) / (a * curves.active_force_length(l_norm))
    vm = curves.force_velocity.inverse(fv, a) * vmax * lopt
    vt = vmt - vm / cos_phi
    return tendon.derivative(lt_norm) * vt / lts


def fiber_length_state_derivative(fiber_length, activation, musculotendon_length, *,
                                  optimal_fiber_length, tendon_slack_length,
                                  pennation_angle_at_optimal, max_contraction_velocity,
                                  curves: MuscleCurves):
    """Explicit tendon dynamics with fiber length as state: d l_M / dt, m/s.

    cos φ = sqrt(1 - (w / l_M)²), l_T = l_MT - l_M cos φ, f̃_T = f_T(l_T / l_TS),
    f_V = (f̃_T / cos φ - f_P) / (a f_L), d l_M/dt = f_V⁻¹(f_V) v_max l_opt. This is the state
    equation of OpenSim's Thelen2003Muscle (with :meth:`MuscleCurves.thelen_2003`) and of
    Millard et al. (2013)'s equilibrium models in general.

    Activation and f_L must be > 0.

    Parameters
    ----------
    fiber_length : array_like or CasADi of shape (n_frames, n_muscles), m
    activation : array_like or CasADi, 1
    musculotendon_length : array_like or CasADi of shape (n_frames, n_muscles), m

    Returns
    -------
    ndarray or CasADi expression of shape (n_frames, n_muscles), m/s
    """
    lm = m.asarray(fiber_length)
    a = m.asarray(activation)
    lmt = m.asarray(musculotendon_length)
    lopt, lts, width, vmax = _params(lm if m.is_symbolic(lm) else lmt, optimal_fiber_length,
                                     tendon_slack_length, pennation_angle_at_optimal,
                                     max_contraction_velocity)
    cos_phi = cos_pennation_angle(lm, width)
    lt = lmt - lm * cos_phi
    ft = curves.tendon_force_length(lt / lts)
    l_norm = lm / lopt
    fv = (ft / cos_phi - curves.passive_force_length(l_norm)) / (a * curves.active_force_length(l_norm))
    return curves.force_velocity.inverse(fv, a) * vmax * lopt


@dataclass(frozen=True, eq=False)
class ElasticTendonEquilibrium:
    """Result of :func:`elastic_tendon_equilibrium`.

    Attributes
    ----------
    normalized_tendon_force : ndarray of shape (n_frames, n_muscles), 1
    tendon_force : ndarray of shape (n_frames, n_muscles), N
    fiber : FiberKinematics
        The fiber state at equilibrium.
    residual : ndarray of shape (n_frames, n_muscles), 1
        f̃_T - F̃_M cos φ at the solution (normalized by F_max).
    converged : ndarray of bool of shape (n_frames, n_muscles)
        False where the residual has the same sign at both ends of the search interval (no
        equilibrium there; the value is the end of the interval the bisection ran into).
    """

    normalized_tendon_force: np.ndarray
    tendon_force: np.ndarray
    fiber: FiberKinematics
    residual: np.ndarray
    converged: np.ndarray


def elastic_tendon_equilibrium(activation, musculotendon_length, musculotendon_velocity=0.0, *,
                               max_isometric_force, optimal_fiber_length, tendon_slack_length,
                               pennation_angle_at_optimal, max_contraction_velocity,
                               curves: MuscleCurves | None = None, fiber_damping=0.0,
                               normalized_tendon_force_bounds=(0.0, 5.0), tolerance=1e-12,
                               max_iterations=100) -> ElasticTendonEquilibrium:
    """Tendon force in equilibrium with the fiber, vectorized over frames x muscles (NumPy).

    Solves f̃_T = F̃_M cos φ for the normalized tendon force by bisection on
    ``normalized_tendon_force_bounds``, with the tendon velocity set to zero (the fiber takes
    the whole musculotendon velocity) — the same residual, interval and sign rule as OpenSim's
    ``DeGrooteFregly2016Muscle::computeInitialFiberEquilibrium``.

    Parameters
    ----------
    activation : array_like of shape (n_frames, n_muscles), 1
    musculotendon_length : array_like of shape (n_frames, n_muscles), m
    musculotendon_velocity : array_like of shape (n_frames, n_muscles), m/s, default 0
    max_isometric_force : array_like of shape (n_muscles,), N
    optimal_fiber_length, tendon_slack_length : array_like of shape (n_muscles,), m
    pennation_angle_at_optimal : array_like of shape (n_muscles,), rad
    max_contraction_velocity : array_like of shape (n_muscles,), optimal fiber lengths per second
    curves : MuscleCurves, default ``MuscleCurves.de_groote_2016()``
    fiber_damping : float or array_like of shape (n_muscles,), 1, default 0
    normalized_tendon_force_bounds : (float, float), default (0, 5)
        The search interval (OpenSim's bounds on the normalized tendon force state).
    tolerance : float, default 1e-12
        Width of the final interval in normalized force.
    max_iterations : int, default 100

    Returns
    -------
    ElasticTendonEquilibrium

    Warns
    -----
    ConvergenceWarning
        If some elements have no sign change of the residual on the interval.
    """
    curves = MuscleCurves.de_groote_2016() if curves is None else curves
    lo_bound, hi_bound = (float(b) for b in normalized_tendon_force_bounds)
    if not hi_bound > lo_bound:
        raise ValueError(f"normalized_tendon_force_bounds must be increasing, got {normalized_tendon_force_bounds}")
    if not tolerance > 0:
        raise ValueError(f"tolerance must be > 0, got {tolerance}")
    a = np.asarray(activation, dtype=float)
    lmt = np.asarray(musculotendon_length, dtype=float)
    vmt = np.asarray(musculotendon_velocity, dtype=float)
    shape = np.broadcast_shapes(a.shape, lmt.shape, vmt.shape, np.shape(max_isometric_force),
                                np.shape(optimal_fiber_length))
    a, lmt, vmt = (np.broadcast_to(x, shape) for x in (a, lmt, vmt))
    for name, x in (("activation", a), ("musculotendon_length", lmt), ("musculotendon_velocity", vmt)):
        if not np.all(np.isfinite(x)):
            raise ValueError(f"{name} must be finite (found NaN or inf)")
    kw = dict(optimal_fiber_length=optimal_fiber_length, tendon_slack_length=tendon_slack_length,
              pennation_angle_at_optimal=pennation_angle_at_optimal,
              max_contraction_velocity=max_contraction_velocity, curves=curves)

    def residual(ft):
        return tendon_force_state_residual(ft, 0.0, a, lmt, vmt, fiber_damping=fiber_damping, **kw)

    left = np.full(shape, lo_bound)
    right = np.full(shape, hi_bound)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        r_left = residual(left)
        r_right = residual(right)
        converged = np.isfinite(r_left) & np.isfinite(r_right) & (np.sign(r_left) != np.sign(r_right))
        for _ in range(max_iterations):
            if np.all(right - left < tolerance):
                break
            mid = 0.5 * (left + right)
            r_mid = residual(mid)
            same = np.sign(r_mid) == np.sign(r_left)
            left = np.where(same, mid, left)
            r_left = np.where(same, r_mid, r_left)
            right = np.where(same, right, mid)
        ft = 0.5 * (left + right)
        fiber = elastic_tendon_fiber_kinematics(ft, lmt, vmt, 0.0, **kw)
        res = residual(ft)
    if not np.all(converged):
        warnings.warn(
            f"elastic_tendon_equilibrium: {np.count_nonzero(~converged)} of {converged.size} "
            f"elements have no equilibrium with normalized tendon force in "
            f"[{lo_bound}, {hi_bound}] (see .converged)", ConvergenceWarning, stacklevel=2)
    return ElasticTendonEquilibrium(
        normalized_tendon_force=ft, tendon_force=ft * np.asarray(max_isometric_force, dtype=float),
        fiber=fiber, residual=res, converged=converged)
