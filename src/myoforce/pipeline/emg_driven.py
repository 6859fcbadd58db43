"""EMG-driven workflows: calibrate a subject's EMG-driven model on trials, predict other trials.

The application layer of :class:`myoforce.solvers.emg_driven.EMGDrivenModel` (which takes
prepared data only). One function per workflow:

* :func:`calibrate_emg_driven` -- prepare the calibration trials, fit the model, score it on
  those trials and (``out=``) write the parameter file;
* :func:`predict_emg_driven` -- prepare one trial, predict it with saved or in-memory parameters,
  score it against inverse dynamics, optionally drive the knee forward dynamics with the
  predicted moment (``forward_shank=True``) and (``out=``) write the outputs.

Trial preparation (:func:`prepare_trial`, OpenSim in the calling process): the C3D's EMG
(envelope preset, negative undershoot clipped to 0, flat/saturated channel checks), the IK
``.mot`` (coupled coordinates dropped, 6 Hz low-pass and derivatives), inverse dynamics with the
GRF ``.mot``, musculotendon geometry on the same filtered kinematics, and the kinematics put on
the C3D clock.

Time alignment: OpenSim files exported from a gait-lab trial (IK ``*_kinematics.mot``, GRF
``*_kinetics.mot``, the ``.trc``) are often re-zeroed at the start of the exported window while
the C3D keeps the capture's clock (docs/decisions.md). The ``.trc`` header keeps the original
first frame, ``OrigDataStartFrame`` (1-based), so a file time t corresponds to the C3D time
``t + (OrigDataStartFrame - 1) / DataRate``. The offset is checked against the C3D foot-strike
events (a re-zeroed window usually starts at one).

Output layout (every file written atomically, :mod:`myoforce.io.atomic`):

* calibration, ``out=PATH``: ``PATH`` (JSON: ``format`` ``"myoforce-emg-driven-parameters"``,
  ``version`` 1, ``parameters`` (:meth:`EMGDrivenParameters.as_dict`, units in ``units``),
  ``calibration_report``) and ``PATH`` with suffix ``.report.md`` (the report as Markdown);
* prediction, ``out=DIR`` (created if missing): ``DIR/moments.sto`` (``<coordinate>_model``,
  ``<coordinate>_id``, N*m), ``DIR/activations.sto`` (1), ``DIR/forces.sto`` (N), one column per
  driven muscle, ``DIR/metrics.json`` (agreement with inverse dynamics, time alignment, forward
  shank-foot metrics), ``DIR/report.md``; with ``forward_shank=True`` also
  ``DIR/forward_shank.sto`` (``<knee>_model``, ``<knee>_id_driven``, ``<knee>_ik``, rad); with
  ``contact=True`` also ``DIR/contact_forces.sto`` (the joint reaction loads of the joints of the
  calibrated coordinates on the child body in its frame, OpenSim JointReaction columns: N, N*m, m)
  and, for a knee, ``DIR/knee_compartments.sto`` (medial, lateral, compressive, N). Every
  time column is on the C3D clock.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..data.kinematics import JointMoments, Kinematics
from ..data.muscles import MusculotendonGeometry
from ..data.timeseries import TimeSeries
from ..data.trial import Trial
from ..data.limits import DEFAULT_PLAUSIBLE_MAGNITUDE, check_rate
from ..errors import ChannelError, DataQualityWarning, InputFileError, ModelError
from ..io.files import read_input_bytes
from .problem import ActuatorPolicy
from ..solvers.emg_driven import (
    CHANNEL_JOIN,
    CalibrationReport,
    EMGDrivenModel,
    EMGDrivenParameters,
    EMGDrivenPrediction,
    EMGDrivenTrial,
)

__all__ = [
    "calibrate_emg_driven", "predict_emg_driven", "EMGDrivenCalibration", "EMGDrivenPredictionResult",
    "TrialFiles", "PreparedTrial", "trial_files", "prepare_trial", "kinematics_time_offset", "channel_quality",
    "default_mapping", "CHANNEL_ABBREVIATIONS", "moment_metrics", "prediction_metrics", "shank_agreement",
    "write_parameters", "read_parameters", "write_calibration", "write_prediction", "prediction_markdown",
    "METRIC_UNITS", "CONTACT_THRESHOLD", "DEFAULT_BODY_MASS",
    "EMG_DRIVEN_POLICY", "driven_muscles", "envelopes_on_kinematics_clock", "emg_driven_problem", "driven_joints",
    "EMGDrivenContact", "emg_driven_contact", "contact_summary",
]

#: Units of the moment metrics (``metrics.json`` -> ``units``).
METRIC_UNITS = {"R": "1", "ME": "N*m", "RMSE": "N*m", "RMSE_per_body_mass": "N*m/kg", "nRMSE_percent_of_peak": "%"}
#: Vertical GRF below which a foot counts as unloaded (N): the contact threshold of the external loads.
CONTACT_THRESHOLD = 20.0
#: Body mass used for RMSE / body mass when the parameters name none (kg).
DEFAULT_BODY_MASS = 75.0

#: Gait-lab EMG channel abbreviations -> Rajagopal 2015 / gait2392 muscle stem (side suffix added).
CHANNEL_ABBREVIATIONS = {
    "gracilis": "grac", "semimem": "semimem", "semiten": "semiten", "bifeml": "bflh", "bflh": "bflh",
    "vasmed": "vasmed", "vaslat": "vaslat", "vasint": "vasint", "rf": "recfem", "recfem": "recfem",
    "medgas": "gasmed", "gasmed": "gasmed", "latgas": "gaslat", "gaslat": "gaslat", "tfl": "tfl",
    "tibant": "tibant", "peronl": "perlong", "perlong": "perlong", "soleus": "soleus",
    "addmag": "addmagMid", "gmax": "glmax2", "gmed": "glmed2", "sartorius": "sart", "sart": "sart",
}


@dataclass(frozen=True)
class TrialFiles:
    """The files of one trial. ``kinematics`` (IK .mot) and ``grf`` (GRF .mot) are required;
    ``trc`` (for ``OrigDataStartFrame``) and ``time_offset`` (s, file time -> C3D time) optional."""

    c3d: Path
    kinematics: Path
    grf: Path
    trc: Path | None = None
    time_offset: float | None = None

    @property
    def name(self) -> str:
        return self.c3d.stem


def trial_files(c3d, *, kinematics=None, grf=None, trc=None, time_offset=None) -> TrialFiles:
    """Files of a trial; missing ones are looked for next to the C3D as ``<stem>_kinematics.mot``,
    ``<stem>_kinetics.mot`` and ``<stem>.trc``.

    Raises
    ------
    InputFileError
        The C3D, or a kinematics/GRF file that was neither given nor found, does not exist.
    """
    c3d = Path(c3d)
    if not c3d.is_file():
        raise InputFileError(c3d, "C3D file not found")
    stem = c3d.with_suffix("")
    kin = Path(kinematics) if kinematics is not None else Path(f"{stem}_kinematics.mot")
    g = Path(grf) if grf is not None else Path(f"{stem}_kinetics.mot")
    for p, what in ((kin, "kinematics (IK .mot)"), (g, "ground reactions (GRF .mot)")):
        if not p.is_file():
            raise InputFileError(p, f"{what} of trial {c3d.name} not found (pass it explicitly)")
    t = Path(trc) if trc is not None else Path(f"{stem}.trc")
    return TrialFiles(c3d, kin, g, t if t.is_file() else None, time_offset)


def kinematics_time_offset(files: TrialFiles, trial: Trial, kinematics_time: np.ndarray) -> tuple[float, str]:
    """Seconds to add to the kinematics/GRF file time to get the C3D time, and how it was found."""
    if files.time_offset is not None:
        return float(files.time_offset), "given"
    emg_t0 = float(trial.emg.time[0])
    if files.trc is not None:
        from ..io.trc import read_trc_header

        h = read_trc_header(files.trc)
        try:
            start = float(h["OrigDataStartFrame"])
            rate = float(h.get("OrigDataRate") or h["DataRate"])
        except (KeyError, ValueError):
            raise InputFileError(files.trc, "header lacks OrigDataStartFrame/DataRate, needed to align the "
                                 "kinematics with the C3D clock (pass time_offset)") from None
        offset = (start - 1.0) / rate
        how = f"trc OrigDataStartFrame {start:g} at {rate:g} Hz"
        strikes = [t for t, lab in zip(trial.events.times, trial.events.labels) if "strike" in lab.lower()]
        if strikes and kinematics_time[0] == 0.0:
            near = min(strikes, key=lambda t: abs(t - offset))
            if abs(near - offset) > 1.5 / rate:
                warnings.warn(f"{files.trc.name}: OrigDataStartFrame puts the kinematics start at {offset:.4f} s "
                              f"but the nearest C3D foot strike is at {near:.4f} s", DataQualityWarning, stacklevel=3)
        return offset, how
    t_end = float(trial.emg.time[-1])
    if kinematics_time[0] >= emg_t0 - 1e-9 and kinematics_time[-1] <= t_end + 1e-9:
        return 0.0, "kinematics already on the C3D clock"
    raise InputFileError(files.kinematics, f"kinematics time {kinematics_time[0]:.3f}-{kinematics_time[-1]:.3f} s "
                         f"is not on the C3D clock ({emg_t0:.3f}-{t_end:.3f} s) and no .trc with "
                         "OrigDataStartFrame was found; pass time_offset")


def channel_quality(raw: TimeSeries, envelopes: TimeSeries, *, flat_fraction: float,
                    saturation_fraction: float) -> dict[str, str]:
    """"ok", "flat" or "saturated" per channel.

    flat: envelope peak below ``flat_fraction`` times the median envelope peak of all channels;
    saturated: more than ``saturation_fraction`` of the raw samples at the channel's own minimum
    or maximum value (a clipped amplifier or A/D converter).
    """
    peaks = np.max(envelopes.values, axis=0)
    ref = float(np.median(peaks))
    out = {}
    for j, lab in enumerate(raw.labels):
        x = raw.values[:, j]
        span = float(x.max() - x.min())
        at_rail = np.mean((x >= x.max() - 1e-9 * max(span, 1e-300)) | (x <= x.min() + 1e-9 * max(span, 1e-300)))
        if span == 0 or not (peaks[j] >= flat_fraction * ref):
            out[lab] = "flat"
        elif at_rail > saturation_fraction:
            out[lab] = "saturated"
        else:
            out[lab] = "ok"
    return out


def default_mapping(channels: Sequence[str], model_muscles: Sequence[str], side: str) -> dict[str, str]:
    """Model muscle -> EMG channel from :data:`CHANNEL_ABBREVIATIONS` (channels not recognised are
    left out; a recognised channel whose muscle the model lacks is left out too)."""
    out = {}
    names = set(model_muscles)
    for ch in channels:
        key = ch.lower().replace(" ", "").replace("_", "")
        stem = CHANNEL_ABBREVIATIONS.get(key)
        if stem and f"{stem}_{side}" in names:
            out[f"{stem}_{side}"] = ch
    return out


@dataclass(frozen=True, eq=False)
class PreparedTrial:
    """One trial prepared from its files: what the model reads and where it came from.

    Attributes
    ----------
    data : EMGDrivenTrial
        Envelopes (V, C3D clock), inverse-dynamics moments and musculotendon geometry on the
        frames (C3D clock), channel checks.
    raw_emg : TimeSeries
        The selected C3D EMG channels, V.
    kinematics : Kinematics
        Low-pass filtered coordinates with derivatives on the kinematics file's clock, as
        inverse dynamics and the geometry used them (the forward knee simulation reuses them).
    files : TrialFiles
    time_offset : float, s
        Added to the kinematics/GRF file time to get the C3D time.
    time_offset_source : str
    inverse_dynamics : JointMoments, optional
        Inverse-dynamics generalized forces of every coordinate on the kinematics frames (file
        clock), for the muscle problem of the whole model (:func:`emg_driven_problem`).
    """

    data: EMGDrivenTrial
    raw_emg: TimeSeries
    kinematics: Kinematics
    files: TrialFiles
    time_offset: float
    time_offset_source: str
    inverse_dynamics: JointMoments | None = None

    @property
    def name(self) -> str:
        return self.data.name

    @property
    def time_alignment(self) -> str:
        """``"+5.14167 s (trc OrigDataStartFrame 618 at 120 Hz)"``."""
        return f"{self.time_offset:+.5f} s ({self.time_offset_source})"


def _on_clock(ts: TimeSeries, time: np.ndarray) -> TimeSeries:
    return TimeSeries(time, ts.values, ts.labels, ts.units, frame=ts.frame, name=ts.name)


def prepare_trial(model, files: TrialFiles, *, coordinates: Sequence[str], muscles: Sequence[str],
                  channels: Sequence[str], envelope="hp30_lp6_o4", lowpass: float | None = 6.0,
                  flat_fraction: float = 0.02, saturation_fraction: float = 0.01,
                  c3d: Trial | None = None) -> PreparedTrial:
    """Read, align and process one trial (OpenSim runs here, in the calling process).

    Parameters
    ----------
    model : OsimModel
    files : TrialFiles
    coordinates : sequence of str
        Coordinates whose moments are modelled (``knee_angle_l``).
    muscles : sequence of str
        Muscles to compute geometry for.
    channels : sequence of str
        EMG channels needed; ChannelError if the C3D lacks one.
    envelope : str or EnvelopePipeline
    lowpass : float or None, Hz
        Kinematics and GRF low-pass for inverse dynamics (the geometry uses the same filtered
        kinematics).
    flat_fraction, saturation_fraction : float
        Channel checks (:func:`channel_quality`).
    c3d : Trial, optional
        ``files.c3d`` already read.

    Raises
    ------
    ChannelError
        The C3D has no EMG or lacks a channel.
    InputFileError
        The EMG is not uniformly sampled, or the kinematics cannot be put on the C3D clock.
    ModelError
        A coordinate is not an independent coordinate of the model.
    """
    from ..io.c3d import read_c3d
    from ..model.geometry import musculotendon_geometry
    from ..model.id import inverse_dynamics, read_kinematics
    from ..model.ik import differentiate_coordinates
    from ..signal.emg import emg_envelope

    trial = read_c3d(files.c3d) if c3d is None else c3d
    if trial.emg is None or trial.emg.n_channels == 0:
        raise ChannelError(f"{files.c3d}: no EMG channels")
    missing = [c for c in channels if c not in trial.emg.labels]
    if missing:
        raise ChannelError(f"{files.c3d}: EMG channel(s) {missing} missing (the C3D has {list(trial.emg.labels)})")
    raw = trial.emg.select(list(channels))
    if raw.rate is None:
        raise InputFileError(files.c3d, "EMG is not uniformly sampled")
    env = emg_envelope(raw, envelope)
    quality = channel_quality(raw, env, flat_fraction=flat_fraction, saturation_fraction=saturation_fraction)
    env = env.with_values(np.clip(env.values, 0.0, None))

    kin_raw = read_kinematics(files.kinematics, model)
    keep = [c for c in kin_raw.coordinates.labels if model.coordinate(c).motion_type != "coupled"]
    coords_ts = kin_raw.coordinates.select(keep)
    for c in coordinates:
        if c not in keep:
            raise ModelError(f"coordinate {c!r} is not an independent coordinate of model {model.name!r} in "
                             f"{files.kinematics.name}")
    kin = differentiate_coordinates(coords_ts, lowpass=lowpass, provenance=kin_raw.provenance)
    jm = inverse_dynamics(model, Kinematics(coords_ts, kin_raw.speeds.select(keep), kin_raw.accelerations.select(keep)),
                          grf=files.grf, lowpass=lowpass)
    # ID may trim frames to the GRF span: use its time grid
    t_id = jm.moments.time
    sel = np.array([int(np.argmin(np.abs(kin.time - t))) for t in t_id])
    if sel.size != kin.time.size:
        kin = Kinematics(TimeSeries(kin.time[sel], kin.coordinates.values[sel], kin.coordinates.labels,
                                    kin.coordinates.units, frame=kin.coordinates.frame),
                         TimeSeries(kin.time[sel], kin.speeds.values[sel], kin.speeds.labels, kin.speeds.units),
                         TimeSeries(kin.time[sel], kin.accelerations.values[sel], kin.accelerations.labels,
                                    kin.accelerations.units), provenance=kin.provenance)
    geom = musculotendon_geometry(model, kin, muscles=list(muscles), coordinates=list(coordinates))
    offset, how = kinematics_time_offset(files, trial, kin.time)
    frame_time = np.asarray(kin.time) + offset
    moments = jm.moments.select(list(coordinates))
    data = EMGDrivenTrial(
        name=files.name, envelopes=env,
        joint_moments=JointMoments(_on_clock(moments, frame_time), provenance=jm.provenance),
        geometry=MusculotendonGeometry(_on_clock(geom.lengths, frame_time), _on_clock(geom.velocities, frame_time),
                                       geom.moment_arms, geom.coordinates, geom.flagged),
        quality=quality)
    return PreparedTrial(data=data, raw_emg=raw, kinematics=kin, files=files, time_offset=offset,
                         time_offset_source=how, inverse_dynamics=jm)


def _as_files(trial, kinematics=None, grf=None) -> TrialFiles:
    if isinstance(trial, TrialFiles):
        if kinematics is not None or grf is not None:
            raise ValueError("pass kinematics/grf in the TrialFiles, not next to it")
        return trial
    if isinstance(trial, (str, Path)):
        return trial_files(trial, kinematics=kinematics, grf=grf)
    raise TypeError(f"a trial must be a C3D path, a TrialFiles or a PreparedTrial, got {type(trial).__name__}")


def _per_trial(name: str, values, n: int) -> list:
    if values is None:
        return [None] * n
    values = [values] if isinstance(values, (str, Path)) else list(values)
    if len(values) != n:
        raise ValueError(f"{name} lists {len(values)} files for {n} trials")
    return values


# ----------------------------------------------------------------------------- metrics
def moment_metrics(model_moment, id_moment, *, body_mass: float) -> dict:
    """Agreement of a model moment with inverse dynamics, as in the hemiplegia paper.

    Parameters
    ----------
    model_moment, id_moment : array_like of shape (n_frames,), N*m
    body_mass : float, kg

    Returns
    -------
    dict
        ``R`` (Pearson), ``ME`` (mean error, N*m), ``RMSE`` (N*m), ``RMSE_per_body_mass``
        (N*m/kg), ``nRMSE_percent_of_peak`` (100 RMSE / max |M_ID|).
    """
    from ..validation.metrics import mean_error, nrmse, pearson_r, rmse

    est = np.asarray(model_moment, dtype=float)
    ref = np.asarray(id_moment, dtype=float)
    if not (body_mass > 0 and math.isfinite(body_mass)):
        raise ValueError(f"body_mass must be > 0 kg, got {body_mass!r}")
    e = rmse(est, ref)
    return {"R": float(pearson_r(est, ref)), "ME": float(mean_error(est, ref)), "RMSE": float(e),
            "RMSE_per_body_mass": float(e / body_mass), "nRMSE_percent_of_peak": float(nrmse(est, ref, by="peak"))}


def prediction_metrics(prediction: EMGDrivenPrediction, body_mass: float) -> dict:
    """Coordinate -> :func:`moment_metrics` of every modelled coordinate of ``prediction``."""
    coords = [lab[: -len("_model")] for lab in prediction.moments.labels if lab.endswith("_model")]
    return {c: moment_metrics(prediction.model_moment(c), prediction.id_moment(c), body_mass=body_mass)
            for c in coords}


def _agreement(estimate, reference, unit: str) -> dict:
    """r (NaN when a signal is constant), ME and RMSE of ``estimate`` against ``reference``."""
    from ..validation.metrics import mean_error, pearson_r, rmse

    try:
        r = float(pearson_r(estimate, reference))
    except ValueError:
        r = float("nan")
    return {"r": r, "ME": float(mean_error(estimate, reference)), "RMSE": float(rmse(estimate, reference)), "unit": unit}


def shank_agreement(simulation) -> dict:
    """Agreement of a forward knee simulation with the kinematics it started from.

    Parameters
    ----------
    simulation : ShankFootSimulation
        From :func:`myoforce.model.forward_shank.simulate_shank_foot`.

    Returns
    -------
    dict
        ``knee_angle``: r, ME (rad), RMSE (rad); ``shank_com_x``/``_y``/``_z`` (tibia centre of
        mass, both zeroed at the first frame): r, ME (m), RMSE (m). Empty when the integration
        failed.
    """
    if not simulation.success:
        return {}
    out = {"knee_angle": _agreement(simulation.knee_angle, simulation.knee_angle_ik, "rad")}
    for k, ax in enumerate("xyz"):
        out[f"shank_com_{ax}"] = _agreement(simulation.shank_centre_of_mass[:, k],
                                            simulation.shank_centre_of_mass_ik[:, k], "m")
    return out


# ----------------------------------------------------------------------------- calibrate
@dataclass(frozen=True, eq=False)
class EMGDrivenCalibration:
    """Result of :func:`calibrate_emg_driven`.

    Attributes
    ----------
    model : EMGDrivenModel
        The fitted model (``params_`` and ``calibration_report_`` are the two fields below).
    parameters : EMGDrivenParameters
        With the preparation options in ``options`` (what :func:`predict_emg_driven` repeats).
    report : CalibrationReport
        With the calibration trials' metrics, time alignment and preparation time.
    prepared : tuple of PreparedTrial
    written : tuple of Path
        Files written (``out=``), else empty.
    """

    model: EMGDrivenModel
    parameters: EMGDrivenParameters
    report: CalibrationReport
    prepared: tuple
    written: tuple = ()


def _read_mapping(mapping) -> dict | None:
    if mapping is None or isinstance(mapping, Mapping):
        return None if mapping is None else dict(mapping)
    path = Path(mapping)
    try:
        payload = json.loads(read_input_bytes(path, "channel mapping (JSON)"))  # regular, bounded
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputFileError(path, f"cannot read the channel mapping: {exc}") from None
    if not isinstance(payload, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in payload.items()):
        raise InputFileError(path, "expected a JSON object {model muscle: EMG channel}")
    return payload


def calibrate_emg_driven(model, trials, *, out=None, kinematics=None, grf=None, coordinates: Sequence[str] | None = None,
                         side: str = "l", mapping=None, envelope="hp30_lp6_o4", lowpass: float | None = 6.0,
                         flat_fraction: float = 0.02, saturation_fraction: float = 0.01,
                         body_mass: float | None = None, **options) -> EMGDrivenCalibration:
    """Calibrate an EMG-driven model on trials (and write the parameter file with ``out=``).

    Parameters
    ----------
    model : str, os.PathLike or OsimModel
        The OpenSim model (maximum isometric forces and nominal lengths are taken from it).
    trials : sequence of (C3D path, TrialFiles or PreparedTrial)
        Calibration trials; a C3D's IK and GRF files are found next to it
        (``<stem>_kinematics.mot``, ``<stem>_kinetics.mot``, and ``<stem>.trc`` for the time
        alignment) unless ``kinematics``/``grf`` list them. Prepared trials are reused as they are.
    out : str or os.PathLike, optional
        Parameter file to write (its folder must exist); ``<out>.report.md`` is written next to it.
    kinematics, grf : sequence of paths, optional
        IK and GRF ``.mot`` per trial, in the order of ``trials``.
    coordinates : sequence of str, default ("knee_angle_<side>",)
    side : {"l", "r"}
    mapping : mapping muscle -> channel, or path of a JSON object, optional
        Default: the channels of the first trial recognised by name (:func:`default_mapping`).
    envelope : str or EnvelopePipeline, default "hp30_lp6_o4"
    lowpass : float or None, default 6.0 Hz
        Kinematics/GRF low-pass for inverse dynamics and geometry.
    flat_fraction : float, default 0.02
        A channel whose envelope peak is below this fraction of the median channel peak is flat.
    saturation_fraction : float, default 0.01
        A channel with more than this fraction of samples at its extreme values is saturated.
    body_mass : float, kg, optional
        For RMSE / body mass; default the model's mass.
    **options
        :class:`~myoforce.solvers.emg_driven.EMGDrivenModel` options (``hybrid``,
        ``activation_parameters``, ``delays``, ``delay_mode``, ``n_starts``, ``seed``,
        ``exclude_channels``, ``hessian``, ``max_iterations``, ``hybrid_weight``, ``bounds``,
        ``normalization``, ``regularization``, ``synergists``).

    Returns
    -------
    EMGDrivenCalibration

    Raises
    ------
    InputFileError
        A trial file is missing or unreadable, the kinematics cannot be aligned, the mapping
        file is not a JSON object.
    ChannelError
        No channel is recognised (default mapping) or a mapped channel is missing.
    ModelError
        The mapping or a coordinate names something the model lacks.
    OSError
        The folder of ``out`` does not exist (checked before any computation).
    """
    from ..io.atomic import check_output_file
    from ..io.c3d import read_c3d
    from ..model.muscle_parameters import read_muscle_parameters
    from ..model.osim import as_model

    t_start = time.perf_counter()
    if out is not None:
        check_output_file(out)
    if not (0 < flat_fraction < 1) or not (0 < saturation_fraction < 1):
        raise ValueError("flat_fraction and saturation_fraction must lie in (0, 1)")
    items = [trials] if isinstance(trials, (str, Path, TrialFiles, PreparedTrial)) else list(trials)
    if not items:
        raise ValueError("calibration needs at least one trial")
    kin_files = _per_trial("kinematics", kinematics, len(items))
    grf_files = _per_trial("grf", grf, len(items))
    files = [None if isinstance(t, PreparedTrial) else _as_files(t, k, g) for t, k, g in zip(items, kin_files, grf_files)]
    m = as_model(model)
    coords = tuple(coordinates or (f"knee_angle_{side}",))
    for c in coords:
        m.coordinate(c)  # ModelError if absent
    mapping = _read_mapping(mapping)
    c3d_first = None
    if mapping is None:
        if isinstance(items[0], PreparedTrial):
            labels = items[0].raw_emg.labels
        else:
            c3d_first = read_c3d(files[0].c3d)
            labels = c3d_first.emg.labels if c3d_first.emg is not None else ()
        mapping = default_mapping(labels, m.muscle_names, side)
        if not mapping:
            raise ChannelError(f"no EMG channel of {list(labels)} is recognised as a muscle of model {m.name!r}; "
                               "pass mapping={muscle: channel}")
    estimator = EMGDrivenModel(mapping, side=side, coordinates=coords, **options)
    estimator.check_options()
    muscles = read_muscle_parameters(m)
    geometry_muscles = estimator.geometry_muscles(muscles.names)
    channels = estimator.recorded_channels(muscles.names)
    prepared = tuple(
        t if isinstance(t, PreparedTrial) else
        prepare_trial(m, f, coordinates=coords, muscles=geometry_muscles, channels=channels, envelope=envelope,
                      lowpass=lowpass, flat_fraction=flat_fraction, saturation_fraction=saturation_fraction,
                      c3d=c3d_first if k == 0 else None)
        for k, (t, f) in enumerate(zip(items, files)))
    preparation_seconds = time.perf_counter() - t_start
    estimator.fit([p.data for p in prepared], muscles)
    mass = float(body_mass or m.mass)
    options_out = {"envelope": envelope if isinstance(envelope, str) else repr(envelope), "lowpass_hz": lowpass,
                   **estimator.params_.options, "flat_fraction": flat_fraction,
                   "saturation_fraction": saturation_fraction, "model": str(getattr(m, "path", "")), "body_mass": mass}
    params = dataclasses.replace(estimator.params_, options=options_out)
    estimator.params_ = params
    report = dataclasses.replace(
        estimator.calibration_report_, preparation_seconds=preparation_seconds,
        metrics={p.name: prediction_metrics(estimator.predict(p.data), mass) for p in prepared},
        time_alignment={p.name: p.time_alignment for p in prepared})
    estimator.calibration_report_ = report
    result = EMGDrivenCalibration(model=estimator, parameters=params, report=report, prepared=prepared)
    if out is not None:
        result = dataclasses.replace(result, written=write_calibration(out, params, report))
    return result


# ----------------------------------------------------------------------------- predict
@dataclass(frozen=True, eq=False)
class EMGDrivenPredictionResult:
    """Result of :func:`predict_emg_driven`.

    Attributes
    ----------
    prediction : EMGDrivenPrediction
        Model and ID moments, excitations, activations, forces (C3D clock).
    metrics : dict coordinate -> :func:`moment_metrics`
    prepared : PreparedTrial
    summary : dict
        The content of ``metrics.json``.
    forward_shank : dict name -> ShankFootSimulation
        ``model`` and ``id`` (driven by the model and the ID knee moment from the first frame)
        and, when the foot leaves the ground, ``model_from_foot_off`` and ``id_from_foot_off``;
        empty without ``forward_shank=True``.
    written : tuple of Path
    solution : MuscleSolution or None
        The ``emg-driven`` method's solution of the whole-model problem (``contact=True``).
    contact : EMGDrivenContact or None
        Joint contact loads of the joints of the calibrated coordinates (``contact=True``).
    """

    prediction: EMGDrivenPrediction
    metrics: dict
    prepared: PreparedTrial
    summary: dict
    forward_shank: dict = field(default_factory=dict)
    written: tuple = ()
    solution: object = None
    contact: EMGDrivenContact | None = None


def read_parameters(path) -> EMGDrivenParameters:
    """The parameters of a file written by :func:`write_parameters` (``params.json``).

    Raises
    ------
    InputFileError
        The file cannot be read or is not an EMG-driven parameter file.
    """
    p = Path(path)
    data = read_input_bytes(p, "EMG-driven parameter file")  # a regular file of bounded size

    def non_finite(token):  # write_parameters never writes NaN or Infinity (JSON has neither)
        raise InputFileError(p, f"EMG-driven parameters hold the non-finite number {token}")

    try:
        payload = json.loads(data, parse_constant=non_finite)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputFileError(p, f"cannot read EMG-driven parameters: {exc}") from None
    try:
        params = EMGDrivenParameters.from_payload(payload)
    except (ValueError, TypeError, AttributeError) as exc:  # a wrong type or shape of an entry
        raise InputFileError(p, str(exc)) from None
    _check_magnitudes(p, params)
    return params


def _check_magnitudes(path: Path, params: EMGDrivenParameters) -> None:
    """InputFileError naming ``path`` unless every per-muscle parameter is within the plausible
    magnitude of myoforce.data.limits (1e12: a corrupt 1e308 turned the prediction into NaN) and the
    EMG rate is a sampling rate."""
    for f in dataclasses.fields(params):
        v = getattr(params, f.name)
        if not isinstance(v, np.ndarray):
            continue
        k, v = f.name, v.astype(float)
        bad = np.flatnonzero(~(np.abs(v) <= DEFAULT_PLAUSIBLE_MAGNITUDE))
        if bad.size:
            raise InputFileError(path, f"EMG-driven parameters: {k}[{int(bad[0])}] = {float(v.flat[bad[0]])!r} is "
                                       f"beyond the plausible magnitude {DEFAULT_PLAUSIBLE_MAGNITUDE:g}")
    check_rate(params.emg_rate, path, "EMG-driven parameters: emg_rate")


def _forward_shank(model, prepared: PreparedTrial, prediction: EMGDrivenPrediction, params: EMGDrivenParameters):
    """Knee forward dynamics driven by the model and by the ID knee moment (whole trial and from foot off)."""
    from ..model.forward_shank import shank_foot_inputs, simulate_shank_foot

    side = params.options.get("side", "l")
    knee = f"knee_angle_{side}"
    inputs = shank_foot_inputs(model, prepared.kinematics, prepared.files.grf, side=side,
                               lowpass=params.options.get("lowpass_hz", 6.0))
    sims = {"model": simulate_shank_foot(inputs, prediction.model_moment(knee)),
            "id": simulate_shank_foot(inputs, prediction.id_moment(knee))}
    fy = np.interp(inputs.time, inputs.grf_time, inputs.grf_force[:, 1])
    unloaded = np.flatnonzero(fy < CONTACT_THRESHOLD)
    foot_off = None
    if unloaded.size and unloaded[0] < inputs.time.size - 4:
        foot_off = int(unloaded[0])
        sims["model_from_foot_off"] = simulate_shank_foot(inputs, prediction.model_moment(knee), start=foot_off)
        sims["id_from_foot_off"] = simulate_shank_foot(inputs, prediction.id_moment(knee), start=foot_off)
    return sims, foot_off


def predict_emg_driven(params, trial, *, out=None, kinematics=None, grf=None, model=None,
                       forward_shank: bool = False, contact: bool = False) -> EMGDrivenPredictionResult:
    """Predict one trial with calibrated parameters (and write the outputs with ``out=``).

    Parameters
    ----------
    params : EMGDrivenParameters, or path of a parameter file
    trial : C3D path, TrialFiles or PreparedTrial
        Its IK and GRF files are found next to the C3D unless ``kinematics``/``grf`` name them.
    out : str or os.PathLike, optional
        Output folder (created if missing; see the module notes for its files).
    kinematics, grf : path, optional
    model : str, os.PathLike or OsimModel, optional
        Default: the calibrated model (``params.options["model"]``).
    forward_shank : bool, default False
        Also simulate the knee driven by the model and by the ID knee moment, every other
        coordinate prescribed from the kinematics (:mod:`myoforce.model.forward_shank`), from
        the first frame and from foot off, and compare the knee angle with IK.
    contact : bool, default False
        Also the joint contact loads of the joints of the calibrated coordinates: the
        ``emg-driven`` registry method on the whole-model problem (:func:`emg_driven_problem`,
        reserves taking what the muscles leave) and :func:`emg_driven_contact`; written as
        ``contact_forces.sto`` (and ``knee_compartments.sto`` for a knee).

    Returns
    -------
    EMGDrivenPredictionResult

    Raises
    ------
    InputFileError
        The parameter file or a trial file is missing or unreadable.
    ChannelError
        A calibrated channel is missing from the trial.
    ValueError
        The trial's EMG or kinematics rate differs from the calibration's; ``forward_shank``
        without the knee among the calibrated coordinates.
    """
    from ..model.osim import as_model

    P = params if isinstance(params, EMGDrivenParameters) else read_parameters(params)
    side = P.options.get("side", "l")
    knee = f"knee_angle_{side}"
    if forward_shank and knee not in P.coordinates:
        raise ValueError(f"forward_shank needs {knee} among the calibrated coordinates {list(P.coordinates)}")
    if model is None:
        model = P.options.get("model")
        if not model:
            raise ValueError("the parameters name no model: pass model=")
    m = None if isinstance(trial, PreparedTrial) and not (forward_shank or contact) else as_model(model)
    if isinstance(trial, PreparedTrial):
        if kinematics is not None or grf is not None:
            raise ValueError("a PreparedTrial already has its kinematics and GRF")
        prepared = trial
    else:
        channels = tuple(dict.fromkeys(part for ch in P.channels for part in ch.split(CHANNEL_JOIN)))
        muscles = list(dict.fromkeys(list(P.muscles) + list(P.unmeasured.get("names", []))))
        o = P.options
        prepared = prepare_trial(m, _as_files(trial, kinematics, grf), coordinates=P.coordinates, muscles=muscles,
                                 channels=channels, envelope=o.get("envelope", "hp30_lp6_o4"),
                                 lowpass=o.get("lowpass_hz", 6.0), flat_fraction=o.get("flat_fraction", 0.02),
                                 saturation_fraction=o.get("saturation_fraction", 0.01))
    prediction = EMGDrivenModel.from_parameters(P).predict(prepared.data)
    metrics = prediction_metrics(prediction, float(P.options.get("body_mass") or DEFAULT_BODY_MASS))
    summary = {"trial": prediction.trial, "coordinates": list(P.coordinates), "metrics": metrics,
               "units": dict(METRIC_UNITS), "time_alignment": prepared.time_alignment,
               "parameters": None if isinstance(params, EMGDrivenParameters) else str(params)}
    sims = {}
    if forward_shank:
        sims, foot_off = _forward_shank(m, prepared, prediction, P)
        if foot_off is not None:
            summary["foot_off_time"] = float(prediction.moments.time[foot_off])
        summary["forward_shank"] = {k: shank_agreement(s) for k, s in sims.items()}
    solution = joint_contact = None
    if contact:
        from ..solvers.registry import make_solver

        problem, _report = emg_driven_problem(m, prepared, muscles=driven_muscles(P))
        solution = make_solver("emg-driven", parameters=P).solve(problem)
        joint_contact = emg_driven_contact(m, prepared, problem, solution, joints=driven_joints(m, P.coordinates),
                                           lowpass=P.options.get("lowpass_hz", 6.0))
        summary["contact"] = contact_summary(joint_contact)
    result = EMGDrivenPredictionResult(prediction=prediction, metrics=metrics, prepared=prepared, summary=summary,
                                       forward_shank=sims, solution=solution, contact=joint_contact)
    if out is not None:
        result = dataclasses.replace(result, written=write_prediction(out, result))
    return result


# ----------------------------------------------------------------------------- as a method
#: Actuators of the EMG-driven methods' muscle problem (:func:`emg_driven_problem`): one unbounded
#: reserve of 1 N*m (1 N) per coordinate off the floating base, none of the model's own. The
#: EMG-driven model predicts the muscle forces; the reserves take exactly what they leave of the
#: inverse-dynamics generalized forces, so the joint reactions are computed on the measured motion
#: (docs/emg_driven.md, "Joint contact forces").
EMG_DRIVEN_POLICY = ActuatorPolicy(model_actuators=False, reserve_optimal_force=1.0)


def driven_muscles(params: EMGDrivenParameters) -> list[str]:
    """The muscles the calibrated model gives forces to: the EMG-driven ones, then the hybrid ones."""
    return list(dict.fromkeys(list(params.muscles) + list(params.unmeasured.get("names", []))))


def envelopes_on_kinematics_clock(prepared: PreparedTrial) -> TimeSeries:
    """The prepared EMG envelopes (V) with times on the kinematics/GRF file clock."""
    env = prepared.data.envelopes
    return _on_clock(env, np.asarray(env.time) - prepared.time_offset)


def emg_driven_problem(model, prepared: PreparedTrial, *, muscles=None, policy: ActuatorPolicy = EMG_DRIVEN_POLICY):
    """The muscle problem of a prepared trial for the methods that read the calibrated model.

    Every coordinate of the inverse dynamics (:func:`~myoforce.pipeline.problem.build_problem`: locked
    dropped, coupled folded, the floating base untracked), the geometry of ``muscles`` (default every
    muscle of the model) on the kinematics frames, the envelopes on the kinematics clock
    (:func:`envelopes_on_kinematics_clock`) and the actuators of ``policy``.

    Parameters
    ----------
    model : OsimModel
    prepared : PreparedTrial
        From :func:`prepare_trial` (with ``inverse_dynamics``).
    muscles : sequence of str, optional
    policy : ActuatorPolicy, default :data:`EMG_DRIVEN_POLICY`

    Returns
    -------
    problem : MuscleProblem
    report : ProblemReport
    """
    from ..model.muscle_parameters import read_muscle_parameters
    from .problem import build_problem
    from .stages import geometry_stage

    if prepared.inverse_dynamics is None:
        raise ValueError(f"trial {prepared.name}: the PreparedTrial has no inverse_dynamics (made by prepare_trial)")
    kin, moments = prepared.kinematics, prepared.inverse_dynamics
    geo = geometry_stage(model, kin, moments, muscles=muscles)
    params = read_muscle_parameters(model)
    params = params.subset(list(geo.muscles)) if muscles is not None else params
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)  # the folded patella, recorded in the report
        return build_problem(model.opensim_model, kin, moments, geo, params, emg=envelopes_on_kinematics_clock(prepared),
                             policy=policy, source=f"trial {prepared.name}")


def driven_joints(model, coordinates) -> list[str]:
    """The joints whose own coordinates include one of ``coordinates`` (``knee_angle_l`` -> the left knee)."""
    from ..contact.frames import describe_joints

    return [d.name for d in describe_joints(model.opensim_model) if set(d.coordinates) & set(coordinates)]


@dataclass(frozen=True, eq=False)
class EMGDrivenContact:
    """Joint contact loads of a solution (:func:`emg_driven_contact`).

    Attributes
    ----------
    contact : ContactForces
        On the kinematics frames (file clock), the load on the child body in its frame.
    compartments : TimeSeries or None, N
        Medial/lateral/compressive force of each knee among the joints.
    """

    contact: object
    compartments: TimeSeries | None


def emg_driven_contact(model, prepared: PreparedTrial, problem, solution, *, joints=None,
                       lowpass: float | None = 6.0) -> EMGDrivenContact:
    """Joint contact loads from a solution of :func:`emg_driven_problem` (``myoforce contact``'s code).

    :func:`myoforce.contact.joint_reaction_forces` (OpenSim JointReaction equivalent, forward
    accelerations) with the forces :func:`myoforce.pipeline.stages.contact_inputs` applies in
    ``myoforce run``: the solution's muscle forces, its reserves per coordinate, the
    inverse-dynamics generalized force on the untracked floating base; the muscles the solution
    does not drive apply no force. Ground reactions from the trial's GRF file, filtered as the
    inverse dynamics (``lowpass``). The knee compartments by
    :func:`myoforce.contact.knee_compartment_forces` (two-point split, d = 40 mm).

    Parameters
    ----------
    joints : sequence of str, optional
        Default: every joint but the floating base's; :func:`predict_emg_driven` passes the joints
        of the calibrated coordinates (:func:`driven_joints`).
    """
    from ..contact import joint_reaction_forces, knee_compartment_forces
    from .stages import contact_inputs

    applied = contact_inputs(model, solution, problem.joint_moments)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)  # the muscles without forces apply none (by design)
        cf = joint_reaction_forces(model, prepared.kinematics, applied, external_loads=prepared.files.grf,
                                   grf_lowpass=lowpass, joints=None if joints is None else list(joints), frame="child",
                                   other_actuators="zero")
    knees = [j for j in cf.joints if "knee" in j.lower()]
    comp = None
    if knees:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DataQualityWarning)  # lift-off shows as a negative compartment
            comp = knee_compartment_forces(cf, knees=knees)
    return EMGDrivenContact(cf, comp)


def contact_summary(joint_contact: EMGDrivenContact) -> dict:
    """``metrics.json`` -> ``contact``: per joint the peak resultant (N and body weights) and its time
    (kinematics clock), per knee compartment the peak (N); ``body_weight_N``."""
    cf = joint_contact.contact
    t = np.asarray(cf.loads.time)
    out = {"joints": list(cf.joints), "frame": cf.frame, "body_weight_N": float(cf.body_weight), "peaks": {}}
    for j in cf.joints:
        mag = np.linalg.norm(cf.force(j), axis=1)
        k = int(np.argmax(mag))
        out["peaks"][j] = {"force_N": float(mag[k]), "force_BW": float(mag[k] / cf.body_weight),
                           "time_s": float(t[k])}
    if joint_contact.compartments is not None:
        c = joint_contact.compartments
        out["compartment_peaks_N"] = {lab: float(np.max(c.values[:, i])) for i, lab in enumerate(c.labels)}
    return out


# ----------------------------------------------------------------------------- writers
def write_parameters(path, params: EMGDrivenParameters, report: CalibrationReport | None = None) -> Path:
    """Write the parameter file (JSON, see the module notes) atomically; returns its path."""
    from ..io.atomic import atomic_write

    with atomic_write(path) as fh:
        json.dump(params.payload(report), fh, indent=1)
    return Path(path)


def write_calibration(out, params: EMGDrivenParameters, report: CalibrationReport) -> tuple:
    """``out`` (parameters and report, JSON) and ``<out>.report.md``; returns both paths."""
    from ..io.atomic import atomic_write

    out = Path(out)
    md = out.with_suffix(".report.md")
    write_parameters(out, params, report)
    with atomic_write(md) as fh:
        fh.write(report.to_markdown())
    return out, md


def prediction_markdown(result: EMGDrivenPredictionResult) -> str:
    """The ``report.md`` section of a prediction."""
    lines = [f"## EMG-driven prediction: {result.prediction.trial}", "",
             "| coordinate | R | ME (N·m) | RMSE (N·m) | RMSE/BM (N·m/kg) | nRMSE (% peak) |", "|---|---|---|---|---|---|"]
    for c, mt in result.metrics.items():
        lines.append(f"| {c} | {mt['R']:.3f} | {mt['ME']:.2f} | {mt['RMSE']:.2f} | {mt['RMSE_per_body_mass']:.3f} | "
                     f"{mt['nRMSE_percent_of_peak']:.1f} |")
    if "contact" in result.summary:
        c = result.summary["contact"]
        lines += ["", f"Joint contact forces (load on the child body, its frame; BW = {c['body_weight_N']:.1f} N):", ""]
        for j, pk in c["peaks"].items():
            lines.append(f"- {j}: peak {pk['force_N']:.0f} N ({pk['force_BW']:.2f} BW)")
        for lab, v in c.get("compartment_peaks_N", {}).items():
            lines.append(f"- {lab}: peak {v:.0f} N")
    if "forward_shank" in result.summary:
        lines += ["", "Forward shank-foot dynamics (knee angle vs IK):", ""]
        for k, mt in result.summary["forward_shank"].items():
            ka = mt.get("knee_angle", {})
            lines.append(f"- driven by the {k} moment: r {ka.get('r', float('nan')):.4f}, "
                         f"ME {np.rad2deg(ka.get('ME', float('nan'))):.2f} deg, "
                         f"RMSE {np.rad2deg(ka.get('RMSE', float('nan'))):.2f} deg")
    return "\n".join(lines) + "\n"


def write_prediction(out, result: EMGDrivenPredictionResult) -> tuple:
    """The prediction files (see the module notes) in folder ``out`` (created if missing);
    returns their paths."""
    from ..io.atomic import atomic_write
    from ..io.sto import write_sto

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    pred = result.prediction
    written = []
    for name, ts in (("moments.sto", pred.moments), ("activations.sto", pred.activations),
                     ("forces.sto", pred.forces)):
        write_sto(out / name, ts)
        written.append(out / name)
    sims = result.forward_shank
    if sims:
        knee = next(lab[: -len("_model")] for lab in pred.moments.labels
                    if lab.endswith("_model") and lab.startswith("knee_angle_"))
        ts = TimeSeries(pred.moments.time, np.column_stack([sims["model"].knee_angle, sims["id"].knee_angle,
                                                           sims["model"].knee_angle_ik]),
                        [f"{knee}_model", f"{knee}_id_driven", f"{knee}_ik"], "rad", name="forward shank")
        write_sto(out / "forward_shank.sto", ts)
        written.append(out / "forward_shank.sto")
    if result.contact is not None:  # on the C3D clock, as the other outputs
        offset = result.prepared.time_offset
        cf = result.contact.contact
        for name, ts in (("contact_forces.sto", cf.loads), ("knee_compartments.sto", result.contact.compartments)):
            if ts is not None:
                write_sto(out / name, _on_clock(ts, np.asarray(ts.time) + offset))
                written.append(out / name)
    with atomic_write(out / "metrics.json") as fh:
        json.dump(result.summary, fh, indent=1)
    with atomic_write(out / "report.md") as fh:
        fh.write(prediction_markdown(result))
    return tuple(written + [out / "metrics.json", out / "report.md"])
