"""The application layer: every multi-stage workflow of myoforce, one function each.

The command line parses arguments and calls exactly one of these; a script or the cohort batch calls
the same functions. Each workflow composes the stages below it (io, signal, model, solvers, contact,
validation, report) and writes its outputs in one documented layout (:mod:`.outputs`).

=====================  ============================================================
``run_pipeline``       ``myoforce run``: every stage on one trial, method comparison, report
``run_demo``           ``myoforce demo``: the built-in model and synthetic trial
``run_solve``          ``myoforce solve``: muscle forces from kinematics and moments files
``run_contact``        ``myoforce contact``: joint reaction loads from a forces file
``run_ik``             ``myoforce ik``
``run_id``             ``myoforce id``
``run_geometry``       ``myoforce geometry``
``run_scale``          ``myoforce scale``
``run_emg``            ``myoforce emg``
``describe_file``      ``myoforce info``
``run_report``         ``myoforce report DIR``: the report of a folder of stage outputs
=====================  ============================================================

Examples
--------
>>> from myoforce.pipeline import run_demo
>>> result = run_demo("myoforce-demo")               # doctest: +SKIP
>>> result.report_path                               # doctest: +SKIP
PosixPath('myoforce-demo/report.html')
"""

from .config import DEFAULT_METHODS, GRAVITY, RunConfig, load_config
from .contact import ContactRun, run_contact
from .emg import EnvelopeRun, run_emg
from .geometry import run_geometry
from .id import run_id
from .ik import run_ik
from .info import describe_file
from .inputs import TrialInputs, trial_inputs
from .metrics import compute_metrics
from .outputs import write_solution
from .problem import ActuatorPolicy, ProblemReport, build_problem
from .report_folder import run_report
from .results import ContactResult, MethodResult, RunResult
from .run import run_demo, run_pipeline, versions, write_outputs
from .scale import run_scale
from .solve import SolveResult, run_solve
from .stages import contact_inputs, contact_stage, dynamics_stage, geometry_stage, solve_method

__all__ = [
    "RunConfig", "load_config", "DEFAULT_METHODS", "GRAVITY",
    "run_pipeline", "run_demo", "run_solve", "run_contact", "run_ik", "run_id", "run_geometry", "run_scale",
    "run_emg", "describe_file", "run_report",
    "RunResult", "MethodResult", "ContactResult", "SolveResult", "ContactRun", "EnvelopeRun", "TrialInputs",
    "trial_inputs", "ActuatorPolicy", "ProblemReport", "build_problem", "write_solution", "write_outputs",
    "compute_metrics", "contact_inputs", "contact_stage", "dynamics_stage", "geometry_stage", "solve_method",
    "versions",
]
