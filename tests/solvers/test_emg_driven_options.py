"""EMG-driven model options on synthetic data, NumPy side only (no calibration):
``normalization="trial_peak"`` and the validation of ``regularization`` / ``normalization``.

Oracles: invariances derived by hand (dividing the envelope by the trial's own peak makes the
model blind to a constant gain of that trial's EMG) and the prediction chain evaluated with the
calibration-peak divisor set to the trial's own peaks (the same numbers by construction).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from myoforce.data import JointMoments, MusculotendonGeometry, TimeSeries
from myoforce.errors import ChannelError, ModelError
from myoforce.solvers.emg_driven import EMGDrivenModel, EMGDrivenParameters, EMGDrivenTrial

CHANNELS = ("ch0", "ch1")
MUSCLES = ("m0_l", "m1_l")


def _trial(gain=1.0) -> EMGDrivenTrial:
    rate, n = 1000.0, 1200
    t = np.arange(n) / rate
    env = np.column_stack([0.2 + 0.15 * np.sin(2 * np.pi * 1.1 * t) ** 2, 0.1 + 0.3 * np.cos(2 * np.pi * 0.7 * t) ** 2])
    env = gain * env
    frame_time = t[100:1100:10]  # 100 Hz frames inside the EMG
    nf = frame_time.size
    lengths = np.column_stack([0.39 + 0.02 * np.sin(2 * np.pi * frame_time), 0.36 - 0.015 * np.sin(2 * np.pi * frame_time)])
    velocities = np.gradient(lengths, frame_time, axis=0)
    arms = np.zeros((nf, 2, 1))
    arms[:, :, 0] = [-0.04, 0.03]
    return EMGDrivenTrial(
        name="synthetic", envelopes=TimeSeries(t, env, CHANNELS, "V"),
        joint_moments=JointMoments(TimeSeries(frame_time, np.sin(frame_time)[:, None], ["knee_angle_l"], "N*m")),
        geometry=MusculotendonGeometry(TimeSeries(frame_time, lengths, MUSCLES, "m"),
                                       TimeSeries(frame_time, velocities, MUSCLES, "m/s"), arms, ("knee_angle_l",)),
        quality={c: "ok" for c in CHANNELS})


def _params(normalization: str, peaks) -> EMGDrivenParameters:
    two = lambda v: np.array([v, v], dtype=float)  # noqa: E731
    return EMGDrivenParameters(
        muscles=MUSCLES, channels=CHANNELS, coefficient=np.array([0.6, 0.4]), damping=two(0.1),
        optimal_fiber_length_scale=two(1.0), tendon_slack_length_scale=two(1.0), gamma1=two(-0.6), gamma2=two(-0.3),
        shape_factor=two(-1.0), optimal_length_factor=two(0.15), delay_samples=20, emg_rate=1000.0,
        emg_peaks=dict(zip(CHANNELS, peaks)), max_isometric_force=np.array([3000.0, 1500.0]),
        optimal_fiber_length=np.array([0.09, 0.11]), tendon_slack_length=np.array([0.30, 0.25]),
        pennation_angle_at_optimal=np.array([0.05, 0.2]), max_contraction_velocity=two(10.0),
        coordinates=("knee_angle_l",), identifiable=np.ones(2, bool),
        options={"normalization": normalization, "filter_rate_hz": 100.0, "body_mass": 75.0})


def _moment(normalization, trial, peaks=(1.0, 1.0)):
    model = EMGDrivenModel.from_parameters(_params(normalization, peaks))
    return model.predict(trial).model_moment("knee_angle_l")


def test_trial_peak_prediction_ignores_a_constant_emg_gain():
    """ŝ = s / max(s): a trial recorded with 3x the electrode gain gives the same moments."""
    base, loud = _trial(1.0), _trial(3.0)
    np.testing.assert_allclose(_moment("trial_peak", loud), _moment("trial_peak", base), rtol=1e-12)
    # with the calibration peak as the divisor the gain reaches the activations (3x the excitation)
    assert np.max(np.abs(_moment("calibration_peak", loud) - _moment("calibration_peak", base))) > 1.0


def test_trial_peak_equals_calibration_peak_set_to_the_trial_peaks():
    tr = _trial(1.0)
    own = tuple(float(np.max(tr.envelopes.channel(c))) for c in CHANNELS)
    np.testing.assert_allclose(_moment("trial_peak", tr), _moment("calibration_peak", tr, peaks=own), rtol=1e-12)


def test_trial_peak_refuses_an_all_zero_envelope():
    tr = _trial(1.0)
    zero = tr.envelopes.values.copy()
    zero[:, 1] = 0.0
    tr = dataclasses.replace(tr, envelopes=tr.envelopes.with_values(zero))
    with pytest.raises(ChannelError, match="ch1"):
        _moment("trial_peak", tr)


@pytest.mark.parametrize("kw, err, match", [
    ({"normalization": "mvc"}, ValueError, "normalization"),
    ({"regularization": -1.0}, ValueError, "regularization"),
    ({"regularization": {"not_a_parameter": 1.0}}, ValueError, "not_a_parameter"),
    ({"regularization": {"damping": float("nan")}}, ValueError, "damping"),
    ({"regularization": "strong"}, TypeError, "regularization"),
    ({"activation_parameters": "mixed"}, ValueError, "activation_parameters"),
    ({"activation_parameters": ("shape",)}, ValueError, "shape"),
    ({"activation_parameters": 3}, TypeError, "activation_parameters"),
])
def test_option_validation(kw, err, match):
    with pytest.raises(err, match=match):
        EMGDrivenModel({}, **kw).check_options()


#: the model's muscles (what the mapping resolution reads)
MODEL_MUSCLES = ("semimem_l", "semiten_l", "bflh_l", "bfsh_l", "vaslat_l", "vasint_l", "vasmed_l", "semiten_r")


RECORDED = {"semimem_l": "semimem", "bflh_l": "bifeml", "vaslat_l": "vaslat", "vasmed_l": "vasmed"}


def test_auto_synergists_drive_unrecorded_muscles_from_the_neighbour_channel():
    got = EMGDrivenModel(RECORDED).muscle_channels(MODEL_MUSCLES)
    assert got == dict(RECORDED, semiten_l="semimem", bfsh_l="bifeml", vasint_l="vasmed+vaslat")
    # a muscle with its own channel keeps it; a synergist without EMG gives nothing
    own = EMGDrivenModel({"semiten_l": "semimem", "vasint_l": "vasmed", "bflh_l": "bifeml"})
    assert own.muscle_channels(MODEL_MUSCLES) == {"semiten_l": "semimem", "vasint_l": "vasmed", "bflh_l": "bifeml",
                                                      "bfsh_l": "bifeml"}
    # an excluded channel removes the recorded muscle and its synergist
    ex = EMGDrivenModel(RECORDED, exclude_channels=["semimem"])
    assert "semimem_l" not in ex.muscle_channels(MODEL_MUSCLES) and "semiten_l" not in ex.muscle_channels(MODEL_MUSCLES)


def test_synergists_off_or_explicit():
    assert EMGDrivenModel(RECORDED, synergists=None).muscle_channels(MODEL_MUSCLES) == RECORDED
    explicit = EMGDrivenModel(RECORDED, synergists={"vasint_l": "vasmed_l"})
    assert explicit.muscle_channels(MODEL_MUSCLES) == dict(RECORDED, vasint_l="vasmed")
    right = EMGDrivenModel(RECORDED, side="r")  # the table follows side: semimem_r is absent
    assert right.muscle_channels(MODEL_MUSCLES) == RECORDED


def test_synergists_validation():
    with pytest.raises(ModelError, match="not_a_muscle"):
        EMGDrivenModel(RECORDED, synergists={"not_a_muscle": "vasmed_l"}).muscle_channels(
            MODEL_MUSCLES)
    with pytest.raises(ValueError, match="synergists"):
        EMGDrivenModel({}, synergists="nearest").check_options()
    with pytest.raises(TypeError, match="synergists"):
        EMGDrivenModel({}, synergists=3).check_options()


def test_synergist_of_several_muscles_is_driven_by_their_joined_channel():
    multi = EMGDrivenModel(RECORDED, synergists={"vasint_l": ("vasmed_l", "vaslat_l")})
    assert multi.muscle_channels(MODEL_MUSCLES) == dict(RECORDED, vasint_l="vasmed+vaslat")
    # an excluded (or unrecorded) part leaves the mean of the others; all excluded: not driven
    ex = EMGDrivenModel(RECORDED, synergists={"vasint_l": ("vasmed_l", "vaslat_l")},
                        exclude_channels=["vasmed"])
    assert ex.muscle_channels(MODEL_MUSCLES)["vasint_l"] == "vaslat"
    ex2 = EMGDrivenModel(RECORDED, synergists={"vasint_l": ("vasmed_l", "vaslat_l")},
                         exclude_channels=["vasmed", "vaslat"])
    assert "vasint_l" not in ex2.muscle_channels(MODEL_MUSCLES)
    with pytest.raises(ModelError, match="not_a_muscle"):
        EMGDrivenModel(RECORDED, synergists={"vasint_l": ("vasmed_l", "not_a_muscle")}
                       ).muscle_channels(MODEL_MUSCLES)
    with pytest.raises(TypeError, match="vasint_l"):
        EMGDrivenModel(RECORDED, synergists={"vasint_l": 3}).muscle_channels(MODEL_MUSCLES)


def test_joined_channel_prediction_equals_a_channel_holding_the_mean_of_the_normalized_envelopes():
    """Muscle m1 driven by "ch0+ch1" gives the moments of m1 driven by a recorded channel whose
    envelope is (s0 / p0 + s1 / p1) / 2 with peak divisor 1 (the definition, built by hand here)."""
    tr = _trial(1.0)
    peaks = (0.4, 0.7)  # arbitrary calibration peaks (V), different so that the per-part division matters
    joined = dataclasses.replace(_params("calibration_peak", peaks), channels=("ch0", "ch0+ch1"))
    got = EMGDrivenModel.from_parameters(joined).predict(tr).model_moment("knee_angle_l")
    env = tr.envelopes.values
    mean = 0.5 * (env[:, 0] / peaks[0] + env[:, 1] / peaks[1])
    hand_env = np.column_stack([env[:, 0] / peaks[0], mean])  # both channels with peak divisor 1
    hand_trial = dataclasses.replace(tr, envelopes=tr.envelopes.with_values(hand_env))
    ref = EMGDrivenModel.from_parameters(_params("calibration_peak", (1.0, 1.0)))
    expected = ref.predict(hand_trial).model_moment("knee_angle_l")
    # same float operations up to the order of one division: agreement to rounding (1e-12 relative)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12 * np.max(np.abs(expected)))
    # and it differs from driving m1 by ch1 alone (the mean matters)
    alone = EMGDrivenModel.from_parameters(_params("calibration_peak", peaks))
    assert np.max(np.abs(alone.predict(tr).model_moment("knee_angle_l") - got)) > 1.0


def test_calibration_arrays_of_a_joined_channel_and_its_peaks():
    """fit's side: the calibration EMG column of "ch0+ch1" is the mean of the parts' envelopes
    each divided by its own peak (hand formula), and peaks are looked up per recorded part."""
    tr = _trial(1.0)
    peaks = {"ch0": 0.4, "ch1": 0.7}
    arr = EMGDrivenModel._trial_arrays(tr, MUSCLES, ("ch0", "ch0+ch1"), peaks, (), ("knee_angle_l",))
    env = tr.envelopes.values
    np.testing.assert_allclose(arr.emg[:, 1], 0.5 * (env[:, 0] / 0.4 + env[:, 1] / 0.7), rtol=1e-14)
    np.testing.assert_allclose(arr.emg[:, 0], env[:, 0] / 0.4, rtol=1e-14)
    own = EMGDrivenModel._peaks(tr, ("ch0", "ch0+ch1"), {}, "trial_peak")
    assert own == {"ch0": float(env[:, 0].max()), "ch1": float(env[:, 1].max())}
