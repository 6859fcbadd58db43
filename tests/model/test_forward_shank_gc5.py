"""Knee forward dynamics on knee-grand-challenge-GC5-PS, driven by OpenSim's inverse-dynamics moment.

Oracle: the IK knee angle itself. The forward equation is the knee row of the full OpenSim
model with every other coordinate prescribed (myoforce.model.forward_shank), so driven by the
inverse-dynamics knee moment of the same (6 Hz-filtered) kinematics and GRF it must give back
those kinematics. Trial ss9 (held out from the EMG-driven calibration; PROVENANCE.md: left foot
strike 4.200 s = first frame, foot off 4.917 s, model/GC5.osim).
"""

from __future__ import annotations

import numpy as np
import pytest

from myoforce.data.kinematics import Kinematics
from myoforce.model.forward_shank import knee_acceleration, shank_foot_inputs, simulate_shank_foot
from myoforce.model.id import inverse_dynamics, read_kinematics
from myoforce.model.ik import differentiate_coordinates
from myoforce.model.osim import load_model

DATASET = "knee-grand-challenge-GC5-PS"
TRIAL = "PS_ngait_og_ss9"
KNEE = "knee_angle_l"


@pytest.fixture(scope="module")
def gc5_ss9(shared_data):
    """IK filtered at 6 Hz and OpenSim ID on it, as the EMG-driven model prepares a trial
    (pipeline.emg_driven.prepare_trial), then the knee simulation's inputs."""
    folder = shared_data(DATASET)
    model = load_model(folder / "model" / "GC5.osim")
    raw = read_kinematics(folder / f"{TRIAL}_kinematics.mot", model)
    keep = [c for c in raw.coordinates.labels if model.coordinate(c).motion_type != "coupled"]
    coords = raw.coordinates.select(keep)
    kin = differentiate_coordinates(coords, lowpass=6.0)
    grf = folder / f"{TRIAL}_kinetics.mot"
    jm = inverse_dynamics(model, Kinematics(coords, raw.speeds.select(keep), raw.accelerations.select(keep)),
                          grf=grf, lowpass=6.0)
    inputs = shank_foot_inputs(model, kin, grf, side="l", lowpass=6.0)
    return kin, jm, inputs


def test_equation_of_motion_inverts_opensim_inverse_dynamics(gc5_ss9):
    """At every frame, the knee acceleration under the ID moment is the IK knee acceleration.

    The knee's generalized force with the patella coupler projected on it is the ID knee moment
    plus the ID moment of its dependent coordinate knee_angle_l_beta (coupler slope 1 in
    GC5.osim). OpenSim's InverseDynamicsSolver computed that moment from the same state, so the
    only differences are round-off and the GRF, which OpenSim splines from its data file in both.
    """
    kin, jm, inp = gc5_ss9
    tau = jm.moments.channel(KNEE) + jm.moments.channel("knee_angle_l_beta")
    qdd = kin.accelerations.channel(KNEE)
    acc = np.array([knee_acceleration(inp, t, q, u, m)
                    for t, q, u, m in zip(inp.time, inp.knee_angle, inp.knee_speed, tau)])
    # |qdd| peaks near 200 rad/s^2 and the effective inertia is ~0.3 kg m^2: 1e-3 rad/s^2 is a
    # moment mismatch of ~3e-4 N m, far below the 0.07 N m beta moment the projection adds
    np.testing.assert_allclose(acc, qdd, atol=1e-3)
    # leaving out the beta share changes the acceleration (the projection matters)
    acc_k = np.array([knee_acceleration(inp, t, q, u, m)
                      for t, q, u, m in zip(inp.time, inp.knee_angle, inp.knee_speed, jm.moments.channel(KNEE))])
    assert np.max(np.abs(acc_k - qdd)) > 1e-2


