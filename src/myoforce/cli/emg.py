"""``myoforce emg``: EMG linear envelopes of a C3D file, written as an OpenSim .sto file.

Everything it does is :func:`myoforce.pipeline.run_emg` (one Python call).
"""

from __future__ import annotations

import argparse

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "emg",
        help="EMG envelopes of a C3D file -> .sto",
        description=(
            "DC-offset removal, band-pass (or high-pass), full-wave rectification and low-pass "
            "of each EMG channel, optionally normalized; written as an OpenSim .sto file on the "
            "analog clock. Filters are zero-lag Butterworth (forward-backward): --order is the "
            "designed order, doubled by the two passes, -6 dB at each cutoff."
        ),
    )
    p.add_argument("path", metavar="PATH", help="C3D file with EMG channels")
    p.add_argument("--out", required=True, metavar="FILE.sto", help="output file (written atomically)")
    p.add_argument("--channels", nargs="+", metavar="NAME", help="EMG channels (default: every channel recognised as EMG)")
    p.add_argument("--preset", metavar="NAME", help="a named pipeline (bp30-300_lp25_o4, bp20-400_lp10_o2, hp30_lp6_o4); default bp30-300_lp25_o4, as myoforce run")
    p.add_argument("--band", nargs=2, type=float, metavar=("LO", "HI"), help="band-pass edges, Hz")
    p.add_argument("--highpass", type=float, metavar="HZ", help="high-pass cutoff, Hz (instead of --band)")
    p.add_argument("--lowpass", type=float, metavar="HZ", help="envelope low-pass cutoff, Hz")
    p.add_argument("--order", type=int, metavar="N", help="designed Butterworth order of every filter (default 4; presets set their own)")
    p.add_argument(
        "--nyquist", choices=("clip", "raise"), default="clip",
        help="when the upper band edge is at or above the EMG Nyquist frequency: use a high-pass at the lower edge "
             "(clip, warned; default) or fail (raise)",
    )
    p.add_argument("--clip-nyquist", action="store_true", help="the same as --nyquist clip (the default)")
    p.add_argument(
        "--normalize", metavar="METHOD",
        help="peak | mvc:FILE[,FILE...] | coefficient:C (c in [0.1, 1]); default: envelopes in V",
    )
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from ..pipeline import run_emg

    res = run_emg(args.path, out=args.out, channels=args.channels, preset=args.preset, band=args.band,
                  highpass=args.highpass, lowpass=args.lowpass, order=args.order,
                  clip_nyquist=args.clip_nyquist or args.nyquist == "clip",
                  normalize=args.normalize)
    env = res.envelopes
    unit = env.units[0] if len(set(env.units)) == 1 else "mixed"
    print(f"wrote {res.out}: {env.n_channels} EMG envelopes x {env.n_frames} frames at {env.rate:g} Hz "
          f"({unit}; {res.pipeline.name or 'custom pipeline'}; normalization: {res.normalize or 'none'})")
    return 0
