"""`myoforce run` configuration: RunConfig, parsed from TOML with unknown keys rejected (docs/config.md)."""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping


from ..errors import InputFileError

__all__ = ["RunConfig", "load_config", "resolve_method", "DEFAULT_METHODS", "GRAVITY"]

GRAVITY = 9.80665  # m/s^2, standard gravity (CGPM 1901), used for body weight in N


#: Every method of the registry, in registry order (the default of ``RunConfig.methods``).
DEFAULT_METHODS = ("so-I", "so-II", "so-III", "so-IV", "so-opensim", "phy1", "phy2", "phy3", "synergy")


def resolve_method(name: str, *, where: str = "method") -> str:
    """The registry name of ``name`` (case-insensitive): ``"SO-ii"`` -> ``"so-II"``.

    Raises
    ------
    ValueError
        An unknown name, with the closest registered names suggested ("did you mean ...").
    """
    import difflib

    from ..solvers.registry import SOLVERS

    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"{where}: a method name is needed, got {name!r}")
    folded = {m.lower(): m for m in SOLVERS}
    key = name.strip().lower()
    if key in folded:
        return folded[key]
    near = difflib.get_close_matches(key, list(folded), n=3, cutoff=0.5)
    hint = f"; did you mean {' or '.join(repr(folded[n]) for n in near)}?" if near else ""
    raise ValueError(f"{where}: unknown method {name!r}{hint} (registered: {', '.join(SOLVERS)})")


# TOML (section, key) -> RunConfig field, with the accepted Python types
_SCHEMA: dict[tuple[str | None, str], tuple[str, tuple[type, ...]]] = {
    (None, "methods"): ("methods", (list,)),
    ("emg", "preset"): ("emg_preset", (str,)),
    ("emg", "above_nyquist"): ("emg_above_nyquist", (str,)),
    ("emg", "normalize"): ("emg_normalize", (str,)),
    ("emg", "mapping"): ("emg_mapping", (dict,)),
    ("trial", "time_range"): ("time_range", (list,)),
    ("trial", "side"): ("side", (str,)),
    ("kinematics", "lowpass_hz"): ("ik_lowpass_hz", (int, float, bool)),
    ("dynamics", "lowpass_hz"): ("id_lowpass_hz", (int, float, bool)),
    ("scale", "setup"): ("scale_setup", (str,)),
    ("solvers", "reserve_optimal_force"): ("reserve_optimal_force", (int, float, bool)),
    ("solvers", "model_actuators"): ("model_actuators", (bool,)),
    ("solvers", "actuators"): ("actuators_file", (str,)),
    ("metrics", "max_lag_s"): ("max_lag_s", (int, float)),
    ("metrics", "onoff_threshold"): ("onoff_threshold", (int, float)),
    ("contact", "frame"): ("contact_frame", (str,)),
    ("contact", "reference_column"): ("reference_column", (str,)),
    ("contact", "reference_joint"): ("reference_joint", (str,)),
}


_SECTIONS = {s for s, _ in _SCHEMA if s is not None}


