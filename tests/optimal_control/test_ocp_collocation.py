"""Collocation meshes, defects, quadrature and control interpolation, derived by hand.

Trapezoidal collocation is exact for states that are quadratic in time (f linear), Hermite–Simpson
for cubic states (f quadratic); the quadratures integrate linear (trapezoid) and cubic (Simpson)
integrands exactly. Where a case is exact the tolerance is round-off (1e-12 relative to the
values, which are O(1)); the CasADi evaluations run in the CasADi worker (OpenSim is loaded
here, tests/conftest.py) and must equal NumPy's to 1e-12.
"""

from __future__ import annotations

from functools import partial

import numpy as np
import pytest

from myoforce.backends import call_with_casadi
from myoforce.muscle import symbolic
from myoforce.optimal_control.collocation import (control_interpolation_matrix, defects, n_defects,
                                                  quadrature_weights)
from myoforce.optimal_control.mesh import (Mesh, interpolate, linear_interpolation_weights, mesh_from_frames,
                                           mesh_from_interval)


def test_ocp_mesh_from_interval_matches_moco_rajagopal_grid():
    # MocoInverse, 0.48-1.61 s at 0.02 s: 57 intervals, 115 Hermite-Simpson points (moco_inverse_summary.json)
    m = mesh_from_interval(0.48, 1.61, 0.02, "hermite-simpson")
    assert m.n_intervals == 57 and m.n_grid == 115
    assert m.grid[0] == 0.48 and abs(m.grid[-1] - 1.61) < 1e-12
    np.testing.assert_allclose(m.grid[1], 0.48 + 0.5 * 1.13 / 57, rtol=1e-12)
    np.testing.assert_array_equal(m.mesh_index, np.arange(0, 115, 2))
    assert mesh_from_interval(0.0, 1.0, 0.25, "trapezoidal").n_grid == 5


def test_ocp_mesh_from_frames_odd_and_even():
    t = np.arange(7) * 0.01
    hs = mesh_from_frames(t, "hermite-simpson")
    np.testing.assert_allclose(hs.grid, t, atol=1e-15)          # odd count: every frame a point
    t8 = np.arange(8) * 0.01
    hs8 = mesh_from_frames(t8, "hermite-simpson")
    np.testing.assert_allclose(hs8.mesh_points, [0, 0.02, 0.04, 0.06, 0.07])
    assert hs8.n_grid == 9 and abs(hs8.grid[-2] - 0.065) < 1e-15  # the last midpoint lies between frames
    np.testing.assert_array_equal(mesh_from_frames(t8, "trapezoidal").grid, t8)


def test_ocp_mesh_rejects_bad_input():
    with pytest.raises(ValueError, match="strictly increasing"):
        Mesh(np.array([0.0, 0.0, 1.0]), "trapezoidal")
    with pytest.raises(ValueError, match="scheme"):
        Mesh(np.array([0.0, 1.0]), "euler")
    with pytest.raises(ValueError, match="mesh_interval"):
        mesh_from_interval(0.0, 1.0, -0.1, "trapezoidal")
    with pytest.raises(ValueError, match="outside"):
        linear_interpolation_weights([0.0, 1.0], [1.5])


def test_ocp_linear_interpolation_exact_at_samples_and_linear_between():
    src = np.array([0.0, 0.1, 0.3])
    vals = np.array([[1.0, 2.0], [3.0, -1.0], [4.0, 0.0]])
    out = interpolate(src, vals, np.array([0.0, 0.05, 0.1, 0.2, 0.3]))
    np.testing.assert_allclose(out, [[1, 2], [2, 0.5], [3, -1], [3.5, -0.5], [4, 0]], atol=1e-14)
    left, w = linear_interpolation_weights(src, src)
    assert np.all((w == 0) | (w == 1))


def _nonuniform(scheme):
    return Mesh(np.array([0.0, 0.1, 0.25, 0.3, 0.5]), scheme)


def test_ocp_trapezoidal_defects_vanish_for_quadratic_states():
    m = _nonuniform("trapezoidal")
    t = m.grid
    x = np.column_stack([t ** 2, 3 * t - 1])
    f = np.column_stack([2 * t, np.full_like(t, 3.0)])
    d = defects(m, x, f)
    assert d.shape == (n_defects(m), 2) == (4, 2)
    np.testing.assert_allclose(d, 0.0, atol=1e-15)
    # a cubic is not integrated exactly: x = t^3 over [0, 0.1]: 0.001 - 0.05 (0 + 0.03) = -0.0005
    d3 = defects(m, (t ** 3)[:, None], (3 * t ** 2)[:, None])
    assert abs(d3[0, 0] - (-0.0005)) < 1e-15


def test_ocp_hermite_simpson_defects_vanish_for_cubic_states():
    m = _nonuniform("hermite-simpson")
    t = m.grid
    x = np.column_stack([t ** 3 - 2 * t ** 2 + t, np.sin(0 * t) + 1.0])
    f = np.column_stack([3 * t ** 2 - 4 * t + 1, np.zeros_like(t)])
    d = defects(m, x, f)
    assert d.shape == (8, 2)
    np.testing.assert_allclose(d, 0.0, atol=1e-15)
    # quartic: the Hermite defect of interval [0, 0.1] for x = t^4 is x_m - mean - h/8 (f_0 - f_1)
    x4, f4 = (t ** 4)[:, None], (4 * t ** 3)[:, None]
    h = 0.1
    expected = 0.05 ** 4 - 0.5 * (0 + h ** 4) - h / 8 * (0 - 4 * h ** 3)
    assert abs(defects(m, x4, f4)[0, 0] - expected) < 1e-16


def _defects_of(scheme, x, f):
    return defects(_nonuniform(scheme), x, f)


@pytest.mark.parametrize("scheme", ["trapezoidal", "hermite-simpson"])
def test_ocp_defects_numpy_equal_casadi(scheme):
    rng = np.random.default_rng(3)
    n = _nonuniform(scheme).n_grid
    x, f = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    ref = defects(_nonuniform(scheme), x, f)
    got = call_with_casadi(symbolic.evaluate, partial(_defects_of, scheme), x, f)
    np.testing.assert_allclose(got.reshape(ref.shape), ref, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("scheme,degree", [("trapezoidal", 1), ("hermite-simpson", 3)])
def test_ocp_quadrature_exact_to_its_degree(scheme, degree):
    m = _nonuniform(scheme)
    w = quadrature_weights(m)
    t = m.grid
    for k in range(degree + 1):
        assert abs(np.dot(w, t ** k) - 0.5 ** (k + 1) / (k + 1)) < 1e-15
    # one degree higher is not exact
    assert abs(np.dot(w, t ** (degree + 1)) - 0.5 ** (degree + 2) / (degree + 2)) > 1e-8


def test_ocp_control_interpolation_matrix():
    m = _nonuniform("hermite-simpson")
    P = control_interpolation_matrix(m)
    u = np.array([1.0, 3.0, -1.0, 0.0, 2.0])
    np.testing.assert_allclose(P @ u, [1, 2, 3, 1, -1, -0.5, 0, 1, 2])
    np.testing.assert_array_equal(control_interpolation_matrix(_nonuniform("trapezoidal")), np.eye(5))
