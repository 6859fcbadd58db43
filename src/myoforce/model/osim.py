"""OpenSim models: load an ``.osim`` file and describe what it holds.

:func:`load_model` reads a model in any format OpenSim 4.6 reads (3.x-era files such as gait2392
are upgraded in memory by OpenSim; the file on disk is never touched) and returns an
:class:`OsimModel`: the initialized ``opensim.Model`` plus plain, immutable descriptions of its
coordinates, bodies, markers and muscles, in SI units.

This module also holds the one explicit step that moves marker data from the lab frame into
OpenSim's y-up ground frame (:func:`markers_to_opensim`), shared by scaling and inverse kinematics.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Union

import numpy as np

from ..backends import import_opensim
from ..data.timeseries import TimeSeries
from ..errors import DataQualityWarning, InputFileError, ModelError

__all__ = [
    "floating_base_coordinates",
    "quiet_opensim",
    "CoordinateInfo",
    "BodyInfo",
    "MarkerInfo",
    "MuscleInfo",
    "OsimModel",
    "load_model",
    "read_osim_file",
    "check_opensim_xml",
    "check_model_values",
    "opensim_message",
    "as_model",
    "LAB_Z_UP_TO_OPENSIM",
    "markers_to_opensim",
    "markers_to_table",
]

MotionType = Literal["rotational", "translational", "coupled"]

#: Rotation taking a z-up lab frame (x forward, y to the left, z up: the usual C3D convention) to
#: OpenSim's ground (x forward, y up, z to the right): ``p_opensim = R @ p_lab``, i.e. a rotation
#: of -90 degrees about the lab x axis: (x, y, z) -> (x, z, -y).
LAB_Z_UP_TO_OPENSIM = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
LAB_Z_UP_TO_OPENSIM.setflags(write=False)

_MOTION = {1: "rotational", 2: "translational", 3: "coupled"}


@dataclass(frozen=True)
class CoordinateInfo:
    """One generalized coordinate of a model.

    Attributes
    ----------
    name : str
        As in the model (``knee_angle_r``).
    motion_type : {"rotational", "translational", "coupled"}
    range : tuple of float
        ``(min, max)`` in rad (rotational, coupled) or m (translational).
    locked : bool
        Locked in the model's default state.
    default_value : float, rad or m
    clamped : bool
        Whether OpenSim clamps the coordinate to ``range``.
    constrained : bool
        The coordinate is dependent (driven by a constraint, e.g. ``knee_angle_r_beta``).
    joint : str
        The joint that owns the coordinate.
    """

    name: str
    motion_type: MotionType
    range: tuple[float, float]
    locked: bool
    default_value: float
    clamped: bool
    constrained: bool
    joint: str

    @property
    def unit(self) -> str:
        """SI unit of the coordinate value: ``"m"`` or ``"rad"``."""
        return "m" if self.motion_type == "translational" else "rad"


@dataclass(frozen=True)
class BodyInfo:
    """One rigid body: name, mass (kg) and centre of mass in the body frame (m)."""

    name: str
    mass: float
    mass_center: tuple[float, float, float]


@dataclass(frozen=True)
class MarkerInfo:
    """One model marker: name, the body (or frame) it is fixed to, location in that frame (m)."""

    name: str
    body: str
    location: tuple[float, float, float]


@dataclass(frozen=True)
class MuscleInfo:
    """One muscle: name and OpenSim class (``Thelen2003Muscle``)."""

    name: str
    muscle_class: str


def _motion_type(osim, coordinate) -> MotionType:
    """OpenSim's motion type; a "coupled" coordinate of a CustomJoint that appears only in
    translation (or only in rotation) axes of the SpatialTransform is reported as such (gait2392's
    pelvis_tx is "coupled" for OpenSim because its axis function is a 3.x LinearFunction)."""
    kind = _MOTION.get(int(coordinate.getMotionType()), "coupled")
    if kind != "coupled":
        return kind
    joint = osim.CustomJoint.safeDownCast(coordinate.getJoint())
    if joint is None:
        return kind
    st = joint.getSpatialTransform()
    used = set()
    for axis in range(6):
        names = st.getTransformAxis(axis).getCoordinateNamesInArray()
        if coordinate.getName() in [names.get(i) for i in range(names.getSize())]:
            used.add("rotational" if axis < 3 else "translational")
    return used.pop() if len(used) == 1 else kind


@contextlib.contextmanager
def quiet_opensim(osim):
    """Raise OpenSim's log level to ``error`` (missing ``.vtp`` geometry warnings) for a block."""
    previous = osim.Logger.getLevelString()
    osim.Logger.setLevelString("error")
    try:
        yield
    finally:
        osim.Logger.setLevelString(previous)


