"""Plausibility flags: checks of a run against published limits (docs/report.md, "Plausibility flags").

Each check is a pure function of arrays; :data:`RULES` holds every threshold with its source. Only
channels of the analysed sides (and of no side) are checked, over the analysed cycles of their side
(every frame when the side has no complete cycle). A check
returns the flags it raises (an empty list when the run passes it), and :func:`evaluate_flags`
collects them, with the checks that could not be made and why, into ``metrics.json["flags"]``.

========================  =====================================================  ==========================================
rule                      raised when                                            source
========================  =====================================================  ==========================================
contact_above_in_vivo     peak resultant hip/knee contact force (analysed        Bergmann et al. 2016 (hip), D'Lima et al.
                          cycles) > upper end of the in-vivo walking range        2013 / Kutzner et al. 2010 (knee)
activation_saturated      a muscle's activation >= 0.99 on more than 5 % of the   our threshold (no published limit): a
                          analysed cycles' frames                                 saturated muscle is too weak for the task
reserve_share             peak |reserve| of a coordinate > 10 % of its peak        OpenSim best practices (peak reserve
                          |inverse-dynamics moment| (and > 1 N·m)                 torques < 10 % of peak joint torques)
ik_marker_rms             largest per-frame RMS marker error of IK > 2 cm         OpenSim best practices (RMS < ~2 cm)
ik_marker_max             largest marker error of IK > 4 cm                       OpenSim best practices (max < 4 cm)
pelvis_residual_force     peak |pelvis residual force| > 5 % of the peak          Hicks et al. 2015 (residual forces < 5 %
                          resultant ground reaction force                         of the maximum external force)
scale_marker_rms          RMS marker error of the static pose > 1 cm              OpenSim best practices (scaling: RMS < 1
                                                                                  cm)
scale_marker_max          largest marker error of the static pose > 2 cm          OpenSim best practices (scaling: max < 2
                                                                                  cm for bony landmarks)
========================  =====================================================  ==========================================

References
----------
.. [1] Hicks JL, Uchida TK, Seth A, Rajagopal A, Delp SL (2015). Is my model good enough? Best
   practices for verification and validation of musculoskeletal models and simulations of movement.
   J Biomech Eng 137(2):020905. doi:10.1115/1.4029304
.. [2] OpenSim documentation, "Simulation with OpenSim - Best Practices" (checklists for scaling,
   inverse kinematics, RRA/CMC reserves and residuals), simtk-confluence.stanford.edu.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

__all__ = ["FlagRule", "RULES", "contact_flags", "saturation_flags", "reserve_flags", "ik_marker_flags",
           "residual_flags", "scale_marker_flags", "evaluate_flags", "partial_body_reason"]

_BEST_PRACTICES = "OpenSim documentation, Simulation with OpenSim - Best Practices"
_HICKS = "Hicks et al. 2015, J Biomech Eng 137:020905"


@dataclass(frozen=True)
class FlagRule:
    """One plausibility check: its threshold (in ``unit``), what it compares and the threshold's source."""

    id: str
    threshold: float | None
    unit: str
    definition: str
    source: str

    def as_dict(self) -> dict:
        return {"threshold": self.threshold, "unit": self.unit, "definition": self.definition, "source": self.source}


RULES: dict[str, FlagRule] = {r.id: r for r in (
    FlagRule("contact_above_in_vivo", None, "%BW",
             "peak resultant contact force of a hip or knee over the analysed cycles above the upper end of the "
             "published in-vivo range for level walking (threshold per joint: myoforce.validation.references."
             "IN_VIVO_WALKING_PEAKS)",
             "hip: Bergmann et al. 2016 (OrthoLoad, 10 subjects); knee: D'Lima et al. 2013 Table 1, Kutzner et al. 2010"),
    FlagRule("activation_saturated", 5.0, "% of frames",
             "share of the analysed cycles' frames in which a muscle's activation is >= 0.99",
             "our threshold (no published limit): a muscle at full activation for more than 5 % of a walking "
             "cycle means the model's muscles are too weak for the moments (healthy walking needs far less)"),
    FlagRule("reserve_share", 10.0, "% of peak |ID moment|",
             "peak |reserve actuator generalized force| of a coordinate over the analysed cycles, in % of the peak "
             "|inverse-dynamics moment| of that coordinate; a reserve peaking below 1 N·m (or N) is not flagged "
             "(negligible whatever its share)", f"{_BEST_PRACTICES} (peak reserve torques < 10 % of "
             "the peak joint torque); the 1 N·m floor is ours"),
    FlagRule("ik_marker_rms", 0.02, "m", "largest per-frame RMS marker error of inverse kinematics",
             f"{_BEST_PRACTICES} (inverse kinematics: RMS error less than about 2 cm)"),
    FlagRule("ik_marker_max", 0.04, "m", "largest marker error of inverse kinematics (any marker, any frame)",
             f"{_BEST_PRACTICES} (inverse kinematics: maximum marker error less than 4 cm)"),
    FlagRule("pelvis_residual_force", 5.0, "% of peak |GRF|",
             "peak magnitude of the pelvis residual force (the inverse-dynamics force on the floating base's "
             "translations), in % of the peak resultant ground reaction force",
             f"{_HICKS} (residual forces below 5 % of the maximum external force)"),
    FlagRule("scale_marker_rms", 0.01, "m", "RMS marker error of the scaled model in the static pose",
             f"{_BEST_PRACTICES} (scaling: RMS error less than 1 cm)"),
    FlagRule("scale_marker_max", 0.02, "m", "largest marker error of the scaled model in the static pose",
             f"{_BEST_PRACTICES} (scaling: maximum marker error less than 2 cm)"),
)}

