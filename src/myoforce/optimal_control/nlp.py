"""Transcription of a :class:`~.problem.MuscleRedundancyOCP` into one sparse NLP, solved by IPOPT.

Runs where CasADi can be imported: call :func:`solve_ocp` through
:func:`myoforce.backends.call_with_casadi` (plain data in, plain data out).

Variables, per phase (n_grid collocation points, n_mesh mesh points, n_m muscles, n_a actuators):

====================  ====================  ============================================
block                 points                when
====================  ====================  ============================================
``activations``       n_grid                always (the controls without activation dynamics)
``excitations``       n_grid or n_mesh      activation dynamics
``tendon_forces``     n_grid                elastic tendon: f̃_T in [0, 5]
``tendon_controls``   n_grid                elastic tendon: w in [-1, 1], d f̃_T/dt = 10 w
``actuator_controls`` n_grid or n_mesh      reserve and residual actuators
``parameters``        shared by the phases  (EMG scale factors)
====================  ====================  ============================================

Excitations and actuator controls are variables at mesh points only when
``ocp.interpolate_control_midpoints`` (Hermite–Simpson, with states): they then take the mean of
the interval's ends at midpoints (:func:`.collocation.control_interpolation_matrix`). Without any
state (rigid tendon, no activation dynamics) every variable is free at every collocation point,
and the problem separates into one static optimization per point.

Each block is a CasADi MX matrix of shape (n_columns, n_points): the NLP's variables are ordered
point by point. The muscle physics is one SX function of a point's muscle vectors (activation
derivative, tendon equilibrium), built from :mod:`.muscle_model` and ``map``-ped over the points,
so CasADi differentiates the small per-point function (building the Rajagopal walk's NLP takes
~0.6 s; one SX graph of the whole NLP took 16 s). Constraints: collocation defects of the states
(:func:`.collocation.defects`), the tendon equilibrium at every point (elastic), the initial
activation a(t0) = u(t0) (``steady_initial_activation``) and the generalized-force equality at
every point, each coordinate's row divided by its ``moment_scale``; the muscle moments are one
sparse product (n_grid n_coordinates x n_grid n_muscles, the nonzero moment arms only). IPOPT
gets the exact sparse Jacobian and Hessian of the Lagrangian and MUMPS.

When the strict problem fails (IPOPT reports anything but success or acceptable success) and
``ipopt.relax_on_failure`` is set, the generalized-force rows get slacks s⁺, s⁻ >= 0 with the
exact penalty ``penalty * sum (s⁺ + s⁻)`` (per point, scaled rows): where the constraints can be
met the slacks are zero, elsewhere they show by how much and where they cannot.
"""

from __future__ import annotations

import time as _time

import numpy as np

from ..backends import import_casadi
from .collocation import control_interpolation_matrix, defects, quadrature_weights
from .muscle_model import activation_derivative, tendon_equilibrium_residual
from .problem import NORMALIZED_TENDON_FORCE_BOUNDS, TENDON_FORCE_DERIVATIVE_SCALE, MuscleRedundancyOCP

__all__ = ["solve_ocp", "CONVERGED_STATUSES"]


class _SingleThreadedMumpsBlas:
    """MUMPS's BLAS (the OpenBLAS bundled with the casadi wheel) single-threaded inside the block.

    The KKT factorizations are many dense fronts of a few hundred rows: OpenBLAS threads add little
    there and, on a machine whose cores are busy, spin. Measured on the Rajagopal problem under
    load (2 cores, load average ~12): IPOPT wall time 17.7-21.2 s single-threaded against
    26.6-34.4 s with OpenBLAS's default threads, CPU 2.9-3.1 s against 3.5-3.8 s. The previous
    count is restored on exit; a no-op where the library is not found.
    """

    def __enter__(self):
        import ctypes
        import os

        self._lib, self._saved = None, None
        ca = import_casadi()
        path = os.path.join(os.path.dirname(ca.__file__), "libcasadi-tp-openblas.so.0")
        try:
            lib = ctypes.CDLL(path)
            self._saved = int(lib.openblas_get_num_threads())
            lib.openblas_set_num_threads(1)
            self._lib = lib
        except (OSError, AttributeError):  # another casadi build: leave its threads alone
            pass
        return self

    def __exit__(self, *exc):
        if self._lib is not None:
            self._lib.openblas_set_num_threads(self._saved)
        return False

