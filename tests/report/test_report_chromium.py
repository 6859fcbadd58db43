"""Reports rendered by headless Chromium (issue 13, acceptance 1 and 2).

1. ``myoforce run`` on OpenSim's gait2392 subject01 from its TRC markers, GRF .mot and ExternalLoads
   .xml (two methods keep it short), and ``myoforce report`` on a folder written by the stage
   commands ``ik``, ``id``, ``solve``, ``contact``: every figure is decoded by the browser, and every
   gait-cycle figure's x axis runs 0-100 % (``data-xlim``, read from the drawn axes).
2. ``myoforce run`` on equinus ``normal02_out.c3d`` with the built-in one-leg (right) model shades the
   right stance 0.025-0.635 s of the C3D events (PROVENANCE.md: RHS 0.025, RTO 0.635, RHS 1.010 s),
   not the left stance (LHS 0.510-LTO 1.110 s): checked in the gait-cycle table and in the pixels of
   the joint-angle figure.

Chromium is Debian's ``chromium`` package. Without it the test skips with the reason; with
``CI=true`` it fails instead, so that CI always renders the report.
"""

from __future__ import annotations

import base64
import contextlib
import io
import re
import subprocess

import numpy as np
import pytest

from myoforce.cli import main

STANCE_RGB = (0xE8, 0xEE, 0xF7)  # report/figures.py STANCE_COLOR


def _cli(*argv) -> str:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main([str(a) for a in argv])
    assert rc == 0, f"myoforce {' '.join(map(str, argv[:1]))} exited {rc}: {err.getvalue()[-2000:]}"
    return out.getvalue()


def _render(chromium, path, tmp, name, screenshot=False):
    url = path.resolve().as_uri()
    common = [*chromium, f"--user-data-dir={tmp / ('profile-' + name)}", "--virtual-time-budget=8000"]
    png = tmp / f"{name}.png"
    if screenshot:  # one page is enough to see that the plots are painted
        subprocess.run([*common, f"--screenshot={png}", "--window-size=1200,9000", url],
                       check=True, capture_output=True, timeout=180)
    dom = subprocess.run([*common, "--dump-dom", url], check=True, capture_output=True, timeout=180,
                         text=True).stdout
    return {"html": path.read_text(encoding="utf-8"), "dom": dom, "png": png}


@pytest.fixture(scope="module")
def rendered(shared_data, tmp_path_factory, chromium):
    exe = chromium  # the command (tests/conftest.py)
    from myoforce.examples import example_model_path

    s01 = shared_data("opensim-gait2392-subject01")
    eq = shared_data("equinus-gait-moissenet2019")
    tmp = tmp_path_factory.mktemp("chromium")
    model = s01 / "OutputReference" / "subject01_simbody.osim"
    trc, mot, xml = s01 / "subject01_walk1.trc", s01 / "subject01_walk1_grf.mot", s01 / "subject01_walk1_grf.xml"
    out = {}
    # 1a. myoforce run from TRC + GRF + ExternalLoads
    _cli("run", "--model", model, "--markers", trc, "--grf", mot, "--external-loads", xml,
         "--methods", "so-II,so-opensim", "--out", tmp / "run", "--no-progress")
    out["run"] = _render(exe, tmp / "run" / "report.html", tmp, "run", screenshot=True)
    # 1b. the stage commands into one folder, then myoforce report on it
    st = tmp / "stages"
    st.mkdir()
    _cli("ik", "--model", model, "--markers", trc, "--time-range", 0.5, 2.0, "--out", st / "walk_ik.mot")
    _cli("id", "--model", model, "--kinematics", st / "walk_ik.mot", "--grf", mot, "--external-loads", xml,
         "--lowpass", 6, "--out", st / "walk_id.sto")
    _cli("solve", "--model", model, "--kinematics", st / "walk_ik.mot", "--moments", st / "walk_id.sto",
         "--method", "so-II", "--lowpass", 6, "--out", st / "so-II", "--no-progress")
    _cli("contact", "--model", model, "--kinematics", st / "walk_ik.mot", "--forces", st / "so-II" / "forces.sto",
         "--grf", mot, "--external-loads", xml, "--lowpass", 6, "--out", st / "so-II" / "contact_forces.sto")
    text = _cli("report", st, "--grf", mot, "--external-loads", xml)
    assert f"report: {(st / 'report.html').resolve()}" in text
    out["stages"] = _render(exe, st / "report.html", tmp, "stages")
    # 2. equinus normal02 with the built-in right-leg model (C3D events)
    _cli("run", "--model", example_model_path(), "--trial", eq / "normal02_out.c3d", "--methods", "so-II",
         "--out", tmp / "normal02", "--no-progress")
    out["normal02"] = _render(exe, tmp / "normal02" / "report.html", tmp, "normal02")
    out["tmp"] = tmp
    return out


