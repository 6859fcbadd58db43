"""``myoforce demo`` end to end, metrics.json against the report's tables and against the written
signals, failed methods shown as failed, atomic outputs."""

from __future__ import annotations

import contextlib
import io
import json
import re
import time
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from myoforce.cli import main
from myoforce.io.sto import read_sto
from myoforce.report.html import format_value


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "myoforce-demo"
    buf = io.StringIO()
    t0, c0 = time.perf_counter(), time.process_time()
    with contextlib.redirect_stdout(buf):
        rc = main(["demo", "--out", str(out), "--no-progress"])
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {"out": out, "rc": rc, "stdout": buf.getvalue(), "seconds": seconds, "cpu": cpu,
            "metrics": json.loads((out / "metrics.json").read_text()),
            "html": (out / "report.html").read_text(encoding="utf-8")}


class _Cells(HTMLParser):
    """Collects (data-key, text) of every element that carries a data-key attribute."""

    def __init__(self):
        super().__init__()
        self.cells, self._stack = [], []

    def handle_starttag(self, tag, attrs):
        key = dict(attrs).get("data-key")
        self._stack.append([key, ""])

    def handle_endtag(self, tag):
        if self._stack:
            key, text = self._stack.pop()
            if key is not None:
                self.cells.append((key, text.strip()))
            if self._stack:
                self._stack[-1][1] += text

    def handle_data(self, data):
        if self._stack:
            self._stack[-1][1] += data


def _lookup(metrics, key):
    node = metrics
    for part in key.split("/"):
        node = node[part]
    return node


def test_demo_succeeds_and_says_where_the_report_is(demo):
    assert demo["rc"] == 0
    # The under-a-minute claim is measured by benchmarks/bench_demo.py (wall time on an idle
    # machine), not here: test machines are shared and noisy. This bound only catches a hang.
    assert demo["seconds"] < 300.0, demo["seconds"]
    report = demo["out"] / "report.html"
    assert f"report: {report.resolve()}" in demo["stdout"]
    assert report.stat().st_size > 50_000  # figures are embedded, so the file is large


def test_demo_writes_the_documented_layout(demo):
    out, metrics = demo["out"], demo["metrics"]
    from myoforce.solvers.registry import NEEDS_CALIBRATION, SOLVERS

    # every registered method is tried, in order, but those that need a calibrated EMG-driven model
    assert list(metrics["methods"]) == [m for m in SOLVERS if m not in NEEDS_CALIBRATION]
    for method, entry in metrics["methods"].items():
        if entry["status"] == "failed" and "n_frames" not in entry:
            assert not (out / method).exists()
            continue
        for name in ("activations.sto", "forces.sto"):
            assert (out / method / name).is_file()
        if entry.get("contact_status") == "ok":
            assert (out / method / "contact_forces.sto").is_file()
    assert (out / "emg_envelopes.sto").is_file() and (out / "joint_moments.sto").is_file()
    assert not list(out.rglob("*.tmp"))  # atomic writes leave no temporary files


def test_every_table_number_is_in_metrics_json(demo):
    parser = _Cells()
    parser.feed(demo["html"])
    assert len(parser.cells) > 100  # comparison, per-muscle and moment tables
    for key, text in parser.cells:
        value = _lookup(demo["metrics"], key)  # KeyError: a table cell without a JSON number
        digits = 1 if "concordance" in key or "percent" in key else 3
        if "peak_N" in key or "peak_percent_bw" in key:
            digits = 0
        if "/moments/" in key:
            digits = 2
        assert text == format_value(value, digits), (key, text, value)
    keys = {k for k, _ in parser.cells}
    for method, entry in demo["metrics"]["methods"].items():
        assert f"methods/{method}/compute_time_s" in keys
        for muscle in entry.get("muscles", {}):
            assert f"methods/{method}/muscles/{muscle}/r" in keys


