"""Contract every registered, implemented solver passes (one suite, like scikit-learn's
check_estimator): joint-moment equality or reported tracking error, bounds, output shapes and
labels, determinism, failed frames reported rather than dropped, options stored not validated.

The problem: a planar two-coordinate "leg" with five muscles (one biarticular), moment arms that
vary over 20 frames, rigid-tendon lengths near optimal (so force-length-velocity factors are
~1 and every method is feasible), plus one frame whose knee moment exceeds what the muscles can
produce (infeasible without reserves). It carries EMG envelopes of the five muscles at 4x the
frame rate from 0.25 s before the first frame (what the EMG-driven model reads; the EMG-tracking
method samples them on the frames; the other methods ignore them). The EMG-driven method ("emg-driven") is built with parameters calibrated on this
problem first (CasADi worker, a few seconds); it predicts the moments instead of imposing them,
so it is checked with the tracking methods.
"""

from __future__ import annotations

import functools
import warnings

import numpy as np
import pytest

from myoforce.data import JointMoments, MuscleParameters, MusculotendonGeometry, TimeSeries
from myoforce.errors import ConvergenceWarning
from myoforce.solvers import MuscleProblem, MuscleSolution, available_methods, make_solver, reserve_actuators

NAMES = ("hip_flexor", "hip_extensor", "knee_extensor", "knee_flexor", "biarticular")
COORDS = ("hip_flexion", "knee_angle")
N = 20
DT = 0.05  # 20 frames over 1 s: slow enough for activation dynamics (PHY2)


EMG_RATE = 4 / DT  # Hz


def _emg(t):
    """Envelopes (normalized, 1) of the five muscles at EMG_RATE from t[0] - 0.25 s to t[-1]:
    bursts where each muscle's action is needed by the moments of _problem() (plus a floor)."""
    te = np.arange(round((t[0] - 0.25) * EMG_RATE), round(t[-1] * EMG_RATE) + 1) / EMG_RATE
    s, c = np.sin(2 * np.pi * te / (N * DT)), np.cos(2 * np.pi * te / (N * DT))
    env = (0.05 + np.column_stack([np.maximum(s, 0), np.maximum(-s, 0), np.maximum(c, 0),
                                          np.maximum(-c, 0), np.maximum(-c, 0)]))
    return TimeSeries(te, env, NAMES, "1")


def _problem(*, infeasible_frame=None, actuators=()):
    t = np.arange(N) * DT
    s = np.sin(2 * np.pi * t / (N * DT))
    r = np.zeros((N, 5, 2))
    r[:, 0, 0] = 0.04 + 0.005 * s
    r[:, 1, 0] = -0.05
    r[:, 2, 1] = 0.045 + 0.005 * s
    r[:, 3, 1] = -0.03
    r[:, 4, 0] = -0.03
    r[:, 4, 1] = -0.025
    lopt = np.array([0.10, 0.12, 0.09, 0.11, 0.10])
    lts = np.array([0.20, 0.15, 0.18, 0.30, 0.25])
    lengths = np.tile(lopt + lts, (N, 1))          # fibers at optimal length: f_L = 1
    vel = np.zeros((N, 5))                          # isometric: f_V = 1
    fmax = np.array([800.0, 1200.0, 1500.0, 700.0, 900.0])
    tau = np.column_stack([20.0 * s, 30.0 * np.cos(2 * np.pi * t / (N * DT))])
    if infeasible_frame is not None:
        tau[infeasible_frame, 1] = 500.0          # > 0.05 * 1500 = 75 N*m the knee extensor can give
    geo = MusculotendonGeometry(TimeSeries(t, lengths, NAMES, "m"), TimeSeries(t, vel, NAMES, "m/s"), r, COORDS)
    jm = JointMoments(TimeSeries(t, tau, tuple(f"{c}_moment" for c in COORDS), "N*m"))
    mp = MuscleParameters(NAMES, fmax, lopt, lts, np.zeros(5), np.full(5, 10.0),
                          muscle_class=("Thelen2003Muscle",) * 5)
    return MuscleProblem(joint_moments=jm, geometry=geo, muscles=mp, actuators=actuators, emg=_emg(t))


