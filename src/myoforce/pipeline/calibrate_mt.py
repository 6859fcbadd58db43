"""Musculotendon calibration workflow (``myoforce calibrate-mt``) and its evaluation by tracking simulations.

:func:`calibrate_mt` prepares the trials (OpenSim, in this process), calibrates the optimal fiber
and tendon slack lengths of chosen muscles with EMG scale factors over all trials at once
(:func:`myoforce.optimal_control.calibration.calibrate_musculotendon`, CasADi worker), writes the
calibrated ``.osim`` and a report. :func:`evaluate_mt` runs the tracking simulations of other
trials with one or more models (e.g. the functionally calibrated model, FCM, and the
non-linearly scaled model, NSM) and scores them: R² and nRMSE between inverse-dynamics and model
torques per coordinate, and the cross-correlation of excitations with EMG.

Trial preparation is the EMG-driven model's (C3D EMG envelopes ``hp30_lp6_o4``, IK ``.mot``
low-passed at 6 Hz with its derivatives, inverse dynamics with the GRF ``.mot``, geometry of the
filtered kinematics, all on the C3D clock). Each envelope is divided by the channel's peak over
all calibration trials (the EMG scale factor then says which fraction of the maximum excitation
that peak is); evaluation trials use the same peaks.

Outputs (atomic, :mod:`myoforce.io.atomic`): ``OUT.osim``; ``OUT.report.json`` (parameters
initial and calibrated with their bounds, parameters at a bound, EMG scale factors and peaks,
per-trial fit, IPOPT status, settings, timing) and ``OUT.report.md`` (the same as tables).
"""

from __future__ import annotations

import json
import time as _time
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..errors import ChannelError, DataQualityWarning, InputFileError, ModelError
from ..optimal_control.calibration import (CalibrationResult, CalibrationSettings, CalibrationTrial, TrackingResult,
                                           calibrate_musculotendon, track_trials)

__all__ = ["PreparedCalibrationTrial", "prepare_calibration_trials", "calibrate_mt", "evaluate_mt",
           "tracking_metrics", "MTCalibrationRun", "leg_coordinates", "KNEE_ANKLE"]

#: coordinate-name parts whose muscles are calibrated by default (knee and ankle muscles)
KNEE_ANKLE = ("knee", "ankle")


@dataclass(frozen=True, eq=False)
class PreparedCalibrationTrial:
    """A trial's arrays (``trial``) and its raw envelopes (V, for normalization) and channel checks."""

    trial: CalibrationTrial
    envelopes: np.ndarray            # (n_frames, n_emg) V on the frames
    quality: Mapping[str, str]       # EMG muscle -> "ok" | "flat" | "saturated"
    is_gait: bool


@dataclass(frozen=True, eq=False)
class MTCalibrationRun:
    """What :func:`calibrate_mt` did: the result, the files written, the fit and the preparation."""

    result: CalibrationResult
    out: Path | None
    report: dict
    trials: tuple
    emg_peaks: Mapping[str, float]
    seconds: Mapping[str, float] = field(default_factory=dict)


def leg_coordinates(model, side: str) -> list[str]:
    """Unlocked, independent coordinates of one leg (names ending in ``_<side>``), model order."""
    out = []
    for name in model.coordinate_names:
        c = model.coordinate(name)
        if name.endswith(f"_{side}") and c.motion_type != "coupled" and not c.locked:
            out.append(name)
    if not out:
        raise ModelError(f"model {model.name!r} has no unlocked coordinates ending in _{side}")
    return out


def _is_gait(c3d_trial, side: str) -> bool:
    """A gait trial of ``side``: two foot strikes of that side among the C3D events."""
    context = {"l": "Left", "r": "Right"}[side]
    return np.asarray(c3d_trial.events.select("Foot Strike", context=context)).size >= 2


