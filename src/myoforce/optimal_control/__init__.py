"""Optimal control on CasADi + IPOPT: whole-trial problems by direct collocation.

Muscle redundancy with activation and tendon dynamics (the MocoInverse problem, with or without EMG
tracking), musculotendon parameter calibration, and full-dynamics tracking and predictive gait.
Every CasADi computation runs through :func:`myoforce.backends.call_with_casadi` (OpenSim and
CasADi cannot share a process, docs/decisions.md); every muscle curve comes from
:mod:`myoforce.muscle`.
"""

# --- full-dynamics layer (issue 16 phase 1: skeletal model, polynomial geometry, torque-driven tracking)
from .muscle_geometry import evaluate_polynomial_geometry, geometry_functions, polynomial_lengths
from .skeletal import (
    ExternalLoad,
    SkeletalModel,
    build_skeletal_model,
    evaluate_forward_dynamics,
    evaluate_inverse_dynamics,
    evaluate_mass_matrix,
    evaluate_points,
)
from .tracking import TrackingData, TrackingOptions, TrackingSolution, solve_tracking, tracking_data, tracking_metrics

__all__ = [
    "ExternalLoad", "SkeletalModel", "build_skeletal_model", "evaluate_inverse_dynamics", "evaluate_points",
    "evaluate_mass_matrix", "evaluate_forward_dynamics", "polynomial_lengths", "geometry_functions",
    "evaluate_polynomial_geometry", "TrackingData", "TrackingOptions", "TrackingSolution", "tracking_data",
    "solve_tracking", "tracking_metrics",
]
# --- end of the full-dynamics layer

# --- muscle redundancy by direct collocation (issue 14): problem, transcription, solution, methods
from .dynamic_inverse import DynamicInverse
from .mesh import Mesh, mesh_from_frames, mesh_from_interval
from .nlp import solve_ocp
from .problem import (ActuatorSet, CostWeights, InitialGuess, IpoptSettings, MuscleRedundancyOCP, ParameterSpec,
                      PhaseData)
from .solution import OptimalControlSolution, PhaseSolution, build_solution

__all__ += [
    "DynamicInverse", "Mesh", "mesh_from_frames", "mesh_from_interval", "solve_ocp", "ActuatorSet", "CostWeights",
    "InitialGuess", "IpoptSettings", "MuscleRedundancyOCP", "ParameterSpec", "PhaseData",
    "OptimalControlSolution", "PhaseSolution", "build_solution",
]
from .calibration import (CalibrationResult, CalibrationSettings, CalibrationTrial, TrackingResult,
                          calibrate_musculotendon, track_trials)

__all__ += ["CalibrationSettings", "CalibrationTrial", "CalibrationResult", "TrackingResult",
            "calibrate_musculotendon", "track_trials"]
# --- end of the muscle-redundancy block
