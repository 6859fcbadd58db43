"""The analysed side, stance, gait-cycle statistics, EMG on/off and gait events of the report.

Oracles: the event tables of the datasets' PROVENANCE.md (equinus normal02: RHS 0.025, LTO 0.140,
LHS 0.510, RTO 0.635, RHS 1.010, LTO 1.110, LHS 1.510 s; gait2392 subject01: right foot in contact
about 0-0.165 s and 0.618-1.41 s, again from 1.853 s), NumPy's mean/std of hand-normalized cycles,
and hand-built on/off signals.
"""

from __future__ import annotations

import numpy as np
import pytest

from myoforce.data import Events, Trial
from myoforce.pipeline.cycles import (choose_sides, complete_cycles, cycle_stats, model_sides, side_of,
                                      stance_intervals)
from myoforce.pipeline.onoff import onoff_intervals

FS, FO = "Foot Strike", "Foot Off"
NORMAL02 = Events([0.025, 0.140, 0.510, 0.635, 1.010, 1.110, 1.510], [FS, FO, FS, FO, FS, FO, FS],
                  ["Right", "Left", "Left", "Right", "Right", "Left", "Left"])


def test_side_of_channel_names():
    assert side_of("hip_flexion_r") == "Right" and side_of("knee_r_on_tibia_r_in_tibia_r") == "Right"
    assert side_of("soleus_l") == "Left" and side_of("R_Soleus") == "Right"
    assert side_of("pelvis_tilt") is None and side_of("lumbar_extension") is None
    assert side_of("vas_lat_r") == "Right"  # "lat" is not a side


def test_model_sides():
    assert model_sides(["pelvis", "femur_r", "tibia_r", "foot_r"]) == ("Right",)
    assert model_sides(["pelvis", "calcn_r", "toes_r", "calcn_l", "toes_l"]) == ("Right", "Left")
    assert model_sides(["pelvis", "thigh"], ["soleus_l", "tib_ant_l"]) == ("Left",)
    assert model_sides(["a"], ["b"]) == ("Right", "Left")


def test_choose_sides_rules():
    span = (0.0, 1.54)
    one = choose_sides(None, ("Right",), NORMAL02, span)
    assert one.sides == ("Right",) and "only leg" in one.rule
    # both legs: every side with a complete cycle (right 0.025-1.010; left 0.510-1.510)
    assert choose_sides(None, ("Right", "Left"), NORMAL02, span).sides == ("Right", "Left")
    assert choose_sides("auto", ("Right", "Left"), NORMAL02, (0.0, 1.2)).sides == ("Right",)
    assert choose_sides("l", ("Right", "Left"), NORMAL02, span).sides == ("Left",)
    assert choose_sides("both", ("Right", "Left"), Events(), span).sides == ("Right", "Left")
    with pytest.raises(ValueError, match="no left leg"):
        choose_sides("l", ("Right",), NORMAL02, span)
    with pytest.raises(ValueError, match="side must be"):
        choose_sides("x", ("Right",), NORMAL02, span)


def test_stance_of_the_analysed_side_on_normal02():
    span = (0.0, 1.535)
    right = stance_intervals(NORMAL02, "Right", span)
    assert right == [(0.025, 0.635), (1.010, 1.535)]
    left = stance_intervals(NORMAL02, "Left", span)
    assert left == [(0.0, 0.140), (0.510, 1.110), (1.510, 1.535)]
    # whole intervals only without a span
    assert stance_intervals(NORMAL02, "Right") == [(0.025, 0.635)]


def test_cycle_stats_are_the_mean_and_sd_of_the_normalized_cycles():
    t = np.linspace(0.0, 2.2, 221)
    x = np.sin(2 * np.pi * t / 1.1) + 0.1 * t
    ev = Events([0.0, 0.66, 1.1, 1.76, 2.2], [FS, FO, FS, FO, FS], ["Right"] * 5)
    cyc = complete_cycles(ev, "Right", (0.0, 2.2))
    assert [(c.start, c.stop, c.foot_off) for c in cyc] == [(0.0, 1.1, 0.66), (1.1, 2.2, 1.76)]
    st = cycle_stats(t, x, cyc)
    p = np.linspace(0, 1, 101)
    rows = np.vstack([np.interp(a + p * 1.1, t, x) for a in (0.0, 1.1)])
    np.testing.assert_allclose(st.mean, rows.mean(axis=0), atol=1e-12)
    np.testing.assert_allclose(st.sd, rows.std(axis=0, ddof=1), atol=1e-12)
    assert st.n_cycles == 2 and st.percent[0] == 0 and st.percent[-1] == 100
    # NaN (unsolved) frames are left out of the mean of that sample
    y = x.copy()
    y[10] = np.nan
    st2 = cycle_stats(t, y, cyc)
    assert np.isfinite(st2.mean).all()
    assert cycle_stats(t, x, complete_cycles(ev, "Left", (0.0, 2.2))) is None


