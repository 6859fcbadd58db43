"""EMG-assisted (hybrid) static optimization: registry name ``emg-assisted``.

The calibrated EMG-driven model (:class:`~myoforce.solvers.emg_driven.EMGDrivenModel`) predicts the
activations ``â`` of the muscles it drives from their EMG; a static optimization of every muscle of
the problem then stays as close to them as the inverse-dynamics moments allow, frame by frame
(the hybrid mode of CEINMS: Sartori et al. 2014, Pizzolato et al. 2015):

    minimize   w_emg Σ_{i ∈ EMG} (a_i - â_i)²  +  Σ_i a_i²  +  w_τ Σ_k (τ_res,k / s_k)²
    subject to Σ_i r_ki F_i(a_i) + τ_res,k = τ_ID,k   (every tracked coordinate k),   0 ≤ a_i ≤ 1

* ``EMG``: the muscles the calibrated model drives from EMG (its hybrid muscles, if any, are not
  among them); the other muscles of the problem (no EMG) get their activation from the
  optimization alone.
* ``F_i(a)``: the calibrated strength for the EMG muscles -- the EMG-driven model's improved Hill
  force with its calibrated damping, l_opt(a) factor and optimal fibre / tendon slack length scales,
  linearized in ``a`` at ``â`` (exact at ``a = â``; central difference, step 1e-4; ``a`` bounded
  below where that tangent would give a negative force); for the others
  OpenSim's rigid-tendon strength of the model's muscle class
  (:func:`myoforce.muscle.rigid_tendon_strength.rigid_tendon_forces`, ``a F_0 + F_passive``).
* ``τ_res``: the problem's actuators (reserves, residuals): the inverse-dynamics moment error of
  the muscles, each weighted ``w_τ (F_opt / s_k)²`` with ``s_k = max(1, max_t |τ_ID,k|)`` (N*m or
  N) the coordinate's peak, so ``w_τ`` weighs the moment error in units of the coordinate's peak
  against one fully active muscle.

The two weights are the method's only settings; the defaults are those chosen by
leave-one-trial-out cross-validation on the GC5 calibration trials (docs/emg_driven.md,
"EMG-assisted method"). Per frame the problem is a separable convex QP (the two quadratic terms of
an EMG muscle combine into one centred on ``w_emg â / (w_emg + 1)``), solved by the batched dual
method of the static-optimization family.

References
----------
Sartori M, Farina D, Lloyd DG (2014) Hybrid neuromusculoskeletal modeling to best track joint
moments using a balance between muscle excitations derived from electromyograms and optimization.
J Biomech 47(15):3613-3621.
Pizzolato C et al. (2015) CEINMS: a toolbox to investigate the influence of different neural
control solutions on the prediction of muscle excitation and joint moments during dynamic motor
tasks. J Biomech 48(14):3929-3936.
"""

from __future__ import annotations

import dataclasses
import math
import time as _time

import numpy as np

from ..errors import ChannelError
from . import _qp
from .emg_driven import EMGDrivenModel, EMGDrivenParameters
from .emg_driven_solver import calibrated_parameters, problem_trial
from .problem import MuscleProblem
from .static_optimization import _Solver, actuator_bounds, assemble_solution, build_system, solve_box_qp

__all__ = ["EMGAssisted", "DEFAULT_EMG_WEIGHT", "DEFAULT_MOMENT_WEIGHT"]

#: w_emg and w_τ chosen by cross-validation (docs/emg_driven.md, "EMG-assisted method").
DEFAULT_EMG_WEIGHT = 1.0
DEFAULT_MOMENT_WEIGHT = 1000.0
_STEP = 1e-4  # activation step of the central difference dF/da


def _weight(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value >= 0):
        raise ValueError(f"emg-assisted: {name} must be a finite number >= 0, got {value!r}")
    return float(value)


