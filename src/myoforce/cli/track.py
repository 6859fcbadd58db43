"""myoforce track: muscle-driven tracking of markers, EMG and GRF over one gait cycle of a C3D trial.

    myoforce track --trial T.c3d [--model M.osim] [--static S.c3d] --out DIR
                   [--mode contact|measured_grf] [--contact-window whole|still] [--tendon rigid|elastic]
                   [--no-emg] [--intervals 50] [--side Right] [--cycle 0]
                   [--emg-normalize auto|c3d|peak|mvc:FILE[,FILE...]] [--strength-bounds LO HI]
                   [--no-periodicity] [--max-iterations N] [--overwrite] [--progress/--no-progress]

Writes DIR/kinematics.sto, speeds.sto, accelerations.sto, grf.sto, excitations.sto, activations.sto, forces.sto
(musculotendon and pelvis forces), contact_forces.sto, strengths.sto, emg.sto, initial_guess/,
track.json and report.html (the paper's metrics for the initial guess and the result).
Exit status 0 when IPOPT converged ("Solve_Succeeded"), 3 when it did not (the last iterate and the
constraint violations by phase and node are written and printed).
"""

from __future__ import annotations

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("track", help="muscle-driven tracking of markers, EMG and GRF (one gait cycle)",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("--trial", required=True, metavar="T.c3d", help="C3D trial (markers, force plates, EMG)")
    p.add_argument("--model", default=None, metavar="M.osim", help="model (default: the built-in sagittal model)")
    p.add_argument("--static", default=None, metavar="S.c3d", help="static trial: scale the model to it first")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--mode", default="contact", choices=("contact", "measured_grf"),
                   help="contact: one foot point held on the ground in stance (the paper's); measured_grf: the GRF "
                        "acts at the measured centre of pressure (default contact)")
    p.add_argument("--contact-window", default="still", choices=("whole", "still"),
                   help="contact mode: the contact only where the foot point is still in the IK (< 0.1 m/s; default, "
                        "chosen on the calibration trial normal01) or over the whole stance (the paper's literal "
                        "phase; the equinus foot rolls on the forefoot there)")
    p.add_argument("--tendon", default="rigid", choices=("rigid", "elastic"),
                   help="rigid tendon (default; the paper's model has none) or De Groote's elastic tendon states")
    p.add_argument("--no-emg", action="store_true", help="no EMG tracking (every muscle least-squares)")
    p.add_argument("--intervals", type=int, default=50, help="mesh intervals over the cycle (default 50)")
    p.add_argument("--side", default="Right", choices=("Right", "Left"),
                   help="the gait cycle of this side, foot strike to foot strike (default Right)")
    p.add_argument("--cycle", type=int, default=0, help="which gait cycle of that side (default 0, the first)")
    p.add_argument("--emg-normalize", default="auto", metavar="auto|c3d|peak|mvc:FILE",
                   help="EMG normalization (default auto: the C3D's stored normalized envelopes when present, "
                        "else the trial peak)")
    p.add_argument("--strength-bounds", nargs=2, type=float, default=(0.2, 5.0), metavar=("LO", "HI"),
                   help="bounds of the identified strength (max isometric force) scale factors (default 0.2 5)")
    p.add_argument("--no-periodicity", action="store_true",
                   help="no periodicity (and no impact map) between the cycle's first and last nodes")
    p.add_argument("--max-iterations", type=int, default=1000, help="IPOPT iteration limit (default 1000)")
    p.add_argument("--overwrite", action="store_true", help="replace an earlier run's outputs in DIR")
    p.add_argument("--progress", dest="progress", action="store_true", default=None,
                   help="IPOPT iterations as a progress bar (default: when stderr is a terminal)")
    p.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..pipeline.track import run_track

    res = run_track(args.trial, out=args.out, model=args.model, static=args.static, mode=args.mode,
                    tendon=args.tendon, track_emg=not args.no_emg, n_intervals=args.intervals, side=args.side,
                    cycle=args.cycle, contact_margins="still" if args.contact_window == "still" else (0.0, 0.0),
                    emg_normalization=args.emg_normalize, strength_bounds=tuple(args.strength_bounds),
                    periodic=not args.no_periodicity, max_iterations=args.max_iterations, overwrite=args.overwrite,
                    progress=args.progress)
    sol, m = res.solution, res.metrics["result"]
    print(f"{res.trial}: cycle {res.cycle[0]:.3f}-{res.cycle[2]:.3f} s, {args.mode}: {sol.status}, "
          f"{sol.iterations} iterations, {sol.solve_time:.1f} s")
    cc = m.get("excitation_cc_percent")
    print(f"joint angles {m['joint_angle_rmse_deg']:.2f} deg, pelvis {m['pelvis_translation_rmse_mm']:.2f} mm, "
          f"GRF {m['grf_rmse_N']:.1f} N (R2 {m['grf_r2']:.3f})"
          + ("" if cc is None else f", excitation CC {cc:.1f} % (R2 {m['excitation_r2']:.2f})"))
    print(f"wrote {res.out}")
    if not sol.success:
        import sys

        print(f"myoforce track: IPOPT did not converge ({sol.status}); constraint violations:\n"
              f"{sol.violation_report() or '(none above 1e-4)'}", file=sys.stderr)
        return 3
    return 0
