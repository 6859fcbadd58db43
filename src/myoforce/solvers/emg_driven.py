"""EMG-driven subject-specific musculoskeletal model: calibrate on some trials, predict others.

:class:`EMGDrivenModel` follows the estimator pattern: the constructor stores options,
:meth:`~EMGDrivenModel.fit` calibrates on prepared trials (:class:`EMGDrivenTrial`: EMG
envelopes, inverse-dynamics moments and musculotendon geometry as data) and the model's muscle
parameters (``params_``, ``calibration_report_``), :meth:`~EMGDrivenModel.predict` computes the
model joint moments, excitations, activations and forces of another prepared trial.
:class:`~myoforce.solvers.emg_driven_solver.EMGDrivenSolver` is the same calibrated model as a
muscle-redundancy method of the registry (``make_solver("emg-driven", parameters=params)``): it solves a
:class:`~myoforce.solvers.MuscleProblem` that carries the EMG envelopes and returns a
:class:`~myoforce.solvers.MuscleSolution`. Nothing here reads files or runs OpenSim: the trial
preparation (C3D, IK, inverse dynamics, geometry, envelopes, time alignment, channel checks,
default channel mapping), the agreement metrics and the output files are the application
layer's, :mod:`myoforce.pipeline.emg_driven`.

The chain (docs/emg_driven.md): EMG envelope -> MVC-free normalization e = c s / s_peak with a
bounded correction coefficient c per muscle -> recursive neural filter with delay d -> nonlinear
shape A -> improved Hill model (damping B, dynamic pennation, l_opt(a) with γ; rigid tendon;
maximum isometric force fixed to the model's) -> joint moments through the moment arms.

Calibrated per muscle: c, B, optimal-fiber-length scale, tendon-slack-length scale; shared or per
muscle: γ₁, γ₂ (filter poles), A, γ, and d (a grid search over samples). Objective: the
squared difference between model and inverse-dynamics moments summed over the calibration
trials and the chosen coordinates (each divided by its peak |M_ID|), minimized by IPOPT with
exact CasADi first derivatives and a Gauss-Newton Hessian, from seeded multi-starts. CasADi runs through
:func:`myoforce.backends.call_with_casadi` (it cannot share a process with OpenSim).

References
----------
.. [1] Lloyd DG, Besier TF (2003). An EMG-driven musculoskeletal model to estimate muscle
   forces and knee joint moments in vivo. J Biomech 36(6):765-776.
.. [2] Pizzolato C, Lloyd DG, Sartori M, et al. (2015). CEINMS: a toolbox to investigate the
   influence of different neural control solutions on the prediction of muscle excitation and
   joint moments during dynamic motor tasks. J Biomech 48(14):3929-3936 (hybrid mode).
.. [3] Wächter A, Biegler LT (2006). On the implementation of an interior-point filter
   line-search algorithm for large-scale nonlinear programming. Math Program 106:25-57.
"""

from __future__ import annotations

import math
import warnings
from typing import Mapping, Sequence

import numpy as np

from .. import backends
from ..data.muscles import MuscleParameters
from ..data.timeseries import TimeSeries
from ..errors import ChannelError, ConvergenceWarning, DataQualityWarning, ModelError, SolverError
from ._emg_driven_casadi import PARAMETER_BOUNDS, CalibrationData, TrialArrays, per_muscle_activation
from ..muscle.emg_to_activation import activation_shape, neural_activation_filter
from ._emg_driven_physics import filter_input
from ._emg_driven_results import (
    _HIGH_CORRELATION,
    PARAMETER_NAMES,
    PARAMETERS_FORMAT,
    CalibrationReport,
    EMGDrivenParameters,
    EMGDrivenPrediction,
)
from ._emg_driven_trial import EMGDrivenTrial
from .solution import muscle_generalized_forces

__all__ = ["EMGDrivenModel", "EMGDrivenTrial", "EMGDrivenParameters", "CalibrationReport",
           "EMGDrivenPrediction", "PARAMETER_BOUNDS", "PARAMETER_NAMES", "PARAMETERS_FORMAT", "SYNERGISTS",
           "CHANNEL_JOIN"]

#: Muscles usually recorded without surface EMG (deep, or sharing a site with a recorded muscle)
#: -> the recorded synergist(s) whose channel drives them (Rajagopal 2015 stems; side suffix
#: added; a tuple: the mean of their normalized envelopes). Anatomical neighbours with the same
#: action: semitendinosus next to semimembranosus (medial hamstrings), the biceps femoris short
#: head under the long head, vastus intermedius deep between the medial and lateral vasti (driven
#: by both). Chosen by cross-validation on GC5-PS (docs/emg_driven.md).
SYNERGISTS = {"semiten": "semimem", "bfsh": "bflh", "vasint": ("vasmed", "vaslat")}

