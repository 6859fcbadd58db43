"""``myoforce track`` as one function: muscle-driven tracking of one gait cycle of a C3D trial.

The problem of Moissenet et al. (2019) (:mod:`myoforce.optimal_control.muscle_tracking`): the
model's sagittal markers, the EMG excitations of the muscles with EMG and the ground reaction are
tracked by one optimal control problem over a gait cycle, with activation dynamics, identified
strengths, pelvis generalized forces, the foot contact and periodicity. :func:`run_track`:

1. reads the trial, moves it onto the model's frame (the model profile's sagittal-plane step),
   scales the model to a static trial when one is given;
2. inverse kinematics and inverse dynamics (OpenSim, 6 Hz low-pass), the gait cycle (C3D events
   merged with force-plate events), polynomial musculotendon geometry fitted to OpenSim on the
   trial's range of motion;
3. EMG envelopes (DC removal, high-pass 20 Hz, rectification, low-pass 6 Hz, order 4, zero lag)
   normalized (see :func:`emg_excitations`), on the model muscles of the profile's EMG mapping;
4. in the CasADi worker: torque-driven tracking, static optimization on it, muscle-driven
   tracking (:func:`myoforce.optimal_control.muscle_tracking.track_cycle`);
5. writes the results (OpenSim .sto files with units, ``track.json``) and ``report.html``, which
   compares the initial guess and the result with the measured data by the paper's metrics.
"""

from __future__ import annotations

import time as _time
import warnings
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..data import TimeSeries
from ..errors import ChannelError, InputFileError

__all__ = ["TrackRun", "run_track", "emg_excitations", "track_metrics", "write_track_outputs",
           "track_report_content", "ENVELOPE", "EMG_NORMALIZATIONS"]

#: EMG normalizations of :func:`emg_excitations`.
EMG_NORMALIZATIONS = ("auto", "c3d", "peak", "mvc")


def _envelope():
    from ..signal.emg import EnvelopePipeline

    # 200 Hz EMG (the equinus files): a band-pass to 400 Hz is impossible, the signals are already
    # high-passed; 20 Hz removes the residual movement artefact band, 6 Hz gives the linear envelope
    # (scripts/emg_comparison.py, docs/emg_comparison.md)
    return EnvelopePipeline(highpass=20.0, lowpass=6.0, order=4, name="hp20_lp6_o4")


ENVELOPE = "hp20_lp6_o4: DC removal, high-pass 20 Hz, rectification, low-pass 6 Hz, Butterworth order 4, zero lag"


@dataclass(frozen=True, eq=False)
class TrackRun:
    """What :func:`run_track` computed and wrote.

    ``cycle``: (start, foot off, stop) s; ``tracked``: the worker's
    :class:`~myoforce.optimal_control.muscle_tracking.TrackedCycle`; ``metrics``: the report's
    numbers (:func:`track_metrics`) for the initial guess and the result; ``files``: name -> path.
    """

    out: Path
    trial: str
    model: str
    cycle: tuple[float, float, float]
    data: Any
    tracked: Any
    metrics: Mapping[str, Any]
    emg_normalization: str
    files: Mapping[str, Path] = field(default_factory=dict)
    timing: Mapping[str, float] = field(default_factory=dict)
    geometry_errors: Mapping[str, Mapping[str, float]] = field(default_factory=dict)

    @property
    def solution(self):
        return self.tracked.muscle


def _c3d_envelopes(path, channels: Sequence[str]) -> TimeSeries | None:
    """The normalized envelopes a C3D stores as POINT:SCALARS entries named after its EMG channels
    (x component; the equinus dataset's processed EMG), or None when it has none of ``channels``."""
    import ezc3d

    try:
        c = ezc3d.c3d(str(path))
    except Exception:  # noqa: BLE001 - read_c3d already accepted the file; no stored envelopes then
        return None
    point = c["parameters"]["POINT"]
    labels = list(point["LABELS"]["value"])
    scalars = set(point["SCALARS"]["value"]) if "SCALARS" in point else set()
    names = [ch for ch in channels if ch in labels and ch in scalars]
    if len(names) != len(channels):
        return None
    x = c["data"]["points"][0, [labels.index(n) for n in names], :].T
    rate = float(point["RATE"]["value"][0])
    t = (c["header"]["points"]["first_frame"] + np.arange(x.shape[0])) / rate
    return TimeSeries(t, x, tuple(names), ("1",) * len(names), name=f"{Path(path).name} POINT:SCALARS")


