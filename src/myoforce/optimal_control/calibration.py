"""Musculotendon calibration by multiphase direct collocation, and the tracking simulations that evaluate it.

The calibration (after Maceratesi et al. 2025) estimates, for chosen muscles, the optimal fiber
length and the tendon slack length (as scale factors of the model's values, so the parameters are
O(1)), together with one EMG scale factor per muscle with EMG, over several trials at once: one
phase per trial, the parameters shared. Each phase is the muscle-redundancy problem of
:mod:`.problem` with De Groote et al. (2016) activation and implicit tendon dynamics, except that
the inverse-dynamics generalized forces are *tracked* within path-constraint bounds instead of
being met exactly:

    minimize   sum_phases integral [ sum u^2 + w_tau sum_c ((M_c - tau_c) / s_c)^2
                                      + w_emg sum_EMG (u - k e)^2 + w_dF sum w^2 ] dt
               + w_sim sum_(similar pairs) (x_i - x_j)^2
    subject to the dynamics, |M_c - tau_c| <= b_c at every point, parameter bounds and the
               feasible fiber-length region,

with M the muscle moments (no reserve actuators: the muscles alone must produce the torques), s_c
each coordinate's peak |tau|, x the scale factors and the similar pairs those of the vasti and of
the gastrocnemii (the paper's similarity constraints, here a penalty).

Feasible region (pre-computed from the trials' motion, as the paper bounds its parameters by a
feasible region from range-of-motion simulations): with the tendon at slack length, the fiber
length of muscle i at musculotendon length L is l_M = sqrt((L - l_TS)^2 + (l_opt sin phi_0)^2).
Requiring lo <= l_M / l_opt <= hi over the trials' range [L_min, L_max] is, for L - l_TS >= 0,

    L_min - l_TS >= l_opt sqrt(lo^2 - sin^2 phi_0)   and   L_max - l_TS <= l_opt sqrt(hi^2 - sin^2 phi_0),

two constraints *linear* in (l_opt, l_TS), added to the NLP beside the box bounds on the scale
factors. The tracking simulation used for evaluation is the same problem with the parameters
fixed (no parameter variables) and no torque bounds: torques and EMG tracked in the cost only.

References
----------
.. [1] Maceratesi et al. (2025), functionally calibrated musculoskeletal models (issue 14).
.. [2] De Groote F, Kinney AL, Rao AV, Fregly BJ (2016). Ann Biomed Eng 44(10):2922-2936.
"""

from __future__ import annotations

import math
import re
import time as _time
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Mapping, Sequence

import numpy as np

from ..backends import call_with_casadi
from .collocation import is_casadi
from .initial_guess import static_initial_guess
from .mesh import interpolate, mesh_from_interval
from .muscle_model import activation_groups, degroote_curve_groups, rigid_tendon_strength
from .nlp import solve_ocp
from .problem import ActuatorSet, CostWeights, IpoptSettings, MuscleRedundancyOCP, ParameterSpec, PhaseData
from .solution import OptimalControlSolution, build_solution

__all__ = ["BOUND_PRESETS", "CalibrationSettings", "CalibrationTrial", "MTCalibration", "CalibrationResult",
           "TrackingResult", "similar_groups", "calibrate_musculotendon", "track_trials", "feasible_scale_ranges",
           "FRONTAL_TRANSVERSE"]

#: bound presets: scale-factor boxes of l_opt and l_TS and the normalized fiber-length range over
#: the motion (docs/optimal_control.md, "Musculotendon calibration")
BOUND_PRESETS = {
    "baseline": {"optimal_fiber_length": (0.7, 1.3), "tendon_slack_length": (0.85, 1.15),
                 "normalized_fiber_length": (0.5, 1.5)},
    "wide": {"optimal_fiber_length": (0.5, 1.5), "tendon_slack_length": (0.7, 1.3),
             "normalized_fiber_length": (0.4, 1.7)},
}
#: coordinate-name patterns of frontal- and transverse-plane rotations (Rajagopal / gait2392 names)
FRONTAL_TRANSVERSE = ("adduction", "rotation", "subtalar", "list", "bending", "inversion", "tilt_frontal")
_LOPT, _LTS = "optimal_fiber_length/", "tendon_slack_length/"


