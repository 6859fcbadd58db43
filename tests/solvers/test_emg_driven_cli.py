"""``myoforce emg-driven calibrate`` / ``predict`` end to end on GC5-PS (one calibration trial,
one delay, one start to stay fast); outputs read back with the project's STO reader and checked
against each other and against the file conventions of issue 7."""

from __future__ import annotations

import json

import numpy as np
import pytest

from myoforce.cli import main
from myoforce.io.sto import read_sto


@pytest.fixture(scope="module")
def cli_run(shared_data, tmp_path_factory):
    folder = shared_data("knee-grand-challenge-GC5-PS")
    out = tmp_path_factory.mktemp("emg_driven_cli")
    params = out / "params.json"
    rc = main(["emg-driven", "calibrate", "--model", str(folder / "model" / "GC5.osim"),
               "--trials", str(folder / "PS_ngait_og_ss1.c3d"), "--coordinates", "knee_angle_l",
               "--delays", "20", "--starts", "1", "--out", str(params)])
    assert rc == 0
    pred = out / "pred"
    rc = main(["emg-driven", "predict", "--params", str(params), "--trial", str(folder / "PS_ngait_og_ss9.c3d"),
               "--out", str(pred)])
    assert rc == 0
    return params, pred


def test_calibrate_writes_parameters_and_report(cli_run):
    params, _pred = cli_run
    payload = json.loads(params.read_text())
    assert payload["format"] == "myoforce-emg-driven-parameters"
    p = payload["parameters"]
    assert p["coordinates"] == ["knee_angle_l"] and p["delay_samples"] == 20
    # 16 channels minus the flat gracilis = 15 EMG muscles, plus the three knee muscles without a
    # channel of their own (PROVENANCE.md lists none for them), driven by their synergist's channel
    assert len(p["muscles"]) == len(p["channels"]) == len(p["coefficient"]) == 18
    channel_of = dict(zip(p["muscles"], p["channels"]))
    assert {mu: channel_of[mu] for mu in ("semiten_l", "bfsh_l", "vasint_l")} == {
        "semiten_l": "semimem", "bfsh_l": "bifeml", "vasint_l": "vasmed+vaslat"}
    assert payload["calibration_report"]["synergists"] == {"semiten_l": "semimem_l", "bfsh_l": "bflh_l",
                                                           "vasint_l": ["vasmed_l", "vaslat_l"]}
    assert "calibration_report" in payload and "at_bounds" in payload["calibration_report"]
    assert params.with_suffix(".report.md").read_text().startswith("## EMG-driven calibration")


def test_predict_outputs(cli_run):
    _params, pred = cli_run
    moments = read_sto(pred / "moments.sto")
    assert moments.labels == ("knee_angle_l_model", "knee_angle_l_id")
    assert set(moments.units) == {"N*m"}
    acts = read_sto(pred / "activations.sto")
    forces = read_sto(pred / "forces.sto")
    assert acts.labels == forces.labels and acts.n_channels == 18  # 15 EMG + 3 synergist-driven muscles
    assert np.all(np.isfinite(forces.values))
    metrics = json.loads((pred / "metrics.json").read_text())
    m = metrics["metrics"]["knee_angle_l"]
    est, ref = moments.channel("knee_angle_l_model"), moments.channel("knee_angle_l_id")
    # STO text keeps ~16 significant digits: metrics agree with the columns to 1e-9
    assert m["R"] == pytest.approx(np.corrcoef(est, ref)[0, 1], abs=1e-9)
    assert m["RMSE"] == pytest.approx(np.sqrt(np.mean((est - ref) ** 2)), rel=1e-9)
    assert m["RMSE_per_body_mass"] == pytest.approx(m["RMSE"] / 75.0, rel=1e-6)  # GC5.osim mass 75 kg
    assert (pred / "report.md").read_text().startswith("## EMG-driven prediction")
    # time on the C3D clock: the window starts at the left foot strike at 4.200 s (PROVENANCE.md)
    assert moments.time[0] == pytest.approx(4.200, abs=1.5e-3)


def test_predict_bad_parameter_file(tmp_path):
    bad = tmp_path / "p.json"
    bad.write_text("{\"format\": \"other\"}")
    rc = main(["emg-driven", "predict", "--params", str(bad), "--trial", "x.c3d", "--out", str(tmp_path / "o")])
    assert rc == 1


@pytest.mark.parametrize("action", ["calibrate", "predict"])
def test_every_option_has_plain_help_text(action, capsys):
    """--help of each action: every option documented, no reStructuredText markup."""
    import argparse

    from myoforce.cli import emg_driven

    top = argparse.ArgumentParser(prog="myoforce")
    emg_driven.add_parser(top.add_subparsers(dest="command"))
    with pytest.raises(SystemExit):
        top.parse_args(["emg-driven", action, "--help"])
    text = capsys.readouterr().out
    for marker in ("``", ":func:", ":mod:", ":class:"):
        assert marker not in text
    sub = next(a for a in top._subparsers._group_actions[0].choices["emg-driven"]._actions
               if isinstance(a, argparse._SubParsersAction)).choices[action]
    undocumented = [a.dest for a in sub._actions if a.dest != "help" and not (a.help or "").strip()]
    assert not undocumented


def test_predict_writes_the_knee_contact_forces(cli_run):
    """The calibrated coordinate is the left knee: contact_forces.sto holds the walker_knee_l load on
    the tibia in the tibial frame (OpenSim JointReaction columns and units), on the C3D clock of the
    other outputs; knee_compartments.sto the medial/lateral split, whose sum is the compressive
    force -F_y (the two-point model); metrics.json's peak is the peak of |F| in the file."""
    _params, pred = cli_run
    moments = read_sto(pred / "moments.sto")
    cf = read_sto(pred / "contact_forces.sto")
    root = "walker_knee_l_on_tibia_l_in_tibia_l"
    assert cf.labels == tuple(f"{root}_{c}" for c in ("fx", "fy", "fz", "mx", "my", "mz", "px", "py", "pz"))
    assert cf.units == ("N",) * 3 + ("N*m",) * 3 + ("m",) * 3
    # same frames and clock as the moments (STO text: times to 1e-9 s)
    np.testing.assert_allclose(cf.time, moments.time, atol=1e-9)
    F = cf.values[:, :3]
    assert np.all(np.isfinite(F))
    comp = read_sto(pred / "knee_compartments.sto")
    med, lat, total = (comp.channel(f"walker_knee_l_{k}_force") for k in ("medial", "lateral", "compressive"))
    np.testing.assert_allclose(med + lat, total, rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(total, -F[:, 1], rtol=1e-9, atol=1e-6)
    c = json.loads((pred / "metrics.json").read_text())["contact"]
    assert c["joints"] == ["walker_knee_l"]
    assert c["peaks"]["walker_knee_l"]["force_N"] == pytest.approx(np.max(np.linalg.norm(F, axis=1)), rel=1e-9)
    # in stance the knee is compressed by body weight at least (GRF ~ 1 BW through the shank)
    assert c["peaks"]["walker_knee_l"]["force_BW"] > 1.0
