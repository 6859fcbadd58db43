"""Millard 2012 curves against OpenSim 4.6's own curve objects (calcValue / calcDerivative).

Tolerance: OpenSim inverts each Bezier segment's x(u) by Newton iteration until |x(u) - x| <=
100 eps (2.2e-14; SmoothSegmentedFunction UTOL); we solve the same equation to machine precision.
The values can therefore differ by |dy/dx| * 2.2e-14 <= ~1e-12 (the steepest curve here, the
tendon, has dy/dx ~ 30), plus rounding of a different but equivalent polynomial form. Hence
``rtol=1e-9`` with ``atol=1e-12`` (the absolute part only matters for values below ~1e-3, e.g. the
foot of the passive and tendon curves). Observed: max abs difference 5e-13 (values), 3e-11
(derivatives of the tendon curve, whose second derivative is large).
"""

from __future__ import annotations

import numpy as np
import pytest

from myoforce.muscle.curves_millard2012 import (
    FiberForceLengthActiveMillard2012,
    FiberForceLengthPassiveMillard2012,
    FiberForceVelocityInverseMillard2012,
    FiberForceVelocityMillard2012,
    TendonForceLengthMillard2012,
)

RTOL, ATOL = 1e-9, 1e-12
# derivatives: the same u error times |d2y/dx2| / |dy/dx|-scale; tendon d2y/dx2 ~ 1e3 -> atol 1e-10
DRTOL, DATOL = 1e-9, 1e-10

# Rajagopal 2015 (GC5.osim, subject_walk_scaled.osim) active force-length properties
RAJAGOPAL_FAL = dict(min_norm_active_fiber_length=0.25, transition_norm_fiber_length=0.77,
                     max_norm_active_fiber_length=1.9, shallow_ascending_slope=0.75, minimum_value=0.0)
FAL_ORDER = ("min_norm_active_fiber_length", "transition_norm_fiber_length", "max_norm_active_fiber_length",
             "shallow_ascending_slope", "minimum_value")
FV_ORDER = ("concentric_slope_at_vmax", "concentric_slope_near_vmax", "isometric_slope", "eccentric_slope_at_vmax",
            "eccentric_slope_near_vmax", "max_eccentric_velocity_force_multiplier", "concentric_curviness",
            "eccentric_curviness")


def _opensim_values(curve, x, order=0):
    if order == 0:
        return np.array([curve.calcValue(float(v)) for v in x])
    return np.array([curve.calcDerivative(float(v), order) for v in x])


def _check(ours, theirs, x, deriv=True):
    np.testing.assert_allclose(ours(x), _opensim_values(theirs, x), rtol=RTOL, atol=ATOL)
    if deriv:
        np.testing.assert_allclose(ours.derivative(x), _opensim_values(theirs, x, 1), rtol=DRTOL, atol=DATOL)


# l from 0.1 to 2.2: below min_norm_active_fiber_length and above max (constant extrapolation)
FAL_X = np.linspace(0.1, 2.2, 421)


@pytest.mark.parametrize("props", [{}, RAJAGOPAL_FAL,
                                   dict(min_norm_active_fiber_length=0.5, transition_norm_fiber_length=0.8,
                                        max_norm_active_fiber_length=1.6, shallow_ascending_slope=0.5,
                                        minimum_value=0.05)], ids=["default", "rajagopal", "other"])
def test_millard_active_force_length_equals_opensim(props):
    import opensim

    ours = FiberForceLengthActiveMillard2012(**props)
    theirs = opensim.ActiveForceLengthCurve(*[getattr(ours, k) for k in FAL_ORDER]) if props else \
        opensim.ActiveForceLengthCurve()
    _check(ours, theirs, FAL_X)
    assert ours(1.0) == pytest.approx(1.0, abs=1e-14)  # plateau at optimal length
    assert ours(np.array([0.0, 3.0])) == pytest.approx([ours.minimum_value] * 2, abs=0)


FV_X = np.linspace(-1.5, 1.5, 301)  # beyond +-1: linear extrapolation with the end slopes


@pytest.mark.parametrize("props", [{}, dict(concentric_slope_at_vmax=0.1, concentric_slope_near_vmax=0.3,
                                            isometric_slope=4.0, eccentric_slope_at_vmax=0.05,
                                            eccentric_slope_near_vmax=0.2,
                                            max_eccentric_velocity_force_multiplier=1.6,
                                            concentric_curviness=0.5, eccentric_curviness=0.7)],
                         ids=["default", "other"])
def test_millard_force_velocity_equals_opensim(props):
    import opensim

    ours = FiberForceVelocityMillard2012(**props)
    theirs = opensim.ForceVelocityCurve(*[getattr(ours, k) for k in FV_ORDER]) if props else opensim.ForceVelocityCurve()
    _check(ours, theirs, FV_X)
    assert ours(0.0) == pytest.approx(1.0, abs=1e-14)
    assert ours(-1.0) == pytest.approx(0.0, abs=1e-14)
    assert ours(1.0) == pytest.approx(ours.max_eccentric_velocity_force_multiplier, abs=1e-14)