@dataclass(frozen=True)
class CalibrationSettings:
    """Options of the calibration and of the tracking simulations (docs/optimal_control.md).

    Parameters
    ----------
    bounds : {"baseline", "wide"} or mapping
        :data:`BOUND_PRESETS` (the paper's baseline and wider-bounds variants), or a mapping
        with the same three keys (scale-factor boxes and normalized fiber-length range).
    track_frontal_transverse : bool, default True
        False: the paper's variant without frontal/transverse torque tracking (coordinates
        matching :data:`FRONTAL_TRANSVERSE` are dropped from the tracked set).
    moment_weight : float, default 10
        w_tau (per coordinate, on the torque error divided by the coordinate's peak |tau|).
    moment_bound : float, default 0.25
        b_c as a fraction of the coordinate's peak |tau| over the trial.
    emg_weight : float, default 1
    tracking_emg_weight : float, default 100
        w_emg of the tracking simulations (:func:`track_trials`): there the EMG-tracked muscles
        are EMG-driven (their deviation from k e costs 10x a torque error of the coordinate's
        peak), so the torque error measures how well the model turns EMG into the ID torques.
    tracked_effort_weight : float, default 0
        Weight of the effort term of the EMG-tracked muscles (1 for the others).
    emg_scale_bounds : (float, float), default (0.05, 1)
    similarity_weight : float, default 10
    tendon_force_derivative_weight : float, default 1e-3
    mesh_interval : float, s, default 0.02
    transcription : str, default "trapezoidal"
    tolerance : float, default 1e-4
        IPOPT tol.
    max_iterations : int, default 500
    """

    bounds: object = "baseline"
    track_frontal_transverse: bool = True
    moment_weight: float = 10.0
    moment_bound: float = 0.25
    emg_weight: float = 1.0
    tracked_effort_weight: float = 0.0
    tracking_emg_weight: float = 100.0
    emg_scale_bounds: tuple = (0.05, 1.0)
    similarity_weight: float = 10.0
    tendon_force_derivative_weight: float = 1e-3
    mesh_interval: float = 0.02
    transcription: str = "trapezoidal"
    tolerance: float = 1e-4
    max_iterations: int = 500

    def validated(self) -> "CalibrationSettings":
        b = self.preset()
        for key in ("optimal_fiber_length", "tendon_slack_length", "normalized_fiber_length"):
            lo, hi = b[key]
            if not 0 < float(lo) < float(hi):
                raise ValueError(f"bounds[{key!r}] must satisfy 0 < lower < upper, got {b[key]!r}")
        for key in ("moment_weight", "moment_bound", "mesh_interval", "tolerance"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v > 0 and math.isfinite(v)):
                raise ValueError(f"{key} must be a positive number, got {v!r}")
        for key in ("emg_weight", "similarity_weight", "tendon_force_derivative_weight", "tracked_effort_weight",
                    "tracking_emg_weight"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v >= 0 and math.isfinite(v)):
                raise ValueError(f"{key} must be a number >= 0, got {v!r}")
        lo, hi = self.emg_scale_bounds
        if not 0 < float(lo) <= float(hi):
            raise ValueError(f"emg_scale_bounds must satisfy 0 < lower <= upper, got {self.emg_scale_bounds!r}")
        if not (isinstance(self.max_iterations, int) and self.max_iterations > 0):
            raise ValueError(f"max_iterations must be a positive integer, got {self.max_iterations!r}")
        return self

    def preset(self) -> dict:
        """The bounds as a mapping (see ``bounds``)."""
        if isinstance(self.bounds, str):
            if self.bounds not in BOUND_PRESETS:
                raise ValueError(f"bounds must be one of {tuple(BOUND_PRESETS)} or a mapping, got {self.bounds!r}")
            return BOUND_PRESETS[self.bounds]
        if isinstance(self.bounds, Mapping):
            missing = {"optimal_fiber_length", "tendon_slack_length", "normalized_fiber_length"} - set(self.bounds)
            if missing:
                raise ValueError(f"bounds mapping lacks {sorted(missing)}")
            return dict(self.bounds)
        raise ValueError(f"bounds must be one of {tuple(BOUND_PRESETS)} or a mapping, got {self.bounds!r}")


