"""Joint reaction (contact) loads from muscle forces, kinematics and external loads.

For every frame the model is put in the state (q, u) of the kinematics, every actuator's force is
overridden by the given value (muscles, and reserve/residual actuators), the external loads are
applied, and OpenSim's multibody engine is realized to the acceleration stage. The reaction of
each joint is then OpenSim's ``Joint::calcReactionOnChildExpressedInGround`` (or ``...OnParent...``),
i.e. Simbody's mobilizer reaction force: the load the joint transmits, at the origin of the joint's
child (parent) frame, from all applied forces, gravity and the inertia of the bodies. This is what
OpenSim 4.6's ``JointReaction`` analysis does (``JointReaction::record``), column for column.
In a model with constraints (Rajagopal's patellofemoral coupler) the coordinates are first
assembled (``Model::assemble``: dependent coordinates moved to satisfy the constraints), as
AnalyzeTool does; the speeds are used as given (a warning reports velocity-constraint errors).

Accelerations
-------------
``accelerations="forward"`` (default, OpenSim's choice): the accelerations are those the applied
forces produce (forward dynamics at the given q, u). Reactions are then consistent with the
applied forces: the moment about a free axis of a joint is zero. Where the muscle forces do not
reproduce the inverse-dynamics moments exactly (a reserve or residual not given, a solver
tolerance, different kinematics), the bodies accelerate differently from the measured motion.

``accelerations="kinematic"``: the accelerations of the kinematics are imposed. The generalized
forces that the applied forces leave unbalanced (OpenSim's ``InverseDynamicsSolver`` with the
muscles overridden) are added as coordinate actuators, so forward dynamics reproduces the
kinematic accelerations; those added generalized forces are returned in
``ContactForces.unbalanced``. With muscle forces that balance inverse dynamics exactly (a
successful static optimization with its reserves and residuals) both choices agree.

References
----------
Delp SL et al. (2007) OpenSim: open-source software to create and analyze dynamic simulations of
movement. IEEE Trans Biomed Eng 54(11):1940-1950.
Steele KM, DeMers MS, Schwartz MH, Delp SL (2012) Compressive tibiofemoral force during crouch
gait. Gait Posture 35(4):556-560 (the JointReaction analysis).
Sherman MA, Seth A, Delp SL (2011) Simbody: multibody dynamics for biomedical research. Procedia
IUTAM 2:241-261 (mobilizer reaction forces).
"""

from __future__ import annotations

import math
import re
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Sequence

import numpy as np

from ..backends import import_opensim
from ..data.kinematics import Kinematics
from ..data.timeseries import TimeSeries
from ..data.trial import ProvenanceStep
from ..data.limits import check_kinematics, check_series, check_values
from ..errors import ChannelError, DataQualityWarning, InputDataError, InputFileError, ModelError
from ..model.external_loads import prepare_external_loads
from ..model.id import mobility_order
from ..model.osim import OsimModel, as_model, check_opensim_xml, opensim_message, quiet_opensim
from .frames import (
    LOAD_COMPONENTS,
    LOAD_UNITS,
    JointDescription,
    check_frame,
    describe_joints,
    label_root,
    on_and_in,
    resolve_joints,
)

__all__ = ["ContactForces", "joint_reaction_forces", "read_forces", "STANDARD_GRAVITY"]

#: Standard acceleration of gravity (m/s^2), used only when a model has zero gravity.
STANDARD_GRAVITY = 9.80665

#: Columns of an OpenSim StaticOptimization force file that record the applied external loads
#: (``<body>_<ExternalForce>_Fx`` ... ``_Tz``, ``_px``): ignored, the loads come from
#: ``external_loads``.
_EXTERNAL_RECORD = re.compile(r"_(F|T|p)[xyz]$")
_RESERVE = re.compile(r"^(.+)_reserve$")
_TIME_TOL = 1e-6  # s; files write times to ~1e-6 s or better
_UERR_TOL = 1e-6  # velocity-constraint error (rad/s, m/s) above which the speeds are reported as inconsistent


