"""Direct collocation: defect constraints, quadrature weights and control interpolation.

With states x(t) (one column per state) and their derivatives f = dx/dt at the collocation
points of a :class:`~myoforce.optimal_control.mesh.Mesh` (interval k from t_k to t_{k+1},
h_k = t_{k+1} - t_k, midpoint m):

* trapezoidal:      x_{k+1} - x_k - h_k/2 (f_k + f_{k+1}) = 0                        (N rows)
* Hermite–Simpson (separated form, as Moco's ``hermite-simpson``):
  Hermite           x_m - (x_k + x_{k+1})/2 - h_k/8 (f_k - f_{k+1}) = 0              (N rows)
  Simpson           x_{k+1} - x_k - h_k/6 (f_k + 4 f_m + f_{k+1}) = 0               (N rows)

Integral costs use the matching quadrature (trapezoid; Simpson). Controls of Hermite–Simpson
are piecewise linear: the value at a midpoint is the mean of the interval's ends (Moco's
default ``interpolate_control_midpoints``), so controls are variables at mesh points only.

Every function here is written with arithmetic and slicing only, so it evaluates on NumPy arrays
and on CasADi SX/MX matrices alike (the transcription of :mod:`.nlp` uses it on SX; the tests
compare both on hand-checkable cases). Defects are in the unit of the state: no division by h,
which keeps their scale independent of the mesh.

References
----------
.. [1] Betts JT (2010). Practical Methods for Optimal Control and Estimation Using Nonlinear
   Programming, 2nd ed. SIAM, sections 4.6.2 (trapezoidal) and 4.6.6 (Hermite–Simpson).
.. [2] Dembia CL, Bianco NA, Falisse A, Hicks JL, Delp SL (2020). OpenSim Moco: Musculoskeletal
   optimal control. PLoS Comput Biol 16(12):e1008493.
"""

from __future__ import annotations

import numpy as np

from .mesh import Mesh

__all__ = ["is_casadi", "defects", "quadrature_weights", "control_interpolation_matrix", "n_defects"]


def is_casadi(x) -> bool:
    """True for CasADi objects (SX, MX, DM), without importing CasADi."""
    return type(x).__module__.split(".")[0] == "casadi"


def _column(values, like):
    """``values`` (n,) as a column that multiplies ``like`` (n, n_columns) element-wise."""
    v = np.asarray(values, dtype=float).reshape(-1, 1)
    if is_casadi(like):
        from ..backends import import_casadi

        ca = import_casadi()
        return ca.repmat(ca.DM(v), 1, like.shape[1])
    return v


def n_defects(mesh: Mesh) -> int:
    """Number of defect rows per state column: N (trapezoidal) or 2N (Hermite–Simpson)."""
    return mesh.n_intervals if mesh.scheme == "trapezoidal" else 2 * mesh.n_intervals


def defects(mesh: Mesh, states, derivatives):
    """Collocation defects of states and their time derivatives on the grid of ``mesh``.

    Parameters
    ----------
    mesh : Mesh
    states : ndarray or CasADi matrix of shape (n_grid, n_states)
    derivatives : ndarray or CasADi matrix of shape (n_grid, n_states), state unit per second

    Returns
    -------
    ndarray or CasADi matrix of shape (n_defects(mesh), n_states), state unit
        Trapezoidal: one row per interval. Hermite–Simpson: the N Hermite rows, then the N
        Simpson rows.
    """
    x, f = states, derivatives
    n = mesh.n_intervals
    h = mesh.intervals
    if mesh.scheme == "trapezoidal":
        xk, xk1, fk, fk1 = x[0:n, :], x[1:n + 1, :], f[0:n, :], f[1:n + 1, :]
        return xk1 - xk - _column(0.5 * h, xk) * (fk + fk1)
    g = 2 * n + 1
    xk, xm, xk1 = x[0:g - 1:2, :], x[1:g:2, :], x[2:g:2, :]
    fk, fm, fk1 = f[0:g - 1:2, :], f[1:g:2, :], f[2:g:2, :]
    hermite = xm - 0.5 * (xk + xk1) - _column(h / 8.0, xk) * (fk - fk1)
    simpson = xk1 - xk - _column(h / 6.0, xk) * (fk + 4.0 * fm + fk1)
    if is_casadi(hermite):
        from ..backends import import_casadi

        return import_casadi().vertcat(hermite, simpson)
    return np.vstack([hermite, simpson])


def quadrature_weights(mesh: Mesh) -> np.ndarray:
    """Weights w of ``integral L dt ~= sum_j w_j L(t_j)`` over the grid, s, shape (n_grid,).

    Trapezoidal: (h_{k-1} + h_k)/2 at mesh point k. Hermite–Simpson (Simpson's rule per
    interval): (h_{k-1} + h_k)/6 at mesh point k, 4 h_k/6 at the midpoint of interval k.
    """
    h = mesh.intervals
    if mesh.scheme == "trapezoidal":
        w = np.zeros(mesh.n_grid)
        w[:-1] += 0.5 * h
        w[1:] += 0.5 * h
        return w
    w = np.zeros(mesh.n_grid)
    w[0:-1:2] += h / 6.0
    w[2::2] += h / 6.0
    w[1::2] = 4.0 * h / 6.0
    return w


def control_interpolation_matrix(mesh: Mesh) -> np.ndarray:
    """P of shape (n_grid, n_intervals + 1) with ``controls_on_grid = P @ controls_at_mesh_points``.

    The identity for trapezoidal; for Hermite–Simpson a midpoint row holds 0.5 at both ends of
    its interval.
    """
    n_mesh = mesh.n_intervals + 1
    if mesh.scheme == "trapezoidal":
        return np.eye(n_mesh)
    P = np.zeros((mesh.n_grid, n_mesh))
    P[np.arange(0, mesh.n_grid, 2), np.arange(n_mesh)] = 1.0
    k = np.arange(mesh.n_intervals)
    P[2 * k + 1, k] = 0.5
    P[2 * k + 1, k + 1] = 0.5
    return P
