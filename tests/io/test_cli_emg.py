"""``myoforce emg``: acceptance on GC5-PS (OpenSim reads the file, peak 1 per column, equal to an
independent scipy computation on raw ezc3d data) and bad input (nothing written on failure)."""

import ezc3d
import numpy as np
import pytest
from scipy import signal as sps

from myoforce.backends import import_opensim
from myoforce.cli import main

GC5_EMG = ["gracilis", "semimem", "bifeml", "vasmed", "vaslat", "rf", "medgas", "latgas", "tfl", "tibant",
           "peronl", "soleus", "addmag", "gmax", "gmed", "sartorius"]  # PROVENANCE.md, file order


@pytest.fixture(scope="module")
def ss1(shared_data):
    return shared_data("knee-grand-challenge-GC5-PS") / "PS_ngait_og_ss1.c3d"


def read_table(path):
    osim = import_opensim()
    table = osim.TimeSeriesTable(str(path))
    labels = list(table.getColumnLabels())
    return np.asarray(table.getIndependentColumn()), table.getMatrix().to_numpy(), labels


def scipy_envelopes(path, band, low, order, labels):
    c = ezc3d.c3d(str(path))
    names = [x.strip() for x in c["parameters"]["ANALOG"]["LABELS"]["value"]]
    rate = float(c["header"]["analogs"]["frame_rate"])
    x = c["data"]["analogs"][0][[names.index(n) for n in labels]].T  # V (SCALE 1, OFFSET 0)
    x = x - x.mean(axis=0)
    x = sps.sosfiltfilt(sps.butter(order, band, btype="band", output="sos", fs=rate), x, axis=0)
    return sps.sosfiltfilt(sps.butter(order, low, btype="low", output="sos", fs=rate), np.abs(x), axis=0)


