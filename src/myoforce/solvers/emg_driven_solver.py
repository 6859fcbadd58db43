"""The calibrated EMG-driven model as a muscle-redundancy method: registry name ``emg-driven``.

``make_solver("emg-driven", parameters=params).solve(problem)`` runs
:meth:`myoforce.solvers.emg_driven.EMGDrivenModel.predict` on a :class:`MuscleProblem` that
carries the EMG envelopes and returns the :class:`MuscleSolution` every method returns
(docs/emg_driven.md, "The model as a solver").
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from ..data.muscles import MusculotendonGeometry
from ..errors import ChannelError
from . import _qp
from .emg_driven import CHANNEL_JOIN, EMGDrivenModel, EMGDrivenParameters, EMGDrivenTrial
from .problem import MuscleProblem
from .solution import STATUS_INFEASIBLE, STATUS_OPTIMAL, muscle_generalized_forces
from .static_optimization import _Solver, actuator_bounds, assemble_solution

__all__ = ["EMGDrivenSolver", "calibrated_parameters", "problem_trial"]


def calibrated_parameters(method: str, options: dict, known) -> EMGDrivenParameters:
    """The ``parameters`` option of a method that reads the calibrated EMG-driven model, checked
    (unknown options refused first, naming the method's options)."""
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise ValueError(f"{method}: unknown option(s) {unknown}; its options are {list(known)}")
    P = options["parameters"]
    if P is None:
        raise ValueError(f"{method}: parameters=EMGDrivenParameters is required (calibrate first: "
                         "EMGDrivenModel.fit or myoforce emg-driven calibrate)")
    if not isinstance(P, EMGDrivenParameters):
        raise TypeError(f"{method}: parameters must be EMGDrivenParameters, got {type(P).__name__}")
    return P


def problem_trial(method: str, problem: MuscleProblem, P: EMGDrivenParameters) -> EMGDrivenTrial:
    """The problem's EMG, moments and geometry as the EMG-driven model reads them.

    Raises
    ------
    ChannelError
        The problem carries no EMG.
    """
    if problem.emg is None:
        raise ChannelError(f"{method}: the problem carries no EMG (MuscleProblem.emg: the envelopes of channels "
                           f"{sorted({x for ch in P.channels for x in ch.split(CHANNEL_JOIN)})}, V, at "
                           f"{P.emg_rate:g} Hz)")
    return EMGDrivenTrial("problem", problem.emg, problem.joint_moments, problem.geometry)


class EMGDrivenSolver(_Solver):
    """The calibrated EMG-driven model as a method of the solver registry (``"emg-driven"``).

    ``solve(problem)`` predicts the muscle excitations, activations and forces of
    ``problem`` from its EMG with :meth:`EMGDrivenModel.predict` (nothing is optimized: the joint
    moments are predicted, not imposed). The problem's actuators then take what the model leaves
    of the inverse-dynamics moments (bounded least squares per frame, as in synergy
    optimization): with one unbounded reserve per coordinate (``reserve_actuators``),
    ``reserve_moments`` is exactly that remainder, ``tau - R F``. What the actuators cannot
    take is the ``constraint_violation``; a frame succeeds when its largest violation is within
    ``success_tolerance`` (status 0, else 2). The solution has the driven muscles (the
    calibrated ones, then the hybrid ones); other muscles of the problem are named in the
    message. ``objective`` per frame: Σ over the calibrated coordinates of
    ((M_model - M_ID) / max|M_ID|)², the calibration's per-frame term.

    The problem: ``emg`` the envelopes (V) of the calibrated channels, labelled by channel, at
    the calibration's EMG rate and covering the frames (see :class:`EMGDrivenTrial`);
    ``geometry`` with the driven muscles and the calibrated coordinates; ``joint_moments`` with
    those coordinates. The muscle properties are the calibrated parameters' (``problem.muscles``
    must list the driven muscles but its values are not used).

    Parameters
    ----------
    parameters : EMGDrivenParameters
        The calibrated model (required; :meth:`EMGDrivenModel.fit`, or a parameter file read by
        :func:`myoforce.pipeline.emg_driven.read_parameters`).
    success_tolerance : float, default 1.0
        N*m or N (see above).
    """

    name = "emg-driven"
    _KNOWN = ("parameters", "success_tolerance")

    def __init__(self, *, parameters: EMGDrivenParameters | None = None, success_tolerance: float = 1.0, **options):
        super().__init__(parameters=parameters, success_tolerance=success_tolerance, **options)

    def _validated(self) -> tuple[EMGDrivenParameters, float]:
        o = self._options
        P = calibrated_parameters(self.name, o, self._KNOWN)
        tol = o["success_tolerance"]
        if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not (math.isfinite(tol) and tol > 0):
            raise ValueError(f"emg-driven: success_tolerance must be a number > 0, got {tol!r}")
        return P, float(tol)

    def solve(self, problem: MuscleProblem):
        t0 = time.perf_counter()
        P, tol = self._validated()
        if not isinstance(problem, MuscleProblem):
            raise TypeError(f"solve() expects a MuscleProblem, got {type(problem).__name__}")
        trial = problem_trial(self.name, problem, P)
        pred = EMGDrivenModel.from_parameters(P).predict(trial)
        driven = pred.forces.labels
        geo = problem.geometry
        cols = [geo.muscles.index(mu) for mu in driven]
        sub = MusculotendonGeometry(geo.lengths.select(driven), geo.velocities.select(driven),
                                    np.asarray(geo.moment_arms)[:, cols, :], geo.coordinates,
                                    None if geo.flagged is None else geo.flagged[:, cols])
        prep = dataclasses.replace(problem, geometry=sub, emg=None).prepare()
        forces = np.asarray(pred.forces.values)
        rest = prep.tau - muscle_generalized_forces(prep.moment_arms, forces)
        n_f = prep.n_frames
        if prep.n_actuators:  # the actuators take what the model leaves
            fopt = np.array([a.optimal_force for a in prep.actuators], dtype=float)
            S = np.broadcast_to((prep.actuator_map * fopt[:, None]).T, (n_f,) + prep.actuator_map.T.shape)
            lo, hi = actuator_bounds(prep)
            controls = _qp.least_squares_in_box(S, rest, lo, hi)
            rest = rest - np.einsum("fca,fa->fc", S, controls)
        else:
            controls = np.zeros((n_f, 0))
        err = np.max(np.abs(rest), axis=1) if rest.size else np.zeros(n_f)
        finite = np.all(np.isfinite(forces), axis=1) & np.all(np.isfinite(pred.activations.values), axis=1)
        status = np.where((err <= tol) & finite, STATUS_OPTIMAL, STATUS_INFEASIBLE)
        M = np.column_stack([pred.model_moment(c) for c in P.coordinates])
        M_id = np.column_stack([pred.id_moment(c) for c in P.coordinates])
        peak = np.max(np.abs(M_id), axis=0)
        objective = np.sum(((M - M_id) / np.where(peak > 0, peak, 1.0)) ** 2, axis=1)
        undriven = tuple(mu for mu in geo.muscles if mu not in driven)
        n_h = len(P.unmeasured.get("names", ()))
        note = (f"EMG-driven model: {len(driven) - n_h} EMG-driven muscles"
                + (f" and {n_h} from static optimization (hybrid)" if n_h else "")
                + f" calibrated on {', '.join(P.coordinates)}; joint moments predicted from EMG, not imposed")
        if undriven:
            note += (f"; {len(undriven)} muscles of the problem have no calibrated parameters and are not in the "
                     f"solution: {', '.join(undriven[:8])}{' ...' if len(undriven) > 8 else ''}")
        t1 = time.perf_counter()
        return assemble_solution(
            prep, solver="emg-driven", options=self.get_params(), forces=forces,
            activations=np.asarray(pred.activations.values), excitations=np.asarray(pred.excitations.values),
            controls=controls, status=status, objective=objective,
            timing={"solve": t1 - t0, "total": time.perf_counter() - t0}, extra_message=note,
            details={"model_moments": pred.moments, "undriven_muscles": undriven})
