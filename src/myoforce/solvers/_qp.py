"""Batched solver for the per-frame separable convex programs of static optimization.

For every frame ``k`` (all frames at once, vectorized):

    minimize   sum_i w_ki |x_ki|**p      subject to   A_k x_k = b_k,   lo_ki <= x_ki <= hi_ki

with p > 1. The dual is a concave, once-differentiable function of the multipliers lambda
(n_constraints per frame); the primal minimizer for given lambda is explicit and separable,

    x_i(lambda) = clip(phi_i((A^T lambda)_i), lo_i, hi_i),   phi_i(z) = sign(z) (|z| / (p w_i))**(1/(p-1)),

so a semismooth Newton method on the dual (generalized Hessian ``A D A^T`` with D the derivative
of the clipped phi) with a backtracking line search converges in a handful of iterations; for
p = 2 this is the classical dual active-set / semismooth Newton method for box-constrained
least-norm problems (Qi & Sun 1993; Hintermueller, Ito & Kunisch 2002). Each iteration solves one
small (n_constraints x n_constraints) system per frame with one batched ``numpy.linalg.solve``.

A frame whose dual does not converge (an infeasible frame: the box cannot meet A x = b) is
reported with ``converged=False``; the caller decides the fallback.

References
----------
Qi L, Sun J (1993). A nonsmooth version of Newton's method. Math Program 58:353-367.
Hintermueller M, Ito K, Kunisch K (2002). The primal-dual active set strategy as a semismooth
Newton method. SIAM J Optim 13:865-888.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["BatchQPResult", "solve_separable_batch", "solve_separable_sequence", "least_squares_in_box",
           "single_threaded_blas"]


_HANDLES: dict = {}


def _openblas_handles():
    """ctypes handles of the OpenBLAS libraries loaded in this process (numpy's, scipy's), with
    their get/set-num-threads functions; empty where none is found (non-Linux, other BLAS).
    Cached per set of loaded library paths (a library loaded later is picked up). The OpenBLAS
    libraries come with numpy and scipy.linalg, so /proc/self/maps (~3 ms to read with OpenSim's
    libraries mapped) is read again only when one of those was imported since the last look."""
    import ctypes
    import re
    import sys

    loaded = tuple(name in sys.modules for name in ("numpy", "scipy.linalg"))
    if ("loaded", loaded) in _HANDLES:
        return _HANDLES[("loaded", loaded)]
    try:
        with open("/proc/self/maps") as fh:
            paths = sorted(set(re.findall(r"(/\S*openblas\S*\.so\S*)", fh.read())))
    except OSError:
        return []
    key = tuple(paths)
    if key in _HANDLES:
        _HANDLES[("loaded", loaded)] = _HANDLES[key]
        return _HANDLES[key]
    out = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for get, set_ in (("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
                          ("scipy_openblas_get_num_threads", "scipy_openblas_set_num_threads"),
                          ("openblas_get_num_threads64_", "openblas_set_num_threads64_"),
                          ("openblas_get_num_threads", "openblas_set_num_threads")):
            if hasattr(lib, get) and hasattr(lib, set_):
                out.append((getattr(lib, get), getattr(lib, set_)))
                break
    _HANDLES[key] = out
    _HANDLES[("loaded", loaded)] = out
    return out


class single_threaded_blas:
    """Context manager (and decorator) running OpenBLAS single-threaded inside the block.

    The solvers' linear algebra is many small batched products and solves (17 x 92 per frame);
    OpenBLAS's threads cost more than they give there, and on a machine whose cores are busy they
    spin: SynO's L-BFGS iteration took ~9 ms with the default threads and ~1 ms single-threaded on
    this 2-core machine under load. The previous thread count is restored on exit. A no-op where
    OpenBLAS is not found.
    """

    def __enter__(self):
        self._saved = []
        for get, set_ in _openblas_handles():
            try:
                n = int(get())
                set_(1)
                self._saved.append((set_, n))
            except Exception:  # pragma: no cover - exotic builds
                continue
        return self

    def __exit__(self, *exc):
        for set_, n in self._saved:
            set_(n)
        return False

    def __call__(self, func):
        import functools

        @functools.wraps(func)
        def wrapper(*args, **kwargs):
            with single_threaded_blas():
                return func(*args, **kwargs)

        return wrapper


@dataclass
class BatchQPResult:
    x: np.ndarray          # (n_f, n_x)
    lam: np.ndarray        # (n_f, n_c)
    converged: np.ndarray  # (n_f,) bool
    iterations: np.ndarray  # (n_f,) int
    violation: np.ndarray  # (n_f,) max |A x - b|


def _phi(z, w, p):
    if p == 2.0:
        return z / (2.0 * w), np.broadcast_to(1.0 / (2.0 * w), z.shape)
    e = 1.0 / (p - 1.0)
    base = np.abs(z) / (p * w)
    x = np.sign(z) * base ** e
    with np.errstate(divide="ignore", invalid="ignore"):
        d = e * base ** (e - 1.0) / (p * w)
    d = np.where(np.isfinite(d), d, 1e12)
    return x, d


def _dual_value(x, z, w, p, lam, b):
    xp = x * x if p == 2.0 else np.abs(x) ** p
    return np.sum(w * xp - z * x, axis=-1) + np.sum(lam * b, axis=-1)


def solve_separable_batch(A, b, w, lo, hi, p=2.0, *, tol=1e-8, max_iter=100, lam0=None) -> BatchQPResult:
    """Solve the batch of programs described in the module docstring.

    Parameters
    ----------
    A : ndarray of shape (n_f, n_c, n_x)
    b : ndarray of shape (n_f, n_c)
    w : ndarray of shape (n_f, n_x) or (n_x,), > 0
    lo, hi : ndarray of shape (n_f, n_x) or (n_x,)
    p : float > 1
    tol : float
        Convergence when max |A x - b| <= tol * (1 + max |b|) per frame.
    lam0 : ndarray of shape (n_f, n_c), optional
        Warm start for the multipliers.
    """
    A = np.asarray(A, dtype=float)
    n_f, n_c, n_x = A.shape
    b = np.asarray(b, dtype=float).reshape(n_f, n_c)
    w = np.broadcast_to(np.asarray(w, dtype=float), (n_f, n_x))
    lo = np.broadcast_to(np.asarray(lo, dtype=float), (n_f, n_x))
    hi = np.broadcast_to(np.asarray(hi, dtype=float), (n_f, n_x))
    p = float(p)
    scale = 1.0 + np.max(np.abs(b), axis=1)
    eye = np.eye(n_c)
    if lam0 is None:
        # unconstrained least-norm solution of the p = 2 problem as a start
        d0 = np.broadcast_to(1.0 / (2.0 * w), (n_f, n_x))
        H = (A * d0[:, None, :]) @ A.transpose(0, 2, 1)
        reg = 1e-12 * (np.trace(H, axis1=1, axis2=2)[:, None, None] / max(n_c, 1) + 1e-300) * eye
        lam = np.linalg.solve(H + reg, b[..., None])[..., 0]
    else:
        lam = np.array(lam0, dtype=float, copy=True)
    converged = np.zeros(n_f, dtype=bool)
    iters = np.zeros(n_f, dtype=int)

    def primal(lam_):
        z_ = (lam_[:, None, :] @ A)[:, 0, :]
        x_, d_ = _phi(z_, w, p)
        free = (x_ > lo) & (x_ < hi)
        x_ = np.clip(x_, lo, hi)
        return z_, x_, np.where(free, d_, 0.0), d_

    z, x, d, d_all = primal(lam)
    active = np.ones(n_f, dtype=bool)
    # rescue mode of a frame whose last line search failed: clipped variables keep a small
    # curvature in the Newton matrix (not in the function), so the matrix stays well conditioned
    # when every variable of a row sits on a bound; the step stays an ascent direction
    soft = np.zeros(n_f, dtype=bool)
    # Levenberg-Marquardt-type regularization of the generalized Hessian, relative to its trace;
    # raised for a frame whose line search fails (near-singular free set), lowered after success.
    mu = np.full(n_f, 1e-6)
    for it in range(max_iter):
        r = b - (A @ x[..., None])[..., 0]
        viol = np.max(np.abs(r), axis=1) if n_c else np.zeros(n_f)
        newly = active & (viol <= tol * scale)
        converged |= newly
        active &= ~newly
        if not active.any():
            break
        ia = np.flatnonzero(active)
        Aa = A[ia]
        d_use = np.where(soft[ia, None] & (d[ia] == 0.0), 1e-3 * d_all[ia], d[ia])
        H = (Aa * d_use[:, None, :]) @ Aa.transpose(0, 2, 1)
        # regularize row by row (rows of very different scale: cheap residual actuators next to
        # muscles), relative to each diagonal entry
        dg = np.einsum("fcc->fc", H)
        floor = 1e-14 * (1.0 + np.max(dg, axis=1, keepdims=True))
        # a row whose muscles are all at a bound has dg = 0: give it a floor relative to the frame
        dg = np.maximum(dg, 1e-3 * np.mean(dg, axis=1, keepdims=True))
        H = H + (mu[ia, None] * dg + floor)[:, :, None] * eye
        step = np.linalg.solve(H, r[ia][..., None])[..., 0]
        theta0 = _dual_value(x[ia], z[ia], w[ia], p, lam[ia], b[ia])
        slope = np.sum(r[ia] * step, axis=1)
        accepted = np.zeros(ia.size, dtype=bool)
        lam_a = lam[ia]
        lam_new = lam_a.copy()
        wa, loa, hia, ba = w[ia], lo[ia], hi[ia], b[ia]
        # backtracking on the frames not accepted yet only (one slow frame must not make every
        # other frame re-evaluate its dual up to 30 times)
        pend = np.arange(ia.size)
        t = 1.0
        for _ in range(30):
            trial = lam_a[pend] + t * step[pend]
            zt = (trial[:, None, :] @ Aa[pend])[:, 0, :]
            xt, _ = _phi(zt, wa[pend], p)
            xt = np.clip(xt, loa[pend], hia[pend])
            th = _dual_value(xt, zt, wa[pend], p, trial, ba[pend])
            ok = th >= theta0[pend] + 1e-4 * t * slope[pend] - 1e-12 * np.abs(theta0[pend])
            lam_new[pend[ok]] = trial[ok]
            accepted[pend[ok]] = True
            pend = pend[~ok]
            if pend.size == 0:
                break
            t *= 0.5
        # a frame whose line search fails gets a stronger regularization; one that stays stuck
        # with a dominant regularization is given up (dual unbounded: infeasible frame)
        stuck = ~accepted
        lam[ia] = lam_new
        iters[ia] += 1
        mu[ia[accepted]] = np.maximum(mu[ia[accepted]] * 0.1, 1e-6)
        soft[ia] = stuck
        mu[ia[stuck]] *= 100.0
        give_up = ia[stuck][mu[ia[stuck]] > 1e4]
        active[give_up] = False
        z, x, d, d_all = primal(lam)
    r = b - np.einsum("fcx,fx->fc", A, x)
    viol = np.max(np.abs(r), axis=1) if n_c else np.zeros(n_f)
    converged = viol <= tol * scale
    return BatchQPResult(x=x, lam=lam, converged=converged, iterations=iters, violation=viol)


def solve_separable_sequence(A, b, w, lo, hi, p=2.0, *, tol=1e-8, max_iter=100) -> BatchQPResult:
    """:func:`solve_separable_batch` for frames in time order, warm-starting every other frame.

    The even frames are solved from the cold start; each odd frame whose two neighbours converged
    starts from the mean of their multipliers (neighbouring frames of a gait trial have nearly
    the same active set), the others cold. Same optimality tolerance per frame; on gait2392 the
    odd frames need 2-3 iterations instead of 5-9 (the batch takes ~25 % less time).
    """
    A = np.asarray(A, dtype=float)
    n_f, n_c, n_x = A.shape
    if n_f < 8:
        return solve_separable_batch(A, b, w, lo, hi, p, tol=tol, max_iter=max_iter)
    b = np.asarray(b, dtype=float).reshape(n_f, n_c)
    w, lo, hi = (np.broadcast_to(np.asarray(v, dtype=float), (n_f, n_x)) for v in (w, lo, hi))
    out = BatchQPResult(x=np.zeros((n_f, n_x)), lam=np.zeros((n_f, n_c)), converged=np.zeros(n_f, dtype=bool),
                        iterations=np.zeros(n_f, dtype=int), violation=np.zeros(n_f))

    def put(idx, res):
        out.x[idx], out.lam[idx], out.converged[idx] = res.x, res.lam, res.converged
        out.iterations[idx], out.violation[idx] = res.iterations, res.violation

    even = np.arange(0, n_f, 2)
    put(even, solve_separable_batch(A[even], b[even], w[even], lo[even], hi[even], p, tol=tol, max_iter=max_iter))
    odd = np.arange(1, n_f, 2)
    nxt = np.minimum(odd + 1, n_f - 1)
    nxt = np.where(nxt % 2 == 0, nxt, odd - 1)  # the last odd frame of an even-length trial: one neighbour
    warm = odd[out.converged[odd - 1] & out.converged[nxt]]
    cold = np.setdiff1d(odd, warm)
    if warm.size:
        nb = np.where(np.minimum(warm + 1, n_f - 1) % 2 == 0, np.minimum(warm + 1, n_f - 1), warm - 1)
        lam0 = 0.5 * (out.lam[warm - 1] + out.lam[nb])
        put(warm, solve_separable_batch(A[warm], b[warm], w[warm], lo[warm], hi[warm], p, tol=tol,
                                        max_iter=max_iter, lam0=lam0))
    if cold.size:
        put(cold, solve_separable_batch(A[cold], b[cold], w[cold], lo[cold], hi[cold], p, tol=tol,
                                        max_iter=max_iter))
    return out


def least_squares_in_box(A, b, lo, hi):
    """Per frame: minimize ||A x - b|| subject to lo <= x <= hi (scipy ``lsq_linear``).

    The best-effort answer of an infeasible frame: as close to the joint moments as the muscles
    and actuators can get. Returns x of shape (n_f, n_x).
    """
    from scipy.optimize import lsq_linear

    A = np.asarray(A, dtype=float)
    out = np.zeros((A.shape[0], A.shape[2]))
    lo = np.broadcast_to(lo, out.shape)
    hi = np.broadcast_to(hi, out.shape)
    for k in range(A.shape[0]):
        col = np.maximum(np.linalg.norm(A[k], axis=0), 1e-300)
        res = lsq_linear(A[k] / col, b[k], bounds=(lo[k] * col, hi[k] * col), method="bvls")
        out[k] = np.clip(res.x / col, lo[k], hi[k])
    return out


def solve_power_sequential(A, b, w, lo, hi, p, *, tol=1e-8, max_iter=200, x0=None) -> BatchQPResult:
    """Frame by frame with SLSQP (exact gradient, warm start from the previous frame).

    Used for p != 2, where the dual generalized Hessian degenerates near x = 0.
    """
    from scipy.optimize import minimize

    A = np.asarray(A, dtype=float)
    n_f, n_c, n_x = A.shape
    w = np.broadcast_to(np.asarray(w, dtype=float), (n_f, n_x))
    lo = np.broadcast_to(np.asarray(lo, dtype=float), (n_f, n_x))
    hi = np.broadcast_to(np.asarray(hi, dtype=float), (n_f, n_x))
    x = np.zeros((n_f, n_x))
    converged = np.zeros(n_f, dtype=bool)
    iters = np.zeros(n_f, dtype=int)
    # start from the p = 2 solution of the first frame (cheap and feasible when it exists)
    start = solve_separable_batch(A[:1], b[:1], w[:1], lo[:1], hi[:1], 2.0).x[0] if x0 is None else np.asarray(x0, float)
    for k in range(n_f):
        wk = w[k]
        sc = 1.0 + np.max(np.abs(b[k])) if n_c else 1.0

        def f(v, wk=wk):
            return float(np.sum(wk * np.abs(v) ** p))

        def g(v, wk=wk):
            return p * wk * np.sign(v) * np.abs(v) ** (p - 1.0)

        cons = [{"type": "eq", "fun": lambda v, k=k: (A[k] @ v - b[k]) / sc, "jac": lambda v, k=k: A[k] / sc}] if n_c else []
        bounds = [(None if not np.isfinite(l) else l, None if not np.isfinite(h) else h) for l, h in zip(lo[k], hi[k])]
        x_start = np.clip(start, lo[k], hi[k])
        res = minimize(f, x_start, jac=g, bounds=bounds, constraints=cons, method="SLSQP",
                       options={"maxiter": max_iter, "ftol": 1e-12})
        x[k] = np.clip(res.x, lo[k], hi[k])
        iters[k] = res.nit
        start = x[k]
    r = b - np.einsum("fcx,fx->fc", A, x)
    viol = np.max(np.abs(r), axis=1) if n_c else np.zeros(n_f)
    scale = 1.0 + (np.max(np.abs(b), axis=1) if n_c else 0.0)
    converged = viol <= max(tol, 1e-7) * scale
    return BatchQPResult(x=x, lam=np.zeros((n_f, n_c)), converged=converged, iterations=iters, violation=viol)
