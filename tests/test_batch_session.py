"""ModelSession (myoforce.pipeline.session): a process that runs several trials loads its model and
the geometry copy once, and every trial's outputs are the same files as without a session.

Oracle: run_pipeline without a session (``myoforce run``'s path). The built-in synthetic trial with
one method keeps it to a few seconds; it is run twice through one session, so the second run uses
the model and the geometry copy (and its state) the first one used."""

from __future__ import annotations

import pytest

from myoforce.examples import example_model_path, example_trial
from myoforce.pipeline import RunConfig, run_pipeline
from myoforce.pipeline.session import ModelSession

_FILES = ("kinematics.sto", "joint_moments.sto", "emg_envelopes.sto", "so-II/activations.sto",
          "so-II/forces.sto", "so-II/contact_forces.sto")


def _run(out, session=None, report_html=True):
    trial, kin = example_trial()
    config = RunConfig(methods=("so-II",), id_lowpass_hz=None, ik_lowpass_hz=None)
    return run_pipeline(example_model_path(), trial, kinematics=kin, out=out, config=config, progress=False,
                        session=session, report_html=report_html)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("session")
    session = ModelSession()
    _run(tmp / "first", session)
    _run(tmp / "second", session, report_html=False)
    _run(tmp / "alone")
    return tmp, session


def test_the_session_loads_the_model_once(runs):
    _, session = runs
    assert session.loads == 1 and session.reuses == 1


@pytest.mark.parametrize("name", _FILES)
def test_a_trial_through_a_used_session_writes_the_same_files(runs, name):
    tmp, _ = runs
    # byte for byte: the same numbers printed the same way (no tolerance needed, none allowed)
    assert (tmp / "second" / name).read_bytes() == (tmp / "alone" / name).read_bytes()


def test_without_the_html_report_every_other_file_is_written(runs):
    tmp, _ = runs
    assert not (tmp / "second" / "report.html").exists() and (tmp / "alone" / "report.html").is_file()
    assert (tmp / "second" / "metrics.json").is_file() and (tmp / "second" / "so-II" / "solution.json").is_file()


def test_geometry_setup_refuses_a_model_it_did_not_load():
    with pytest.raises(ValueError, match="not loaded by this session"):
        ModelSession().geometry_setup(object())
    with pytest.raises(ValueError, match="max_models"):
        ModelSession(max_models=0)
