"""``myoforce run``: the whole pipeline on one trial, with the method-comparison report.

    myoforce run --model M.osim (--trial T.c3d | --markers T.trc --grf grf.mot [--external-loads X.xml] |
        --kinematics ik.mot --grf GRF) [--static S.c3d|S.trc] [--config run.toml] [--side r|l|both]
        [--reference-contact FILE] [--methods so-I,so-II,phy2,...] --out DIR

writes DIR/report.html, DIR/metrics.json and DIR/<method>/{activations,forces,contact_forces}.sto.
Everything it does is :func:`myoforce.pipeline.run_pipeline` (one Python call).
"""

from __future__ import annotations

from ._args import add_actuator_arguments, add_run_control_arguments, parse_reserves, progress_choice

__all__ = ["add_parser", "run", "parse_methods", "print_summary"]


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("run", help="whole pipeline + HTML method-comparison report",
                              description=__doc__.split("\n\n")[0].replace("``", ""))
    p.add_argument("--model", required=True, metavar="M.osim", help=".osim model (generic when --static is given)")
    p.add_argument("--trial", default=None, metavar="T.c3d",
                   help="gait trial .c3d (markers, force plates, EMG, events) or .trc (markers)")
    p.add_argument("--markers", default=None, metavar="T.trc", help="marker trajectories .trc/.c3d (with --grf)")
    p.add_argument("--grf", default=None, metavar="GRF",
                   help="ground reactions .mot/.sto/.c3d (default: the force plates of --trial)")
    p.add_argument("--external-loads", default=None, metavar="LOADS.xml",
                   help="OpenSim ExternalLoads .xml naming the forces of --grf (default: automatic foot assignment)")
    p.add_argument("--kinematics", default=None, metavar="ik.mot", help="given IK coordinates: inverse kinematics is skipped")
    p.add_argument("--static", default=None, metavar="S.c3d|S.trc",
                   help="static trial: scale the model first (ScaleTool; setup from [scale] in the config)")
    p.add_argument("--config", default=None, metavar="run.toml", help="run configuration .toml (docs/config.md)")
    p.add_argument("--reference-contact", default=None, metavar="FILE",
                   help="measured contact force .sto/.mot (N) to compare with (see [contact] in docs/config.md)")
    p.add_argument("--side", default=None, choices=("r", "l", "both", "auto"),
                   help="analysed side of the gait-cycle plots, stance shading and flags (default: the config's "
                        "trial.side, else derived: a one-leg model's side, else every side with a complete cycle)")
    p.add_argument("--methods", default=None, metavar="M1,M2",
                   help="comma-separated method names (default: the config's, else every registered method)")
    add_actuator_arguments(p, reserves_default="config")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    p.add_argument("--ignore-extra-coordinates", action="store_true",
                   help="drop (warned) coordinates of --kinematics that the model lacks instead of refusing the file")
    add_run_control_arguments(p)
    p.set_defaults(func=run)


def parse_methods(text: str | None) -> tuple[str, ...] | None:
    """``"so-I, so-II"`` -> ``("so-I", "so-II")``; None stays None."""
    if text is None:
        return None
    methods = tuple(x.strip() for x in text.split(",") if x.strip())
    if not methods:
        raise ValueError(f"--methods: no method name in {text!r}")
    return methods


def run(args) -> int:
    from ..pipeline import RunConfig, load_config, run_pipeline

    overrides = {"methods": parse_methods(args.methods), "side": args.side}
    if args.reserves != "config":
        overrides["reserve_optimal_force"] = parse_reserves(args.reserves) or False
    if args.no_model_actuators:
        overrides["model_actuators"] = False
    if args.actuators:
        overrides["actuators_file"] = args.actuators
    if args.config:
        config = load_config(args.config, **overrides)
    else:
        config = RunConfig(**{k: v for k, v in overrides.items() if v is not None})
    result = run_pipeline(args.model, args.trial, markers=args.markers, grf=args.grf,
                          external_loads=args.external_loads, kinematics=args.kinematics, out=args.out,
                          static=args.static, config=config, reference_contact=args.reference_contact,
                          progress=progress_choice(args), overwrite=args.overwrite,
                    ignore_extra_coordinates=args.ignore_extra_coordinates)
    return print_summary(result, "run", args.max_failed_frames)


def print_summary(result, command: str, max_failed_frames: int = 0) -> int:
    """One line per method and the report's path; the exit status (3 when a method failed or left more
    than ``max_failed_frames`` frames unsolved)."""
    from .status import OK, incomplete

    short = []
    for r in result.methods:
        line = f"  {r.method:<11} {r.status:<8} {r.seconds:8.3f} s"
        n_failed = 0 if r.solution is None else int(r.solution.n_frames - r.solution.success.sum())
        if r.status == "failed":
            line += f"  {r.message}"
            short.append(f"{r.method} failed")
        elif n_failed > max_failed_frames:
            line += f"  {n_failed} of {r.solution.n_frames} frames unsolved"
            short.append(f"{r.method} left {n_failed} frames unsolved")
        print(line)
    print(f"report: {result.report_path.resolve()}")
    if short:
        return incomplete(command, "; ".join(short) + f" (--max-failed-frames {max_failed_frames}; see the report)")
    return OK