#: IPOPT return statuses that count as converged
CONVERGED_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


class _Builder:
    """Collects variable and constraint blocks, keeps their positions for unpacking.

    Variables are given in the NumPy orientation (points on axis 0) and stored transposed, as
    CasADi MX of shape (n_columns, n_points): ``map`` runs along columns, and the column-major
    ``vec`` then orders the NLP's variables point by point (all muscles of point 0, then 1 ...).
    """

    def __init__(self, ca):
        self.ca = ca
        self.vars = []   # (key, sym, lb, ub, x0) with lb/ub/x0 in the MX orientation
        self.cons = []   # (key, expr, lb, ub)

    def variable(self, key, rows, cols, lb, ub, x0, *, transpose=True):
        lb = np.broadcast_to(np.asarray(lb, dtype=float), (rows, cols))
        ub = np.broadcast_to(np.asarray(ub, dtype=float), (rows, cols))
        x0 = np.clip(np.broadcast_to(np.asarray(x0, dtype=float), (rows, cols)), lb, ub)
        if transpose:
            lb, ub, x0, rows, cols = lb.T, ub.T, x0.T, cols, rows
        sym = self.ca.MX.sym(key.replace("/", "_"), rows, cols)
        self.vars.append((key, sym, lb, ub, x0, transpose))
        return sym

    def constraint(self, key, expr, lb=0.0, ub=0.0):
        self.cons.append((key, expr, lb, ub))

    def vector(self):
        ca = self.ca
        x = ca.vertcat(*[ca.vec(v[1]) for v in self.vars])
        lbx = np.concatenate([v[2].reshape(-1, order="F") for v in self.vars])
        ubx = np.concatenate([v[3].reshape(-1, order="F") for v in self.vars])
        x0 = np.concatenate([v[4].reshape(-1, order="F") for v in self.vars])
        g = ca.vertcat(*[ca.vec(c[1]) for c in self.cons])
        lbg = np.concatenate([np.broadcast_to(c[2], (c[1].numel(),)) for c in self.cons]) if self.cons else np.zeros(0)
        ubg = np.concatenate([np.broadcast_to(c[3], (c[1].numel(),)) for c in self.cons]) if self.cons else np.zeros(0)
        return x, lbx, ubx, x0, g, lbg, ubg

    def unpack(self, values, blocks):
        """Block name -> ndarray (variables back in the NumPy orientation)."""
        out, k = {}, 0
        for item in blocks:
            key, sym = item[0], item[1]
            n = sym.numel()
            arr = np.asarray(values[k:k + n], dtype=float).reshape(sym.shape, order="F")
            out[key] = arr.T if (len(item) > 5 and item[5]) else arr
            k += n
        return out


def _sparse_moment_matrix(ca, R: np.ndarray):
    """B with vec(M) = B vec(F), F (n_m, n_g) and M (n_c, n_g) column-major:
    M[c, j] = sum_i R[j, i, c] F[i, j]."""
    n_g, n_m, n_c = R.shape
    j, i, c = np.nonzero(R)
    rows = (c + n_c * j).tolist()
    cols = (i + n_m * j).tolist()
    return ca.DM.triplet(rows, cols, R[j, i, c].tolist(), n_g * n_c, n_g * n_m)


def _power(x, p):
    return x * x if p == 2.0 else (x * x) ** (p / 2.0)