def test_acceptance_gc5_peak_normalized_envelopes(ss1, tmp_path, capsys):
    out = tmp_path / "envelopes.sto"
    rc = main(["emg", str(ss1), "--band", "30", "300", "--lowpass", "6", "--normalize", "peak", "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    time, values, labels = read_table(out)
    assert labels == GC5_EMG and values.shape == (1450, 16)  # 1450 analog samples at 1200 Hz
    # the capture's clock: analog first frame 6100 at 1200 Hz (= marker first_frame 610 / 120 Hz)
    assert time[0] == pytest.approx(6100 / 1200, abs=1e-12) and time[1] - time[0] == pytest.approx(1 / 1200, rel=1e-9)
    np.testing.assert_allclose(values.max(axis=0), 1.0, rtol=0, atol=1e-12)  # peak 1.0 per column
    ref = scipy_envelopes(ss1, [30, 300], 6, 4, GC5_EMG)
    ref = ref / ref.max(axis=0)
    for k, name in enumerate(GC5_EMG):
        r = np.corrcoef(values[:, k], ref[:, k])[0, 1]
        assert r >= 0.999, f"{name}: r = {r}"
    # written with shortest round-trip text, so the file holds the same doubles (1e-12: round-off)
    np.testing.assert_allclose(values, ref, rtol=0, atol=1e-12)
    header = out.read_text().split("endheader")[0]
    assert "units=s\t" + "\t".join(["1"] * 16) in header


def test_envelopes_in_volts_with_preset_and_channels(ss1, tmp_path, capsys):
    out = tmp_path / "env.sto"
    rc = main(["emg", str(ss1), "--channels", "soleus", "tibant", "--preset", "bp30-300_lp25_o4", "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    _, values, labels = read_table(out)
    assert labels == ["soleus", "tibant"]
    np.testing.assert_allclose(values, scipy_envelopes(ss1, [30, 300], 25, 4, labels), rtol=0, atol=1e-12)
    assert "units=s\tV\tV" in out.read_text()


def test_custom_highpass_and_order(ss1, tmp_path, capsys):
    out = tmp_path / "hp.sto"
    rc = main(["emg", str(ss1), "--channels", "gmed", "--highpass", "30", "--lowpass", "6", "--order", "2", "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    c = ezc3d.c3d(str(ss1))
    names = [x.strip() for x in c["parameters"]["ANALOG"]["LABELS"]["value"]]
    x = c["data"]["analogs"][0][names.index("gmed")]
    x = sps.sosfiltfilt(sps.butter(2, 30, btype="high", output="sos", fs=1200.0), x - x.mean())
    ref = sps.sosfiltfilt(sps.butter(2, 6, btype="low", output="sos", fs=1200.0), np.abs(x))
    np.testing.assert_allclose(read_table(out)[1][:, 0], ref, rtol=0, atol=1e-12)  # round-off only


def test_mvc_normalization_by_the_trial_itself_equals_peak(ss1, tmp_path, capsys):
    # invariant: the trial used as its own MVC gives exactly the peak normalization
    a, b = tmp_path / "a.sto", tmp_path / "b.sto"
    common = ["--channels", "vaslat", "rf", "--band", "30", "300", "--lowpass", "6"]
    assert main(["emg", str(ss1), *common, "--normalize", f"mvc:{ss1}", "--out", str(a)]) == 0
    assert main(["emg", str(ss1), *common, "--normalize", "peak", "--out", str(b)]) == 0
    np.testing.assert_array_equal(read_table(a)[1], read_table(b)[1])
    assert main(["emg", str(ss1), *common, "--normalize", "coefficient:0.5", "--out", str(a)]) == 0
    np.testing.assert_allclose(read_table(a)[1].max(axis=0), 2.0, rtol=1e-12)  # peak 1 / c


def _fails(capsys, argv, *fragments):
    rc = main(argv)
    err = capsys.readouterr().err.strip()
    assert rc == 1
    assert len(err.splitlines()) == 1, err  # one line, no traceback
    for f in fragments:
        assert f in err, err
    return err


def test_unknown_emg_channel(ss1, tmp_path, capsys):
    out = tmp_path / "x.sto"
    _fails(capsys, ["emg", str(ss1), "--channels", "soleus", "gastroc", "--preset", "hp30_lp6_o4", "--out", str(out)],
           str(ss1), "'gastroc'", "ChannelError")
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_mvc_file_with_other_channels(ss1, shared_data, tmp_path, capsys):
    mvc = shared_data("equinus-gait-moissenet2019") / "normal01_out.c3d"
    out = tmp_path / "x.sto"
    out.write_text("previous content")
    _fails(capsys, ["emg", str(ss1), "--preset", "hp30_lp6_o4", "--normalize", f"mvc:{mvc}", "--out", str(out)],
           str(mvc), "MVC channels differ", "'gracilis'", "R_Soleus", "ChannelError")
    assert out.read_text() == "previous content"  # never half-overwritten
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.sto"]


def test_band_above_nyquist_on_200hz_emg(shared_data, tmp_path, capsys):
    path = shared_data("equinus-gait-moissenet2019") / "normal01_out.c3d"
    out = tmp_path / "x.sto"
    _fails(capsys, ["emg", str(path), "--preset", "bp20-400_lp10_o2", "--nyquist", "raise", "--out", str(out)],
           str(path), "400 Hz", "Nyquist frequency 100 Hz", "200 Hz", "--nyquist clip")
    assert not out.exists()
    # the default adapts to the rate (issue 13): the upper edge above Nyquist becomes a high-pass, warned
    assert main(["emg", str(path), "--preset", "bp20-400_lp10_o2", "--out", str(out)]) == 0
    warned = capsys.readouterr().err.strip().splitlines()  # one line per warning, no source line
    assert len(warned) == 1 and warned[0].startswith("myoforce emg: warning: ") and "high-pass at 20 Hz" in warned[0]
    assert read_table(out)[1].shape[1] == 10  # PROVENANCE: 10 right-leg EMG channels


@pytest.mark.parametrize(
    "extra, fragment",
    [
        (["--preset", "nope"], "unknown EMG preset 'nope'"),
        (["--band", "30", "300"], "--lowpass"),
        (["--preset", "hp30_lp6_o4", "--order", "2"], "not both"),
        (["--band", "30", "300", "--highpass", "20", "--lowpass", "6"], "not both"),
        (["--preset", "hp30_lp6_o4", "--normalize", "coefficient:2"], "must be in [0.1, 1.0]"),
        (["--preset", "hp30_lp6_o4", "--normalize", "max"], "--normalize must be"),
    ],
)
def test_bad_options(ss1, tmp_path, capsys, extra, fragment):
    out = tmp_path / "x.sto"
    _fails(capsys, ["emg", str(ss1), *extra, "--out", str(out)], fragment)
    assert not out.exists()


def test_no_filter_options_use_the_run_default_preset(ss1, tmp_path):
    """Without --preset or filter options `myoforce emg` uses `myoforce run`'s default preset
    (bp30-300 Hz band, |.|, 25 Hz low-pass, designed order 4 — signal.presets); the envelopes must
    equal SciPy's filters of the raw ezc3d samples with that preset's settings (1e-9 relative: the
    same filter design in double precision)."""
    from myoforce.pipeline.config import RunConfig

    assert RunConfig().emg_preset == "bp30-300_lp25_o4"
    out = tmp_path / "default.sto"
    assert main(["emg", str(ss1), "--out", str(out)]) == 0
    t, x, labels = read_table(out)
    ref = scipy_envelopes(ss1, (30.0, 300.0), 25.0, 4, labels)
    assert x.shape == ref.shape
    assert np.max(np.abs(x - ref)) <= 1e-9 * np.max(np.abs(ref))
