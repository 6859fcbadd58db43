"""GC5-PS musculotendon calibration (issue 14 acceptance): FCM vs NSM in tracking simulations of held-out gait.

Run:  python validation/gc5_calibrate_mt.py [--out /tmp/gc5_calibrate_mt] [--bounds baseline|wide]
                                             [--sagittal-only] [--skip-nsm-build]

1. NSM: the subject model GC5.osim with the optimal fiber and tendon slack lengths of its left-leg
   muscles from the operating-condition-preserving scaling of the generic Rajagopal 2016 model
   (``myoforce.model.mt_scaling.scale_mt_parameters_modenese``, Modenese et al. 2016); every other
   parameter is GC5's (its knee muscles at 0.6 x F_max, PROVENANCE.md).
2. FCM: ``calibrate_mt`` of the NSM on the gait trials ss1, ss3, ss8 (left leg, hip/knee/ankle
   torques tracked, the knee and ankle muscles with a usable EMG channel calibrated, all 15 usable
   channels tracked with their own scale factors), timed, with the machine's load average.
3. The NSM's own EMG scale factors: the same calibration problem on ss1, ss3, ss8 with no
   musculotendon parameter free, so both models are evaluated with scale factors fitted on the
   same calibration trials.
4. Tracking simulations of the held-out trials ss9 and ss11 with each model: knee flexion (and
   every tracked coordinate) R² and nRMSE (RMSE / range of the ID torque) of model vs ID
   torques, and the cross-correlation of excitations with EMG; then the parameters at a bound.

Nothing is chosen on ss9 or ss11: they are read only in step 4.
"""

from __future__ import annotations

import argparse
import os
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DATA = Path(os.environ.get("MYOFORCE_SHARED_DATA", HERE.parents[1] / "shared" / "data")) / "knee-grand-challenge-GC5-PS"
GENERIC = DATA.parent / "opensim-rajagopal-walk-emg" / "rajagopal-models" / "Rajagopal2016.osim"
CALIBRATION = ("ss1", "ss3", "ss8")
HELD_OUT = ("ss9", "ss11")
#: GC5-PS EMG channels (PROVENANCE.md) -> Rajagopal muscles of the left leg
EMG_MAP = {"semimem_l": "semimem", "bflh_l": "bifeml", "vasmed_l": "vasmed", "vaslat_l": "vaslat", "recfem_l": "rf",
           "gasmed_l": "medgas", "gaslat_l": "latgas", "tfl_l": "tfl", "tibant_l": "tibant", "perlong_l": "peronl",
           "soleus_l": "soleus", "addmagMid_l": "addmag", "glmax2_l": "gmax", "glmed2_l": "gmed", "sart_l": "sartorius",
           "grac_l": "gracilis"}


