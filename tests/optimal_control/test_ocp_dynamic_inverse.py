"""dynamic-inverse on a small planar problem: tendon and activation options, EMG tracking, meshes,
several phases in one NLP, option checks.

The problem: two coordinates, five muscles (one biarticular), smooth moments over 0.6 s
(31 frames at 50 Hz), musculotendon lengths that vary around l_TS + l_opt with consistent
velocities. Tolerances are stated where they are used; IPOPT stops at tol 1e-4 with constraint
rows met to 1e-6 of each coordinate's peak moment (here 30 N*m: 3e-5 N*m).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from myoforce.data import JointMoments, MuscleParameters, MusculotendonGeometry, TimeSeries
from myoforce.errors import ChannelError
from myoforce.optimal_control import DynamicInverse, MuscleRedundancyOCP, solve_ocp
from myoforce.optimal_control.solution import build_solution
from myoforce.solvers import MuscleProblem, make_solver

NAMES = ("hip_flexor", "hip_extensor", "knee_extensor", "knee_flexor", "biarticular")
COORDS = ("hip_flexion", "knee_angle")


def leg_problem(n=31, dt=0.02, *, emg=False, scale=1.0):
    t = np.arange(n) * dt
    w = 2 * np.pi / (n * dt)
    s, c = np.sin(w * t), np.cos(w * t)
    r = np.zeros((n, 5, 2))
    r[:, 0, 0], r[:, 1, 0] = 0.04 + 0.005 * s, -0.05
    r[:, 2, 1], r[:, 3, 1] = 0.045 + 0.005 * s, -0.03
    r[:, 4, 0], r[:, 4, 1] = -0.03, -0.025
    lopt = np.array([0.10, 0.12, 0.09, 0.11, 0.10])
    lts = np.array([0.20, 0.15, 0.18, 0.30, 0.25])
    q = np.column_stack([0.3 * s, 0.5 * (1 - c)])            # rad
    qd = np.column_stack([0.3 * w * c, 0.5 * w * s])
    lengths = lopt + lts - np.einsum("fmc,fc->fm", r, q - q.mean(axis=0))
    vel = -np.einsum("fmc,fc->fm", r, qd)
    fmax = np.array([800.0, 1200.0, 1500.0, 700.0, 900.0]) * scale
    tau = np.column_stack([20.0 * s, 30.0 * c])
    geo = MusculotendonGeometry(TimeSeries(t, lengths, NAMES, "m"), TimeSeries(t, vel, NAMES, "m/s"), r, COORDS)
    jm = JointMoments(TimeSeries(t, tau, tuple(f"{x}_moment" for x in COORDS), "N*m"))
    mp = MuscleParameters(NAMES, fmax, lopt, lts, np.array([0.0, 0.1, 0.05, 0.0, 0.0]), np.full(5, 10.0),
                          muscle_class=("DeGrooteFregly2016Muscle",) * 5)
    e = None
    if emg:
        e = TimeSeries(t, np.column_stack([0.5 + 0.5 * s, 0.5 - 0.5 * c]), ("hip_flexor", "EMG_knee"), "1")
    return MuscleProblem(joint_moments=jm, geometry=geo, muscles=mp, emg=e)


def _moment_residual(p, sol):
    gf = np.einsum("fmc,fm->fc", p.geometry.moment_arms, sol.forces.values)
    return p.joint_moments.moments.values - gf - sol.reserve_moments.values


@pytest.fixture(scope="module")
def problem():
    return leg_problem()


def test_ocp_elastic_tendon_meets_every_constraint(problem):
    sol = make_solver("dynamic-inverse").solve(problem)
    ocp = sol.details["ocp"]
    assert sol.success.all() and ocp.success, sol.message
    ph = ocp.phases[0]
    # generalized forces: 1e-6 of the 30 N*m peak (IPOPT's rows), checked in N*m at the frames
    np.testing.assert_allclose(_moment_residual(problem, sol), 0.0, atol=1e-4)
    # tendon equilibrium and defects to IPOPT's constraint tolerance (normalized units)
    assert np.abs(ph.equilibrium_violation).max() < 1e-5
    assert max(np.abs(d).max() for d in ph.defect_violation.values()) < 1e-5
    # forces are the tendon forces; activation starts at steady state (a(0) = u(0))
    np.testing.assert_allclose(sol.forces.values, ph.tendon_forces * problem.muscles.max_isometric_force, rtol=1e-12)
    assert abs(ph.activations[0] - ph.excitations[0]).max() < 1e-6
    assert np.all(ph.tendon_forces >= 0) and np.all(np.abs(ph.tendon_force_derivatives) <= 10 + 1e-9)


def test_ocp_stiff_tendon_approaches_rigid(problem):
    from dataclasses import replace

    stiff = replace(problem, muscles=problem.muscles.replace(
        extras={"tendon_strain_at_max_isometric_force": np.full(5, 0.002)}))
    elastic = make_solver("dynamic-inverse").solve(stiff)
    rigid = make_solver("dynamic-inverse", tendon="rigid").solve(stiff)
    assert elastic.success.all() and rigid.success.all()
    # a 0.2 % tendon strain changes fiber lengths by <= 0.2 % of l_TS (<= 0.6 mm): activations
    # agree to a few percent (observed ~0.003 RMS)
    d = elastic.activations.values - rigid.activations.values
    assert np.sqrt(np.mean(d ** 2)) < 0.02


def test_ocp_hermite_simpson_and_trapezoidal_agree(problem):
    hs = make_solver("dynamic-inverse", tendon="rigid").solve(problem)
    tr = make_solver("dynamic-inverse", tendon="rigid", transcription="trapezoidal").solve(problem)
    assert hs.success.all() and tr.success.all()
    assert hs.details["ocp"].phases[0].scheme == "hermite-simpson"
    # the same problem on the same 31 points, two discretizations of the activation dynamics
    d = hs.activations.values - tr.activations.values
    assert np.sqrt(np.mean(d ** 2)) < 0.02


def test_ocp_no_activation_dynamics_is_static_optimization(problem):
    """Without states every point is a static optimization: IPOPT's answer equals the static
    family's batched dual QP solver on the same strengths (solve_box_qp, exact to 1e-8)."""
    from myoforce.optimal_control.muscle_model import degroote_curve_groups, rigid_tendon_strength
    from myoforce.solvers.static_optimization import solve_box_qp

    dyn = make_solver("dynamic-inverse", tendon="rigid", activation_dynamics=False).solve(problem)
    assert dyn.success.all()
    np.testing.assert_array_equal(dyn.excitations.values, dyn.activations.values)
    mp = problem.muscles
    active, passive = rigid_tendon_strength(
        degroote_curve_groups(mp), problem.geometry.lengths.values, problem.geometry.velocities.values,
        max_isometric_force=mp.max_isometric_force, optimal_fiber_length=mp.optimal_fiber_length,
        tendon_slack_length=mp.tendon_slack_length, pennation_angle_at_optimal=mp.pennation_angle_at_optimal,
        max_contraction_velocity=mp.max_contraction_velocity)
    R = problem.geometry.moment_arms
    A = np.einsum("fmc,fm->fcm", R, active)
    b = problem.joint_moments.moments.values - np.einsum("fmc,fm->fc", R, passive)
    x, status, _ = solve_box_qp(A, b, np.ones(5), np.zeros(5), np.ones(5), 2.0)
    assert np.all(status == 0)
    # IPOPT (tol 1e-4, interior point) against the exact QP: activations to 1e-3
    np.testing.assert_allclose(dyn.activations.values, x, atol=1e-3)


