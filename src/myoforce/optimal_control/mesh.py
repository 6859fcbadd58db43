"""Collocation meshes: mesh points, collocation points, and interpolation to and from a trial's frames.

A mesh is the increasing sequence of *mesh points* t_0 < ... < t_N (N intervals). The
*collocation points* ("grid") are where states, controls and path constraints are evaluated:

* trapezoidal: the mesh points (N + 1 points);
* Hermite–Simpson: the mesh points and the interval midpoints, in time order (2N + 1 points;
  even grid index = mesh point, odd = midpoint).

Problem data given on a trial's frames (joint moments, musculotendon lengths ...) are carried to
the grid by linear interpolation in time (exact where a grid point is a frame), and solutions
are carried back the same way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["SCHEMES", "Mesh", "mesh_from_frames", "mesh_from_interval", "linear_interpolation_weights",
           "interpolate", "snap_tolerance"]

#: transcription schemes of :mod:`myoforce.optimal_control.collocation`
SCHEMES = ("trapezoidal", "hermite-simpson")


@dataclass(frozen=True, eq=False)
class Mesh:
    """Mesh points of one phase and the scheme that defines its collocation points.

    Parameters
    ----------
    mesh_points : ndarray of shape (n_intervals + 1,), s
        Strictly increasing.
    scheme : {"trapezoidal", "hermite-simpson"}
    """

    mesh_points: np.ndarray
    scheme: str

    def __post_init__(self):
        t = np.array(self.mesh_points, dtype=float, copy=True).reshape(-1)
        if self.scheme not in SCHEMES:
            raise ValueError(f"scheme must be one of {SCHEMES}, got {self.scheme!r}")
        if t.size < 2:
            raise ValueError(f"a mesh needs at least 2 mesh points (1 interval), got {t.size}")
        if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise ValueError("mesh points must be finite and strictly increasing")
        t.setflags(write=False)
        object.__setattr__(self, "mesh_points", t)

    @property
    def n_intervals(self) -> int:
        return int(self.mesh_points.size - 1)

    @property
    def intervals(self) -> np.ndarray:
        """Interval lengths h_k, s, shape (n_intervals,)."""
        return np.diff(self.mesh_points)

    @property
    def grid(self) -> np.ndarray:
        """Collocation points, s: shape (n_intervals + 1,) or (2 n_intervals + 1,)."""
        t = self.mesh_points
        if self.scheme == "trapezoidal":
            return t.copy()
        g = np.empty(2 * t.size - 1)
        g[0::2] = t
        g[1::2] = 0.5 * (t[:-1] + t[1:])
        return g

    @property
    def n_grid(self) -> int:
        return self.n_intervals + 1 if self.scheme == "trapezoidal" else 2 * self.n_intervals + 1

    @property
    def mesh_index(self) -> np.ndarray:
        """Grid index of each mesh point, shape (n_intervals + 1,)."""
        step = 1 if self.scheme == "trapezoidal" else 2
        return np.arange(0, self.n_grid, step)


def mesh_from_frames(time, scheme: str) -> Mesh:
    """The mesh whose collocation points are a trial's frames (as far as the scheme allows).

    Trapezoidal: every frame is a mesh point. Hermite–Simpson: frames 0, 2, 4, ... are mesh points
    and the odd frames the midpoints (exactly, on a uniform frame grid); with an even number of
    frames the last frame is a mesh point too, and the midpoint of that last interval lies
    between two frames.
    """
    t = np.asarray(time, dtype=float).reshape(-1)
    if scheme == "trapezoidal":
        return Mesh(t, scheme)
    if t.size < 2:
        raise ValueError(f"a mesh needs at least 2 frames, got {t.size}")
    idx = list(range(0, t.size, 2))
    if idx[-1] != t.size - 1:
        idx.append(t.size - 1)
    return Mesh(t[idx], scheme)


def mesh_from_interval(initial_time: float, final_time: float, interval: float, scheme: str) -> Mesh:
    """A uniform mesh on [initial_time, final_time] with intervals of at most ``interval`` s.

    The number of intervals is ``ceil((final_time - initial_time) / interval)`` (as Moco's
    ``mesh_interval``: 0.48–1.61 s at 0.02 s gives 57 intervals).
    """
    if not (interval > 0 and math.isfinite(interval)):
        raise ValueError(f"mesh_interval must be a positive number of seconds, got {interval!r}")
    span = float(final_time) - float(initial_time)
    if not span > 0:
        raise ValueError(f"final time {final_time} must be after initial time {initial_time}")
    n = max(1, int(math.ceil(span / float(interval) - 1e-9)))
    return Mesh(np.linspace(float(initial_time), float(final_time), n + 1), scheme)


def linear_interpolation_weights(source, target, snap: float = 0.0):
    """Indices and weights that interpolate linearly from ``source`` times to ``target`` times.

    ``snap`` (s): a target within this distance of a source time takes that sample exactly
    (weight 0 or 1). With a mesh made from frames whose stamps are rounded in the file
    (0.5, 0.517, 0.533 s), a Hermite–Simpson midpoint is 0.5 ms from its frame: snapping makes
    the point use, and give back, the frame's own values.

    Returns
    -------
    left : ndarray of int, shape (n_target,)
    weight : ndarray, shape (n_target,)
        ``value(target) = (1 - weight) value[left] + weight value[left + 1]``; exact (weight 0 or
        1) where a target time equals a source time to 1e-9 s.

    Raises
    ------
    ValueError
        A target time outside the source span (by more than 1e-9 s).
    """
    s = np.asarray(source, dtype=float).reshape(-1)
    q = np.asarray(target, dtype=float).reshape(-1)
    if s.size == 1:
        if np.any(np.abs(q - s[0]) > 1e-9):
            raise ValueError("cannot interpolate from a single time")
        return np.zeros(q.size, dtype=int), np.zeros(q.size)
    if q.size and (q.min() < s[0] - 1e-9 or q.max() > s[-1] + 1e-9):
        raise ValueError(f"times {q.min():.6g}-{q.max():.6g} s lie outside the data span {s[0]:.6g}-{s[-1]:.6g} s")
    left = np.clip(np.searchsorted(s, q, side="right") - 1, 0, s.size - 2)
    w = (q - s[left]) / (s[left + 1] - s[left])
    w = np.clip(w, 0.0, 1.0)
    tol = max(float(snap), 1e-9)
    w[np.abs(q - s[left]) <= tol] = 0.0
    at_right = np.abs(q - s[left + 1]) <= tol
    w[at_right] = 1.0
    return left, w


def snap_tolerance(frame_time) -> float:
    """A quarter of the smallest frame step, s: how far a collocation point may lie from a frame
    and still be that frame (see :func:`linear_interpolation_weights`)."""
    t = np.asarray(frame_time, dtype=float).reshape(-1)
    return 0.25 * float(np.min(np.diff(t))) if t.size > 1 else 0.0


def interpolate(source, values, target, snap: float = 0.0) -> np.ndarray:
    """Linear interpolation along axis 0 of ``values`` (any trailing shape) from ``source`` to ``target``."""
    left, w = linear_interpolation_weights(source, target, snap)
    v = np.asarray(values, dtype=float)
    shape = (-1,) + (1,) * (v.ndim - 1)
    return (1.0 - w).reshape(shape) * v[left] + w.reshape(shape) * v[np.minimum(left + 1, v.shape[0] - 1)]