@functools.lru_cache(maxsize=None)
def _emg_driven_parameters():
    """EMG-driven parameters calibrated on _problem() (both coordinates, delays 0 or 4 samples)."""
    from myoforce.solvers import EMGDrivenModel, EMGDrivenTrial

    p = _problem()
    trial = EMGDrivenTrial("contract", p.emg, p.joint_moments, p.geometry)
    model = EMGDrivenModel({m: m for m in NAMES}, coordinates=COORDS, delays=(0, 4), n_starts=1,
                           max_iterations=3000)
    return model.fit(trial, p.muscles).params_


def _make(method, **options):
    """make_solver(method), with the calibrated parameters for the methods that read the EMG-driven model."""
    if method in ("emg-driven", "emg-assisted"):
        options.setdefault("parameters", _emg_driven_parameters())
    return make_solver(method, **options)


METHODS = available_methods()
#: methods that track (synergy) or predict (emg-driven) the joint moments instead of imposing them
TRACKING = {"synergy", "emg-driven"}
EQUALITY = [m for m in METHODS if m not in TRACKING]


def test_solver_registry_lists_all_names():
    from myoforce.solvers import SOLVERS

    assert set(SOLVERS) == {"so-I", "so-II", "so-III", "so-IV", "so-opensim", "phy1", "phy2", "phy3", "synergy",
                            "emg-driven", "emg-assisted", "dynamic-inverse", "dynamic-inverse-emg"}
    assert {"so-I", "so-II", "so-III", "so-IV", "so-opensim", "phy2", "phy3", "synergy", "emg-driven",
            "emg-assisted", "dynamic-inverse", "dynamic-inverse-emg"} <= set(METHODS)


@pytest.fixture(scope="module")
def solutions():
    p = _problem()
    with warnings.catch_warnings():
        # tracking methods without reserves leave some frames unmet (reported, checked below)
        warnings.simplefilter("ignore", ConvergenceWarning)
        return p, {m: _make(m).solve(p) for m in METHODS}


@pytest.mark.parametrize("method", METHODS)
def test_solver_contract_shapes_labels_units(method, solutions):
    p, sols = solutions
    s = sols[method]
    assert isinstance(s, MuscleSolution)
    assert s.solver == method
    for ts, unit in ((s.activations, "1"), (s.excitations, "1"), (s.forces, "N")):
        assert ts.labels == NAMES and ts.n_frames == N and set(ts.units) == {unit}
        np.testing.assert_array_equal(ts.time, p.time)
    assert s.reserve_moments.labels == COORDS and s.constraint_violation.labels == COORDS
    assert s.success.shape == s.status.shape == s.objective.shape == (N,)
    assert "total" in s.timing
    assert isinstance(s.message, str) and s.message


@pytest.mark.parametrize("method", sorted(TRACKING & set(METHODS)))
def test_solver_contract_tracking_error_reported(method, solutions):
    p, sols = solutions
    s = sols[method]
    gf = np.einsum("fmc,fm->fc", p.geometry.moment_arms, s.forces.values)
    # the reported violation is exactly what the forces leave unmet (1e-9 N*m: round-off)
    np.testing.assert_allclose(s.constraint_violation.values, p.joint_moments.moments.values - gf, atol=1e-9)
    tol = s.options["success_tolerance"]
    np.testing.assert_array_equal(s.success, np.abs(s.constraint_violation.values).max(axis=1) <= tol)
    a = s.activations.values
    assert np.all((a >= 0) & (a <= 1))


def test_solver_contract_synergy_vectors(solutions):
    s = solutions[1]["synergy"]
    W = s.details["synergy_vectors"]
    assert W.shape == (3, len(NAMES)) and np.all(W >= 0)
    np.testing.assert_allclose(W.sum(axis=1), 1.0, rtol=1e-12)


@pytest.mark.parametrize("method", EQUALITY)
def test_solver_contract_moment_equality_and_bounds(method, solutions):
    p, sols = solutions
    s = sols[method]
    assert s.success.all(), s.message
    gf = np.einsum("fmc,fm->fc", p.geometry.moment_arms, s.forces.values)
    # 1e-5 N*m: solvers stop at a relative equality tolerance of 1e-8 (SLSQP/HiGHS ~1e-7)
    np.testing.assert_allclose(gf, p.joint_moments.moments.values, atol=1e-5)
    np.testing.assert_allclose(s.constraint_violation.values, 0.0, atol=1e-5)
    f, a = s.forces.values, s.activations.values
    assert np.all(f >= -1e-9)
    if method != "emg-assisted":
        # emg-assisted uses the calibrated improved Hill strength (damping, length scales): its force
        # at full activation may exceed F_max; its bound is a <= 1 (below) and its own strength
        # (test_solver_contract_emg_assisted_*)
        assert np.all(f <= p.muscles.max_isometric_force * (1 + 1e-9) + 1e-9)
    assert np.all((a >= -1e-12) & (a <= 1 + 1e-12))
    assert np.all((s.excitations.values >= -1e-12) & (s.excitations.values <= 1 + 1e-12))


