"""myoforce report DIR: the HTML report of a folder of stage outputs (of ik, id, solve, contact, emg or run).

    myoforce report DIR [--model M.osim] [--trial T.c3d | --grf GRF.mot [--external-loads X.xml]]
        [--side r|l|both] [--mass KG] [--config run.toml] [--out report.html] [--overwrite]

writes DIR/report.html (or --out) and its numbers beside it (<out stem>_metrics.json): the same report
as ``myoforce run`` draws, from the files the folder holds (found by their contents; docs/report.md).
Everything it does is :func:`myoforce.pipeline.report_folder.run_report` (one Python call).
"""

from __future__ import annotations

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("report", help="HTML report of a folder of stage outputs",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("folder", metavar="DIR", help="folder of stage outputs (kinematics, moments, solution folders, "
                                                 "contact forces, EMG envelopes; found by their contents)")
    p.add_argument("--model", default=None, metavar="M.osim",
                   help="the .osim model (default: the one the folder's solution.json or metrics.json names)")
    p.add_argument("--trial", default=None, metavar="T.c3d", help="C3D of the trial: gait events, force plates, "
                                                                  "subject mass")
    p.add_argument("--grf", default=None, metavar="GRF.mot",
                   help="ground reactions .mot/.sto: gait events from the vertical force of each foot")
    p.add_argument("--external-loads", default=None, metavar="LOADS.xml",
                   help="OpenSim ExternalLoads .xml of --grf (which force is on which foot)")
    p.add_argument("--side", default=None, choices=("r", "l", "both", "auto"),
                   help="analysed side (default: derived, as for myoforce run)")
    p.add_argument("--mass", default=None, type=float, metavar="KG",
                   help="body mass for N*m/kg and %%BW (default: the C3D's, the run's, else the model's)")
    p.add_argument("--kinematics", default=None, metavar="ik.mot", help="use this coordinates file")
    p.add_argument("--moments", default=None, metavar="id.sto", help="use this inverse-dynamics file")
    p.add_argument("--emg", default=None, metavar="emg.sto", help="use this EMG envelopes file")
    p.add_argument("--config", default=None, metavar="run.toml",
                   help="run configuration .toml: metric settings and [emg.mapping] (docs/config.md)")
    p.add_argument("--out", default=None, metavar="report.html", help="the report file (default DIR/report.html)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing report file")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..pipeline.config import RunConfig, load_config
    from ..pipeline.report_folder import run_report

    config = load_config(args.config) if args.config else RunConfig()
    out, content = run_report(args.folder, out=args.out, model=args.model, trial=args.trial, grf=args.grf,
                              external_loads=args.external_loads, side=args.side, mass=args.mass,
                              kinematics=args.kinematics, moments=args.moments, emg=args.emg, config=config,
                              overwrite=args.overwrite)
    for f in content.flags:
        print(f"  flag: {f.message}")
    print(f"report: {out.resolve()}")
    return 0