@dataclass(frozen=True)
class RunConfig:
    """Options of :func:`run_pipeline` (TOML keys in brackets; see ``docs/config.md``).

    Parameters
    ----------
    methods : tuple of str
        [``methods``] Registry names of the muscle-force methods, in report order.
    emg_preset : str
        [``emg.preset``] EMG envelope preset (:data:`myoforce.signal.presets.PRESETS`).
    emg_above_nyquist : {"clip", "raise"}
        [``emg.above_nyquist``] What the preset does with a band edge at or above the EMG Nyquist
        frequency: ``"clip"`` (default) uses a high-pass at the lower edge instead, with a warning (a
        sampled signal holds nothing above Nyquist, so the upper edge removed nothing; e.g. the 200 Hz
        EMG of the equinus C3D files with the 30–300 Hz preset); ``"raise"`` skips the envelopes and says why.
    emg_normalize : {"peak", "none"}
        [``emg.normalize``] Envelope normalization: by the trial peak (the default), or none (V).
    emg_mapping : mapping of str to tuple of str, or None
        [``[emg.mapping]``] EMG channel -> model muscle(s) it is compared with. None: channels named
        exactly like a model muscle, plus :func:`example_emg_mapping` for the example model.
    time_range : (float, float) or None, s
        [``trial.time_range``] Frames of the trial to process; None: all.
    side : {"r", "l", "both", "auto"} or None
        [``trial.side``] The analysed side of the report's gait-cycle plots, stance shading and flags.
        None/``auto``: derived (a one-leg model's side; else every side with a complete gait cycle;
        docs/report.md, "Analysed side").
    ik_lowpass_hz : float or None, Hz
        [``kinematics.lowpass_hz``] Low-pass of the IK coordinates before differentiation
        (``false`` in TOML: none).
    id_lowpass_hz : float or None, Hz
        [``dynamics.lowpass_hz``] Low-pass of kinematics and GRF for inverse dynamics.
    scale_setup : str or None
        [``scale.setup``] OpenSim ScaleTool setup used with ``--static``.
    reserve_optimal_force : float or None, N*m or N
        [``solvers.reserve_optimal_force``] A reserve actuator ``<coordinate>_reserve`` with this optimal
        force on every coordinate off the floating base that no model or file actuator drives
        (``false``: no reserves). Reserves keep frames feasible where the model's muscles cannot
        produce the ID moment; their use is reported.
    model_actuators : bool
        [``solvers.model_actuators``] Use the model's own CoordinateActuators, as OpenSim's
        StaticOptimization uses its model force set (default true).
    actuators_file : str or None
        [``solvers.actuators``] An OpenSim actuators XML added to them (residuals, reserves).
    max_lag_s : float, s
        [``metrics.max_lag_s``] Lag window of the cross-correlation with EMG (default ±0.150 s).
    onoff_threshold : float
        [``metrics.onoff_threshold``] On/off threshold as a fraction of each signal's peak.
    contact_frame : {"child", "parent", "ground"}
        [``contact.frame``] Frame of the joint contact forces.
    reference_column, reference_joint : str or None
        [``contact.reference_column`` / ``contact.reference_joint``] With ``--reference-contact``:
        the column of the reference file and the joint whose resultant contact force is compared.
    source : str
        The TOML file this came from ("" for defaults).
    """

    methods: tuple[str, ...] = DEFAULT_METHODS
    emg_preset: str = "bp30-300_lp25_o4"
    emg_above_nyquist: str = "clip"
    emg_normalize: str = "peak"
    emg_mapping: Mapping[str, tuple[str, ...]] | None = None
    time_range: tuple[float, float] | None = None
    side: str | None = None
    ik_lowpass_hz: float | None = 6.0
    id_lowpass_hz: float | None = 6.0
    scale_setup: str | None = None
    reserve_optimal_force: float | None = 1.0
    model_actuators: bool = True
    actuators_file: str | None = None
    max_lag_s: float = 0.150
    onoff_threshold: float = 0.2
    contact_frame: str = "child"
    reference_column: str | None = None
    reference_joint: str | None = None
    source: str = field(default="", compare=False)

    def __post_init__(self):
        where = f"{self.source}: " if self.source else ""
        methods = (self.methods,) if isinstance(self.methods, str) else tuple(self.methods)
        if not methods or not all(isinstance(m, str) and m for m in methods):
            raise ValueError(f"{where}methods must be a non-empty list of method names, got {self.methods!r}")
        methods = tuple(resolve_method(m, where=f"{where}methods") for m in methods)
        if len(set(methods)) != len(methods):
            raise ValueError(f"{where}methods lists a method twice: {list(methods)}")
        object.__setattr__(self, "methods", methods)
        if self.emg_above_nyquist not in ("raise", "clip"):
            raise ValueError(f"{where}emg.above_nyquist must be 'raise' or 'clip', got {self.emg_above_nyquist!r}")
        if self.emg_normalize not in ("peak", "none"):
            raise ValueError(f"{where}emg.normalize must be 'peak' or 'none', got {self.emg_normalize!r}")
        if self.emg_mapping is not None:
            mapping = {}
            for channel, muscles in dict(self.emg_mapping).items():
                muscles = (muscles,) if isinstance(muscles, str) else tuple(muscles)
                if not muscles or not all(isinstance(x, str) and x for x in muscles):
                    raise ValueError(f"{where}emg.mapping[{channel!r}] must be a muscle name or a list of "
                                     f"them, got {muscles!r}")
                mapping[str(channel)] = muscles
            object.__setattr__(self, "emg_mapping", MappingProxyType(mapping))
        if self.time_range is not None:
            tr = tuple(float(x) for x in self.time_range)
            if len(tr) != 2 or not tr[0] < tr[1]:
                raise ValueError(f"{where}trial.time_range must be [start, stop] with start < stop (s), "
                                 f"got {self.time_range!r}")
            object.__setattr__(self, "time_range", tr)
        if self.side not in (None, "auto", "r", "l", "both"):
            raise ValueError(f"{where}trial.side must be 'r', 'l', 'both' or 'auto', got {self.side!r}")
        for name in ("ik_lowpass_hz", "id_lowpass_hz", "reserve_optimal_force"):
            v = getattr(self, name)
            if v is False:
                object.__setattr__(self, name, None)
            elif v is True:
                raise ValueError(f"{where}{name}: give a number or false, got true")
            elif v is not None:
                if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                    raise ValueError(f"{where}{name} must be a positive number or false, got {v!r}")
                object.__setattr__(self, name, float(v))
        if not (isinstance(self.max_lag_s, (int, float)) and 0 <= self.max_lag_s <= 1.0):
            raise ValueError(f"{where}metrics.max_lag_s must be in [0, 1] s, got {self.max_lag_s!r}")
        if not (isinstance(self.onoff_threshold, (int, float)) and 0 < self.onoff_threshold < 1):
            raise ValueError(f"{where}metrics.onoff_threshold must be in (0, 1), got {self.onoff_threshold!r}")
        if self.contact_frame not in ("child", "parent", "ground"):
            raise ValueError(f"{where}contact.frame must be 'child', 'parent' or 'ground', got {self.contact_frame!r}")

    def as_dict(self) -> dict:
        """Plain data (for provenance and metrics.json)."""
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, Mapping):
                v = {k: list(x) for k, x in v.items()}
            elif isinstance(v, tuple):
                v = list(v)
            out[f.name] = v
        return out

    def replace(self, **changes) -> "RunConfig":
        from dataclasses import replace

        return replace(self, **changes)


