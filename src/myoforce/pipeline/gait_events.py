"""Gait events of a run from whatever the trial has: C3D events, force plates, or a GRF file.

* **C3D trial with force plates**: its events merged with foot strikes and foot offs detected on the
  plates (:func:`myoforce.signal.gait_events`; the C3D event wins within 50 ms). A detected contact
  that no C3D event names the foot of gets the foot inverse dynamics assigned the plate's contact to.
* **GRF file** (``.mot``/``.sto``, e.g. TRC markers + GRF + ExternalLoads): every force set of the
  file (``<prefix>force_v[xyz]``) is a plate; a contact is a run of vertical force (OpenSim ground
  ``y``) above 20 N lasting at least 50 ms (:func:`myoforce.signal.events.contact_phases`, crossing
  times interpolated); its foot is the body the ExternalLoads XML applies that force set to, or,
  without an XML, the foot inverse dynamics assigned the contact to
  (:func:`myoforce.model.external_loads.assign_plates`). The trial's own events (a C3D's) are kept
  and win within 50 ms.
* Where every event came from is in the provenance step ``gait_events`` (``source`` and each
  event's ``source``).
"""

from __future__ import annotations

import warnings
from pathlib import Path

from ..data import Events, ProvenanceStep, Trial
from ..errors import DataQualityWarning
from .cycles import side_of

__all__ = ["run_events", "peak_ground_reaction", "THRESHOLD_N", "MIN_CONTACT_S", "TOLERANCE_S"]

THRESHOLD_N = 20.0   #: vertical force of a contact, N (as the plate assignment of inverse dynamics)
MIN_CONTACT_S = 0.05  #: shorter runs above threshold are noise, s
TOLERANCE_S = 0.05   #: a trial event within this of a detected one wins, s


def _loads_record(moments) -> dict:
    for step in getattr(moments, "provenance", ()) or ():
        if step.step == "external_loads":
            return dict(step.parameters)
    return {}


def _feet_of(record: dict, plate: str, start: float | None, stop: float | None) -> str:
    """The side of the foot a plate contact was applied to in inverse dynamics ("General" if none)."""
    if record.get("mode") == "xml":
        for f in record.get("forces", ()):
            ident = str(f.get("force", ""))
            name = ident[: -len("force_v")] if ident.endswith("force_v") else ident
            if (name.rstrip("_") or "plate") == plate:
                return side_of(str(f.get("body", ""))) or "General"
        return "General"
    lo = -float("inf") if start is None else start
    hi = float("inf") if stop is None else stop
    best, overlap = "General", 0.0
    for a in record.get("assignments", ()):
        if a.get("plate") != plate or not a.get("body"):
            continue
        ov = min(hi, float(a["stop"])) - max(lo, float(a["start"]))
        if ov > overlap:
            best, overlap = side_of(str(a["body"])) or "General", ov
    return best


def _describe(ev: Events) -> list[dict]:
    return [{"time_s": float(t), "label": lab, "side": c, "source": s}
            for t, lab, c, s in zip(ev.times, ev.labels, ev.contexts, ev.sources)]


