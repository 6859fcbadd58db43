"""Results of the EMG-driven model: parameters, calibration report, prediction (plain data).

Split from :mod:`myoforce.solvers.emg_driven` (which re-exports every name here); see that
module and docs/emg_driven.md for the model. Reading and writing them (``params.json``) and the
agreement metrics with inverse dynamics are the application layer's
(:mod:`myoforce.pipeline.emg_driven`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from ..data.timeseries import TimeSeries
from ._emg_driven_casadi import ACTIVATION, PER_MUSCLE

__all__ = ["EMGDrivenParameters", "CalibrationReport", "EMGDrivenPrediction", "PARAMETER_NAMES",
           "PARAMETERS_FORMAT"]

PARAMETER_NAMES = PER_MUSCLE + ACTIVATION
#: The ``format`` entry of a saved parameter file (version 1).
PARAMETERS_FORMAT = "myoforce-emg-driven-parameters"
_HIGH_CORRELATION = 0.9


@dataclass(frozen=True, eq=False)
class EMGDrivenParameters:
    """Calibrated parameters of an EMG-driven model (``EMGDrivenModel.params_``).

    Attributes
    ----------
    muscles : tuple of str
        EMG-driven muscles (model names), in order.
    channels : tuple of str
        The EMG channel of each muscle.
    coefficient : ndarray (n_muscles,), 1
        c: peak excitation in the calibration trials as a fraction of the maximum, in [0.1, 1].
    damping : ndarray (n_muscles,), 1
        B of the improved Hill model.
    optimal_fiber_length_scale, tendon_slack_length_scale : ndarray (n_muscles,), 1
        Multipliers of the model's optimal fiber and tendon slack lengths.
    gamma1, gamma2, shape_factor, optimal_length_factor : ndarray (n_muscles,), 1
        Neural filter poles γ₁, γ₂, shape factor A and γ of l_opt(a) (equal entries when shared).
    delay_samples : int
        Electromechanical delay d in EMG samples; ``delay_seconds = delay_samples / emg_rate``
        (the median of ``muscle_delay_samples`` with per-muscle delays).
    emg_rate : float, Hz
    emg_peaks : dict channel -> float, V
        Peak envelope of each channel over the calibration trials (the normalization reference).
    max_isometric_force : ndarray (n_muscles,), N (the model's, not calibrated)
    optimal_fiber_length, tendon_slack_length : ndarray (n_muscles,), m (the model's, unscaled)
    pennation_angle_at_optimal : ndarray (n_muscles,), rad
    max_contraction_velocity : ndarray (n_muscles,), optimal fiber lengths per second
    coordinates : tuple of str
    identifiable : ndarray of bool (n_muscles,)
        False for muscles that span none of the coordinates (parameters left at their initial values).
    unmeasured : dict
        Hybrid mode: muscles without EMG and their model parameters (``names`` + arrays), or {}.
    options : dict
        The model's options (side, hybrid, normalization, synergists, filter_rate_hz ...: what
        ``predict`` needs to repeat the chain) and, added by the application layer, those of the
        trial preparation (envelope, lowpass_hz, flat_fraction, saturation_fraction, model,
        body_mass).
    """

    muscles: tuple
    channels: tuple
    coefficient: np.ndarray
    damping: np.ndarray
    optimal_fiber_length_scale: np.ndarray
    tendon_slack_length_scale: np.ndarray
    gamma1: np.ndarray
    gamma2: np.ndarray
    shape_factor: np.ndarray
    optimal_length_factor: np.ndarray
    delay_samples: int
    emg_rate: float
    emg_peaks: dict
    max_isometric_force: np.ndarray
    optimal_fiber_length: np.ndarray
    tendon_slack_length: np.ndarray
    pennation_angle_at_optimal: np.ndarray
    max_contraction_velocity: np.ndarray
    coordinates: tuple
    identifiable: np.ndarray
    unmeasured: dict = field(default_factory=dict)
    options: dict = field(default_factory=dict)
    muscle_delay_samples: np.ndarray | None = None

    def __post_init__(self):
        md = self.delay_samples if self.muscle_delay_samples is None else self.muscle_delay_samples
        md = np.broadcast_to(np.asarray(md, dtype=int), (len(self.muscles),)).copy()
        object.__setattr__(self, "muscle_delay_samples", md)

    @property
    def delay_seconds(self) -> float:
        return self.delay_samples / self.emg_rate

    _ARRAYS = ("coefficient", "damping", "optimal_fiber_length_scale", "tendon_slack_length_scale", "gamma1",
               "gamma2", "shape_factor", "optimal_length_factor", "max_isometric_force", "optimal_fiber_length",
               "tendon_slack_length", "pennation_angle_at_optimal", "max_contraction_velocity", "identifiable")

    def without_muscles(self, names) -> "EMGDrivenParameters":
        """The same model without the EMG-driven muscles ``names`` (their per-muscle entries dropped);
        e.g. to treat a recorded muscle as one without EMG.

        Raises
        ------
        ValueError
            A name is not an EMG-driven muscle of the parameters, or no muscle would be left.
        """
        drop = set(names)
        unknown = sorted(drop - set(self.muscles))
        if unknown:
            raise ValueError(f"without_muscles: {unknown} are not EMG-driven muscles ({list(self.muscles)})")
        keep = [i for i, m in enumerate(self.muscles) if m not in drop]
        if not keep:
            raise ValueError("without_muscles: no EMG-driven muscle would be left")
        changes = {k: np.asarray(getattr(self, k))[keep] for k in self._ARRAYS}
        return dataclasses.replace(self, muscles=tuple(self.muscles[i] for i in keep),
                                   channels=tuple(self.channels[i] for i in keep),
                                   muscle_delay_samples=np.asarray(self.muscle_delay_samples)[keep], **changes)

    def as_dict(self) -> dict:
        """JSON-friendly dict (units in ``units``)."""
        out = {"muscles": list(self.muscles), "channels": list(self.channels), "coordinates": list(self.coordinates),
               "delay_samples": int(self.delay_samples), "delay_seconds": self.delay_seconds,
               "emg_rate": float(self.emg_rate), "emg_peaks": {k: float(v) for k, v in self.emg_peaks.items()},
               "unmeasured": {k: (list(v) if not isinstance(v, (float, int, str)) else v) for k, v in self.unmeasured.items()},
               "options": self.options}
        for k in self._ARRAYS:
            out[k] = np.asarray(getattr(self, k)).tolist()
        out["muscle_delay_samples"] = [int(x) for x in self.muscle_delay_samples]
        out["units"] = {"emg_peaks": "V", "max_isometric_force": "N", "optimal_fiber_length": "m",
                        "tendon_slack_length": "m", "pennation_angle_at_optimal": "rad",
                        "max_contraction_velocity": "optimal fiber lengths/s", "delay_seconds": "s",
                        "emg_rate": "Hz", **{k: "1" for k in PARAMETER_NAMES}}
        return out

    @classmethod
    def from_dict(cls, d: Mapping) -> "EMGDrivenParameters":
        try:
            kw = {k: np.asarray(d[k], dtype=bool if k == "identifiable" else float) for k in cls._ARRAYS}
            unmeasured = dict(d.get("unmeasured", {}))
            for k, v in list(unmeasured.items()):
                if k != "names" and isinstance(v, list):
                    unmeasured[k] = np.asarray(v, dtype=float)
            return cls(muscles=tuple(d["muscles"]), channels=tuple(d["channels"]), delay_samples=int(d["delay_samples"]),
                       emg_rate=float(d["emg_rate"]), emg_peaks=dict(d["emg_peaks"]), coordinates=tuple(d["coordinates"]),
                       unmeasured=unmeasured, options=dict(d.get("options", {})),
                       muscle_delay_samples=d.get("muscle_delay_samples"), **kw)
        except KeyError as exc:
            raise ValueError(f"EMG-driven parameters: missing entry {exc}") from None

    def __repr__(self) -> str:
        return (f"EMGDrivenParameters({len(self.muscles)} muscles, coordinates={self.coordinates}, "
                f"delay {self.delay_samples} samples at {self.emg_rate:g} Hz)")

    def payload(self, report: "CalibrationReport | None" = None) -> dict:
        """The content of a parameter file: format, version, parameters (and the calibration
        report when given)."""
        out = {"format": PARAMETERS_FORMAT, "version": 1, "parameters": self.as_dict()}
        if report is not None:
            out["calibration_report"] = report.as_dict()
        return out

    @classmethod
    def from_payload(cls, payload: Mapping) -> "EMGDrivenParameters":
        """Inverse of :meth:`payload` (ValueError if it is not a parameter file's content)."""
        if not isinstance(payload, Mapping) or payload.get("format") != PARAMETERS_FORMAT:
            raise ValueError("not a myoforce EMG-driven parameter file (format field)")
        if "parameters" not in payload:
            raise ValueError("EMG-driven parameters: missing entry 'parameters'")
        return cls.from_dict(payload["parameters"])


@dataclass(frozen=True, eq=False)
class CalibrationReport:
    """What the calibration did and how much to trust it (``EMGDrivenModel.calibration_report_``).

    Attributes
    ----------
    trials : tuple of str
    objective : float
        Final objective (mean over frames of the squared, peak-normalized moment error, plus the
        regularization term if any).
    success : bool; status : str
    starts : list of dict
        One record per IPOPT run: delay, objective, status, iterations, seconds.
    at_bounds : list of (parameter, "lower" | "upper", value)
    high_correlations : list of (parameter, parameter, correlation)
        Pairs of free parameters whose Gauss-Newton correlation exceeds 0.9 in magnitude (an
        identifiability warning: the data do not separate them).
    excluded : dict muscle -> reason
        Mapped muscles left out (flat or saturated channel).
    not_identifiable : tuple of str
        Muscles that span none of the calibrated coordinates.
    jacobian_rank : int; n_free : int
    seconds : float
        The CasADi/IPOPT part.
    preparation_seconds : float
        Filled by the application layer: the OpenSim-side preparation of the trials (0 here).
    metrics : dict trial -> coordinate -> metrics
        Filled by the application layer: agreement with inverse dynamics on the calibration
        trials (empty here).
    time_alignment : dict trial -> str
        Filled by the application layer: how the kinematics were put on the EMG clock (empty here).
    tracking_objective : float
        The moment-error part of ``objective`` alone (equal to it without regularization).
    synergists : dict muscle -> muscle
        Muscles without EMG of their own driven by the channel of the named synergist.
    """

    trials: tuple
    objective: float
    success: bool
    status: str
    starts: list
    at_bounds: list
    high_correlations: list
    excluded: dict
    not_identifiable: tuple
    jacobian_rank: int
    n_free: int
    seconds: float
    preparation_seconds: float = 0.0
    metrics: dict = field(default_factory=dict)
    time_alignment: dict = field(default_factory=dict)
    tracking_objective: float | None = None
    synergists: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}

    def to_markdown(self) -> str:
        lines = ["## EMG-driven calibration", "",
                 f"- trials: {', '.join(self.trials)}",
                 f"- objective {self.objective:.5g} (moment error "
                 f"{self.objective if self.tracking_objective is None else self.tracking_objective:.5g}), "
                 f"IPOPT status {self.status}, {len(self.starts)} runs, "
                 f"{self.seconds:.1f} s (preparation {self.preparation_seconds:.1f} s)",
                 f"- free parameters {self.n_free}, Jacobian rank {self.jacobian_rank}"]
        if self.excluded:
            lines.append(f"- excluded muscles: {self.excluded}")
        if self.synergists:
            lines.append("- driven by a synergist's channel: "
                         + ", ".join(f"{t} <- {s}" for t, s in self.synergists.items()))
        if self.not_identifiable:
            lines.append(f"- not identifiable (span no calibrated coordinate): {', '.join(self.not_identifiable)}")
        lines.append(f"- parameters at a bound: {len(self.at_bounds)}")
        lines += [f"  - {p} at {side} bound ({v:.4g})" for p, side, v in self.at_bounds]
        lines.append(f"- parameter pairs with |correlation| > {_HIGH_CORRELATION}: {len(self.high_correlations)}")
        lines += [f"  - {a} / {b}: {r:+.3f}" for a, b, r in self.high_correlations[:30]]
        return "\n".join(lines) + "\n"


@dataclass(frozen=True, eq=False)
class EMGDrivenPrediction:
    """Output of :meth:`EMGDrivenModel.predict` for one trial (on the trial's frames).

    Attributes
    ----------
    trial : str
    moments : TimeSeries (n_frames, 2 n_coordinates), N*m
        ``<coordinate>_model`` and ``<coordinate>_id`` per calibrated coordinate.
    excitations : TimeSeries (n_frames, n_muscles), 1
        The delayed, normalized and scaled EMG ``e = c ŝ(t - d)`` that drives each EMG-driven
        muscle; the hybrid muscles' static-optimization activations (no dynamics).
    activations : TimeSeries (n_frames, n_muscles), 1
        EMG-driven muscles, then (hybrid) the muscles driven by static optimization.
    forces : TimeSeries (n_frames, n_muscles), N
    """

    trial: str
    moments: TimeSeries
    excitations: TimeSeries
    activations: TimeSeries
    forces: TimeSeries

    def model_moment(self, coordinate: str) -> np.ndarray:
        return self.moments.channel(f"{coordinate}_model")

    def id_moment(self, coordinate: str) -> np.ndarray:
        return self.moments.channel(f"{coordinate}_id")
