"""myoforce emg-driven: calibrate an EMG-driven model on trials, predict other trials.

    myoforce emg-driven calibrate --model M.osim --trials T1.c3d T2.c3d ... \\
        [--coordinates knee_angle_l] [--mapping MAP.json] [--exclude-channels CH ...] [--hybrid] \\
        --out params.json
    myoforce emg-driven predict --params params.json --trial T.c3d --out DIR [--forward-shank] [--no-contact]

Each sub-command parses its arguments and calls one function of :mod:`myoforce.pipeline.emg_driven`
(:func:`~myoforce.pipeline.emg_driven.calibrate_emg_driven`,
:func:`~myoforce.pipeline.emg_driven.predict_emg_driven`), which documents the trial files and the
output layout; errors become exit status 1 in :func:`myoforce.cli.main`.
"""

from __future__ import annotations

import argparse

__all__ = ["add_parser", "run"]

_DESCRIPTION = ("EMG-driven model: calibrate the parameters of a subject's EMG-driven model on trials "
                "(C3D with the IK and GRF .mot files next to it), then predict the joint moments, "
                "activations and forces of other trials.")


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("emg-driven", help="EMG-driven model: calibrate on trials, predict others",
                              description=_DESCRIPTION)
    sub = p.add_subparsers(dest="emg_driven_command", metavar="ACTION")
    c = sub.add_parser("calibrate", help="calibrate the model parameters on trials",
                       description="Calibrate on trials; writes the parameter file (JSON, with the calibration "
                                   "report) and the report as Markdown next to it (params.report.md for "
                                   "params.json).")
    c.add_argument("--model", required=True, metavar="M.osim", help="OpenSim model (.osim)")
    c.add_argument("--trials", required=True, nargs="+", metavar="T.c3d",
                   help="calibration trials (C3D); each needs <stem>_kinematics.mot and <stem>_kinetics.mot "
                        "next to it (or --kinematics/--grf) and <stem>.trc for the time alignment")
    c.add_argument("--kinematics", nargs="+", default=None, metavar="ik.mot",
                   help="IK .mot per trial, in the order of --trials (default <stem>_kinematics.mot)")
    c.add_argument("--grf", nargs="+", default=None, metavar="GRF.mot",
                   help="GRF .mot per trial, in the order of --trials (default <stem>_kinetics.mot)")
    c.add_argument("--coordinates", nargs="+", default=None, metavar="COORD",
                   help="coordinates whose inverse-dynamics moments are fitted (default knee_angle_<side>)")
    c.add_argument("--side", default="l", choices=["l", "r"],
                   help="body side of the modelled muscles and of the default knee coordinate (default l)")
    c.add_argument("--mapping", default=None, metavar="MAP.json",
                   help="JSON object {model muscle: EMG channel} (default: channels recognised by name)")
    c.add_argument("--exclude-channels", nargs="*", default=[], metavar="CH", help="EMG channels never used")
    c.add_argument("--hybrid", action="store_true",
                   help="muscles without EMG that span the coordinates get activations from static optimization")
    c.add_argument("--activation-parameters", default="shared", choices=["shared", "per_muscle"],
                   help="one set of neural-filter poles, shape factor and optimal-length factor for all muscles, "
                        "or one per muscle (default shared)")
    c.add_argument("--delays", nargs="+", type=int, default=[10, 20, 30, 40], metavar="N",
                   help="electromechanical delays to try, EMG samples (default 10 20 30 40)")
    c.add_argument("--starts", type=int, default=3, metavar="N",
                   help="IPOPT starts at the best delay: the nominal one and N-1 random ones (default 3)")
    c.add_argument("--seed", type=int, default=0, metavar="N", help="seed of the random starts (default 0)")
    c.add_argument("--out", required=True, metavar="params.json", help="parameter file to write (its folder must exist)")
    c.set_defaults(func=run)
    q = sub.add_parser("predict", help="predict moments, activations and forces of a trial",
                       description="Predict one trial with calibrated parameters; writes DIR/moments.sto, "
                                   "activations.sto, forces.sto, contact_forces.sto, knee_compartments.sto, "
                                   "metrics.json, report.md (and forward_shank.sto).")
    q.add_argument("--params", required=True, metavar="params.json", help="parameter file written by calibrate")
    q.add_argument("--trial", required=True, metavar="T.c3d", help="trial to predict (C3D)")
    q.add_argument("--kinematics", default=None, metavar="ik.mot", help="IK .mot (default <stem>_kinematics.mot)")
    q.add_argument("--grf", default=None, metavar="GRF.mot", help="GRF .mot (default <stem>_kinetics.mot)")
    q.add_argument("--model", default=None, metavar="M.osim", help="OpenSim model (default: the calibrated one)")
    q.add_argument("--forward-shank", action="store_true",
                   help="also simulate the knee driven by the model (and the ID) knee moment, every other "
                        "coordinate prescribed from IK (knee angle vs IK)")
    q.add_argument("--contact", action=argparse.BooleanOptionalAction, default=True,
                   help="also write the joint contact forces of the joints of the calibrated coordinates "
                        "(contact_forces.sto, knee_compartments.sto; the joint-reaction code of myoforce contact; "
                        "default on)")
    q.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    q.set_defaults(func=run)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def _calibrate(args) -> int:
    from ..pipeline.emg_driven import calibrate_emg_driven

    cal = calibrate_emg_driven(args.model, args.trials, out=args.out, kinematics=args.kinematics, grf=args.grf,
                               coordinates=args.coordinates, side=args.side, mapping=args.mapping,
                               exclude_channels=args.exclude_channels, hybrid=args.hybrid,
                               activation_parameters=args.activation_parameters, delays=tuple(args.delays),
                               n_starts=args.starts, seed=args.seed)
    r = cal.report
    print(f"calibrated {len(cal.parameters.muscles)} muscles on {len(r.trials)} trials in {r.seconds:.1f} s "
          f"(objective {r.objective:.4g}, {r.status}); wrote {args.out}")
    for trial, per in r.metrics.items():
        for c, mt in per.items():
            print(f"  {trial} {c}: R {mt['R']:.3f}  RMSE {mt['RMSE']:.2f} N*m  nRMSE {mt['nRMSE_percent_of_peak']:.1f} %")
    return 0


