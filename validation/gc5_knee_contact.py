"""Left-knee contact force of GC5 subject PS vs the instrumented tibial tray (eTibia), 5 trials.

    python validation/gc5_knee_contact.py [--out DIR] [--cache DIR] [--methods so-II,so-opensim,...]
        [--model GC5|Rajagopal2015-scaled] [--data DIR] [--emg-params params.json]

``emg-driven`` and ``emg-assisted`` among ``--methods`` read the EMG-driven model calibrated on
ss1, ss3 and ss8 with the same model (``myoforce emg-driven calibrate``, ``--emg-params``); the
script then also prints the EMG-driven knee-moment agreement with inverse dynamics per trial.

Prints one table per compared quantity and writes DIR/gc5_knee_contact.json with every number
(per trial, per method: Pearson r, RMSE in N and %BW, error at the measured peak, peaks) and the
101-sample curves. Method and choices: validation/gc5.py
and docs/validation.md.
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import numpy as np

import gc5 as _gc5  # validation/gc5.py, beside this script (python puts the script's folder on sys.path)

QUANTITIES = (("total", "magnitude", "F_total_magnitude"), ("medial", "medial", "F_medial"),
              ("lateral", "lateral", "F_lateral"))


def _default_data() -> Path:
    """$MYOFORCE_SHARED_DATA/<dataset> (as tests/conftest.py), else ../shared/data/<dataset>."""
    import os

    env = os.environ.get("MYOFORCE_SHARED_DATA")
    root = Path(env) if env else Path(__file__).resolve().parents[2] / "shared" / "data"
    return root / _gc5.DATASET


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=None, help=f"the {_gc5.DATASET} folder")
    ap.add_argument("--model", default="GC5", help="model/<NAME>.osim of the dataset (default GC5)")
    ap.add_argument("--methods", default="so-I,so-II,so-III,so-IV,so-opensim")
    ap.add_argument("--trials", default=",".join(_gc5.TRIALS))
    ap.add_argument("--lowpass", type=float, default=_gc5.LOWPASS,
                    help="low-pass cut-off of kinematics and GRF forces, Hz (default 6)")
    ap.add_argument("--cache", type=Path, default=_gc5.default_cache() / "gc5")
    ap.add_argument("--out", type=Path, default=Path("validation_out"))
    ap.add_argument("--contributions", default="so-II",
                    help="methods for the per-muscle-group decomposition of the axial knee force ('' for none)")
    ap.add_argument("--emg-params", type=Path, default=None,
                    help="EMG-driven parameters (myoforce emg-driven calibrate on ss1, ss3, ss8 with --model), "
                         "needed by the methods emg-driven and emg-assisted")
    args = ap.parse_args(argv)

    from myoforce.model.osim import load_model
    from myoforce.validation.references import read_etibia

    data = args.data or _default_data()
    if not data.is_dir():
        data = Path("/work/shared/data") / _gc5.DATASET
    model_path = data / "model" / f"{args.model}.osim"
    methods = [m for m in args.methods.split(",") if m]
    trials = [t for t in args.trials.split(",") if t]
    etibia = read_etibia(data / "eTibia_data.mat")
    lp = args.lowpass
    emg_methods = [m for m in methods if m in _gc5.EMG_METHODS]
    params = None
    if emg_methods:
        from myoforce.pipeline.emg_driven import read_parameters

        if args.emg_params is None:
            ap.error(f"methods {emg_methods} need --emg-params (myoforce emg-driven calibrate on ss1, ss3, ss8)")
        params = read_parameters(args.emg_params)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # OpenSim 3.3-format model warnings
        model = load_model(model_path)

    results = {"dataset": str(data), "model": str(model_path), "body_weight_N": _gc5.BODY_WEIGHT,
               "lowpass_hz": args.lowpass, "knee_joint": _gc5.KNEE,
               "etibia_trial_order": list(etibia.trial_names), "trials": {}}
    t_start = time.perf_counter()
    for trial in trials:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            prep = _gc5.prepare_trial(model, data, trial, cache=args.cache, lowpass=lp)
        ref = etibia.trial(trial)
        entry = {"cycle_s": list(prep.cycle), "methods": {},
                 "measured": {q: ref.channel(col).tolist() for q, _, col in QUANTITIES}}
        emg = None
        if emg_methods:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                emg = _gc5.emg_trial(model, data, trial, params)
            entry["emg_driven_knee_moment"] = emg[0].metrics["knee_angle_l"]
        for method in methods:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                if method in _gc5.EMG_METHODS:
                    t_m = time.perf_counter()
                    knee, sol = _gc5.solve_emg_method(model, emg[0], emg[1], method, params, prep.cycle)
                    rm = sol.reserve_moments
                    info = {"solver": method, "seconds": time.perf_counter() - t_m,
                            "frames_solved": int(np.sum(sol.success)), "n_frames": int(sol.n_frames),
                            "knee_l_reserve_rms_Nm": float(np.sqrt(np.mean(rm.channel("knee_angle_l") ** 2))),
                            "muscles": list(sol.forces.labels)}
                elif method == "so-opensim":
                    force_file, seconds = _gc5.opensim_static_optimization(model, data, trial, args.cache, lowpass=lp)
                    forces = _gc5.read_opensim_forces(force_file, _gc5.trial_paths(data, trial)["ik"])
                    # the coordinates OpenSim's SO ran on: the IK copy with the patella angles in radians
                    ik_os = _gc5.coupled_in_radians(_gc5.trial_paths(data, trial)["ik"], model,
                                                    force_file.parent / "ik_coupled_in_radians.mot")
                    kin = _gc5.opensim_kinematics(model, ik_os, forces.time, lowpass=lp)
                    info = {"solver": "OpenSim 4.6 AnalyzeTool StaticOptimization", "forces_file": str(force_file),
                            "opensim_seconds": seconds}
                    info.update(_gc5.reserve_info(forces, prep))
                else:
                    forces, info = _gc5.solve_myoforce(model, prep, method)
                    kin = prep.kinematics
                if method not in _gc5.EMG_METHODS:  # the EMG methods' loads: solve_emg_method
                    knee = _gc5.knee_contact(model, kin, forces, _gc5.trial_paths(data, trial)["grf"], prep.cycle,
                                             lowpass=lp)
            metrics = {q: _gc5.compare(knee[key], ref.channel(col)) for q, key, col in QUANTITIES}
            metrics["total_axial"] = _gc5.compare(knee["axial"], ref.channel("F_total_magnitude"))
            entry["methods"][method] = {"info": info, "metrics": metrics,
                                        "curves": {k: v.tolist() for k, v in knee.items()}}
            if method in args.contributions.split(",") and method not in _gc5.EMG_METHODS:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    parts = _gc5.contributions(model, kin, forces, _gc5.trial_paths(data, trial)["grf"], prep.cycle,
                                               lowpass=lp)
                k_meas = int(np.argmax(ref.channel("F_total_magnitude")))
                k_model = int(np.argmax(knee["axial"][:40]))  # first (loading-response) peak, 0-39 %
                entry["methods"][method]["contributions_axial_N"] = {
                    "at_measured_peak_percent": k_meas, "at_model_first_peak_percent": k_model,
                    "at_measured_peak": {g: float(v[k_meas]) for g, v in parts.items()},
                    "at_model_first_peak": {g: float(v[k_model]) for g, v in parts.items()},
                    "curves": {g: v.tolist() for g, v in parts.items()}}
        results["trials"][trial] = entry
    results["seconds"] = time.perf_counter() - t_start

    # summary per method
    summary = {}
    for method in methods:
        per = [results["trials"][t]["methods"][method]["metrics"]["total"] for t in trials]
        summary[method] = {
            "r_min": min(p["r"] for p in per), "r_mean": float(np.mean([p["r"] for p in per])),
            "abs_error_at_measured_peak_max_pct": max(abs(p["error_at_measured_peak_pct"]) for p in per),
            "rmse_pBW_mean": float(np.mean([p["rmse_pBW"] for p in per])),
            "target_met_all_trials": all(p["r"] >= 0.9 and abs(p["error_at_measured_peak_pct"]) <= 10.0 for p in per),
            # issue 15, every trial: total r >= 0.93 and |error at the measured peak| <= 10 %, medial r >= 0.93,
            # lateral r >= 0.8
            "issue15_targets": {
                "total_r": all(p["r"] >= 0.93 for p in per),
                "total_peak": all(abs(p["error_at_measured_peak_pct"]) <= 10.0 for p in per),
                "medial_r": all(results["trials"][t]["methods"][method]["metrics"]["medial"]["r"] >= 0.93
                                for t in trials),
                "lateral_r": all(results["trials"][t]["methods"][method]["metrics"]["lateral"]["r"] >= 0.8
                                 for t in trials)},
        }
    results["summary"] = summary

    for q in ("total", "total_axial", "medial", "lateral"):
        print(f"\nleft knee {q} contact force vs eTibia "
              f"({'|F|' if q == 'total' else '-F_y' if q == 'total_axial' else q}; BW = {_gc5.BODY_WEIGHT:.2f} N)")
        print(f"{'method':<11}{'trial':<6}{'r':>7}{'RMSE N':>9}{'RMSE %BW':>10}{'err@peak %':>12}"
              f"{'peak-peak %':>12}{'peak model N':>14}{'peak meas N':>13}")
        for method in methods:
            for t in trials:
                m = results["trials"][t]["methods"][method]["metrics"][q]
                print(f"{method:<11}{t:<6}{m['r']:>7.3f}{m['rmse_N']:>9.0f}{m['rmse_pBW']:>10.1f}"
                      f"{m['error_at_measured_peak_pct']:>12.1f}{m['peak_to_peak_error_pct']:>12.1f}"
                      f"{m['peak_model_N']:>14.0f}{m['peak_measured_N']:>13.0f}")
    print("\nsummary (total |F|): target r >= 0.9 and |error at measured peak| <= 10 % on every trial")
    for method, s in summary.items():
        print(f"{method:<11} r min {s['r_min']:.3f}  mean {s['r_mean']:.3f}  max |err@peak| "
              f"{s['abs_error_at_measured_peak_max_pct']:.1f} %  mean RMSE {s['rmse_pBW_mean']:.1f} %BW  "
              f"target met: {s['target_met_all_trials']}")
    print("\nissue 15 (every trial): total r >= 0.93, |err@peak| <= 10 %, medial r >= 0.93, lateral r >= 0.8")
    print(f"{'method':<13}{'trial':<6}{'total r':>8}{'err@peak %':>11}{'medial r':>9}{'lateral r':>10}")
    for method in methods:
        for t in trials:
            mt = results["trials"][t]["methods"][method]["metrics"]
            print(f"{method:<13}{t:<6}{mt['total']['r']:>8.3f}{mt['total']['error_at_measured_peak_pct']:>11.1f}"
                  f"{mt['medial']['r']:>9.3f}{mt['lateral']['r']:>10.3f}")
        hold = summary[method]["issue15_targets"]
        print(f"{method:<13}targets met: " + ", ".join(f"{k} {'yes' if v else 'no'}" for k, v in hold.items()))
    if emg_methods:
        print("\nEMG-driven knee flexion moment vs inverse dynamics (calibrated on ss1, ss3, ss8)")
        for t in trials:
            mt = results["trials"][t]["emg_driven_knee_moment"]
            print(f"{t:<6}R {mt['R']:.3f}  RMSE {mt['RMSE']:.2f} N*m  nRMSE {mt['nRMSE_percent_of_peak']:.1f} %")
    for method in [m for m in args.contributions.split(",") if m in methods and m not in _gc5.EMG_METHODS]:
        print(f"\n{method}: axial knee force by source at the measured peak (N); '/' then at the model's first peak")
        groups = list(results["trials"][trials[0]]["methods"][method]["contributions_axial_N"]["at_measured_peak"])
        print(f"{'trial':<6}{'%meas':>6}{'%model':>7}" + "".join(f"{g[:14]:>16}" for g in groups))
        for t in trials:
            c = results["trials"][t]["methods"][method]["contributions_axial_N"]
            print(f"{t:<6}{c['at_measured_peak_percent']:>6}{c['at_model_first_peak_percent']:>7}"
                  + "".join(f"{c['at_measured_peak'][g]:>8.0f}/{c['at_model_first_peak'][g]:<7.0f}" for g in groups))
    suffix = "" if lp == _gc5.LOWPASS else f"_lp{lp:g}"
    out = args.out / f"gc5_knee_contact_{args.model}{suffix}.json"
    _gc5.dump_json(results, out)
    print(f"\nwrote {out} ({results['seconds']:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