def _vec3(v) -> tuple[float, float, float]:
    return (float(v.get(0)), float(v.get(1)), float(v.get(2)))


class OsimModel:
    """An initialized OpenSim model with plain descriptions of its parts.

    Use :func:`load_model` to make one. The descriptions are snapshots taken at load time.

    Attributes
    ----------
    path : pathlib.Path or None
        The ``.osim`` file (None for a model built in memory).
    opensim_model : opensim.Model
        Initialized (``initSystem`` called). Shared: tools that modify a model must work on
        :meth:`fresh` instead.
    coordinates : tuple of CoordinateInfo
        In the order of the model's CoordinateSet.
    bodies : tuple of BodyInfo
    markers : tuple of MarkerInfo
    muscles : tuple of MuscleInfo
    """

    def __init__(self, opensim_model, path=None):
        osim = import_opensim()
        if not isinstance(opensim_model, osim.Model):
            raise TypeError(f"OsimModel needs an opensim.Model, got {type(opensim_model).__name__}")
        self.path = Path(path) if path is not None else None
        self.opensim_model = opensim_model
        with quiet_opensim(osim):
            state = opensim_model.initSystem()
        self._default_state = state
        cs = opensim_model.getCoordinateSet()
        coords = []
        for i in range(cs.getSize()):
            c = cs.get(i)
            coords.append(
                CoordinateInfo(
                    name=c.getName(),
                    motion_type=_motion_type(osim, c),
                    range=(float(c.getRangeMin()), float(c.getRangeMax())),
                    locked=bool(c.getDefaultLocked()),
                    default_value=float(c.getDefaultValue()),
                    clamped=bool(c.getDefaultClamped()),
                    constrained=bool(c.isConstrained(state)),
                    joint=c.getJoint().getName(),
                )
            )
        self.coordinates: tuple[CoordinateInfo, ...] = tuple(coords)
        bs = opensim_model.getBodySet()
        self.bodies: tuple[BodyInfo, ...] = tuple(
            BodyInfo(bs.get(i).getName(), float(bs.get(i).getMass()), _vec3(bs.get(i).getMassCenter()))
            for i in range(bs.getSize())
        )
        ms = opensim_model.getMarkerSet()
        markers = []
        for i in range(ms.getSize()):
            mk = ms.get(i)
            parent = mk.getParentFrameName()
            markers.append(MarkerInfo(mk.getName(), parent.rsplit("/", 1)[-1], _vec3(mk.get_location())))
        self.markers: tuple[MarkerInfo, ...] = tuple(markers)
        mus = opensim_model.getMuscles()
        self.muscles: tuple[MuscleInfo, ...] = tuple(
            MuscleInfo(mus.get(i).getName(), mus.get(i).getConcreteClassName()) for i in range(mus.getSize())
        )

    # ------------------------------------------------------------------ names and lookups
    @property
    def name(self) -> str:
        return self.opensim_model.getName()

    @property
    def label(self) -> str:
        """How messages name the model: its file when it has one, else its name."""
        return str(self.path) if self.path is not None else self.name

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.coordinates)

    @property
    def marker_names(self) -> tuple[str, ...]:
        return tuple(m.name for m in self.markers)

    @property
    def body_names(self) -> tuple[str, ...]:
        return tuple(b.name for b in self.bodies)

    @property
    def muscle_names(self) -> tuple[str, ...]:
        return tuple(m.name for m in self.muscles)

    @property
    def mass(self) -> float:
        """Total mass of the bodies, kg."""
        return float(sum(b.mass for b in self.bodies))

    def coordinate(self, name: str) -> CoordinateInfo:
        """The :class:`CoordinateInfo` called ``name``; raises :class:`ModelError` if absent."""
        for c in self.coordinates:
            if c.name == name:
                return c
        raise ModelError(
            f"model {self.name!r} has no coordinate {name!r} "
            f"(it has {', '.join(self.coordinate_names)})"
        )

    def fresh(self, initialize: bool = True):
        """A new ``opensim.Model``, a deep copy of :attr:`opensim_model`, for tools that modify it.

        Parameters
        ----------
        initialize : bool, default True
            Call ``initSystem`` on the copy.
        """
        osim = import_opensim()
        with quiet_opensim(osim):
            model = osim.Model(self.opensim_model)
            if self.path is not None:
                model.setInputFileName(str(self.path))
            if initialize:
                model.initSystem()
            else:
                model.finalizeConnections()
        return model

    def __repr__(self) -> str:
        return (
            f"OsimModel({self.name!r}, {len(self.coordinates)} coordinates, {len(self.bodies)} bodies, "
            f"{len(self.markers)} markers, {len(self.muscles)} muscles, path={str(self.path)!r})"
        )