#: Joins the channels of a muscle driven by several synergists (``synergists={"vasint_l":
#: ("vasmed_l", "vaslat_l")}``) into one channel name, e.g. ``"vasmed+vaslat"``: its excitation is
#: the mean of the parts' normalized envelopes (each divided by its own peak).
CHANNEL_JOIN = "+"


def _channel_parts(channel: str) -> tuple:
    """The recorded channels of a (possibly combined) channel name."""
    return tuple(channel.split(CHANNEL_JOIN))


def _unique_parts(channels) -> list:
    return list(dict.fromkeys(part for ch in channels for part in _channel_parts(ch)))


def _normalized_envelope(envelopes: TimeSeries, channel: str, peaks: Mapping[str, float]) -> np.ndarray:
    """Envelope of ``channel`` divided by its peak, shape (n_samples,), 1; a combined channel
    ("a+b") gives the mean of its parts' normalized envelopes."""
    parts = _channel_parts(channel)
    return np.mean([envelopes.channel(c) / peaks[c] for c in parts], axis=0)


class EMGDrivenModel:
    """EMG-driven musculoskeletal model with subject-specific calibration.

    Parameters
    ----------
    mapping : mapping model muscle -> EMG channel
        The muscles driven by EMG and the channel of each (required by :meth:`fit`;
        :func:`myoforce.pipeline.emg_driven.default_mapping` recognises gait-lab channel names).
    side : {"l", "r"}, default "l"
    coordinates : sequence of str, default ("knee_angle_<side>",)
    hybrid : bool, default False
        Muscles spanning the coordinates without EMG get activations from static optimization on
        the moment the EMG-driven muscles leave (min squared tracking error + ``hybrid_weight``
        Σa², 0 <= a <= 1, per frame), in calibration and prediction (CEINMS hybrid mode).
        Without it they are left out of the model. The candidates are the model muscles of
        ``side`` (all of them if none has the suffix) that the trials have geometry for.
    activation_parameters : {"shared", "per_muscle"} or sequence of str, default "shared"
        Whether γ₁, γ₂, A and γ are one set for all muscles or one per muscle (for d see
        ``delay_mode``); a sequence names those calibrated per muscle, the others shared
        (e.g. ``("shape_factor",)``: A per muscle).
    delays : sequence of int, default (10, 20, 30, 40)
        Delay grid in EMG samples (the paper's range 10-40).
    delay_mode : {"shared", "per_muscle"}, default "shared"
        One delay for all muscles (the grid value with the lowest objective), or per-muscle
        delays by coordinate descent over the grid from the shared optimum (a warm-started IPOPT
        run per muscle and candidate delay, kept when the objective decreases; slower).
    n_starts : int, default 3
        IPOPT starts at the best delay: the nominal initial guess plus ``n_starts - 1`` seeded
        random guesses inside the bounds.
    seed : int, default 0
    exclude_channels : sequence of str
        Channels never used.
    hessian : {"gauss-newton", "limited-memory"}, default "gauss-newton"
        IPOPT's Hessian: 2 JᵀJ / N of the least-squares objective (exact first derivatives), or
        IPOPT's L-BFGS approximation.
    max_iterations : int, default 300
    hybrid_weight : float, default 0.01
    bounds : mapping parameter -> (lower, upper, initial), optional
        Overrides of :data:`PARAMETER_BOUNDS`.
    normalization : {"calibration_peak", "trial_peak"}, default "calibration_peak"
        The envelope divisor ŝ = s / s_peak: the channel's peak over all calibration trials
        (stored in ``params_.emg_peaks`` and reused in ``predict``), or each trial's own peak
        (no reference across trials: c then absorbs the within-trial amplitude; docs/emg_driven.md).
    synergists : "auto", None or mapping muscle -> muscle or tuple of muscles, default "auto"
        Muscles without an EMG channel of their own driven by the channel of a recorded synergist,
        each with its own calibrated parameters (c, B, length scales). ``"auto"``:
        :data:`SYNERGISTS` (semiten <- semimem, bfsh <- bflh, vasint <- mean of vasmed and vaslat,
        of ``side``) for the muscles the model has, the mapping lacks and whose synergist is mapped;
        None: off; a mapping names the pairs (model names, e.g. ``{"semiten_l": "semimem_l"}``); a
        tuple of synergists (``{"vasint_l": ("vasmed_l", "vaslat_l")}``) drives the muscle by the mean of
        the normalized envelopes of those that are mapped (channel name ``"vasmed+vaslat"``, see
        :data:`CHANNEL_JOIN`); a flat or saturated part excludes the muscle.
        Chosen by leave-one-trial-out cross-validation on GC5-PS (docs/emg_driven.md).
    regularization : float or mapping parameter -> float, default 0
        Weight w of a quadratic penalty ``w Σ ((x - x₀) / (upper - lower))²`` toward the initial
        values x₀ of the bounds, added to the objective (the mean squared peak-normalized moment
        error). A float applies to every calibrated parameter; a mapping to the named ones.
    """

    def __init__(self, mapping: Mapping[str, str] | None = None, *, side: str = "l",
                 coordinates: Sequence[str] | None = None, hybrid: bool = False,
                 activation_parameters: str = "shared", delays: Sequence[int] = (10, 20, 30, 40),
                 delay_mode: str = "shared", n_starts: int = 3, seed: int = 0, exclude_channels: Sequence[str] = (),
                 hessian: str = "gauss-newton", max_iterations: int = 300, hybrid_weight: float = 0.01,
                 bounds: Mapping[str, tuple] | None = None, normalization: str = "calibration_peak",
                 regularization: float | Mapping[str, float] = 0.0, synergists="auto"):
        self.mapping = mapping
        self.side = side
        self.coordinates = coordinates
        self.hybrid = hybrid
        self.activation_parameters = activation_parameters
        self.delays = delays
        self.delay_mode = delay_mode
        self.n_starts = n_starts
        self.seed = seed
        self.exclude_channels = exclude_channels
        self.hessian = hessian
        self.max_iterations = max_iterations
        self.hybrid_weight = hybrid_weight
        self.bounds = bounds
        self.normalization = normalization
        self.regularization = regularization
        self.synergists = synergists

    # ------------------------------------------------------------------ validation
    def check_options(self) -> dict:
        """Validate the options (ValueError, TypeError); returns the bounds with the overrides."""
        if self.side not in ("l", "r"):
            raise ValueError(f"side must be 'l' or 'r', got {self.side!r}")
        if isinstance(self.activation_parameters, str):
            per_muscle_activation(self.activation_parameters)  # ValueError for an unknown mode
        elif isinstance(self.activation_parameters, Sequence):
            per_muscle_activation(self.activation_parameters)
        else:
            raise TypeError(f"activation_parameters must be 'shared', 'per_muscle' or a sequence of parameter names, "
                            f"got {type(self.activation_parameters).__name__}")
        if self.delay_mode not in ("shared", "per_muscle"):
            raise ValueError(f"delay_mode must be 'shared' or 'per_muscle', got {self.delay_mode!r}")
        if self.hessian not in ("gauss-newton", "limited-memory"):
            raise ValueError(f"hessian must be 'gauss-newton' or 'limited-memory', got {self.hessian!r}")
        d = tuple(self.delays)
        if not d or any(isinstance(x, bool) or not isinstance(x, (int, np.integer)) or x < 0 for x in d):
            raise ValueError(f"delays must be non-negative integers (EMG samples), got {self.delays!r}")
        if not (isinstance(self.n_starts, int) and self.n_starts >= 1):
            raise ValueError(f"n_starts must be an integer >= 1, got {self.n_starts!r}")
        bounds = dict(PARAMETER_BOUNDS)
        for k, v in dict(self.bounds or {}).items():
            if k not in bounds:
                raise ValueError(f"bounds: unknown parameter {k!r} (known: {sorted(bounds)})")
            lo, hi, x0 = (float(x) for x in v)
            if not (lo <= x0 <= hi):
                raise ValueError(f"bounds[{k!r}]: initial value {x0} outside [{lo}, {hi}]")
            bounds[k] = (lo, hi, x0)
        if self.normalization not in ("calibration_peak", "trial_peak"):
            raise ValueError(f"normalization must be 'calibration_peak' or 'trial_peak', got {self.normalization!r}")
        self._regularization_weights()
        if isinstance(self.synergists, str) and self.synergists != "auto":
            raise ValueError(f"synergists must be 'auto', None or a mapping muscle -> muscle, got {self.synergists!r}")
        if not (self.synergists is None or isinstance(self.synergists, (str, Mapping))):
            raise TypeError(f"synergists must be 'auto', None or a mapping muscle -> muscle, "
                            f"got {type(self.synergists).__name__}")
        return bounds

    def _regularization_weights(self) -> dict:
        """Parameter -> weight of the quadratic penalty (ValueError for unknown names or bad weights)."""
        r = self.regularization
        if isinstance(r, Mapping):
            unknown = sorted(set(r) - set(PARAMETER_BOUNDS))
            if unknown:
                raise ValueError(f"regularization: unknown parameter(s) {unknown} (known: {sorted(PARAMETER_BOUNDS)})")
            weights = dict(r)
        elif isinstance(r, (int, float, np.floating, np.integer)) and not isinstance(r, bool):
            weights = {k: r for k in PARAMETER_BOUNDS}
        else:
            raise TypeError(f"regularization must be a number or a mapping parameter -> weight, got {type(r).__name__}")
        out = {}
        for k, w in weights.items():
            w = float(w)
            if not (w >= 0 and math.isfinite(w)):
                raise ValueError(f"regularization weight of {k!r} must be finite and >= 0, got {w!r}")
            if w > 0:
                out[k] = w
        return out


    def calibrated_coordinates(self) -> tuple:
        """The coordinates whose moments the model fits (default ``knee_angle_<side>``)."""
        return tuple(self.coordinates or (f"knee_angle_{self.side}",))

    def muscle_channels(self, model_muscles: Sequence[str]) -> dict:
        """Model muscle -> EMG channel of every muscle the model would drive: ``mapping``
        without the ``exclude_channels``, plus the synergist-driven muscles (a joined channel name
        ``"a+b"`` for several synergists). Channel checks (flat, saturated) come later, in
        :meth:`fit`.

        Parameters
        ----------
        model_muscles : sequence of str
            Every muscle of the model.

        Raises
        ------
        ValueError
            No mapping.
        ModelError
            The mapping or ``synergists`` names a muscle the model lacks.
        """
        names = set(model_muscles)
        if self.mapping is None:
            raise ValueError("EMGDrivenModel needs mapping={muscle: EMG channel} "
                             "(myoforce.pipeline.emg_driven.default_mapping recognises gait-lab channel names)")
        if not isinstance(self.mapping, Mapping):
            raise TypeError(f"mapping must be a mapping muscle -> channel, got {type(self.mapping).__name__}")
        mapping = dict(self.mapping)
        absent = [mu for mu in mapping if mu not in names]
        if absent:
            raise ModelError(f"mapping names muscles that the model lacks: {absent}")
        mapping = {mu: ch for mu, ch in mapping.items()
                   if not set(_channel_parts(ch)) & set(self.exclude_channels)}
        for target, source in self._synergist_pairs(model_muscles).items():
            # several synergists: the mean of those that are mapped (all of them when recorded)
            sources = [x for x in ((source,) if isinstance(source, str) else source) if x in mapping]
            if target not in mapping and sources:
                mapping[target] = CHANNEL_JOIN.join(dict.fromkeys(mapping[x] for x in sources))
        return mapping

    def recorded_channels(self, model_muscles: Sequence[str]) -> tuple:
        """The recorded EMG channels :meth:`muscle_channels` uses (joined names split)."""
        return tuple(_unique_parts(self.muscle_channels(model_muscles).values()))

    def geometry_muscles(self, model_muscles: Sequence[str]) -> list:
        """The muscles :meth:`fit` needs geometry for: those of :meth:`muscle_channels` and, in
        hybrid mode, the candidates for static optimization (the model muscles of ``side``)."""
        mapping = self.muscle_channels(model_muscles)
        candidates = []
        if self.hybrid:  # muscles without EMG that may span the coordinates
            candidates = [mu for mu in model_muscles if mu.endswith(f"_{self.side}")] or list(model_muscles)
        return list(dict.fromkeys(list(mapping) + candidates))

    def _synergist_pairs(self, model_muscles: Sequence[str]) -> dict:
        """Target muscle -> recorded synergist, or tuple of synergists (model names), from ``synergists``."""
        s = self.synergists
        if s is None:
            return {}
        names = set(model_muscles)
        if isinstance(s, str):
            if s != "auto":
                raise ValueError(f"synergists must be 'auto', None or a mapping muscle -> muscle, got {s!r}")
            out = {}
            for t, src in SYNERGISTS.items():
                t = f"{t}_{self.side}"
                if isinstance(src, str):
                    if f"{src}_{self.side}" in names:
                        out[t] = f"{src}_{self.side}"
                else:
                    present = tuple(f"{x}_{self.side}" for x in src if f"{x}_{self.side}" in names)
                    if present:
                        out[t] = present
            return {t: src for t, src in out.items() if t in names}
        if not isinstance(s, Mapping):
            raise TypeError(f"synergists must be 'auto', None or a mapping muscle -> muscle, got {type(s).__name__}")
        out = {}
        for target, source in s.items():
            if isinstance(source, str):
                out[target] = source
            elif isinstance(source, Sequence) and source and all(isinstance(x, str) for x in source):
                out[target] = tuple(source)
            else:
                raise TypeError(f"synergists[{target!r}] must be a muscle name or a sequence of muscle names, "
                                f"got {source!r}")
        absent = sorted({mu for t, src in out.items() for mu in ((t,) + ((src,) if isinstance(src, str) else src))
                         if mu not in names})
        if absent:
            raise ModelError(f"synergists names muscles that the model lacks: {absent}")
        return out

    # ------------------------------------------------------------------ fit
    def fit(self, trials, muscles: MuscleParameters) -> "EMGDrivenModel":
        """Calibrate on prepared trials.

        Parameters
        ----------
        trials : EMGDrivenTrial or sequence of EMGDrivenTrial
            Calibration trials; each has the envelopes of the mapped channels and the geometry
            of :meth:`geometry_muscles`, with the calibrated coordinates.
        muscles : MuscleParameters
            Every muscle of the model (the maximum isometric forces, optimal fiber and tendon
            slack lengths ... of the driven muscles are taken from it; the names check the
            mapping and resolve the synergists).

        Sets ``params_`` (:class:`EMGDrivenParameters`) and ``calibration_report_``
        (:class:`CalibrationReport`). Returns self.

        Raises
        ------
        ChannelError
            A mapped EMG channel, a muscle's geometry or a coordinate's moment is missing from a trial.
        ModelError
            The mapping names a muscle the model lacks.
        ValueError
            Trials with different EMG or kinematics rates; no usable muscle left.
        SolverError
            The calibration produced non-finite parameters.
        """
        from ._emg_driven_casadi import calibrate

        bounds = self.check_options()
        activation_mode = (self.activation_parameters if isinstance(self.activation_parameters, str)
                           else tuple(self.activation_parameters))
        trials = [trials] if isinstance(trials, EMGDrivenTrial) else list(trials)
        if not trials:
            raise ValueError("fit needs at least one calibration trial")
        for p in trials:
            if not isinstance(p, EMGDrivenTrial):
                raise TypeError(f"calibration trials must be EMGDrivenTrial, got {type(p).__name__}")
        if not isinstance(muscles, MuscleParameters):
            raise TypeError(f"muscles must be the model's MuscleParameters, got {type(muscles).__name__}")
        coords = self.calibrated_coordinates()
        model_muscles = tuple(muscles.names)
        mapping = self.muscle_channels(model_muscles)
        channels = tuple(_unique_parts(mapping.values()))  # recorded channels (combined ones split)
        for p in trials:
            absent = [ch for ch in channels if ch not in p.envelopes.labels]
            if absent:
                raise ChannelError(f"trial {p.name}: mapped EMG channel(s) {absent} missing "
                                   f"(the trial has {list(p.envelopes.labels)})")
        rates = {p.name: p.emg_rate for p in trials}
        if max(rates.values()) - min(rates.values()) > 1e-6 * max(rates.values()):
            raise ValueError(f"calibration trials have different EMG rates {rates} Hz; the delay d is in EMG "
                             "samples, so resample the EMG to one rate first")
        frates = {p.name: p.frame_rate for p in trials}
        if max(frates.values()) - min(frates.values()) > 1e-3 * max(frates.values()):
            raise ValueError(f"calibration trials have different kinematics rates {frates} Hz; the neural filter runs "
                             "on the frame grid, so resample the kinematics to one rate first")
        excluded = {}
        for p in trials:
            for mu, ch in mapping.items():
                for part in _channel_parts(ch):
                    q = p.quality.get(part, "ok")
                    if q != "ok" and mu not in excluded:
                        excluded[mu] = f"channel {part!r} is {q} in trial {p.name}"
        for mu, why in excluded.items():
            warnings.warn(f"EMG-driven: muscle {mu!r} excluded: {why}", DataQualityWarning, stacklevel=2)
        driven = tuple(mu for mu in mapping if mu not in excluded)
        synergists = {}
        for t, src in self._synergist_pairs(model_muscles).items():
            sources = [x for x in ((src,) if isinstance(src, str) else src) if x in mapping]
            if t in driven and sources and mapping[t] == CHANNEL_JOIN.join(dict.fromkeys(mapping[x] for x in sources)):
                synergists[t] = sources[0] if isinstance(src, str) else sources
        if not driven:
            raise ValueError(f"no usable EMG-driven muscle left (excluded: {excluded})")
        mus_channels = tuple(mapping[mu] for mu in driven)
        peaks = {ch: float(max(np.max(p.envelopes.channel(ch)) for p in trials))
                 for ch in _unique_parts(mus_channels)}
        mp = muscles.subset(driven)
        for p in trials:
            p.moments(coords)  # ChannelError for a coordinate without moments
        # identifiability: spans a calibrated coordinate in some frame of some trial
        def spans(mu):
            return any(np.any(np.abs(p.moment_arms([mu], coords)) > 1e-6) for p in trials)

        span = np.array([spans(mu) for mu in driven])
        unmeasured = ()
        if self.hybrid:
            measured = set(mapping)
            unmeasured = tuple(mu for mu in self.geometry_muscles(model_muscles) if mu in trials[0].muscles
                               and (mu not in measured or mu in excluded) and spans(mu))
        up = muscles.subset(unmeasured) if unmeasured else None
        arrays = [self._trial_arrays(p, driven, mus_channels, self._peaks(p, mus_channels, peaks, self.normalization),
                                     unmeasured, coords)
                  for p in trials]
        data = CalibrationData(
            trials=tuple(arrays), muscles=driven, coordinates=coords,
            max_isometric_force=mp.max_isometric_force, optimal_fiber_length=mp.optimal_fiber_length,
            tendon_slack_length=mp.tendon_slack_length, pennation_angle_at_optimal=mp.pennation_angle_at_optimal,
            max_contraction_velocity=mp.max_contraction_velocity, identifiable=span,
            activation_parameters=activation_mode, delays=tuple(int(x) for x in self.delays),
            delay_mode=self.delay_mode,
            n_starts=int(self.n_starts), seed=int(self.seed), max_iterations=int(self.max_iterations),
            hessian=self.hessian, bounds=bounds, unmeasured=unmeasured,
            unmeasured_max_isometric_force=None if up is None else up.max_isometric_force,
            unmeasured_optimal_fiber_length=None if up is None else up.optimal_fiber_length,
            unmeasured_tendon_slack_length=None if up is None else up.tendon_slack_length,
            unmeasured_pennation_angle_at_optimal=None if up is None else up.pennation_angle_at_optimal,
            unmeasured_max_contraction_velocity=None if up is None else up.max_contraction_velocity,
            unmeasured_damping=float(bounds["damping"][2]), hybrid_weight=float(self.hybrid_weight),
            regularization=self._regularization_weights())
        result = backends.call_with_casadi(calibrate, data)
        params = result["parameters"]
        for k, v in params.items():
            if not np.all(np.isfinite(v)):
                raise SolverError(f"EMG-driven calibration produced non-finite {k}: {v}")
        if not result["success"]:
            warnings.warn(f"EMG-driven calibration: IPOPT status {result['status']!r} in the best run",
                          ConvergenceWarning, stacklevel=2)
        options = {"side": self.side, "hybrid": bool(self.hybrid),
                   "hybrid_weight": float(self.hybrid_weight), "activation_parameters":
                       activation_mode if isinstance(activation_mode, str) else list(activation_mode),
                   "delay_mode": self.delay_mode, "normalization": self.normalization, "synergists": synergists,
                   "regularization": self._regularization_weights(), "filter_rate_hz": trials[0].frame_rate,
                   "unmeasured_damping": float(bounds["damping"][2]), "bounds": {k: list(v) for k, v in bounds.items()}}
        unmeasured_d = {}
        if unmeasured:
            unmeasured_d = {"names": list(unmeasured), "max_isometric_force": up.max_isometric_force,
                            "optimal_fiber_length": up.optimal_fiber_length, "tendon_slack_length": up.tendon_slack_length,
                            "pennation_angle_at_optimal": up.pennation_angle_at_optimal,
                            "max_contraction_velocity": up.max_contraction_velocity}
        self.params_ = EMGDrivenParameters(
            muscles=driven, channels=mus_channels, delay_samples=int(result["delay"]),
            muscle_delay_samples=np.asarray(result["muscle_delays"], dtype=int), emg_rate=float(trials[0].emg_rate),
            emg_peaks=peaks, max_isometric_force=mp.max_isometric_force, optimal_fiber_length=mp.optimal_fiber_length,
            tendon_slack_length=mp.tendon_slack_length, pennation_angle_at_optimal=mp.pennation_angle_at_optimal,
            max_contraction_velocity=mp.max_contraction_velocity, coordinates=coords, identifiable=span,
            unmeasured=unmeasured_d, options=options, **{k: np.asarray(params[k]) for k in PARAMETER_NAMES})
        at_bounds = [(name, "lower" if lo else "upper", float(v))
                     for name, lo, hi, v in zip(result["free"], result["at_lower"], result["at_upper"], result["free_values"])
                     if lo or hi]
        corr = result["correlation"]
        free_mask = ~(np.asarray(result["at_lower"]) | np.asarray(result["at_upper"]))
        pairs = []
        names = result["free"]
        for i in range(len(names)):
            for j in range(i + 1, len(names)):
                if free_mask[i] and free_mask[j] and abs(corr[i, j]) > _HIGH_CORRELATION:
                    pairs.append((names[i], names[j], float(corr[i, j])))
        pairs.sort(key=lambda t: -abs(t[2]))
        self.calibration_report_ = CalibrationReport(
            trials=tuple(p.name for p in trials), objective=result["objective"], success=result["success"],
            status=result["status"], starts=result["starts"], at_bounds=at_bounds, high_correlations=pairs,
            excluded=excluded, not_identifiable=tuple(mu for mu, s in zip(driven, span) if not s),
            jacobian_rank=result["jacobian_rank"], n_free=len(names), seconds=float(result["seconds"]),
            tracking_objective=float(result["tracking_objective"]), synergists=synergists)
        return self

    @staticmethod
    def _peaks(p: EMGDrivenTrial, channels, calibration_peaks: Mapping[str, float], normalization: str) -> dict:
        """The envelope divisor of each channel for trial ``p`` (V): the calibration peaks, or
        (``"trial_peak"``) the trial's own envelope peaks."""
        if normalization != "trial_peak":
            return dict(calibration_peaks)
        out = {ch: float(np.max(p.envelopes.channel(ch))) for ch in _unique_parts(channels)}
        zero = sorted(ch for ch, v in out.items() if not v > 0)
        if zero:
            raise ChannelError(f"trial {p.name}: EMG envelope of channel(s) {zero} is zero throughout; "
                               "normalization='trial_peak' cannot divide by its peak")
        return out

    @staticmethod
    def _trial_arrays(p: EMGDrivenTrial, muscles, channels, peaks, unmeasured, coordinates) -> TrialArrays:
        emg = np.column_stack([_normalized_envelope(p.envelopes, ch, peaks) for ch in channels])
        fi, fw = p.frame_positions()
        return TrialArrays(
            name=p.name, emg=emg, frame_index=fi, frame_weight=fw, lengths=p.lengths(muscles),
            velocities=p.velocities(muscles), moment_arms=p.moment_arms(muscles, coordinates),
            id_moments=p.moments(coordinates),
            unmeasured_lengths=p.lengths(unmeasured) if unmeasured else None,
            unmeasured_velocities=p.velocities(unmeasured) if unmeasured else None,
            unmeasured_moment_arms=p.moment_arms(unmeasured, coordinates) if unmeasured else None)

    # ------------------------------------------------------------------ predict
    def _check_fitted(self):
        if not hasattr(self, "params_"):
            raise ValueError("EMGDrivenModel is not fitted: call fit(calibration_trials, muscles) first "
                             "(or EMGDrivenModel.from_parameters)")

    @classmethod
    def from_parameters(cls, params: EMGDrivenParameters) -> "EMGDrivenModel":
        """A fitted model from calibrated parameters (e.g. read from a parameter file)."""
        if not isinstance(params, EMGDrivenParameters):
            raise TypeError(f"params must be EMGDrivenParameters, got {type(params).__name__}")
        o = params.options
        self = cls(dict(zip(params.muscles, params.channels)), side=o.get("side", "l"), coordinates=params.coordinates,
                   hybrid=bool(o.get("hybrid", False)), hybrid_weight=o.get("hybrid_weight", 0.01),
                   normalization=o.get("normalization", "calibration_peak"),
                   regularization=o.get("regularization", 0.0))
        self.params_ = params
        return self

    def predict(self, trial: EMGDrivenTrial) -> EMGDrivenPrediction:
        """Model moments, excitations, activations and forces of a prepared trial.

        Parameters
        ----------
        trial : EMGDrivenTrial
            With the envelopes of the calibrated channels and the geometry of the calibrated
            muscles (and, hybrid, of the static-optimization muscles) about the calibrated
            coordinates.

        Raises
        ------
        ChannelError
            A calibrated channel, a muscle's geometry or a coordinate's moment is missing.
        ValueError
            The trial's EMG or kinematics rate differs from the calibration's.
        """
        self._check_fitted()
        if not isinstance(trial, EMGDrivenTrial):
            raise TypeError(f"predict expects an EMGDrivenTrial, got {type(trial).__name__}")
        P = self.params_
        p = trial
        if abs(p.emg_rate - P.emg_rate) > 1e-6 * P.emg_rate:
            raise ValueError(f"trial {p.name}: EMG at {p.emg_rate:g} Hz but the model was calibrated at "
                             f"{P.emg_rate:g} Hz (the delay is in samples)")
        missing = [ch for ch in _unique_parts(P.channels) if ch not in p.envelopes.labels]
        if missing:
            raise ChannelError(f"trial {p.name}: EMG channel(s) {missing} of the calibrated muscles are missing")
        bad = {ch: q for ch, q in p.quality.items() if q != "ok" and ch in _unique_parts(P.channels)}
        if bad:
            warnings.warn(f"trial {p.name}: channels {bad} look unusable; their muscles are still driven by them",
                          DataQualityWarning, stacklevel=2)
        lmt, vmt = p.lengths(P.muscles), p.velocities(P.muscles)
        arms = p.moment_arms(P.muscles, P.coordinates)
        id_moments = p.moments(P.coordinates)
        rate = p.frame_rate
        expected = P.options.get("filter_rate_hz")
        if expected and abs(rate - expected) > 1e-3 * expected:
            raise ValueError(f"trial {p.name}: kinematics at {rate:g} Hz but the neural filter was calibrated on "
                             f"a {expected:g} Hz grid (resample the kinematics)")
        peaks = self._peaks(p, P.channels, P.emg_peaks, P.options.get("normalization", "calibration_peak"))
        emg = np.column_stack([_normalized_envelope(p.envelopes, ch, peaks) for ch in P.channels])
        fi, fw = p.frame_positions()
        e, n_warm = filter_input(emg, fi, fw, P.muscle_delay_samples)
        excitation = e * P.coefficient
        u = neural_activation_filter(excitation, P.gamma1, P.gamma2, 0)[n_warm:]
        a = activation_shape(u, P.shape_factor)
        forces = self.muscle_forces(a, lmt, vmt)
        M = muscle_generalized_forces(arms, forces)
        names = list(P.muscles)
        excs, acts, frc = [excitation[n_warm:]], [a], [forces]
        if P.unmeasured.get("names"):
            au, fu, Mu = self._hybrid(p, M, id_moments)
            M = M + Mu
            names += list(P.unmeasured["names"])
            excs.append(au)
            acts.append(au)
            frc.append(fu)
        t = p.frame_time
        labels, values = [], []
        for k, c in enumerate(P.coordinates):
            labels += [f"{c}_model", f"{c}_id"]
            values += [M[:, k], id_moments[:, k]]
        moments = TimeSeries(t, np.column_stack(values), labels, "N*m", frame="opensim", name=f"{p.name} moments")
        excitations = TimeSeries(t, np.hstack(excs), names, "1", name=f"{p.name} excitations")
        activations = TimeSeries(t, np.hstack(acts), names, "1", name=f"{p.name} activations")
        forces_ts = TimeSeries(t, np.hstack(frc), names, "N", name=f"{p.name} forces")
        return EMGDrivenPrediction(p.name, moments, excitations, activations, forces_ts)

    def muscle_forces(self, activations, lengths, velocities) -> np.ndarray:
        """Musculotendon forces of the calibrated muscles (improved Hill model, rigid tendon, the
        calibrated damping, l_opt(a) factor and length scales).

        Parameters
        ----------
        activations, lengths, velocities : array_like of shape (n_frames, n_muscles)
            1, m, m/s; columns in the order of ``params_.muscles``.

        Returns
        -------
        ndarray of shape (n_frames, n_muscles), N
        """
        from ..muscle.hill_improved import HillMuscleImprovedLloydBesier2003

        self._check_fitted()
        P = self.params_
        a, lmt, vmt = (np.asarray(x, dtype=float) for x in (activations, lengths, velocities))
        if not (a.shape == lmt.shape == vmt.shape and a.ndim == 2 and a.shape[1] == len(P.muscles)):
            raise ValueError(f"activations, lengths and velocities must all have shape (n_frames, {len(P.muscles)}), "
                             f"got {a.shape}, {lmt.shape}, {vmt.shape}")
        forces = np.empty_like(a)
        for j in range(len(P.muscles)):
            hill = HillMuscleImprovedLloydBesier2003(damping=float(P.damping[j]),
                                                     optimal_length_activation_factor=float(P.optimal_length_factor[j]))
            forces[:, j] = hill.musculotendon_force_rigid_tendon(
                a[:, j], lmt[:, j], vmt[:, j], max_isometric_force=P.max_isometric_force[j],
                optimal_fiber_length=P.optimal_fiber_length[j] * P.optimal_fiber_length_scale[j],
                tendon_slack_length=P.tendon_slack_length[j] * P.tendon_slack_length_scale[j],
                pennation_angle_at_optimal=P.pennation_angle_at_optimal[j],
                max_contraction_velocity=P.max_contraction_velocity[j])
        return forces

    def _hybrid(self, p: EMGDrivenTrial, M_emg: np.ndarray, id_moments: np.ndarray):
        """Static optimization of the unmeasured muscles on the remaining moment, frame by frame."""
        from scipy.optimize import lsq_linear

        from ..muscle.hill_improved import improved_hill_rigid_tendon_force as hill_forces

        P = self.params_
        U = P.unmeasured
        names = list(U["names"])
        lmt, vmt, arms = p.lengths(names), p.velocities(names), p.moment_arms(names, P.coordinates)
        kw = dict(max_isometric_force=U["max_isometric_force"], optimal_fiber_length=U["optimal_fiber_length"],
                  tendon_slack_length=U["tendon_slack_length"], pennation_angle_at_optimal=U["pennation_angle_at_optimal"],
                  max_contraction_velocity=U["max_contraction_velocity"],
                  damping=float(P.options.get("unmeasured_damping", 0.1)), optimal_length_activation_factor=0.0)
        f0 = hill_forces(np.zeros_like(lmt), lmt, vmt, **kw)
        f1 = hill_forces(np.ones_like(lmt), lmt, vmt, **kw)
        active = f1 - f0
        w = float(P.options.get("hybrid_weight", 0.01))
        n_u = len(names)
        scale = np.max(np.abs(id_moments), axis=0)
        scale = np.where(scale > 0, scale, 1.0)
        au = np.zeros_like(lmt)
        for f in range(lmt.shape[0]):
            K = (active[f][:, None] * arms[f]).T / scale[:, None]  # (n_coords, n_u)
            rem = (id_moments[f] - M_emg[f] - f0[f] @ arms[f]) / scale
            A = np.vstack([K, math.sqrt(w) * np.eye(n_u)])
            b = np.concatenate([rem, np.zeros(n_u)])
            au[f] = lsq_linear(A, b, bounds=(0.0, 1.0), method="bvls").x
        fu = f0 + au * active
        return au, fu, muscle_generalized_forces(arms, fu)
