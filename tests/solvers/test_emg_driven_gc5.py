"""EMG-driven model on knee-grand-challenge-GC5-PS: calibrate on ss1/ss3/ss8, predict ss9/ss11.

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

from myoforce.errors import ChannelError, DataQualityWarning, ModelError
from myoforce.solvers._emg_driven_casadi import PARAMETER_BOUNDS
from myoforce.solvers.emg_driven import EMGDrivenModel

DATASET = "knee-grand-challenge-GC5-PS"
CALIBRATION = ("ss1", "ss3", "ss8")
HELD_OUT = ("ss9", "ss11")
# PROVENANCE.md: OrigDataStartFrame of each .trc and the first Left Foot Strike of each C3D (s)
ORIG_START = {"ss1": 618, "ss3": 513, "ss8": 378, "ss9": 505, "ss11": 734}
LEFT_FOOT_STRIKE = {"ss1": 5.142, "ss3": 4.267, "ss8": 3.142, "ss9": 4.200, "ss11": 6.108}


@pytest.fixture(scope="module")
def gc5(shared_data):
    folder = shared_data(DATASET)
    model = EMGDrivenModel(folder / "model" / "GC5.osim")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model.fit([folder / f"PS_ngait_og_{s}.c3d" for s in CALIBRATION])
    predictions = {s: model.predict(folder / f"PS_ngait_og_{s}.c3d") for s in HELD_OUT}
    return folder, model, predictions, caught


def test_time_alignment_from_orig_data_start_frame(gc5):
    _folder, model, predictions, _w = gc5
    prepared = {p.name.rsplit("_", 1)[-1]: p for p in model.prepared_}
    prepared.update({s: predictions[s].prepared for s in HELD_OUT})
    for s, p in prepared.items():
        # (OrigDataStartFrame - 1) / 120 Hz: the 1-based first frame of the exported window
        assert p.time_offset == pytest.approx((ORIG_START[s] - 1) / 120.0, abs=1e-9)
        # the window starts at left foot strike (C3D event, stored to 1 ms in PROVENANCE.md)
        assert p.frame_time[0] == pytest.approx(LEFT_FOOT_STRIKE[s], abs=1.5e-3)


def test_flat_gracilis_is_excluded_and_non_knee_muscles_flagged(gc5):
    _folder, model, _p, caught = gc5
    report = model.calibration_report_
    assert "grac_l" in report.excluded and "flat" in report.excluded["grac_l"]
    assert any(issubclass(w.category, DataQualityWarning) and "grac_l" in str(w.message) for w in caught)
    # 16 channels minus the flat gracilis, + semiten/bfsh driven by semimem/bifeml, vasint by the mean of the vasti
    assert len(model.params_.muscles) == 18
    # these muscles do not cross the knee: their parameters cannot be identified from knee moments
    for mu in ("tibant_l", "perlong_l", "soleus_l", "addmagMid_l", "glmax2_l", "glmed2_l"):
        assert mu in report.not_identifiable


def test_parameters_finite_and_within_bounds(gc5):
    P = gc5[1].params_
    for name, (lo, hi, _x0) in PARAMETER_BOUNDS.items():
        v = getattr(P, name)
        assert np.all(np.isfinite(v))
        assert np.all(v >= lo - 1e-9) and np.all(v <= hi + 1e-9), name
    assert P.delay_samples in (10, 20, 30, 40)


def test_activations_bounded_on_calibration_trials(gc5):
    """Positive real filter poles give a positive impulse response with unit gain, so u <= max e <= c <= 1."""
    model = gc5[1]
    for p in model.prepared_:
        a = model._predict_prepared(p).activations.values
        assert np.all(a >= -1e-12) and np.all(a <= 1 + 1e-12)


def test_held_out_knee_moment_correlation(gc5):
    for s, pred in gc5[2].items():
        m = pred.metrics["knee_angle_l"]
        assert m["R"] >= 0.8, (s, m)  # issue 7 target
        # metrics recomputed independently from the output columns
        est, ref = pred.model_moment("knee_angle_l"), pred.id_moment("knee_angle_l")
        assert m["R"] == pytest.approx(np.corrcoef(est, ref)[0, 1], rel=1e-12)
        assert m["nRMSE_percent_of_peak"] == pytest.approx(
            100 * np.sqrt(np.mean((est - ref) ** 2)) / np.max(np.abs(ref)), rel=1e-12)


@pytest.mark.xfail(reason="issue 7 target nRMSE <= 15 % not reached on held-out trials (ss9 17.1 %, ss11 17.3 % "
                          "with synergist-driven semiten/bfsh/vasint, chosen by leave-one-trial-out CV; "
                          "18.2/17.0 % before); see docs/validation.md", strict=True)
def test_held_out_knee_moment_nrmse_target(gc5):
    for s, pred in gc5[2].items():
        assert pred.metrics["knee_angle_l"]["nRMSE_percent_of_peak"] <= 15.0, s


def test_bad_input_missing_channel_in_one_trial(gc5):
    _folder, model, _p, _w = gc5
    p0, p1 = model.prepared_[:2]
    keep = [x for x in p1.envelopes.labels if x != "vaslat"]
    broken = dataclasses.replace(p1, envelopes=p1.envelopes.select(keep))
    fresh = EMGDrivenModel(model.model, delays=(20,), n_starts=1)
    with pytest.raises(ChannelError, match="vaslat"):
        fresh.fit([p0, broken])


def test_bad_input_different_emg_rates(gc5):
    _folder, model, _p, _w = gc5
    p0, p1 = model.prepared_[:2]
    other = dataclasses.replace(p1, emg_rate=1000.0)
    with pytest.raises(ValueError, match="different EMG rates"):
        EMGDrivenModel(model.model, delays=(20,), n_starts=1).fit([p0, other])
    with pytest.raises(ValueError, match="calibrated at"):
        model._predict_prepared(other)


def test_bad_input_mapping_names_absent_muscle(gc5):
    folder = gc5[0]
    bad = EMGDrivenModel(gc5[1].model, mapping={"vaslat_l": "vaslat", "not_a_muscle_l": "rf"})
    with pytest.raises(ModelError, match="not_a_muscle_l"):
        bad.fit([folder / "PS_ngait_og_ss1.c3d"])


def test_forward_shank_driven_by_model_moment(gc5):
    """Knee angle of the knee simulation driven by the held-out model moment vs IK, swing only.

    The simulation is the knee row of the full GC5 model with every other coordinate prescribed
    from the 6 Hz-filtered IK and the GRF applied as in inverse dynamics
    (myoforce.model.forward_shank). Driven by the ID moment it gives back IK over the whole
    cycle (checked here and in tests/model/test_forward_shank_gc5.py); from foot off (GRF zero)
    the model moment meets the issue-7 target r >= 0.95. The whole-cycle target with the model
    moment is the xfail below.
    """
    from myoforce.model.forward_shank import shank_foot_inputs, simulate_shank_foot

    _folder, model, predictions, _w = gc5
    for s in HELD_OUT:
        pred = predictions[s]
        inp = shank_foot_inputs(model._model(), pred.prepared.kinematics, pred.prepared.files.grf)
        fy = np.interp(inp.time, inp.grf_time, inp.grf_force[:, 1])
        off = int(np.flatnonzero(fy < 20.0)[0])  # first frame without left-foot load (20 N threshold)
        sim = simulate_shank_foot(inp, pred.model_moment("knee_angle_l"), start=off)
        assert sim.success
        assert sim.metrics["knee_angle"]["r"] >= 0.95, s  # issue 7 target
        # the same simulation driven by the ID moment is IK: the forward model is not the limit
        # (r >= 0.999: the frame-sampled moment misses the GRF step at foot off, ~1 deg at most;
        # see tests/model/test_forward_shank_gc5.py)
        sim_id = simulate_shank_foot(inp, pred.id_moment("knee_angle_l"))
        assert sim_id.metrics["knee_angle"]["r"] >= 0.999, s


@pytest.mark.xfail(reason="issue 7 target r >= 0.95 over the whole cycle not reached with the held-out model "
                          "moment (ss9 r 0.06, ss11 r 0.22): open loop in stance, the 6-7 N*m moment error "
                          "makes the knee diverge within 0.15 s (a constant 1 N*m offset on the ID moment "
                          "already gives 6.5 deg RMSE), while the ID moment reproduces IK (r 0.9998); "
                          "see docs/validation.md", strict=True)
def test_forward_shank_full_cycle_target(gc5):
    from myoforce.model.forward_shank import shank_foot_inputs, simulate_shank_foot

    _folder, model, predictions, _w = gc5
    for s in HELD_OUT:
        pred = predictions[s]
        inp = shank_foot_inputs(model._model(), pred.prepared.kinematics, pred.prepared.files.grf)
        sim = simulate_shank_foot(inp, pred.model_moment("knee_angle_l"))
        assert sim.metrics["knee_angle"]["r"] >= 0.95, s