def prepare_calibration_trials(model, c3d_files: Sequence, *, coordinates: Sequence[str], muscles: Sequence[str],
                               emg_map: Mapping[str, str], side: str, lowpass: float = 6.0
                               ) -> list[PreparedCalibrationTrial]:
    """Prepare each trial (files next to the C3D: ``<stem>_kinematics.mot``, ``<stem>_kinetics.mot``, ``.trc``).

    ``emg_map`` is muscle -> EMG channel. Lengths, velocities and moment arms are for ``muscles``
    on ``coordinates``; the EMG columns follow ``emg_map``'s order (envelopes in V on the frames).
    """
    from ..io.c3d import read_c3d
    from .emg_driven import prepare_trial, trial_files

    out = []
    emg_muscles = tuple(emg_map)
    channels = [emg_map[m] for m in emg_muscles]
    for path in c3d_files:
        files = trial_files(path)
        c3d = read_c3d(files.c3d)
        d = prepare_trial(model, files, coordinates=list(coordinates), muscles=list(muscles), channels=channels,
                          c3d=c3d).data
        geo = d.geometry
        if tuple(geo.muscles) != tuple(muscles):
            raise ModelError(f"{files.c3d.name}: geometry returned muscles {geo.muscles}, expected {tuple(muscles)}")
        frame_time = np.asarray(geo.lengths.time)
        env_t = np.asarray(d.envelopes.time)
        env = np.column_stack([np.interp(frame_time, env_t, d.envelopes.channel(ch)) for ch in channels]) \
            if channels else np.zeros((frame_time.size, 0))
        quality = {m: d.quality.get(emg_map[m], "ok") for m in emg_muscles}
        tau = np.column_stack([np.asarray(d.joint_moments.moments.channel(c)) for c in coordinates])
        trial = CalibrationTrial(name=files.name, time=frame_time, coordinates=tuple(coordinates),
                                 generalized_forces=tau, lengths=np.asarray(geo.lengths.values),
                                 velocities=np.asarray(geo.velocities.values), moment_arms=np.asarray(geo.moment_arms),
                                 emg=env, emg_muscles=emg_muscles)
        out.append(PreparedCalibrationTrial(trial, env, quality, _is_gait(c3d, side)))
    return out


def _normalized(prepared, peaks: Mapping[str, float], emg_muscles) -> list[CalibrationTrial]:
    from dataclasses import replace

    out = []
    for p in prepared:
        have = list(p.trial.emg_muscles)
        cols = [have.index(m) for m in emg_muscles]
        e = p.envelopes[:, cols] / np.array([peaks[m] for m in emg_muscles]) if cols else None
        out.append(replace(p.trial, emg=e, emg_muscles=tuple(emg_muscles)))
    return out


def _spanning(moment_arms_list, muscles, coordinates, parts) -> list[str]:
    """Muscles with a moment arm above 1 mm about a coordinate whose name contains one of ``parts``."""
    k = [j for j, c in enumerate(coordinates) if any(p in c for p in parts)]
    r = np.max(np.concatenate([np.abs(R[:, :, k]).max(axis=2) for R in moment_arms_list]), axis=0)
    return [m for m, v in zip(muscles, r) if v > 1e-3]


def _problem_muscles(model, side, coordinates, c3d0) -> list[str]:
    """Muscles of the side that span a tracked coordinate (moment arm > 1 mm over the first trial)."""
    from ..model.geometry import musculotendon_geometry
    from ..model.id import read_kinematics
    from .emg_driven import trial_files

    cand = [m for m in model.muscle_names if m.endswith(f"_{side}")]
    kin = read_kinematics(trial_files(c3d0).kinematics, model)
    keep = [c for c in kin.coordinates.labels if model.coordinate(c).motion_type != "coupled"]
    from ..data import Kinematics

    kin = Kinematics(kin.coordinates.select(keep), kin.speeds.select(keep), kin.accelerations.select(keep))
    geo = musculotendon_geometry(model, kin, muscles=cand, coordinates=list(coordinates))
    return _spanning([np.asarray(geo.moment_arms)], cand, coordinates, tuple(coordinates))


