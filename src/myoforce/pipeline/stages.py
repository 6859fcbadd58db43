"""The stages of ``myoforce run``, one function each (DESIGN.md §1), composed by :mod:`myoforce.pipeline.run`.

Each returns data (and a :class:`~myoforce.data.ProvenanceStep` where it records a choice); none
writes files.
"""

from __future__ import annotations

import time as _time
import warnings
from pathlib import Path

import numpy as np

from ..data import Events, JointMoments, Kinematics, MusculotendonGeometry, ProvenanceStep, TimeSeries, Trial
from ..errors import DataQualityWarning, InputFileError
from .config import RunConfig
from .problem import geometry_coordinates
from .results import ContactResult, MethodResult

__all__ = ["detect_events", "resolve_emg_mapping", "emg_envelopes", "model_frame", "scale_stage",
           "kinematics_stage", "dynamics_stage", "geometry_stage", "solve_method", "contact_inputs",
           "contact_stage", "body_mass"]


def detect_events(trial: Trial) -> tuple[Events, ProvenanceStep]:
    """Gait events of ``trial`` alone: its C3D events merged with those detected on its force plates
    (:func:`myoforce.pipeline.gait_events.run_events` without inverse dynamics; ``myoforce run`` calls
    that after inverse dynamics, whose plate assignment names the foot of a contact no event names)."""
    from .gait_events import run_events

    return run_events(trial, trial)


def resolve_emg_mapping(channels, muscles, config: RunConfig, profile) -> dict[str, tuple[str, ...]]:
    """The EMG channel -> model muscles mapping used for ``channels`` of a trial.

    With ``config.emg_mapping`` every listed channel and muscle must exist (ChannelError);
    otherwise channels named like a model muscle, and those of the model profile's mapping whose
    muscles the model has.
    """
    from ..errors import ChannelError

    channels, muscles = tuple(channels), set(muscles)
    if config.emg_mapping is not None:
        bad_ch = [c for c in config.emg_mapping if c not in channels]
        if bad_ch:
            raise ChannelError(f"{config.source or 'config'}: emg.mapping names EMG channels {bad_ch} that the "
                               f"trial lacks (EMG channels: {', '.join(channels)})")
        bad_m = sorted({m for ms in config.emg_mapping.values() for m in ms if m not in muscles})
        if bad_m:
            raise ChannelError(f"{config.source or 'config'}: emg.mapping names muscles {bad_m} that the model "
                               f"lacks ({len(muscles)} muscles)")
        return dict(config.emg_mapping)
    default = profile.emg_mapping
    out = {}
    for c in channels:
        if c in muscles:
            out[c] = (c,)
        elif c in default and all(m in muscles for m in default[c]):
            out[c] = default[c]
    return out