_OPENSIM_NOISE = (
    re.compile(r"std::exception in '[^']*':\s*"),
    re.compile(r"SimTK Exception thrown at \S+:\d+:\s*"),
    re.compile(r"Thrown at \S+:\d+ in [^.]*\.\s*"),
    re.compile(r"Thrown at \S+:\d+\s*"),
    re.compile(r"In Object '[^']*' of type \w+\.?\s*"),
    re.compile(r"Error detected by Simbody method [\w:~]+\(\):\s*"),
    re.compile(r"\(Required condition '[^']*' was not met\.\)\s*"),
)


def _one_line(exc: BaseException) -> str:
    """OpenSim/SimTK messages span several lines (file, line, function, condition); keep the
    message itself, on one line."""
    text = " ".join(str(exc).split())
    for pattern in _OPENSIM_NOISE:
        text = pattern.sub("", text)
    text = text.strip(" :") or " ".join(str(exc).split())
    return text[:400]


def opensim_message(exc: BaseException) -> str:
    """The one-line gist of an OpenSim/SimTK exception (file, line and function lines dropped)."""
    return _one_line(exc)


def check_opensim_xml(path, what: str) -> Path:
    """``path`` as a Path after checking that OpenSim can be handed the XML file safely
    (:func:`myoforce.io.files.check_xml_file`: a regular file of bounded size, well-formed, no
    DTD or entities, nesting depth bounded, no non-finite number outside bound elements)."""
    from ..io.files import check_xml_file

    check_xml_file(path, what)
    return Path(path)


#: (getter, property, lower bound, strict) of the muscle properties checked at load time
_MUSCLE_CHECKS = (
    ("getMaxIsometricForce", "max_isometric_force", 0.0, False),
    ("getOptimalFiberLength", "optimal_fiber_length", 0.0, True),
    ("getTendonSlackLength", "tendon_slack_length", 0.0, False),
    ("getMaxContractionVelocity", "max_contraction_velocity", 0.0, True),
)


def check_model_values(model, path) -> None:
    """Refuse a model whose muscles or bodies hold physically impossible values (InputFileError
    naming the file, the component and the property): muscle max isometric force, optimal fiber
    length, tendon slack length, max contraction velocity (finite; > 0, forces and slack lengths
    >= 0), pennation angle at optimal fiber length in [0, 90) degrees; body mass finite >= 0 and
    centre of mass finite."""
    p = Path(path)
    muscles = model.getMuscles()
    for i in range(muscles.getSize()):
        mus = muscles.get(i)
        for getter, prop, low, strict in _MUSCLE_CHECKS:
            value = float(getattr(mus, getter)())
            if not math.isfinite(value) or value < low or (strict and value <= low):
                raise InputFileError(p, f"muscle {mus.getName()!r} has {prop} = {value!r}; expected a finite value "
                                        f"{'>' if strict else '>='} {low:g}")
        alpha = float(mus.getPennationAngleAtOptimalFiberLength())
        if not (math.isfinite(alpha) and 0.0 <= alpha < math.pi / 2):
            raise InputFileError(p, f"muscle {mus.getName()!r} has pennation_angle_at_optimal = {alpha!r} rad; "
                                    "expected a value in [0, pi/2)")
    bodies = model.getBodySet()
    for i in range(bodies.getSize()):
        b = bodies.get(i)
        mass = float(b.getMass())
        com = _vec3(b.getMassCenter())
        if not (math.isfinite(mass) and mass >= 0) or not all(math.isfinite(x) for x in com):
            raise InputFileError(p, f"body {b.getName()!r} has mass {mass!r} kg and mass centre {com}; expected "
                                    "finite values, mass >= 0")