def calibrate_mt(model, trials: Sequence, *, out=None, muscles: Sequence[str] | None = None, side: str = "r",
                 coordinates: Sequence[str] | None = None, emg_map: Mapping[str, str] | None = None,
                 settings: CalibrationSettings | None = None, gait_only: bool = False,
                 overwrite: bool = False) -> MTCalibrationRun:
    """Calibrate optimal fiber and tendon slack lengths (and EMG scale factors) over several trials.

    Parameters
    ----------
    model : str or os.PathLike
        The ``.osim`` (not modified).
    trials : sequence of paths
        C3D files, each with ``<stem>_kinematics.mot`` and ``<stem>_kinetics.mot`` (and ``.trc``)
        beside it.
    out : path, optional
        The calibrated ``.osim``; the report goes to ``<out stem>.report.json`` / ``.report.md``.
    muscles : sequence of str, optional
        Muscles to calibrate. Default: the side's muscles spanning the knee or ankle that have a
        usable EMG channel.
    side : {"l", "r"}
    coordinates : sequence of str, optional
        Tracked coordinates. Default :func:`leg_coordinates`.
    emg_map : mapping muscle -> EMG channel, optional
        Default: channels named after the side's muscles. Flat or saturated channels are left
        out with a warning.
    settings : CalibrationSettings
        Bounds preset, torque tracking set, weights, mesh.
    gait_only : bool
        The paper's gait-only variant: use only trials with two foot strikes of ``side`` in the
        C3D events (the others are dropped with a warning).
    """
    from ..io.c3d import read_c3d
    from ..model.muscle_parameters import read_muscle_parameters, write_muscle_parameters
    from ..model.osim import as_model

    t0 = _time.perf_counter()
    if side not in ("l", "r"):
        raise ValueError(f"side must be 'l' or 'r', got {side!r}")
    settings = (settings or CalibrationSettings()).validated()
    paths = [Path(t) for t in trials]
    if not paths:
        raise ValueError("calibrate-mt needs at least one trial")
    for p in paths:
        if not p.is_file():
            raise InputFileError(p, "trial C3D not found")
    out_path = None if out is None else Path(out)
    if out_path is not None:
        if out_path.resolve() == Path(model).resolve():
            raise ValueError(f"--out {out_path} is the input model; write to a new file (inputs are never modified)")
        if out_path.exists() and not overwrite:
            raise InputFileError(out_path, "exists; pass overwrite=True (--overwrite) to replace it")
    m = as_model(model)
    coords = list(coordinates) if coordinates is not None else leg_coordinates(m, side)
    problem_muscles = _problem_muscles(m, side, coords, paths[0])
    c3d0 = read_c3d(paths[0])
    if emg_map is None:
        emg_map = {mu: mu for mu in problem_muscles if c3d0.emg is not None and mu in c3d0.emg.labels}
    bad = [mu for mu in emg_map if mu not in problem_muscles]
    if bad:
        raise ChannelError(f"emg_map names muscles {bad} that span none of the tracked coordinates {coords}")
    prepared = prepare_calibration_trials(m, paths, coordinates=coords, muscles=problem_muscles, emg_map=dict(emg_map),
                                          side=side)
    if gait_only:
        dropped = [p.trial.name for p in prepared if not p.is_gait]
        prepared = [p for p in prepared if p.is_gait]
        if dropped:
            warnings.warn(f"calibrate-mt --gait-only: trials {dropped} have no gait cycle of side {side} and are "
                          "left out", DataQualityWarning, stacklevel=2)
        if not prepared:
            raise ValueError("--gait-only: no trial has a gait cycle")
    t1 = _time.perf_counter()
    bad_q = sorted({mu for p in prepared for mu, q in p.quality.items() if q != "ok"})
    if bad_q:
        warnings.warn(f"calibrate-mt: EMG of {bad_q} is flat or saturated in some trial; not tracked",
                      DataQualityWarning, stacklevel=2)
    emg_muscles = [mu for mu in emg_map if mu not in bad_q]
    peaks = {mu: float(max(np.max(p.envelopes[:, list(p.trial.emg_muscles).index(mu)]) for p in prepared))
             for mu in emg_muscles}
    if muscles is None:
        span = _spanning([p.trial.moment_arms for p in prepared], problem_muscles, coords, KNEE_ANKLE)
        calibrate = [mu for mu in span if mu in emg_muscles]
    else:
        calibrate = list(muscles)
        unknown = [mu for mu in calibrate if mu not in problem_muscles]
        if unknown:
            raise ChannelError(f"--muscles {unknown}: not muscles of side {side} spanning {coords}")
    params = read_muscle_parameters(m).subset(problem_muscles)
    result = calibrate_musculotendon(params, _normalized(prepared, peaks, emg_muscles), calibrate,
                                     emg_muscles=emg_muscles, settings=settings)
    t2 = _time.perf_counter()
    fit = _calibration_fit(result)
    report = _report(result, model=str(model), trials=[p.trial.name for p in prepared], settings=settings,
                     peaks=peaks, fit=fit, coordinates=coords, problem_muscles=problem_muscles,
                     seconds={"preparation": t1 - t0, "calibration": t2 - t1})
    if out_path is not None:
        from ..io.atomic import atomic_write

        if not result.success:
            warnings.warn(f"calibrate-mt: {result.solution.message}; the model is written anyway, check the report",
                          DataQualityWarning, stacklevel=2)
        write_muscle_parameters(m, result.calibrated_parameters(params), out_path)
        stem = out_path.with_suffix("")
        with atomic_write(Path(f"{stem}.report.json")) as fh:
            json.dump(report, fh, indent=2)
        with atomic_write(Path(f"{stem}.report.md")) as fh:
            fh.write(report_markdown(report))
    return MTCalibrationRun(result, out_path, report, tuple(prepared), peaks,
                            {"preparation": t1 - t0, "calibration": t2 - t1, "total": _time.perf_counter() - t0})


