"""``myoforce calibrate-mt``: calibrate optimal fiber and tendon slack lengths over several trials.

    myoforce calibrate-mt --model M.osim --trials T1.c3d T2.c3d ... [--muscles M ...] --out calibrated.osim \\
        [--side l|r] [--coordinates C ...] [--emg-map MUSCLE=CHANNEL ...] [--bounds baseline|wide] \\
        [--gait-only] [--sagittal-only] [--overwrite]

Each trial is a C3D (EMG, events) with ``<stem>_kinematics.mot`` (IK), ``<stem>_kinetics.mot``
(GRF) and ``<stem>.trc`` (time alignment) next to it. Writes ``calibrated.osim`` (the model with the
calibrated lengths), ``calibrated.report.json`` and ``calibrated.report.md`` (parameters, which hit
a bound, EMG scale factors, the fit per trial and coordinate). docs/optimal_control.md gives the
problem, its weights and the variants.
"""

from __future__ import annotations

__all__ = ["add_parser", "run", "parse_emg_map"]


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("calibrate-mt", help="calibrate musculotendon lengths (and EMG scales) over trials",
                              description="myoforce calibrate-mt: optimal fiber and tendon slack lengths (and EMG "
                                          "scale factors) calibrated over several trials at once.")
    p.add_argument("--model", required=True, metavar="M.osim", help=".osim model (not modified)")
    p.add_argument("--trials", required=True, nargs="+", metavar="T.c3d", help="calibration trials (C3D)")
    p.add_argument("--muscles", nargs="+", default=None,
                   help="muscles to calibrate (default: the side's knee and ankle muscles with usable EMG)")
    p.add_argument("--out", required=True, metavar="calibrated.osim", help="calibrated model")
    p.add_argument("--side", default="r", choices=["l", "r"], help="the leg (default r)")
    p.add_argument("--coordinates", nargs="+", default=None,
                   help="tracked coordinates (default: the leg's unlocked coordinates)")
    p.add_argument("--emg-map", nargs="+", default=None, metavar="MUSCLE=CHANNEL",
                   help="EMG channel of each tracked muscle (default: channels named after muscles)")
    p.add_argument("--bounds", default="baseline", choices=["baseline", "wide"],
                   help="parameter bounds preset (the paper's baseline or wider bounds)")
    p.add_argument("--gait-only", action="store_true", help="use only trials with a gait cycle of the side")
    p.add_argument("--sagittal-only", action="store_true", help="no frontal/transverse torque tracking")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output model")
    p.set_defaults(func=run)


def parse_emg_map(items) -> dict | None:
    """``["soleus_l=soleus", ...]`` -> ``{"soleus_l": "soleus"}`` (ValueError naming a bad item)."""
    if items is None:
        return None
    out = {}
    for it in items:
        muscle, sep, channel = it.partition("=")
        if not sep or not muscle or not channel:
            raise ValueError(f"--emg-map item {it!r} must be MUSCLE=CHANNEL")
        out[muscle] = channel
    return out


def run(args) -> int:
    from ..optimal_control.calibration import CalibrationSettings
    from ..pipeline.calibrate_mt import calibrate_mt

    res = calibrate_mt(args.model, args.trials, out=args.out, muscles=args.muscles, side=args.side,
                       coordinates=args.coordinates, emg_map=parse_emg_map(args.emg_map),
                       settings=CalibrationSettings(bounds=args.bounds, track_frontal_transverse=not args.sagittal_only),
                       gait_only=args.gait_only, overwrite=args.overwrite)
    r = res.report
    print(f"calibrate-mt: IPOPT {r['ipopt_status']} after {r['iterations']} iterations "
          f"({res.seconds['calibration']:.1f} s; preparation {res.seconds['preparation']:.1f} s)")
    print(f"calibrated {len(r['calibrated_muscles'])} muscles; {len(r['at_bound'])} parameters at a bound")
    print(f"wrote {res.out} and {res.out.with_suffix('')}.report.json/.report.md")
    return 0 if r["success"] else 1
