"""Method names (as used by ``myoforce solve --method``) -> solver factories."""

from __future__ import annotations

import importlib
from typing import Callable

from ..errors import SolverError

__all__ = ["SOLVERS", "make_solver", "available_methods", "NEEDS_CALIBRATION"]


def _so(criterion: str, name: str):
    def make(**options):
        from .static_optimization import StaticOptimization

        return StaticOptimization(criterion=criterion, name=name, **options)

    return make


def _opensim(**options):
    from .static_optimization_opensim import OpenSimStaticOptimization

    return OpenSimStaticOptimization(**options)


def _phy(variant: int):
    def make(**options):
        from . import physiological

        cls = {1: physiological.PhysiologicalPHY1,
               2: physiological.PhysiologicalPHY2, 3: physiological.PhysiologicalPHY3}[variant]
        if cls is None:
            raise SolverError(f"phy{variant} is not implemented yet")
        return cls(**options)

    return make


def _synergy(**options):
    from .synergy import SynergyOptimization

    return SynergyOptimization(**options)


def _by_path(target: str, **preset):
    """A factory for the class at ``"package.module:Class"``, imported on first use.

    Methods of later stages (``myoforce.optimal_control``) are registered this way, like entry
    points, so that ``solvers`` never imports them (docs/architecture.md).
    """

    def make(**options):
        module, _, attr = target.partition(":")
        cls = getattr(importlib.import_module(module), attr)
        return cls(**{**preset, **options})

    return make


def _emg_driven(**options):
    from .emg_driven_solver import EMGDrivenSolver

    return EMGDrivenSolver(**options)


def _emg_assisted(**options):
    from .emg_assisted import EMGAssisted

    return EMGAssisted(**options)


#: registry name -> factory taking the solver's keyword options
SOLVERS: dict[str, Callable] = {
    "so-I": _so("force", "so-I"),
    "so-II": _so("relative_force", "so-II"),
    "so-III": _so("stress", "so-III"),
    "so-IV": _so("minmax", "so-IV"),
    "so-opensim": _opensim,
    "phy1": _phy(1),
    "phy2": _phy(2),
    "phy3": _phy(3),
    "synergy": _synergy,
    "emg-driven": _emg_driven,  # needs parameters= (a calibrated EMGDrivenModel) and problem.emg
    "emg-assisted": _emg_assisted,  # the same inputs; static optimization near the EMG-driven activations
    # whole-trial optimal control (issue 14): MocoInverse's problem, without and with EMG tracking
    "dynamic-inverse": _by_path("myoforce.optimal_control.dynamic_inverse:DynamicInverse", name="dynamic-inverse"),
    "dynamic-inverse-emg": _by_path("myoforce.optimal_control.dynamic_inverse:DynamicInverse",
                                    name="dynamic-inverse-emg", emg_tracking=True),
}


#: Methods that need ``parameters=`` (an EMG-driven model calibrated on the subject's trials): a run
#: without a calibration (the demo) leaves them out.
NEEDS_CALIBRATION = ("emg-driven", "emg-assisted")


def available_methods() -> tuple[str, ...]:
    """Names of the methods that can be built (registered and implemented)."""
    out = []
    for name in SOLVERS:
        try:
            make_solver(name)
        except SolverError:
            continue
        out.append(name)
    return tuple(out)


def make_solver(method: str, **options):
    """The solver registered as ``method`` with keyword ``options`` (stored, not validated).

    Raises
    ------
    ValueError
        Unknown method name.
    SolverError
        A registered method that is not implemented yet.
    """
    if method not in SOLVERS:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(SOLVERS)}")
    return SOLVERS[method](**options)
