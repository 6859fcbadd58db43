"""Weights of the EMG-assisted method by leave-one-trial-out cross-validation on GC5-PS ss1, ss3, ss8.

    python validation/gc5_emg_assisted_cv.py [--cache DIR] [--out DIR] [--model GC5] [--data DIR]

Reads only the calibration trials ss1, ss3 and ss8 (never ss9, ss11, nor the implant forces). For
each held-out trial h: the EMG-driven model calibrated on the two others (``myoforce emg-driven
calibrate``'s defaults; cached in ``--cache`` as ``<model>_wo_<h>.json``), h's whole-model muscle
problem (:func:`gc5.emg_trial`), then for every candidate (w_emg, w_tau):

* moment error: RMS of the knee reserve (what the muscles do not produce of the ID knee moment)
  over the trial, divided by the peak |ID knee moment|;
* EMG prediction error: each EMG-driven muscle that spans the knee is left out in turn (solved as a
  muscle without EMG, :meth:`EMGDrivenParameters.without_muscles`) and its activation is compared
  with the activation the calibrated model gives it from its measured EMG (RMS difference).

Score = mean over folds of (mean EMG prediction error + moment error); both are dimensionless
(activation, fraction of the peak moment). The candidate with the lowest score is the default
(:data:`myoforce.solvers.emg_assisted.DEFAULT_EMG_WEIGHT`, ``DEFAULT_MOMENT_WEIGHT``). Prints one row per
candidate and writes DIR/gc5_emg_assisted_cv.json.
"""

from __future__ import annotations

import argparse
import itertools
import time
import warnings
from pathlib import Path

import numpy as np

import gc5 as _gc5  # validation/gc5.py, beside this script

CALIBRATION = ("ss1", "ss3", "ss8")
EMG_WEIGHTS = (0.1, 1.0, 10.0)
MOMENT_WEIGHTS = (10.0, 100.0, 1000.0)


