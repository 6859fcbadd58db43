"""Figure functions: they draw the content they are given, with units on every axis, the stance of the
panel's side shaded, the gait-cycle axis 0-100 %; PNG output; table formatting."""

from __future__ import annotations

import base64

import numpy as np
import pytest

from myoforce.report import figures
from myoforce.report.content import Band, CycleCurve, OnOff, Panel, Trace
from myoforce.report.html import format_value


def _panel(side="Right", band=None, onoff=()):
    t = np.linspace(0, 1, 101)
    pct = np.linspace(0, 100, 101)
    curve = CycleCurve(pct, np.sin(np.pi * pct / 100) ** 2, np.full(101, 0.1), 2)
    traces = (Trace("so-I", "method", t, np.sin(np.pi * t) ** 2, curve),
              Trace("inverse dynamics", "id", t, 0.5 * np.sin(np.pi * t) ** 2, curve))
    return Panel("hip_flexion_r", "hip_flexion_r", "moment (N·m/kg), internal", side, traces, onoff, band)


def _spans(ax):
    """(x0, x1) of the vertical spans (stance shading) drawn on ``ax``."""
    from matplotlib.patches import Rectangle

    out = []
    for p in ax.patches:  # axvspan: a Rectangle spanning the axes' height (height 1 in axes units)
        if isinstance(p, Rectangle) and p.get_height() == 1 and not p.get_label().startswith("in-vivo"):
            out.append((round(float(p.get_x()), 6), round(float(p.get_x() + p.get_width()), 6)))
    return sorted(set(out))


def test_time_panel_has_units_and_shades_the_given_stance():
    ax = figures.plot_panel(_panel(), x="time", stance=[(0.1, 0.6)])
    assert ax.get_xlabel() == "time (s)" and ax.get_ylabel() == "moment (N·m/kg), internal"
    assert ax.get_title() == "hip_flexion_r" and len(ax.lines) == 2
    assert _spans(ax) == [(0.1, 0.6)]  # exactly the side's stance, nothing else
    other = figures.new_axes()
    assert figures.plot_panel(_panel(), ax=other) is other


def test_cycle_panel_runs_0_to_100_and_shades_stance_to_foot_off():
    ax = figures.plot_panel(_panel(band=Band(250, 280, "in-vivo")), x="cycle", foot_off=62.0)
    assert ax.get_xlabel() == "gait cycle (%)" and ax.get_xlim() == (0.0, 100.0)
    assert (0.0, 62.0) in _spans(ax)
    # mean lines drawn over the percent axis, SD as a band (2 cycles)
    assert all(np.allclose(line.get_xdata()[[0, -1]], [0, 100]) for line in ax.lines if len(line.get_xdata()) == 101)
    assert any(p.get_label() == "in-vivo" for p in ax.patches)


def test_onoff_bars_are_drawn_below_zero():
    bar = OnOff("EMG", "emg", ((0.1, 0.3),), ((10.0, 30.0),))
    ax = figures.plot_panel(_panel(onoff=(bar,)), x="cycle", foot_off=60.0)
    y = [line.get_ydata() for line in ax.lines if len(line.get_xdata()) == 2 and line.get_xdata()[0] == 10.0]
    assert y and y[0][0] < 0


def test_panels_figure_limits_and_hidden_axes():
    fig = figures.panels_figure([_panel(), _panel("Left")], x="cycle", foot_off={"Right": 60.0, "Left": 65.0}, ncols=3)
    assert figures.figure_xlim(fig) == (0.0, 100.0)
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert len(visible) == 2
    # each panel shades the stance of its own side
    assert (0.0, 60.0) in _spans(visible[0]) and (0.0, 65.0) in _spans(visible[1])
    fig = figures.panels_figure([_panel()], x="time", stance={"Right": [(0.2, 0.5)], "Left": [(0.6, 0.9)]},
                                xlim=(0.0, 1.0))
    assert figures.figure_xlim(fig) == (0.0, 1.0)
    assert _spans(fig.axes[0]) == [(0.2, 0.5)]


def test_metric_matrix_prints_values_and_blanks_nan():
    vals = np.array([[0.5, np.nan], [-0.25, 1.0]])
    ax = figures.plot_metric_matrix(vals, ["m1", "m2"], ["soleus_r", "tib_ant_r"])
    texts = sorted(t.get_text() for t in ax.texts)
    assert texts == ["-0.25", "0.50", "1.00"]  # NaN has no label


def test_compute_time_axis():
    ax = figures.plot_compute_time(["a", "b"], [0.01, 2.0], ["ok", "failed"])
    assert "s" in ax.get_xlabel() and ax.get_xscale() == "log"


def test_png_is_base64():
    fig = figures.panels_figure([_panel()], x="time")
    data = base64.b64decode(figures.to_png_base64(fig, dpi=50))
    assert data[:8] == b"\x89PNG\r\n\x1a\n"


def test_figures_use_no_gui_backend():
    # the report draws on matplotlib.figure.Figure objects only: no pyplot state, no GUI canvas
    ax = figures.new_axes()
    assert ax.figure.canvas.__class__.__name__ in ("FigureCanvasBase", "FigureCanvasAgg")


def test_format_value():
    assert format_value(None) == "—"
    assert format_value(0.12345) == "0.123"
    assert format_value(12.345, 1) == "12.3"
    assert format_value(7) == "7"


@pytest.mark.parametrize("role", ["emg", "kinematics", "measured"])
def test_every_role_draws(role):
    t = np.linspace(0, 1, 11)
    c = CycleCurve(np.linspace(0, 100, 101), np.ones(101), np.full(101, np.nan), 1)  # one cycle: no SD band
    p = Panel("x", "x", "y (1)", "Right", (Trace("a", role, t, t, c),))
    for x in ("time", "cycle"):
        ax = figures.plot_panel(p, x=x)
        assert ax.has_data()