def load_config(path, **overrides) -> RunConfig:
    """Read a TOML run configuration; unknown sections and keys are errors.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.toml`` file (keys in ``docs/config.md``).
    **overrides
        RunConfig fields that replace the file's (e.g. ``methods`` from the command line).

    Raises
    ------
    InputFileError
        The file is missing, is not valid TOML, has an unknown section or key (named, with the
        accepted ones), or a value of the wrong type.
    """
    from ..io.files import read_input_bytes

    path = Path(path)
    if not path.exists() and not path.is_symlink():
        raise InputFileError(path, "configuration file not found")
    data = read_input_bytes(path, "configuration file")  # a regular file of bounded size
    try:
        raw = tomllib.loads(data.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputFileError(path, f"not valid TOML ({exc})") from None
    values: dict[str, Any] = {}
    for key, value in raw.items():
        if isinstance(value, dict) and key in _SECTIONS:
            for sub, v in value.items():
                _take(path, values, key, sub, v)
        elif isinstance(value, dict):
            raise InputFileError(path, f"unknown section [{key}]; known sections: "
                                       f"{', '.join(sorted(_SECTIONS))}")
        else:
            _take(path, values, None, key, value)
    if "actuators_file" in values and not Path(values["actuators_file"]).is_absolute():
        values["actuators_file"] = str(path.parent / values["actuators_file"])
    values.update({k: v for k, v in overrides.items() if v is not None})
    try:
        return RunConfig(**values, source=str(path))
    except ValueError as exc:
        raise InputFileError(path, str(exc).removeprefix(f"{path}: ")) from None


def _take(path: Path, values: dict, section: str | None, key: str, value) -> None:
    name = key if section is None else f"{section}.{key}"
    if (section, key) not in _SCHEMA:
        known = sorted(k for s, k in _SCHEMA if s == section)
        where = "at top level" if section is None else f"in [{section}]"
        raise InputFileError(path, f"unknown key {name!r} {where}; known keys there: {', '.join(known)}")
    target, types = _SCHEMA[(section, key)]
    if not isinstance(value, types):
        expected = " or ".join(t.__name__ for t in types if t is not bool) or "bool"
        raise InputFileError(path, f"key {name!r} must be {expected}, got {type(value).__name__} {value!r}")
    values[target] = value
