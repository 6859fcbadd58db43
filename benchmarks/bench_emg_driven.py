"""EMG-driven calibration on knee-grand-challenge-GC5-PS (issue 7 acceptance: <= 60 s on 2 cores).

Run:  python benchmarks/bench_emg_driven.py [--runs 1] [--hybrid] [--no-synergists]

Calibrates the default model (15 EMG muscles and semiten, bfsh driven by the semimem, bifeml
channels, vasint by the mean of the vasmed and vaslat envelopes; left knee, delays 10/20/30/40 samples, 3 starts) on ss1, ss3, ss8 and
predicts ss9, ss11. Prints, separately:
* the OpenSim-side preparation (C3D, envelopes, inverse dynamics, musculotendon geometry) of the
  three calibration trials;
* the calibration proper (CasADi graph + IPOPT runs in the CasADi worker process), which is the
  time the acceptance criterion bounds; and the time of each IPOPT run;
* the held-out knee flexion moment metrics.
The machine load is printed too (the 2 cores are shared).

``--cv [NAME ...]`` instead runs the model selection of docs/emg_driven.md: leave-one-trial-out
cross-validation within ss1, ss3, ss8 (calibrate on two, predict the third; ss9 and ss11 are not
read) for the named candidates (default: all of CANDIDATES, 3 calibrations each) and prints the
knee nRMSE per fold and its mean.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
DATA = Path(os.environ.get("MYOFORCE_SHARED_DATA", HERE.parents[1] / "shared" / "data")) / "knee-grand-challenge-GC5-PS"


CALIBRATION = ("ss1", "ss3", "ss8")
ALL_COORDINATES = ("knee_angle_l", "ankle_angle_l", "hip_flexion_l")
#: candidate -> calibrate_emg_driven options (``coordinates`` among ALL_COORDINATES); docs/emg_driven.md
CANDIDATES = {
    "previous_default": {"synergists": None},
    "knee_ankle": {"synergists": None, "coordinates": ["knee_angle_l", "ankle_angle_l"]},
    "knee_hip": {"synergists": None, "coordinates": ["knee_angle_l", "hip_flexion_l"]},
    "knee_ankle_hip": {"synergists": None, "coordinates": list(ALL_COORDINATES)},
    "trial_peak": {"synergists": None, "normalization": "trial_peak"},
    "regularization_1e-5": {"synergists": None, "regularization": 1e-5},
    "regularization_1e-4": {"synergists": None, "regularization": 1e-4},
    "regularization_1e-3": {"synergists": None, "regularization": 1e-3},
    "synergists": {},
    # issue 7 second round, each on top of the synergists default (docs/emg_driven.md)
    "per_muscle_activation": {"activation_parameters": "per_muscle"},
    "per_muscle_shape": {"activation_parameters": ("shape_factor",)},
    "delays_5": {"delays": tuple(range(10, 41, 5))},
    "vasint_mean_vasti": {"synergists": {"semiten_l": "semimem_l", "bfsh_l": "bflh_l",
                                         "vasint_l": ("vasmed_l", "vaslat_l")}},
}


def cross_validate(names) -> None:
    import numpy as np

    from myoforce.model.osim import as_model
    from myoforce.pipeline.emg_driven import calibrate_emg_driven, predict_emg_driven, prepare_trial, trial_files

    unknown = [n for n in names if n not in CANDIDATES]
    if unknown:
        raise SystemExit(f"unknown candidate(s) {unknown}; known: {list(CANDIDATES)}")
    model = as_model(DATA / "model" / "GC5.osim")
    muscles = [mu for mu in model.muscle_names if mu.endswith("_l")]
    channels = ["gracilis", "semimem", "bifeml", "vasmed", "vaslat", "rf", "medgas", "latgas", "tfl", "tibant",
                "peronl", "soleus", "addmag", "gmax", "gmed", "sartorius"]  # PROVENANCE.md
    # prepared once with every candidate coordinate and muscle; the model reads the ones it needs
    prepared = {s: prepare_trial(model, trial_files(DATA / f"PS_ngait_og_{s}.c3d"), coordinates=ALL_COORDINATES,
                                 muscles=muscles, channels=channels) for s in CALIBRATION}

    print("candidate | " + " | ".join(f"predict {s}" for s in CALIBRATION) + " | mean knee nRMSE (%)")
    for name in names:
        kw = dict(CANDIDATES[name])
        coords = kw.pop("coordinates", ["knee_angle_l"])
        scores = []
        for test in CALIBRATION:
            cal = calibrate_emg_driven(model, [prepared[s] for s in CALIBRATION if s != test], coordinates=coords, **kw)
            pred = predict_emg_driven(cal.parameters, prepared[test], model=model)
            scores.append(pred.metrics["knee_angle_l"]["nRMSE_percent_of_peak"])
        print(f"{name} | " + " | ".join(f"{v:.1f}" for v in scores) + f" | {np.mean(scores):.2f}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=1, help="calibrations to time (preparation reused)")
    parser.add_argument("--hybrid", action="store_true", help="hybrid mode (static optimization for muscles without EMG)")
    parser.add_argument("--cv", nargs="*", default=None, metavar="NAME",
                        help=f"cross-validation within ss1/ss3/ss8 of candidates {list(CANDIDATES)} (default all)")
    parser.add_argument("--no-synergists", action="store_true",
                        help="leave out the knee muscles without EMG (semiten, bfsh, vasint) instead of driving them "
                             "by their synergist's channel (the default before the cross-validation)")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    if args.cv is not None:
        cross_validate(args.cv or list(CANDIDATES))
        return
    from myoforce.model.osim import as_model
    from myoforce.pipeline.emg_driven import calibrate_emg_driven, predict_emg_driven

    trials = [DATA / f"PS_ngait_og_{s}.c3d" for s in ("ss1", "ss3", "ss8")]
    print(f"load average before: {os.getloadavg()[0]:.2f} (cores: {os.cpu_count()})")
    t0 = time.perf_counter()
    options = {"hybrid": args.hybrid, "synergists": None if args.no_synergists else "auto"}
    model = as_model(DATA / "model" / "GC5.osim")
    cal = calibrate_emg_driven(model, trials, **options)
    first = time.perf_counter() - t0
    r = cal.report
    seconds = [r.seconds]
    for _ in range(args.runs - 1):
        seconds.append(calibrate_emg_driven(model, cal.prepared, **options).report.seconds)
    print(f"preparation (OpenSim side, 3 trials): {r.preparation_seconds:.1f} s")
    print(f"calibration (CasADi + IPOPT, {len(r.starts)} runs): {statistics.median(seconds):.1f} s "
          f"(median of {len(seconds)}; all {', '.join(f'{s:.1f}' for s in seconds)})")
    for s in r.starts:
        print(f"  delay {s['delay']:2d}: objective {s['objective']:.6f}, {s['status']}, {s['iterations']} iterations, "
              f"{s['seconds']:.1f} s")
    print(f"fit end to end (first run, incl. worker start-up): {first:.1f} s")
    print(f"calibration <= 60 s: {'yes' if statistics.median(seconds) <= 60 else 'NO'}")
    for s in ("ss9", "ss11"):
        m = predict_emg_driven(cal.parameters, DATA / f"PS_ngait_og_{s}.c3d", model=model).metrics["knee_angle_l"]
        print(f"held-out {s}: R {m['R']:.3f}  ME {m['ME']:.2f} N*m  RMSE {m['RMSE']:.2f} N*m  "
              f"RMSE/BM {m['RMSE_per_body_mass']:.3f} N*m/kg  nRMSE {m['nRMSE_percent_of_peak']:.1f} %")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