def emg_excitations(trial, path, channels: Sequence[str], time, normalization: str = "auto", *, mvc=None):
    """EMG excitations (n_nodes, n_channels) in [0, 1] on ``time`` and the normalization used.

    The envelope is :data:`ENVELOPE`. Normalizations:

    * ``"c3d"``: each channel scaled (least squares over the trial) to the normalized envelopes the
      C3D stores for it (POINT:SCALARS, the dataset's own MVC-normalized EMG, e.g. the equinus
      files of Moissenet et al. 2019): the paper's amplitude, our envelope's time course;
    * ``"mvc"``: divided by the MVC envelopes' peaks (``mvc``: C3D files), as the paper normalized;
    * ``"peak"``: divided by the trial peak (peak excitation 1);
    * ``"auto"``: ``"c3d"`` when the C3D stores envelopes for every channel, else ``"peak"`` (with a
      warning: a peak-normalized excitation of 1 overstates gait activity).

    Values are clipped to [0, 1] (excitation bounds).
    """
    from ..signal.emg import emg_envelope, mvc_reference, normalize_mvc, normalize_peak

    if normalization not in EMG_NORMALIZATIONS:
        raise ValueError(f"EMG normalization must be one of {EMG_NORMALIZATIONS}, got {normalization!r}")
    emg = trial.emg.select(list(channels))
    env = emg_envelope(emg, _envelope())
    used = normalization
    if normalization in ("auto", "c3d"):
        stored = _c3d_envelopes(path, channels)
        if stored is None:
            if normalization == "c3d":
                raise ChannelError(f"{path}: no normalized envelopes (POINT:SCALARS) stored for EMG channels "
                                   f"{list(channels)}; use --emg-normalize peak or mvc:FILE")
            used = "peak"
        else:
            values = np.empty_like(env.values)
            for k, ch in enumerate(env.labels):
                ref = np.interp(env.time, stored.time, stored.values[:, k])
                e = env.values[:, k]
                values[:, k] = e * float(ref @ e / max(e @ e, 1e-300))
            env = env.with_values(values, units=("1",) * env.n_channels)
            used = "c3d"
    if used == "peak":
        if normalization == "auto":
            warnings.warn(f"{path}: EMG peak-normalized (peak excitation 1): the C3D stores no normalized "
                          f"envelopes; give MVC trials (--emg-normalize mvc:FILE) for MVC-normalized excitations",
                          stacklevel=2)
        env = normalize_peak(env)
    elif used == "mvc":
        if not mvc:
            raise ValueError("EMG normalization 'mvc' needs MVC trials")
        from ..io.c3d import read_c3d

        refs = [emg_envelope(read_c3d(p).emg.select(list(channels)), _envelope()) for p in mvc]
        env = normalize_mvc(env, mvc_reference(refs))
    out = np.column_stack([np.interp(time, env.time, env.values[:, k]) for k in range(env.n_channels)])
    return np.clip(out, 0.0, 1.0), used


def _model_inputs(model_path, static, out: Path, profile):
    from ..model.osim import load_model
    from .config import RunConfig
    from .stages import scale_stage

    if static is None:
        return load_model(model_path), None
    path, step = scale_stage(str(model_path), static, out, RunConfig(), None, profile)
    return load_model(path), path


