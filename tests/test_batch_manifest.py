"""The batch manifest (myoforce.pipeline.batch.manifest): every key checked, paths resolved, glob
patterns expanded, the run configuration merged per subject. Pure TOML and file-system work."""

from __future__ import annotations

import pytest

from myoforce.errors import InputFileError
from myoforce.pipeline.batch import load_manifest


def _write(tmp_path, text: str):
    p = tmp_path / "batch.toml"
    p.write_text(text)
    return p


@pytest.fixture()
def files(tmp_path):
    for name in ("m.osim", "static.c3d", "a_ss1_kinematics.mot", "a_ss1_kinetics.mot", "a_ss3_kinematics.mot",
                 "a_ss3_kinetics.mot", "t1.c3d", "t2.c3d", "w.trc", "grf.mot", "loads.xml", "setup.xml"):
        (tmp_path / name).write_text("x")
    return tmp_path


def test_a_full_manifest_resolves_every_form(files):
    m = load_manifest(_write(files, """
name = "cohort"
methods = ["so-II"]
config = { emg = { above_nyquist = "clip" }, dynamics = { lowpass_hz = 8.0 } }

[[subject]]
name = "s1"
model = "m.osim"
static = "static.c3d"
mass = 70
side = "l"
scale_setup = "setup.xml"
config = { dynamics = { lowpass_hz = 5.0 } }
[[subject.trial]]
trial = "t*.c3d"
[[subject.trial]]
markers = "w.trc"
grf = "grf.mot"
external_loads = "loads.xml"
[[subject.trial]]
kinematics = "a_*_kinematics.mot"
grf = "a_{*}_kinetics.mot"
name = "ik_{*}"

[[subject]]
name = "s2"
model = "builtin:example"
[[subject.trial]]
builtin = "synthetic"
"""))
    assert m.name == "cohort" and m.n_trials == 6
    s1, s2 = m.subjects
    assert [t.name for t in s1.trials] == ["t1", "t2", "w", "ik_ss1", "ik_ss3"]
    ik = s1.trials[3]
    assert ik.kinematics == str(files / "a_ss1_kinematics.mot") and ik.grf == str(files / "a_ss1_kinetics.mot")
    assert s1.trials[2].external_loads == str(files / "loads.xml")
    assert s1.mass == 70.0 and s1.side == "l" and s1.static == str(files / "static.c3d")
    # the batch's configuration, with the subject's changes on top
    assert s1.config.methods == ("so-II",) and s1.config.emg_above_nyquist == "clip"
    assert s1.config.id_lowpass_hz == 5.0 and s2.config.id_lowpass_hz == 8.0
    assert s2.model == "builtin:example" and s2.trials[0].builtin == "synthetic"