def run_events(trial: Trial, grf, *, external_loads=None, moments=None,
               loads_record: dict | None = None) -> tuple[Events, ProvenanceStep]:
    """Gait events of one run and where they came from (module docstring).

    Parameters
    ----------
    trial : Trial
        The trial (its events, and its force plates when ``grf`` is the trial).
    grf : Trial or str or os.PathLike
        The ground reactions inverse dynamics used: the trial, another Trial (a GRF C3D), or a GRF
        ``.mot``/``.sto`` path.
    external_loads : str or os.PathLike, optional
        The ExternalLoads XML of a GRF file.
    moments : JointMoments, optional
        The inverse dynamics of the run; its ``external_loads`` provenance step tells which foot each
        plate contact was applied to.
    loads_record : dict, optional
        That step's parameters given directly (a ``myoforce id`` output's provenance file).

    Returns
    -------
    (Events, ProvenanceStep)
    """
    from ..data.events import FOOT_OFF, FOOT_STRIKE
    from ..signal.events import contact_phases, gait_events, standardize_events

    record = dict(loads_record) if loads_record is not None else _loads_record(moments)
    if external_loads is not None and record.get("mode") != "xml":
        from ..model.external_loads import external_loads_bodies

        record = {"mode": "xml", "forces": [{"name": n, "body": b, "force": f}
                                            for n, b, f in external_loads_bodies(external_loads)]}
    own = standardize_events(trial.events)
    params: dict = {"threshold_N": THRESHOLD_N, "min_contact_s": MIN_CONTACT_S, "tolerance_s": TOLERANCE_S}
    if isinstance(grf, Trial):
        if not grf.force_plates:
            return own, ProvenanceStep("gait_events", {"source": "trial events only (no force plates)",
                                                       "events": _describe(own)})
        vertical = 1 if grf.force_plates[0].force.frame == "opensim" else 2
        with warnings.catch_warnings(record=True) as caught:  # a contact of unknown foot is resolved below
            warnings.simplefilter("always")
            detected = gait_events(grf, threshold=THRESHOLD_N, min_contact=MIN_CONTACT_S, tolerance=TOLERANCE_S,
                                   vertical_axis=vertical)
        for w in caught:
            if "cannot tell which foot" not in str(w.message):
                warnings.warn(w.message, w.category, stacklevel=2)
        contexts = list(detected.contexts)
        resolved = 0
        for k, (t, src, ctx) in enumerate(zip(detected.times, detected.sources, detected.contexts)):
            if ctx == "General" and src.startswith("force_plate:"):
                side = _feet_of(record, src.split(":", 1)[1], float(t), float(t))
                if side != "General":
                    contexts[k], resolved = side, resolved + 1
        unknown = [f"{t:.3f} s ({s})" for t, s, c in zip(detected.times, detected.sources, contexts) if c == "General"]
        if unknown:
            warnings.warn(f"{grf.source or 'trial'}: {len(unknown)} force-plate event(s) of unknown foot (no C3D "
                          f"event near them, no foot assigned by inverse dynamics): {', '.join(unknown)}; they are "
                          "not used for gait cycles", DataQualityWarning, stacklevel=2)
        events = Events(detected.times, detected.labels, contexts, detected.sources)
        if grf is not trial:
            events = own.merged(events, tolerance=TOLERANCE_S)
        params.update({"source": (f"C3D events of {trial.source or 'the trial'} merged with contacts detected on "
                                  f"the force plates of {grf.source or 'the trial'} (C3D events win within "
                                  f"{TOLERANCE_S * 1000:.0f} ms)"),
                       "function": "myoforce.signal.gait_events", "vertical_axis": vertical,
                       "events_with_foot_from_inverse_dynamics": resolved, "events_of_unknown_foot": len(unknown)})
        return events, ProvenanceStep("gait_events", {**params, "events": _describe(events)})
    from ..model.external_loads import plates_from_mot

    path = Path(grf)
    plates = plates_from_mot(path, threshold=THRESHOLD_N)
    times, labels, contexts, sources = [], [], [], []
    feet = {}
    for p in plates:
        for strike, off in contact_phases(p.time, p.force[:, 1], threshold=THRESHOLD_N, min_contact=MIN_CONTACT_S):
            side = _feet_of(record, p.name, strike, off)
            feet.setdefault(p.name, set()).add(side)
            for when, lab in ((strike, FOOT_STRIKE), (off, FOOT_OFF)):
                if when is not None:
                    times.append(when), labels.append(lab), contexts.append(side)
                    sources.append(f"grf:{path.name}:{p.name}")
    detected = Events(times, labels, contexts, sources)
    events = own.merged(detected, tolerance=TOLERANCE_S)
    how = (f"the ExternalLoads XML {external_loads}" if record.get("mode") == "xml" else
           "the automatic plate-to-foot assignment of inverse dynamics" if record else "no foot assignment (unknown)")
    params.update({"source": (f"vertical force of each force set of the GRF file {path} (OpenSim y up), the foot "
                              f"of each contact from {how}"
                              + (f"; merged with the events of {trial.source} (they win within "
                                 f"{TOLERANCE_S * 1000:.0f} ms)" if len(own) else "")),
                   "function": "myoforce.signal.events.contact_phases",
                   "feet": {k: sorted(v) for k, v in feet.items()}})
    return events, ProvenanceStep("gait_events", {**params, "events": _describe(events)})


def peak_ground_reaction(grf) -> float | None:
    """Peak magnitude (N) of the summed force of every plate (a Trial's force plates or a GRF file's force
    sets), the maximum external force of Hicks et al. (2015); None when it cannot be read."""
    import numpy as np

    try:
        if isinstance(grf, Trial):
            if not grf.force_plates:
                return None
            forces = [np.asarray(fp.force.values, dtype=float).reshape(fp.force.n_frames, 3) for fp in grf.force_plates]
        else:
            from ..model.external_loads import plates_from_mot

            forces = [p.force for p in plates_from_mot(Path(grf))]
        n = min(f.shape[0] for f in forces)
        total = np.nansum([f[:n] for f in forces], axis=0)
        return float(np.max(np.linalg.norm(total, axis=1)))
    except (OSError, ValueError) as exc:  # a GRF that inverse dynamics read is readable; say so if not
        warnings.warn(f"peak ground reaction of {grf}: {exc}", DataQualityWarning, stacklevel=2)
        return None