def build_nsm(out: Path) -> Path:
    from myoforce.model.mt_scaling import scale_mt_parameters_modenese
    from myoforce.model.muscle_parameters import read_muscle_parameters, write_muscle_parameters

    gc5 = read_muscle_parameters(DATA / "model" / "GC5.osim")
    left = [m for m in gc5.names if m.endswith("_l")]
    scaled, _ = scale_mt_parameters_modenese(GENERIC, DATA / "model" / "GC5.osim",
                                             read_muscle_parameters(GENERIC).subset(left))
    own = gc5.subset(left)
    nsm = replace(own, optimal_fiber_length=scaled.optimal_fiber_length, tendon_slack_length=scaled.tendon_slack_length)
    return write_muscle_parameters(DATA / "model" / "GC5.osim", nsm, out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("/tmp/gc5_calibrate_mt"))
    parser.add_argument("--bounds", default="baseline", choices=("baseline", "wide"))
    parser.add_argument("--sagittal-only", action="store_true", help="no frontal/transverse torque tracking")
    parser.add_argument("--skip-nsm-build", action="store_true", help="reuse OUT/nsm.osim")
    parser.add_argument("--reuse-fcm", action="store_true",
                        help="reuse OUT/fcm.osim and OUT/fcm.report.json of an earlier run (no new calibration)")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    from myoforce.optimal_control.calibration import CalibrationSettings
    from myoforce.pipeline.calibrate_mt import calibrate_mt, evaluate_mt

    args.out.mkdir(parents=True, exist_ok=True)
    nsm = args.out / "nsm.osim"
    t0 = time.perf_counter()
    if not (args.skip_nsm_build and nsm.is_file()):
        build_nsm(nsm)
    print(f"NSM (Modenese 2016 scaling of Rajagopal 2016 onto GC5, left leg): {nsm} "
          f"({time.perf_counter() - t0:.1f} s)")
    settings = CalibrationSettings(bounds=args.bounds, track_frontal_transverse=not args.sagittal_only)
    trials = [DATA / f"PS_ngait_og_{s}.c3d" for s in CALIBRATION]
    load0 = os.getloadavg()
    if args.reuse_fcm:
        import json

        r = json.loads((args.out / "fcm.report.json").read_text())
        fcm_scales, peaks = r["emg_scales"], r["emg_peaks_V"]
        print("(reusing the calibration of an earlier run: its report follows)")
    else:
        cal = calibrate_mt(nsm, trials, out=args.out / "fcm.osim", side="l", emg_map=EMG_MAP, settings=settings,
                           overwrite=True)
        r = cal.report
        fcm_scales, peaks = dict(cal.result.emg_scales), dict(cal.emg_peaks)
    load1 = os.getloadavg()
    print(f"\ncalibrate-mt on {', '.join(CALIBRATION)}: IPOPT {r['ipopt_status']} after {r['iterations']} iterations, "
          f"{r['n_variables']} variables; preparation {r['seconds']['preparation']:.1f} s, calibration "
          f"{r['seconds']['calibration']:.1f} s wall (NLP build {r['seconds'].get('nlp_build', float('nan')):.1f} s, "
          f"IPOPT {r['seconds'].get('nlp_solve', float('nan')):.1f} s wall / "
          f"{r['seconds'].get('nlp_solve_cpu', float('nan')):.1f} s CPU of the worker)")
    print(f"machine load average (1 min) before / after{' (this run, not the reused calibration)' if args.reuse_fcm else ''}: "
          f"{load0[0]:.1f} / {load1[0]:.1f} on {os.cpu_count()} cores "
          "(shared with other agents: wall times are not those of a quiet machine)")
    print(f"calibrated muscles: {', '.join(r['calibrated_muscles'])}")
    print("muscle | l_opt scale | l_TS scale | EMG scale")
    for row in r["parameters"]:
        print(f"{row['muscle']} | {row['optimal_fiber_length_m']['scale']:.3f} | "
              f"{row['tendon_slack_length_m']['scale']:.3f} | {r['emg_scales'].get(row['muscle'], float('nan')):.3f}")
    print("parameters at a bound:")
    for b in r["at_bound"]:
        print(f"  {b['parameter']}: {b['bound']} ({b['value']:.4g})")

    base = calibrate_mt(nsm, trials, side="l", emg_map=EMG_MAP, muscles=[], settings=settings)
    print(f"\nNSM EMG scale factors on {', '.join(CALIBRATION)}: IPOPT {base.report['ipopt_status']}, "
          f"{base.seconds['calibration']:.1f} s")

    emg_muscles = list(peaks)
    ev = evaluate_mt({"FCM": args.out / "fcm.osim", "NSM": nsm}, [DATA / f"PS_ngait_og_{s}.c3d" for s in HELD_OUT],
                     side="l", coordinates=r["coordinates"], muscles=r["problem_muscles"],
                     emg_map={m: EMG_MAP[m] for m in emg_muscles}, emg_peaks=peaks,
                     emg_scales={"FCM": fcm_scales, "NSM": dict(base.result.emg_scales)}, settings=settings)
    print("\ntracking simulations of the held-out trials (model vs ID torque)")
    print("trial | coordinate | FCM R² | NSM R² | FCM nRMSE | NSM nRMSE")
    knee = {"FCM": [], "NSM": []}
    for trial in ev["FCM"]["metrics"]:
        for c in r["coordinates"]:
            f, n = ev["FCM"]["metrics"][trial]["coordinates"][c], ev["NSM"]["metrics"][trial]["coordinates"][c]
            print(f"{trial} | {c} | {f['r2']:.3f} | {n['r2']:.3f} | {f['nrmse']:.3f} | {n['nrmse']:.3f}")
            if c == "knee_angle_l":
                knee["FCM"].append(f["nrmse"])
                knee["NSM"].append(n["nrmse"])
    for label in ("FCM", "NSM"):
        xc = [v for d in ev[label]["metrics"].values() for v in d.get("emg_xcorr", {}).values()]
        print(f"{label}: tracking IPOPT {ev[label]['status']} ({ev[label]['seconds']:.1f} s); excitation-EMG "
              f"cross-correlation mean {np.mean(xc):.3f} (min {np.min(xc):.3f}, {len(xc)} muscle-trials)")
    f, n = np.mean(knee["FCM"]), np.mean(knee["NSM"])
    print(f"\nknee flexion nRMSE, mean of {', '.join(HELD_OUT)}: FCM {f:.3f}, NSM {n:.3f} -> "
          f"{'FCM below NSM' if f < n else 'FCM NOT below NSM'}")


if __name__ == "__main__":
    main()