@dataclass(frozen=True, eq=False)
class CalibrationTrial:
    """One trial on its frames, ready for a phase (NumPy; frames on axis 0).

    Parameters
    ----------
    name : str
    time : ndarray of shape (n_frames,), s
    coordinates : tuple of str
    generalized_forces : ndarray of shape (n_frames, n_coordinates), N*m
        Inverse dynamics.
    lengths, velocities : ndarray of shape (n_frames, n_muscles), m, m/s
    moment_arms : ndarray of shape (n_frames, n_muscles, n_coordinates), m
    emg : ndarray of shape (n_frames, n_emg), 1, optional
        Envelopes normalized to a common peak (the columns of ``emg_muscles``).
    emg_muscles : tuple of str
    """

    name: str
    time: np.ndarray
    coordinates: tuple
    generalized_forces: np.ndarray
    lengths: np.ndarray
    velocities: np.ndarray
    moment_arms: np.ndarray
    emg: np.ndarray | None = None
    emg_muscles: tuple = ()


@dataclass(frozen=True, eq=False)
class MTCalibration:
    """Optimal fiber and tendon slack lengths of some muscles as parameters of a MuscleRedundancyOCP.

    Parameters
    ----------
    columns : tuple of int
        Calibrated muscles (columns of the OCP's muscles).
    length_range : ndarray of shape (n_calibrated, 2), m
        Smallest and largest musculotendon length over every phase.
    normalized_fiber_length_range : (float, float)
    similar : tuple of tuple of int
        Groups of calibrated columns whose scale factors are pulled together.
    similarity_weight : float
    """

    columns: tuple
    length_range: np.ndarray
    normalized_fiber_length_range: tuple
    similar: tuple = ()
    similarity_weight: float = 0.0

    def names(self, ocp, kind: str) -> list[str]:
        prefix = _LOPT if kind == "lopt" else _LTS
        return [prefix + ocp.muscles[i] for i in self.columns]

    def check(self, ocp) -> None:
        have = {p.name for p in ocp.parameters}
        missing = [n for k in ("lopt", "lts") for n in self.names(ocp, k) if n not in have]
        if missing:
            raise ValueError(f"mt_calibration: parameters {missing} are not among the OCP's parameters")
        if np.shape(self.length_range) != (len(self.columns), 2):
            raise ValueError("mt_calibration.length_range must have shape (n_calibrated, 2)")

    def _factors(self, ocp, values_of):
        lopt = [values_of(ocp.parameter_index(n)) for n in self.names(ocp, "lopt")]
        lts = [values_of(ocp.parameter_index(n)) for n in self.names(ocp, "lts")]
        return lopt, lts

    def lengths(self, ocp, values: np.ndarray):
        """(l_opt, l_TS) of every muscle, m (NumPy), with the calibrated scale factors ``values``."""
        lopt = np.array(ocp.optimal_fiber_length, dtype=float)
        lts = np.array(ocp.tendon_slack_length, dtype=float)
        fo, ft = self._factors(ocp, lambda k: float(values[k]))
        cols = list(self.columns)
        lopt[cols] *= np.asarray(fo)
        lts[cols] *= np.asarray(ft)
        return lopt, lts

    def symbolic_lengths(self, ca, ocp, params):
        """(l_opt, l_TS) as CasADi columns (n_muscles, 1) of the parameter vector ``params``."""
        fo, ft = self._factors(ocp, lambda k: params[k])
        lopt0 = np.asarray(ocp.optimal_fiber_length, dtype=float)
        lts0 = np.asarray(ocp.tendon_slack_length, dtype=float)
        pos = {c: j for j, c in enumerate(self.columns)}
        lopt = ca.vertcat(*[lopt0[i] * fo[pos[i]] if i in pos else ca.MX(lopt0[i]) for i in range(ocp.n_muscles)])
        lts = ca.vertcat(*[lts0[i] * ft[pos[i]] if i in pos else ca.MX(lts0[i]) for i in range(ocp.n_muscles)])
        return lopt, lts

    def feasibility(self, ocp, lopt, lts):
        """The feasible-region rows, each >= 0 when met, in optimal fiber lengths (NumPy or CasADi).

        Rows 0..n-1: (L_min - l_TS - l_opt c_lo) / l_opt,0; rows n..2n-1:
        (l_opt c_hi - L_max + l_TS) / l_opt,0, with c = sqrt(max(r^2 - sin^2 phi_0, 0)).
        """
        cols = list(self.columns)
        c_lo, c_hi = self._coefficients(ocp)
        l0 = np.asarray(ocp.optimal_fiber_length, dtype=float)[cols]
        lmin, lmax = self.length_range[:, 0], self.length_range[:, 1]
        if is_casadi(lopt):
            from ..backends import import_casadi

            ca = import_casadi()
            lo_sel = ca.vertcat(*[lopt[i] for i in cols])
            ts_sel = ca.vertcat(*[lts[i] for i in cols])
            low = (ca.DM(lmin) - ts_sel - lo_sel * ca.DM(c_lo)) / ca.DM(l0)
            high = (lo_sel * ca.DM(c_hi) - ca.DM(lmax) + ts_sel) / ca.DM(l0)
            return ca.vertcat(low, high)
        lo_sel, ts_sel = np.asarray(lopt)[cols], np.asarray(lts)[cols]
        return np.concatenate([(lmin - ts_sel - lo_sel * c_lo) / l0, (lo_sel * c_hi - lmax + ts_sel) / l0])

    def _coefficients(self, ocp):
        lo, hi = self.normalized_fiber_length_range
        s2 = np.sin(np.asarray(ocp.pennation_angle_at_optimal, dtype=float)[list(self.columns)]) ** 2
        return np.sqrt(np.maximum(lo ** 2 - s2, 0.0)), np.sqrt(np.maximum(hi ** 2 - s2, 0.0))

    def similarity_penalty(self, ocp, params):
        """w_sim sum over groups and both lengths of (x_i - x_j)^2 (CasADi or NumPy)."""
        if not self.similar or self.similarity_weight <= 0:
            return 0.0
        total = 0.0
        for kind in ("lopt", "lts"):
            names = self.names(ocp, kind)
            pos = {c: ocp.parameter_index(n) for c, n in zip(self.columns, names)}
            for group in self.similar:
                for a in range(len(group)):
                    for b in range(a + 1, len(group)):
                        d = params[pos[group[a]]] - params[pos[group[b]]]
                        total = total + d * d
        return self.similarity_weight * total


