"""OpenSim's static optimization formulation, reproduced without OpenSim in the loop.

OpenSim 4.6 ``StaticOptimization`` (``use_muscle_physiology = true``) solves per frame

    minimize  sum_i a_i**p + sum_r |c_r|**p
    s.t.      the model's accelerations equal the target accelerations,
              min_control <= a_i, c_r <= max_control,

with each muscle's force ``a_i * F0_i`` where ``F0_i = Muscle::calcInextensibleTendonActiveFiberForce
(s, 1.0) = F_max f_L(l̃_M) f_V(ṽ_M) cos(phi)``: the *active* fiber force along the tendon at full
activation, with fiber length and velocity of an inextensible tendon (no passive force; see
``StaticOptimizationTarget::prepareToOptimize`` and ``computeAcceleration``, which overrides each
actuator's force by ``a * F0``). With a non-singular mass matrix the acceleration constraint is
equivalent to equality of the muscle + actuator generalized forces with the inverse-dynamics
generalized forces computed from the same kinematics and external loads, which is what this solver
imposes. For p = 2 every frame is a strictly convex QP, solved for all frames at once
(:mod:`myoforce.solvers._qp`).

We checked the equivalence on gait2392 subject01 (126 frames x 92 muscles): ``F/a`` from
OpenSim's force and activation outputs equals ``F_max f_L f_V cos(phi)`` of this module to machine
precision when the kinematics are OpenSim's own filtered coordinates (docs/solvers.md).

Muscle classes: ``Thelen2003Muscle`` (:func:`thelen_rigid_tendon_forces`) and
``Millard2012EquilibriumMuscle`` (:func:`millard_rigid_tendon_forces`), dispatched per muscle on
``MuscleParameters.muscle_class``, so models that mix the two work. For Millard muscles OpenSim 4.6
``Millard2012EquilibriumMuscle::calcActiveFiberForceAlongTendon`` computes the cosine of the
pennation angle from the *normalized* fiber length (``calcPennationAngle(lceN)``, i.e.
``asin(l_opt sin(phi0) / l̃_M)`` with a length in metres divided by a dimensionless number): for
pennated muscles F0 is therefore larger than ``F_max f_L f_V cos(phi)`` (e.g. by 9 % at
``phi0 = 0.4`` rad). We reproduce that, since the aim is OpenSim's answer; the passive force (used
only with ``include_passive``) takes the true ``cos(phi)``.

References
----------
Anderson FC, Pandy MG (2001). Static and dynamic optimization solutions for gait are practically
equivalent. J Biomech 34:153-161.
Thelen DG (2003). Adjustment of muscle mechanics model parameters to simulate dynamic contractions
in older adults. J Biomech Eng 125:70-77.
Millard M, Uchida T, Seth A, Delp SL (2013). Flexing computational muscle: modeling and simulation of
musculotendon dynamics. J Biomech Eng 135:021005.
OpenSim 4.6 source: ``Millard2012EquilibriumMuscle.cpp`` (extendFinalizeFromProperties,
calcInextensibleTendonActiveFiberForce, calcActiveFiberForceAlongTendon),
``MuscleFixedWidthPennationModel.cpp``, ``StaticOptimizationTarget.cpp``.
"""

from __future__ import annotations

import math
import time as _time

import numpy as np

from ..errors import SolverError
from . import _qp
from .problem import MuscleProblem, PreparedProblem
from .static_optimization import (
    _check_exponent,
    _check_problem,
    _Solver,
    actuator_bounds,
    assemble_solution,
    build_system,
    solve_box_qp,
)

__all__ = ["OpenSimStaticOptimization", "rigid_tendon_forces", "thelen_rigid_tendon_forces",
           "millard_rigid_tendon_forces", "OPENSIM_THELEN_DEFAULTS", "OPENSIM_MILLARD_DEFAULTS"]