def test_millard_force_velocity_inverse_equals_opensim():
    import opensim

    ours = FiberForceVelocityInverseMillard2012()
    theirs = opensim.ForceVelocityInverseCurve()  # defaults: end slopes 0.1 (finite inverse slopes)
    f = np.linspace(-0.2, 1.7, 381)  # below 0 and above 1.4: linear with slopes 1/0.1
    _check(ours, theirs, f)
    # it inverts the force-velocity curve with the same parameters
    fwd = FiberForceVelocityMillard2012(concentric_slope_at_vmax=0.1, eccentric_slope_at_vmax=0.1)
    v = np.linspace(-1.2, 1.2, 241)
    np.testing.assert_allclose(ours(fwd(v)), v, atol=1e-12)


XP = np.linspace(0.8, 2.0, 241)  # 0 below 1 + e0, linear above 1 + e1


@pytest.mark.parametrize("props", [{}, dict(strain_at_zero_force=0.1, strain_at_one_norm_force=0.6,
                                            stiffness_at_low_force=0.3, stiffness_at_one_norm_force=3.5,
                                            curviness=0.6)], ids=["default", "other"])
def test_millard_passive_force_length_equals_opensim(props):
    import opensim

    ours = FiberForceLengthPassiveMillard2012(**props)
    if props:
        theirs = opensim.FiberForceLengthCurve(*[props[k] for k in (
            "strain_at_zero_force", "strain_at_one_norm_force", "stiffness_at_low_force",
            "stiffness_at_one_norm_force", "curviness")])
    else:
        theirs = opensim.FiberForceLengthCurve()
        assert ours.parameters_in_use == pytest.approx(
            (theirs.getStiffnessAtLowForceInUse(), theirs.getStiffnessAtOneNormForceInUse(), theirs.getCurvinessInUse()),
            rel=1e-15)
    _check(ours, theirs, XP)
    assert ours(1.0 + ours.strain_at_one_norm_force) == pytest.approx(1.0, abs=1e-14)


XT = np.linspace(0.98, 1.09, 221)  # 0 below slack length, linear above the toe region


@pytest.mark.parametrize("props", [{}, dict(strain_at_one_norm_force=0.06, stiffness_at_one_norm_force=30.0,
                                            norm_force_at_toe_end=0.5, curviness=0.7),
                                   dict(strain_at_one_norm_force=0.033)], ids=["default", "other", "strain-only"])
def test_millard_tendon_force_length_equals_opensim(props):
    import opensim

    ours = TendonForceLengthMillard2012(**props)
    if len(props) == 4:
        theirs = opensim.TendonForceLengthCurve(*[props[k] for k in (
            "strain_at_one_norm_force", "stiffness_at_one_norm_force", "norm_force_at_toe_end", "curviness")])
    elif props:
        theirs = opensim.TendonForceLengthCurve(props["strain_at_one_norm_force"])
    else:
        theirs = opensim.TendonForceLengthCurve()
    assert ours.parameters_in_use == pytest.approx(
        (theirs.getStiffnessAtOneNormForceInUse(), theirs.getNormForceAtToeEndInUse(), theirs.getCurvinessInUse()),
        rel=1e-15)
    _check(ours, theirs, XT)
    assert ours(1.0 + ours.strain_at_one_norm_force) == pytest.approx(1.0, abs=1e-13)
    # inverse: f_T(f_T^-1(f)) = f on the toe and the linear region; slack length at f <= 0
    f = np.linspace(0.0, 2.0, 201)[1:]
    np.testing.assert_allclose(ours(ours.inverse(f)), f, atol=1e-13)
    assert ours.inverse(np.array([-1.0, 0.0])) == pytest.approx([1.0, 1.0])


def test_millard_curves_keep_shape_and_reject_bad_parameters():
    fal = FiberForceLengthActiveMillard2012()
    x = np.linspace(0.3, 2.0, 12).reshape(3, 4)
    assert fal(x).shape == (3, 4)
    assert isinstance(fal(1.0), float)
    assert np.isnan(fal(np.array([np.nan]))[0])
    with pytest.raises(ValueError, match="transition_norm_fiber_length"):
        FiberForceLengthActiveMillard2012(transition_norm_fiber_length=0.3)
    with pytest.raises(ValueError, match="max_eccentric_velocity_force_multiplier"):
        FiberForceVelocityMillard2012(max_eccentric_velocity_force_multiplier=0.9)
    with pytest.raises(ValueError, match="all be given or all be None"):
        FiberForceLengthPassiveMillard2012(curviness=0.5)
    with pytest.raises(ValueError, match="concentric_slope_at_vmax"):
        FiberForceVelocityInverseMillard2012(concentric_slope_at_vmax=0.0)
    with pytest.raises(ValueError, match="norm_force_at_toe_end"):
        TendonForceLengthMillard2012(stiffness_at_one_norm_force=30.0, norm_force_at_toe_end=1.0, curviness=0.5)
