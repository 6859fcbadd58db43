"""The muscle model of the OCP (optimal_control.muscle_model): hand-checkable values, and NumPy equal
to CasADi for every residual the transcription builds on.

Hand checks: activation dynamics vanish at a = u and follow De Groote's rate otherwise; a rigid
tendon at l_MT = l_TS + l_opt (unpennated, isometric) gives F_act = F_max and F_pas = F_max f_P(1);
the tendon-equilibrium residual vanishes at the equilibrium that muscle.elastic_tendon_equilibrium
finds (its own bisection, tolerance 1e-12 in normalized force, so |r| <= 1e-9). NumPy vs CasADi:
rtol 1e-12 (issue 4), through the CasADi worker.
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np
import pytest

from myoforce.backends import call_with_casadi
from myoforce.data import MuscleParameters
from myoforce.muscle import FiberForceLengthPassiveDeGroote2016, elastic_tendon_equilibrium, symbolic
from myoforce.optimal_control.muscle_model import (activation_derivative, activation_groups, by_groups,
                                                   degroote_curve_groups, rigid_tendon_strength,
                                                   tendon_equilibrium_residual)

NAMES = ("a", "b", "c")
LOPT = np.array([0.10, 0.06, 0.20])
LTS = np.array([0.25, 0.30, 0.10])
PHI0 = np.array([0.0, 0.3, 0.15])
VMAX = np.array([10.0, 10.0, 8.0])
FMAX = np.array([1000.0, 500.0, 2000.0])
MT = dict(optimal_fiber_length=LOPT, tendon_slack_length=LTS, pennation_angle_at_optimal=PHI0,
          max_contraction_velocity=VMAX)


def _params(**extras):
    return MuscleParameters(NAMES, FMAX, LOPT, LTS, PHI0, VMAX, extras=extras)


def test_ocp_curve_groups_follow_the_extras():
    p = _params(tendon_strain_at_max_isometric_force=[0.049, 0.033, 0.049], fiber_damping=[0.01, 0.01, 0.01])
    groups = degroote_curve_groups(p, active_force_width_scale=1.5)
    assert sorted(g.columns for g in groups) == [(0, 2), (1,)]
    for g in groups:
        assert g.curves.active_force_length.width_scale == 1.5 and g.fiber_damping == 0.01
        strain = g.curves.tendon_force_length.strain_at_one_norm_force
        assert strain == (0.033 if g.columns == (1,) else 0.049)
    no_passive = degroote_curve_groups(p, passive_fiber_force=False)
    assert np.all(no_passive[0].curves.passive_force_length(np.array([1.3, 0.5])) == 0.0)


def test_ocp_activation_groups_and_derivative_by_hand():
    p = _params(activation_time_constant=[0.01, 0.02, 0.01], deactivation_time_constant=[0.04, 0.06, 0.04])
    groups = activation_groups(p)
    assert sorted(g.columns for g in groups) == [(0, 2), (1,)]
    a = np.array([[0.2, 0.5, 0.9]])
    np.testing.assert_allclose(activation_derivative(groups, a, a), 0.0, atol=1e-15)
    u = np.array([[1.0, 0.0, 0.9]])
    # De Groote 2016 eq 2 by hand for muscle 0: f = 0.5 tanh(0.1 * 0.8), z = 0.5 + 1.5 * 0.2
    f0, z0 = 0.5 * math.tanh(0.08), 0.8
    rate0 = (f0 + 0.5) / (0.01 * z0) + (0.5 - f0) * z0 / 0.04
    f1, z1 = 0.5 * math.tanh(-0.05), 1.25
    rate1 = (f1 + 0.5) / (0.02 * z1) + (0.5 - f1) * z1 / 0.06
    np.testing.assert_allclose(activation_derivative(groups, a, u)[0, :2], [rate0 * 0.8, rate1 * -0.5], rtol=1e-14)


def test_ocp_rigid_strength_by_hand():
    groups = degroote_curve_groups(_params(), passive_fiber_force=True)
    # muscle 0 unpennated, fiber at optimal length, isometric: F_act = F_max, F_pas = F_max f_P(1)
    lmt = np.array([[LTS[0] + LOPT[0], 0.4, 0.3]])
    active, passive = rigid_tendon_strength(groups, lmt, np.zeros((1, 3)), max_isometric_force=FMAX, **MT)
    assert abs(active[0, 0] - 1000.0) < 1e-9
    assert abs(passive[0, 0] - 1000.0 * FiberForceLengthPassiveDeGroote2016()(1.0)) < 1e-9
    # fiber damping adds beta * v_norm * cos(phi) * F_max, linear in the velocity
    damped = degroote_curve_groups(_params(), passive_fiber_force=False, fiber_damping=0.1)
    v = np.array([[-0.5, 0.0, 0.0]])          # 0.5 m/s shortening = 0.5 v_max l_opt: v_norm = -0.5
    _, p_d = rigid_tendon_strength(damped, lmt, v, max_isometric_force=FMAX, **MT)
    assert abs(p_d[0, 0] - 1000.0 * 0.1 * (-0.5)) < 1e-9


def test_ocp_tendon_residual_vanishes_at_equilibrium():
    groups = degroote_curve_groups(_params(tendon_strain_at_max_isometric_force=[0.049, 0.1, 0.049]))
    rng = np.random.default_rng(5)
    a = rng.uniform(0.05, 1.0, size=(6, 3))
    lmt = (LTS + LOPT) * rng.uniform(0.97, 1.05, size=(6, 3))
    vmt = rng.uniform(-0.3, 0.3, size=(6, 3))
    ft = np.zeros_like(a)
    for g in groups:
        c = list(g.columns)
        eq = elastic_tendon_equilibrium(a[:, c], lmt[:, c], vmt[:, c], curves=g.curves, fiber_damping=g.fiber_damping,
                                        max_isometric_force=FMAX[c], **{k: v[c] for k, v in MT.items()})
        ft[:, c] = eq.normalized_tendon_force
    r = tendon_equilibrium_residual(groups, ft, np.zeros_like(a), a, lmt, vmt, **MT)
    np.testing.assert_allclose(r, 0.0, atol=1e-9)


def test_ocp_by_groups_restores_muscle_order():
    class G:
        def __init__(self, cols):
            self.columns = cols

    x = np.arange(12.0).reshape(3, 4)
    out = by_groups([G((2, 0)), G((3, 1))], lambda g, block: block * 10 + g.columns[0], x)
    np.testing.assert_array_equal(out, x * 10 + np.array([2, 3, 2, 3]))


# ---------------------------------------------------------------------------- NumPy == CasADi
def _activation(groups, a, u):
    return activation_derivative(groups, a, u)


def _residual(groups, ft, dft, a, lmt, vmt):
    return tendon_equilibrium_residual(groups, ft, dft, a, lmt, vmt, **MT)


@pytest.mark.parametrize("kind", ["SX", "MX"])
def test_ocp_residuals_numpy_equal_casadi(kind):
    p = _params(activation_time_constant=[0.01, 0.02, 0.01], tendon_strain_at_max_isometric_force=[0.049, 0.1, 0.05],
                fiber_damping=[0.0, 0.01, 0.0])
    ag, cg = activation_groups(p), degroote_curve_groups(p, active_force_width_scale=1.5)
    rng = np.random.default_rng(7)
    shape = (5, 3)
    a, u = rng.uniform(0.01, 1, shape), rng.uniform(0.01, 1, shape)
    ft, dft = rng.uniform(0.05, 1.2, shape), rng.uniform(-5, 5, shape)
    lmt = (LTS + LOPT) * rng.uniform(0.97, 1.05, shape)
    vmt = rng.uniform(-0.3, 0.3, shape)
    ref = _activation(ag, a, u)
    got = call_with_casadi(symbolic.evaluate, partial(_activation, ag), a, u, kind=kind)
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-14)
    ref = _residual(cg, ft, dft, a, lmt, vmt)
    got = call_with_casadi(symbolic.evaluate, partial(_residual, cg), ft, dft, a, lmt, vmt, kind=kind)
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-14)