#: OpenSim 4.6 Thelen2003Muscle property defaults used when MuscleParameters.extras lacks them.
OPENSIM_THELEN_DEFAULTS = {
    "active_force_length_shape_factor": 0.45,
    "passive_force_length_shape_factor": 5.0,
    "passive_fiber_strain_at_max_isometric_force": 0.6,
    "force_velocity_shape_factor": 0.25,
    "max_lengthening_force_normalized": 1.4,
    "minimum_activation": 0.01,
}
#: OpenSim 4.6 Millard2012EquilibriumMuscle property defaults (curve properties: the defaults of
#: ActiveForceLengthCurve and ForceVelocityCurve) used when MuscleParameters.extras lacks them.
OPENSIM_MILLARD_DEFAULTS = {
    "min_norm_active_fiber_length": 0.4441,
    "transition_norm_fiber_length": 0.73,
    "max_norm_active_fiber_length": 1.8123,
    "shallow_ascending_slope": 0.8616,
    "active_force_length_minimum_value": 0.1,
    "concentric_slope_at_vmax": 0.0,
    "concentric_slope_near_vmax": 0.25,
    "isometric_slope": 5.0,
    "eccentric_slope_at_vmax": 0.0,
    "eccentric_slope_near_vmax": 0.15,
    "max_eccentric_velocity_force_multiplier": 1.4,
    "concentric_curviness": 0.6,
    "eccentric_curviness": 0.9,
    "passive_fiber_strain_at_zero_force": 0.0,
    "passive_fiber_strain_at_max_isometric_force": 0.7,
    "fiber_damping": 0.1,
    "ignore_tendon_compliance": 0.0,
    "maximum_pennation_angle": math.acos(0.1),
    "minimum_activation": 0.01,
}
_THELEN_CLASSES = ("Thelen2003Muscle", "")
_MILLARD_CLASSES = ("Millard2012EquilibriumMuscle",)
_SUPPORTED_CLASSES = _THELEN_CLASSES + _MILLARD_CLASSES
#: OpenSim's Millard2012EquilibriumMuscle switches to the undamped model below this fiber damping.
_MIN_NONZERO_DAMPING = 0.001
_SIGNIFICANT_REAL = np.finfo(float).eps ** 0.875  # SimTK::SignificantReal


def _extra(muscles, key, defaults=OPENSIM_THELEN_DEFAULTS):
    default = defaults[key]
    if key in muscles.extras:
        v = np.array(muscles.extras[key], dtype=float)
        return np.where(np.isfinite(v), v, default)
    return np.full(muscles.n_muscles, default)


def thelen_rigid_tendon_forces(muscles, lengths, velocities, *, use_muscle_physiology=True):
    """Per-frame active force at full activation and passive force, inextensible tendon.

    Parameters
    ----------
    muscles : MuscleParameters
        Thelen2003Muscle parameters (``extras`` may carry the Thelen shape factors; OpenSim 4.6
        defaults otherwise, :data:`OPENSIM_THELEN_DEFAULTS`).
    lengths : ndarray of shape (n_frames, n_muscles), m
    velocities : ndarray of shape (n_frames, n_muscles), m/s (lengthening positive)
    use_muscle_physiology : bool
        False: the active force is F_max (OpenSim's ``use_muscle_physiology = false``).

    Returns
    -------
    active : ndarray of shape (n_frames, n_muscles), N
        ``F_max f_L f_V(a=1) cos(phi)``.
    passive : ndarray of shape (n_frames, n_muscles), N
        ``F_max f_P cos(phi)`` (passive fiber force along the tendon).
    """
    from ..muscle import (
        FiberForceLengthActiveThelen2003,
        FiberForceLengthPassiveThelen2003,
        FiberForceVelocityThelen2003,
        parameter_arrays,
        rigid_tendon_fiber_kinematics,
    )
    from ..muscle.tendon import OPENSIM_MAXIMUM_PENNATION_ANGLE

    fmax = np.asarray(muscles.max_isometric_force, dtype=float)
    kin = rigid_tendon_fiber_kinematics(lengths, velocities, **parameter_arrays(muscles),
                                        maximum_pennation_angle=OPENSIM_MAXIMUM_PENNATION_ANGLE)
    n = muscles.n_muscles
    fl = np.empty_like(kin.normalized_fiber_length)
    fv = np.empty_like(fl)
    fp = np.empty_like(fl)
    ka = _extra(muscles, "active_force_length_shape_factor")
    kp = _extra(muscles, "passive_force_length_shape_factor")
    e0 = _extra(muscles, "passive_fiber_strain_at_max_isometric_force")
    af = _extra(muscles, "force_velocity_shape_factor")
    flen = _extra(muscles, "max_lengthening_force_normalized")
    # group muscles with identical curve constants (usually one group) to keep it vectorized
    keys = np.stack([ka, kp, e0, af, flen], axis=1)
    _, groups = np.unique(keys, axis=0, return_inverse=True)
    groups = np.asarray(groups).reshape(-1)
    for g in np.unique(groups):
        idx = np.flatnonzero(groups == g)
        i0 = idx[0]
        fl[:, idx] = FiberForceLengthActiveThelen2003(kshape_active=float(ka[i0]))(kin.normalized_fiber_length[:, idx])
        fp[:, idx] = FiberForceLengthPassiveThelen2003(
            kshape_passive=float(kp[i0]), strain_at_one_norm_force=float(e0[i0]))(kin.normalized_fiber_length[:, idx])
        fv[:, idx] = FiberForceVelocityThelen2003(af=float(af[i0]), flen=float(flen[i0]))(
            kin.normalized_fiber_velocity[:, idx], 1.0)
    cos = kin.cos_pennation_angle
    if use_muscle_physiology:
        active = fmax * fl * fv * cos
    else:
        active = np.broadcast_to(fmax, fl.shape).copy()
    passive = fmax * fp * cos
    return active, passive


