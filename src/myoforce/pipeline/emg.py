"""``myoforce emg`` as one function: EMG linear envelopes of a C3D file -> an OpenSim .sto file."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["EnvelopeRun", "run_emg", "envelope_pipeline", "parse_normalization"]


@dataclass(frozen=True, eq=False)
class EnvelopeRun:
    """The envelopes (TimeSeries), the pipeline that made them and the normalization used."""

    envelopes: Any
    pipeline: Any
    normalize: str | None
    out: Path | None


def envelope_pipeline(*, preset=None, band=None, highpass=None, lowpass=None, order=None, clip_nyquist=False):
    """The :class:`~myoforce.signal.EnvelopePipeline` of a preset name or of explicit filter options.

    Neither given: the run's default preset (:attr:`~myoforce.pipeline.config.RunConfig.emg_preset`).
    """
    from ..signal import EnvelopePipeline, get_preset

    above = "clip" if clip_nyquist else "raise"
    custom = band is not None or highpass is not None or lowpass is not None or order is not None
    if preset and custom:
        raise ValueError("give --preset or --band/--highpass/--lowpass/--order, not both")
    if not preset and not custom:
        from .config import RunConfig

        preset = RunConfig().emg_preset  # the same default as `myoforce run`
    if preset:
        return get_preset(preset, above_nyquist=above)
    if lowpass is None:
        raise ValueError("give --lowpass F with --band LO HI or --highpass F (or --preset NAME)")
    if band is not None and highpass is not None:
        raise ValueError("give --band or --highpass, not both")
    return EnvelopePipeline(lowpass=lowpass, band=tuple(band) if band else None, highpass=highpass,
                            order=4 if order is None else order, above_nyquist=above)


def parse_normalization(spec: str | None):
    """(normalize, mvc_paths, coefficient) from ``peak``, ``mvc:FILE[,FILE...]`` or ``coefficient:C``."""
    if spec is None:
        return None, [], None
    if spec == "peak":
        return "peak", [], None
    kind, sep, rest = spec.partition(":")
    if kind == "mvc" and sep and rest:
        return "mvc", [x for x in rest.split(",") if x], None
    if kind == "coefficient" and sep and rest:
        try:
            return "coefficient", [], float(rest)
        except ValueError:
            raise ValueError(f"--normalize coefficient:C needs a number C in [0.1, 1], got {rest!r}") from None
    raise ValueError(f"--normalize must be peak, mvc:FILE or coefficient:C, got {spec!r}")


def _naming_file(exc: Exception, path) -> Exception:
    """``exc`` itself when its message names a file, else the same kind of error prefixed with ``path``."""
    from ..errors import ChannelError, InputFileError

    message = str(exc)
    if isinstance(exc, InputFileError) or str(path) in message or ".c3d" in message:
        return exc
    if isinstance(exc, ChannelError):
        return ChannelError(f"{path}: {message}")
    return ValueError(f"{path}: {message}")


def run_emg(path, *, out=None, channels=None, preset=None, band=None, highpass=None, lowpass=None, order=None,
            clip_nyquist: bool = False, normalize: str | None = None) -> EnvelopeRun:
    """DC removal, band-pass (or high-pass), rectification and low-pass of each EMG channel of a C3D.

    Filters are zero-lag Butterworth (forward-backward): ``order`` is the designed order, doubled by the
    two passes. ``normalize`` is ``peak``, ``mvc:FILE[,FILE...]``, ``coefficient:C`` or None (V).
    ``out``: the ``.sto`` written atomically (checked before any processing).
    """
    from ..io.atomic import check_output_file
    from ..io.c3d import read_c3d
    from ..io.sto import write_sto
    from ..signal import process_trial_emg

    if out is not None:
        out = check_output_file(out)  # refused before the EMG is processed
        if out.suffix.lower() not in (".sto", ".mot"):
            raise ValueError(f"{out}: the envelopes are written as an OpenSim .sto file; got extension {out.suffix!r}")
    try:
        pipeline = envelope_pipeline(preset=preset, band=band, highpass=highpass, lowpass=lowpass, order=order,
                                     clip_nyquist=clip_nyquist)
        norm, mvc_paths, coefficient = parse_normalization(normalize)
        trial = read_c3d(path, emg_labels=list(channels) if channels else None)
        if trial.emg is None:
            raise ValueError("no EMG channels recognised (name them with --channels)")
        mvc_trials = [read_c3d(p) for p in mvc_paths]
        result = process_trial_emg(trial, pipeline, normalize=norm, mvc_trials=mvc_trials, coefficient=coefficient)
    except (ValueError, KeyError) as exc:
        shown = exc
        if "above_nyquist='clip'" in str(exc):  # the library's keyword -> the command's option
            shown = ValueError(str(exc).replace("above_nyquist='clip'", "--nyquist clip"))
        raise _naming_file(shown, path) from exc
    if out is not None:
        write_sto(out, result.emg)
    return EnvelopeRun(result.emg, pipeline, norm, out)