class EMGAssisted(_Solver):
    """EMG-assisted static optimization (``"emg-assisted"``), see the module docstring.

    Parameters
    ----------
    parameters : EMGDrivenParameters
        The calibrated EMG-driven model (required).
    emg_weight : float, default :data:`DEFAULT_EMG_WEIGHT`
        w_emg, relative to the effort Σ a².
    moment_weight : float, default :data:`DEFAULT_MOMENT_WEIGHT`
        w_τ, relative to the effort.
    tolerance : float, default 1e-8
    max_iterations : int, default 100

    The problem: as for ``emg-driven`` (``emg`` the envelopes, V, of the calibrated channels at the
    calibration's EMG rate covering the frames; geometry of every muscle to solve for) plus the
    muscles' parameters (``problem.muscles``: class and constants of the muscles without EMG) and
    its actuators (without actuators the moments are imposed exactly, as in static optimization).
    """

    name = "emg-assisted"
    _KNOWN = ("parameters", "emg_weight", "moment_weight", "tolerance", "max_iterations")

    def __init__(self, *, parameters: EMGDrivenParameters | None = None, emg_weight: float = DEFAULT_EMG_WEIGHT,
                 moment_weight: float = DEFAULT_MOMENT_WEIGHT, tolerance: float = 1e-8, max_iterations: int = 100,
                 **options):
        super().__init__(parameters=parameters, emg_weight=emg_weight, moment_weight=moment_weight,
                         tolerance=tolerance, max_iterations=max_iterations, **options)

    def _validated(self):
        o = self._options
        P = calibrated_parameters(self.name, o, self._KNOWN)
        return P, _weight("emg_weight", o["emg_weight"]), _weight("moment_weight", o["moment_weight"])

    def emg_activations(self, problem: MuscleProblem):
        """(muscles, â (n_frames, n), F̂ (n_frames, n) N, dF/da (n_frames, n) N) of the EMG muscles
        of ``problem`` predicted by the calibrated model on the problem's EMG."""
        P, _we, _wt = self._validated()
        model = EMGDrivenModel.from_parameters(dataclasses.replace(P, unmeasured={}))
        pred = model.predict(problem_trial(self.name, problem, P))
        names = list(P.muscles)
        a = np.asarray(pred.activations.select(names).values, dtype=float)
        geo = problem.geometry
        lmt, vmt = np.asarray(geo.lengths.select(names).values), np.asarray(geo.velocities.select(names).values)
        hi, lo = np.minimum(a + _STEP, 1.0), np.maximum(a - _STEP, 0.0)
        slope = (model.muscle_forces(hi, lmt, vmt) - model.muscle_forces(lo, lmt, vmt)) / (hi - lo)
        return names, a, np.asarray(pred.forces.select(names).values, dtype=float), slope

    @_qp.single_threaded_blas()
    def solve(self, problem: MuscleProblem):
        from ..muscle.rigid_tendon_strength import rigid_tendon_forces

        t0 = _time.perf_counter()
        P, w_emg, w_tau = self._validated()
        if not isinstance(problem, MuscleProblem):
            raise TypeError(f"solve() expects a MuscleProblem, got {type(problem).__name__}")
        emg_names, a_hat, f_hat, slope = self.emg_activations(problem)
        prep = dataclasses.replace(problem, emg=None).prepare()
        names = list(prep.muscles.names)
        missing = [m for m in emg_names if m not in names]
        if missing:
            raise ChannelError(f"emg-assisted: calibrated muscles {missing} are not muscles of the problem")
        n_f, n_m, n_a = prep.n_frames, prep.n_muscles, prep.n_actuators
        active, passive = rigid_tendon_forces(prep.muscles, prep.lengths, prep.velocities)
        k = np.array(active, dtype=float)       # dF/da, N
        f0 = np.array(passive, dtype=float)     # F at a = 0 (affine model), N
        centre = np.zeros((n_f, n_m))
        weight = np.ones(n_m)
        target = np.full((n_f, n_m), np.nan)
        for j, m in enumerate(emg_names):
            i = names.index(m)
            k[:, i] = slope[:, j]
            f0[:, i] = f_hat[:, j] - slope[:, j] * a_hat[:, j]
            target[:, i] = a_hat[:, j]
            weight[i] = w_emg + 1.0
            centre[:, i] = w_emg * a_hat[:, j] / (w_emg + 1.0)
        scale = np.maximum(np.max(np.abs(prep.tau), axis=0), 1.0) if prep.tau.size else np.ones(0)
        # variables y = a - centre (muscles), c (actuators): R.(k y) + S c = tau - R.(f0 + k centre)
        A, b = build_system(prep, k, f0 + k * centre)
        fopt = np.array([a.optimal_force for a in prep.actuators], dtype=float)
        # each actuator's generalized force in units of its coordinate's peak moment
        coord_scale = np.array([scale[prep.coordinates.index(a.coordinate)] if a.coordinate in prep.coordinates
                                else 1.0 for a in prep.actuators])
        w_act = w_tau * (fopt / coord_scale) ** 2
        alo, ahi = actuator_bounds(prep)
        if n_a and not np.all(w_act > 0):
            raise ValueError("emg-assisted: moment_weight must be > 0 when the problem has actuators")
        w = np.concatenate([weight, w_act])
        # the tangent of an EMG muscle's strength may cross zero below â: no activation whose linear
        # force would be negative (a muscle does not push)
        a_min = np.where((f0 < 0) & (k > 0), np.clip(-f0 / np.where(k > 0, k, 1.0), 0.0, 1.0), 0.0)
        lo = np.concatenate([a_min - centre, np.broadcast_to(alo, (n_f, n_a))], axis=1)
        hi = np.concatenate([np.broadcast_to(1.0 - centre, (n_f, n_m)), np.broadcast_to(ahi, (n_f, n_a))], axis=1)
        t1 = _time.perf_counter()
        x, status, _ = solve_box_qp(A, b, w, lo, hi, 2.0, tol=float(self._options["tolerance"]),
                                    max_iter=int(self._options["max_iterations"]))
        t2 = _time.perf_counter()
        act = np.clip(x[:, :n_m] + centre, a_min, 1.0)
        forces = f0 + k * act
        controls = x[:, n_m:]
        has = ~np.isnan(target)
        dev = np.where(has, act - np.nan_to_num(target), 0.0)
        reserve_gf = (controls * fopt[None, :]) @ prep.actuator_map if n_a else np.zeros_like(prep.tau)
        objective = (w_emg * np.sum(dev ** 2, axis=1) + np.sum(act ** 2, axis=1)
                     + w_tau * np.sum((reserve_gf / scale) ** 2, axis=1))
        note = (f"EMG-assisted: {len(emg_names)} muscles near their calibrated EMG-driven activations "
                f"(w_emg {w_emg:g}), {n_m - len(emg_names)} from the optimization; moment error weight w_tau "
                f"{w_tau:g}")
        return assemble_solution(
            prep, solver="emg-assisted", options=self.get_params(), forces=forces, activations=act,
            controls=controls, status=status, objective=objective,
            timing={"setup": t1 - t0, "solve": t2 - t1, "total": _time.perf_counter() - t0}, extra_message=note,
            details={"emg_muscles": tuple(emg_names), "emg_driven_activations": a_hat})
