"""The input of the EMG-driven model: one trial as data (private to :mod:`.emg_driven`, which
re-exports :class:`EMGDrivenTrial`).

A trial is what the model reads, already prepared (the application layer,
:mod:`myoforce.pipeline.emg_driven`, makes it from C3D/IK/GRF files): the EMG envelopes at the
EMG rate, and on the kinematics frames the inverse-dynamics moments and the musculotendon
geometry, every time on one clock.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from ..data.kinematics import JointMoments
from ..data.muscles import MusculotendonGeometry
from ..data.timeseries import TimeSeries
from ..errors import ChannelError

__all__ = ["EMGDrivenTrial"]

#: Frame times of the moments and of the geometry may differ by this much (s).
_GRID_TOLERANCE = 1e-6


@dataclass(frozen=True, eq=False)
class EMGDrivenTrial:
    """One trial ready for :class:`~myoforce.solvers.emg_driven.EMGDrivenModel` (no file, no OpenSim).

    Parameters
    ----------
    name : str
        Used in messages and in the calibration report.
    envelopes : TimeSeries of shape (n_samples, n_channels), V
        EMG envelopes (rectified, low-passed; non-negative) of the recorded channels, labelled
        by channel name, uniformly sampled at the EMG rate. They must cover the frames; samples
        before the first frame warm the neural filter up.
    joint_moments : JointMoments
        Inverse-dynamics moments on the frames (N*m or N), one channel per coordinate named after
        it (the suffixes ``_moment``/``_force`` are accepted).
    geometry : MusculotendonGeometry
        Lengths (m), lengthening velocities (m/s) and moment arms (m) of the muscles on the same
        frames and clock as ``joint_moments``.
    quality : mapping channel -> {"ok", "flat", "saturated"}, optional
        Channel checks made with the envelopes; a channel not listed counts as "ok". A mapped
        channel that is not "ok" in a calibration trial excludes its muscle.

    Raises
    ------
    TypeError
        A field has the wrong type.
    ValueError
        The envelopes are not uniformly sampled, the moments and the geometry are on different
        frames, or the frames extend beyond the EMG.
    """

    name: str
    envelopes: TimeSeries
    joint_moments: JointMoments
    geometry: MusculotendonGeometry
    quality: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self):
        for attr, cls in (("envelopes", TimeSeries), ("joint_moments", JointMoments),
                          ("geometry", MusculotendonGeometry)):
            if not isinstance(getattr(self, attr), cls):
                raise TypeError(f"EMGDrivenTrial.{attr} must be {cls.__name__}, "
                                f"got {type(getattr(self, attr)).__name__}")
        object.__setattr__(self, "quality", dict(self.quality))
        if self.envelopes.rate is None:
            raise ValueError(f"trial {self.name}: the EMG envelopes are not uniformly sampled")
        t, tg = self.joint_moments.time, self.geometry.time
        if t.shape != tg.shape or not np.allclose(t, tg, rtol=0.0, atol=_GRID_TOLERANCE):
            raise ValueError(f"trial {self.name}: joint moments ({t.size} frames) and musculotendon geometry "
                             f"({tg.size} frames) are not on the same frames")
        if t.size < 2:
            raise ValueError(f"trial {self.name}: needs at least 2 frames, got {t.size}")
        self.frame_positions()  # ValueError when the frames extend beyond the EMG

    # ------------------------------------------------------------------ times
    @property
    def emg_time(self) -> np.ndarray:
        """EMG sample times, s, shape (n_samples,)."""
        return self.envelopes.time

    @property
    def emg_rate(self) -> float:
        """EMG rate, Hz."""
        return float(self.envelopes.rate)

    @property
    def frame_time(self) -> np.ndarray:
        """Frame times, s, shape (n_frames,)."""
        return self.geometry.time

    @property
    def frame_rate(self) -> float:
        """Frame rate, Hz (from the median frame step)."""
        return float(1.0 / np.median(np.diff(self.frame_time)))

    @property
    def muscles(self) -> tuple:
        """Muscles with geometry."""
        return self.geometry.muscles

    def frame_positions(self) -> tuple[np.ndarray, np.ndarray]:
        """(index, weight) of each frame among the EMG samples (linear interpolation): frame f
        sits at (1 - w) sample i + w sample i + 1."""
        emg_time, rate, frame_time = self.emg_time, self.emg_rate, self.frame_time
        pos = (frame_time - emg_time[0]) * rate
        if pos[0] < -1e-6 or pos[-1] > len(emg_time) - 1 + 1e-6:
            raise ValueError(f"trial {self.name}: kinematics {frame_time[0]:.3f}-{frame_time[-1]:.3f} s "
                             f"extend beyond the EMG {emg_time[0]:.3f}-{emg_time[-1]:.3f} s")
        pos = np.clip(pos, 0, len(emg_time) - 1)
        idx = np.minimum(np.floor(pos + 1e-9).astype(int), len(emg_time) - 2)
        w = np.clip(pos - idx, 0.0, 1.0)
        w[w < 1e-9] = 0.0
        return idx, w

    # ------------------------------------------------------------------ arrays
    def moments(self, coordinates: Sequence[str]) -> np.ndarray:
        """Inverse-dynamics moments of ``coordinates``, shape (n_frames, n_coordinates), N*m or N.

        Raises
        ------
        ChannelError
            A coordinate has no moment channel.
        """
        mom = self.joint_moments.moments
        cols = []
        for c in coordinates:
            label = next((x for x in (c, f"{c}_moment", f"{c}_force") if x in mom.labels), None)
            if label is None:
                raise ChannelError(f"trial {self.name}: no joint moment of coordinate {c!r} "
                                   f"(the moments have {', '.join(mom.labels[:10])})")
            cols.append(mom.channel(label))
        return np.column_stack(cols)

    def _muscle_columns(self, muscles: Sequence[str]) -> list[int]:
        idx = {mu: i for i, mu in enumerate(self.muscles)}
        missing = [mu for mu in muscles if mu not in idx]
        if missing:
            raise ChannelError(f"trial {self.name}: no geometry for muscle(s) {missing}")
        return [idx[mu] for mu in muscles]

    def lengths(self, muscles: Sequence[str]) -> np.ndarray:
        """Musculotendon lengths, shape (n_frames, n_muscles), m."""
        return np.asarray(self.geometry.lengths.values)[:, self._muscle_columns(muscles)]

    def velocities(self, muscles: Sequence[str]) -> np.ndarray:
        """Musculotendon lengthening velocities, shape (n_frames, n_muscles), m/s."""
        return np.asarray(self.geometry.velocities.values)[:, self._muscle_columns(muscles)]

    def moment_arms(self, muscles: Sequence[str], coordinates: Sequence[str]) -> np.ndarray:
        """Moment arms, shape (n_frames, n_muscles, n_coordinates), m.

        Raises
        ------
        ChannelError
            A muscle or a coordinate is absent from the geometry.
        """
        geo = self.geometry
        missing = [c for c in coordinates if c not in geo.coordinates]
        if missing:
            raise ChannelError(f"trial {self.name}: the musculotendon geometry has no moment arms about {missing} "
                               f"(it has {', '.join(geo.coordinates)})")
        k = [geo.coordinates.index(c) for c in coordinates]
        return np.asarray(geo.moment_arms)[:, self._muscle_columns(muscles), :][:, :, k]