def test_id_driven_whole_cycle_reproduces_ik(gc5_ss9):
    """Open loop from foot strike over the whole cycle, driven by the ID knee moment.

    The moment is known only on the 120 Hz frames (cubic spline between them). At foot off the
    filtered GRF steps from about 50-80 N to zero between two frames, which the spline cannot
    represent: along IK the needed moment then differs from the spline by up to ~4.4 N m over
    about half a frame, a velocity error of ~4.4 * (1/240) / 0.3 kg m^2 ~ 0.06 rad/s that grows to
    ~0.06 * 0.36 s ~ 0.02 rad (~1.2 deg) by the end of swing. Bounds: max 1.5 deg, RMSE 0.6 deg,
    r >= 0.999. (Driven by the needed moment sampled at 2400 Hz the RMSE is < 1e-4 deg.)
    """
    _kin, jm, inp = gc5_ss9
    sim = simulate_shank_foot(inp, jm.moments.channel(KNEE))
    assert sim.success
    err = sim.knee_angle - sim.knee_angle_ik
    assert np.corrcoef(sim.knee_angle, sim.knee_angle_ik)[0, 1] >= 0.999
    assert np.sqrt(np.mean(err ** 2)) <= np.deg2rad(0.6)
    assert np.max(np.abs(sim.knee_angle - sim.knee_angle_ik)) <= np.deg2rad(1.5)
    # the IK reference is the filtered kinematics' knee angle
    np.testing.assert_array_equal(sim.knee_angle_ik, _kin.coordinates.channel(KNEE))
    # shank centre of mass follows: the knee error times the ~0.2 m knee-to-centre distance
    # (1.5 deg * 0.2 m ~ 5 mm) bounds its error
    com_err = sim.shank_centre_of_mass - sim.shank_centre_of_mass_ik
    assert np.all(np.sqrt(np.mean(com_err ** 2, axis=0)) <= 5e-3)


def test_id_driven_swing_reproduces_ik(gc5_ss9):
    """From foot off (no GRF step inside the interval) the ID moment gives back IK.

    With the projected ID moment (knee + knee_angle_l_beta rows) only the cubic-spline
    interpolation of the smooth swing moment and the integrator tolerance remain: 0.01 deg.
    With the ID knee row alone the patella share b(t) is missing; its effect is at most
    max|b| / I_eff * T^2 / 2 over the swing time T (a constant unbalanced moment on the
    effective knee inertia I_eff, measured here through the equation of motion)."""
    _kin, jm, inp = gc5_ss9
    fy = np.interp(inp.time, inp.grf_time, inp.grf_force[:, 1])
    off = int(np.flatnonzero(fy < 20.0)[0])  # 20 N: the contact threshold of the external loads
    # PROVENANCE.md: ss9 left foot off at 4.917 s on the C3D clock = 0.717 s on the file clock
    assert inp.time[off] == pytest.approx(4.917 - 4.200, abs=1.5 / 120)
    tau_k = jm.moments.channel(KNEE)
    beta = jm.moments.channel("knee_angle_l_beta")
    sim = simulate_shank_foot(inp, tau_k + beta, start=off)
    assert sim.success
    assert np.max(np.abs(sim.knee_angle - sim.knee_angle_ik)) <= np.deg2rad(0.01)
    sim_k = simulate_shank_foot(inp, tau_k, start=off)
    t, q, u = inp.time[off], inp.knee_angle[off], inp.knee_speed[off]
    inertia = 1.0 / (knee_acceleration(inp, t, q, u, 1.0) - knee_acceleration(inp, t, q, u, 0.0))
    duration = inp.time[-1] - inp.time[off]
    bound = np.max(np.abs(beta[off:])) / inertia * duration ** 2 / 2
    assert np.max(np.abs(sim_k.knee_angle - sim_k.knee_angle_ik)) <= bound
    assert np.corrcoef(sim_k.knee_angle, sim_k.knee_angle_ik)[0, 1] >= 0.999