SATURATION_LEVEL = 0.99  #: an activation at or above this is saturated (1)


def _flag(rule: str, subject: str, value: float, message: str, threshold: float | None = None, **extra) -> dict:
    r = RULES[rule]
    return {"id": rule, "subject": subject, "value": float(value),
            "threshold": float(r.threshold if threshold is None else threshold), "unit": r.unit,
            "message": message, "source": r.source, **extra}


def _window(time: np.ndarray, windows: Sequence[tuple[float, float]] | None) -> np.ndarray:
    """Frames inside any window (every frame when there is none)."""
    t = np.asarray(time, dtype=float)
    if not windows:
        return np.ones(t.shape, dtype=bool)
    keep = np.zeros(t.shape, dtype=bool)
    for a, b in windows:
        keep |= (t >= a - 1e-9) & (t <= b + 1e-9)
    return keep


def _analysed(name: str, sides) -> bool:
    """A channel of an analysed side, or of no side (``sides`` None: every channel)."""
    from .cycles import side_of

    s = side_of(name)
    return sides is None or s is None or s in sides


def contact_flags(method: str, time, resultants: Mapping[str, np.ndarray], body_weight: float,
                  windows: Mapping[str | None, Sequence[tuple[float, float]]] | None = None, sides=None) -> list[dict]:
    """``contact_above_in_vivo`` for every hip and knee of ``resultants`` (N, keyed ``<joint>_on_...``).

    ``windows``: side -> the analysed cycles (start, stop) in s; a joint's peak is taken over its side's
    cycles (over every frame when its side has none). ``sides``: the analysed sides (joints of another
    side are not checked; None: every joint).
    """
    from ..validation.references import in_vivo_band
    from .cycles import side_of

    out = []
    for key, force in resultants.items():
        band = in_vivo_band(key)
        if band is None or not _analysed(key.split("_on_")[0], sides):
            continue
        side = side_of(key.split("_on_")[0])
        keep = _window(time, (windows or {}).get(side))
        f = np.asarray(force, dtype=float)[keep]
        if not np.isfinite(f).any():
            continue
        peak = float(np.nanmax(f)) * 100.0 / body_weight
        if peak > band.high:
            out.append(_flag("contact_above_in_vivo", f"{method}: {key.split('_on_')[0]}", peak,
                             f"{method}: peak {key.split('_on_')[0]} contact force {peak:.0f} %BW is above the in-vivo "
                             f"range for {band.task} ({band.low:.0f}-{band.high:.0f} %BW, {band.source})",
                             threshold=band.high, method=method, joint=key))
    return out


def saturation_flags(method: str, activations, windows=None, *, share: float | None = None, sides=None) -> list[dict]:
    """``activation_saturated``: one flag per method naming every muscle over the share (TimeSeries, 1)."""
    from .cycles import side_of

    limit = RULES["activation_saturated"].threshold if share is None else share
    over = {}
    for j, m in enumerate(activations.labels):
        if not _analysed(m, sides):
            continue
        keep = _window(activations.time, (windows or {}).get(side_of(m)))
        a = np.asarray(activations.values[keep, j], dtype=float)
        a = a[np.isfinite(a)]
        if a.size:
            pct = 100.0 * float(np.mean(a >= SATURATION_LEVEL))
            if pct > limit:
                over[m] = round(pct, 1)
    if not over:
        return []
    worst = max(over, key=over.get)
    names = ", ".join(f"{m} ({p:.0f} %)" for m, p in sorted(over.items(), key=lambda kv: -kv[1])[:8])
    return [_flag("activation_saturated", f"{method}: {len(over)} muscle(s)", over[worst],
                  f"{method}: activation >= {SATURATION_LEVEL} on more than {limit:g} % of the analysed frames in "
                  f"{len(over)} muscle(s): {names}{' ...' if len(over) > 8 else ''}",
                  threshold=limit, method=method, muscles=over)]