def read_osim_file(path):
    """The ``opensim.Model`` of an ``.osim`` file, neither initialized nor wrapped.

    The one place a model file is read (:func:`load_model` and the muscle-parameter / geometry
    readers use it), so every reader refuses a missing, unreadable or empty file alike, and
    OpenSim only ever sees an XML file that passed :func:`check_opensim_xml`.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    opensim.Model

    Raises
    ------
    InputFileError
        The file is missing, not a regular file, too large, not well-formed, nested too deeply,
        holds a non-finite number or a physically impossible muscle or body value
        (:func:`check_model_values`), OpenSim cannot build a model from it, or the model has no
        bodies and no coordinates (OpenSim reads any XML file as an empty model).
    """
    p = Path(path)
    if not p.exists() and not p.is_symlink():
        raise InputFileError(p, "model file not found: the path does not exist")
    check_opensim_xml(p, "model file")
    osim = import_opensim()
    try:
        with quiet_opensim(osim):  # missing .vtp geometry is irrelevant here
            model = osim.Model(str(p))
    except Exception as exc:  # OpenSim raises RuntimeError with its own text
        raise InputFileError(p, f"OpenSim could not read the model: {_one_line(exc)}") from None
    if model.getNumCoordinates() == 0 and model.getBodySet().getSize() == 0:
        raise InputFileError(p, "not an OpenSim model: it has no bodies and no coordinates")
    check_model_values(model, p)
    return model


