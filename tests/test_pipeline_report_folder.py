"""``myoforce report DIR`` (pipeline/report_folder.py): discovery by contents, and the same report as
``myoforce run`` from the run's own files (one builder, ``pipeline.report.build_content``).

Oracle for the equality: the run's in-memory results. The folder report re-reads them from the
``.sto`` files the run wrote (``io.sto`` writes the shortest round-trip text of each double, and
converts rad <-> deg where a file is in degrees) and recomputes the moment arms from the model with
OpenSim, so the curves agree to float round-off of those steps; the tolerance says why.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from myoforce.errors import InputFileError
from myoforce.io.sto import write_sto
from myoforce.data import TimeSeries
from myoforce.pipeline.report_folder import discover, run_report


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory):
    from myoforce.pipeline import run_demo
    from myoforce.pipeline.report import report_content

    out = tmp_path_factory.mktemp("folder") / "demo"
    result = run_demo(out, methods=["so-II"], progress=False)
    content_run = report_content(result)
    path, content_folder = run_report(out, out=out / "again.html")
    return result, content_run, path, content_folder


def _curves(content):
    return {(s.id, p.key, t.label): t for s in content.sections for p in s.panels for t in p.traces}


def test_folder_report_of_a_run_is_the_runs_report(demo_run):
    result, run, path, folder = demo_run
    assert path.name == "again.html" and path.is_file()
    assert (path.parent / "again_metrics.json").is_file()
    assert [s.id for s in folder.sections] == [s.id for s in run.sections]
    a, b = _curves(run), _curves(folder)
    assert set(a) == set(b)
    for key, tr in a.items():
        other = b[key]
        # values round-trip exactly through the files; the moment arms are recomputed from the same
        # coordinates by the same OpenSim model: 1e-6 (in N*m/kg, %BW, deg or 1) is far below any
        # visible difference and far above float round-off
        np.testing.assert_allclose(other.values, tr.values, atol=1e-6, rtol=1e-6, err_msg=str(key))
        if tr.cycle is not None:
            np.testing.assert_allclose(other.cycle.mean, tr.cycle.mean, atol=1e-6, rtol=1e-6, err_msg=str(key))
    assert [s.stance for s in folder.sides] == [s.stance for s in run.sides]
    assert [f.id for f in folder.flags] == [f.id for f in run.flags]


def test_discovery_by_contents_not_names(tmp_path):
    t = np.linspace(0, 1, 11)
    write_sto(tmp_path / "whatever.mot", TimeSeries(t, np.zeros((11, 1)), ["hip_flexion_r"], "rad",
                                                    name="Coordinates"))
    write_sto(tmp_path / "x.sto", TimeSeries(t, np.zeros((11, 1)), ["hip_flexion_r_moment"], "N*m",
                                             name="Inverse Dynamics Generalized Forces"))
    write_sto(tmp_path / "notes.sto", TimeSeries(t, np.zeros((11, 1)), ["a"], "1", name="something else"))
    f = discover(tmp_path)
    assert f.kinematics.name == "whatever.mot" and f.moments.name == "x.sto"
    assert [n for n, _ in f.ignored] == ["notes.sto"]
    write_sto(tmp_path / "second.mot", TimeSeries(t, np.zeros((11, 1)), ["knee_angle_r"], "rad", name="Coordinates"))
    with pytest.raises(InputFileError, match="2 kinematics files: second.mot, whatever.mot"):
        discover(tmp_path)
    assert discover(tmp_path, kinematics=tmp_path / "second.mot").kinematics.name == "second.mot"


def test_nothing_to_report_and_existing_report(tmp_path, demo_run):
    with pytest.raises(InputFileError, match="nothing to report"):
        discover(tmp_path)
    out = demo_run[0].out
    with pytest.raises(FileExistsError, match="--overwrite"):
        run_report(out)  # the run's report.html is never replaced silently


def test_moments_only_folder(tmp_path, demo_run):
    """The minimum: one stage's output. Moments without a model: N*m (no mass), no muscles, no events."""
    src = demo_run[0].out / "joint_moments.sto"
    (tmp_path / "id.sto").write_bytes(src.read_bytes())
    path, content = run_report(tmp_path)
    assert [s.id for s in content.sections] == ["moments"]
    assert "N·m)" in content.sections[0].panels[0].ylabel  # not per kg without a body mass
    m = json.loads((tmp_path / "report_metrics.json").read_text())
    assert m["gait"]["per_side"] and all(not v["cycles"] for v in m["gait"]["per_side"].values())
    assert "No gait events" in " ".join(m["notes"])