def test_ocp_user_mesh_interpolates_between_points(problem):
    sol = make_solver("dynamic-inverse", tendon="rigid", mesh_interval=0.1).solve(problem)
    ocp = sol.details["ocp"]
    ph = ocp.phases[0]
    assert ph.mesh_points.size == 7 and ph.time.size == 13          # 0.6 s / 0.1 s, Hermite-Simpson
    assert sol.n_frames == problem.n_frames and sol.success.all()
    # frames that are collocation points take their values; the others lie between them
    for k, t in enumerate(problem.time):
        j = np.flatnonzero(np.abs(ph.time - t) < 1e-9)
        if j.size:
            np.testing.assert_allclose(sol.activations.values[k], ph.activations[j[0]], atol=1e-12)
    # between points the generalized force is not imposed: its residual is reported, not hidden
    np.testing.assert_allclose(sol.constraint_violation.values, _moment_residual(problem, sol), atol=1e-9)


def test_ocp_initial_activation_free_or_steady(problem):
    free = make_solver("dynamic-inverse", tendon="rigid", initial_activation="free").solve(problem)
    steady = make_solver("dynamic-inverse", tendon="rigid").solve(problem)
    a_s, u_s = steady.activations.values[0], steady.excitations.values[0]
    assert np.abs(a_s - u_s).max() < 1e-6
    # free costs nothing at t0, so the objective cannot be larger than with the constraint
    assert free.details["total_objective"] <= steady.details["total_objective"] + 1e-6