def similar_groups(muscles: Sequence[str]) -> tuple[tuple[str, ...], ...]:
    """The vasti and the gastrocnemii among ``muscles`` (per side), the paper's similarity groups."""
    groups: dict[tuple, list] = {}
    for name in muscles:
        m = re.match(r"^(vas|gas)[a-z]*?(_[lr])?$", name.lower())
        if m:
            groups.setdefault((m.group(1), m.group(2)), []).append(name)
    return tuple(tuple(g) for g in groups.values() if len(g) > 1)


def feasible_scale_ranges(optimal_fiber_length, tendon_slack_length, pennation_angle_at_optimal, length_range,
                          bounds: object = "baseline"):
    """Per muscle, the range of each scale factor inside the feasible region with the other at 1.

    Returns
    -------
    dict with ``optimal_fiber_length`` and ``tendon_slack_length``: ndarray of shape (n, 2), 1
        (NaN where the model's own values lie outside the region: then no factor alone fixes it).
    """
    preset = BOUND_PRESETS[bounds]
    lo, hi = preset["normalized_fiber_length"]
    l0 = np.asarray(optimal_fiber_length, dtype=float)
    t0 = np.asarray(tendon_slack_length, dtype=float)
    s2 = np.sin(np.asarray(pennation_angle_at_optimal, dtype=float)) ** 2
    c_lo, c_hi = np.sqrt(np.maximum(lo ** 2 - s2, 0)), np.sqrt(np.maximum(hi ** 2 - s2, 0))
    lmin, lmax = np.asarray(length_range, dtype=float).T
    with np.errstate(divide="ignore", invalid="ignore"):
        # l_opt factor x: (lmax - t0) / (c_hi l0) <= x <= (lmin - t0) / (c_lo l0)
        xo = np.column_stack([(lmax - t0) / (c_hi * l0), np.where(c_lo > 0, (lmin - t0) / (c_lo * l0), np.inf)])
        # l_TS factor y: (lmax - c_hi l0) / t0 <= y <= (lmin - c_lo l0) / t0
        yo = np.column_stack([(lmax - c_hi * l0) / t0, (lmin - c_lo * l0) / t0])
    for r in (xo, yo):
        r[r[:, 0] > r[:, 1]] = np.nan
    return {"optimal_fiber_length": xo, "tendon_slack_length": yo}