def emg_envelopes(trial: Trial, muscles, time: np.ndarray, config: RunConfig, profile):
    """EMG envelopes of the mapped channels, one column per model muscle on ``time``.

    Returns
    -------
    emg : TimeSeries or None
        Shape (n_frames, n_mapped_muscles), ``1`` (peak-normalized) or V; linear interpolation of
        the envelope onto ``time`` (the envelope is low-passed well below the kinematic rate).
    mapping : dict of str to tuple of str
    step : ProvenanceStep
    """
    from ..signal.emg import process_trial_emg
    from ..signal.presets import get_preset

    if trial.emg is None:
        return None, {}, ProvenanceStep("emg_envelope", {"skipped": "the trial has no EMG channels"})
    mapping = resolve_emg_mapping(trial.emg.labels, muscles, config, profile)
    if not mapping:
        return None, {}, ProvenanceStep("emg_envelope", {
            "skipped": "no EMG channel maps to a model muscle (give [emg.mapping] in the config)",
            "channels": list(trial.emg.labels)})
    pipeline = get_preset(config.emg_preset, above_nyquist=config.emg_above_nyquist)
    normalize = None if config.emg_normalize == "none" else "peak"
    rate = trial.emg.rate
    if rate is not None and pipeline.band is not None and pipeline.band[1] >= rate / 2.0 > pipeline.band[0] \
            and pipeline.above_nyquist == "raise":
        # the EMG is sampled too slowly for the preset's band (e.g. the equinus c3d files: 200 Hz); the
        # methods that need no EMG still run, and the report says why there are no envelopes
        why = (f"EMG sampled at {rate:g} Hz is too slow for preset {config.emg_preset!r} (band "
               f"{pipeline.band[0]:g}-{pipeline.band[1]:g} Hz, Nyquist {rate / 2:g} Hz); set emg.above_nyquist = "
               "\"clip\" (a high-pass at the lower edge) or another emg.preset in the config to get envelopes")
        warnings.warn(f"{trial.source or 'trial'}: {why}; EMG envelopes skipped", DataQualityWarning, stacklevel=2)
        return None, {}, ProvenanceStep("emg_envelope", {"skipped": why, "channels": list(trial.emg.labels)})
    env_trial = process_trial_emg(trial, pipeline, channels=list(mapping), normalize=normalize)
    env = env_trial.emg
    labels, cols, units = [], [], []
    for ch, ms in mapping.items():
        j = env.index(ch)
        for m in ms:
            if m in labels:
                continue
            labels.append(m)
            cols.append(np.interp(time, env.time, env.values[:, j]))
            units.append(env.units[j])
    values = np.column_stack(cols)
    # a low-pass of a rectified signal can ring slightly below 0 near bursts and edges; an envelope
    # is a magnitude, and the on/off metric needs >= 0, so such samples are set to 0 (recorded)
    negative = values < 0
    clipped = {"n_samples": int(negative.sum()), "most_negative": float(values.min()) if negative.any() else 0.0}
    values = np.where(negative, 0.0, values)
    ts = TimeSeries(time, values, labels, units, name="emg envelopes")
    params = dict(env_trial.provenance[-1].parameters)
    params.update({"mapping": {k: list(v) for k, v in mapping.items()},
                   "resampled_to": "kinematic frames (linear interpolation)",
                   "negative_samples_set_to_zero": clipped})
    return ts, mapping, ProvenanceStep("emg_envelope", params)


def model_frame(trial: Trial, profile) -> Trial:
    """The trial as the model needs it: moved onto the sagittal plane of a planar model (its profile's
    [frame] step, recorded), else unchanged."""
    from ..model.planar_frame import to_sagittal_plane

    if not profile.sagittal_plane or trial.markers is None:
        return trial
    return to_sagittal_plane(trial, front=profile.heading_front, back=profile.heading_back)


def scale_stage(model, static, out_dir: Path, config: RunConfig, mass: float | None, profile):
    """Scale ``model`` to the static trial with OpenSim's ScaleTool; returns (path, step).

    The setup is ``config.scale_setup``, else the model profile's. A C3D static trial of a planar model
    first goes through the profile's sagittal-plane step (a ``.trc`` is in OpenSim's frame already, by
    its own convention, and is used as given).
    """
    from ..io.c3d import read_c3d
    from ..model.scale import scale_model

    setup = config.scale_setup or profile.scale_setup
    markers = static
    framed = False
    if profile.sagittal_plane and (isinstance(static, Trial) or Path(static).suffix.lower() == ".c3d"):
        ts = model_frame(static if isinstance(static, Trial) else read_c3d(static), profile).markers
        if ts.n_frames == 1:  # OpenSim's ScaleTool averages over a non-empty interval
            ts = ts.with_values(np.concatenate([ts.values, ts.values]), time=np.array([0.0, 0.005]))
        markers, framed = ts, True
    path, report = scale_model(model, markers, setup=setup, mass=mass, out_path=Path(out_dir) / "scaled_model.osim")
    return path, ProvenanceStep("scale", {"engine": "opensim.ScaleTool", "static": str(static),
                                          "setup": setup, "mass_kg": mass, "out": str(path),
                                          "sagittal_plane_frame": framed, "summary": report.summary(),
                                          "marker_rms_m": report.marker_rms, "marker_max_m": report.marker_max,
                                          "worst_marker": report.worst_marker})