def fold_parameters(model, data: Path, held_out: str, cache: Path, model_name: str):
    """The EMG-driven parameters calibrated on the calibration trials other than ``held_out`` (cached)."""
    from myoforce.pipeline.emg_driven import calibrate_emg_driven, read_parameters

    path = cache / f"{model_name}_wo_{held_out}.json"
    if not path.is_file():
        cache.mkdir(parents=True, exist_ok=True)
        trials = [_gc5.trial_paths(data, t)["c3d"] for t in CALIBRATION if t != held_out]
        calibrate_emg_driven(model, trials, out=path, coordinates=("knee_angle_l",))
    return read_parameters(path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=None, help=f"the {_gc5.DATASET} folder")
    ap.add_argument("--model", default="GC5", help="model/<NAME>.osim of the dataset (default GC5)")
    ap.add_argument("--cache", type=Path, default=_gc5.default_cache() / "gc5_emg_cv")
    ap.add_argument("--out", type=Path, default=Path("validation_out"))
    ap.add_argument("--held-out", default=",".join(CALIBRATION),
                    help="folds to compute now (each fold's scores are kept in --cache; the table needs all three)")
    args = ap.parse_args(argv)

    from myoforce.model.osim import load_model
    from myoforce.solvers import EMGAssisted, make_solver

    data = args.data or (Path(__file__).resolve().parents[2] / "shared" / "data" / _gc5.DATASET)
    if not data.is_dir():
        data = Path("/work/shared/data") / _gc5.DATASET
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = load_model(data / "model" / f"{args.model}.osim")
    knee = "knee_angle_l"
    t0 = time.perf_counter()
    candidates = list(itertools.product(EMG_WEIGHTS, MOMENT_WEIGHTS))
    per = {c: {"emg": [], "moment": []} for c in candidates}
    folds = {}
    import json

    todo = [h for h in args.held_out.split(",") if h]
    bad = [h for h in todo if h not in CALIBRATION]
    if bad:
        ap.error(f"--held-out: {bad} are not calibration trials {CALIBRATION}")
    for h in CALIBRATION:
        fold_file = args.cache / f"{args.model}_cv_fold_{h}.json"
        grid = [list(c) for c in candidates]
        if fold_file.is_file():
            cached = json.loads(fold_file.read_text())
            if cached["grid"] == grid:
                folds[h] = cached["fold"]
                for c, e, mo in zip(candidates, cached["emg"], cached["moment"]):
                    per[c]["emg"].append(e)
                    per[c]["moment"].append(mo)
                print(f"{h}: read {fold_file}")
                continue
        if h not in todo:
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            P = fold_parameters(model, data, h, args.cache, args.model)
            res, problem = _gc5.emg_trial(model, data, h, P)
            names, a_hat, _f, _k = EMGAssisted(parameters=P).emg_activations(problem)
        geo = problem.geometry
        j_knee = geo.coordinates.index(knee)
        arms = np.asarray(geo.moment_arms)[:, [geo.muscles.index(m) for m in names], j_knee]
        spanning = [m for i, m in enumerate(names) if np.max(np.abs(arms[:, i])) > 1e-3]
        tau = problem.joint_moments.moments.channel(knee)
        peak = float(np.max(np.abs(tau)))
        folds[h] = {"calibrated_on": [t for t in CALIBRATION if t != h], "left_out_muscles": spanning}
        for we, wt in candidates:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                sol = make_solver("emg-assisted", parameters=P, emg_weight=we, moment_weight=wt).solve(problem)
                moment = float(np.sqrt(np.mean(sol.reserve_moments.channel(knee) ** 2)) / peak)
                errs = []
                for m in spanning:
                    s_m = make_solver("emg-assisted", parameters=P.without_muscles([m]), emg_weight=we,
                                      moment_weight=wt).solve(problem)
                    errs.append(float(np.sqrt(np.mean((s_m.activations.channel(m) - a_hat[:, names.index(m)]) ** 2))))
            per[(we, wt)]["emg"].append(float(np.mean(errs)))
            per[(we, wt)]["moment"].append(moment)
            print(f"{h}: w_emg {we:g} w_tau {wt:g}: EMG prediction error {np.mean(errs):.4f}, knee moment error "
                  f"{100 * moment:.2f} % of peak", flush=True)
        _gc5.dump_json({"grid": grid, "fold": folds[h], "emg": [per[c]["emg"][-1] for c in candidates],
                        "moment": [per[c]["moment"][-1] for c in candidates]}, fold_file)
    if len(folds) < len(CALIBRATION):
        print(f"folds done: {sorted(folds)}; run the others (--held-out) for the table")
        return 0
    rows = []
    for c in candidates:
        e, mo = float(np.mean(per[c]["emg"])), float(np.mean(per[c]["moment"]))
        rows.append({"emg_weight": c[0], "moment_weight": c[1], "emg_prediction_error": per[c]["emg"],
                     "knee_moment_error": per[c]["moment"], "mean_emg_prediction_error": e,
                     "mean_knee_moment_error": mo, "score": e + mo})
    best = min(rows, key=lambda r: r["score"])
    print("\nleave-one-trial-out CV on ss1, ss3, ss8 (score = EMG prediction error + knee moment error / peak)")
    print(f"{'w_emg':>7}{'w_tau':>8}{'EMG err ss1/ss3/ss8':>24}{'moment % ss1/ss3/ss8':>24}{'score':>9}")
    for r in rows:
        e = "/".join(f"{x:.3f}" for x in r["emg_prediction_error"])
        mo = "/".join(f"{100 * x:.1f}" for x in r["knee_moment_error"])
        mark = "  <- chosen" if r is best else ""
        print(f"{r['emg_weight']:>7g}{r['moment_weight']:>8g}{e:>24}{mo:>24}{r['score']:>9.4f}{mark}")
    out = args.out / f"gc5_emg_assisted_cv_{args.model}.json"
    _gc5.dump_json({"model": args.model, "folds": folds, "candidates": rows, "chosen": best,
                    "seconds": time.perf_counter() - t0}, out)
    print(f"\nwrote {out} ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
