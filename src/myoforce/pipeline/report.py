"""The report's content: every curve the report draws, computed here (the report draws only).

One function builds it, :func:`build_content`, from a :class:`ReportInputs`; ``myoforce run`` makes
its inputs from the run (:func:`report_content`), ``myoforce report DIR`` from the files of a folder
(:mod:`myoforce.pipeline.report_folder`). :func:`build_content` also adds to the metrics what the
report shows beyond the method tables (``gait``: sides, cycles, stance; ``emg_onoff``; ``flags``), so
that metrics.json holds every number of the report.

What is drawn (docs/report.md): per analysed side (:mod:`.cycles`) the joint angles (deg; m for
translations), activations of every method with the EMG envelope and on/off bars (:mod:`.onoff`),
inverse-dynamics moments and the muscles' moments (N·m/kg, internal, positive in the direction of
the coordinate), resultant contact forces (%BW) with the in-vivo walking range of hip and knee; each
against time with the side's stance shaded, and over 0-100 % of the gait cycle as mean ± SD over
every complete cycle of the side in the trial.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from ..data import Events, TimeSeries
from ..report.content import (Band, Flag, MethodSummary, OnOff, Panel, ReportContent, Section, SideInfo,
                              Trace)
from .config import GRAVITY
from .cycles import (choose_sides, complete_cycles, cycle_stats, mean_foot_off, side_of,
                     stance_intervals)
from .onoff import onoff_intervals

__all__ = ["MethodData", "ReportInputs", "build_content", "report_content", "report_inputs", "MAIN_JOINTS"]

#: The joints drawn in the contact figure (every joint is in the tables and files).
MAIN_JOINTS = re.compile(r"^(hip|knee|walker_knee|ankle)(_|$)")


@dataclass(frozen=True, eq=False)
class MethodData:
    """One method's curves, as the report needs them (SI units; a failed method has none).

    ``activations`` (1) and ``muscle_moments`` (N*m or N per coordinate) on the solution's frames;
    ``reserve_moments`` the reserve/actuator generalized forces per coordinate; ``success`` the solved
    frames; ``contact_resultants`` resultant joint reaction force (N) per ``<joint>_on_<body>_in_<frame>``
    on ``contact_time`` (s).
    """

    method: str
    status: str
    message: str
    seconds: float
    activations: TimeSeries | None = None
    success: np.ndarray | None = None
    muscle_moments: TimeSeries | None = None
    reserve_moments: TimeSeries | None = None
    contact_status: str | None = None
    contact_message: str | None = None
    contact_time: np.ndarray | None = None
    contact_resultants: Mapping[str, np.ndarray] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class ReportInputs:
    """What a report is built from (every field optional but the sources; SI units).

    Attributes
    ----------
    trial_source, model_path : str
    events : Events
    legs : tuple of str
        The model's legs (:func:`~myoforce.pipeline.cycles.model_sides`).
    side : str or None
        ``r``, ``l``, ``both`` or None/``auto`` (:func:`~myoforce.pipeline.cycles.choose_sides`).
    kinematics : TimeSeries or None
        Coordinates (rad, m).
    moments : TimeSeries or None
        Inverse-dynamics generalized forces per coordinate (N*m, N).
    coordinates : tuple of str
        The coordinates whose moments the muscles produce (drawn in the moments section).
    emg : TimeSeries or None
        Envelopes per muscle (1, or V).
    methods : tuple of MethodData
    reference_contact : (ndarray, ndarray, str) or None
        Measured contact force: time (s), force (N), and the ``<joint>_on_...`` key it is compared with.
    body_weight : float or None, N
    mass : float or None, kg
    metrics : dict
        The metrics of the run (tables); updated in place by :func:`build_content`.
    notes : tuple of str
    marker_errors : TimeSeries or None
        IK marker errors (m).
    scale : mapping or None
        Static-pose marker errors ``{"rms_m", "max_m", "worst_marker"}``.
    residual_forces : TimeSeries or None
        Floating-base translational generalized forces (N).
    peak_grf : float or None, N
    partial_body : str or None
        Why pelvis residuals are not meaningful for this model.
    onoff_threshold : float
    origin : str
    """

    trial_source: str
    model_path: str
    events: Events = field(default_factory=Events)
    legs: tuple[str, ...] = ("Right", "Left")
    side: str | None = None
    kinematics: TimeSeries | None = None
    moments: TimeSeries | None = None
    coordinates: tuple[str, ...] = ()
    emg: TimeSeries | None = None
    methods: tuple[MethodData, ...] = ()
    reference_contact: tuple | None = None
    body_weight: float | None = None
    mass: float | None = None
    metrics: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    marker_errors: TimeSeries | None = None
    scale: Mapping[str, Any] | None = None
    residual_forces: TimeSeries | None = None
    peak_grf: float | None = None
    partial_body: str | None = None
    onoff_threshold: float = 0.2
    origin: str = "myoforce run"


# --------------------------------------------------------------------------- from a run
def report_inputs(result) -> ReportInputs:
    """The :class:`ReportInputs` of a :class:`~myoforce.pipeline.results.RunResult`."""
    geo = result.geometry
    moments = result.joint_moments.moments
    units = [moments.unit(c) if c in moments.labels else "N*m" for c in geo.coordinates]
    methods = []
    for r in result.methods:
        sol, c = r.solution, r.contact
        kw: dict[str, Any] = {}
        if sol is not None:
            kw.update(activations=sol.activations, success=sol.success, reserve_moments=sol.reserve_moments,
                      muscle_moments=sol.muscle_moments(geo, units))
        if c is not None:
            kw.update(contact_status=c.status, contact_message=c.message)
            if c.contact is not None:
                kw.update(contact_time=c.contact.time, contact_resultants=c.contact.resultants)
        methods.append(MethodData(r.method, r.status, r.message, r.seconds, **kw))
    reference = None
    if result.reference_contact is not None:
        e = next((m.get("contact_vs_reference") for m in result.metrics.get("methods", {}).values()
                  if isinstance(m.get("contact_vs_reference"), dict) and "estimate" in m["contact_vs_reference"]), None)
        if e:
            ref = result.reference_contact
            reference = (ref.time, ref.channel(e["reference_column"]), e["estimate"])
    residuals = result.joint_moments.residuals
    forces = None
    if residuals is not None:
        keep = [x for x, u in zip(residuals.labels, residuals.units) if u == "N"]
        forces = residuals.select(keep) if keep else None
    scale = None
    for s in result.provenance:
        if s.step == "scale" and "marker_rms_m" in s.parameters:
            scale = {"rms_m": s.parameters["marker_rms_m"], "max_m": s.parameters.get("marker_max_m"),
                     "worst_marker": s.parameters.get("worst_marker")}
    mass = result.body_weight / GRAVITY if result.body_weight else None
    return ReportInputs(
        trial_source=result.trial_source, model_path=result.model_path, events=result.events,
        legs=tuple(getattr(result, "legs", ()) or ("Right", "Left")), side=result.config.side,
        kinematics=result.kinematics.coordinates, moments=moments, coordinates=tuple(geo.coordinates),
        emg=result.emg, methods=tuple(methods), reference_contact=reference, body_weight=result.body_weight,
        mass=mass, metrics=result.metrics, notes=tuple(result.notes), marker_errors=result.kinematics.marker_errors,
        scale=scale, residual_forces=forces, peak_grf=getattr(result, "peak_grf", None),
        partial_body=getattr(result, "partial_body", None), onoff_threshold=result.config.onoff_threshold)


def report_content(result) -> ReportContent:
    """:class:`~myoforce.report.content.ReportContent` of a run (``result.metrics`` gains gait, flags, EMG on/off)."""
    return build_content(report_inputs(result))


# --------------------------------------------------------------------------- the one builder
def _span(inputs: ReportInputs) -> tuple[float, float]:
    for ts in (inputs.kinematics, inputs.moments, inputs.emg):
        if ts is not None and ts.n_frames:
            return float(ts.time[0]), float(ts.time[-1])
    for m in inputs.methods:
        if m.activations is not None:
            return float(m.activations.time[0]), float(m.activations.time[-1])
        if m.contact_time is not None and len(m.contact_time):
            return float(m.contact_time[0]), float(m.contact_time[-1])
    raise ValueError("nothing to report: no kinematics, moments, EMG, solution or contact forces")


def _solved(values, success) -> np.ndarray:
    out = np.array(values, dtype=float)
    if success is not None and out.shape[0] == np.shape(success)[0]:
        out[~np.asarray(success, dtype=bool)] = np.nan
    return out


class _Sides:
    """The analysed sides, their cycles and stance, and the side each channel is drawn for."""

    def __init__(self, inputs: ReportInputs, span):
        self.choice = choose_sides(inputs.side, inputs.legs, inputs.events, span)
        self.span = span
        self.cycles = {s: complete_cycles(inputs.events, s, span) for s in self.choice.sides}
        self.stance = {s: stance_intervals(inputs.events, s, span) for s in self.choice.sides}

    def of(self, name: str) -> str | None:
        """The side a channel is drawn for; None when it is of a side not analysed."""
        s = side_of(name)
        if s is None:
            return self.choice.sides[0]
        return s if s in self.choice.sides else None

    def windows(self) -> dict:
        w = {s: [(c.start, c.stop) for c in cyc] for s, cyc in self.cycles.items() if cyc}
        if self.choice.sides and self.choice.sides[0] in w:
            w[None] = w[self.choice.sides[0]]
        return w


def _trace(label, role, time, values, sides: _Sides, side) -> Trace:
    time = np.asarray(time, dtype=float)
    values = np.asarray(values, dtype=float)
    cyc = cycle_stats(time, values, sides.cycles.get(side, ())) if side else None
    return Trace(label, role, time, values, cyc)


def _angle_unit(unit: str) -> tuple[float, str]:
    return (180.0 / math.pi, "deg") if unit == "rad" else (1.0, unit)


def _kinematics_section(inputs: ReportInputs, sides: _Sides) -> Section | None:
    q = inputs.kinematics
    if q is None:
        return None
    panels = []
    for j, c in enumerate(q.labels):
        side = sides.of(c)
        if side is None or q.units[j] != "rad" or re.search(r"_beta$", c):
            continue
        scale, unit = _angle_unit(q.units[j])
        panels.append(Panel(c, c, f"angle ({unit}), + = + {c}", side,
                            (_trace("inverse kinematics", "kinematics", q.time, q.values[:, j] * scale, sides, side),)))
    if not panels:
        return None
    return Section("kinematics", "Joint angles", "Joint angles (deg) of the analysed side, in the model's "
                   "coordinate convention (OpenSim: + is the coordinate's positive direction).", tuple(panels))


def _activation_section(inputs: ReportInputs, sides: _Sides) -> tuple[Section | None, dict]:
    solved = [m for m in inputs.methods if m.activations is not None]
    emg = inputs.emg
    if not solved and emg is None:
        return None, {}
    if emg is not None:
        muscles = list(emg.labels)
    else:
        muscles = list(dict.fromkeys(x for m in solved for x in m.activations.labels))
    thr = inputs.onoff_threshold
    onoff_metrics: dict = {}
    panels = []
    for mu in muscles:
        side = sides.of(mu)
        if side is None:
            continue
        traces, bars = [], []
        if emg is not None and mu in emg.labels:
            tr = _trace("EMG envelope", "emg", emg.time, emg.channel(mu), sides, side)
            traces.append(tr)
            bars.append(_onoff("EMG", "emg", tr, thr))
            onoff_metrics.setdefault("EMG", {})[mu] = _onoff_dict(bars[-1])
        for m in solved:
            if mu not in m.activations.labels:
                continue
            tr = _trace(m.method, "method", m.activations.time, _solved(m.activations.channel(mu), m.success),
                        sides, side)
            traces.append(tr)
            bars.append(_onoff(m.method, "method", tr, thr))
            onoff_metrics.setdefault(m.method, {})[mu] = _onoff_dict(bars[-1])
        panels.append(Panel(mu, mu, "activation (1)", side, tuple(traces), tuple(bars),
                            ylim=(-0.07 * (len(bars) + 1), 1.05)))
    if not panels:
        return None, {}
    unit = emg.units[0] if emg is not None and emg.n_channels else "1"
    norm = "normalized to its trial peak (no absolute scale)" if unit == "1" else f"in {unit}"
    caption = ("Activation (1) of every method per muscle; grey: EMG envelope " + norm + ". Bars under each panel: "
               f"on/off of the EMG envelope (black) and of each method's activation (its colour): on where the signal "
               f"exceeds {thr:.0%} of its own peak for at least 30 ms (amplitude threshold on the envelope, after "
               "Hodges & Bui 1996; docs/report.md). Frames a method did not solve are not drawn.")
    notes = ()
    if emg is not None and len(panels) < len({x for m in solved for x in m.activations.labels}):
        notes = (f"The {len(panels)} muscles with EMG are shown; every muscle's activation is in "
                 "<method>/activations.sto.",)
    return Section("activations", "Activations vs EMG", caption, tuple(panels), notes), onoff_metrics


def _onoff(label, role, tr: Trace, thr) -> OnOff:
    t_int = tuple(onoff_intervals(tr.time, tr.values, threshold=thr))
    c_int = ()
    if tr.cycle is not None:
        # on the mean cycle, 30 ms as a share of the mean cycle duration is not known here: 3 % of the cycle
        c_int = tuple(onoff_intervals(tr.cycle.percent, tr.cycle.mean, threshold=thr, min_duration=3.0))
    return OnOff(label, role, t_int, c_int)


def _onoff_dict(bar: OnOff) -> dict:
    return {"on_off_s": [list(x) for x in bar.time_intervals], "on_off_percent_cycle": [list(x) for x in bar.cycle_intervals]}


def _moment_unit(unit: str, mass: float | None) -> tuple[float, str]:
    if mass:
        return 1.0 / mass, f"{unit.replace('*', '·')}/kg"
    return 1.0, unit.replace("*", "·")


def _moments_section(inputs: ReportInputs, sides: _Sides) -> Section | None:
    mo = inputs.moments
    if mo is None:
        return None
    coords = [c for c in (inputs.coordinates or mo.labels) if c in mo.labels]
    panels = []
    for c in coords:
        side = sides.of(c)
        if side is None:
            continue
        scale, unit = _moment_unit(mo.unit(c), inputs.mass)
        traces = [_trace("inverse dynamics", "id", mo.time, mo.channel(c) * scale, sides, side)]
        for m in inputs.methods:
            if m.muscle_moments is not None and c in m.muscle_moments.labels:
                traces.append(_trace(f"{m.method} muscles", "method", m.muscle_moments.time,
                                     _solved(m.muscle_moments.channel(c), m.success) * scale, sides, side))
        panels.append(Panel(c, c, f"moment ({unit}), internal,\n+ = toward + {c}", side, tuple(traces)))
    if not panels:
        return None
    per = "per kg of body mass" if inputs.mass else "not per kg (body mass unknown)"
    return Section("moments", "Joint moments", "Net internal joint moments (" + per + "): dashed black = inverse "
                   "dynamics; coloured = Σ moment arm × muscle force of each method (the gap is carried by the reserve "
                   "actuators). Sign: OpenSim's convention, positive in the direction of the coordinate's positive "
                   "motion (shown in the joint-angle panels).", tuple(panels))


def _contact_section(inputs: ReportInputs, sides: _Sides) -> Section | None:
    from ..validation.references import in_vivo_band

    with_contact = [m for m in inputs.methods if m.contact_resultants]
    if not with_contact:
        return None
    bw = inputs.body_weight
    scale, unit = (100.0 / bw, "%BW") if bw else (1.0, "N")
    joints = list(dict.fromkeys(j for m in with_contact for j in m.contact_resultants))
    shown = [j for j in joints if MAIN_JOINTS.match(j)] or joints
    panels = []
    for j in shown:
        name = j.split("_on_")[0]
        side = sides.of(name)
        if side is None:
            continue
        traces = [_trace(m.method, "method", m.contact_time, _solved(m.contact_resultants[j], m.success) * scale,
                         sides, side) for m in with_contact if j in m.contact_resultants]
        ref = inputs.reference_contact
        if ref is not None and ref[2] == j:
            traces.append(_trace("measured", "measured", ref[0], np.asarray(ref[1]) * scale, sides, side))
        band = in_vivo_band(j)
        b = None
        if band is not None and bw:
            b = Band(band.low, band.high, f"in-vivo peak range, {band.task}")
        title = name if b is None else f"{name} (in vivo {band.low:.0f}–{band.high:.0f} %BW)"
        panels.append(Panel(j, title, f"resultant contact force ({unit})", side, tuple(traces), band=b))
    if not panels:
        return None
    measured = any(t.role == "measured" for p in panels for t in p.traces)
    return Section("contact", "Joint contact forces", ("Black dashed: measured (--reference-contact). " if measured else "")
                   + "Resultant joint reaction force per joint (hip, knee and ankle "
                   "of the analysed side; every joint is in the table and in <method>/contact_forces.sto), in % of body "
                   "weight. Band: the published in-vivo range of the peak in level walking (hip: OrthoLoad, Bergmann et "
                   "al. 2016; knee: D'Lima et al. 2013, Kutzner et al. 2010). Frames a method did not solve are not "
                   "drawn.", tuple(panels))


def build_content(inputs: ReportInputs) -> ReportContent:
    """The report of ``inputs`` (module docstring); adds ``gait``, ``emg_onoff`` and ``flags`` to ``inputs.metrics``."""
    from .flags import evaluate_flags

    span = _span(inputs)
    sides = _Sides(inputs, span)
    side_infos = []
    for s in sides.choice.sides:
        fo, fo_sd = mean_foot_off(sides.cycles[s])
        side_infos.append(SideInfo(s, tuple(sides.stance[s]),
                                   tuple((c.start, c.stop, c.foot_off) for c in sides.cycles[s]), fo, fo_sd))
    kin = _kinematics_section(inputs, sides)
    act, onoff = _activation_section(inputs, sides)
    mom = _moments_section(inputs, sides)
    con = _contact_section(inputs, sides)
    sections = tuple(s for s in (kin, act, mom, con) if s is not None)
    flags = evaluate_flags(
        methods=[(m.method, m.activations, m.reserve_moments, m.contact_time, dict(m.contact_resultants) or None)
                 for m in inputs.methods],
        moments=inputs.moments, residual_forces=inputs.residual_forces, peak_grf=inputs.peak_grf,
        body_weight=inputs.body_weight, marker_errors=inputs.marker_errors, scale=inputs.scale,
        windows=sides.windows(), partial_body=inputs.partial_body, sides=sides.choice.sides)
    metrics = inputs.metrics
    metrics["gait"] = {
        **sides.choice.as_dict(), "span_s": list(span),
        "per_side": {i.side: {"stance_s": [list(x) for x in i.stance],
                              "cycles": [{"start_s": a, "stop_s": b, "foot_off_s": fo,
                                          "foot_off_percent": None if fo is None else 100 * (fo - a) / (b - a)}
                                         for a, b, fo in i.cycles],
                              "mean_foot_off_percent": i.foot_off_percent} for i in side_infos}}
    metrics["emg_onoff"] = {"method": "amplitude threshold on the envelope (Hodges & Bui 1996 family), "
                                      f"{inputs.onoff_threshold:g} x own trial peak, runs >= 30 ms",
                            "threshold": inputs.onoff_threshold, "signals": onoff}
    metrics["flags"] = flags
    raised = tuple(Flag(f["id"], f["subject"], f["message"], f.get("value"), f.get("threshold"), f["unit"], f["source"])
                   for f in flags["raised"])
    summaries = tuple(MethodSummary(m.method, m.status, m.message, m.seconds) for m in inputs.methods)
    return ReportContent(
        title="myoforce — muscle-force method comparison", trial_source=inputs.trial_source,
        model_path=inputs.model_path, metrics=metrics, side_rule=sides.choice.rule, sides=tuple(side_infos),
        span=span, sections=sections, methods=summaries, flags=raised, notes=tuple(inputs.notes),
        body_weight=inputs.body_weight, origin=inputs.origin)