def test_ocp_emg_tracking_estimates_scales_within_bounds():
    p = leg_problem(emg=True)
    emg_map = {"hip_flexor": "hip_flexor", "knee_extensor": "EMG_knee"}
    sol = make_solver("dynamic-inverse-emg", tendon="rigid", emg_map=emg_map, emg_weight=500.0).solve(p)
    assert sol.success.all(), sol.message
    params = sol.details["parameters"]
    assert set(params) == {"emg_scale/hip_flexor", "emg_scale/knee_extensor"}
    assert all(0.05 - 1e-9 <= v <= 1.0 + 1e-9 for v in params.values())
    plain = make_solver("dynamic-inverse", tendon="rigid").solve(p)
    emg = p.emg.values
    for j, m in enumerate(("hip_flexor", "knee_extensor")):
        i = NAMES.index(m)
        r_track = np.corrcoef(sol.excitations.values[:, i], emg[:, j])[0, 1]
        r_plain = np.corrcoef(plain.excitations.values[:, i], emg[:, j])[0, 1]
        assert r_track > r_plain          # tracking moves the excitations towards the EMG's shape
    fixed = make_solver("dynamic-inverse-emg", tendon="rigid", emg_map=emg_map,
                        emg_scale={"hip_flexor": 0.3, "knee_extensor": 0.4}).solve(p)
    assert fixed.details["parameters"] == {} and fixed.success.all()


def test_ocp_emg_tracking_input_errors():
    p = leg_problem(emg=True)
    with pytest.raises(ChannelError, match="EMG_knee"):
        make_solver("dynamic-inverse-emg").solve(p)              # a channel that is not a muscle
    with pytest.raises(ValueError, match="MuscleProblem.emg"):
        make_solver("dynamic-inverse-emg").solve(leg_problem())   # no EMG at all
    with pytest.raises(ValueError, match="no factor"):
        make_solver("dynamic-inverse-emg", emg_map={"hip_flexor": "hip_flexor"},
                    emg_scale={"knee_flexor": 0.5}).solve(p)


@pytest.mark.parametrize("options,match", [
    (dict(tendon="springy"), "tendon"), (dict(transcription="euler"), "transcription"),
    (dict(muscle_model="opensim"), "tendon='rigid'"), (dict(mesh_interval=0.0), "mesh_interval"),
    (dict(exponent=1.5), "exponent"), (dict(initial_activation="high"), "initial_activation"),
    (dict(min_activation=1.0), "min_activation"), (dict(activation_dynamics="yes"), "activation_dynamics"),
])
def test_ocp_options_checked_in_solve(problem, options, match):
    solver = DynamicInverse(**options)           # stored only
    assert all(solver.get_params()[k] == v for k, v in options.items())
    with pytest.raises((ValueError, TypeError), match=match):
        solver.solve(problem)


def test_ocp_two_phases_in_one_nlp_equal_two_solves():
    """Several trials in one problem (the calibration that builds on this layer): without shared
    parameters the phases are independent, so one NLP must give each phase's own solution."""
    from dataclasses import replace

    from myoforce.backends import call_with_casadi

    solver = DynamicInverse(tendon="rigid")
    ocp_a, _ = solver.build(leg_problem(n=21, scale=1.5))
    ocp_b, _ = solver.build(leg_problem(n=25, scale=1.3))
    joint = replace(ocp_a, phases=(replace(ocp_a.phases[0], name="a"), replace(ocp_b.phases[0], name="b")))
    assert isinstance(joint, MuscleRedundancyOCP)
    both = build_solution(joint, call_with_casadi(solve_ocp, joint), moment_tolerance=1e-3)
    alone_a = build_solution(ocp_a, call_with_casadi(solve_ocp, ocp_a), moment_tolerance=1e-3)
    alone_b = build_solution(ocp_b, call_with_casadi(solve_ocp, ocp_b), moment_tolerance=1e-3)
    assert both.success and [p.name for p in both.phases] == ["a", "b"]
    # independent local problems: equal to IPOPT's tolerance (1e-4 on the scaled NLP error)
    np.testing.assert_allclose(both.phase("a").activations, alone_a.phases[0].activations, atol=2e-3)
    np.testing.assert_allclose(both.phase("b").activations, alone_b.phases[0].activations, atol=2e-3)
    assert abs(both.objective - alone_a.objective - alone_b.objective) < 1e-3 * both.objective
