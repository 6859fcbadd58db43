"""EMG-driven model on knee-grand-challenge-GC5-PS: calibrate on ss1/ss3/ss8, predict ss9/ss11
(the workflows of myoforce.pipeline.emg_driven, and the registry solver on a prepared trial).

Facts used as oracles come from the dataset's PROVENANCE.md (OrigDataStartFrame of each .trc,
the C3D foot-strike times, the nearly flat gracilis channel) and from the model (muscles that do
not cross the knee have zero knee moment arm). Targets of issue 7 are checked where they are met;
missed ones are xfail with the measured shortfall in docs/validation.md.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from myoforce.data import TimeSeries
from myoforce.errors import ChannelError, DataQualityWarning, ModelError
from myoforce.model.muscle_parameters import read_muscle_parameters
from myoforce.pipeline.emg_driven import calibrate_emg_driven, predict_emg_driven
from myoforce.solvers import MuscleProblem, make_solver, reserve_actuators
from myoforce.solvers.emg_driven import PARAMETER_BOUNDS, EMGDrivenModel

DATASET = "knee-grand-challenge-GC5-PS"
CALIBRATION = ("ss1", "ss3", "ss8")
HELD_OUT = ("ss9", "ss11")
# PROVENANCE.md: OrigDataStartFrame of each .trc and the first Left Foot Strike of each C3D (s)
ORIG_START = {"ss1": 618, "ss3": 513, "ss8": 378, "ss9": 505, "ss11": 734}
LEFT_FOOT_STRIKE = {"ss1": 5.142, "ss3": 4.267, "ss8": 3.142, "ss9": 4.200, "ss11": 6.108}


@pytest.fixture(scope="module")
def gc5(shared_data):
    folder = shared_data(DATASET)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        cal = calibrate_emg_driven(folder / "model" / "GC5.osim", [folder / f"PS_ngait_og_{s}.c3d" for s in CALIBRATION])
    predictions = {s: predict_emg_driven(cal.parameters, folder / f"PS_ngait_og_{s}.c3d", forward_shank=True)
                   for s in HELD_OUT}
    return folder, cal, predictions, caught


@pytest.fixture(scope="module")
def gc5_muscles(gc5):
    return read_muscle_parameters(gc5[0] / "model" / "GC5.osim")


def test_time_alignment_from_orig_data_start_frame(gc5):
    _folder, cal, predictions, _w = gc5
    prepared = {p.name.rsplit("_", 1)[-1]: p for p in cal.prepared}
    prepared.update({s: predictions[s].prepared for s in HELD_OUT})
    for s, p in prepared.items():
        # (OrigDataStartFrame - 1) / 120 Hz: the 1-based first frame of the exported window
        assert p.time_offset == pytest.approx((ORIG_START[s] - 1) / 120.0, abs=1e-9)
        # the window starts at left foot strike (C3D event, stored to 1 ms in PROVENANCE.md)
        assert p.data.frame_time[0] == pytest.approx(LEFT_FOOT_STRIKE[s], abs=1.5e-3)
        # moments, geometry and prediction on that (C3D) clock
        np.testing.assert_array_equal(p.data.joint_moments.time, p.data.frame_time)
    for s in HELD_OUT:
        np.testing.assert_array_equal(predictions[s].prediction.moments.time, prepared[s].data.frame_time)
    assert set(cal.report.time_alignment) == {p.name for p in cal.prepared}


def test_flat_gracilis_is_excluded_and_non_knee_muscles_flagged(gc5):
    _folder, cal, _p, caught = gc5
    report = cal.report
    assert "grac_l" in report.excluded and "flat" in report.excluded["grac_l"]
    assert any(issubclass(w.category, DataQualityWarning) and "grac_l" in str(w.message) for w in caught)
    # 16 channels minus the flat gracilis, + semiten/bfsh driven by semimem/bifeml, vasint by the mean of the vasti
    assert len(cal.parameters.muscles) == 18
    # these muscles do not cross the knee: their parameters cannot be identified from knee moments
    for mu in ("tibant_l", "perlong_l", "soleus_l", "addmagMid_l", "glmax2_l", "glmed2_l"):
        assert mu in report.not_identifiable


def test_parameters_finite_and_within_bounds(gc5):
    P = gc5[1].parameters
    for name, (lo, hi, _x0) in PARAMETER_BOUNDS.items():
        v = getattr(P, name)
        assert np.all(np.isfinite(v))
        assert np.all(v >= lo - 1e-9) and np.all(v <= hi + 1e-9), name
    assert P.delay_samples in (10, 20, 30, 40)
    # the preparation options are stored with the model's (predict repeats the preparation)
    assert {"envelope", "lowpass_hz", "flat_fraction", "saturation_fraction", "model", "body_mass",
            "filter_rate_hz", "side"} <= set(P.options)


def test_activations_bounded_on_calibration_trials(gc5):
    """Positive real filter poles give a positive impulse response with unit gain, so u <= max e <= c <= 1."""
    cal = gc5[1]
    for p in cal.prepared:
        a = cal.model.predict(p.data).activations.values
        assert np.all(a >= -1e-12) and np.all(a <= 1 + 1e-12)


def test_held_out_knee_moment_correlation(gc5):
    for s, res in gc5[2].items():
        m = res.metrics["knee_angle_l"]
        assert m["R"] >= 0.8, (s, m)  # issue 7 target
        # metrics recomputed independently from the output columns
        est, ref = res.prediction.model_moment("knee_angle_l"), res.prediction.id_moment("knee_angle_l")
        assert m["R"] == pytest.approx(np.corrcoef(est, ref)[0, 1], rel=1e-12)
        assert m["nRMSE_percent_of_peak"] == pytest.approx(
            100 * np.sqrt(np.mean((est - ref) ** 2)) / np.max(np.abs(ref)), rel=1e-12)


@pytest.mark.xfail(reason="issue 7 target nRMSE <= 15 % not reached on held-out trials (ss9 17.1 %, ss11 17.3 % "
                          "with synergist-driven semiten/bfsh/vasint, chosen by leave-one-trial-out CV; "
                          "18.2/17.0 % before); see docs/validation.md", strict=True)
def test_held_out_knee_moment_nrmse_target(gc5):
    for s, res in gc5[2].items():
        assert res.metrics["knee_angle_l"]["nRMSE_percent_of_peak"] <= 15.0, s


def test_registry_solver_on_a_prepared_trial(gc5, gc5_muscles):
    """make_solver("emg-driven") on a MuscleProblem built from the prepared ss9 (EMG at 1200 Hz, frames
    at 120 Hz): the same forces as the prediction, and with one unbounded reserve per calibrated
    coordinate the reserve is what the model leaves of the ID moment."""
    _folder, cal, predictions, _w = gc5
    res = predictions["ss9"]
    d = res.prepared.data
    P = cal.parameters
    problem = MuscleProblem(joint_moments=d.joint_moments, geometry=d.geometry, muscles=gc5_muscles, emg=d.envelopes,
                            actuators=reserve_actuators(P.coordinates, optimal_force=1.0))
    problem.prepare()  # EMG at its own rate covering the frames is a valid problem
    sol = make_solver("emg-driven", parameters=P).solve(problem)
    assert sol.solver == "emg-driven" and sol.success.all()
    assert sol.muscles == res.prediction.forces.labels
    np.testing.assert_array_equal(sol.forces.values, res.prediction.forces.values)
    np.testing.assert_array_equal(sol.activations.values, res.prediction.activations.values)
    left = res.prediction.id_moment("knee_angle_l") - res.prediction.model_moment("knee_angle_l")
    # least squares with one actuator per coordinate is exact; 1e-9 N*m is round-off of the sums
    np.testing.assert_allclose(sol.reserve_moments.channel("knee_angle_l"), left, atol=1e-9)
    assert np.max(np.abs(left)) > 5.0  # the model does leave something (held-out RMSE ~6 N*m)


def test_bad_input_missing_channel_in_one_trial(gc5, gc5_muscles):
    _folder, cal, _p, _w = gc5
    p0, p1 = (p.data for p in cal.prepared[:2])
    keep = [x for x in p1.envelopes.labels if x != "vaslat"]
    broken = dataclasses.replace(p1, envelopes=p1.envelopes.select(keep))
    fresh = EMGDrivenModel(cal.model.mapping, delays=(20,), n_starts=1)
    with pytest.raises(ChannelError, match="vaslat"):
        fresh.fit([p0, broken], gc5_muscles)


def test_bad_input_different_emg_rates(gc5, gc5_muscles):
    _folder, cal, _p, _w = gc5
    p0, p1 = (p.data for p in cal.prepared[:2])
    t = p1.envelopes.time
    slower = TimeSeries(t[0] + 1.2 * (t - t[0]), p1.envelopes.values, p1.envelopes.labels, "V")  # 1000 Hz
    other = dataclasses.replace(p1, envelopes=slower)
    with pytest.raises(ValueError, match="different EMG rates"):
        EMGDrivenModel(cal.model.mapping, delays=(20,), n_starts=1).fit([p0, other], gc5_muscles)
    with pytest.raises(ValueError, match="calibrated at"):
        cal.model.predict(other)


def test_bad_input_mapping_names_absent_muscle(gc5):
    folder = gc5[0]
    with pytest.raises(ModelError, match="not_a_muscle_l"):
        calibrate_emg_driven(folder / "model" / "GC5.osim", [folder / "PS_ngait_og_ss1.c3d"],
                             mapping={"vaslat_l": "vaslat", "not_a_muscle_l": "rf"})


def test_forward_shank_driven_by_model_moment(gc5):
    """Knee angle of the knee simulation driven by the held-out model moment vs IK, swing only.

    The simulation is the knee row of the full GC5 model with every other coordinate prescribed
    from the 6 Hz-filtered IK and the GRF applied as in inverse dynamics
    (myoforce.model.forward_shank, run by predict_emg_driven(forward_shank=True)). Driven by the
    ID moment it gives back IK over the whole cycle (checked here and in
    tests/model/test_forward_shank_gc5.py); from foot off (GRF zero) the model moment meets the
    issue-7 target r >= 0.95. The whole-cycle target with the model moment is the xfail below.
    """
    for s in HELD_OUT:
        res = gc5[2][s]
        sims, agreement = res.forward_shank, res.summary["forward_shank"]
        swing = sims["model_from_foot_off"]
        assert swing.success
        assert agreement["model_from_foot_off"]["knee_angle"]["r"] >= 0.95, s  # issue 7 target
        # the pipeline's agreement is the correlation of the returned trajectories
        assert agreement["model_from_foot_off"]["knee_angle"]["r"] == pytest.approx(
            np.corrcoef(swing.knee_angle, swing.knee_angle_ik)[0, 1], rel=1e-12)
        # foot off: the first frame without left-foot load, after the stance (PROVENANCE.md: ss9 4.917 s)
        assert res.summary["foot_off_time"] == pytest.approx(swing.time[0] + res.prepared.time_offset, abs=1e-9)
        if s == "ss9":  # the GRF threshold (20 N) against the C3D Left Foot Off event, within 1.5 frames
            assert res.summary["foot_off_time"] == pytest.approx(4.917, abs=1.5 / 120)
        # the same simulation driven by the ID moment is IK: the forward model is not the limit
        # (r >= 0.999: the frame-sampled moment misses the GRF step at foot off, ~1 deg at most;
        # see tests/model/test_forward_shank_gc5.py)
        assert agreement["id"]["knee_angle"]["r"] >= 0.999, s


@pytest.mark.xfail(reason="issue 7 target r >= 0.95 over the whole cycle not reached with the held-out model "
                          "moment (ss9 r 0.06, ss11 r 0.22): open loop in stance, the 6-7 N*m moment error "
                          "makes the knee diverge within 0.15 s (a constant 1 N*m offset on the ID moment "
                          "already gives 6.5 deg RMSE), while the ID moment reproduces IK (r 0.9998); "
                          "see docs/validation.md", strict=True)
def test_forward_shank_full_cycle_target(gc5):
    for s in HELD_OUT:
        assert gc5[2][s].summary["forward_shank"]["model"]["knee_angle"]["r"] >= 0.95, s
