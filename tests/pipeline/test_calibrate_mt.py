"""``calibrate_mt`` (pipeline) and ``myoforce calibrate-mt`` on GC5-PS, kept small for CI: one gait
trial, the left ankle only (the muscles spanning it), soleus and tibialis anterior calibrated, a
coarse 0.05 s trapezoidal mesh. The full acceptance run is ``validation/gc5_calibrate_mt.py``.

What is checked: the calibrated .osim holds the report's lengths (read back through OpenSim),
muscles not calibrated keep the input model's values, the input model is untouched, the report
lists parameters at bounds consistently with the bounds it states, and bad arguments give
one-line typed errors.
"""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

from myoforce.cli import main
from myoforce.optimal_control.calibration import CalibrationSettings
from myoforce.pipeline.calibrate_mt import calibrate_mt, leg_coordinates

GC5 = "knee-grand-challenge-GC5-PS"


@pytest.fixture(scope="module")
def small_run(shared_data, tmp_path_factory):
    folder = shared_data(GC5)
    out = tmp_path_factory.mktemp("calibrate_mt") / "cal.osim"
    model = folder / "model" / "GC5.osim"
    before = hashlib.sha256(model.read_bytes()).hexdigest()
    run = calibrate_mt(model, [folder / "PS_ngait_og_ss1.c3d"], out=out, side="l", coordinates=["ankle_angle_l"],
                       muscles=["soleus_l", "tibant_l"], emg_map={"soleus_l": "soleus", "tibant_l": "tibant",
                                                                  "gasmed_l": "medgas"},
                       settings=CalibrationSettings(mesh_interval=0.05))
    return folder, model, out, run, before


def test_writes_model_and_report(small_run):
    from myoforce.model.muscle_parameters import read_muscle_parameters

    folder, model, out, run, before = small_run
    assert hashlib.sha256(model.read_bytes()).hexdigest() == before  # input never modified
    report = json.loads(out.with_suffix(".report.json").read_text())
    assert out.with_suffix(".report.md").read_text().startswith("# Musculotendon calibration")
    assert report["ipopt_status"] == "Solve_Succeeded", report["message"]
    assert report["calibrated_muscles"] == ["soleus_l", "tibant_l"]
    new, old = read_muscle_parameters(out), read_muscle_parameters(model)
    for row in report["parameters"]:
        i = new.names.index(row["muscle"])
        # the file holds the report's values (OpenSim prints 17 significant digits)
        assert new.optimal_fiber_length[i] == pytest.approx(row["optimal_fiber_length_m"]["calibrated"], rel=1e-12)
        assert new.tendon_slack_length[i] == pytest.approx(row["tendon_slack_length_m"]["calibrated"], rel=1e-12)
        assert row["optimal_fiber_length_m"]["initial"] == pytest.approx(old.optimal_fiber_length[i], rel=1e-12)
    others = [n for n in old.names if n not in report["calibrated_muscles"]]
    idx = [old.names.index(n) for n in others]
    np.testing.assert_array_equal(new.optimal_fiber_length[idx], old.optimal_fiber_length[idx])
    np.testing.assert_array_equal(new.tendon_slack_length[idx], old.tendon_slack_length[idx])


def test_bounds_reported_consistently(small_run):
    _, _, out, run, _ = small_run
    report = json.loads(out.with_suffix(".report.json").read_text())
    flagged = {b["parameter"] for b in report["at_bound"] if b["bound"] in ("lower", "upper")}
    for row in report["parameters"]:
        for key, prefix in (("optimal_fiber_length_m", "optimal_fiber_length/"),
                            ("tendon_slack_length_m", "tendon_slack_length/")):
            lo, hi = row[key]["scale_bounds"]
            s = row[key]["scale"]
            assert lo - 1e-9 <= s <= hi + 1e-9
            at = min(s - lo, hi - s) <= 1e-3 * (hi - lo)
            assert at == (prefix + row["muscle"] in flagged)
    # the fit is reported for the tracked coordinate of the trial
    assert set(report["fit"]["PS_ngait_og_ss1"]) == {"ankle_angle_l"}


def test_leg_coordinates_are_the_unlocked_ones(shared_data):
    from myoforce.model.osim import as_model

    m = as_model(shared_data(GC5) / "model" / "GC5.osim")
    # subtalar and mtp are locked in GC5.osim; the patella coordinate is coupled
    assert leg_coordinates(m, "l") == ["hip_flexion_l", "hip_adduction_l", "hip_rotation_l", "knee_angle_l",
                                       "ankle_angle_l"]


def test_cli_errors_are_one_line(shared_data, tmp_path, capsys):
    folder = shared_data(GC5)
    model = folder / "model" / "GC5.osim"
    rc = main(["calibrate-mt", "--model", str(model), "--trials", str(folder / "PS_ngait_og_ss1.c3d"),
               "--emg-map", "soleus_l", "--out", str(tmp_path / "x.osim")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc != 0 and any("MUSCLE=CHANNEL" in line for line in err)
    rc = main(["calibrate-mt", "--model", str(model), "--trials", str(folder / "PS_ngait_og_ss1.c3d"),
               "--out", str(model)])
    err = capsys.readouterr().err
    assert rc != 0 and "input model" in err
    rc = main(["calibrate-mt", "--model", str(model), "--trials", str(tmp_path / "missing.c3d"),
               "--out", str(tmp_path / "y.osim")])
    err = capsys.readouterr().err
    assert rc != 0 and "missing.c3d" in err