def track_metrics(data, solution, emg_muscles: Sequence[str], rotational, *, activations=None, markers=None) -> dict:
    """The paper's metrics of a solution (or the initial guess) against the measured data.

    Angles (the rotational coordinates: pelvis tilt and the joints) vs the trial's IK: RMSE (deg) and
    R² per coordinate, and their mean (as the paper's "1.9 ± 1.3°", a mean over the angles; the
    pooled RMS is given too); pelvis translations: RMSE (mm) per coordinate and their mean; GRF (x, y over every node) vs the plates: RMSE (N) and
    R²; excitations of the EMG muscles vs their EMG: CC (Pearson r, %) and R² per muscle; sagittal
    marker RMSE (mm).

    Parameters
    ----------
    solution : object with ``q``, ``grf_force`` and ``excitations`` (n_nodes, n_muscles) and
        ``muscles``; or the torque-driven solution with ``activations`` given.
    """
    from ..validation.metrics import pearson_r, r_squared, rmse

    rot = np.asarray(rotational, dtype=bool)
    q, ref = np.asarray(solution.q), np.asarray(data.q)
    per = {}
    for k, c in enumerate(data.coordinates):
        scale = 180.0 / np.pi if rot[k] else 1e3
        per[c] = {"rmse": float(rmse(q[:, k], ref[:, k]) * scale), "unit": "deg" if rot[k] else "mm",
                  "r2": float(r_squared(q[:, k], ref[:, k]))}
    angles = [c for k, c in enumerate(data.coordinates) if rot[k]]
    trans = [c for k, c in enumerate(data.coordinates) if not rot[k]]
    f, fm = np.asarray(solution.grf_force)[:, :2], np.asarray(data.grf_force)[:, :2]
    out = {
        "joint_angle_rmse_deg": float(np.mean([per[c]["rmse"] for c in angles])),
        "joint_angle_rmse_deg_pooled": float(np.sqrt(np.mean([per[c]["rmse"] ** 2 for c in angles]))),
        "pelvis_translation_rmse_mm": float(np.mean([per[c]["rmse"] for c in trans])) if trans else None,
        "grf_rmse_N": float(rmse(f.ravel(), fm.ravel())),
        "grf_r2": float(r_squared(f.ravel(), fm.ravel())),
        "grf_rmse_N_per_component": {"x": float(rmse(f[:, 0], fm[:, 0])), "y": float(rmse(f[:, 1], fm[:, 1]))},
        "coordinates": per,
    }
    if markers is not None:
        err = (np.asarray(markers) - np.asarray(data.markers))[:, :, :2]
        out["marker_rmse_mm"] = float(1e3 * np.sqrt(np.nanmean(np.sum(err ** 2, axis=2))))
    exc = np.asarray(activations if activations is not None else solution.excitations)
    names = list(solution.muscles) if hasattr(solution, "muscles") else None
    emg = {}
    if data.emg is not None and names is not None:
        for c, ch in enumerate(data.emg_labels):
            for m in data.emg_mapping.get(ch, ()):
                if m in emg_muscles and m in names:
                    e = exc[:, names.index(m)]
                    emg[m] = {"channel": ch, "cc_percent": float(100.0 * pearson_r(e, data.emg[:, c])),
                              "r2": float(r_squared(e, data.emg[:, c])),
                              "rmse": float(rmse(e, data.emg[:, c]))}
    if emg:
        out["excitation_cc_percent"] = float(np.mean([v["cc_percent"] for v in emg.values()]))
        out["excitation_r2"] = float(np.mean([v["r2"] for v in emg.values()]))
    out["emg"] = emg
    return out


class _GuessView:
    """The initial guess (torque-driven kinematics and GRF, static-optimization activations) seen as a
    solution by :func:`track_metrics`."""

    def __init__(self, torque, activations, muscles):
        self.q, self.grf_force, self.excitations, self.muscles = torque.q, torque.grf_force, activations, muscles