def kinematics_stage(model, trial: Trial, config: RunConfig) -> tuple[Kinematics, Kinematics]:
    """Inverse kinematics of the trial's markers (OpenSim's InverseKinematicsSolver).

    Returns
    -------
    raw : Kinematics
        The IK coordinates as solved (differentiated without a filter); inverse dynamics filters
        these itself (coordinates and GRF at ``dynamics.lowpass_hz``), so nothing is filtered twice.
    muscle : Kinematics
        What the muscle problem uses (:func:`muscle_kinematics`).
    """
    from ..model.ik import inverse_kinematics

    if trial.markers is None:
        raise InputFileError(trial.source or "trial", "no marker trajectories for inverse kinematics")
    raw = inverse_kinematics(model, trial, lowpass=None, time_range=config.time_range)
    return raw, muscle_kinematics(raw, config)


def muscle_kinematics(raw: Kinematics, config: RunConfig) -> Kinematics:
    """The kinematics of the muscle problem: the coordinates low-passed at ``kinematics.lowpass_hz``
    (zero-lag Butterworth, :func:`myoforce.model.ik.differentiate_coordinates`), their speeds from
    OpenSim's quintic GCV spline (:func:`myoforce.model.tool_kinematics.spline_kinematics`), as
    ``myoforce solve`` evaluates a coordinates file: the same coordinates give the same problem."""
    from ..model.ik import differentiate_coordinates
    from ..model.tool_kinematics import spline_kinematics

    q = raw.coordinates
    steps = tuple(raw.provenance)
    if config.ik_lowpass_hz is not None:
        filtered = differentiate_coordinates(q, lowpass=config.ik_lowpass_hz, provenance=steps)
        q, steps = filtered.coordinates, tuple(filtered.provenance)
    spl = spline_kinematics(q)
    return Kinematics(spl.coordinates, spl.speeds, spl.accelerations, raw.marker_errors,
                      provenance=steps + tuple(spl.provenance))


def dynamics_stage(model, kinematics: Kinematics, grf, config: RunConfig, *, external_loads=None,
                   lowpass="config") -> JointMoments:
    """Inverse dynamics with the trial's force plates assigned to the feet automatically, or with a GRF
    file (and its ExternalLoads XML)."""
    from ..model.id import inverse_dynamics

    lp = config.id_lowpass_hz if lowpass == "config" else lowpass
    return inverse_dynamics(model, kinematics, grf=grf, external_loads_xml=external_loads, lowpass=lp)


def geometry_stage(model, kinematics: Kinematics, moments: JointMoments, muscles=None, *,
                   loaded=None) -> MusculotendonGeometry:
    """Musculotendon lengths, velocities and moment arms over the motion, for the moment-arm columns of
    :func:`~myoforce.pipeline.problem.geometry_coordinates` (as ``myoforce solve``), of every muscle
    or of ``muscles``.

    ``loaded``: an initialized private copy of the model and a state of it (``ModelSession.geometry_setup``),
    evaluated instead of a new copy (:func:`myoforce.model.geometry.geometry_of_loaded_model`).

    Coordinates that a coupler constraint makes dependent (``knee_angle_r_beta`` of Rajagopal
    2015) are left out of the kinematics: the geometry recomputes them from their constraint.
    """
    from ..model.geometry import geometry_of_loaded_model, musculotendon_geometry
    from ..model.osim import floating_base_coordinates

    dependent = {c.name for c in model.coordinates if c.constrained}
    keep = [c for c in kinematics.names if c not in dependent]
    if len(keep) < len(kinematics.names):
        kinematics = Kinematics(kinematics.coordinates.select(keep), kinematics.speeds.select(keep),
                                kinematics.accelerations.select(keep), provenance=kinematics.provenance)
    flags = {c.name: (c.locked, c.constrained) for c in model.coordinates}
    columns = geometry_coordinates(moments.moments.labels, flags, floating_base_coordinates(model.opensim_model))
    if loaded is not None and muscles is None:
        return geometry_of_loaded_model(loaded[0], loaded[1], kinematics, coordinates=columns)
    return musculotendon_geometry(model, kinematics, coordinates=columns,
                                  muscles=None if muscles is None else list(muscles))


