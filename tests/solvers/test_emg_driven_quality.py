"""EMG channel checks of the EMG-driven trial preparation (flat, saturated) and the default channel
mapping, on synthetic signals."""

from __future__ import annotations

import numpy as np

from myoforce.data.timeseries import TimeSeries
from myoforce.signal.emg import emg_envelope
from myoforce.pipeline.emg_driven import channel_quality, default_mapping


def _raw():
    rng = np.random.default_rng(1)
    t = np.arange(2400) / 1200.0
    burst = 0.5 + 0.5 * np.sin(2 * np.pi * t)
    good = 0.1 * burst * rng.standard_normal(t.size)
    flat = 1e-4 * rng.standard_normal(t.size)
    clipped = np.clip(0.4 * burst * rng.standard_normal(t.size), -0.05, 0.05)  # rails at +-0.05 V
    return TimeSeries(t, np.column_stack([good, good[::-1], flat, clipped]), ["a", "b", "flat", "clip"], "V")


def test_flat_and_saturated_channels_are_flagged():
    raw = _raw()
    env = emg_envelope(raw, "hp30_lp6_o4")
    q = channel_quality(raw, env, flat_fraction=0.02, saturation_fraction=0.01)
    assert q == {"a": "ok", "b": "ok", "flat": "flat", "clip": "saturated"}


def test_default_mapping_gc5_names():
    channels = ["gracilis", "semimem", "bifeml", "vasmed", "rf", "unknown"]
    model = ["grac_l", "semimem_l", "bflh_l", "vasmed_l", "recfem_l", "grac_r"]
    assert default_mapping(channels, model, "l") == {"grac_l": "gracilis", "semimem_l": "semimem",
                                                     "bflh_l": "bifeml", "vasmed_l": "vasmed", "recfem_l": "rf"}