def _point_functions(ca, ocp: MuscleRedundancyOCP):
    """Per-point CasADi functions of column vectors (one entry per muscle), built in SX from
    :mod:`.muscle_model` (which works on (n_points, n_muscles) rows) and mapped over points."""
    n_m = ocp.n_muscles
    col = lambda name: ca.SX.sym(name, n_m, 1)
    out = {}
    if ocp.activation_dynamics:
        a, u = col("a"), col("u")
        out["activation"] = ca.Function("activation_derivative", [a, u],
                                        [activation_derivative(ocp.activation_groups, a.T, u.T).T])
    if ocp.tendon == "elastic":
        ft, dft, a, lmt, vmt = col("ft"), col("dft"), col("a"), col("lmt"), col("vmt")
        inputs = [ft, dft, a, lmt, vmt]
        if ocp.mt_calibration is not None:
            # calibrated l_opt and l_TS are inputs of the per-point function (repeated over points)
            lopt, lts = col("lopt"), col("lts")
            inputs += [lopt, lts]
            lopt_v, lts_v = lopt.T, lts.T
        else:
            lopt_v, lts_v = ocp.optimal_fiber_length, ocp.tendon_slack_length
        mt = dict(optimal_fiber_length=lopt_v, tendon_slack_length=lts_v,
                  pennation_angle_at_optimal=ocp.pennation_angle_at_optimal,
                  max_contraction_velocity=ocp.max_contraction_velocity)
        res = tendon_equilibrium_residual(ocp.curve_groups, ft.T, dft.T, a.T, lmt.T, vmt.T, **mt).T
        out["equilibrium"] = ca.Function("tendon_equilibrium", inputs, [res])
    return out