def solve_method(method: str, problem, options=None) -> MethodResult:
    """Solve ``problem`` with the registry's ``method``; a failure becomes a failed result."""
    from ..solvers.registry import make_solver

    t0 = _time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # convergence is reported through the solution itself
            solution = make_solver(method, **dict(options or {})).solve(problem)
    except Exception as exc:  # every failure is reported, none stops the run
        return MethodResult(method, "failed", f"{type(exc).__name__}: {exc}", _time.perf_counter() - t0)
    seconds = _time.perf_counter() - t0
    n_ok = int(np.count_nonzero(solution.success))
    status = "ok" if n_ok == solution.n_frames else ("partial" if n_ok else "failed")
    return MethodResult(method, status, solution.message, seconds, solution)


def contact_inputs(model, solution, moments: JointMoments) -> TimeSeries:
    """The actuator forces applied for the contact forces, as OpenSim's JointReaction applies them.

    Columns: every muscle force of ``solution`` (N); ``<coordinate>_reserve`` generalized forces
    (N*m or N) for the solution's actuators (model, file and reserve actuators summed per coordinate:
    ``reserve_moments``) and, for every coordinate the muscle problem did not track (the floating
    base without residual actuators), its inverse-dynamics generalized force (a residual that balances
    it exactly, as residual actuators do in OpenSim's SO + JR); 0 for the model's own non-muscle
    actuators (their work is in those generalized forces). Without the untracked generalized forces
    the forward-dynamics accelerations of the joint reaction would not follow the kinematics.
    """
    om = model.opensim_model
    mus = set(model.muscle_names)
    acts = om.getActuators()
    own = [acts.get(i).getName() for i in range(acts.getSize()) if acts.get(i).getName() not in mus]
    f = solution.forces
    cols, labels, units = [f.values[:, j] for j in range(f.n_channels)], list(f.labels), list(f.units)
    n = f.n_frames
    for name in own:
        cols.append(np.zeros(n)); labels.append(name); units.append("N")
    res = solution.reserve_moments
    tracked = set(res.labels)
    for j, c in enumerate(res.labels):
        cols.append(res.values[:, j]); labels.append(f"{c}_reserve"); units.append(res.units[j])
    skip = {c.name for c in model.coordinates if c.constrained or c.locked}
    mom = moments.moments
    for j, lab in enumerate(mom.labels):
        if lab in tracked or lab in skip:
            continue
        cols.append(np.interp(f.time, mom.time, mom.values[:, j])); labels.append(f"{lab}_reserve")
        units.append(mom.units[j])
    return TimeSeries(f.time, np.column_stack(cols), labels, units, name=f"{solution.solver} applied forces")


def contact_stage(model, kinematics, solution, grf, config: RunConfig, body_weight: float, *,
                  external_loads=None, grf_lowpass: float | None = None,
                  moments: JointMoments | None = None) -> ContactResult:
    """Joint contact forces of one solution with :func:`myoforce.contact.joint_reaction_forces`.

    Every joint but the floating base's (hip, knee, patellofemoral, ankle ...), with the same
    external loads (plates assigned to the feet automatically, or the GRF file and its XML) and GRF
    filter as the inverse dynamics. Returns ``status="failed"`` (with the message) when it raises.
    """
    from ..contact import joint_reaction_forces

    loads, data = (external_loads, grf) if external_loads is not None else (grf, None)
    try:
        applied = contact_inputs(model, solution, moments) if moments is not None else solution
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = joint_reaction_forces(model, kinematics, applied, external_loads=loads, grf=data,
                                        frame=config.contact_frame,
                                        body_weight=body_weight, grf_lowpass=grf_lowpass)
    except Exception as exc:
        return ContactResult("failed", f"{type(exc).__name__}: {exc}")
    return ContactResult("ok", f"frame={config.contact_frame}", res, body_weight)


def body_mass(trial: Trial, model, profile) -> tuple[float, str | None]:
    """The subject's body mass (kg): the trial's, else what the model's mass stands for (its profile),
    else the model's mass; with a sentence when it is not the trial's."""
    if trial.subject.mass:
        return float(trial.subject.mass), None
    stated = profile.body_mass(model.mass)
    if stated is not None:
        return stated
    return float(model.mass), (f"Body weight: the trial has no subject mass; the model's mass "
                               f"{model.mass:.2f} kg is used.")