def tracking_metrics(run: TrackingResult) -> dict:
    """Per trial and coordinate R² and nRMSE (RMSE / range of the ID torque) of model vs ID torques,
    and per trial and EMG muscle the peak normalized cross-correlation of excitation and EMG
    (lags within 150 ms)."""
    from ..validation.metrics import max_cross_correlation, nrmse, r_squared, rmse

    out = {}
    for tr in run.trials:
        t = run.time[tr]
        model, ref = run.model_moments[tr], run.id_moments[tr]
        d = {"coordinates": {}}
        for j, c in enumerate(run.coordinates):
            d["coordinates"][c] = {"r2": float(r_squared(model[:, j], ref[:, j])),
                                   "nrmse": float(nrmse(model[:, j], ref[:, j], by="range")) / 100.0,
                                   "rmse_Nm": float(rmse(model[:, j], ref[:, j]))}
        if run.emg_muscles and tr in run.emg:
            rate = 1.0 / float(np.median(np.diff(t)))
            d["emg_xcorr"] = {}
            for k, mname in enumerate(run.emg_muscles):
                u = run.excitations[tr][:, list(run.muscles).index(mname)]
                xc = max_cross_correlation(u, run.emg[tr][:, k], rate)
                d["emg_xcorr"][mname] = float(xc.value)
        out[tr] = d
    return out


def _calibration_fit(result: CalibrationResult) -> dict:
    """R² and nRMSE of model vs ID torques on the calibration trials, from the calibration solution."""
    from ..validation.metrics import nrmse, r_squared

    out = {}
    for ph in result.solution.phases:
        phd = next(p for p in result.ocp.phases if p.name == ph.name)
        M = np.einsum("gmc,gm->gc", phd.moment_arms, ph.forces)
        ref = phd.generalized_forces
        out[ph.name] = {c: {"r2": float(r_squared(M[:, j], ref[:, j])),
                            "nrmse": float(nrmse(M[:, j], ref[:, j], by="range")) / 100.0}
                        for j, c in enumerate(ph.coordinates)}
    return out