def _millard_curve_parameters(muscles):
    """Per-muscle Millard curve properties as OpenSim uses them after ``finalizeFromProperties``.

    ``Millard2012EquilibriumMuscle::extendFinalizeFromProperties`` changes the curves: with a rigid
    tendon or fiber damping >= 0.001 the active force-length minimum value and both force-velocity
    end slopes become 0; with an elastic tendon and no damping the minimum value is raised to
    >= 0.1 and each end slope to >= half its "near" slope. The rule is idempotent, so parameters
    read from a finalized model are left as they are.
    """
    g = {k: _extra(muscles, k, OPENSIM_MILLARD_DEFAULTS) for k in OPENSIM_MILLARD_DEFAULTS}
    damped = g["fiber_damping"] >= _MIN_NONZERO_DAMPING
    rigid = g["ignore_tendon_compliance"] != 0
    classic = ~rigid & ~damped
    g["active_force_length_minimum_value"] = np.where(
        classic, np.maximum(g["active_force_length_minimum_value"], 0.1),
        np.minimum(g["active_force_length_minimum_value"], 0.0))
    for at, near in (("concentric_slope_at_vmax", "concentric_slope_near_vmax"),
                     ("eccentric_slope_at_vmax", "eccentric_slope_near_vmax")):
        g[at] = np.where(classic, np.maximum(g[at], 0.5 * g[near]), np.minimum(g[at], 0.0))
    return g


def _pennation_angle(length, width, phi0, lmin, max_angle):
    """OpenSim's ``MuscleFixedWidthPennationModel::calcPennationAngle`` (length in the unit of width)."""
    sin_phi = width / np.maximum(length, np.finfo(float).tiny)
    phi = np.where(sin_phi < np.sin(max_angle), np.arcsin(np.minimum(sin_phi, 1.0)), max_angle)
    phi = np.where(length > lmin, phi, max_angle)
    return np.where(phi0 > np.finfo(float).eps, phi, 0.0)


