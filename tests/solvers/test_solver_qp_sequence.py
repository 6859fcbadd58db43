"""Warm-started solve of time-ordered frames equals the cold batch solve (solvers/_qp.py)."""

import numpy as np

from myoforce.solvers._qp import solve_separable_batch, solve_separable_sequence


def _problem(n_f=41, seed=3):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, n_f)
    base = rng.normal(size=(3, 12)) * 0.05                     # moment arms (m), slowly varying
    A = base[None] * (1.0 + 0.3 * np.sin(2 * np.pi * t))[:, None, None]
    b = np.column_stack([20 * np.sin(2 * np.pi * t), 10 * np.cos(2 * np.pi * t), 5 + 0 * t])  # N*m
    b[n_f // 2] = [1e6, 0.0, 0.0]                              # an infeasible frame in the middle
    fmax = rng.uniform(500.0, 1500.0, 12)
    return A, b, 1.0 / fmax ** 2, np.zeros(12), fmax


def test_sequence_equals_batch_and_keeps_the_infeasible_frame():
    A, b, w, lo, hi = _problem()
    ref = solve_separable_batch(A, b, w, lo, hi, 2.0, tol=1e-10)
    seq = solve_separable_sequence(A, b, w, lo, hi, 2.0, tol=1e-10)
    assert not ref.converged[20] and not seq.converged[20]
    np.testing.assert_array_equal(seq.converged, ref.converged)
    ok = ref.converged
    # both stop at max|A x - b| <= 1e-10 (1 + max|b|) of a strictly convex problem: the minimizers
    # agree to that order relative to the forces (up to 1.5 kN)
    np.testing.assert_allclose(seq.x[ok], ref.x[ok], rtol=0, atol=1e-5)
    # the neighbours of the infeasible frame were started cold, the others warm: fewer iterations
    assert seq.iterations[ok][1::2].sum() < ref.iterations[ok][1::2].sum()


def test_short_sequences_fall_back_to_the_batch():
    A, b, w, lo, hi = _problem(n_f=5)
    a, c = solve_separable_sequence(A, b, w, lo, hi), solve_separable_batch(A, b, w, lo, hi)
    np.testing.assert_array_equal(a.x, c.x)