def test_emg_metrics_recomputed_from_the_written_files(demo):
    """Pearson r (np.corrcoef) and on/off concordance recomputed by hand from the .sto outputs."""
    out, metrics = demo["out"], demo["metrics"]
    emg = read_sto(out / "emg_envelopes.sto")
    threshold = metrics["settings"]["onoff_threshold"]
    checked = 0
    for method, entry in metrics["methods"].items():
        if "muscles" not in entry:
            continue
        act = read_sto(out / method / "activations.sto")
        for muscle, row in entry["muscles"].items():
            a, e = act.channel(muscle), emg.channel(muscle)
            if row["r"] is None:
                assert np.ptp(a) == 0  # undefined only for a constant activation
                continue
            # the .sto files hold the values to ~1e-12 relative precision, far below 1e-9
            assert row["r"] == pytest.approx(np.corrcoef(a, e)[0, 1], abs=1e-9)
            on_a, on_e = a > threshold * a.max(), e > threshold * e.max()
            assert row["concordance_percent"] == pytest.approx(100 * np.mean(on_a == on_e), abs=1e-9)
            checked += 1
        mean_r = np.mean([r["r"] for r in entry["muscles"].values() if r["r"] is not None])
        assert entry["mean"]["r"] == pytest.approx(mean_r, abs=1e-12)
    assert checked >= 17 * 5  # at least the five SO variants on all 17 muscles


def test_muscle_moments_are_moment_arms_times_forces(demo):
    """RMS(ID - muscles) equals the RMS of the reserve moments for fully solved frames (the moment
    balance), computed independently from the written forces and the example geometry."""
    from myoforce.examples import example_model_path
    from myoforce.data import Kinematics
    from myoforce.model.geometry import musculotendon_geometry

    out, metrics = demo["out"], demo["metrics"]
    q = read_sto(out / "kinematics.sto")
    from myoforce.examples.trial import synthetic_kinematics

    kin = synthetic_kinematics()
    np.testing.assert_allclose(q.values, kin.coordinates.values, atol=1e-9)  # the given kinematics, unchanged
    geo = musculotendon_geometry(example_model_path(), kin)
    tau_id = read_sto(out / "joint_moments.sto")
    for method in ("so-II", "so-opensim"):
        f = read_sto(out / method / "forces.sto").select(geo.muscles).values
        tau_m = np.einsum("kmc,km->kc", geo.moment_arms, f)
        for j, c in enumerate(geo.coordinates):
            rms = np.sqrt(np.mean((tau_id.channel(c) - tau_m[:, j]) ** 2))
            # 1e-6 N*m: the .sto round trip and the geometry are both exact to far better than that
            assert metrics["methods"][method]["moments"][c]["rms_id_minus_muscles"] == pytest.approx(rms, abs=1e-6)


def test_unimplemented_methods_are_reported_as_failed(demo):
    failed = {m: e for m, e in demo["metrics"]["methods"].items() if e["status"] == "failed"}
    for method, entry in failed.items():
        assert entry["message"]
        assert html_escape(entry["message"]) in demo["html"]
    assert 'id="failed"' in demo["html"] or "id='failed'" in demo["html"] or not failed


def html_escape(s):
    import html

    return html.escape(s)


def test_a_failing_method_is_failed_in_report_and_json(tmp_path, monkeypatch):
    """A method that raises does not stop the run; its message is in the report and metrics.json."""
    from myoforce.pipeline import run_demo
    from myoforce.solvers import registry

    def broken(**options):
        raise RuntimeError("deliberate failure for the test")

    monkeypatch.setitem(registry.SOLVERS, "broken-test", broken)
    result = run_demo(tmp_path / "out", methods=["so-II", "broken-test"], progress=False)
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    entry = metrics["methods"]["broken-test"]
    assert entry["status"] == "failed"
    assert entry["message"] == "RuntimeError: deliberate failure for the test"
    assert metrics["methods"]["so-II"]["status"] == "ok"
    html = (tmp_path / "out" / "report.html").read_text()
    assert "deliberate failure for the test" in html
    assert re.search(r"broken-test</b></td><td><span class=\"status-failed\">failed", html)
    assert [r.status for r in result.methods] == ["ok", "failed"]


def test_outputs_are_atomic(tmp_path, monkeypatch):
    """When rendering fails, an existing report is left untouched and no temporary file remains."""
    from myoforce.pipeline import run_demo
    from myoforce.report import html as report_html

    out = tmp_path / "out"
    out.mkdir()
    (out / "report.html").write_text("previous report")

    def fail(result):
        raise RuntimeError("rendering failed")

    monkeypatch.setattr(report_html, "render_report", fail)
    with pytest.raises(RuntimeError, match="rendering failed"):
        run_demo(out, methods=["so-I"], progress=False, overwrite=True)
    assert (out / "report.html").read_text() == "previous report"
    assert not list(out.rglob("*.tmp"))
