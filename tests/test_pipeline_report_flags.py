"""Plausibility flags (pipeline/flags.py): for each flag one case that raises it and one that does not.

The thresholds are the published limits documented in docs/report.md (OrthoLoad / D'Lima 2013 for
contact forces, OpenSim's best-practice checklist for reserves and marker errors, Hicks et al. 2015
for residuals); each case puts the value clearly on one side of its limit, so the tests check the
comparison and the bookkeeping, not a tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest

from myoforce.data import TimeSeries
from myoforce.pipeline import flags
from myoforce.validation.references import IN_VIVO_WALKING_PEAKS, in_vivo_band, joint_kind

T = np.linspace(0.0, 1.0, 101)
BW = 700.0  # N


def _ts(cols: dict, unit="1"):
    return TimeSeries(T, np.column_stack(list(cols.values())), list(cols), unit)


def test_contact_above_in_vivo():
    hip_peak = IN_VIVO_WALKING_PEAKS["hip"].high  # 282 %BW
    ok = {"hip_r_on_femur_r_in_femur_r": np.full(101, 0.9 * hip_peak / 100 * BW)}
    high = {"hip_r_on_femur_r_in_femur_r": np.full(101, 1.3 * hip_peak / 100 * BW),
            "knee_r_on_tibia_r_in_tibia_r": np.full(101, 2.0 * BW),          # 200 %BW: below 280
            "ankle_r_on_talus_r_in_talus_r": np.full(101, 9.0 * BW)}          # no in-vivo band: never flagged
    assert flags.contact_flags("so-II", T, ok, BW) == []
    raised = flags.contact_flags("so-II", T, high, BW)
    assert [f["joint"] for f in raised] == ["hip_r_on_femur_r_in_femur_r"]
    assert raised[0]["value"] == pytest.approx(1.3 * hip_peak) and raised[0]["threshold"] == hip_peak
    # only the analysed side's joints, and only over its cycles
    assert flags.contact_flags("so-II", T, high, BW, sides=("Left",)) == []
    spike = {"knee_l_on_tibia_l_in_tibia_l": np.where(T > 0.8, 5.0 * BW, 1.0 * BW)}
    assert flags.contact_flags("m", T, spike, BW, windows={"Left": [(0.0, 0.7)]}) == []
    assert len(flags.contact_flags("m", T, spike, BW, windows={"Left": [(0.0, 0.9)]})) == 1


def test_joint_kinds_and_bands():
    assert joint_kind("walker_knee_l_on_tibia_l_in_tibia_l") == "knee"
    assert joint_kind("hip_r") == "hip"
    assert joint_kind("patellofemoral_r_on_patella_r_in_patella_r") is None
    assert in_vivo_band("ankle_r") is None
    assert in_vivo_band("knee_r").low == 250.0 and in_vivo_band("knee_r").high == 280.0


def test_activation_saturated():
    a_ok = np.where(T < 0.04, 1.0, 0.3)       # 4 of 101 frames saturated: 4 % < 5 %
    a_bad = np.where(T < 0.20, 1.0, 0.3)      # 20 % saturated
    assert flags.saturation_flags("so-II", _ts({"soleus_r": a_ok})) == []
    raised = flags.saturation_flags("so-II", _ts({"soleus_r": a_bad, "tib_ant_r": a_ok}))
    assert len(raised) == 1 and raised[0]["muscles"] == {"soleus_r": pytest.approx(100 * 20 / 101, abs=0.1)}
    # NaN frames (not solved) are left out, not counted as saturated or not
    a_nan = np.where(T < 0.5, np.nan, a_ok)
    assert flags.saturation_flags("so-II", _ts({"soleus_r": a_nan})) == []
    assert flags.saturation_flags("so-II", _ts({"soleus_l": a_bad}), sides=("Right",)) == []


def test_reserve_share():
    tau = _ts({"knee_angle_r": 50 * np.sin(2 * np.pi * T)}, "N*m")
    small = _ts({"knee_angle_r": 2.0 * np.sin(2 * np.pi * T)}, "N*m")  # 4 % of 50 N*m
    big = _ts({"knee_angle_r": 10.0 * np.sin(2 * np.pi * T)}, "N*m")   # 20 %
    assert flags.reserve_flags("so-II", T, small, tau) == []
    raised = flags.reserve_flags("so-II", T, big, tau)
    assert [f["coordinate"] for f in raised] == ["knee_angle_r"] and raised[0]["value"] == pytest.approx(20.0, rel=1e-3)
    # below the 1 N*m floor a large share of a tiny moment is not flagged (gait2392's mtp: 0.2 N*m)
    tiny_tau = _ts({"mtp_angle_r": 0.2 * np.sin(2 * np.pi * T)}, "N*m")
    tiny = _ts({"mtp_angle_r": 0.1 * np.sin(2 * np.pi * T)}, "N*m")
    assert flags.reserve_flags("so-II", T, tiny, tiny_tau) == []


def test_ik_marker_errors():
    good = _ts({"A": np.full(101, 0.010), "B": np.full(101, 0.015)}, "m")
    assert flags.ik_marker_flags(good) == []
    one_far = _ts({"A": np.where(T == T[50], 0.05, 0.01), "B": np.full(101, 0.01)}, "m")  # max 5 cm, RMS 3.6 cm
    ids = [f["id"] for f in flags.ik_marker_flags(one_far)]
    assert ids == ["ik_marker_rms", "ik_marker_max"]
    rms_only = _ts({"A": np.full(101, 0.03), "B": np.full(101, 0.03)}, "m")  # 3 cm everywhere, max < 4 cm
    assert [f["id"] for f in flags.ik_marker_flags(rms_only)] == ["ik_marker_rms"]


def test_pelvis_residual_force():
    peak_grf = 800.0
    res_ok = _ts({"pelvis_tx": np.full(101, 20.0), "pelvis_ty": np.full(101, 30.0)}, "N")   # 36 N = 4.5 %
    res_bad = _ts({"pelvis_tx": np.full(101, 40.0), "pelvis_ty": np.full(101, 30.0)}, "N")  # 50 N = 6.25 %
    assert flags.residual_flags(res_ok, peak_grf) == []
    raised = flags.residual_flags(res_bad, peak_grf)
    assert len(raised) == 1 and raised[0]["value"] == pytest.approx(6.25)


def test_scale_marker_errors():
    assert flags.scale_marker_flags(0.008, 0.018, "R_FCC") == []
    assert [f["id"] for f in flags.scale_marker_flags(0.012, 0.018)] == ["scale_marker_rms"]
    assert [f["id"] for f in flags.scale_marker_flags(0.008, 0.025, "R_FCC")] == ["scale_marker_max"]


def test_evaluate_flags_records_what_it_could_not_check():
    acts = _ts({"soleus_r": np.where(T < 0.2, 1.0, 0.1)})
    out = flags.evaluate_flags(methods=[("so-II", acts, None, None, None)], body_weight=BW,
                               partial_body="the model stands for 31 % of the body mass")
    assert [f["id"] for f in out["raised"]] == ["activation_saturated"]
    assert out["checked"] == ["activation_saturated"]
    assert out["not_checked"]["pelvis_residual_force"].startswith("the model stands for")
    assert set(out["not_checked"]) == set(flags.RULES) - {"activation_saturated"}
    assert set(out["rules"]) == set(flags.RULES) and all(r["source"] for r in out["rules"].values())


def test_partial_body_reason():
    class P:
        mass_fraction = 0.3103

    assert "31 %" in flags.partial_body_reason(P())
    P.mass_fraction = None
    assert flags.partial_body_reason(P()) is None


def test_hip_band_is_the_orthoload_walking_range(shared_data):
    """The hip band constant against the OrthoLoad files it cites (Bergmann et al. 2016, 10 subjects)."""
    from myoforce.validation.references import orthoload_walking_range

    lo, hi = orthoload_walking_range(shared_data("orthoload-hip-peak-forces-bergmann2016"))
    band = IN_VIVO_WALKING_PEAKS["hip"]
    # the constant is the range rounded to 1 %BW (216.6 and 281.7 in the files)
    assert band.low == pytest.approx(lo, abs=0.5) and band.high == pytest.approx(hi, abs=0.5)
