"""``myoforce track`` (muscle-driven tracking of markers, EMG and GRF; Moissenet et al. 2019) on the
equinus dataset: IPOPT status, iterations, time per cycle and the paper's metrics, per trial and
variant, with the means over the equinus trials against the paper's figures.

    python benchmarks/bench_track_muscles.py [--trials equinus01 ...] [--variants contact no_emg measured_grf]
                                             [--intervals 50] [--contact-window whole|still] [--out DIR]

Per trial the workflow is exactly ``myoforce track --trial T --static static01_out.c3d --out DIR``
(:func:`myoforce.pipeline.track.run_track`: the model scaled to static01, IK/ID, polynomial
geometry, EMG envelopes, torque-driven warm start, static optimization, the muscle-driven
problem). Variants:

* ``contact``: the paper's problem (contact mode, impact, periodicity, EMG tracked);
* ``no_emg``: the same without EMG tracking (every muscle least-squares; the paper's comparison);
  the script prints how excitations and forces differ from ``contact`` (CC vs EMG, RMS
  difference of the forces, the stance co-contraction of tibialis anterior and the triceps surae);
* ``measured_grf``: the GRF at the measured centre of pressure instead of the contact.

Reference figures: Moissenet et al. (2019), 8 equinus cycles: joint angles 1.9 deg, pelvis 5.4 mm,
GRF 17.3 N RMSE, excitation CC 76.8 %, 3.88 h per optimization (MUSCOD-II). The issue's budget is
5 min per cycle on 2 cores. The machine is shared while this is written: times are indicative; the
lead reruns it quietly.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_track import _data_dir  # noqa: E402

PAPER = {"joint_angle_rmse_deg": 1.9, "pelvis_translation_rmse_mm": 5.4, "grf_rmse_N": 17.3,
         "excitation_cc_percent": 76.8}
VARIANTS = {"contact": dict(mode="contact", track_emg=True), "no_emg": dict(mode="contact", track_emg=False),
            "measured_grf": dict(mode="measured_grf", track_emg=True)}


def _cocontraction(sol, stance, agonists, antagonists):
    """Mean over the stance nodes of min(sum F_ago, sum F_anta) / max(...) (1): the co-contraction index."""
    names = list(sol.muscles)
    fa = sol.forces[:, [names.index(m) for m in agonists if m in names]].sum(axis=1)
    fb = sol.forces[:, [names.index(m) for m in antagonists if m in names]].sum(axis=1)
    ratio = np.minimum(fa, fb) / np.maximum(np.maximum(fa, fb), 1e-9)
    return float(np.mean(ratio[stance]))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", nargs="*", default=[f"equinus0{i}" for i in range(1, 6)])
    parser.add_argument("--variants", nargs="*", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--intervals", type=int, default=50)
    parser.add_argument("--contact-window", choices=["whole", "still"], default="still")
    parser.add_argument("--out", default=None, help="output folder (default: a temporary one)")
    parser.add_argument("--json", default=None, help="write the table as JSON here")
    args = parser.parse_args()

    import warnings

    from myoforce.backends import import_opensim
    from myoforce.pipeline.track import run_track

    import_opensim()
    d = _data_dir()
    static = d / "static01_out.c3d"
    out_root = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="bench_track_muscles_"))
    margins = "still" if args.contact_window == "still" else (0.0, 0.0)
    rows, runs = [], {}
    print(f"{'trial':10s} {'variant':13s} {'status':28s} {'it':>4s} {'OCP s':>6s} {'total s':>7s} "
          f"{'angle deg':>9s} {'pelvis mm':>9s} {'GRF N':>6s} {'GRF R2':>6s} {'CC %':>5s} {'R2 exc':>6s} {'at bounds':>9s}")
    for trial in args.trials:
        for variant in args.variants:
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                run = run_track(d / f"{trial}_out.c3d", out=out_root / f"{trial}_{variant}", static=static,
                                n_intervals=args.intervals, contact_margins=margins, overwrite=True, progress=False,
                                **VARIANTS[variant])
            wall = time.perf_counter() - t0
            sol, m = run.solution, run.metrics["result"]
            cc = m.get("excitation_cc_percent")  # vs EMG also when not tracked (no_emg)
            at_bounds = int(np.sum(np.isclose(sol.strengths, run.solution.options.strength_bounds[0], atol=1e-3)
                                   | np.isclose(sol.strengths, run.solution.options.strength_bounds[1], atol=1e-3)))
            row = dict(trial=trial, variant=variant, status=sol.status, success=bool(sol.success),
                       iterations=sol.iterations, ocp_s=run.timing.get("optimal_control"), total_s=wall,
                       angle=m["joint_angle_rmse_deg"], pelvis=m["pelvis_translation_rmse_mm"], grf=m["grf_rmse_N"],
                       grf_r2=m["grf_r2"], cc=cc, exc_r2=m.get("excitation_r2"), at_bounds=at_bounds,
                       ankle=m["coordinates"]["ankle_angle_r"]["rmse"])
            rows.append(row)
            runs[(trial, variant)] = run
            print(f"{trial:10s} {variant:13s} {sol.status:28s} {sol.iterations:4d} {row['ocp_s']:6.1f} {wall:7.1f} "
                  f"{row['angle']:9.2f} {row['pelvis']:9.2f} {row['grf']:6.1f} {row['grf_r2']:6.3f} "
                  f"{(cc if cc is not None else float('nan')):5.1f} {(row['exc_r2'] or float('nan')):6.2f} "
                  f"{at_bounds:9d}", flush=True)
            if args.json:  # after every row: a long run interrupted keeps what it measured
                Path(args.json).write_text(json.dumps(rows, indent=1))

    print("\nmeans over the trials (paper: angles 1.9 deg, pelvis 5.4 mm, GRF 17.3 N, CC 76.8 %, 3.88 h):")
    for variant in args.variants:
        sel = [r for r in rows if r["variant"] == variant]
        if not sel:
            continue
        mean = lambda k: float(np.mean([r[k] for r in sel if r[k] is not None]))
        ok = sum(r["success"] for r in sel)
        print(f"  {variant:13s} optimal {ok}/{len(sel)}; angles {mean('angle'):.2f} deg (ankle {mean('ankle'):.2f}), "
              f"pelvis {mean('pelvis'):.2f} mm, GRF {mean('grf'):.1f} N (R2 {mean('grf_r2'):.3f}), "
              f"CC {mean('cc'):.1f} %, OCP {mean('ocp_s'):.0f} s, total {mean('total_s'):.0f} s per cycle, "
              f"ratio to the paper's 3.88 h: {3.88 * 3600 / mean('total_s'):.0f}x")

    if "contact" in args.variants and "no_emg" in args.variants:
        print("\nwithout EMG tracking vs with (the paper's comparison), per trial:")
        ta, triceps = ["tib_ant_r"], ["soleus_r", "med_gas_r", "lat_gas_r"]
        for trial in args.trials:
            a, b = runs.get((trial, "contact")), runs.get((trial, "no_emg"))
            if a is None or b is None:
                continue
            sa, sb = a.solution, b.solution
            stance = np.asarray(a.data.stance, dtype=bool)
            de = np.sqrt(np.mean((sa.excitations - sb.excitations) ** 2, axis=0))
            df = np.sqrt(np.mean((sa.forces - sb.forces) ** 2, axis=0))
            worst = np.argsort(-df)[:3]
            print(f"  {trial}: excitation RMS difference {np.mean(de):.3f} (max {sa.muscles[int(np.argmax(de))]} "
                  f"{np.max(de):.3f}); force RMS difference {np.mean(df):.0f} N, largest "
                  + ", ".join(f"{sa.muscles[i]} {df[i]:.0f} N" for i in worst)
                  + f"; stance co-contraction TA/triceps {_cocontraction(sa, stance, ta, triceps):.3f} (EMG) vs "
                  f"{_cocontraction(sb, stance, ta, triceps):.3f} (no EMG); summed force "
                  f"{np.mean(sa.forces.sum(axis=1)):.0f} vs {np.mean(sb.forces.sum(axis=1)):.0f} N")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    print(f"\noutputs in {out_root}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