def load_model(path) -> OsimModel:
    """Load an OpenSim model file.

    Parameters
    ----------
    path : str or os.PathLike
        An ``.osim`` file in any format OpenSim 4.6 reads (3.x files are upgraded in memory).

    Returns
    -------
    OsimModel

    Raises
    ------
    InputFileError
        If the file is missing or OpenSim cannot build a model from it.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"load_model: path must be a str or os.PathLike, got {type(path).__name__}")
    p = Path(path)
    model = read_osim_file(p)
    try:
        return OsimModel(model, p.resolve())
    except Exception as exc:
        raise InputFileError(p, f"OpenSim could not initialize the model: {_one_line(exc)}") from None


def as_model(model) -> OsimModel:
    """``model`` if it is an :class:`OsimModel`, else :func:`load_model` of it."""
    if isinstance(model, OsimModel):
        return model
    if isinstance(model, (str, os.PathLike)):
        return load_model(model)
    raise TypeError(f"model must be an OsimModel or a path to an .osim file, got {type(model).__name__}")


def floating_base_coordinates(model) -> tuple[str, ...]:
    """The floating base: the coordinates of the joints between ground and a body that can translate.

    A joint whose parent is ground and which has a coordinate that is not purely rotational (OpenSim
    motion type Translational, or Coupled as gait2392's pelvis translations) carries the whole body
    over the ground (a 6-DOF free joint as in gait2392 and Rajagopal 2015, a planar model's 3-DOF
    pelvis): muscles cannot balance its generalized forces, so residual actuators
    (``MuscleProblem.floating_base``) or the inverse-dynamics residuals (``JointMoments.residuals``)
    carry them, and its reaction is a residual load, not a contact. A ground joint that only
    rotates (a pendulum's pin, an arm model's shoulder) holds its body in place: its coordinates are
    muscle-driven like any other.

    Parameters
    ----------
    model : OsimModel or opensim.Model

    Returns
    -------
    tuple of str
        JointSet order, each joint's coordinates in order.
    """
    osim_model = model.opensim_model if isinstance(model, OsimModel) else model
    rotational = 1  # OpenSim Coordinate::MotionType; translations are Translational (2) or Coupled (3)
    out: list[str] = []
    js = osim_model.getJointSet()
    for i in range(js.getSize()):
        j = js.get(i)
        if j.getParentFrame().findBaseFrame().getName() != "ground":
            continue
        coords = [j.get_coordinates(k) for k in range(j.numCoordinates())]
        if any(c.getMotionType() != rotational for c in coords):
            out.extend(c.getName() for c in coords)
    return tuple(out)


# ---------------------------------------------------------------------- lab frame -> OpenSim frame
RotationSpec = Union[str, np.ndarray, None]


def walking_heading(markers: TimeSeries, rotation: np.ndarray, min_travel: float = 0.5) -> float:
    """Angle (rad, a multiple of pi/2) about OpenSim's y axis that turns the walking direction of
    ``markers`` (already rotated by ``rotation`` into a y-up frame) onto +x; 0 when the marker
    centroid travels less than ``min_travel`` m horizontally (a static trial)."""
    values = np.einsum("ij,fmj->fmi", rotation, np.asarray(markers.values, dtype=float))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # frames with every marker missing
        centroid = np.nanmean(values, axis=1)
    ok = np.isfinite(centroid).all(axis=1)
    if ok.sum() < 2:
        return 0.0
    first, last = centroid[ok][0], centroid[ok][-1]
    dx, dz = last[0] - first[0], last[2] - first[2]
    if math.hypot(dx, dz) < min_travel:
        return 0.0
    return float(round(math.atan2(dz, dx) / (math.pi / 2)) * (math.pi / 2))


def _about_y(theta: float) -> np.ndarray:
    """Rotation about y that maps the horizontal direction at angle theta (from +x towards +z) to +x."""
    c, s = round(math.cos(theta), 12), round(math.sin(theta), 12)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rotation_matrix(ts: TimeSeries, rotation: RotationSpec, heading_from: TimeSeries | None = None) -> np.ndarray:
    """The lab -> OpenSim rotation for ``ts``; under "auto" a lab-frame trial is taken as z-up and
    turned about the vertical (by a multiple of 90 degrees) so that walking goes along +x; the
    walking direction is found from ``heading_from`` (default ``ts`` itself when it is a marker
    TimeSeries)."""
    if rotation is None or (isinstance(rotation, str) and rotation == "auto"):
        if ts.frame == "opensim":
            return np.eye(3)
        r = LAB_Z_UP_TO_OPENSIM.copy()
        src = heading_from if heading_from is not None else (ts if ts.is_vector else None)
        if src is not None and src.frame == ts.frame:
            r = _about_y(walking_heading(src, r)) @ r
        return r
    if isinstance(rotation, str):
        if rotation in ("z-up", "z_up"):
            return LAB_Z_UP_TO_OPENSIM.copy()
        if rotation in ("y-up", "y_up", "identity", "none"):
            return np.eye(3)
        raise ValueError(
            f"lab_to_opensim must be 'auto', 'z-up', 'y-up' or a 3x3 rotation matrix, got {rotation!r}"
        )
    r = np.asarray(rotation, dtype=float)
    if r.shape != (3, 3) or not np.allclose(r @ r.T, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0:
        raise ValueError(f"lab_to_opensim must be a proper 3x3 rotation matrix, got {r.tolist()}")
    return r


def markers_to_opensim(markers: TimeSeries, rotation: RotationSpec = "auto") -> tuple[TimeSeries, np.ndarray]:
    """Express marker trajectories in OpenSim's ground frame (y up).

    Parameters
    ----------
    markers : TimeSeries
        Values of shape (n_frames, n_markers, 3), m.
    rotation : {"auto", "z-up", "y-up"} or ndarray of shape (3, 3), default "auto"
        ``p_opensim = R @ p``. ``"auto"``: identity when ``markers.frame == "opensim"``; else the
        z-up lab convention :data:`LAB_Z_UP_TO_OPENSIM` followed by a turn about the vertical by a
        multiple of 90 degrees that makes the walking direction +x (none for a trial whose marker
        centroid travels less than 0.5 m: a static trial). ``"z-up"``: :data:`LAB_Z_UP_TO_OPENSIM`
        only. ``"y-up"``: the data are already in OpenSim's frame.

    Returns
    -------
    markers : TimeSeries
        Same channels with ``frame="opensim"``.
    rotation : ndarray of shape (3, 3)
        The matrix applied (record it).

    Warns
    -----
    DataQualityWarning
        If the rotated markers do not look y-up (their mean height is not above 0.1 m).
    """
    if not isinstance(markers, TimeSeries) or not markers.is_vector:
        raise TypeError("markers must be a TimeSeries of 3-D channels, values (n_frames, n_markers, 3)")
    bad_units = sorted({u for u in markers.units if u != "m"})
    if bad_units:
        raise ValueError(f"markers must be in m (SI) inside myoforce; found units {bad_units}")
    r = _rotation_matrix(markers, rotation)
    values = np.einsum("ij,fmj->fmi", r, markers.values)
    height = np.nanmean(values[..., 1]) if np.isfinite(values[..., 1]).any() else np.nan
    if not height > 0.1:
        warnings.warn(
            f"markers {markers.name or ''} in the OpenSim frame have a mean height (y) of {height:.3f} m; "
            "expected a subject above the floor with y up. Check the lab_to_opensim rotation "
            f"(applied {r.round(3).tolist()} to data in frame {markers.frame!r})",
            DataQualityWarning,
            stacklevel=2,
        )
    return markers.with_values(values, frame="opensim"), r


def markers_to_table(markers: TimeSeries):
    """An ``opensim.TimeSeriesTableVec3`` (m) of marker trajectories already in the OpenSim frame.

    Missing samples (NaN) stay NaN, which OpenSim's IK and marker placer treat as absent.
    """
    osim = import_opensim()
    if markers.frame != "opensim":
        raise ValueError(
            f"markers_to_table needs markers in frame 'opensim', got {markers.frame!r}; "
            "call markers_to_opensim first"
        )
    table = osim.TimeSeriesTableVec3()
    table.setColumnLabels(tuple(markers.labels))
    n = markers.n_channels
    for t, frame in zip(markers.time, markers.values):
        row = osim.RowVectorVec3(n)
        for j in range(n):
            x, y, z = frame[j]
            row[j] = osim.Vec3(float(x), float(y), float(z))
        table.appendRow(float(t), row)
    table.addTableMetaDataString("Units", "m")
    rate = markers.rate
    table.addTableMetaDataString("DataRate", f"{rate if rate else 1.0 / np.mean(np.diff(markers.time)):.6f}"
                                 if markers.n_frames > 1 else "1")
    return table


def load_markers(source, rotation: RotationSpec = "auto") -> tuple[TimeSeries, np.ndarray, dict]:
    """Marker trajectories from a Trial, a TimeSeries or a ``.trc``/``.c3d`` path, in OpenSim's frame.

    Parameters
    ----------
    source : Trial, TimeSeries, str or os.PathLike
        A ``.trc`` file is taken to be in OpenSim's y-up frame already (the convention of OpenSim's
        own tools) unless ``rotation`` says otherwise; a ``.c3d`` file (through
        ``myoforce.io.c3d.read_c3d``), a Trial or a TimeSeries in frame ``"lab"`` is taken to be
        z-up (:data:`LAB_Z_UP_TO_OPENSIM`) under ``rotation="auto"``.
    rotation : {"auto", "z-up", "y-up"} or ndarray of shape (3, 3)
        See :func:`markers_to_opensim`.

    Returns
    -------
    markers : TimeSeries
        Values (n_frames, n_markers, 3), m, ``frame="opensim"``.
    rotation : ndarray of shape (3, 3)
        The rotation applied.
    record : dict
        Provenance of the step (source, rotation).
    """
    from ..data.trial import Trial

    src_name = ""
    if isinstance(source, (str, os.PathLike)):
        p = Path(source)
        if not p.exists() and not p.is_symlink():
            raise InputFileError(p, "marker file not found")
        src_name = str(p)
        ext = p.suffix.lower()
        if ext == ".trc":
            from ..io.trc import read_trc

            ts = read_trc(p)
            if isinstance(rotation, str) and rotation == "auto":
                rotation = "y-up"
        elif ext == ".c3d":
            from ..io.c3d import read_c3d

            trial = read_c3d(p)
            ts = trial.markers
        else:
            raise InputFileError(p, f"marker file must be .trc or .c3d, got {ext!r}")
        if ts is None:
            raise InputFileError(p, "file holds no marker trajectories")
    elif isinstance(source, Trial):
        ts = source.markers
        src_name = source.source or "Trial"
        if ts is None:
            raise ValueError(f"Trial {src_name!r} has no markers")
    elif isinstance(source, TimeSeries):
        ts = source
        src_name = source.name or "TimeSeries"
    else:
        raise TypeError(f"markers must be a Trial, a TimeSeries or a .trc/.c3d path, got {type(source).__name__}")
    out, r = markers_to_opensim(ts, rotation)
    record = {"source": src_name, "input_frame": ts.frame, "lab_to_opensim": r.tolist()}
    return out, r, record