def millard_rigid_tendon_forces(muscles, lengths, velocities, *, use_muscle_physiology=True):
    """Active force at full activation and passive force of Millard2012 muscles, inextensible tendon.

    The active force is OpenSim 4.6's ``Millard2012EquilibriumMuscle::
    calcInextensibleTendonActiveFiberForce(s, 1.0)`` (what StaticOptimization uses as each muscle's
    strength): fiber length ``sqrt((l_MT - l_TS)² + w²)`` (``w = l_opt sin(phi0)``; the minimum
    fiber length of the pennation model when ``l_MT - l_TS`` is below its projection), fiber velocity
    ``v_MT cos(phi)``, zero force at or below the muscle's minimum fiber length
    ``max(min_norm_active_fiber_length l_opt, w / sin(phi_max))``, else
    ``F_max f_L(l̃_M) f_V(ṽ_M) cos(phi(l̃_M))`` where OpenSim evaluates the pennation angle at the
    *normalized* fiber length (see the module docstring).

    Parameters
    ----------
    muscles : MuscleParameters
        Millard2012EquilibriumMuscle parameters; ``extras`` carries the curve properties read by
        :func:`myoforce.model.read_muscle_parameters` (OpenSim 4.6 defaults otherwise,
        :data:`OPENSIM_MILLARD_DEFAULTS`), ``fiber_damping``, ``ignore_tendon_compliance`` and
        ``maximum_pennation_angle``.
    lengths : ndarray of shape (n_frames, n_muscles), m
    velocities : ndarray of shape (n_frames, n_muscles), m/s (lengthening positive)
    use_muscle_physiology : bool
        False: the active force is F_max (OpenSim's ``use_muscle_physiology = false``).

    Returns
    -------
    active : ndarray of shape (n_frames, n_muscles), N
    passive : ndarray of shape (n_frames, n_muscles), N
        ``F_max f_P(l̃_M) cos(phi)`` with the true pennation angle (not part of OpenSim's
        formulation; used with ``include_passive``).

    References
    ----------
    Millard M, Uchida T, Seth A, Delp SL (2013). J Biomech Eng 135:021005; OpenSim 4.6
    ``Millard2012EquilibriumMuscle.cpp``, ``MuscleFixedWidthPennationModel.cpp``.
    """
    from ..muscle.curves_millard2012 import (
        FiberForceLengthActiveMillard2012,
        FiberForceLengthPassiveMillard2012,
        FiberForceVelocityMillard2012,
    )

    lmt = np.asarray(lengths, dtype=float)
    vmt = np.asarray(velocities, dtype=float)
    fmax = np.asarray(muscles.max_isometric_force, dtype=float)
    lopt = np.asarray(muscles.optimal_fiber_length, dtype=float)
    lts = np.asarray(muscles.tendon_slack_length, dtype=float)
    phi0 = np.asarray(muscles.pennation_angle_at_optimal, dtype=float)
    vmax = np.asarray(muscles.max_contraction_velocity, dtype=float)
    g = _millard_curve_parameters(muscles)
    max_angle = g["maximum_pennation_angle"]
    width = lopt * np.sin(phi0)
    lmin_pennation = np.where(max_angle > _SIGNIFICANT_REAL, width / np.sin(max_angle), 0.01 * lopt)
    along = lmt - lts
    lce = np.where(along >= lmin_pennation * np.cos(max_angle), np.sqrt(width * width + along * along),
                   lmin_pennation)
    cos_phi = np.cos(_pennation_angle(lce, width, phi0, lmin_pennation, max_angle))
    lce_n = lce / lopt
    vce_n = vmt * cos_phi / (lopt * vmax)
    lmin_muscle = np.maximum(_SIGNIFICANT_REAL, np.maximum(g["min_norm_active_fiber_length"] * lopt,
                                                           lmin_pennation))
    fal_keys = ("min_norm_active_fiber_length", "transition_norm_fiber_length", "max_norm_active_fiber_length",
                "shallow_ascending_slope", "active_force_length_minimum_value")
    fv_keys = ("concentric_slope_at_vmax", "concentric_slope_near_vmax", "isometric_slope",
               "eccentric_slope_at_vmax", "eccentric_slope_near_vmax", "max_eccentric_velocity_force_multiplier",
               "concentric_curviness", "eccentric_curviness")
    fp_keys = ("passive_fiber_strain_at_zero_force", "passive_fiber_strain_at_max_isometric_force")
    optional_fp = ("passive_fiber_stiffness_at_low_force", "passive_fiber_stiffness_at_one_norm_force",
                   "passive_fiber_curviness")
    opt = np.stack([np.asarray(muscles.extras.get(k, np.full(muscles.n_muscles, np.nan)), float)
                    for k in optional_fp], axis=1)
    keys = np.column_stack([g[k] for k in fal_keys + fv_keys + fp_keys] + [opt])
    fl = np.empty_like(lce_n)
    fv = np.empty_like(lce_n)
    fp = np.empty_like(lce_n)
    _, groups = np.unique(np.nan_to_num(keys, nan=-1.0), axis=0, return_inverse=True)
    groups = np.asarray(groups).reshape(-1)
    for grp in np.unique(groups):
        idx = np.flatnonzero(groups == grp)
        i0 = idx[0]
        fl[:, idx] = FiberForceLengthActiveMillard2012(**{
            name: float(g[k][i0]) for name, k in zip(
                ("min_norm_active_fiber_length", "transition_norm_fiber_length", "max_norm_active_fiber_length",
                 "shallow_ascending_slope", "minimum_value"), fal_keys)})(lce_n[:, idx])
        fv[:, idx] = FiberForceVelocityMillard2012(**{k: float(g[k][i0]) for k in fv_keys})(vce_n[:, idx])
        o = opt[i0]
        fp[:, idx] = FiberForceLengthPassiveMillard2012(
            strain_at_zero_force=float(g[fp_keys[0]][i0]), strain_at_one_norm_force=float(g[fp_keys[1]][i0]),
            **({} if np.all(np.isnan(o)) else dict(stiffness_at_low_force=float(o[0]),
                                                   stiffness_at_one_norm_force=float(o[1]), curviness=float(o[2]))),
        )(lce_n[:, idx])
    cos_normalized = np.cos(_pennation_angle(lce_n, width, phi0, lmin_pennation, max_angle))
    if use_muscle_physiology:
        active = np.where(lce <= lmin_muscle, 0.0, fmax * fl * fv * cos_normalized)
    else:
        active = np.broadcast_to(fmax, lce.shape).copy()
    passive = fmax * fp * cos_phi
    return active, passive