#: a reserve below this peak (N*m or N) is negligible whatever its share (gait2392's mtp joints carry 0.2 N*m)
RESERVE_FLOOR = 1.0


def reserve_flags(method: str, time, reserves, moments, windows=None, sides=None) -> list[dict]:
    """``reserve_share`` per coordinate: ``reserves`` and ``moments`` are TimeSeries on ``time`` (N*m or N).

    Raised when the peak reserve exceeds the share of the peak moment *and* :data:`RESERVE_FLOOR`.
    """
    from .cycles import side_of

    limit = RULES["reserve_share"].threshold
    out = []
    for c in reserves.labels:
        if c not in moments.labels or not _analysed(c, sides):
            continue
        keep = _window(time, (windows or {}).get(side_of(c)))
        r = np.abs(np.asarray(reserves.channel(c), dtype=float)[keep])
        tau = np.abs(np.asarray(moments.channel(c), dtype=float)[keep])
        if not (np.isfinite(r).any() and np.isfinite(tau).any()) or np.nanmax(tau) <= 0:
            continue
        pct = 100.0 * float(np.nanmax(r)) / float(np.nanmax(tau))
        if pct > limit and float(np.nanmax(r)) > RESERVE_FLOOR:
            unit = moments.unit(c).replace("*", "·")
            out.append(_flag("reserve_share", f"{method}: {c}", pct,
                             f"{method}: the reserve actuator of {c} peaks at {np.nanmax(r):.1f} {unit}, "
                             f"{pct:.0f} % of the peak inverse-dynamics moment ({np.nanmax(tau):.1f} {unit}; limit "
                             f"{limit:g} %)", method=method, coordinate=c))
    return out


