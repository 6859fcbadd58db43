"""The muscle-redundancy optimal control problem as plain data (NumPy arrays, picklable).

A :class:`MuscleRedundancyOCP` is what :func:`myoforce.optimal_control.nlp.solve_ocp` transcribes
and solves in the CasADi worker: one or more *phases* (trials, each on its own collocation grid
with prescribed kinematics), one set of muscles, and *parameters* — decision variables shared by
all phases (EMG scale factors now; musculotendon parameters in the calibration that builds on
this). Everything a phase needs is already evaluated at its collocation points: the
inverse-dynamics generalized forces to balance, the moment arms, the musculotendon lengths and
velocities, the EMG to track and the initial guess.

Per collocation point j of a phase and tracked coordinate c the path constraint is

    sum_i r_jic F_ji + sum_a s_ac f_opt,a c_ja = tau_jc

with F the musculotendon forces of :mod:`.muscle_model` and c the actuator controls.

The cost is the integral over each phase (quadrature of the scheme) of

    sum_i u_i^p + w_act sum_a |c_a|^p + w_emg sum_(i in EMG) (u_i - s_i e_i)^2 + w_dF sum_i w_i^2

with u the excitations (the activations without activation dynamics), e the EMG envelopes, s
their scale factors (parameters or fixed) and w the scaled tendon-force derivatives (elastic
tendon only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .mesh import Mesh
from .muscle_model import ActivationGroup, CurveGroup

__all__ = ["ActuatorSet", "InitialGuess", "PhaseData", "ParameterSpec", "CostWeights", "IpoptSettings",
           "MuscleRedundancyOCP", "TENDON_MODELS", "TENDON_FORCE_DERIVATIVE_SCALE"]

TENDON_MODELS = ("rigid", "elastic")
#: d f̃_T/dt = TENDON_FORCE_DERIVATIVE_SCALE * w with the control w in [-1, 1] (De Groote et al. 2016)
TENDON_FORCE_DERIVATIVE_SCALE = 10.0
#: bounds of the normalized tendon force state (De Groote et al. 2016; OpenSim's DeGrooteFregly2016Muscle)
NORMALIZED_TENDON_FORCE_BOUNDS = (0.0, 5.0)


def _array(x, shape, name):
    a = np.array(x, dtype=float, copy=True)
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class ActuatorSet:
    """Reserve and residual actuators of a phase.

    Parameters
    ----------
    names : tuple of str
    optimal_force : ndarray of shape (n_actuators,), N*m or N
    lower, upper : ndarray of shape (n_actuators,), 1
        Control bounds (may be infinite).
    coordinate_map : ndarray of shape (n_actuators, n_coordinates)
        Gain (±1) of each actuator on the coordinate it acts on.
    """

    names: tuple[str, ...]
    optimal_force: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    coordinate_map: np.ndarray

    @property
    def n_actuators(self) -> int:
        return len(self.names)


@dataclass(frozen=True, eq=False)
class InitialGuess:
    """Initial values of a phase's variables (usually a static-optimization solution).

    activations, tendon_forces : ndarray of shape (n_grid, n_muscles), 1
    excitations : ndarray of shape (n_grid, n_muscles), 1 (mesh points are used where controls
        are variables at mesh points only)
    actuator_controls : ndarray of shape (n_grid, n_actuators), 1
    tendon_force_derivatives : ndarray of shape (n_grid, n_muscles), 1 (scaled control w)
    """

    activations: np.ndarray
    excitations: np.ndarray
    actuator_controls: np.ndarray
    tendon_forces: np.ndarray | None = None
    tendon_force_derivatives: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class PhaseData:
    """One trial of the problem on its collocation grid.

    Parameters
    ----------
    name : str
    mesh : Mesh
    coordinates, coordinate_units : tuple of str
        Tracked coordinates (n_coordinates) and the unit of their generalized force.
    generalized_forces : ndarray of shape (n_grid, n_coordinates), N*m or N
        Inverse-dynamics forces to balance.
    moment_arms : ndarray of shape (n_grid, n_muscles, n_coordinates), m
    lengths, velocities : ndarray of shape (n_grid, n_muscles), m and m/s
    actuators : ActuatorSet
    guess : InitialGuess
    moment_scale : ndarray of shape (n_coordinates,), N*m or N
        Each coordinate's path constraint is divided by this (O(1) rows).
    emg : ndarray of shape (n_grid, n_emg), 1, optional
        Envelopes of the problem's EMG muscles (``MuscleRedundancyOCP.emg_muscles``).
    active_strength, passive_force : ndarray of shape (n_grid, n_muscles), N, optional
        Rigid tendon only: F = a * active_strength + passive_force.
    moment_bounds : ndarray of shape (n_coordinates,), N*m or N, optional
        None (default): the generalized forces are met exactly at every point. Otherwise
        |muscles + actuators - tau| <= bound at every point (infinite: no bound), and the
        generalized forces are *tracked* by the cost term ``CostWeights.moment_tracking``
        (the torque tracking of a calibration or a tracking simulation).
    """

    name: str
    mesh: Mesh
    coordinates: tuple[str, ...]
    coordinate_units: tuple[str, ...]
    generalized_forces: np.ndarray
    moment_arms: np.ndarray
    lengths: np.ndarray
    velocities: np.ndarray
    actuators: ActuatorSet
    guess: InitialGuess
    moment_scale: np.ndarray
    emg: np.ndarray | None = None
    active_strength: np.ndarray | None = None
    passive_force: np.ndarray | None = None
    moment_bounds: np.ndarray | None = None

    def __post_init__(self):
        n_g = self.mesh.n_grid
        n_c = len(self.coordinates)
        n_m = np.shape(self.lengths)[1] if np.ndim(self.lengths) == 2 else -1
        object.__setattr__(self, "generalized_forces",
                           _array(self.generalized_forces, (n_g, n_c), "generalized_forces"))
        object.__setattr__(self, "moment_arms", _array(self.moment_arms, (n_g, n_m, n_c), "moment_arms"))
        object.__setattr__(self, "lengths", _array(self.lengths, (n_g, n_m), "lengths"))
        object.__setattr__(self, "velocities", _array(self.velocities, (n_g, n_m), "velocities"))
        scale = _array(self.moment_scale, (n_c,), "moment_scale")
        if np.any(scale <= 0):
            raise ValueError("moment_scale must be > 0")
        object.__setattr__(self, "moment_scale", scale)
        if self.moment_bounds is not None:
            mb = np.array(self.moment_bounds, dtype=float, copy=True)
            if mb.shape != (n_c,) or np.any(np.isnan(mb)) or np.any(mb < 0):
                raise ValueError(f"moment_bounds must be {n_c} values >= 0 (inf allowed), got {mb!r}")
            mb.setflags(write=False)
            object.__setattr__(self, "moment_bounds", mb)

    @property
    def n_grid(self) -> int:
        return self.mesh.n_grid

    @property
    def time(self) -> np.ndarray:
        return self.mesh.grid


@dataclass(frozen=True)
class ParameterSpec:
    """A decision variable shared by every phase (bounds and initial value in its own unit)."""

    name: str
    lower: float
    upper: float
    guess: float

    def __post_init__(self):
        if not (self.lower <= self.guess <= self.upper) or not all(map(math.isfinite, (self.lower, self.upper))):
            raise ValueError(f"parameter {self.name!r}: need finite lower <= guess <= upper, got "
                             f"{self.lower}, {self.guess}, {self.upper}")


@dataclass(frozen=True)
class CostWeights:
    """Weights of the cost terms (see the module docstring).

    exponent : float >= 2
        p of the effort terms.
    actuator : float
        w_act, relative to the muscles' excitation effort (Moco and OpenSim weigh both 1).
    emg : float
        w_emg of the EMG tracking term (Moco's MocoInverse EMG example: 50).
    tendon_force_derivative : float
        w_dF, regularization of the elastic-tendon control.
    effort : tuple of float, optional
        Per-muscle weights of the excitation effort sum u^p (default: 1 for every muscle). A
        calibration weighs the EMG-tracked muscles less (their excitations follow their EMG).
    moment_tracking : float
        w_tau of the torque tracking term w_tau sum_c ((M_c - tau_c) / moment_scale_c)^2, in phases
        with ``moment_bounds`` (elsewhere the generalized forces are constraints).
    """

    exponent: float = 2.0
    actuator: float = 1.0
    emg: float = 0.0
    tendon_force_derivative: float = 1e-3
    moment_tracking: float = 0.0
    effort: tuple | None = None


@dataclass(frozen=True)
class IpoptSettings:
    """IPOPT settings: ``tol`` (its scaled NLP error), ``constr_viol_tol`` (max-norm of the
    constraints as transcribed, i.e. of the scaled rows), iteration limit, and the exact-penalty
    (L1) relaxation used to locate violated constraints when the strict problem fails."""

    tolerance: float = 1e-4
    constraint_tolerance: float = 1e-6
    max_iterations: int = 1000
    relax_on_failure: bool = True
    relaxation_penalty: float = 10.0
    print_level: int = 0
    mu_strategy: str = "adaptive"


@dataclass(frozen=True, eq=False)
class MuscleRedundancyOCP:
    """The whole problem: muscles, phases, shared parameters, cost and solver settings.

    Parameters
    ----------
    muscles : tuple of str
    max_isometric_force, optimal_fiber_length, tendon_slack_length, pennation_angle_at_optimal,
    max_contraction_velocity : ndarray of shape (n_muscles,)
        N, m, m, rad, optimal fiber lengths per second.
    phases : tuple of PhaseData
    tendon : {"rigid", "elastic"}
    curve_groups : tuple of CurveGroup
    activation_groups : tuple of ActivationGroup or None
        None: no activation dynamics (a = u).
    min_activation : ndarray of shape (n_muscles,), 1
    max_activation : float
    cost : CostWeights
    parameters : tuple of ParameterSpec
    emg_muscles : tuple of int
        Muscle columns with EMG (the columns of each phase's ``emg``).
    emg_scale : tuple of (str or float)
        Per EMG muscle: the name of the parameter that scales its EMG, or a fixed factor.
    interpolate_control_midpoints : bool, default False
        Hermite–Simpson: True makes excitations and actuator controls variables at mesh points
        that take the mean of the interval's ends at midpoints (Moco's solver default); False
        (MocoInverse's setting): variables at every collocation point. Without states every
        variable is free at every point either way.
    steady_initial_activation : bool, default True
        a(t_0) = u(t_0) in every phase (Moco's ``MocoInitialActivationGoal`` as a constraint);
        False leaves the initial activation free (MocoInverse's default), which lets activations
        start high at no cost.
    ipopt : IpoptSettings
    mt_calibration : MTCalibration, optional
        Optimal fiber and tendon slack lengths of some muscles as parameters
        (:mod:`.calibration`): elastic tendon only.
    """

    muscles: tuple[str, ...]
    max_isometric_force: np.ndarray
    optimal_fiber_length: np.ndarray
    tendon_slack_length: np.ndarray
    pennation_angle_at_optimal: np.ndarray
    max_contraction_velocity: np.ndarray
    phases: tuple[PhaseData, ...]
    tendon: str
    curve_groups: tuple[CurveGroup, ...]
    activation_groups: tuple[ActivationGroup, ...] | None
    min_activation: np.ndarray
    max_activation: float = 1.0
    cost: CostWeights = field(default_factory=CostWeights)
    parameters: tuple[ParameterSpec, ...] = ()
    emg_muscles: tuple[int, ...] = ()
    emg_scale: tuple = ()
    interpolate_control_midpoints: bool = False
    steady_initial_activation: bool = True
    ipopt: IpoptSettings = field(default_factory=IpoptSettings)
    mt_calibration: object | None = None

    def __post_init__(self):
        if self.tendon not in TENDON_MODELS:
            raise ValueError(f"tendon must be one of {TENDON_MODELS}, got {self.tendon!r}")
        if self.cost.effort is not None and len(self.cost.effort) != len(self.muscles):
            raise ValueError(f"cost.effort needs one weight per muscle ({len(self.muscles)}), got {len(self.cost.effort)}")
        if self.mt_calibration is not None:
            if self.tendon != "elastic":
                raise ValueError("musculotendon calibration needs tendon='elastic'")
            self.mt_calibration.check(self)
        if len(self.emg_scale) != len(self.emg_muscles):
            raise ValueError("emg_scale needs one entry per EMG muscle")
        names = {p.name for p in self.parameters}
        for s in self.emg_scale:
            if isinstance(s, str) and s not in names:
                raise ValueError(f"emg_scale names parameter {s!r}, which is not among the parameters")
        for ph in self.phases:
            if ph.lengths.shape[1] != len(self.muscles):
                raise ValueError(f"phase {ph.name!r}: {ph.lengths.shape[1]} muscles, expected {len(self.muscles)}")
            if self.tendon == "rigid" and (ph.active_strength is None or ph.passive_force is None):
                raise ValueError(f"phase {ph.name!r}: rigid tendon needs active_strength and passive_force")
            if self.emg_muscles and (ph.emg is None or ph.emg.shape != (ph.n_grid, len(self.emg_muscles))):
                raise ValueError(f"phase {ph.name!r}: emg must have shape ({ph.n_grid}, {len(self.emg_muscles)})")

    @property
    def n_muscles(self) -> int:
        return len(self.muscles)

    @property
    def activation_dynamics(self) -> bool:
        return self.activation_groups is not None

    def musculotendon_lengths(self, parameter_values=None):
        """(optimal fiber lengths, tendon slack lengths), m, shape (n_muscles,) each: the model's,
        or with ``parameter_values`` (in the order of ``parameters``) those of the calibration."""
        lopt = np.asarray(self.optimal_fiber_length, dtype=float)
        lts = np.asarray(self.tendon_slack_length, dtype=float)
        if self.mt_calibration is None or parameter_values is None:
            return lopt, lts
        return self.mt_calibration.lengths(self, np.asarray(parameter_values, dtype=float).reshape(-1))

    def parameter_index(self, name: str) -> int:
        for i, p in enumerate(self.parameters):
            if p.name == name:
                return i
        raise KeyError(name)