def test_onoff_intervals():
    t = np.arange(0.0, 1.0, 0.001)
    env = np.where((t >= 0.2) & (t < 0.5), 1.0, 0.0)
    env[(t >= 0.30) & (t < 0.31)] = 0.0     # a 10 ms dip inside the burst: bridged
    env[(t >= 0.70) & (t < 0.71)] = 0.9     # a 10 ms blip: dropped
    out = onoff_intervals(t, env, threshold=0.2)
    assert len(out) == 1
    assert out[0][0] == pytest.approx(0.2) and out[0][1] == pytest.approx(0.499)
    assert onoff_intervals(t, np.zeros_like(t)) == []


def test_events_from_the_grf_file_and_its_external_loads(shared_data):
    from myoforce.pipeline.gait_events import peak_ground_reaction, run_events

    d = shared_data("opensim-gait2392-subject01")
    ev, step = run_events(Trial(source="trc"), str(d / "subject01_walk1_grf.mot"),
                          external_loads=str(d / "subject01_walk1_grf.xml"))
    right_fs, right_fo = ev.select(FS, "Right"), ev.select(FO, "Right")
    # PROVENANCE.md: right foot loaded (Fy > 20 N) about 0-0.165 s, 0.618-1.41 s, from 1.853 s;
    # the 600 Hz GRF puts a 20 N crossing within one or two samples (<= 3.4 ms) of those times
    np.testing.assert_allclose(right_fs, [0.618, 1.853], atol=0.004)
    np.testing.assert_allclose(right_fo, [0.165, 1.41], atol=0.004)
    assert len(ev.select(FS, "Left")) >= 1 and "General" not in ev.contexts
    assert "ExternalLoads XML" in step.parameters["source"]
    assert step.parameters["feet"] == {"ground": ["Right"], "1_ground": ["Left"]}
    assert all(s.startswith("grf:subject01_walk1_grf.mot:") for s in ev.sources)
    # one complete right cycle inside the trial, as the report then draws it
    assert [(round(c.start, 2), round(c.stop, 2)) for c in complete_cycles(ev, "Right", (0.0, 2.5))] == [(0.62, 1.85)]
    # the peak resultant GRF is above body weight (72.6 kg model) and below 2 BW in walking
    assert 72.6 * 9.81 < peak_ground_reaction(str(d / "subject01_walk1_grf.mot")) < 2 * 72.6 * 9.81


def test_events_from_the_automatic_plate_assignment():
    from myoforce.pipeline.gait_events import _feet_of

    record = {"mode": "automatic", "assignments": [
        {"plate": "ground", "start": 0.6, "stop": 1.4, "body": "calcn_r"},
        {"plate": "ground", "start": 1.8, "stop": 2.5, "body": "calcn_l"},
        {"plate": "1_ground", "start": 0.0, "stop": 0.8, "body": None}]}
    assert _feet_of(record, "ground", 0.62, 1.41) == "Right"
    assert _feet_of(record, "ground", 1.85, None) == "Left"
    assert _feet_of(record, "1_ground", 0.1, 0.79) == "General"  # a contact no foot was assigned


def test_c3d_events_win_and_name_the_side(shared_data):
    from myoforce.io.c3d import read_c3d
    from myoforce.pipeline.gait_events import run_events

    trial = read_c3d(shared_data("equinus-gait-moissenet2019") / "normal02_out.c3d")
    ev, step = run_events(trial, trial)
    np.testing.assert_allclose(ev.select(FS, "Right"), [0.025, 1.010], atol=1e-4)  # float32 c3d storage
    np.testing.assert_allclose(ev.select(FO, "Right"), [0.635], atol=1e-4)
    assert "C3D events" in step.parameters["source"]
    assert stance_intervals(ev, "Right", (0.0, 1.535))[0] == pytest.approx((0.025, 0.635), abs=1e-4)


def test_side_option_and_config_key(tmp_path, shared_data):
    import contextlib
    import io

    from myoforce.cli import main
    from myoforce.errors import InputFileError
    from myoforce.examples import example_model_path
    from myoforce.pipeline.config import RunConfig, load_config

    cfg = tmp_path / "run.toml"
    cfg.write_text('[trial]\nside = "l"\n')
    assert load_config(cfg).side == "l"
    assert load_config(cfg, side="both").side == "both"  # the command line wins
    cfg.write_text('[trial]\nside = "left"\n')
    with pytest.raises(InputFileError, match="trial.side"):
        load_config(cfg)
    assert RunConfig().side is None
    # the one-leg (right) example model has no left leg: refused before IK, ID or any solve
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(["run", "--model", str(example_model_path()), "--trial",
                   str(shared_data("equinus-gait-moissenet2019") / "normal02_out.c3d"), "--side", "l",
                   "--methods", "so-II", "--out", str(tmp_path / "out"), "--no-progress"])
    assert rc == 1 and "no left leg" in err.getvalue()
    assert not (tmp_path / "out" / "metrics.json").exists()
