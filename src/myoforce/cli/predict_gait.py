"""myoforce predict-gait: a 2-D predictive gait cycle (no kinematics tracked) at a prescribed speed.

    myoforce predict-gait [--model M.osim] --speed V --out DIR [--guess COORDS.sto] [--reference COORDS.sto]
                          [--intervals 50] [--half-cycle|--full-cycle] [--duration LO HI]
                          [--max-iterations N] [--overwrite] [--progress/--no-progress]

Writes DIR/kinematics.sto, speeds.sto, excitations.sto, activations.sto, forces.sto, grf.sto
(controls.sto, pelvis_forces.sto where the model has them) and prediction.json (IPOPT status, the
joint angles' r and RMSE against the reference gait). Exit status 0 when IPOPT converged, 3 when it
did not.
"""

from __future__ import annotations

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("predict-gait", help="2-D predictive gait cycle at a prescribed speed",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("--model", default=None, metavar="M.osim", help="model (default: the built-in sagittal model)")
    p.add_argument("--speed", type=float, required=True, metavar="V", help="average walking speed, m/s")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--guess", default=None, metavar="COORDS.sto",
                   help="initial guess: coordinates of one (half) gait cycle (default for the built-in model: its "
                        "synthetic example cycle)")
    p.add_argument("--reference", default=None, metavar="COORDS.sto",
                   help="experimental gait to compare the prediction with (default: the guess)")
    p.add_argument("--intervals", type=int, default=50, help="mesh intervals (default 50)")
    cyc = p.add_mutually_exclusive_group()
    cyc.add_argument("--half-cycle", dest="half_cycle", action="store_true", default=None,
                     help="half a cycle ending in the left/right mirror of its start (default for two legs)")
    cyc.add_argument("--full-cycle", dest="half_cycle", action="store_false",
                     help="a full cycle ending where it starts (default for a one-legged model)")
    p.add_argument("--duration", nargs=2, type=float, default=None, metavar=("LO", "HI"),
                   help="bounds of the (half) cycle duration, s (default: the guess's +- 25 %%)")
    p.add_argument("--max-iterations", type=int, default=1000, help="IPOPT iteration limit (default 1000)")
    p.add_argument("--overwrite", action="store_true", help="replace an earlier run's outputs in DIR")
    p.add_argument("--progress", dest="progress", action="store_true", default=None,
                   help="IPOPT iterations as a progress bar (default: when stderr is a terminal)")
    p.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    import sys

    from ..pipeline.predict_gait import run_predict_gait

    res = run_predict_gait(out=args.out, model=args.model, speed=args.speed, n_intervals=args.intervals,
                           guess=args.guess, reference=args.reference, half_cycle=args.half_cycle,
                           duration_bounds=args.duration, max_iterations=args.max_iterations,
                           overwrite=args.overwrite, progress=args.progress)
    sol, c = res.solution, res.comparison
    print(f"{res.model}: {sol.status}, {sol.iterations} iterations, {sol.solve_time:.1f} s; "
          f"duration {sol.duration:.3f} s, speed {sol.speed:.3f} m/s")
    print("joint angles vs the reference: " + ", ".join(
        f"{k} r {v['r']:.2f} RMSE {v['rmse_deg']:.1f} deg" for k, v in c["per_coordinate"].items())
          + f"; mean r {c['mean_r']:.2f}, RMSE {c['mean_rmse_deg']:.1f} deg"
          + ("" if "aligned" not in c else f" (best circular shift {100 * c['aligned']['shift_fraction']:.0f} % of "
             f"the cycle: mean r {c['aligned']['mean_r']:.2f}, RMSE {c['aligned']['mean_rmse_deg']:.1f} deg)"))
    print(f"wrote {res.out}")
    if not sol.success:
        print(f"myoforce predict-gait: IPOPT did not converge ({sol.status})", file=sys.stderr)
        return 3
    return 0