def rigid_tendon_forces(muscles, lengths, velocities, *, use_muscle_physiology=True):
    """:func:`thelen_rigid_tendon_forces` or :func:`millard_rigid_tendon_forces` per muscle class.

    Raises
    ------
    SolverError
        A muscle class other than Thelen2003Muscle and Millard2012EquilibriumMuscle.
    """
    classes = np.array(muscles.muscle_class, dtype=object)
    bad = [(nm, c) for nm, c in zip(muscles.names, classes) if c not in _SUPPORTED_CLASSES]
    if bad:
        raise SolverError(
            f"so-opensim: use_muscle_physiology supports Thelen2003Muscle and Millard2012EquilibriumMuscle; "
            f"muscle {bad[0][0]!r} is a {bad[0][1]} ({len(bad)} such muscles). Use "
            f"use_muscle_physiology=False or PHY3."
        )
    lengths = np.asarray(lengths, dtype=float)
    velocities = np.asarray(velocities, dtype=float)
    millard = np.isin(classes, _MILLARD_CLASSES)
    if not millard.any():
        return thelen_rigid_tendon_forces(muscles, lengths, velocities, use_muscle_physiology=use_muscle_physiology)
    if millard.all():
        return millard_rigid_tendon_forces(muscles, lengths, velocities, use_muscle_physiology=use_muscle_physiology)
    active = np.empty_like(lengths)
    passive = np.empty_like(lengths)
    for mask, func in ((millard, millard_rigid_tendon_forces), (~millard, thelen_rigid_tendon_forces)):
        idx = np.flatnonzero(mask)
        a, p = func(muscles.subset([muscles.names[i] for i in idx]), lengths[:, idx], velocities[:, idx],
                    use_muscle_physiology=use_muscle_physiology)
        active[:, idx] = a
        passive[:, idx] = p
    return active, passive