def _transcribe(ocp: MuscleRedundancyOCP, *, relaxed: bool):
    ca = import_casadi()
    b = _Builder(ca)
    n_m = ocp.n_muscles
    amin = np.asarray(ocp.min_activation, dtype=float)[None, :]
    amax = float(ocp.max_activation)
    fmax = np.asarray(ocp.max_isometric_force, dtype=float)
    w = ocp.cost
    p_exp = float(w.exponent)
    funcs = _point_functions(ca, ocp)
    params = None
    if ocp.parameters:
        params = b.variable("parameters", len(ocp.parameters), 1, [[q.lower] for q in ocp.parameters],
                            [[q.upper] for q in ocp.parameters], [[q.guess] for q in ocp.parameters],
                            transpose=False)
    J = 0
    mtc = ocp.mt_calibration
    if mtc is not None:
        lopt_col, lts_col = mtc.symbolic_lengths(ca, ocp, params)
        b.constraint("mt_feasibility", mtc.feasibility(ocp, lopt_col, lts_col), 0.0, np.inf)
        J = J + mtc.similarity_penalty(ocp, params)
    for ph in ocp.phases:
        mesh = ph.mesh
        n_g, n_mesh, n_a = mesh.n_grid, mesh.n_intervals + 1, ph.actuators.n_actuators
        tag = f"{ph.name}/"
        has_states = ocp.activation_dynamics or ocp.tendon == "elastic"
        # controls: variables at mesh points (mean at Hermite-Simpson midpoints) when the phase has
        # states and ocp.interpolate_control_midpoints, else at every collocation point
        on_mesh = has_states and ocp.interpolate_control_midpoints and mesh.scheme == "hermite-simpson"
        n_u = n_mesh if on_mesh else n_g
        Pt = ca.sparsify(ca.DM(control_interpolation_matrix(mesh).T)) if on_mesh else None
        grid_of = (lambda U: ca.mtimes(U, Pt)) if on_mesh else (lambda U: U)
        rows = mesh.mesh_index if on_mesh else slice(None)
        g0 = ph.guess
        A = b.variable(tag + "activations", n_g, n_m, amin, amax, g0.activations)
        if ocp.activation_dynamics:
            E = b.variable(tag + "excitations", n_u, n_m, amin, amax, g0.excitations[rows])
            Eg = grid_of(E)
            Adot = funcs["activation"].map(n_g)(A, Eg)
            b.constraint(tag + "activation_defects", defects(mesh, A.T, Adot.T))
            if ocp.steady_initial_activation:
                b.constraint(tag + "initial_activation", A[:, 0] - Eg[:, 0])
        else:
            Eg = A
        Cg = None
        if n_a:
            C = b.variable(tag + "actuator_controls", n_u, n_a, ph.actuators.lower[None, :],
                           ph.actuators.upper[None, :], g0.actuator_controls[rows])
            Cg = grid_of(C)
        if ocp.tendon == "elastic":
            lo, hi = NORMALIZED_TENDON_FORCE_BOUNDS
            FT = b.variable(tag + "tendon_forces", n_g, n_m, lo, hi, g0.tendon_forces)
            # the tendon-force derivative is free at every collocation point (Moco's derivative
            # variables): interpolated at midpoints it would over-determine the midpoint equilibrium
            Wg = b.variable(tag + "tendon_controls", n_g, n_m, -1.0, 1.0, g0.tendon_force_derivatives)
            dft = TENDON_FORCE_DERIVATIVE_SCALE * Wg
            b.constraint(tag + "tendon_defects", defects(mesh, FT.T, dft.T))
            eq_in = [FT, dft, A, ca.DM(ph.lengths.T), ca.DM(ph.velocities.T)]
            if mtc is not None:
                eq_in += [ca.repmat(lopt_col, 1, n_g), ca.repmat(lts_col, 1, n_g)]
            b.constraint(tag + "tendon_equilibrium", funcs["equilibrium"].map(n_g)(*eq_in))
            F = FT * ca.repmat(ca.DM(fmax), 1, n_g)
        else:
            Wg = None
            F = A * ca.DM(ph.active_strength.T) + ca.DM(ph.passive_force.T)
        n_c = len(ph.coordinates)
        if n_c:
            B = _sparse_moment_matrix(ca, ph.moment_arms)
            M = ca.reshape(ca.mtimes(B, ca.vec(F)), n_c, n_g)
            if n_a:
                S = ca.DM((ph.actuators.optimal_force[:, None] * ph.actuators.coordinate_map).T)  # (n_c, n_a)
                M = M + ca.mtimes(ca.sparsify(S), Cg)
            inv_scale = ca.repmat(ca.DM(1.0 / ph.moment_scale), 1, n_g)
            residual = (M - ca.DM(ph.generalized_forces.T)) * inv_scale
            tracked = ph.moment_bounds is not None
            if tracked and w.moment_tracking > 0:
                L_track = w.moment_tracking * ca.sum1(residual * residual)
            else:
                L_track = None
            if tracked:
                bound = np.asarray(ph.moment_bounds, dtype=float) / ph.moment_scale
                finite = [k for k in range(n_c) if np.isfinite(bound[k])]
                if finite:
                    rows = residual[finite, :]
                    if relaxed:
                        Sp = b.variable(tag + "slack_plus", n_g, len(finite), 0.0, np.inf, 0.0)
                        Sm = b.variable(tag + "slack_minus", n_g, len(finite), 0.0, np.inf, 0.0)
                        rows = rows + Sp - Sm
                        J = J + ocp.ipopt.relaxation_penalty * (ca.sum1(ca.sum2(Sp)) + ca.sum1(ca.sum2(Sm)))
                    lim = np.repeat(bound[finite][:, None], n_g, axis=1).reshape(-1, order="F")
                    b.constraint(tag + "moments", rows, -lim, lim)
            elif relaxed:
                Sp = b.variable(tag + "slack_plus", n_g, n_c, 0.0, np.inf, 0.0)
                Sm = b.variable(tag + "slack_minus", n_g, n_c, 0.0, np.inf, 0.0)
                residual = residual + Sp - Sm
                J = J + ocp.ipopt.relaxation_penalty * (ca.sum1(ca.sum2(Sp)) + ca.sum1(ca.sum2(Sm)))
            if not tracked:
                b.constraint(tag + "moments", residual)
        else:
            L_track = None
        # integrand at every collocation point, a row (1, n_g)
        if w.effort is None:
            L = ca.sum1(_power(Eg, p_exp))
        else:
            L = ca.sum1(_power(Eg, p_exp) * ca.repmat(ca.DM(np.asarray(w.effort, dtype=float)), 1, n_g))
        if L_track is not None:
            L = L + L_track
        if n_a:
            L = L + w.actuator * ca.sum1(_power(Cg, p_exp))
        if ocp.emg_muscles and w.emg > 0:
            cols = list(ocp.emg_muscles)
            scale = ca.vertcat(*[params[ocp.parameter_index(s)] if isinstance(s, str) else ca.DM(float(s))
                                 for s in ocp.emg_scale])
            diff = Eg[cols, :] - ca.repmat(scale, 1, n_g) * ca.DM(ph.emg.T)
            L = L + w.emg * ca.sum1(diff * diff)
        if Wg is not None and w.tendon_force_derivative > 0:
            L = L + w.tendon_force_derivative * ca.sum1(Wg * Wg)
        J = J + ca.mtimes(L, ca.DM(quadrature_weights(mesh)))
    return b, J