def _predict(args) -> int:
    from ..pipeline.emg_driven import predict_emg_driven

    res = predict_emg_driven(args.params, args.trial, out=args.out, kinematics=args.kinematics, grf=args.grf,
                             model=args.model, forward_shank=args.forward_shank, contact=args.contact)
    for c, mt in res.metrics.items():
        print(f"{res.prediction.trial} {c}: R {mt['R']:.3f}  ME {mt['ME']:.2f} N*m  RMSE {mt['RMSE']:.2f} N*m  "
              f"RMSE/BM {mt['RMSE_per_body_mass']:.3f} N*m/kg  nRMSE {mt['nRMSE_percent_of_peak']:.1f} %")
    nan = float("nan")
    for k, mt in res.summary.get("forward_shank", {}).items():
        ka = mt.get("knee_angle", {})
        print(f"forward shank ({k} moment): knee angle r {ka.get('r', nan):.4f}  ME {ka.get('ME', nan):.4f} rad  "
              f"RMSE {ka.get('RMSE', nan):.4f} rad")
    c = res.summary.get("contact")
    if c:
        for j, pk in c["peaks"].items():
            print(f"{j} contact force peak {pk['force_N']:.0f} N ({pk['force_BW']:.2f} BW)")
    print(f"wrote {', '.join(p.name for p in res.written)} in {args.out}")
    return 0


def run(args) -> int:
    return _calibrate(args) if args.emg_driven_command == "calibrate" else _predict(args)