@pytest.mark.parametrize("text, message", [
    ('nme = "x"\n[[subject]]\nname="s"\nmodel="m.osim"\n[[subject.trial]]\ntrial="t1.c3d"', "unknown key 'nme'"),
    ('[[subject]]\nname="s"\nmodel="m.osim"\nstatik="static.c3d"\n[[subject.trial]]\ntrial="t1.c3d"',
     "unknown key 'statik'"),
    ('[[subject]]\nname="s"\nmodel="m.osim"\n[[subject.trial]]\ntrail="t1.c3d"', "unknown key 'trail'"),
    ('config = { emg = { prest = "x" } }\n[[subject]]\nname="s"\nmodel="m.osim"\n[[subject.trial]]\ntrial="t1.c3d"',
     "unknown key 'emg.prest'"),
    ('methods = ["so-XX"]\n[[subject]]\nname="s"\nmodel="m.osim"\n[[subject.trial]]\ntrial="t1.c3d"',
     "unknown method 'so-XX'"),
    ('[[subject]]\nname="s"\nmodel="nope.osim"\n[[subject.trial]]\ntrial="t1.c3d"', "file not found"),
    ('[[subject]]\nname="s"\nmodel="m.osim"\n[[subject.trial]]\ntrial="zz*.c3d"', "matches no file"),
    ('[[subject]]\nname="s"\nmodel="m.osim"\nside="left"\n[[subject.trial]]\ntrial="t1.c3d"', "side must be"),
    ('[[subject]]\nname="s"\nmodel="m.osim"\nmass=-3\n[[subject.trial]]\ntrial="t1.c3d"', "mass must be > 0"),
    ('[[subject]]\nname="s"\nmodel="m.osim"\n[[subject.trial]]\ntrial="t1.c3d"\n[[subject.trial]]\ntrial="t1.c3d"',
     "occur twice"),
    ('[[subject]]\nname="s s"\nmodel="m.osim"\n[[subject.trial]]\ntrial="t1.c3d"', "'name' is required"),
    ('[[subject]]\nname="s"\nmodel="m.osim"\n[[subject.trial]]\nkinematics="a_ss1_kinematics.mot"', "needs grf"),
    ('[[subject]]\nname="s"\nmodel="m.osim"\n[[subject.trial]]\nkinematics="a_*_*.mot"\ngrf="{*}"', "exactly one '*'"),
    ('[[subject]]\nname="s"\nmodel="m.osim"\nscale_setup="setup.xml"\n[[subject.trial]]\ntrial="t1.c3d"',
     "need a static trial"),
    ('name = "x"', "no [[subject]]"),
    ('[[subject]]\nname="s"\nmodel="m.osim"', "no trials"),
    ('[[subject]]\nname="s"\nmodel="m.osim"\nmass="70"\n[[subject.trial]]\ntrial="t1.c3d"', "must be int or float"),
])
def test_a_bad_manifest_is_one_typed_error_naming_the_key(files, text, message):
    path = _write(files, text)
    with pytest.raises(InputFileError) as err:
        load_manifest(path)
    assert message in str(err.value)
    assert str(path) in str(err.value)


def test_a_config_file_is_read_with_its_paths_relative_to_it(files):
    sub = files / "conf"
    sub.mkdir()
    (sub / "scale.xml").write_text("x")
    (sub / "run.toml").write_text('methods = ["so-I"]\n[scale]\nsetup = "scale.xml"\n')
    m = load_manifest(_write(files, 'config = "conf/run.toml"\n[[subject]]\nname="s"\nmodel="m.osim"\n'
                                    '[[subject.trial]]\ntrial="t1.c3d"'))
    assert m.config.methods == ("so-I",) and m.config.scale_setup == str(sub / "scale.xml")


def test_missing_and_invalid_manifests(tmp_path):
    with pytest.raises(InputFileError, match="manifest not found"):
        load_manifest(tmp_path / "none.toml")
    with pytest.raises(InputFileError, match="not valid TOML"):
        load_manifest(_write(tmp_path, "[[subject]\n"))


def test_the_acceptance_manifest_names_every_equinus_and_gc5_trial(shared_data):
    """benchmarks/batch_equinus_gc5.toml (issue 17's cohort) with the shared data beside the repository."""
    from pathlib import Path

    eq = shared_data("equinus-gait-moissenet2019")
    gc = shared_data("knee-grand-challenge-GC5-PS")
    repo = Path(__file__).resolve().parents[1]
    if eq.parent.resolve() != (repo.parent / "shared" / "data").resolve():
        pytest.skip("the manifest's paths are relative to the repository: the shared data is elsewhere here")
    m = load_manifest(repo / "benchmarks" / "batch_equinus_gc5.toml")
    equinus, gc5 = m.subjects
    # PROVENANCE.md of each dataset: normal01-05 and equinus01-05; the five GC5-PS overground trials
    assert sorted(t.name for t in equinus.trials) == sorted([f"normal0{i}_out" for i in range(1, 6)]
                                                            + [f"equinus0{i}_out" for i in range(1, 6)])
    assert sorted(t.name for t in gc5.trials) == sorted(f"PS_ngait_og_ss{i}" for i in (1, 3, 8, 9, 11))
    assert gc5.model == str(gc / "model" / "GC5.osim") and gc5.config.emg_mapping["gmax"] == (
        "glmax1_l", "glmax2_l", "glmax3_l")
    assert equinus.static == str(eq / "static01_out.c3d") and equinus.config.emg_above_nyquist == "clip"
