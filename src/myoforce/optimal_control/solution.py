"""Results of a muscle-redundancy OCP: trajectories on the collocation grid, violations, IPOPT's report.

:class:`OptimalControlSolution` keeps what the NLP returned, per phase on its collocation points,
with every constraint violation recomputed in physical units from the trajectories (NumPy, the
same arithmetic as the transcription): the unmet generalized force per point and coordinate
(N*m or N), the tendon-equilibrium residual per point and muscle (normalized force) and the
collocation defects per interval and state. ``violations()`` lists where they exceed the
tolerances. :func:`to_muscle_solution` carries one phase to the trial's frames as the
:class:`~myoforce.solvers.MuscleSolution` every method returns.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from .collocation import control_interpolation_matrix, defects
from .mesh import interpolate, linear_interpolation_weights
from .muscle_model import activation_derivative, tendon_equilibrium_residual
from .nlp import CONVERGED_STATUSES
from .problem import TENDON_FORCE_DERIVATIVE_SCALE, MuscleRedundancyOCP, PhaseData

__all__ = ["PhaseSolution", "OptimalControlSolution", "build_solution", "FRAME_STATUS_OPTIMAL",
           "FRAME_STATUS_NOT_CONVERGED", "FRAME_STATUS_INFEASIBLE"]

FRAME_STATUS_OPTIMAL = 0
FRAME_STATUS_NOT_CONVERGED = 1
FRAME_STATUS_INFEASIBLE = 2


@dataclass(frozen=True, eq=False)
class PhaseSolution:
    """One phase's trajectories on its collocation points.

    Attributes
    ----------
    name : str
    time : ndarray of shape (n_grid,), s
    mesh_points : ndarray of shape (n_intervals + 1,), s
    scheme : str
    coordinates, coordinate_units, muscles, actuators : tuple of str
    activations, excitations : ndarray of shape (n_grid, n_muscles), 1
    forces : ndarray of shape (n_grid, n_muscles), N
    actuator_controls : ndarray of shape (n_grid, n_actuators), 1
    actuator_generalized_forces : ndarray of shape (n_grid, n_coordinates), N*m or N
    tendon_forces : ndarray of shape (n_grid, n_muscles) or None, 1 (normalized)
    tendon_force_derivatives : ndarray of shape (n_grid, n_muscles) or None, 1/s
    moment_violation : ndarray of shape (n_grid, n_coordinates), N*m or N
        tau_ID - muscles - actuators at each collocation point.
    equilibrium_violation : ndarray of shape (n_grid, n_muscles) or None, 1
        f̃_T - F̃_M cos φ (elastic tendon).
    defect_violation : mapping of state name to ndarray of shape (n_defect_rows, n_muscles)
        Collocation defects (state unit).
    point_success : ndarray of bool of shape (n_grid,)
        Every constraint at the point (and the defects of its intervals) within tolerance.
    integrand : ndarray of shape (n_grid,)
        The cost integrand at each point (effort + tracking terms).
    moment_bounds : ndarray of shape (n_coordinates,) or None, N*m or N
        Torque tracking: the allowed |moment_violation| (None: the generalized forces are
        constraints). A point fails where the violation exceeds bound + tolerance.
    """

    name: str
    time: np.ndarray
    mesh_points: np.ndarray
    scheme: str
    coordinates: tuple[str, ...]
    coordinate_units: tuple[str, ...]
    muscles: tuple[str, ...]
    actuators: tuple[str, ...]
    activations: np.ndarray
    excitations: np.ndarray
    forces: np.ndarray
    actuator_controls: np.ndarray
    actuator_generalized_forces: np.ndarray
    tendon_forces: np.ndarray | None
    tendon_force_derivatives: np.ndarray | None
    moment_violation: np.ndarray
    equilibrium_violation: np.ndarray | None
    defect_violation: Mapping[str, np.ndarray]
    point_success: np.ndarray
    integrand: np.ndarray
    moment_bounds: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class OptimalControlSolution:
    """What the NLP solve returned, with violations in physical units.

    Attributes
    ----------
    phases : tuple of PhaseSolution
    parameters : mapping of str to float
    success : bool
        IPOPT converged on the strict problem and every point is within tolerance.
    status : str
        IPOPT's return status of the strict problem (``Solve_Succeeded``, ``Infeasible_Problem_Detected`` ...).
    iterations : int
    objective : float
    relaxed : bool
        The trajectories are those of the exact-penalty relaxation (the strict problem failed).
    relaxed_status : str or None
    relaxed_iterations : int or None
    moment_tolerance : float, N*m or N
    dynamics_tolerance : float
        For the tendon equilibrium (normalized force) and the defects (state units).
    n_variables, n_constraints : int
    timing : mapping of str to float, s
    message : str
    """

    phases: tuple[PhaseSolution, ...]
    parameters: Mapping[str, float]
    success: bool
    status: str
    iterations: int
    objective: float
    relaxed: bool
    relaxed_status: str | None
    relaxed_iterations: int | None
    moment_tolerance: float
    dynamics_tolerance: float
    n_variables: int
    n_constraints: int
    timing: Mapping[str, float] = field(default_factory=dict)
    message: str = ""

    def __post_init__(self):
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))
        object.__setattr__(self, "timing", MappingProxyType(dict(self.timing)))

    def phase(self, name: str) -> PhaseSolution:
        for p in self.phases:
            if p.name == name:
                return p
        raise KeyError(f"no phase {name!r}; phases: {[p.name for p in self.phases]}")

    def violations(self, moment_tolerance: float | None = None, dynamics_tolerance: float | None = None) -> list[dict]:
        """Every constraint outside tolerance: ``[{"phase", "point", "time", "kind", "name", "value", "unit"}]``.

        ``kind`` is ``"generalized force"`` (name = coordinate), ``"tendon equilibrium"`` (name =
        muscle) or ``"<state> defect"`` (point = the interval's first mesh point). Sorted by phase,
        then by the size of the violation relative to its tolerance (largest first).
        """
        mt = self.moment_tolerance if moment_tolerance is None else float(moment_tolerance)
        dt = self.dynamics_tolerance if dynamics_tolerance is None else float(dynamics_tolerance)
        out = []
        for ph in self.phases:
            rows = []
            bound = 0.0 if ph.moment_bounds is None else np.asarray(ph.moment_bounds, dtype=float)[None, :]
            excess = np.abs(ph.moment_violation) - bound
            for j, c in zip(*np.nonzero(excess > mt)):
                rows.append((excess[j, c] / mt, dict(
                    phase=ph.name, point=int(j), time=float(ph.time[j]), kind="generalized force",
                    name=ph.coordinates[c], value=float(ph.moment_violation[j, c]), unit=ph.coordinate_units[c])))
            if ph.equilibrium_violation is not None:
                for j, i in zip(*np.nonzero(np.abs(ph.equilibrium_violation) > dt)):
                    rows.append((abs(ph.equilibrium_violation[j, i]) / dt, dict(
                        phase=ph.name, point=int(j), time=float(ph.time[j]), kind="tendon equilibrium",
                        name=ph.muscles[i], value=float(ph.equilibrium_violation[j, i]), unit="1")))
            n_int = ph.mesh_points.size - 1
            step = 1 if ph.scheme == "trapezoidal" else 2
            for state, d in ph.defect_violation.items():
                for r, i in zip(*np.nonzero(np.abs(d) > dt)):
                    k = int(r) % n_int
                    rows.append((abs(d[r, i]) / dt, dict(
                        phase=ph.name, point=k * step, time=float(ph.mesh_points[k]), kind=f"{state} defect",
                        name=ph.muscles[i], value=float(d[r, i]), unit="1")))
            rows.sort(key=lambda x: -x[0])
            out.extend(r for _, r in rows)
        return out


def _phase_solution(ocp: MuscleRedundancyOCP, ph: PhaseData, variables: Mapping[str, np.ndarray],
                    parameters: np.ndarray, moment_tolerance: float, dynamics_tolerance: float) -> PhaseSolution:
    tag = f"{ph.name}/"
    mesh = ph.mesh
    P = control_interpolation_matrix(mesh)
    on_mesh = (ocp.activation_dynamics or ocp.tendon == "elastic") and ocp.interpolate_control_midpoints
    a = variables[tag + "activations"]
    if ocp.activation_dynamics:
        e = variables[tag + "excitations"]
        e = P @ e if on_mesh else e
    else:
        e = a.copy()
    n_a = ph.actuators.n_actuators
    if n_a:
        c = variables[tag + "actuator_controls"]
        c = P @ c if on_mesh else c
    else:
        c = np.zeros((mesh.n_grid, 0))
    fmax = np.asarray(ocp.max_isometric_force, dtype=float)
    lopt, lts = ocp.musculotendon_lengths(parameters if ocp.mt_calibration is not None else None)
    mt = dict(optimal_fiber_length=lopt, tendon_slack_length=lts,
              pennation_angle_at_optimal=ocp.pennation_angle_at_optimal,
              max_contraction_velocity=ocp.max_contraction_velocity)
    defect = {}
    if ocp.activation_dynamics:
        defect["activation"] = defects(mesh, a, activation_derivative(ocp.activation_groups, a, e))
    ft = dft = eqv = None
    if ocp.tendon == "elastic":
        ft = variables[tag + "tendon_forces"]
        dft = TENDON_FORCE_DERIVATIVE_SCALE * variables[tag + "tendon_controls"]
        defect["tendon force"] = defects(mesh, ft, dft)
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            eqv = tendon_equilibrium_residual(ocp.curve_groups, ft, dft, a, ph.lengths, ph.velocities, **mt)
        eqv = np.where(np.isfinite(eqv), eqv, np.inf)
        forces = ft * fmax
    else:
        forces = a * ph.active_strength + ph.passive_force
    act_gf = c @ (ph.actuators.optimal_force[:, None] * ph.actuators.coordinate_map) if n_a else \
        np.zeros_like(ph.generalized_forces)
    viol = ph.generalized_forces - np.einsum("gmc,gm->gc", ph.moment_arms, forces) - act_gf
    bound = np.zeros(viol.shape[1]) if ph.moment_bounds is None else np.asarray(ph.moment_bounds, dtype=float)
    ok = np.all(np.abs(viol) <= moment_tolerance + bound, axis=1)
    if eqv is not None:
        ok &= np.all(np.abs(eqv) <= dynamics_tolerance, axis=1)
    n_int = mesh.n_intervals
    bad_interval = np.zeros(n_int, dtype=bool)
    for d in defect.values():
        rows_bad = np.any(np.abs(d) > dynamics_tolerance, axis=1)
        bad_interval |= rows_bad.reshape(-1, n_int).any(axis=0)
    step = 1 if mesh.scheme == "trapezoidal" else 2
    for k in np.flatnonzero(bad_interval):
        ok[k * step:(k + 1) * step + 1] = False
    w = ocp.cost
    p = float(w.exponent)
    effort = np.ones(e.shape[1]) if w.effort is None else np.asarray(w.effort, dtype=float)
    integrand = np.sum(effort * np.abs(e) ** p, axis=1)
    if n_a:
        integrand = integrand + w.actuator * np.sum(np.abs(c) ** p, axis=1)
    if ocp.emg_muscles and w.emg > 0:
        s = np.array([parameters[ocp.parameter_index(x)] if isinstance(x, str) else float(x) for x in ocp.emg_scale])
        integrand = integrand + w.emg * np.sum((e[:, list(ocp.emg_muscles)] - s * ph.emg) ** 2, axis=1)
    if dft is not None and w.tendon_force_derivative > 0:
        integrand = integrand + w.tendon_force_derivative * np.sum((dft / TENDON_FORCE_DERIVATIVE_SCALE) ** 2, axis=1)
    if ph.moment_bounds is not None and w.moment_tracking > 0:
        integrand = integrand + w.moment_tracking * np.sum((viol / ph.moment_scale) ** 2, axis=1)
    return PhaseSolution(
        name=ph.name, time=mesh.grid, mesh_points=mesh.mesh_points, scheme=mesh.scheme,
        coordinates=ph.coordinates, coordinate_units=ph.coordinate_units, muscles=ocp.muscles,
        actuators=ph.actuators.names, activations=a, excitations=e, forces=forces, actuator_controls=c,
        actuator_generalized_forces=act_gf, tendon_forces=ft, tendon_force_derivatives=dft,
        moment_violation=viol, equilibrium_violation=eqv, defect_violation=defect, point_success=ok,
        integrand=integrand, moment_bounds=ph.moment_bounds)


def build_solution(ocp: MuscleRedundancyOCP, result: Mapping[str, Any], *, moment_tolerance: float,
                   dynamics_tolerance: float = 1e-6,
                   timing: Mapping[str, float] | None = None) -> OptimalControlSolution:
    """The :class:`OptimalControlSolution` of ``result`` (the output of :func:`.nlp.solve_ocp`)."""
    strict, relaxed = result["strict"], result.get("relaxed")
    used = strict if (strict["success"] or relaxed is None) else relaxed
    values = used["variables"]
    pvals = values.get("parameters", np.zeros((0, 1))).reshape(-1)
    phases = tuple(_phase_solution(ocp, ph, values, pvals, moment_tolerance, dynamics_tolerance) for ph in ocp.phases)
    all_ok = all(bool(ph.point_success.all()) for ph in phases)
    success = bool(strict["success"]) and all_ok
    parts = [f"IPOPT: {strict['status']} after {strict['iterations']} iterations"]
    if relaxed is not None:
        parts.append(f"strict problem failed; trajectories from the exact-penalty relaxation "
                     f"(IPOPT: {relaxed['status']} after {relaxed['iterations']} iterations)")
    sol = OptimalControlSolution(
        phases=phases, parameters={q.name: float(v) for q, v in zip(ocp.parameters, pvals)}, success=success,
        status=strict["status"], iterations=strict["iterations"], objective=float(used["objective"]),
        relaxed=relaxed is not None, relaxed_status=None if relaxed is None else relaxed["status"],
        relaxed_iterations=None if relaxed is None else relaxed["iterations"], moment_tolerance=float(moment_tolerance),
        dynamics_tolerance=float(dynamics_tolerance), n_variables=strict["n_variables"],
        n_constraints=strict["n_constraints"], timing=dict(timing or {}), message="")
    bad = sol.violations()
    if bad:
        shown = "; ".join(f"{v['kind']} {v['name']} at point {v['point']} (t={v['time']:.4g} s): "
                          f"{v['value']:.3g} {v['unit']}" for v in bad[:5])
        parts.append(f"{len(bad)} constraint values outside tolerance, largest: {shown}")
    object.__setattr__(sol, "message", "; ".join(parts))
    return sol


def frame_status(solution: OptimalControlSolution, phase: PhaseSolution, frame_time, snap: float = 0.0) -> np.ndarray:
    """Status of each frame (0 optimal, 1 not converged, 2 infeasible) from its bracketing points.

    A frame between two collocation points takes the worse of the two (the one it coincides with
    when it is a point). Points within tolerance are optimal when IPOPT converged on the strict
    problem, or on its relaxation (which then meets the strict constraints there); points outside
    the generalized-force tolerance are infeasible, other failed points not converged.
    """
    t = np.asarray(frame_time, dtype=float)
    left, w = linear_interpolation_weights(phase.time, t, snap)
    right = np.minimum(left + 1, phase.time.size - 1)
    bound = 0.0 if phase.moment_bounds is None else np.asarray(phase.moment_bounds, dtype=float)[None, :]
    mviol = np.any(np.abs(phase.moment_violation) - bound > solution.moment_tolerance, axis=1)
    converged = solution.status in CONVERGED_STATUSES or (
        solution.relaxed and solution.relaxed_status in CONVERGED_STATUSES)
    point = np.where(phase.point_success & converged, FRAME_STATUS_OPTIMAL, FRAME_STATUS_NOT_CONVERGED)
    point = np.where(mviol, FRAME_STATUS_INFEASIBLE, point)
    return np.where(w > 0, np.maximum(point[left], point[right]), point[left]).astype(int)


def frame_values(phase: PhaseSolution, frame_time, values, snap: float = 0.0) -> np.ndarray:
    """``values`` on the phase's collocation points, linearly interpolated to ``frame_time``."""
    return interpolate(phase.time, values, frame_time, snap)