@pytest.mark.parametrize("method", METHODS)
def test_solver_contract_deterministic(method, solutions):
    p, sols = solutions
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        again = _make(method).solve(p)
    np.testing.assert_array_equal(again.forces.values, sols[method].forces.values)


@pytest.mark.parametrize("method", EQUALITY)
def test_solver_contract_failed_frame_reported_not_dropped(method):
    p = _problem(infeasible_frame=7)
    with pytest.warns(ConvergenceWarning):
        s = _make(method).solve(p)
    assert s.n_frames == N
    assert not s.success[7] and s.status[7] != 0
    assert abs(s.constraint_violation.values[7, 1]) > 1.0
    assert np.all(np.isfinite(s.forces.values))
    # with reserves the same frame is feasible and the reserve use is reported
    pr = _problem(infeasible_frame=7, actuators=reserve_actuators(COORDS, optimal_force=1.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConvergenceWarning)
        sr = _make(method).solve(pr)
    assert sr.success.all()
    assert abs(sr.reserve_moments.values[7, 1]) > 1.0
    assert any(r["frame"] == 7 and r["coordinate"] == "knee_angle" for r in sr.reserve_report(1.0))


@pytest.mark.parametrize("method", METHODS)
def test_solver_contract_constructor_only_stores(method):
    solver = make_solver(method, exponent=-5)   # invalid, but the constructor must not judge it
    assert solver.get_params()["exponent"] == -5
    with pytest.raises(ValueError, match="exponent"):
        solver.solve(_problem())


@pytest.mark.parametrize("method", METHODS)
def test_solver_contract_muscle_moments_close_the_balance(method, solutions):
    """``muscle_moments`` is R·F per coordinate, and muscles + reserves + unmet part = ID moments."""
    p, sols = solutions
    s = sols[method]
    mm = s.muscle_moments(p.geometry)
    assert mm.labels == COORDS and set(mm.units) == {"N*m"} and mm.n_frames == N
    # an independent sum over muscles, written out: rounding only
    by_hand = sum(p.geometry.moment_arms[:, i, :] * s.forces.values[:, [i]] for i in range(len(NAMES)))
    np.testing.assert_allclose(mm.values, by_hand, rtol=1e-13, atol=1e-12)
    total = mm.values + s.reserve_moments.values + s.constraint_violation.values
    np.testing.assert_allclose(total, p.joint_moments.moments.values, rtol=0, atol=1e-9)
    knee = s.muscle_moments(p.geometry, "N*m", coordinates=["knee_angle"])
    np.testing.assert_array_equal(knee.values[:, 0], mm.channel("knee_angle"))


def test_muscle_moments_refuse_other_frames_and_unknown_units(solutions):
    from myoforce.errors import ChannelError

    p, sols = solutions
    s = sols["so-II"]
    g = p.geometry
    short = MusculotendonGeometry(g.lengths.with_values(g.lengths.values[:5], time=g.time[:5]),
                                  g.velocities.with_values(g.velocities.values[:5], time=g.time[:5]),
                                  g.moment_arms[:5], g.coordinates)
    with pytest.raises(ValueError, match="5 frames"):
        s.muscle_moments(short)
    with pytest.raises(ChannelError, match="ankle"):
        s.muscle_moments(g, coordinates=["ankle"])
    extra = MusculotendonGeometry(g.lengths, g.velocities, np.concatenate([g.moment_arms, g.moment_arms[:, :, :1]], axis=2),
                                  g.coordinates + ("other",))
    with pytest.raises(ValueError, match="other.*units="):
        s.muscle_moments(extra)
    assert s.muscle_moments(extra, ["N*m", "N*m", "N"]).units == ("N*m", "N*m", "N")


def test_solver_contract_emg_driven_reserves_take_what_the_model_leaves():
    """emg-driven predicts the moments: with one unbounded reserve per coordinate the reserves are
    exactly the ID moment minus the muscle moment, the violation is 0 and every frame succeeds; the
    muscles are those of the solve without actuators (the model does not use them). With reserves
    bounded at 1 N*m the rest is the violation and decides success."""
    p = _problem()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        bare = _make("emg-driven").solve(p)
    left = p.joint_moments.moments.values - np.einsum("fmc,fm->fc", p.geometry.moment_arms, bare.forces.values)
    assert np.max(np.abs(left)) > 1.0  # the model does leave something here
    pr = _problem(actuators=reserve_actuators(COORDS, optimal_force=1.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConvergenceWarning)
        s = _make("emg-driven").solve(pr)
    np.testing.assert_array_equal(s.forces.values, bare.forces.values)
    # one actuator per coordinate: the bounded least squares is exact (1e-9 N*m: round-off)
    np.testing.assert_allclose(s.reserve_moments.values, left, atol=1e-9)
    np.testing.assert_allclose(s.constraint_violation.values, 0.0, atol=1e-9)
    assert s.success.all()
    pb = _problem(actuators=reserve_actuators(COORDS, optimal_force=1.0, max_control=1.0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        sb = _make("emg-driven").solve(pb)
    np.testing.assert_allclose(sb.reserve_moments.values, np.clip(left, -1.0, 1.0), atol=1e-9)
    np.testing.assert_allclose(sb.constraint_violation.values, left - np.clip(left, -1.0, 1.0), atol=1e-9)
    np.testing.assert_array_equal(sb.success, np.abs(sb.constraint_violation.values).max(axis=1) <= 1.0)


def test_solver_contract_emg_driven_excitations_are_the_scaled_delayed_emg():
    """e = c ŝ(t - d) on the frames: each envelope divided by its calibration peak, d EMG samples
    earlier (held at the first sample before the recording), times c. Every frame falls on an EMG
    sample here (4 per frame from sample 20), so no interpolation enters the hand formula."""
    p, P = _problem(), _emg_driven_parameters()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        s = _make("emg-driven").solve(p)
    assert P.channels == NAMES
    idx = np.clip(20 + 4 * np.arange(N) - P.delay_samples, 0, None)
    peaks = np.array([P.emg_peaks[m] for m in NAMES])
    np.testing.assert_allclose(s.excitations.values, P.coefficient * p.emg.values[idx] / peaks, rtol=1e-12)


def test_solver_contract_emg_assisted_free_reserves_give_the_shrunk_emg_activations():
    """With reserves that cost (almost) nothing the muscles are not needed for the moments: each
    EMG muscle's activation minimizes w (a - â)² + a², i.e. a = w â / (w + 1) (closed form)."""
    p = _problem(actuators=reserve_actuators(COORDS, optimal_force=1.0))
    P = _emg_driven_parameters()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        a_hat = _make("emg-driven").solve(p).activations.values
        for w in (0.5, 10.0):
            s = _make("emg-assisted", emg_weight=w, moment_weight=1e-10).solve(p)
            # 1e-6: the reserves' residual cost (1e-10 x moments of O(10-100) N*m squared) and the QP tolerance
            np.testing.assert_allclose(s.activations.values, w * a_hat / (w + 1.0), atol=1e-6)
    assert P.muscles == NAMES


def test_solver_contract_emg_assisted_follows_emg_more_with_a_larger_weight():
    """Without actuators the moments are imposed; a larger w_emg brings the activations closer to
    the EMG-driven ones (RMS deviation strictly decreasing), and the EMG-driven forces at â enter
    exactly: at w_emg -> large the muscle moment stays the imposed one."""
    p = _problem()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        a_hat = _make("emg-driven").solve(p).activations.values
        ok = np.ones(N, dtype=bool)
        devs = []
        for w in (0.1, 1.0, 10.0, 100.0):
            s = _make("emg-assisted", emg_weight=w).solve(p)
            ok &= s.success
            devs.append(float(np.sqrt(np.mean((s.activations.values - a_hat)[s.success] ** 2))))
    assert ok.sum() >= N - 1  # the infeasible-free problem: at most the one frame the muscles cannot meet
    assert all(d1 > d2 for d1, d2 in zip(devs, devs[1:])), devs