def test_demo_says_why_it_is_implausible(demo_run):
    """The demo's contact flags are raised and its note says why; the why is checked with OpenSim.

    Oracle: the example model's own markers placed by OpenSim along the synthetic kinematics, and
    the synthetic ground reaction (examples/trial.py). A planted foot keeps its heel within a few
    cm while loaded; the synthetic one moves 20 cm (the note's number) and sinks below the floor.
    """
    from myoforce.backends import import_opensim
    from myoforce.examples import example_model_path, example_trial

    result, content, *_ = demo_run
    raised = {(f.id, f.subject) for f in content.flags}
    assert ("contact_above_in_vivo", "so-II: knee_r") in raised and ("contact_above_in_vivo", "so-II: hip_r") in raised
    note = next(n for n in content.notes if n.startswith("Demo:"))
    assert "heel marker moves 20 cm forward" in note and "5 cm below the floor" in note
    osim = import_opensim()
    trial, kin = example_trial()
    model = osim.Model(str(example_model_path()))
    state = model.initSystem()
    q, cs, ms = kin.coordinates, model.getCoordinateSet(), model.getMarkerSet()
    fp = trial.force_plates[0]
    fy = np.interp(q.time, fp.force.time, np.asarray(fp.force.values).reshape(fp.force.n_frames, -1)[:, 1])
    heel_x, lowest = [], []
    for i in np.flatnonzero(fy > 0.5 * result.body_weight):
        for j, c in enumerate(q.labels):
            cs.get(c).setValue(state, float(q.values[i, j]), False)
        model.realizePosition(state)
        heel_x.append(ms.get("R_FCC").getLocationInGround(state).get(0))
        lowest.append(min(ms.get(n).getLocationInGround(state).get(1) for n in ("R_FCC", "R_FM1", "R_FM2", "R_FM5")))
    assert np.ptp(heel_x) == pytest.approx(0.20, abs=0.01)  # the note rounds to 1 cm
    assert min(lowest) == pytest.approx(-0.05, abs=0.006)
    # and the ID peaks of the note, per kg of the 73 kg reference subject
    mo = result.joint_moments.moments
    mass = result.body_weight / 9.80665
    assert np.max(np.abs(mo.channel("hip_flexion_r"))) / mass == pytest.approx(2.2, abs=0.05)
    assert np.max(np.abs(mo.channel("knee_angle_r"))) / mass == pytest.approx(1.4, abs=0.05)


@pytest.fixture(scope="module")
def equinus_stages(shared_data, tmp_path_factory):
    """``myoforce run`` on equinus normal02 (right-leg example model), and a folder of stage outputs
    of the same trial: the run's kinematics, moments and so-II solution with the EMG envelopes of the
    stage command ``myoforce emg`` (the run's preset, peak-normalized), reported by ``myoforce report``."""
    import contextlib
    import io
    import shutil
    import warnings

    from myoforce.cli import main
    from myoforce.examples import example_model_path
    from myoforce.pipeline.config import RunConfig

    def cli(*argv):
        err = io.StringIO()
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
            rc = main([str(a) for a in argv])
        assert rc == 0, f"myoforce {argv[0]} exited {rc}: {err.getvalue()[-2000:]}"
        return err.getvalue()

    c3d = shared_data("equinus-gait-moissenet2019") / "normal02_out.c3d"
    model = example_model_path()
    tmp = tmp_path_factory.mktemp("equinus")
    run, st = tmp / "run", tmp / "stages"
    cli("run", "--model", model, "--trial", c3d, "--methods", "so-II", "--out", run, "--no-progress")
    st.mkdir()
    for name in ("kinematics.sto", "joint_moments.sto"):
        shutil.copy(run / name, st / name)
    shutil.copytree(run / "so-II", st / "so-II")
    cli("emg", c3d, "--preset", RunConfig().emg_preset, "--normalize", "peak", "--out", st / "envelopes.sto")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        path, content = run_report(st, model=model, trial=c3d)
    return {"run": run, "stages": st, "c3d": c3d, "model": model, "path": path, "content": content,
            "warnings": [str(w.message) for w in caught]}


