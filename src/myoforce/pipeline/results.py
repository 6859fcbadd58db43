"""What ``myoforce run`` makes: one result per method and one for the whole run."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from ..data import Events, JointMoments, Kinematics, MusculotendonGeometry, ProvenanceStep, TimeSeries
from .config import RunConfig

__all__ = ["MethodResult", "ContactResult", "RunResult"]


@dataclass(frozen=True, eq=False)
class ContactResult:
    """Joint contact forces of one method, or why there are none.

    ``status`` is ``"ok"`` or ``"failed"``; ``contact`` is the
    :class:`~myoforce.contact.ContactForces` when ok (its ``loads`` have OpenSim JointReaction columns:
    N, N*m, m).
    """

    status: str
    message: str
    contact: Any = None
    body_weight: float | None = None

    @property
    def forces(self) -> TimeSeries | None:
        """The loads table (None when failed)."""
        return None if self.contact is None else self.contact.loads


@dataclass(frozen=True, eq=False)
class MethodResult:
    """One method's outcome: a solution, or the reason it failed.

    Attributes
    ----------
    method : str
    status : {"ok", "partial", "failed"}
        ``partial``: a solution with some frames not converged (marked in ``solution.success``).
    message : str
    seconds : float, s
        Wall-clock time of building and solving (``solver.solve``).
    solution : MuscleSolution or None
    contact : ContactResult or None
    """

    method: str
    status: str
    message: str
    seconds: float
    solution: Any = None
    contact: ContactResult | None = None


@dataclass(frozen=True, eq=False)
class RunResult:
    """Everything :func:`~myoforce.pipeline.run_pipeline` made (arrays in SI units).

    ``legs``: the model's legs (``"Right"``/``"Left"``); ``peak_grf``: peak resultant ground reaction
    force (N); ``partial_body``: why the pelvis residuals say nothing (a partial-body model), or None.
    """

    config: RunConfig
    model_path: str
    trial_source: str
    events: Events
    kinematics: Kinematics
    joint_moments: JointMoments
    geometry: MusculotendonGeometry
    emg: TimeSeries | None
    emg_mapping: Mapping[str, tuple[str, ...]]
    methods: tuple[MethodResult, ...]
    reference_contact: TimeSeries | None
    body_weight: float
    metrics: Mapping[str, Any]
    provenance: tuple[ProvenanceStep, ...]
    stage_seconds: Mapping[str, float]
    notes: tuple[str, ...] = ()
    out: Path | None = None
    legs: tuple[str, ...] = ()
    peak_grf: float | None = None
    partial_body: str | None = None

    @property
    def report_path(self) -> Path | None:
        return None if self.out is None else self.out / "report.html"