def _solve(ocp: MuscleRedundancyOCP, *, relaxed: bool) -> dict:
    ca = import_casadi()
    t0, c0 = _time.perf_counter(), _time.process_time()
    b, J = _transcribe(ocp, relaxed=relaxed)
    x, lbx, ubx, x0, g, lbg, ubg = b.vector()
    s = ocp.ipopt
    # the cost is an integral over time (~ duration x one point's integrand): scaled by
    # n_points / duration for IPOPT, so that one point's terms are O(1) against the barrier
    n_points = sum(ph.n_grid for ph in ocp.phases)
    duration = sum(float(ph.time[-1] - ph.time[0]) for ph in ocp.phases)
    opts = {
        "ipopt.obj_scaling_factor": n_points / duration,
        "print_time": False,
        "ipopt.print_level": int(s.print_level),
        "ipopt.sb": "yes",
        "ipopt.tol": float(s.tolerance),
        "ipopt.constr_viol_tol": float(s.constraint_tolerance),
        "ipopt.max_iter": int(s.max_iterations),
        "ipopt.mu_strategy": s.mu_strategy,
        "ipopt.linear_solver": "mumps",
    }
    solver = ca.nlpsol("muscle_redundancy", "ipopt", {"x": x, "f": J, "g": g}, opts)
    t1, c1 = _time.perf_counter(), _time.process_time()
    with _SingleThreadedMumpsBlas():
        res = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    t2, c2 = _time.perf_counter(), _time.process_time()
    stats = solver.stats()
    # IPOPT may end up to bound_relax_factor (1e-8) outside the bounds: put the result back inside
    xv = np.clip(np.asarray(res["x"].full()).reshape(-1), lbx, ubx)
    gv = np.asarray(res["g"].full()).reshape(-1)
    values = b.unpack(xv, b.vars)
    cons = b.unpack(gv, b.cons)
    return {
        "variables": values,
        "constraints": cons,
        "status": str(stats.get("return_status", "unknown")),
        "success": bool(stats.get("success", False)) or stats.get("return_status") in CONVERGED_STATUSES,
        "iterations": max(int(stats.get("iter_count", 0)), 0),
        "objective": float(res["f"]),
        "n_variables": int(x.numel()),
        "n_constraints": int(g.numel()),
        # wall and CPU seconds of this process (the worker): CPU is the steadier number on a busy machine
        "timing": {"build": t1 - t0, "solve": t2 - t1, "build_cpu": c1 - c0, "solve_cpu": c2 - c1},
        "relaxed": relaxed,
    }


def solve_ocp(ocp: MuscleRedundancyOCP) -> dict:
    """Transcribe and solve ``ocp``; plain data out (runs in the CasADi worker).

    Returns
    -------
    dict
        ``strict``: the result of the problem as posed; ``relaxed``: the exact-penalty problem's
        result when the strict one failed and ``ocp.ipopt.relax_on_failure``, else None. Each
        result holds ``variables`` (block name -> ndarray), ``constraints`` (block name -> values
        of the transcribed rows), ``status`` (IPOPT's return status), ``success``,
        ``iterations``, ``objective``, ``n_variables``, ``n_constraints``, ``timing`` (s).
    """
    if not isinstance(ocp, MuscleRedundancyOCP):
        raise TypeError(f"solve_ocp expects a MuscleRedundancyOCP, got {type(ocp).__name__}")
    strict = _solve(ocp, relaxed=False)
    relaxed = None
    if not strict["success"] and ocp.ipopt.relax_on_failure:
        relaxed = _solve(ocp, relaxed=True)
    return {"strict": strict, "relaxed": relaxed}