def run_track(trial, *, out, model=None, static=None, mode: str = "contact", tendon: str = "rigid",
              track_emg: bool = True, n_intervals: int = 50, side: str = "Right", cycle: int = 0,
              contact_margins="still", emg_normalization: str = "auto", mvc: Sequence[str] = (),
              strength_bounds=(0.2, 5.0), periodic: bool = True, max_iterations: int = 1000,
              overwrite: bool = False, progress: bool | None = None, report: bool = True,
              options: Mapping[str, Any] | None = None) -> TrackRun:
    """Track one gait cycle of a C3D trial with the muscle-driven problem and write the results.

    Parameters
    ----------
    trial : path of a .c3d
    out : path of the output folder (claimed: it must be empty or hold an earlier run's outputs
        with ``overwrite``)
    model : path of an .osim, optional
        Default: the built-in sagittal example model (with its profile).
    static : path of a static trial, optional
        Scale the model to it first (the profile's scale setup).
    mode : {"contact", "measured_grf"}
    tendon : {"rigid", "elastic"}
    track_emg : bool
        False: no EMG tracking (every muscle gets the least-squares excitation term).
    n_intervals : int
        Mesh intervals over the cycle (uniform).
    side : {"Right", "Left"}, cycle : int
        Which gait cycle (foot strike to foot strike of ``side``; 0 = the first).
    contact_margins : (float, float) or "still"
        Contact mode: where the contact holds (:class:`MuscleTrackingOptions`).
    emg_normalization : {"auto", "c3d", "peak", "mvc"}, mvc : MVC trials for "mvc"
    strength_bounds : (float, float)
    periodic : bool
    options : mapping, optional
        Further :class:`~myoforce.optimal_control.muscle_tracking.MuscleTrackingOptions` fields.
    progress : bool or None
        IPOPT's iterations as a progress bar on stderr (None: when stderr is a terminal).

    Returns
    -------
    TrackRun
    """
    import sys

    from ..backends import call_with_casadi
    from ..io.c3d import read_c3d
    from ..model.geometry_fit import fit_polynomial_geometry
    from ..model.id import inverse_dynamics
    from ..model.ik import differentiate_coordinates, inverse_kinematics
    from ..model.multibody import multibody_definition
    from ..model.muscle_parameters import read_muscle_parameters
    from ..model.profile import read_model_profile
    from ..optimal_control.gait_nlp import MusculoskeletalModel
    from ..optimal_control.muscle_dynamics import muscle_set
    from ..optimal_control.muscle_tracking import MuscleTrackingOptions, track_cycle
    from ..optimal_control.tracking import tracking_data
    from ..signal.cycles import gait_cycles
    from .config import RunConfig
    from .stages import detect_events, model_frame, resolve_emg_mapping

    timing = {}
    t0 = _time.perf_counter()
    trial_path = Path(trial)
    if trial_path.suffix.lower() != ".c3d":
        raise InputFileError(trial_path, "myoforce track reads a C3D trial (markers, force plates, EMG)")
    if model is None:
        from ..examples import example_model_path

        model = example_model_path()
    model_path = Path(model)
    opts = MuscleTrackingOptions(mode=mode, tendon=tendon, track_emg=track_emg, contact_margins=contact_margins,
                                 strength_bounds=tuple(strength_bounds), periodic=periodic,
                                 max_iterations=int(max_iterations),
                                 progress=sys.stderr.isatty() if progress is None else bool(progress))
    if options:
        opts = replace(opts, **dict(options))
    claim = _claim(out, overwrite)
    out = claim.folder
    try:
        profile = read_model_profile(model_path)
        raw_trial = read_c3d(trial_path)
        framed = model_frame(raw_trial, profile)
        osim, scaled = _model_inputs(model_path, static, out, profile)
        timing["read_and_scale"] = _time.perf_counter() - t0
        t1 = _time.perf_counter()
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*not applied.*")  # a one-leg model: the other plate
            raw = inverse_kinematics(osim, framed, lowpass=None)
            kin = differentiate_coordinates(raw.coordinates, lowpass=6.0)
            moments = inverse_dynamics(osim, raw, grf=framed, lowpass=6.0)
        events, _ = detect_events(framed)
        cycles = gait_cycles(events, side)
        if len(cycles) <= cycle:
            raise InputFileError(trial_path, f"has {len(cycles)} complete {side.lower()} gait cycle(s) "
                                             f"(foot strike to foot strike); cycle {cycle} was asked for")
        gc = cycles[cycle]
        data = tracking_data(osim, framed, kin, moments, cycle=(gc.start, gc.stop), n_intervals=n_intervals)
        timing["kinematics_dynamics"] = _time.perf_counter() - t1
        t1 = _time.perf_counter()
        geometry = fit_polynomial_geometry(osim, raw.coordinates)
        timing["geometry_fit"] = _time.perf_counter() - t1
        params = read_muscle_parameters(osim)
        muscles = muscle_set(params)
        used_norm = "none"
        if raw_trial.emg is not None:
            mapping = resolve_emg_mapping(raw_trial.emg.labels, params.names, RunConfig(), profile)
            if mapping:
                norm, files = (emg_normalization, list(mvc))
                if isinstance(emg_normalization, str) and emg_normalization.startswith("mvc:"):
                    norm, files = "mvc", [x for x in emg_normalization[4:].split(",") if x]
                emg, used_norm = emg_excitations(raw_trial, trial_path, list(mapping), data.time, norm, mvc=files)
                data = replace(data, emg=emg, emg_labels=tuple(mapping), emg_mapping=dict(mapping))
        if opts.track_emg and data.emg is None:
            warnings.warn(f"{trial_path}: no EMG channel maps to a model muscle: every muscle gets the "
                          "least-squares excitation term", stacklevel=2)
        definition = multibody_definition(osim)
        mm = MusculoskeletalModel(definition, geometry, muscles)
        t1 = _time.perf_counter()
        tracked = call_with_casadi(track_cycle, mm, data, opts)
        timing["optimal_control"] = _time.perf_counter() - t1
        sol = tracked.muscle
        emg_muscles = sorted({m for ms in data.emg_mapping.values() for m in ms if m in muscles.names})
        guess = _GuessView(tracked.torque, tracked.initial_activations, muscles.names)
        metrics = {
            "result": track_metrics(data, sol, emg_muscles, definition.rotational, markers=sol.markers),
            "initial_guess": track_metrics(data, guess, emg_muscles, definition.rotational,
                                           markers=tracked.torque.markers),
        }
        fit = {mp.name: {"length_rmse_m": float(mp.length_rmse), "moment_arm_rmse_m": float(mp.moment_arm_rmse)}
               for mp in geometry.muscles}
        run = TrackRun(out, str(trial_path), str(scaled or model_path), (gc.start, gc.foot_off, gc.stop), data,
                       tracked, metrics, used_norm, timing=timing, geometry_errors=fit)
        files = write_track_outputs(run, definition, params, options=opts, report=report)
        timing["total"] = _time.perf_counter() - t0
        run = replace(run, files=files, timing=timing)
        _commit(claim, run)
        return run
    except BaseException:
        _abandon(claim)
        raise