@dataclass(frozen=True, eq=False)
class CalibrationResult:
    """What :func:`calibrate_musculotendon` found.

    Attributes
    ----------
    muscles : tuple of str
        Calibrated muscles.
    optimal_fiber_length, tendon_slack_length : ndarray of shape (n_calibrated,), m
    initial_optimal_fiber_length, initial_tendon_slack_length : ndarray, m
    scale_bounds : mapping name -> (lower, upper)
        Box of each scale-factor parameter.
    parameters : mapping name -> value
        Every parameter (scale factors of l_opt and l_TS, EMG scale factors).
    at_bound : list of dict
        ``{"parameter", "value", "bound": "lower"|"upper"|"fiber length lower"|"fiber length upper"}``:
        box bounds within 0.1 % of their range, feasible-region rows within 1e-4 l_opt.
    emg_scales : mapping muscle -> float
    solution : OptimalControlSolution
    ocp : MuscleRedundancyOCP
    seconds : mapping str -> float
    """

    muscles: tuple
    optimal_fiber_length: np.ndarray
    tendon_slack_length: np.ndarray
    initial_optimal_fiber_length: np.ndarray
    initial_tendon_slack_length: np.ndarray
    scale_bounds: Mapping
    parameters: Mapping
    at_bound: list
    emg_scales: Mapping
    solution: OptimalControlSolution
    ocp: MuscleRedundancyOCP
    seconds: Mapping = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return bool(self.solution.success)

    def calibrated_parameters(self, muscles):
        """``muscles`` (MuscleParameters of the OCP's muscles or a superset) with the calibrated lengths."""
        idx = {n: i for i, n in enumerate(muscles.names)}
        lopt = np.array(muscles.optimal_fiber_length, dtype=float)
        lts = np.array(muscles.tendon_slack_length, dtype=float)
        for j, n in enumerate(self.muscles):
            lopt[idx[n]] = self.optimal_fiber_length[j]
            lts[idx[n]] = self.tendon_slack_length[j]
        return replace(muscles, optimal_fiber_length=lopt, tendon_slack_length=lts)


@dataclass(frozen=True, eq=False)
class TrackingResult:
    """A tracking simulation of several trials (one phase each): model torques on the trials' frames.

    Attributes
    ----------
    trials : tuple of str
    coordinates : tuple of str
    time : mapping trial -> ndarray (n_frames,), s
    model_moments, id_moments : mapping trial -> ndarray (n_frames, n_coordinates), N*m
    excitations : mapping trial -> ndarray (n_frames, n_muscles), 1
    emg : mapping trial -> ndarray (n_frames, n_emg), 1 (normalized envelopes)
    emg_muscles : tuple of str
    muscles : tuple of str
    solution : OptimalControlSolution
    seconds : float
    """

    trials: tuple
    coordinates: tuple
    time: Mapping
    model_moments: Mapping
    id_moments: Mapping
    excitations: Mapping
    emg: Mapping
    emg_muscles: tuple
    muscles: tuple
    solution: OptimalControlSolution
    seconds: float


# ---------------------------------------------------------------------------------------------- building
def _tracked(trial: CalibrationTrial, settings: CalibrationSettings) -> list[int]:
    keep = []
    for j, c in enumerate(trial.coordinates):
        if not settings.track_frontal_transverse and any(p in c for p in FRONTAL_TRANSVERSE):
            continue
        keep.append(j)
    if not keep:
        raise ValueError(f"trial {trial.name}: no coordinate left to track")
    return keep


