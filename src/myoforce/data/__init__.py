"""Data containers passed between the stages (DESIGN.md §3)."""

from .events import FOOT_OFF, FOOT_STRIKE, Events
from .kinematics import JointMoments, Kinematics
from .limits import check_rate, check_time_grid, check_values
from .muscles import MuscleParameters, MusculotendonGeometry
from .timeseries import TimeSeries
from .trial import ForcePlate, ProvenanceStep, Subject, Trial

__all__ = [
    "TimeSeries", "Trial", "ForcePlate", "Subject", "ProvenanceStep", "Events",
    "FOOT_STRIKE", "FOOT_OFF", "Kinematics", "JointMoments", "MuscleParameters",
    "MusculotendonGeometry", "check_time_grid", "check_rate", "check_values",
]