def test_report_of_stage_outputs_with_emg(equinus_stages):
    """The EMG section of a folder report, from ``myoforce emg``'s file.

    Oracles: r recomputed with NumPy from the written files (so-II/activations.sto and the envelope
    file, linearly interpolated onto the solution's frames, negative ringing set to 0 as docs/report.md
    says); the run's own metrics, whose envelopes came from the C3D in memory through the same preset
    and normalization (so equal to float round-off of the .sto text: 1e-9).
    """
    from myoforce.io.sto import read_sto
    from myoforce.model.profile import read_model_profile

    d = equinus_stages
    st, content = d["stages"], d["content"]
    m = json.loads((st / "report_metrics.json").read_text())
    assert m["inputs"]["emg"].endswith("envelopes.sto") and m["inputs"]["solutions"][0].endswith("so-II")
    env = read_sto(st / "envelopes.sto", rotational=())
    act = read_sto(st / "so-II" / "activations.sto", rotational=())
    mapping = read_model_profile(d["model"]).emg_mapping
    pairs = [(ch, mu) for ch in env.labels for mu in mapping.get(ch, ()) if mu in act.labels]
    assert len(pairs) >= 10  # 10 EMG channels of the right leg, glutei mapped to several bundles
    folder = m["methods"]["so-II"]["muscles"]
    run = json.loads((d["run"] / "metrics.json").read_text())["methods"]["so-II"]["muscles"]
    assert set(folder) == {mu for _, mu in pairs} == set(run)
    for ch, mu in pairs:
        e = np.maximum(np.interp(act.time, env.time, env.channel(ch)), 0.0)
        r = np.corrcoef(act.channel(mu), e)[0, 1]
        assert folder[mu]["r"] == pytest.approx(r, abs=1e-9), mu
        for k in ("r", "xcorr", "lag_s", "concordance_percent"):
            assert folder[mu][k] == pytest.approx(run[mu][k], abs=1e-9), (mu, k)
    # the section: one panel per muscle with EMG, the envelope and so-II with an on/off bar each
    sec = next(s for s in content.sections if s.id == "activations")
    assert {p.key for p in sec.panels} == set(folder)
    for p in sec.panels:
        assert [t.role for t in p.traces] == ["emg", "method"] and [b.label for b in p.onoff] == ["EMG", "so-II"]
        assert all(b.time_intervals and b.cycle_intervals for b in p.onoff), p.key
    assert set(m["emg_onoff"]["signals"]) == {"EMG", "so-II"}


def test_report_of_stage_outputs_uses_the_c3d_events(equinus_stages):
    """Events, stance and cycles from ``--trial T.c3d`` (PROVENANCE.md: RHS 0.025, RTO 0.635, RHS 1.010 s),
    the same as the run's; the plate-to-foot assignment that only names contacts no C3D event names
    is in the provenance, its warnings are not the report's (the run's kinematics are in the example
    model's sagittal frame, not the C3D's)."""
    d = equinus_stages
    content = d["content"]
    right = next(s for s in content.sides if s.side == "Right")
    assert [s.side for s in content.sides] == ["Right"]
    assert right.stance[0] == pytest.approx((0.025, 0.635), abs=1e-3)
    run = json.loads((d["run"] / "metrics.json").read_text())
    m = json.loads((d["stages"] / "report_metrics.json").read_text())
    assert m["gait"]["per_side"]["Right"]["stance_s"] == run["gait"]["per_side"]["Right"]["stance_s"]
    assert not [w for w in d["warnings"] if "not applied" in w], d["warnings"]
    steps = {s["step"]: s["parameters"] for s in m["provenance"]}
    assert steps["plate_assignment"]["mode"] == "automatic" and steps["gait_events"]["events_of_unknown_foot"] == 0