def _phase(trial: CalibrationTrial, muscles, groups, act_groups, amin, settings, *, emg_cols_names):
    """One bounded-torque-tracking phase on a uniform mesh (NumPy)."""
    keep = _tracked(trial, settings)
    t = np.asarray(trial.time, dtype=float)
    mesh = mesh_from_interval(t[0], t[-1], float(settings.mesh_interval), settings.transcription)
    grid = mesh.grid
    tau = interpolate(t, trial.generalized_forces[:, keep], grid)
    R = interpolate(t, trial.moment_arms[:, :, keep], grid)
    lmt = interpolate(t, trial.lengths, grid)
    vmt = interpolate(t, trial.velocities, grid)
    n_c = len(keep)
    scale = np.maximum(np.max(np.abs(tau), axis=0), 1.0)
    none = ActuatorSet((), np.zeros(0), np.zeros(0), np.zeros(0), np.zeros((0, n_c)))
    # the guess: static optimization with strong, expensive reserves (muscles alone may not meet
    # the torques at every point); the reserves are dropped from the phase itself
    guess_acts = ActuatorSet(tuple(f"guess_{j}" for j in range(n_c)), np.full(n_c, 1.0), np.full(n_c, -1e4),
                             np.full(n_c, 1e4), np.eye(n_c))
    mt = dict(optimal_fiber_length=muscles.optimal_fiber_length, tendon_slack_length=muscles.tendon_slack_length,
              pennation_angle_at_optimal=muscles.pennation_angle_at_optimal,
              max_contraction_velocity=muscles.max_contraction_velocity)
    active, passive = rigid_tendon_strength(groups, lmt, vmt, max_isometric_force=muscles.max_isometric_force, **mt)
    g = static_initial_guess(
        time=grid, generalized_forces=tau, moment_arms=R, lengths=lmt, velocities=vmt, actuators=guess_acts,
        active_strength=active, passive_force=passive, min_activation=amin, max_activation=1.0, exponent=2.0,
        actuator_weight=1e-2, tendon="elastic", curve_groups=groups,
        muscle_parameters=dict(max_isometric_force=muscles.max_isometric_force, **mt), activation_groups=act_groups)
    g = replace(g, actuator_controls=np.zeros((mesh.n_grid, 0)))
    emg = None
    if emg_cols_names:
        have = list(trial.emg_muscles)
        missing = [m for m in emg_cols_names if m not in have]
        if missing:
            raise ValueError(f"trial {trial.name}: no EMG for muscles {missing}")
        emg = interpolate(t, np.asarray(trial.emg, dtype=float)[:, [have.index(m) for m in emg_cols_names]], grid)
    phase = PhaseData(
        name=trial.name, mesh=mesh, coordinates=tuple(trial.coordinates[j] for j in keep),
        coordinate_units=("N*m",) * n_c, generalized_forces=tau, moment_arms=R, lengths=lmt, velocities=vmt,
        actuators=none, guess=g, moment_scale=scale, emg=emg, moment_bounds=None)
    return phase


def _check_trials(muscles, trials):
    if not trials:
        raise ValueError("need at least one trial")
    names = [t.name for t in trials]
    if len(set(names)) != len(names):
        raise ValueError(f"trial names must be unique, got {names}")
    for tr in trials:
        n_f = np.shape(tr.time)[0]
        if np.shape(tr.lengths) != (n_f, muscles.n_muscles):
            raise ValueError(f"trial {tr.name}: lengths must have shape ({n_f}, {muscles.n_muscles})")
        if tuple(tr.coordinates) != tuple(trials[0].coordinates):
            raise ValueError(f"trial {tr.name}: coordinates {tr.coordinates} differ from {trials[0].coordinates}")


