"""Registry methods ``dynamic-inverse`` and ``dynamic-inverse-emg``: the MocoInverse problem by direct collocation.

The kinematics are prescribed, so inverse dynamics and the musculotendon geometry of a
:class:`~myoforce.solvers.MuscleProblem` are known along the trial; the whole trial is one
optimal control problem (:mod:`myoforce.optimal_control.problem`) with activation dynamics and
(by default) elastic tendons:

    minimize  integral [ sum u^p + w_act sum |c|^p (+ w_emg sum (u - s e)^2) ] dt
    subject to activation dynamics, implicit tendon dynamics (De Groote et al. 2016),
               muscle + actuator generalized forces = inverse-dynamics generalized forces
               at every collocation point, bounds.

``dynamic-inverse-emg`` adds tracking of the problem's EMG envelopes on the muscles they cover,
with one scale factor per muscle estimated as a parameter (or fixed, ``emg_scale=``).

The problem is built here (NumPy, next to OpenSim if loaded) and transcribed and solved in the
CasADi worker (:func:`myoforce.backends.call_with_casadi`); the result is returned on the
problem's frames as the :class:`~myoforce.solvers.MuscleSolution` of every method, with the full
:class:`~myoforce.optimal_control.solution.OptimalControlSolution` in ``details["ocp"]``.

References
----------
.. [1] De Groote F, Kinney AL, Rao AV, Fregly BJ (2016). Evaluation of direct collocation optimal
   control problem formulations for solving the muscle redundancy problem. Ann Biomed Eng
   44(10):2922-2936.
.. [2] Dembia CL et al. (2020). OpenSim Moco: Musculoskeletal optimal control. PLoS Comput Biol
   16(12):e1008493 (MocoInverse).
"""

from __future__ import annotations

import math
import time as _time
from typing import Any, Mapping

import numpy as np

from ..backends import call_with_casadi
from ..errors import ChannelError
from ..solvers.problem import MuscleProblem, PreparedProblem
from ..solvers.solution import MuscleSolution
from ..solvers.static_optimization import assemble_solution
from .initial_guess import static_initial_guess
from .mesh import SCHEMES, interpolate, mesh_from_frames, mesh_from_interval, snap_tolerance
from .muscle_model import activation_groups, degroote_curve_groups, rigid_tendon_strength
from .nlp import solve_ocp
from .problem import (TENDON_MODELS, ActuatorSet, CostWeights, IpoptSettings, MuscleRedundancyOCP, ParameterSpec,
                      PhaseData)
from .solution import build_solution, frame_status, frame_values

__all__ = ["DynamicInverse", "DEFAULT_TRANSCRIPTION", "MUSCLE_MODELS"]

#: default transcription (docs/optimal_control.md: measured against trapezoidal)
DEFAULT_TRANSCRIPTION = "hermite-simpson"
#: ``muscle_model`` options: De Groote 2016 curves (any tendon), or each muscle's OpenSim class
#: strength as OpenSim's StaticOptimization computes it (Thelen2003/Millard2012; rigid tendon only)
MUSCLE_MODELS = ("degroote2016", "opensim")


