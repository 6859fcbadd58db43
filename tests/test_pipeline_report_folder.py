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