# ------------------------------------------------------------------------------ output folder

def _claim(out, overwrite: bool):
    from .folders import claim_folder

    return claim_folder(out, "track", overwrite=overwrite)


def _commit(claim, run: TrackRun) -> None:
    claim.commit(trial=run.trial, model=run.model, success=bool(run.solution.success))


def _abandon(claim) -> None:
    claim.abandon()


# ----------------------------------------------------------------------------------- outputs

def _series(time, values, labels, units, name) -> TimeSeries:
    return TimeSeries(np.asarray(time, dtype=float), np.asarray(values, dtype=float), tuple(labels), tuple(units),
                      name=name)


def write_track_outputs(run: TrackRun, definition, params, *, options, report: bool = True) -> dict[str, Path]:
    """Write the solution folder of ``run`` (atomic files, units in every header)."""
    from ..io.sto import write_sto
    from .outputs import write_json

    out = Path(run.out)
    sol, torque, data = run.tracked.muscle, run.tracked.torque, run.data
    t = sol.time
    coords = list(sol.coordinates)
    units = ["rad" if r else "m" for r in definition.rotational]
    files = {}

    def sto(name, ts, **kw):
        path = out / name
        write_sto(path, ts, **kw)
        files[name] = path

    sto("kinematics.sto", _series(t, sol.q, coords, units, "Coordinates"), in_degrees=True)
    sto("speeds.sto", _series(t, sol.qd, coords, [u + "/s" for u in units], "Speeds"), in_degrees=True)
    sto("accelerations.sto", _series(t, sol.qdd, coords, [u + "/s^2" for u in units], "Accelerations"),
        in_degrees=True)
    grf = np.column_stack([sol.grf_force, sol.grf_point, sol.grf_torque])
    body = data.grf_body
    glabels = [f"{body}_force_v{a}" for a in "xyz"] + [f"{body}_force_p{a}" for a in "xyz"] + \
              [f"{body}_torque_{a}" for a in "xyz"]
    sto("grf.sto", _series(t, grf, glabels, ["N"] * 3 + ["m"] * 3 + ["N*m"] * 3, "Ground reaction (model)"))
    mus = list(sol.muscles)
    sto("excitations.sto", _series(t, sol.excitations, mus, ["1"] * len(mus), "Excitations"))
    sto("activations.sto", _series(t, sol.activations, mus, ["1"] * len(mus), "Activations"))
    base = [f"{c}_pelvis_force" for c in sol.base_coordinates]
    base_units = ["N*m" if definition.rotational[definition.coordinate_index(c)] else "N" for c in sol.base_coordinates]
    fvals, flabels, funits = [sol.forces, sol.pelvis_forces], mus + base, ["N"] * len(mus) + base_units
    if sol.reserves is not None:
        joint = [c for c in coords if c not in sol.base_coordinates]
        fvals.append(sol.reserves)
        flabels += [f"{c}_reserve" for c in joint]
        funits += ["N*m" if definition.rotational[definition.coordinate_index(c)] else "N" for c in joint]
    sto("forces.sto", _series(t, np.column_stack(fvals), flabels, funits, "Musculotendon and pelvis forces"))
    contact = np.column_stack([sol.grf_force, sol.grf_point])
    sto("contact_forces.sto", _series(t, contact, [f"{body}_contact_force_{a}" for a in "xyz"]
                                      + [f"{body}_contact_point_{a}" for a in "xyz"], ["N"] * 3 + ["m"] * 3,
                                      f"Foot-ground contact ({options.mode})"))
    fmax = np.asarray(params.max_isometric_force, dtype=float)
    strengths = np.vstack([sol.strengths, sol.strengths * fmax])
    sto("strengths.sto", _series([0.0, 1.0], strengths, mus, ["1"] * len(mus),
                                 "Identified strengths (row at time 0: scale factor; time 1: max isometric force N)"))
    # the initial guess, for the comparison
    g = out / "initial_guess"
    g.mkdir(exist_ok=True)
    sto("initial_guess/kinematics.sto", _series(t, torque.q, coords, units, "Coordinates (torque-driven)"),
        in_degrees=True)
    sto("initial_guess/activations.sto", _series(t, run.tracked.initial_activations, mus, ["1"] * len(mus),
                                                 "Activations (static optimization)"))
    sto("initial_guess/grf.sto", _series(t, torque.grf_force, glabels[:3], ["N"] * 3, "Ground reaction (torque-driven)"))
    if data.emg is not None:
        sto("emg.sto", _series(t, data.emg, data.emg_labels, ["1"] * len(data.emg_labels),
                               f"EMG excitations ({run.emg_normalization})"))
    summary = {
        "trial": run.trial, "model": run.model, "cycle_s": list(run.cycle), "mode": options.mode,
        "tendon": options.tendon, "track_emg": options.track_emg, "emg_normalization": run.emg_normalization,
        "emg_envelope": ENVELOPE, "success": sol.success, "status": sol.status, "iterations": sol.iterations,
        "solve_time_s": sol.solve_time, "build_time_s": sol.build_time,
        "torque_driven": {"status": torque.status, "iterations": torque.iterations, "solve_time_s": torque.solve_time},
        "objective": sol.objective, "objective_terms": dict(sol.objective_terms),
        "strengths": dict(zip(mus, sol.strengths.tolist())),
        "strengths_at_bounds": [m for m, s in zip(mus, sol.strengths) if min(abs(s - b) for b in options.strength_bounds) < 1e-3],
        "contact_location_m": None if sol.contact_location is None else sol.contact_location.tolist(),
        "contact_ground_m": None if sol.contact_ground is None else sol.contact_ground.tolist(),
        "contact_window_nodes": None if sol.contact_nodes is None else [int(k) for k in sol.contact_nodes],
        "geometry_length_rmse_m": {k: v["length_rmse_m"] for k, v in run.geometry_errors.items()},
        "geometry_moment_arm_rmse_m": {k: v["moment_arm_rmse_m"] for k, v in run.geometry_errors.items()},
        "max_violations": {k: float(np.max(v)) for k, v in sol.violations.items()},
        "violation_report": sol.violation_report(), "metrics": run.metrics, "options": asdict(options),
        "timing_s": dict(run.timing),
    }
    files["track.json"] = write_json(out / "track.json", summary)
    if report:
        from ..report.track import write_track_report

        files["report.html"] = write_track_report(out / "report.html", track_report_content(run, definition, summary))
    return files