def _base(muscles, trials, settings, emg_muscles, *, emg_scales, calibrate, bounded):
    """The OCP of :func:`calibrate_musculotendon` (``calibrate`` = muscle names) or of a tracking run."""
    s = settings.validated()
    _check_trials(muscles, trials)
    groups = degroote_curve_groups(muscles)
    act_groups = activation_groups(muscles)
    v = np.asarray(muscles.extras.get("minimum_activation", np.zeros(muscles.n_muscles)), dtype=float)
    amin = np.where(np.isfinite(v), v, 0.0)
    emg_muscles = tuple(emg_muscles)
    phases = []
    for tr in trials:
        ph = _phase(tr, muscles, groups, act_groups, amin, s, emg_cols_names=emg_muscles)
        if bounded:
            ph = replace(ph, moment_bounds=s.moment_bound * ph.moment_scale)
        else:
            ph = replace(ph, moment_bounds=np.full(len(ph.coordinates), np.inf))
        phases.append(ph)
    names = list(muscles.names)
    unknown = [m for m in list(calibrate) + list(emg_muscles) if m not in names]
    if unknown:
        raise ValueError(f"muscles {unknown} are not among the problem's muscles")
    params: list[ParameterSpec] = []
    mtc = None
    if calibrate:
        preset = s.preset()
        cols = tuple(names.index(m) for m in calibrate)
        all_l = np.concatenate([np.asarray(tr.lengths, dtype=float)[:, list(cols)] for tr in trials], axis=0)
        length_range = np.column_stack([all_l.min(axis=0), all_l.max(axis=0)])
        for kind, prefix in (("optimal_fiber_length", _LOPT), ("tendon_slack_length", _LTS)):
            lo, hi = preset[kind]
            params += [ParameterSpec(prefix + m, lo, hi, 1.0) for m in calibrate]
        sim = tuple(tuple(names.index(m) for m in g) for g in similar_groups(calibrate))
        mtc = MTCalibration(cols, length_range, preset["normalized_fiber_length"], sim, float(s.similarity_weight))
    entries = []
    lo_s, hi_s = (float(x) for x in s.emg_scale_bounds)
    for j, m in enumerate(emg_muscles):
        if emg_scales is None:
            e = np.concatenate([ph.emg[:, j] for ph in phases])
            u = np.concatenate([ph.guess.excitations[:, names.index(m)] for ph in phases])
            den = float(np.dot(e, e))
            k0 = float(np.clip(np.dot(u, e) / den if den > 0 else lo_s, lo_s, hi_s))
            params.append(ParameterSpec(f"emg_scale/{m}", lo_s, hi_s, k0))
            entries.append(f"emg_scale/{m}")
        else:
            entries.append(float(emg_scales[m]))
    ocp = MuscleRedundancyOCP(
        muscles=muscles.names, max_isometric_force=muscles.max_isometric_force,
        optimal_fiber_length=muscles.optimal_fiber_length, tendon_slack_length=muscles.tendon_slack_length,
        pennation_angle_at_optimal=muscles.pennation_angle_at_optimal,
        max_contraction_velocity=muscles.max_contraction_velocity, phases=tuple(phases), tendon="elastic",
        curve_groups=groups, activation_groups=act_groups, min_activation=amin,
        cost=CostWeights(emg=float(s.emg_weight if bounded else s.tracking_emg_weight) if emg_muscles else 0.0,
                         tendon_force_derivative=float(s.tendon_force_derivative_weight),
                         moment_tracking=float(s.moment_weight),
                         effort=tuple(float(s.tracked_effort_weight) if m in emg_muscles else 1.0 for m in names)),
        parameters=tuple(params), emg_muscles=tuple(names.index(m) for m in emg_muscles), emg_scale=tuple(entries),
        ipopt=IpoptSettings(tolerance=float(s.tolerance), max_iterations=int(s.max_iterations)),
        mt_calibration=mtc)
    return ocp