def _report(result: CalibrationResult, *, model, trials, settings, peaks, fit, coordinates, problem_muscles,
            seconds) -> dict:
    sol = result.solution
    rows = []
    for j, mname in enumerate(result.muscles):
        lo_name, ts_name = f"optimal_fiber_length/{mname}", f"tendon_slack_length/{mname}"
        rows.append({
            "muscle": mname,
            "optimal_fiber_length_m": {"initial": float(result.initial_optimal_fiber_length[j]),
                                       "calibrated": float(result.optimal_fiber_length[j]),
                                       "scale": float(result.parameters[lo_name]),
                                       "scale_bounds": list(result.scale_bounds[lo_name])},
            "tendon_slack_length_m": {"initial": float(result.initial_tendon_slack_length[j]),
                                      "calibrated": float(result.tendon_slack_length[j]),
                                      "scale": float(result.parameters[ts_name]),
                                      "scale_bounds": list(result.scale_bounds[ts_name])},
        })
    return {
        "format": "myoforce-calibrate-mt-report", "version": 1, "model": model, "trials": list(trials),
        "coordinates": list(coordinates), "problem_muscles": list(problem_muscles),
        "calibrated_muscles": list(result.muscles), "parameters": rows, "at_bound": list(result.at_bound),
        "emg_scales": {k: float(v) for k, v in result.emg_scales.items()},
        "emg_peaks_V": {k: float(v) for k, v in peaks.items()},
        "fit": fit, "success": bool(result.success), "ipopt_status": sol.status, "iterations": sol.iterations,
        "objective": sol.objective, "message": sol.message, "n_variables": sol.n_variables,
        "n_constraints": sol.n_constraints, "settings": asdict(settings),
        "seconds": {**{k: float(v) for k, v in seconds.items()},
                    **{k: float(v) for k, v in sol.timing.items()}},
        "units": {"lengths": "m", "scale": "1", "emg_scales": "1 (of the peak-normalized envelope)",
                  "nrmse": "fraction of the ID torque's range", "seconds": "s"},
    }


def report_markdown(report: dict) -> str:
    """The calibration report as Markdown tables."""
    lines = [f"# Musculotendon calibration of {report['model']}", "",
             f"Trials: {', '.join(report['trials'])}; tracked coordinates: {', '.join(report['coordinates'])}.",
             f"IPOPT: {report['ipopt_status']} after {report['iterations']} iterations, objective "
             f"{report['objective']:.6g}; success: {report['success']}.", "",
             "| muscle | l_opt initial (m) | l_opt (m) | scale | l_TS initial (m) | l_TS (m) | scale | EMG scale |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in report["parameters"]:
        o, t = r["optimal_fiber_length_m"], r["tendon_slack_length_m"]
        k = report["emg_scales"].get(r["muscle"])
        lines.append(f"| {r['muscle']} | {o['initial']:.4f} | {o['calibrated']:.4f} | {o['scale']:.3f} | "
                     f"{t['initial']:.4f} | {t['calibrated']:.4f} | {t['scale']:.3f} | "
                     f"{'' if k is None else f'{k:.3f}'} |")
    lines += ["", "Parameters at a bound:", ""]
    lines += [f"- {b['parameter']}: {b['bound']} ({b['value']:.4g})" for b in report["at_bound"]] or ["- none"]
    lines += ["", "Fit on the calibration trials (model vs inverse-dynamics torque):", "",
              "| trial | coordinate | R² | nRMSE |", "| --- | --- | --- | --- |"]
    for tr, d in report["fit"].items():
        for c, v in d.items():
            lines.append(f"| {tr} | {c} | {v['r2']:.3f} | {v['nrmse']:.3f} |")
    lines.append("")
    return "\n".join(lines)


def evaluate_mt(models: Mapping[str, object], trials: Sequence, *, side: str, coordinates: Sequence[str],
                muscles: Sequence[str], emg_map: Mapping[str, str], emg_peaks: Mapping[str, float],
                emg_scales: Mapping[str, Mapping[str, float]], settings: CalibrationSettings | None = None
                ) -> dict:
    """Tracking simulations of ``trials`` with each model (label -> .osim) and their metrics.

    ``emg_scales[label]`` gives the fixed EMG scale factors of that model's tracking (muscle ->
    factor; the muscles of ``emg_map`` that are tracked), ``emg_peaks`` the normalization peaks
    (from the calibration trials). Returns ``{label: {"metrics": ..., "seconds": s, "status": str}}``.
    """
    from ..model.muscle_parameters import read_muscle_parameters
    from ..model.osim import as_model

    out = {}
    for label, path in models.items():
        m = as_model(path)
        prepared = prepare_calibration_trials(m, trials, coordinates=coordinates, muscles=muscles,
                                              emg_map=dict(emg_map), side=side)
        scales = dict(emg_scales[label])
        tr = _normalized(prepared, emg_peaks, list(scales))
        run = track_trials(read_muscle_parameters(m).subset(list(muscles)), tr, emg_scales=scales, settings=settings)
        out[label] = {"metrics": tracking_metrics(run), "seconds": run.seconds, "status": run.solution.status,
                      "success": bool(run.solution.success), "run": run}
    return out