def track_report_content(run: TrackRun, definition, summary: Mapping[str, Any]):
    """The :class:`~myoforce.report.track.TrackReportContent` of a run (every curve taken from it)."""
    from ..report.track import TrackReportContent

    sol, torque, data = run.tracked.muscle, run.tracked.torque, run.data
    mus = list(sol.muscles)
    emg = {}
    if data.emg is not None:
        for c, ch in enumerate(data.emg_labels):
            for m in data.emg_mapping.get(ch, ()):
                if m in mus:
                    emg[m] = data.emg[:, c]
    st = np.flatnonzero(data.stance)
    stance = (float(data.time[st[0]]), float(data.time[st[-1]])) if st.size else None
    col = lambda a: {m: np.asarray(a)[:, i] for i, m in enumerate(mus)}
    keys = ("trial", "model", "cycle_s", "mode", "tendon", "track_emg", "emg_normalization", "success", "status",
            "iterations", "solve_time_s", "torque_driven", "strengths_at_bounds", "contact_location_m",
            "violation_report")
    return TrackReportContent(
        f"Muscle-driven tracking — {Path(run.trial).name}", data.time, list(data.coordinates),
        np.asarray(definition.rotational, dtype=bool), data.q, torque.q, sol.q, data.grf_force[:, :2],
        torque.grf_force[:, :2], sol.grf_force[:, :2], emg, col(run.tracked.initial_activations),
        col(sol.excitations), col(sol.activations), col(sol.forces), stance, run.metrics,
        {k: summary.get(k) for k in keys})