def ik_marker_flags(marker_errors) -> list[dict]:
    """``ik_marker_rms`` and ``ik_marker_max`` of IK marker errors (TimeSeries, m, one column per marker)."""
    e = np.asarray(marker_errors.values, dtype=float)
    if e.size == 0 or not np.isfinite(e).any():
        return []
    per_frame_rms = np.sqrt(np.nanmean(e ** 2, axis=1))
    rms, k = float(np.nanmax(per_frame_rms)), int(np.nanargmax(per_frame_rms))
    flat = np.nanargmax(e)
    worst, kmax = float(e.flat[flat]), int(flat // e.shape[1])
    marker = marker_errors.labels[int(flat % e.shape[1])]
    out = []
    if rms > RULES["ik_marker_rms"].threshold:
        out.append(_flag("ik_marker_rms", "inverse kinematics", rms,
                         f"inverse kinematics: RMS marker error reaches {rms * 100:.1f} cm at "
                         f"{marker_errors.time[k]:.3f} s (limit {RULES['ik_marker_rms'].threshold * 100:g} cm)"))
    if worst > RULES["ik_marker_max"].threshold:
        out.append(_flag("ik_marker_max", f"inverse kinematics: {marker}", worst,
                         f"inverse kinematics: marker {marker} is {worst * 100:.1f} cm from the model at "
                         f"{marker_errors.time[kmax]:.3f} s (limit {RULES['ik_marker_max'].threshold * 100:g} cm)"))
    return out


def residual_flags(residual_forces, peak_grf: float, reference: str = "peak resultant GRF") -> list[dict]:
    """``pelvis_residual_force``: ``residual_forces`` (TimeSeries, N, the floating base's translations)."""
    f = np.asarray(residual_forces.values, dtype=float)
    if f.size == 0 or not (peak_grf > 0):
        return []
    mag = np.linalg.norm(np.nan_to_num(f), axis=1)
    pct = 100.0 * float(mag.max()) / peak_grf
    limit = RULES["pelvis_residual_force"].threshold
    if pct <= limit:
        return []
    k = int(mag.argmax())
    return [_flag("pelvis_residual_force", "inverse dynamics: pelvis", pct,
                  f"inverse dynamics: the pelvis residual force reaches {mag[k]:.0f} N at {residual_forces.time[k]:.3f} s, "
                  f"{pct:.0f} % of the {reference} ({peak_grf:.0f} N; limit {limit:g} %)",
                  channels=list(residual_forces.labels))]


def scale_marker_flags(rms: float | None, worst: float | None, marker: str = "") -> list[dict]:
    """``scale_marker_rms`` and ``scale_marker_max`` of the static pose (m)."""
    out = []
    if rms is not None and math.isfinite(rms) and rms > RULES["scale_marker_rms"].threshold:
        out.append(_flag("scale_marker_rms", "scaling", rms, f"scaling: RMS marker error {rms * 100:.1f} cm in the "
                         f"static pose (limit {RULES['scale_marker_rms'].threshold * 100:g} cm)"))
    if worst is not None and math.isfinite(worst) and worst > RULES["scale_marker_max"].threshold:
        out.append(_flag("scale_marker_max", f"scaling: {marker}".rstrip(": "), worst,
                         f"scaling: marker {marker or '?'} is {worst * 100:.1f} cm from the model in the static pose "
                         f"(limit {RULES['scale_marker_max'].threshold * 100:g} cm)"))
    return out


def evaluate_flags(*, methods=(), moments=None, residual_forces=None, peak_grf: float | None = None,
                   body_weight: float | None = None, marker_errors=None, scale: Mapping | None = None,
                   windows=None, partial_body: str | None = None, sides=None) -> dict:
    """Every check that the inputs allow, as ``metrics.json["flags"]``.

    Parameters
    ----------
    methods : sequence of (method, activations, reserve_moments, contact_time, contact_resultants)
        Per method: activations TimeSeries (1) or None; reserve generalized forces TimeSeries
        (N*m/N) or None; contact time (s) and resultants (N per ``<joint>_on_...``) or None.
    moments : TimeSeries, optional
        Inverse-dynamics generalized forces (N*m/N) per coordinate.
    residual_forces : TimeSeries, optional
        The floating base's translational generalized forces (N).
    peak_grf : float, optional, N
        Peak resultant ground reaction force; the body weight is the reference when unknown.
    body_weight : float, optional, N
    marker_errors : TimeSeries, optional
        IK marker errors (m).
    scale : mapping, optional
        ``{"rms_m", "max_m", "worst_marker"}`` of the static pose.
    windows : mapping side -> list of (start, stop), s
        The analysed cycles of each side.
    sides : collection of str, optional
        The analysed sides: muscles, coordinates and joints of another side are not checked.
    partial_body : str, optional
        Why the pelvis residuals are not meaningful (a model that stands for part of the body).

    Returns
    -------
    dict
        ``raised`` (list of flags), ``checked`` (rule ids evaluated), ``not_checked`` (rule id -> why),
        ``rules`` (every rule's threshold, definition and source).
    """
    raised, checked, skipped = [], set(), {}

    def why(rule, text):
        skipped.setdefault(rule, text)

    for method, acts, reserves, c_time, res in methods:
        if acts is not None:
            raised += saturation_flags(method, acts, windows, sides=sides)
            checked.add("activation_saturated")
        if reserves is not None and moments is not None:
            raised += reserve_flags(method, reserves.time, reserves,
                                    moments.with_values(np.column_stack([np.interp(reserves.time, moments.time, moments.values[:, j])
                                                                         for j in range(moments.n_channels)]),
                                                        time=reserves.time), windows, sides=sides)
            checked.add("reserve_share")
        if res and body_weight:
            raised += contact_flags(method, c_time, res, body_weight, windows, sides=sides)
            checked.add("contact_above_in_vivo")
    if not any(a is not None for _, a, *_ in methods):
        why("activation_saturated", "no muscle solution")
    if "reserve_share" not in checked:
        why("reserve_share", "no solution with inverse-dynamics moments")
    if "contact_above_in_vivo" not in checked:
        why("contact_above_in_vivo", "no contact forces (or no body weight)")
    if marker_errors is not None:
        raised += ik_marker_flags(marker_errors)
        checked.update({"ik_marker_rms", "ik_marker_max"})
    else:
        why("ik_marker_rms", "no IK marker errors (kinematics given, or not in the folder)")
        why("ik_marker_max", "no IK marker errors (kinematics given, or not in the folder)")
    if partial_body:
        why("pelvis_residual_force", partial_body)
    elif residual_forces is not None and residual_forces.n_channels:
        ref, what = (peak_grf, "peak resultant GRF") if peak_grf else (body_weight, "body weight (GRF not known)")
        if ref:
            raised += residual_flags(residual_forces, ref, what)
            checked.add("pelvis_residual_force")
    if "pelvis_residual_force" not in checked:
        why("pelvis_residual_force", "no floating-base residual forces")
    if scale:
        raised += scale_marker_flags(scale.get("rms_m"), scale.get("max_m"), scale.get("worst_marker") or "")
        checked.update({"scale_marker_rms", "scale_marker_max"})
    else:
        why("scale_marker_rms", "the model was not scaled in this run")
        why("scale_marker_max", "the model was not scaled in this run")
    return {"raised": raised, "checked": sorted(checked),
            "not_checked": {k: v for k, v in skipped.items() if k not in checked},
            "rules": {k: r.as_dict() for k, r in RULES.items()},
            "saturation_level": SATURATION_LEVEL}


def partial_body_reason(profile) -> str | None:
    """Why the pelvis residuals of a partial-body model (profile ``mass_fraction`` < 1) say nothing, or None."""
    f = getattr(profile, "mass_fraction", None)
    if f is None or f >= 1:
        return None
    return (f"the model stands for {100 * f:.0f} % of the body mass (model profile): its pelvis residuals carry the "
            "rest of the body, not an inconsistency of the data")