def _figures(dom):
    return re.findall(r"<figure\b([^>]*)>\s*(<img\b[^>]*>)", dom)


@pytest.mark.parametrize("which", ["run", "stages", "normal02"])
def test_every_figure_is_decoded_by_the_browser(rendered, which):
    dom = rendered[which]["dom"]
    imgs = re.findall(r"<img\b[^>]*>", dom)
    assert len(imgs) >= 8, len(imgs)  # kinematics, activations, moments, contact: time + gait cycle each
    for tag in imgs:
        src = re.search(r'src="data:image/png;base64,([^"]+)"', tag)
        assert src, tag[:120]  # embedded, never a file or URL
        size = re.search(r'data-decoded="(\d+)x(\d+)"', tag)  # set by the report's script after load
        assert size, tag[-120:]
        data = base64.b64decode(src.group(1))
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        header = (int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big"))
        assert (int(size.group(1)), int(size.group(2))) == header  # the browser decoded the whole image
        assert header[0] >= 600 and header[1] >= 100
    assert 'data-loaded="yes"' in dom


@pytest.mark.parametrize("which", ["run", "stages", "normal02"])
def test_gait_cycle_axes_run_0_to_100(rendered, which):
    figs = _figures(rendered[which]["dom"])
    cycle = [attrs for attrs, _ in figs if 'data-axis="gait-cycle"' in attrs]
    time = [attrs for attrs, _ in figs if 'data-axis="time"' in attrs]
    # one gait-cycle figure per section: joint angles, activations, moments, contact forces
    assert len(cycle) == 4 and len(time) == 4, (len(cycle), len(time))
    for attrs in cycle:
        assert 'data-xlim="0,100"' in attrs, attrs
    spans = {re.search(r'data-xlim="([^"]+)"', a).group(1) for a in time}
    assert len(spans) == 1 and spans != {"0,100"}  # the time figures share the trial's span (s)


def test_run_from_trc_grf_and_external_loads_finds_the_right_cycle(rendered):
    html = rendered["run"]["html"]
    # the right foot strikes at 0.618 and 1.853 s in the GRF (PROVENANCE.md): one complete cycle
    row = re.search(r"<tr data-side='Right' data-stance='([^']*)'>", html)
    assert row, "no right-side row in the gait-cycle table"
    first = [tuple(map(float, x.split("-"))) for x in row.group(1).split(";")]
    assert any(abs(a - 0.618) < 0.004 and abs(b - 1.409) < 0.004 for a, b in first), first
    assert "ExternalLoads XML" in html  # where the events came from is in the report


def test_report_of_stage_outputs_reads_every_kind(rendered):
    import json

    m = json.loads((rendered["tmp"] / "stages" / "report_metrics.json").read_text())
    inputs = m["inputs"]
    assert inputs["kinematics"].endswith("walk_ik.mot") and inputs["moments"].endswith("walk_id.sto")
    assert inputs["marker_errors"].endswith("walk_ik_marker_errors.sto")
    assert [p.split("/")[-1] for p in inputs["solutions"]] == ["so-II"]
    so = m["methods"]["so-II"]
    assert so["frames_solved"] == so["n_frames"] == 91
    # the moment arms the report computes from the model reproduce solve's moment balance
    # (so-II meets ID exactly on solved frames; 0.5 N*m allows the spline-vs-solve kinematics difference)
    assert so["moments"]["knee_angle_r"]["rms_id_minus_muscles"] < 0.5
    assert "knee_r_on_tibia_r_in_tibia_r" in so["peak_contact"]
    assert {"ik_marker_rms", "ik_marker_max", "pelvis_residual_force"} <= set(m["flags"]["checked"])


def _shaded_fraction_columns(png):
    """Columns (as fractions of the first panel's axes width) shaded in stance colour in that panel."""
    from PIL import Image

    img = np.asarray(Image.open(png).convert("RGB"), dtype=int)
    h, w, _ = img.shape
    panel = img[: int(0.45 * h), : w // 3]  # the top-left panel (3 columns of panels)
    stance = np.all(np.abs(panel - np.array(STANCE_RGB)) <= 2, axis=2)
    rows = np.flatnonzero(stance.sum(axis=1) > 0.1 * panel.shape[1])  # the shaded axes, not the legend swatch
    band = stance[rows[0]:rows[-1] + 1]
    dark = np.all(panel[rows[0]:rows[-1] + 1] < 90, axis=2)  # black spines
    spine_cols = np.flatnonzero(dark.mean(axis=0) > 0.8)
    x0, x1 = spine_cols[0], spine_cols[-1]
    shaded = band.mean(axis=0) > 0.5
    return x0, x1, shaded


def test_normal02_shades_the_right_stance_not_the_left(rendered):
    html = rendered["normal02"]["html"]
    sides = re.findall(r"<tr data-side='(\w+)' data-stance='([^']*)'>", html)
    assert [s for s, _ in sides] == ["Right"]  # one-leg right model: the left side is not analysed
    intervals = [tuple(map(float, x.split("-"))) for x in sides[0][1].split(";")]
    assert intervals[0] == pytest.approx((0.025, 0.635), abs=1e-3)
    # right swing 0.635-1.010 s is the left single stance: never shaded
    assert not any(a < 0.8 < b for a, b in intervals)
    # the pixels of the first time figure (joint angles, pelvis_tilt panel over 0-1.535 s)
    figs = _figures(html)
    attrs, img = next((a, i) for a, i in figs if 'data-axis="time"' in a)
    span = tuple(map(float, re.search(r'data-xlim="([^"]+)"', attrs).group(1).split(",")))
    png = rendered["tmp"] / "normal02_time.png"
    png.write_bytes(base64.b64decode(re.search(r'base64,([^"]+)"', img).group(1)))
    x0, x1, shaded = _shaded_fraction_columns(png)

    def col(t):
        return int(round(x0 + (t - span[0]) / (span[1] - span[0]) * (x1 - x0)))

    assert shaded[col(0.33)] and shaded[col(0.60)]          # right stance
    assert not shaded[col(0.75)] and not shaded[col(0.95)]  # right swing = left single stance
    assert shaded[col(1.2)]                                  # right stance again after RHS 1.010 s


def test_report_is_self_contained(rendered):
    for which in ("run", "stages", "normal02"):
        for ref in re.findall(r'(?:src|href)=["\']([^"\']+)', rendered[which]["html"]):
            assert ref.startswith(("data:", "#")), ref


def test_screenshot_shows_the_plots(rendered):
    from PIL import Image

    img = np.asarray(Image.open(rendered["run"]["png"]).convert("RGB"), dtype=float)
    assert img.shape[:2] == (9000, 1200)
    # the methods' curves are saturated colours (tab10); text, tables, the page and the joint-angle
    # curves (black) are grey/white/navy: a page without the activation figure has almost none
    sat = img.max(axis=2) - img.min(axis=2)
    assert np.mean(sat > 80) > 0.002, np.mean(sat > 80)
    # and the stance shading is on the page
    assert np.mean(np.all(np.abs(img - np.array(STANCE_RGB)) <= 2, axis=2)) > 0.01