def calibrate_musculotendon(muscles, trials: Sequence[CalibrationTrial], calibrate: Sequence[str], *,
                            emg_muscles: Sequence[str] = (), settings: CalibrationSettings | None = None
                            ) -> CalibrationResult:
    """Optimal fiber and tendon slack lengths of ``calibrate`` (and EMG scale factors) over ``trials``.

    Parameters
    ----------
    muscles : MuscleParameters
        Every muscle of the problem (those spanning the trials' coordinates), in the column order
        of the trials' arrays.
    trials : sequence of CalibrationTrial
        One phase each; they share the parameters.
    calibrate : sequence of str
        Muscles whose l_opt and l_TS are estimated (may be empty: EMG scale factors only).
    emg_muscles : sequence of str
        Muscles whose EMG is tracked, each with its own scale factor.
    settings : CalibrationSettings

    Returns
    -------
    CalibrationResult
    """
    s = (settings or CalibrationSettings()).validated()
    t0 = _time.perf_counter()
    ocp = _base(muscles, trials, s, emg_muscles, emg_scales=None, calibrate=list(calibrate), bounded=True)
    t1 = _time.perf_counter()
    result = call_with_casadi(solve_ocp, ocp)
    t2 = _time.perf_counter()
    sol = build_solution(ocp, result, moment_tolerance=1e-3, timing={
        f"nlp_{k}": v for k, v in result["strict"]["timing"].items()})
    values = np.array([sol.parameters[p.name] for p in ocp.parameters])
    lopt, lts = ocp.musculotendon_lengths(values)
    cols = list(ocp.mt_calibration.columns) if ocp.mt_calibration is not None else []
    at = []
    for p, v in zip(ocp.parameters, values):
        tol = 1e-3 * (p.upper - p.lower)
        if v <= p.lower + tol:
            at.append({"parameter": p.name, "value": float(v), "bound": "lower"})
        elif v >= p.upper - tol:
            at.append({"parameter": p.name, "value": float(v), "bound": "upper"})
    if ocp.mt_calibration is not None:
        rows = ocp.mt_calibration.feasibility(ocp, lopt, lts)
        n = len(cols)
        for j in range(n):
            m = ocp.muscles[cols[j]]
            for r, label in ((j, "fiber length lower"), (n + j, "fiber length upper")):
                if rows[r] <= 1e-4:
                    at.append({"parameter": m, "value": float(rows[r]), "bound": label})
    scales = {ocp.muscles[c]: (sol.parameters[e] if isinstance(e, str) else float(e))
              for c, e in zip(ocp.emg_muscles, ocp.emg_scale)}
    return CalibrationResult(
        muscles=tuple(ocp.muscles[c] for c in cols), optimal_fiber_length=lopt[cols], tendon_slack_length=lts[cols],
        initial_optimal_fiber_length=np.asarray(ocp.optimal_fiber_length)[cols],
        initial_tendon_slack_length=np.asarray(ocp.tendon_slack_length)[cols],
        scale_bounds=MappingProxyType({p.name: (p.lower, p.upper) for p in ocp.parameters}),
        parameters=MappingProxyType(dict(sol.parameters)), at_bound=at, emg_scales=MappingProxyType(scales),
        solution=sol, ocp=ocp, seconds=MappingProxyType({"build": t1 - t0, "solve": t2 - t1,
                                                         "total": _time.perf_counter() - t0}))


def track_trials(muscles, trials: Sequence[CalibrationTrial], *, emg_scales: Mapping[str, float] | None = None,
                 settings: CalibrationSettings | None = None) -> TrackingResult:
    """Tracking simulation of each trial with the model's parameters fixed (evaluation of a calibration).

    The calibration's problem without parameters and without torque bounds: effort + torque
    tracking (+ EMG tracking with the fixed ``emg_scales``, muscle -> factor). The trials are
    solved together as phases of one NLP (they share nothing, so this equals separate solves).
    """
    s = (settings or CalibrationSettings()).validated()
    emg_muscles = tuple(emg_scales or {})
    t0 = _time.perf_counter()
    ocp = _base(muscles, trials, s, emg_muscles, emg_scales=dict(emg_scales or {}), calibrate=[], bounded=False)
    result = call_with_casadi(solve_ocp, ocp)
    sol = build_solution(ocp, result, moment_tolerance=1e-3)
    out = {k: {} for k in ("time", "model", "id", "u", "emg")}
    for tr, ph, phd in zip(trials, sol.phases, ocp.phases):
        t = np.asarray(tr.time, dtype=float)
        keep = [list(tr.coordinates).index(c) for c in ph.coordinates]
        M = np.einsum("gmc,gm->gc", phd.moment_arms, ph.forces)
        out["time"][tr.name] = t
        out["model"][tr.name] = interpolate(ph.time, M, t)
        out["id"][tr.name] = np.asarray(tr.generalized_forces, dtype=float)[:, keep]
        out["u"][tr.name] = interpolate(ph.time, ph.excitations, t)
        if tr.emg is not None and emg_muscles:
            have = list(tr.emg_muscles)
            out["emg"][tr.name] = np.asarray(tr.emg, dtype=float)[:, [have.index(m) for m in emg_muscles]]
    return TrackingResult(
        trials=tuple(t.name for t in trials), coordinates=sol.phases[0].coordinates, time=out["time"],
        model_moments=out["model"], id_moments=out["id"], excitations=out["u"], emg=out["emg"],
        emg_muscles=emg_muscles, muscles=tuple(muscles.names), solution=sol, seconds=_time.perf_counter() - t0)
