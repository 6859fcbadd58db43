"""MuscleProblem: everything a muscle-redundancy solver needs, on one time grid.

A problem couples the net generalized forces of inverse dynamics (``joint_moments``) with the
musculotendon geometry (moment arms, lengths, velocities) and the muscle parameters of one model,
plus optional reserve/residual actuators and EMG. Solvers read it; nothing in it is modified.

The constraint every static solver satisfies per frame ``k`` and tracked coordinate ``j`` is

    sum_i  r_kij * F_ki  +  sum_a  s_aj * f_opt,a * c_ka  =  tau_kj

with ``r`` the moment arms (m, or 1 for translational coordinates), ``F`` the musculotendon
forces (N), ``c`` the actuator controls and ``tau`` the inverse-dynamics generalized forces.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from ..data.kinematics import JointMoments, Kinematics
from ..data.muscles import MuscleParameters, MusculotendonGeometry
from ..data.timeseries import TimeSeries
from ..errors import ChannelError, DataQualityWarning
from .actuators import CoordinateActuatorSpec

__all__ = ["MuscleProblem", "PreparedProblem"]

#: Generalized forces smaller than this (N*m or N) count as "unloaded" when a coordinate has no
#: muscle or actuator: such a coordinate is dropped from the constraints without failing frames.
UNLOADED_TOLERANCE = 1e-6


@dataclass(frozen=True, eq=False)
class MuscleProblem:
    """Inputs of a muscle-redundancy solve.

    Parameters
    ----------
    joint_moments : JointMoments
        Inverse-dynamics generalized forces, one channel per coordinate named after it
        (``knee_angle_r``; the OpenSim suffixes ``_moment``/``_force`` are accepted and stripped),
        N*m or N, shape (n_frames, n_coordinates).
    geometry : MusculotendonGeometry
        Lengths (m), lengthening velocities (m/s) and moment arms of shape
        (n_frames, n_muscles, n_geometry_coordinates), m, on the same time grid.
    muscles : MuscleParameters
        Parameters of (at least) the muscles of ``geometry``.
    kinematics : Kinematics, optional
        Coordinates and speeds on the same time grid (used by solvers that need them and for
        provenance).
    actuators : sequence of CoordinateActuatorSpec
        Reserve and residual actuators (see :mod:`myoforce.solvers.actuators`).
    emg : TimeSeries, optional
        EMG envelopes, on the frames or at their own rate over a span that covers the frames:
        normalized (1) with one channel per muscle they are measured on, or (the EMG-driven
        model, which needs the EMG rate) in V with one channel per recorded channel.
    floating_base : sequence of str
        Coordinates of the floating base (``pelvis_tx`` ...). Muscles cannot balance them; they
        are tracked only when an actuator acts on them (residual actuators), otherwise dropped
        and reported in the solution message.
    coordinates : sequence of str, optional
        The coordinates to track; default: every coordinate of ``joint_moments`` (minus an
        unactuated floating base).
    """

    joint_moments: JointMoments
    geometry: MusculotendonGeometry
    muscles: MuscleParameters
    kinematics: Kinematics | None = None
    actuators: tuple[CoordinateActuatorSpec, ...] = ()
    emg: TimeSeries | None = None
    floating_base: tuple[str, ...] = ()
    coordinates: tuple[str, ...] | None = None

    def __post_init__(self):
        object.__setattr__(self, "actuators", tuple(self.actuators))
        object.__setattr__(self, "floating_base", tuple(self.floating_base))
        if self.coordinates is not None:
            object.__setattr__(self, "coordinates", tuple(self.coordinates))

    @property
    def time(self) -> np.ndarray:
        return self.joint_moments.time

    @property
    def n_frames(self) -> int:
        return int(self.joint_moments.time.shape[0])

    @property
    def muscle_names(self) -> tuple[str, ...]:
        return self.geometry.muscles

    def prepare(self) -> "PreparedProblem":
        """Validate the inputs and build the per-frame arrays solvers use.

        Raises
        ------
        TypeError
            A field has the wrong type.
        ChannelError
            A moment channel names a coordinate the geometry lacks, or a muscle of the geometry
            has no parameters.
        ValueError
            Time grids differ, arrays are not finite, an actuator names an unknown coordinate.
        """
        return _prepare(self)


def _strip(label: str) -> str:
    for suffix in ("_moment", "_force"):
        if label.endswith(suffix):
            return label[: -len(suffix)]
    return label


@dataclass(frozen=True, eq=False)
class PreparedProblem:
    """Validated arrays of a :class:`MuscleProblem` (internal to the solvers).

    Attributes
    ----------
    time : ndarray of shape (n_frames,), s
    coordinates : tuple of str
        Tracked coordinates, length n_coordinates.
    tau : ndarray of shape (n_frames, n_coordinates), N*m or N
    moment_arms : ndarray of shape (n_frames, n_muscles, n_coordinates), m
    actuator_map : ndarray of shape (n_actuators, n_coordinates)
        Generalized force per unit actuator force (the actuator's gain, ±1, where it acts).
    dropped : tuple of str
        Coordinates of the moments that are not tracked, with the reason in ``notes``.
    """

    problem: MuscleProblem
    time: np.ndarray
    coordinates: tuple[str, ...]
    coordinate_units: tuple[str, ...]
    tau: np.ndarray
    moment_arms: np.ndarray
    muscles: MuscleParameters
    lengths: np.ndarray
    velocities: np.ndarray
    actuators: tuple[CoordinateActuatorSpec, ...]
    actuator_map: np.ndarray
    dropped: tuple[str, ...] = ()
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def n_frames(self) -> int:
        return int(self.time.shape[0])

    @property
    def n_muscles(self) -> int:
        return self.muscles.n_muscles

    @property
    def n_actuators(self) -> int:
        return len(self.actuators)


def _prepare(p: MuscleProblem) -> PreparedProblem:
    if not isinstance(p.joint_moments, JointMoments):
        raise TypeError(f"MuscleProblem.joint_moments must be JointMoments, got {type(p.joint_moments).__name__}")
    if not isinstance(p.geometry, MusculotendonGeometry):
        raise TypeError(f"MuscleProblem.geometry must be MusculotendonGeometry, got {type(p.geometry).__name__}")
    if not isinstance(p.muscles, MuscleParameters):
        raise TypeError(f"MuscleProblem.muscles must be MuscleParameters, got {type(p.muscles).__name__}")
    if p.kinematics is not None and not isinstance(p.kinematics, Kinematics):
        raise TypeError(f"MuscleProblem.kinematics must be Kinematics or None, got {type(p.kinematics).__name__}")
    for a in p.actuators:
        if not isinstance(a, CoordinateActuatorSpec):
            raise TypeError(f"MuscleProblem.actuators must hold CoordinateActuatorSpec, got {type(a).__name__}")

    mom = p.joint_moments.moments
    t = mom.time
    geo = p.geometry

    def _check_grid(other: np.ndarray, what: str) -> None:
        if other.shape != t.shape or not np.allclose(other, t, rtol=0.0, atol=1e-6):
            span = lambda x: f"{x.shape[0]} frames {x[0]:.6g}-{x[-1]:.6g} s" if x.size else "0 frames"
            raise ValueError(
                f"MuscleProblem: {what} time grid ({span(other)}) differs from the joint moments "
                f"({span(t)}); resample both onto one grid first (e.g. the moments' grid)"
            )

    _check_grid(geo.time, "geometry")
    if p.kinematics is not None:
        _check_grid(p.kinematics.time, "kinematics")
    if p.emg is not None and not (p.emg.time[0] <= t[0] + 1e-6 and p.emg.time[-1] >= t[-1] - 1e-6):
        _check_grid(p.emg.time, "EMG")  # neither on the frames nor covering them

    # moments channel -> coordinate name
    mom_coords = tuple(_strip(x) for x in mom.labels)
    if len(set(mom_coords)) != len(mom_coords):
        raise ValueError(f"joint moments: channels {mom.labels} name some coordinate twice")
    geo_index = {c: j for j, c in enumerate(geo.coordinates)}
    act_coords = {a.coordinate for a in p.actuators}
    unknown_act = sorted(act_coords - set(mom_coords))
    if unknown_act:
        raise ValueError(
            f"actuators act on coordinates {unknown_act} that have no joint-moment channel "
            f"(moments have {len(mom_coords)}: {', '.join(mom_coords[:8])}...)"
        )
    wanted = mom_coords if p.coordinates is None else tuple(p.coordinates)
    for c in wanted:
        if c not in mom_coords:
            raise ChannelError(f"coordinate {c!r} requested but not among the joint moments {mom_coords[:8]}...")
    # only the coordinates to be tracked must be known to the geometry (coordinates= selects them)
    missing = [c for c in wanted if c not in geo_index and c not in act_coords and c not in p.floating_base]
    if missing:
        raise ChannelError(
            f"joint moments for coordinates {missing} that the musculotendon geometry (model) lacks "
            f"(geometry has {len(geo.coordinates)}: {', '.join(geo.coordinates[:10])}"
            f"{', ...' if len(geo.coordinates) > 10 else ''})"
        )
    # muscles: parameters in geometry order
    try:
        params = p.muscles.subset(geo.muscles)
    except ChannelError as exc:
        raise ChannelError(f"geometry muscle without parameters: {exc}") from None

    tau_all = np.asarray(mom.values, dtype=float)
    if not np.all(np.isfinite(tau_all)):
        bad = [mom.labels[j] for j in np.flatnonzero(~np.isfinite(tau_all).all(axis=0))]
        raise ValueError(f"joint moments contain NaN in channels {bad}")
    ma_all = np.asarray(geo.moment_arms, dtype=float)
    if not np.all(np.isfinite(ma_all)):
        raise ValueError("geometry moment arms contain NaN or infinite values")

    keep, dropped, notes = [], [], []
    for c in wanted:
        j = mom_coords.index(c)
        spanned = c in geo_index and np.any(ma_all[:, :, geo_index[c]] != 0.0)
        if c in p.floating_base and c not in act_coords:
            dropped.append(c)
            notes.append(f"{c}: floating-base coordinate without residual actuator, not tracked")
            continue
        if not spanned and c not in act_coords:
            if np.max(np.abs(tau_all[:, j])) <= UNLOADED_TOLERANCE:
                dropped.append(c)
                notes.append(f"{c}: no muscle or actuator and no load, not tracked")
                continue
            warnings.warn(
                f"coordinate {c!r} carries up to {np.max(np.abs(tau_all[:, j])):.3g} "
                f"{mom.units[j]} but no muscle crosses it and no actuator acts on it: frames where it "
                "is loaded are infeasible",
                DataQualityWarning,
                stacklevel=3,
            )
            notes.append(f"{c}: loaded but no muscle or actuator")
        keep.append(c)
    n_f, n_m = ma_all.shape[0], ma_all.shape[1]
    R = np.zeros((n_f, n_m, len(keep)))
    for k, c in enumerate(keep):
        if c in geo_index:
            R[:, :, k] = ma_all[:, :, geo_index[c]]
    tau = tau_all[:, [mom_coords.index(c) for c in keep]]
    S = np.zeros((len(p.actuators), len(keep)))
    for a_i, a in enumerate(p.actuators):
        if a.coordinate in keep:
            S[a_i, keep.index(a.coordinate)] = a.gain
    lengths = np.asarray(geo.lengths.values, dtype=float)
    velocities = np.asarray(geo.velocities.values, dtype=float)
    return PreparedProblem(
        problem=p,
        time=np.asarray(t, dtype=float),
        coordinates=tuple(keep),
        coordinate_units=tuple(mom.units[mom_coords.index(c)] for c in keep),
        tau=tau,
        moment_arms=R,
        muscles=params,
        lengths=lengths,
        velocities=velocities,
        actuators=p.actuators,
        actuator_map=S,
        dropped=tuple(dropped),
        notes=tuple(notes),
    )
