"""Muscle-redundancy solvers: one problem type, one solution type, a registry of methods.

>>> solver = make_solver("so-II")                 # or StaticOptimization(criterion="relative_force")
>>> solution = solver.solve(problem)              # doctest: +SKIP
"""

from .actuators import CoordinateActuatorSpec, model_coordinate_actuators, read_actuators_xml, reserve_actuators
from .emg_driven import (
    CalibrationReport,
    EMGDrivenModel,
    EMGDrivenParameters,
    EMGDrivenPrediction,
    EMGDrivenTrial,
)
from .emg_assisted import EMGAssisted
from .emg_driven_solver import EMGDrivenSolver
from .physiological import PhysiologicalPHY1, PhysiologicalPHY2, PhysiologicalPHY3
from .problem import MuscleProblem
from .registry import SOLVERS, available_methods, make_solver
from .solution import MuscleSolution
from .static_optimization import StaticOptimization
from .static_optimization_opensim import OpenSimStaticOptimization
from .synergy import SynergyOptimization

__all__ = [
    "MuscleProblem", "MuscleSolution", "StaticOptimization", "OpenSimStaticOptimization",
    "PhysiologicalPHY1", "PhysiologicalPHY2", "PhysiologicalPHY3", "SynergyOptimization",
    "CoordinateActuatorSpec", "read_actuators_xml", "reserve_actuators", "model_coordinate_actuators",
    "SOLVERS", "make_solver", "available_methods",
    # the estimator (fit on calibration trials, then predict) and its registry face ("emg-driven")
    "EMGDrivenModel", "EMGDrivenSolver", "EMGAssisted", "EMGDrivenTrial", "EMGDrivenParameters", "EMGDrivenPrediction",
    "CalibrationReport",
]