@dataclass(frozen=True, eq=False)
class ContactForces:
    """Joint reaction loads over time, one 9-column group per joint.

    Attributes
    ----------
    loads : TimeSeries of shape (n_frames, 9 * n_joints)
        Columns ``<joint>_on_<body>_in_<frame>_fx, _fy, _fz`` (N), ``_mx, _my, _mz`` (N*m, about the
        point p) and ``_px, _py, _pz`` (m, the joint-frame origin in ``<frame>``), named and ordered
        exactly as OpenSim's JointReaction writes them.
    joints : tuple of str
    bodies : tuple of str
        Per joint, the body the load acts on.
    frames : tuple of str
        Per joint, the body (or ``ground``) the load is expressed in.
    frame : {"child", "parent", "ground"}
        The choice that produced ``bodies``/``frames`` (:mod:`myoforce.contact.frames`).
    body_weight : float, N
        Used by :meth:`in_body_weight`.
    accelerations : {"forward", "kinematic"}
    unbalanced : TimeSeries or None
        ``accelerations="kinematic"`` only: per coordinate, the generalized force (N*m or N) added to
        make forward dynamics follow the kinematics.
    provenance : tuple of ProvenanceStep
    """

    loads: TimeSeries
    joints: tuple[str, ...]
    bodies: tuple[str, ...]
    frames: tuple[str, ...]
    frame: str
    body_weight: float
    accelerations: str = "forward"
    unbalanced: TimeSeries | None = None
    provenance: tuple[ProvenanceStep, ...] = ()

    def __post_init__(self):
        for name in ("joints", "bodies", "frames", "provenance"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        if not (len(self.joints) == len(self.bodies) == len(self.frames)):
            raise ValueError("joints, bodies and frames must have one entry per joint")
        if self.loads.n_channels != 9 * len(self.joints):
            raise ValueError(f"loads has {self.loads.n_channels} columns, expected 9 per joint "
                             f"({9 * len(self.joints)})")
        bw = self.body_weight
        if isinstance(bw, bool) or not (isinstance(bw, (int, float)) and math.isfinite(bw) and bw > 0):
            raise ValueError(f"body_weight must be a finite number > 0 (N), got {self.body_weight!r}")

    @property
    def time(self) -> np.ndarray:
        return self.loads.time

    @property
    def n_frames(self) -> int:
        return self.loads.n_frames

    def label_root(self, joint: str) -> str:
        """``<joint>_on_<body>_in_<frame>`` of ``joint``."""
        i = self._index(joint)
        return f"{joint}_on_{self.bodies[i]}_in_{self.frames[i]}"

    def _index(self, joint: str) -> int:
        try:
            return self.joints.index(joint)
        except ValueError:
            raise ChannelError(f"joint {joint!r} not in these contact forces "
                               f"(joints: {', '.join(self.joints)})") from None

    def _triplet(self, joint: str, kind: str) -> np.ndarray:
        root = self.label_root(joint)
        return self.loads.select([f"{root}_{kind}{a}" for a in "xyz"]).values

    def force(self, joint: str) -> np.ndarray:
        """Force on the body, shape (n_frames, 3), N, in the joint's frame."""
        return self._triplet(joint, "f")

    def moment(self, joint: str) -> np.ndarray:
        """Moment about the joint-frame origin, shape (n_frames, 3), N*m."""
        return self._triplet(joint, "m")

    def point(self, joint: str) -> np.ndarray:
        """Joint-frame origin (point of application), shape (n_frames, 3), m."""
        return self._triplet(joint, "p")

    def magnitude(self, joint: str) -> np.ndarray:
        """Resultant force magnitude, shape (n_frames,), N."""
        return np.linalg.norm(self.force(joint), axis=1)

    @property
    def resultants(self) -> dict[str, np.ndarray]:
        """Resultant force magnitude (N, shape (n_frames,)) of every joint, keyed by
        ``<joint>_on_<body>_in_<frame>`` (:meth:`label_root`)."""
        return {self.label_root(j): self.magnitude(j) for j in self.joints}

    def in_body_weight(self) -> TimeSeries:
        """Force columns (``_fx``, ``_fy``, ``_fz``) in percent of body weight (unit ``%BW``)."""
        labels = [lab for lab in self.loads.labels if lab[-3:] in ("_fx", "_fy", "_fz")]
        ts = self.loads.select(labels)
        return ts.with_values(ts.values * (100.0 / self.body_weight), units="%BW",
                              name="joint_reaction_loads_percent_bw")


# ----------------------------------------------------------------------------- inputs
def read_forces(path) -> TimeSeries:
    """Actuator forces from an OpenSim forces ``.sto`` (StaticOptimization ``_force.sto``, CMC
    ``Actuation_force.sto``, or ``myoforce solve``'s ``forces.sto``): N or N*m, nothing converted.

    Raises
    ------
    InputFileError
        The reader's checks (:func:`myoforce.io.sto.read_sto`), and a NaN anywhere: a force must
        be given for every actuator at every frame (docs/robustness.md)."""
    from ..io.sto import read_sto

    ts = read_sto(path, rotational=())
    check_values(ts.values, ts.labels, ts.units, path, time=ts.time, allow_nan=False)
    return ts


@dataclass(frozen=True)
class _Forces:
    time: np.ndarray
    by_actuator: dict          # actuator name -> (n,) array
    generalized: dict          # coordinate -> (n,) array (reserves as generalized forces)
    ignored: tuple
    source: str


def _is_solution(obj) -> bool:
    return all(hasattr(obj, a) for a in ("forces", "reserve_moments", "activations"))


def _coerce_forces(forces, actuator_names: Sequence[str], coordinate_names: Sequence[str],
                   model_name: str, have_actuators_xml: bool) -> _Forces:
    if _is_solution(forces):
        if have_actuators_xml:
            raise ValueError("actuators= is for a forces table or file whose reserve/residual columns name "
                             "OpenSim actuators; a MuscleSolution carries its reserves as reserve_moments "
                             "(generalized forces), which are applied directly")
        ts = forces.forces
        res = forces.reserve_moments
        by = {lab: np.asarray(ts.values[:, j], dtype=float) for j, lab in enumerate(ts.labels)}
        unknown = sorted(set(by) - set(actuator_names))
        if unknown:
            raise ChannelError(f"MuscleSolution forces for muscles that model {model_name!r} lacks: {unknown}")
        gen = {}
        if res is not None and res.n_channels:
            bad = sorted(set(res.labels) - set(coordinate_names))
            if bad:
                raise ChannelError(f"MuscleSolution reserve_moments for coordinates that model {model_name!r} "
                                   f"lacks: {bad}")
            if res.n_frames != ts.n_frames or not np.allclose(res.time, ts.time, atol=_TIME_TOL, rtol=0):
                raise ValueError("MuscleSolution forces and reserve_moments have different time grids")
            gen = {lab: np.asarray(res.values[:, j], dtype=float) for j, lab in enumerate(res.labels)}
        return _Forces(np.asarray(ts.time, dtype=float), by, gen, (), f"MuscleSolution {getattr(forces, 'solver', '')}")
    if isinstance(forces, (str, Path)):
        ts, source = read_forces(forces), str(forces)
    elif isinstance(forces, TimeSeries):
        ts, source = forces, forces.name or "forces TimeSeries"
    else:
        raise TypeError(f"forces must be a MuscleSolution, a TimeSeries of actuator forces or a forces .sto path, "
                        f"got {type(forces).__name__}")
    if ts.is_vector:
        raise ValueError(f"forces {source!r} must hold one scalar force per actuator, got vector channels")
    acts, coords = set(actuator_names), set(coordinate_names)
    by, gen, ignored, unknown = {}, {}, [], []
    for j, lab in enumerate(ts.labels):
        col = np.asarray(ts.values[:, j], dtype=float)
        m = _RESERVE.match(lab)
        if lab in acts:
            by[lab] = col
        elif m and m.group(1) in coords:
            gen[m.group(1)] = col
        elif _EXTERNAL_RECORD.search(lab):
            ignored.append(lab)
        else:
            unknown.append(lab)
    if unknown:
        hint = "" if have_actuators_xml else (
            "; reserve/residual actuators (e.g. FX ... MZ) need actuators= (their OpenSim XML)")
        raise ChannelError(f"forces {source!r}: columns {unknown} are not actuators of model {model_name!r}"
                           f"{hint}")
    return _Forces(np.asarray(ts.time, dtype=float), by, gen, tuple(ignored), source)


def _coerce_kinematics(kinematics, model: OsimModel) -> Kinematics:
    if isinstance(kinematics, Kinematics):
        return kinematics
    if isinstance(kinematics, (str, Path)):
        from ..model.id import read_kinematics

        return read_kinematics(kinematics, model)
    raise TypeError(f"kinematics must be Kinematics or a coordinates .mot/.sto path, got {type(kinematics).__name__}")


def _check_covers(name: str, span: tuple[float, float], time: np.ndarray, source: str = "",
                  kin_name: str = "kinematics") -> None:
    t0, t1 = float(time[0]), float(time[-1])
    if span[0] > t0 + _TIME_TOL or span[1] < t1 - _TIME_TOL:
        raise InputDataError(f"{name} span {span[0]:.6g}-{span[1]:.6g} s ({source}) but the kinematics span "
                             f"{t0:.6g}-{t1:.6g} s ({kin_name}); {name} must cover every kinematics frame")


def _check_inputs(kin: Kinematics, forces, external_loads, grf, actuators) -> None:
    """The entry checks of :func:`joint_reaction_forces` (docs/robustness.md): the kinematics and
    an in-memory forces table hold a sane time grid and no NaN, a GRF table a sane grid and no
    infinite or implausible value (its NaN: :func:`myoforce.model.external_loads.prepare_external_loads`),
    and every XML file handed to OpenSim passes :func:`myoforce.model.osim.check_opensim_xml`."""
    check_kinematics(kin)
    if isinstance(forces, TimeSeries):
        check_series(forces, forces.name or "forces TimeSeries", what="column")
    for loads in (external_loads, grf):
        if isinstance(loads, TimeSeries):
            check_series(loads, loads.name or "GRF TimeSeries", allow_nan=True, what="column")
    if isinstance(external_loads, (str, Path)) and Path(external_loads).suffix.lower() == ".xml":
        check_opensim_xml(external_loads, "ExternalLoads XML")
    if actuators is not None:
        _check_actuator_names(check_opensim_xml(actuators, "actuators XML (ForceSet)"))


def _check_actuator_names(path: Path) -> None:
    """A ForceSet file naming one actuator twice is refused here, naming the file (OpenSim would
    keep one of them silently and the forces file would be blamed)."""
    import xml.etree.ElementTree as ET

    root = ET.parse(path).getroot()
    seen = set()
    for objects in root.iter("objects"):
        for elem in objects:
            name = elem.get("name", "")
            if name in seen:
                raise InputFileError(path, f"actuator {name!r} appears twice")
            seen.add(name)


def _interp(time_from: np.ndarray, values: np.ndarray, time_to: np.ndarray) -> np.ndarray:
    """Linear interpolation (OpenSim ``Storage::getDataAtTime``); exact copy on a shared grid."""
    if time_from.shape == time_to.shape and np.allclose(time_from, time_to, atol=_TIME_TOL, rtol=0):
        return np.asarray(values, dtype=float)
    return np.interp(time_to, time_from, values)


# ----------------------------------------------------------------------------- main
def joint_reaction_forces(model, kinematics, forces, *, external_loads=None, grf=None, actuators=None,
                          joints: Sequence[str] | None = None,
                          frame: Literal["child", "parent", "ground"] = "child",
                          body_weight: float | None = None,
                          accelerations: Literal["forward", "kinematic"] = "forward",
                          grf_lowpass: float | None = None, threshold: float = 20.0, assignment=None,
                          lab_to_opensim="auto",
                          other_actuators: Literal["zero", "error"] | None = None) -> ContactForces:
    """Joint reaction forces and moments (OpenSim JointReaction equivalent).

    Parameters
    ----------
    model : OsimModel or path
        The model the muscle forces were computed with.
    kinematics : Kinematics or path
        Coordinates (rad, m) and speeds (rad/s, m/s) of every unlocked, unconstrained coordinate;
        accelerations are used only with ``accelerations="kinematic"``. The reactions are computed
        at these frames. To reproduce an OpenSim tool run, prepare them as the tools do
        (:func:`myoforce.cli.solve.opensim_tool_kinematics`: pad, ``lowpassIIR``, GCV splines).
    forces : MuscleSolution, TimeSeries or path
        Actuator forces (N, N*m), linearly interpolated onto the kinematics frames (OpenSim's
        ``Storage::getDataAtTime``); must span them. A MuscleSolution: ``forces`` (one column per
        muscle) plus ``reserve_moments`` applied as generalized forces on their coordinates. A
        table or ``.sto`` (an OpenSim forces file): a column per model actuator (every muscle,
        plus the actuators of ``actuators``); ``<coordinate>_reserve`` columns are generalized
        forces on that coordinate; columns that record external loads
        (``<body>_<force>_Fx`` ... ``_Tz``, ``_px`` ...) are ignored. As in OpenSim, the forces of
        *all* actuators are applied (reserves and residuals included).
    external_loads : path, TimeSeries, Trial or list of PlateLoad, optional
        An OpenSim ExternalLoads ``.xml`` (data from ``grf`` or the XML's ``datafile``, relative to
        the XML), or ground reactions whose plates are assigned to the feet automatically
        (:func:`myoforce.model.external_loads.assign_plates`): a GRF ``.mot``/``.sto``/``.c3d``,
        a GRF TimeSeries, a Trial, a list of PlateLoad. None: no external loads.
    grf : path or TimeSeries, optional
        The data of an ExternalLoads XML (replaces its ``datafile``).
    actuators : path, optional
        OpenSim actuator XML (a ForceSet, e.g. ``gait2392_SO_weak_Residual_Actuators.xml``) added
        to the model as AnalyzeTool's ``force_set_files`` does; the forces table must then have
        their columns.
    joints : sequence of str, optional
        Default: every joint except those of the floating base (``contact.frames.default_joints``).
    frame : {"child", "parent", "ground"}, default "child"
        Load on the child body in the child body's frame, on the parent body in the parent's
        frame, or on the child body in ground (:mod:`myoforce.contact.frames`). With gait2392
        "child" gives the hip load on the femur in the femoral frame, the knee load on the tibia
        in the tibial frame.
    body_weight : float, N, optional
        Default: model mass times the magnitude of the model's gravity.
    accelerations : {"forward", "kinematic"}, default "forward"
        See the module docstring; "forward" is what OpenSim's JointReaction does.
    grf_lowpass : float, Hz, optional
        Zero-lag Butterworth (2nd order per pass) on external forces and torques (not the COP),
        to match inverse dynamics run with filtered GRF.
    threshold : float, N
        Vertical force that defines a plate contact (automatic assignment).
    assignment : mapping plate -> body or None, optional
        Override the automatic foot assignment.
    lab_to_opensim : {"auto", "z-up", "y-up"} or ndarray of shape (3, 3)
        Rotation of C3D plate data into OpenSim's frame.
    other_actuators : {"zero", "error"}, optional
        What to do with model actuators that ``forces`` gives no value for (a model's own
        CoordinateActuators, e.g. GC5's or Rajagopal's residuals and reserves, or muscles left out of
        the solution). "zero": they apply zero force, with one :class:`DataQualityWarning` naming
        them. "error": :class:`ChannelError`. Default: "zero" for a MuscleSolution (its
        ``reserve_moments``, applied as generalized forces, already hold the contribution of every
        reserve/residual actuator the solver used, including the model's own; giving those
        actuators their ``actuator_forces`` too would count them twice), "error" for a forces
        table or file (OpenSim's JointReaction needs a column for every actuator).

    Returns
    -------
    ContactForces
        ``loads`` on the kinematics frames; columns as OpenSim's JointReaction names them.

    Raises
    ------
    ChannelError
        Forces for actuators (muscles) the model lacks, model actuators without forces (with
        ``other_actuators="error"``), model coordinates missing from the kinematics.
    ValueError
        Unknown joint names or frame; forces or external loads that do not span the kinematics.
    ModelError
        External forces on bodies the model lacks; ``accelerations="kinematic"`` with
        constraints in the model.

    Examples
    --------
    >>> cf = joint_reaction_forces("subject01.osim", kin, "so_force.sto",           # doctest: +SKIP
    ...                            external_loads="grf.xml", actuators="residuals.xml")
    >>> cf.magnitude("hip_r").max() / cf.body_weight                                 # doctest: +SKIP
    """
    if other_actuators not in (None, "zero", "error"):
        raise ValueError(f"other_actuators must be 'zero', 'error' or None, got {other_actuators!r}")
    osim = import_opensim()
    m = as_model(model)
    frame = check_frame(frame)
    if accelerations not in ("forward", "kinematic"):
        raise ValueError(f"accelerations must be 'forward' or 'kinematic', got {accelerations!r}")
    if body_weight is not None and (isinstance(body_weight, bool) or not isinstance(body_weight, (int, float))
                                    or not (math.isfinite(body_weight) and body_weight > 0)):
        raise ValueError(f"body_weight must be a weight in N (finite, > 0), got {body_weight!r}")
    kin = _coerce_kinematics(kinematics, m)
    _check_inputs(kin, forces, external_loads, grf, actuators)
    chosen = resolve_joints(describe_joints(m.opensim_model), joints, m.name)
    with tempfile.TemporaryDirectory(prefix="myoforce_jr_") as tmp:
        prep = _prepare_model(osim, m, kin, forces, external_loads, grf, actuators, accelerations, Path(tmp),
                              lowpass=grf_lowpass, threshold=threshold, assignment=assignment,
                              lab_to_opensim=lab_to_opensim, other_actuators=other_actuators)
        values, unbalanced = _run(osim, prep.model, prep.state, kin, prep.applied, prep.unbalanced_actuators,
                                  chosen, frame)
    if not np.all(np.isfinite(values)):
        k, j = (int(x) for x in np.argwhere(~np.isfinite(values).reshape(values.shape[0], -1))[0])
        raise InputDataError(f"joint reactions of model {str(m.path or m.name)!r} with kinematics "
                             f"{kin.coordinates.name or 'kinematics'!r} and forces {prep.forces.source!r} are not finite "
                             f"at t = {float(kin.time[k]):.6g} s; check these inputs (and the external loads) near "
                             "that time")
    if body_weight is None:
        body_weight = m.mass * prep.gravity
    time = np.asarray(kin.time, dtype=float)
    labels, units, bodies, frames = [], [], [], []
    for d in chosen:
        on, expressed = on_and_in(d, frame)
        bodies.append(on)
        frames.append(expressed)
        labels += [f"{label_root(d, frame)}_{c}" for c in LOAD_COMPONENTS]
        units += list(LOAD_UNITS)
    ts = TimeSeries(time, values, labels, units, frame="ground" if frame == "ground" else f"{frame} bodies",
                    name="joint_reaction_loads")
    unb_ts = None
    if unbalanced is not None:
        cols = list(prep.unbalanced_actuators)
        unb_ts = TimeSeries(time, unbalanced, cols, ["N" if m.coordinate(c).unit == "m" else "N*m" for c in cols],
                            frame="opensim", name="unbalanced_generalized_forces")
    steps = list(kin.provenance) + [ProvenanceStep("external_loads", prep.loads_record)]
    steps.append(ProvenanceStep("joint_reaction_forces", {
        "engine": "opensim Joint::calcReactionOn{Child,Parent}ExpressedInGround after realizeAcceleration",
        "model": str(m.path), "forces": prep.forces.source, "ignored_force_columns": list(prep.forces.ignored),
        "actuators_xml": None if actuators is None else str(actuators), "added_actuators": prep.added,
        "generalized_forces": sorted(prep.forces.generalized), "zero_force_actuators": prep.zeroed,
        "joints": [d.name for d in chosen], "frame": frame,
        "accelerations": accelerations, "body_weight_N": float(body_weight)}))
    return ContactForces(ts, tuple(d.name for d in chosen), tuple(bodies), tuple(frames), frame,
                         float(body_weight), accelerations, unb_ts, tuple(steps))


@dataclass
class _Prepared:
    model: object              # opensim.Model with actuators, generalized forces and loads added
    state: object
    applied: dict              # actuator name -> (n_frames,) override values on the kinematics frames
    unbalanced_actuators: dict  # coordinate -> actuator name (accelerations="kinematic")
    forces: _Forces
    added: list
    loads_record: dict
    gravity: float             # |g|, m/s^2
    zeroed: list               # model actuators without a given force, applied as zero


def _prepare_model(osim, m: OsimModel, kin: Kinematics, forces, external_loads, grf, actuators, accelerations,
                   folder: Path, *, other_actuators=None, **load_options) -> _Prepared:
    """A copy of the model with every force the reactions need, and the values to apply."""
    time = np.asarray(kin.time, dtype=float)
    om = m.fresh(initialize=False)
    added = []
    if actuators is not None:
        added = _add_actuators_xml(osim, om, Path(actuators))
        om.finalizeFromProperties()
    acts = om.getActuators()
    actuator_names = [acts.get(i).getName() for i in range(acts.getSize())]
    coordinate_names = [c.name for c in m.coordinates]
    fr = _coerce_forces(forces, actuator_names, coordinate_names, m.name, actuators is not None)
    _check_covers("forces", (float(fr.time[0]), float(fr.time[-1])), time, fr.source,
                  kin.coordinates.name or "kinematics")
    missing = [n for n in actuator_names if n not in fr.by_actuator]
    if other_actuators is None:
        other_actuators = "zero" if _is_solution(forces) else "error"
    if missing and other_actuators == "error":
        raise ChannelError(f"forces {fr.source!r} lack model actuators {missing[:10]}"
                           f"{' ...' if len(missing) > 10 else ''} ({len(missing)} of {len(actuator_names)}); "
                           "OpenSim's JointReaction needs a force for every actuator (other_actuators='zero' "
                           "applies zero force to them)")
    if missing:
        extra = (" (the MuscleSolution's reserve_moments, applied as generalized forces, already include any "
                 "reserve/residual actuator the solver used)") if _is_solution(forces) else ""
        warnings.warn(f"forces {fr.source!r} give no force for {len(missing)} of {len(actuator_names)} actuators "
                      f"of model {m.name!r}: {', '.join(missing)}; they apply zero force{extra}",
                      DataQualityWarning, stacklevel=3)
    if accelerations == "kinematic" and om.getConstraintSet().getSize() > 0:
        raise ModelError(f"accelerations='kinematic' needs a model without constraints; {m.name!r} has "
                         f"{om.getConstraintSet().getSize()}")
    loads = prepare_external_loads(m, kin.coordinates, external_loads, grf, folder, **load_options)
    if loads.span is not None:
        _check_covers("external loads", loads.span, time, str(loads.record.get("grf", "")),
                      kin.coordinates.name or "kinematics")
    gen_names = {c: f"myoforce_generalized_force_{c}" for c in fr.generalized}
    for c, name in gen_names.items():
        om.addForce(_coordinate_actuator(osim, c, name))
    unb_names = {}
    if accelerations == "kinematic":
        unb_names = {c: f"myoforce_unbalanced_{c}" for c in coordinate_names if not m.coordinate(c).locked}
        for c, name in unb_names.items():
            om.addForce(_coordinate_actuator(osim, c, name))
    with quiet_opensim(osim):
        if loads.xml is not None:
            el = osim.ExternalLoads(str(loads.xml), True)
            el.setDataFileName(str(loads.mot))
            om.addModelComponent(el)
        state = om.initSystem()
    applied = {n: _interp(fr.time, v, time) for n, v in fr.by_actuator.items()}
    applied.update({n: np.zeros(time.size) for n in missing})
    applied.update({gen_names[c]: _interp(fr.time, v, time) for c, v in fr.generalized.items()})
    g = om.getGravity()
    gmag = float(np.linalg.norm([g.get(0), g.get(1), g.get(2)])) or STANDARD_GRAVITY
    return _Prepared(om, state, applied, unb_names, fr, added, loads.record, gmag, missing)


def _add_actuators_xml(osim, om, path: Path) -> list[str]:
    check_opensim_xml(path, "actuators XML (ForceSet)")
    try:
        fs = osim.ForceSet(str(path))
    except Exception as exc:  # OpenSim's own message
        raise InputFileError(path, f"OpenSim cannot read this ForceSet: {opensim_message(exc)}") from None
    if fs.getSize() == 0:
        raise InputFileError(path, "no actuators in this ForceSet file")
    names = []
    existing = {om.getForceSet().get(i).getName() for i in range(om.getForceSet().getSize())}
    for i in range(fs.getSize()):
        f = fs.get(i)
        if f.getName() in existing:
            raise ModelError(f"{path}: force {f.getName()!r} is already in the model")
        om.updForceSet().cloneAndAppend(f)
        names.append(f.getName())
    return names


def _coordinate_actuator(osim, coordinate: str, name: str):
    ca = osim.CoordinateActuator(coordinate)
    ca.setName(name)
    ca.setOptimalForce(1.0)
    ca.setMinControl(-math.inf)
    ca.setMaxControl(math.inf)
    return ca


def _run(osim, om, state, kin: Kinematics, applied: dict, unb_names: dict,
         chosen: Sequence[JointDescription], frame: str):
    """Per frame: set q, u and the actuator overrides, realize acceleration, read the reactions."""
    acts = om.getActuators()
    scalar = []
    for i in range(acts.getSize()):
        a = osim.ScalarActuator.safeDownCast(acts.get(i))
        if a is None:
            raise ModelError(f"actuator {acts.get(i).getName()!r} is not a ScalarActuator; its force cannot be "
                             "overridden")
        a.overrideActuation(state, True)
        scalar.append(a)
    by_name = {a.getName(): a for a in scalar}
    plan = [(by_name[n], v) for n, v in applied.items()]
    unb = [(c, by_name[n]) for c, n in unb_names.items()]
    cs = om.getCoordinateSet()
    col = {n: j for j, n in enumerate(kin.names)}
    missing = [c.getName() for c in (cs.get(i) for i in range(cs.getSize()))
               if c.getName() not in col and not c.getDefaultLocked() and not c.isConstrained(state)]
    if missing:
        raise ChannelError(f"kinematics lack model coordinates {missing}")
    coords = [(cs.get(n), j) for n, j in col.items() if cs.contains(n)]
    q, u = kin.coordinates.values, kin.speeds.values
    ground = om.getGround()
    js = om.getJointSet()
    keys = []
    for d in chosen:
        j = js.get(d.name)
        if frame == "parent":
            keys.append((j, False, j.getParentFrame(), j.getParentFrame().findBaseFrame()))
        else:
            expressed = ground if frame == "ground" else j.getChildFrame().findBaseFrame()
            keys.append((j, True, j.getChildFrame(), expressed))
    assemble = om.getConstraintSet().getSize() > 0
    worst_uerr = 0.0
    n = kin.time.size
    out = np.empty((n, 9 * len(keys)))
    unbalanced = np.empty((n, len(unb))) if unb else None
    if unb:
        solver = osim.InverseDynamicsSolver(om)
        mbt, nu = mobility_order(om, state, "model", "accelerations='kinematic' needs one mobility per coordinate")
        acc = kin.accelerations.values
        acc_col = [col.get(c) for c in mbt]
        tree_pos = {c: k for k, c in enumerate(mbt)}
        udot = osim.Vector(nu, 0.0)
    with quiet_opensim(osim):
        for i in range(n):
            state.setTime(float(kin.time[i]))
            for c, j in coords:
                if not c.getLocked(state):
                    c.setValue(state, float(q[i, j]), False)
                    c.setSpeedValue(state, float(u[i, j]))
            if assemble:
                om.assemble(state)  # as AnalyzeTool: satisfy the constraints (q only)
                om.realizeVelocity(state)
                uerr = state.getUErr()
                worst_uerr = max([worst_uerr] + [abs(uerr.get(k)) for k in range(uerr.size())])
            for a, v in plan:
                a.setOverrideActuation(state, float(v[i]))
            if unb:
                for _, a in unb:
                    a.setOverrideActuation(state, 0.0)
                for k, jc in enumerate(acc_col):
                    udot.set(k, 0.0 if jc is None else float(acc[i, jc]))
                om.realizeDynamics(state)
                tau = solver.solve(state, udot)
                for k, (c, a) in enumerate(unb):
                    val = float(tau.get(tree_pos[c]))
                    unbalanced[i, k] = val
                    a.setOverrideActuation(state, val)
            om.realizeAcceleration(state)
            for k, (joint, on_child, jframe, expressed) in enumerate(keys):
                r = joint.calcReactionOnChildExpressedInGround(state) if on_child else \
                    joint.calcReactionOnParentExpressedInGround(state)
                origin = jframe.getTransformInGround(state).p()
                if expressed is ground:
                    f, mo, p = r.get(1), r.get(0), origin
                else:
                    f = ground.expressVectorInAnotherFrame(state, r.get(1), expressed)
                    mo = ground.expressVectorInAnotherFrame(state, r.get(0), expressed)
                    p = ground.findStationLocationInAnotherFrame(state, origin, expressed)
                out[i, 9 * k:9 * k + 9] = (f.get(0), f.get(1), f.get(2), mo.get(0), mo.get(1), mo.get(2),
                                           p.get(0), p.get(1), p.get(2))
    if worst_uerr > _UERR_TOL:
        warnings.warn(f"the speeds violate the model's velocity constraints by up to {worst_uerr:.3g} (speeds of "
                      "constrained coordinates inconsistent with the others); used as given, as OpenSim's "
                      "AnalyzeTool does (it assembles the coordinates only)", DataQualityWarning, stacklevel=3)
    return out, unbalanced