class DynamicInverse:
    """Muscle redundancy over the whole trial by direct collocation (MocoInverse's problem).

    Parameters
    ----------
    tendon : {"elastic", "rigid"}, default "elastic"
        Elastic: De Groote et al. (2016) implicit tendon dynamics (state f̃_T, control ḟ̃_T/10).
    activation_dynamics : bool, default True
        De Groote (2016) activation dynamics (state a, control u); False: a = u.
    transcription : {"hermite-simpson", "trapezoidal"}, default "hermite-simpson"
    mesh_interval : float, s, optional
        Uniform mesh with intervals of at most this length (Moco's ``mesh_interval``). Default:
        the problem's frames are the collocation points (``mesh_from_frames``).
    exponent : float >= 2, default 2
        Effort exponent p.
    actuator_weight : float, default 1
        Weight of reserve/residual controls relative to the excitations (Moco: 1).
    muscle_model : {"degroote2016", "opensim"}, default "degroote2016"
    active_force_width_scale : float, optional
        De Groote active force-length width (MocoInverse example: 1.5); default each muscle's
        extra, else 1.
    passive_fiber_force : bool, default True
    fiber_damping : float, optional
        Default: each muscle's ``fiber_damping`` extra, else 0 (De Groote model only).
    min_activation : float, optional
        Lower bound of activations and excitations; default each muscle's ``minimum_activation``
        extra, else 0.
    max_activation : float, default 1
    activation_time_constant, deactivation_time_constant : float, s, optional
        Default: each muscle's extras, else 0.015 / 0.060.
    emg_tracking : bool, default False
    emg_weight : float, default 50
        Weight of the EMG tracking term (MocoInverse's EMG example uses 50).
    emg_scale : "estimate", float or mapping muscle -> float, default "estimate"
        "estimate": one scale factor per EMG muscle, a parameter within ``emg_scale_bounds``.
    emg_scale_bounds : (float, float), default (0.05, 1.0)
        Peak excitation implied by the EMG (normalized to its peak) lies in this range.
    emg_map : mapping muscle -> EMG channel, optional
        Default: the EMG channels named after muscles of the problem.
    tendon_force_derivative_weight : float, default 1e-3
    interpolate_control_midpoints : bool, default False
        Hermite–Simpson: True makes excitations and actuator controls piecewise linear (the mean
        of the interval's ends at midpoints; Moco's solver default, which MocoInverse turns off).
        False (MocoInverse's setting) leaves them free at midpoints: with interpolated controls a
        coordinate driven by actuators alone could not follow a generalized force that is not
        linear over an interval.
    initial_activation : {"steady", "free"}, default "steady"
        "steady": a(t_0) = u(t_0) (no activation stored at the start); "free": MocoInverse's
        problem, where the initial activation is a free variable and costs nothing.
    tolerance : float, default 1e-4
        IPOPT ``tol`` (its scaled NLP error; MocoInverse uses 1e-3). IPOPT's ``constr_viol_tol``
        is 1e-6 on the transcribed rows: generalized forces divided by each coordinate's peak
        (>= 1 N*m or N), so at most 1e-6 of the peak.
    constraint_tolerance : float, N*m or N, default 1e-3
        Largest unmet generalized force at a collocation point for it to count as solved.
    max_iterations : int, default 1000
    name : str, default "dynamic-inverse"

    Notes
    -----
    The constructor only stores the options; ``solve`` validates them.
    """

    def __init__(self, *, tendon="elastic", activation_dynamics=True, transcription=DEFAULT_TRANSCRIPTION,
                 mesh_interval=None, exponent=2, actuator_weight=1.0, muscle_model="degroote2016",
                 active_force_width_scale=None, passive_fiber_force=True, fiber_damping=None,
                 min_activation=None, max_activation=1.0, activation_time_constant=None,
                 deactivation_time_constant=None, emg_tracking=False, emg_weight=50.0, emg_scale="estimate",
                 emg_scale_bounds=(0.05, 1.0), emg_map=None, tendon_force_derivative_weight=1e-3,
                 interpolate_control_midpoints=False, initial_activation="steady", tolerance=1e-4,
                 constraint_tolerance=1e-3,
                 max_iterations=1000, name="dynamic-inverse"):
        self._options = dict(
            tendon=tendon, activation_dynamics=activation_dynamics, transcription=transcription,
            mesh_interval=mesh_interval, exponent=exponent, actuator_weight=actuator_weight,
            muscle_model=muscle_model, active_force_width_scale=active_force_width_scale,
            passive_fiber_force=passive_fiber_force, fiber_damping=fiber_damping, min_activation=min_activation,
            max_activation=max_activation, activation_time_constant=activation_time_constant,
            deactivation_time_constant=deactivation_time_constant, emg_tracking=emg_tracking,
            emg_weight=emg_weight, emg_scale=emg_scale, emg_scale_bounds=emg_scale_bounds, emg_map=emg_map,
            tendon_force_derivative_weight=tendon_force_derivative_weight,
            interpolate_control_midpoints=interpolate_control_midpoints, initial_activation=initial_activation,
            tolerance=tolerance,
            constraint_tolerance=constraint_tolerance, max_iterations=max_iterations, name=name)

    def get_params(self) -> dict[str, Any]:
        return dict(self._options)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({', '.join(f'{k}={v!r}' for k, v in self._options.items())})"

    # ------------------------------------------------------------------ validation
    def _validated(self) -> dict:
        o = dict(self._options)
        p = o["exponent"]
        if isinstance(p, bool) or not isinstance(p, (int, float)) or not math.isfinite(p) or p < 2:
            raise ValueError(f"exponent must be a number >= 2 (the effort must be twice differentiable), got {p!r}")
        if o["tendon"] not in TENDON_MODELS:
            raise ValueError(f"tendon must be one of {TENDON_MODELS}, got {o['tendon']!r}")
        if o["transcription"] not in SCHEMES:
            raise ValueError(f"transcription must be one of {SCHEMES}, got {o['transcription']!r}")
        if o["muscle_model"] not in MUSCLE_MODELS:
            raise ValueError(f"muscle_model must be one of {MUSCLE_MODELS}, got {o['muscle_model']!r}")
        if o["muscle_model"] == "opensim" and o["tendon"] != "rigid":
            raise ValueError("muscle_model='opensim' (OpenSim's static-optimization strength) needs tendon='rigid'")
        for key in ("activation_dynamics", "passive_fiber_force", "emg_tracking", "interpolate_control_midpoints"):
            if not isinstance(o[key], bool):
                raise TypeError(f"{key} must be True or False, got {o[key]!r}")
        for key in ("actuator_weight", "tolerance", "constraint_tolerance", "max_activation"):
            v = o[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v > 0 and math.isfinite(v)):
                raise ValueError(f"{key} must be a positive number, got {v!r}")
        for key in ("emg_weight", "tendon_force_derivative_weight"):
            v = o[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v >= 0 and math.isfinite(v)):
                raise ValueError(f"{key} must be a number >= 0, got {v!r}")
        if o["mesh_interval"] is not None:
            v = o["mesh_interval"]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v > 0 and math.isfinite(v)):
                raise ValueError(f"mesh_interval must be a positive number of seconds or None, got {v!r}")
        if not (isinstance(o["max_iterations"], int) and o["max_iterations"] > 0):
            raise ValueError(f"max_iterations must be a positive integer, got {o['max_iterations']!r}")
        if o["min_activation"] is not None and not (0 <= float(o["min_activation"]) < float(o["max_activation"]) <= 1):
            raise ValueError(f"need 0 <= min_activation < max_activation <= 1, got {o['min_activation']!r}, "
                             f"{o['max_activation']!r}")
        if o["initial_activation"] not in ("steady", "free"):
            raise ValueError(f"initial_activation must be 'steady' or 'free', got {o['initial_activation']!r}")
        lo, hi = o["emg_scale_bounds"]
        if not (0 < float(lo) <= float(hi)):
            raise ValueError(f"emg_scale_bounds must satisfy 0 < lower <= upper, got {o['emg_scale_bounds']!r}")
        return o

    # ------------------------------------------------------------------ problem building
    def _emg(self, prep: PreparedProblem, o: dict):
        """(muscle columns, EMG on the frames (n_frames, n_emg)) of the tracked muscles."""
        if not o["emg_tracking"]:
            return (), None
        emg = prep.problem.emg
        if emg is None:
            raise ValueError(f"{o['name']}: emg_tracking needs MuscleProblem.emg (EMG envelopes on the problem's "
                             "frames)")
        names = prep.muscles.names
        if o["emg_map"] is None:
            unknown = [c for c in emg.labels if c not in names]
            if unknown:
                raise ChannelError(f"EMG channels {unknown} are not muscles of the problem; name the channels after "
                                   f"muscles or pass emg_map={{muscle: channel}}")
            mapping = {c: c for c in emg.labels}
        else:
            mapping = dict(o["emg_map"])
            bad_m = [m for m in mapping if m not in names]
            bad_c = [c for c in mapping.values() if c not in emg.labels]
            if bad_m or bad_c:
                raise ChannelError(f"emg_map: muscles {bad_m} not in the problem, channels {bad_c} not in the EMG "
                                   f"(channels: {list(emg.labels)})")
        muscles = [m for m in names if m in mapping]
        if not muscles:
            raise ChannelError("emg_tracking: no EMG channel maps onto a muscle of the problem")
        values = np.column_stack([np.asarray(emg.channel(mapping[m]), dtype=float) for m in muscles])
        t = prep.time
        if emg.time.shape != t.shape or not np.allclose(emg.time, t, rtol=0.0, atol=1e-6):
            # MuscleProblem accepts EMG at its own rate when it covers the frames: linear onto the frames
            values = np.column_stack([np.interp(t, emg.time, v) for v in values.T])
        if not np.all(np.isfinite(values)):
            bad = [m for j, m in enumerate(muscles) if not np.all(np.isfinite(values[:, j]))]
            raise ValueError(f"EMG of muscles {bad} contains NaN or infinite values")
        return tuple(names.index(m) for m in muscles), values

    def _emg_scales(self, o, muscles, emg_grid, guess_excitation):
        """(parameters, emg_scale entries) for the tracked muscles."""
        lo, hi = (float(x) for x in o["emg_scale_bounds"])
        s = o["emg_scale"]
        if isinstance(s, str):
            if s != "estimate":
                raise ValueError(f"emg_scale must be 'estimate', a number or a mapping muscle -> number, got {s!r}")
            params, entries = [], []
            for j, m in enumerate(muscles):
                e, u = emg_grid[:, j], guess_excitation[:, j]
                den = float(np.dot(e, e))
                g = float(np.dot(u, e) / den) if den > 0 else lo
                params.append(ParameterSpec(f"emg_scale/{m}", lo, hi, float(np.clip(g, lo, hi))))
                entries.append(f"emg_scale/{m}")
            return tuple(params), tuple(entries)
        if isinstance(s, Mapping):
            missing = [m for m in muscles if m not in s]
            if missing:
                raise ValueError(f"emg_scale gives no factor for EMG muscles {missing}")
            return (), tuple(float(s[m]) for m in muscles)
        if isinstance(s, (int, float)) and not isinstance(s, bool) and s > 0:
            return (), tuple(float(s) for _ in muscles)
        raise ValueError(f"emg_scale must be 'estimate', a number > 0 or a mapping muscle -> number, got {s!r}")

    def _strength(self, o, prep, groups, lengths, velocities):
        mp = prep.muscles
        if o["muscle_model"] == "opensim":
            from ..solvers.static_optimization_opensim import rigid_tendon_forces

            active, passive = rigid_tendon_forces(mp, lengths, velocities)
            return active, (passive if o["passive_fiber_force"] else np.zeros_like(passive))
        return rigid_tendon_strength(groups, lengths, velocities, max_isometric_force=mp.max_isometric_force,
                                     **_mt(mp))

    def build(self, problem: MuscleProblem) -> tuple[MuscleRedundancyOCP, PreparedProblem]:
        """The :class:`MuscleRedundancyOCP` of ``problem`` (one phase) and the prepared problem."""
        if not isinstance(problem, MuscleProblem):
            raise TypeError(f"solve() expects a MuscleProblem, got {type(problem).__name__}")
        o = self._validated()
        prep = problem.prepare()
        mp = prep.muscles
        t = prep.time
        if o["mesh_interval"] is None:
            mesh = mesh_from_frames(t, o["transcription"])
        else:
            mesh = mesh_from_interval(t[0], t[-1], float(o["mesh_interval"]), o["transcription"])
        grid = mesh.grid
        snap = _snap(t, o)
        tau = interpolate(t, prep.tau, grid, snap)
        R = interpolate(t, prep.moment_arms, grid, snap)
        lmt = interpolate(t, prep.lengths, grid, snap)
        vmt = interpolate(t, prep.velocities, grid, snap)
        groups = degroote_curve_groups(mp, active_force_width_scale=o["active_force_width_scale"],
                                       passive_fiber_force=o["passive_fiber_force"], fiber_damping=o["fiber_damping"])
        act_groups = activation_groups(mp, activation_time_constant=o["activation_time_constant"],
                                       deactivation_time_constant=o["deactivation_time_constant"]) \
            if o["activation_dynamics"] else None
        n = mp.n_muscles
        if o["min_activation"] is None:
            v = np.asarray(mp.extras.get("minimum_activation", np.zeros(n)), dtype=float)
            amin = np.where(np.isfinite(v), v, 0.0)
        else:
            amin = np.full(n, float(o["min_activation"]))
        acts = ActuatorSet(names=tuple(a.name for a in prep.actuators),
                           optimal_force=np.array([a.optimal_force for a in prep.actuators], dtype=float),
                           lower=np.array([a.min_control for a in prep.actuators], dtype=float),
                           upper=np.array([a.max_control for a in prep.actuators], dtype=float),
                           coordinate_map=np.asarray(prep.actuator_map, dtype=float).reshape(
                               len(prep.actuators), len(prep.coordinates)))
        active, passive = self._strength(o, prep, groups, lmt, vmt)
        guess = static_initial_guess(
            time=grid, generalized_forces=tau, moment_arms=R, lengths=lmt, velocities=vmt, actuators=acts,
            active_strength=active, passive_force=passive, min_activation=amin,
            max_activation=float(o["max_activation"]),
            exponent=float(o["exponent"]), actuator_weight=float(o["actuator_weight"]), tendon=o["tendon"],
            curve_groups=groups, muscle_parameters=dict(max_isometric_force=mp.max_isometric_force, **_mt(mp)),
            activation_groups=act_groups)
        emg_cols, emg_frames = self._emg(prep, o)
        emg_grid = interpolate(t, emg_frames, grid, snap) if emg_cols else None
        params, scales = self._emg_scales(o, [mp.names[i] for i in emg_cols], emg_grid,
                                          guess.excitations[:, list(emg_cols)]) if emg_cols else ((), ())
        scale = np.maximum(np.max(np.abs(tau), axis=0), 1.0) if tau.size else np.ones(len(prep.coordinates))
        phase = PhaseData(
            name="trial", mesh=mesh, coordinates=prep.coordinates, coordinate_units=prep.coordinate_units,
            generalized_forces=tau, moment_arms=R, lengths=lmt, velocities=vmt, actuators=acts, guess=guess,
            moment_scale=scale, emg=emg_grid,
            active_strength=active if o["tendon"] == "rigid" else None,
            passive_force=passive if o["tendon"] == "rigid" else None)
        ocp = MuscleRedundancyOCP(
            muscles=mp.names, max_isometric_force=mp.max_isometric_force, **_mt(mp), phases=(phase,),
            tendon=o["tendon"], curve_groups=groups, activation_groups=act_groups, min_activation=amin,
            max_activation=float(o["max_activation"]),
            cost=CostWeights(exponent=float(o["exponent"]), actuator=float(o["actuator_weight"]),
                             emg=float(o["emg_weight"]) if emg_cols else 0.0,
                             tendon_force_derivative=float(o["tendon_force_derivative_weight"])),
            parameters=params, emg_muscles=emg_cols, emg_scale=scales,
            interpolate_control_midpoints=o["interpolate_control_midpoints"],
            steady_initial_activation=o["initial_activation"] == "steady",
            ipopt=IpoptSettings(tolerance=float(o["tolerance"]), max_iterations=int(o["max_iterations"])))
        return ocp, prep

    # ------------------------------------------------------------------ solve
    def solve(self, problem: MuscleProblem) -> MuscleSolution:
        """Solve ``problem`` over the whole trial; the result on the problem's frames."""
        t0 = _time.perf_counter()
        ocp, prep = self.build(problem)
        o = self._options
        t1 = _time.perf_counter()
        result = call_with_casadi(solve_ocp, ocp)
        t2 = _time.perf_counter()
        timing = {f"nlp_{k}": v for k, v in result["strict"]["timing"].items()}
        if result["relaxed"] is not None:
            timing.update({f"nlp_relaxed_{k}": v for k, v in result["relaxed"]["timing"].items()})
        sol = build_solution(ocp, result, moment_tolerance=float(o["constraint_tolerance"]), timing=timing)
        return self._muscle_solution(sol, ocp, prep, t0, t1, t2)

    def _muscle_solution(self, sol, ocp, prep, t0, t1, t2) -> MuscleSolution:
        o = self._options
        ph = sol.phases[0]
        t = prep.time
        snap = _snap(t, o)
        a = frame_values(ph, t, ph.activations, snap)
        e = frame_values(ph, t, ph.excitations, snap)
        c = frame_values(ph, t, ph.actuator_controls, snap)
        if ocp.tendon == "elastic":
            forces = frame_values(ph, t, ph.tendon_forces, snap) * prep.muscles.max_isometric_force
        else:
            groups = ocp.curve_groups
            active, passive = self._strength(self._validated(), prep, groups, prep.lengths, prep.velocities)
            forces = a * active + passive
        status = frame_status(sol, ph, t, snap)
        objective = frame_values(ph, t, ph.integrand, snap)
        details = {
            "ocp": sol, "ipopt_status": sol.status, "iterations": sol.iterations, "total_objective": sol.objective,
            "relaxed": sol.relaxed, "parameters": dict(sol.parameters), "violations": sol.violations()[:100],
            "mesh_points": ph.mesh_points, "scheme": ph.scheme, "collocation_times": ph.time,
            "n_variables": sol.n_variables, "n_constraints": sol.n_constraints,
        }
        timing = {"setup": t1 - t0, "solve": t2 - t1}
        timing.update({k: v for k, v in sol.timing.items() if k.startswith("nlp_")})
        timing["total"] = _time.perf_counter() - t0
        return assemble_solution(
            prep, solver=o["name"], options=self.get_params(), forces=forces, activations=a, controls=c,
            status=status, objective=objective, timing=timing, excitations=e,
            extra_message=sol.message, details=details)


def _snap(frame_time, options) -> float:
    """Collocation points made from the frames are those frames (stamps rounded in files put a
    Hermite–Simpson midpoint up to half a millisecond off); a user mesh snaps nothing."""
    return snap_tolerance(frame_time) if options["mesh_interval"] is None else 0.0


def _mt(mp) -> dict:
    return dict(optimal_fiber_length=mp.optimal_fiber_length, tendon_slack_length=mp.tendon_slack_length,
                pennation_angle_at_optimal=mp.pennation_angle_at_optimal,
                max_contraction_velocity=mp.max_contraction_velocity)