class OpenSimStaticOptimization(_Solver):
    """Static optimization as OpenSim 4.6 ``StaticOptimization`` formulates it.

    Parameters
    ----------
    exponent : float > 1, default 2
        OpenSim's ``activation_exponent`` p.
    use_muscle_physiology : bool, default True
        Scale each muscle's strength by its force-length-velocity (see module docstring).
    include_passive : bool, default False
        Add the passive fiber force (not part of OpenSim's formulation; True gives the
        formulation "a F_max f_L f_V cos(phi) + passive" of the issue's "OpenSim-style" variant).
    min_activation : float or None, default None
        Lower activation bound; None: each muscle's ``minimum_activation`` extra, else 0.01
        (the Thelen2003Muscle and Millard2012EquilibriumMuscle default, OpenSim's ``getMinControl``).
    max_activation : float, default 1
    tolerance, max_iterations
        As for :class:`~myoforce.solvers.StaticOptimization`.

    Notes
    -----
    ``use_muscle_physiology=True`` supports Thelen2003Muscle and Millard2012EquilibriumMuscle
    (per muscle, so mixed models work); other classes raise
    :class:`~myoforce.errors.SolverError` in ``solve``.
    """

    def __init__(self, *, exponent=2, use_muscle_physiology=True, include_passive=False,
                 min_activation=None, max_activation=1.0, tolerance=1e-8, max_iterations=100,
                 name="so-opensim"):
        super().__init__(exponent=exponent, use_muscle_physiology=use_muscle_physiology,
                         include_passive=include_passive, min_activation=min_activation,
                         max_activation=max_activation, tolerance=tolerance,
                         max_iterations=max_iterations, name=name)

    def _bounds(self, prep: PreparedProblem):
        o = self._options
        n = prep.n_muscles
        if o["min_activation"] is None:
            lo = _extra(prep.muscles, "minimum_activation")
        else:
            lo = np.full(n, float(o["min_activation"]))
        hi = np.full(n, float(o["max_activation"]))
        if not (np.all(lo >= 0) and np.all(hi <= 1) and np.all(lo <= hi)):
            raise ValueError(
                f"activation bounds must satisfy 0 <= min_activation <= max_activation <= 1, got "
                f"{o['min_activation']!r}, {o['max_activation']!r}"
            )
        return lo, hi

    def muscle_strength(self, prep: PreparedProblem):
        o = self._options
        if not o["use_muscle_physiology"]:
            if all(c in _SUPPORTED_CLASSES for c in prep.muscles.muscle_class):
                # strength F_max; the passive force (include_passive) from each muscle's own curves
                return rigid_tendon_forces(prep.muscles, prep.lengths, prep.velocities, use_muscle_physiology=False)
            return thelen_rigid_tendon_forces(prep.muscles, prep.lengths, prep.velocities,
                                              use_muscle_physiology=False)
        try:
            return rigid_tendon_forces(prep.muscles, prep.lengths, prep.velocities)
        except SolverError as exc:
            raise SolverError(str(exc).replace("so-opensim", o["name"], 1)) from None

    @_qp.single_threaded_blas()
    def solve(self, problem: MuscleProblem):
        t0 = _time.perf_counter()
        prep = _check_problem(problem)
        o = self._options
        p = _check_exponent(o["exponent"])
        for key in ("use_muscle_physiology", "include_passive"):
            if not isinstance(o[key], bool):
                raise TypeError(f"{key} must be True or False, got {o[key]!r}")
        lo_m, hi_m = self._bounds(prep)
        active, passive = self.muscle_strength(prep)
        offset = passive if o["include_passive"] else None
        strength = np.maximum(active, 0.0)
        A, b = build_system(prep, strength, offset)
        alo, ahi = actuator_bounds(prep)
        lo = np.concatenate([lo_m, alo])
        hi = np.concatenate([hi_m, ahi])
        w = np.ones(prep.n_muscles + prep.n_actuators)
        t1 = _time.perf_counter()
        x, status, _ = solve_box_qp(A, b, w, lo, hi, p, tol=float(o["tolerance"]),
                                    max_iter=int(o["max_iterations"]))
        t2 = _time.perf_counter()
        a = x[:, : prep.n_muscles]
        forces = a * strength + (passive if o["include_passive"] else 0.0)
        return assemble_solution(
            prep, solver=o["name"], options=self.get_params(), forces=forces, activations=a,
            controls=x[:, prep.n_muscles:], status=status, objective=np.sum(np.abs(x) ** p, axis=1),
            timing={"setup": t1 - t0, "solve": t2 - t1, "total": _time.perf_counter() - t0},
        )
