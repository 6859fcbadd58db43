"""The batch manifest: subjects, their trials, the methods and the run configuration (TOML).

Read by :func:`load_manifest`; every table and key is checked (an unknown one is an
:class:`~myoforce.errors.InputFileError` naming the manifest, the key and the keys accepted there).
Paths are relative to the manifest's folder. See ``docs/batch.md`` for the format::

    name = "equinus cohort"
    methods = ["so-II", "so-opensim"]     # shorthand for config.methods
    config = "run.toml"                   # a RunConfig file (docs/config.md), or an inline table
    trial_report = true                   # each trial's report.html (as myoforce run)

    [[subject]]
    name = "s01"
    model = "gait2392.osim"               # generic (with static) or already scaled; "builtin:example"
    static = "static01.c3d"               # scale once (OpenSim ScaleTool)
    mass = 73.0                           # kg: scaling and body weight (else the trial's, the profile's)
    side = "r"                            # analysed side: "l", "r" or "both" (gait cycles of the report)
    scale_setup = "scale.xml"             # ScaleTool setup (else config's scale.setup, else the profile's)
    marker_set = "markers.xml"            # OpenSim MarkerSet put on the model before scaling
    config = { emg = { above_nyquist = "clip" } }   # this subject's changes to the configuration

    [[subject.trial]]
    trial = "normal*_out.c3d"             # C3D (or TRC) trials; a glob pattern gives one trial each
    [[subject.trial]]
    kinematics = "PS_*_kinematics.mot"    # IK given; {*} is what the pattern's one * matched
    grf = "PS_{*}_kinetics.mot"
    name = "{*}"
"""

from __future__ import annotations

import glob as _glob
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ...errors import InputFileError
from ..config import _SECTIONS, RunConfig, _take

__all__ = ["Manifest", "SubjectSpec", "TrialSpec", "load_manifest", "parse_manifest", "BUILTIN_MODEL",
           "BUILTIN_TRIAL"]

#: ``model = "builtin:example"``: the built-in example model (``myoforce.examples.example_model_path``).
BUILTIN_MODEL = "builtin:example"
#: ``builtin = "synthetic"`` in a trial: the built-in synthetic gait trial (as ``myoforce demo``).
BUILTIN_TRIAL = "synthetic"

_TOP = {"name": str, "methods": list, "config": (str, dict), "trial_report": bool, "subject": list}
_SUBJECT = {"name": str, "model": str, "static": str, "mass": (int, float), "side": str, "scale_setup": str,
            "marker_set": str, "config": (str, dict), "trial": list}
_TRIAL = {"name": str, "trial": str, "markers": str, "grf": str, "external_loads": str, "kinematics": str,
          "reference_contact": str, "builtin": str}
#: trial keys naming input files, in the order the main one is looked for (the glob pattern)
_MAIN = ("trial", "markers", "kinematics")
_FILES = ("trial", "markers", "grf", "external_loads", "kinematics", "reference_contact")
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]*$")


@dataclass(frozen=True)
class TrialSpec:
    """One trial: the input form of ``myoforce run`` (paths absolute), its name within its subject."""

    name: str
    trial: str | None = None
    markers: str | None = None
    grf: str | None = None
    external_loads: str | None = None
    kinematics: str | None = None
    reference_contact: str | None = None
    builtin: str | None = None

    def files(self) -> dict[str, str]:
        """The input files by key (those given)."""
        return {k: getattr(self, k) for k in _FILES if getattr(self, k) is not None}


@dataclass(frozen=True)
class SubjectSpec:
    """One subject: its model (generic + static, or scaled), body data and trials."""

    name: str
    model: str
    config: RunConfig
    trials: tuple[TrialSpec, ...]
    static: str | None = None
    mass: float | None = None
    side: str | None = None
    scale_setup: str | None = None
    marker_set: str | None = None


@dataclass(frozen=True)
class Manifest:
    """A validated batch manifest (:func:`load_manifest`)."""

    subjects: tuple[SubjectSpec, ...]
    config: RunConfig
    name: str = ""
    trial_report: bool = True
    source: str = ""
    raw: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def n_trials(self) -> int:
        return sum(len(s.trials) for s in self.subjects)


def load_manifest(path) -> Manifest:
    """Read and validate a batch manifest (module docstring, ``docs/batch.md``).

    Raises
    ------
    InputFileError
        Missing file, invalid TOML, an unknown table or key, a value of the wrong type, a missing
        input file, a glob pattern that matches nothing, two trials of one subject with one name.
    """
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputFileError(path, "manifest not found") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputFileError(path, f"not valid TOML ({exc})") from None
    return parse_manifest(raw, base=path.parent, source=str(path))


def parse_manifest(raw: dict, *, base, source: str = "manifest") -> Manifest:
    """:func:`load_manifest` of already parsed TOML; relative paths are taken from folder ``base``."""
    base = Path(base).resolve()
    _check_keys(source, "at top level", raw, _TOP)
    batch_values = {}
    if "config" in raw:
        batch_values = _config_values(source, raw["config"], base, "config")
    if "methods" in raw:
        batch_values["methods"] = raw["methods"]
    config = _make_config(source, batch_values, "config")
    subjects = raw.get("subject")
    if not subjects:
        raise InputFileError(source, "no [[subject]]: a manifest names at least one subject with its trials")
    specs, names = [], set()
    for i, sub in enumerate(subjects):
        spec = _subject(source, sub, i, base, batch_values)
        if spec.name in names:
            raise InputFileError(source, f"two subjects are named {spec.name!r}")
        names.add(spec.name)
        specs.append(spec)
    return Manifest(tuple(specs), config, raw.get("name", ""), raw.get("trial_report", True), source, raw)


# ----------------------------------------------------------------------------------------- helpers
def _check_keys(source: str, where: str, table, known: dict) -> None:
    if not isinstance(table, dict):
        raise InputFileError(source, f"{where} must be a table, got {type(table).__name__}")
    for key, value in table.items():
        if key not in known:
            raise InputFileError(source, f"unknown key {key!r} {where}; known keys there: {', '.join(sorted(known))}")
        types = known[key] if isinstance(known[key], tuple) else (known[key],)
        if not isinstance(value, types) or (isinstance(value, bool) and bool not in types):
            names = " or ".join("table" if t is dict else t.__name__ for t in types)
            raise InputFileError(source, f"key {key!r} {where} must be {names}, got {type(value).__name__} {value!r}")


def _config_values(source: str, value, base: Path, where: str) -> dict:
    """RunConfig fields of a ``config`` entry: a TOML file (relative to ``base``) or an inline table."""
    if isinstance(value, str):
        file = _path(source, base, value, where)
        try:
            table = tomllib.loads(Path(file).read_text(encoding="utf-8"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise InputFileError(file, f"not valid TOML ({exc})") from None
        source, base = file, Path(file).parent
    else:
        table = value
    values: dict[str, Any] = {}
    for key, v in table.items():
        if isinstance(v, dict) and key in _SECTIONS:
            for sub, x in v.items():
                _take(f"{source} ({where})", values, key, sub, x)
        elif isinstance(v, dict):
            raise InputFileError(source, f"unknown section [{where}.{key}]; known sections: {', '.join(sorted(_SECTIONS))}")
        else:
            _take(f"{source} ({where})", values, None, key, v)
    for name in ("scale_setup", "actuators_file"):  # files named in a configuration: relative to it
        if name in values:
            values[name] = _path(source, base, values[name], f"{where} ({name})")
    return values


def _make_config(source: str, values: dict, where: str) -> RunConfig:
    try:  # RunConfig resolves the method names (case-insensitive; an unknown one raises, with a suggestion)
        return RunConfig(**values, source=f"{source} [{where}]")
    except (ValueError, TypeError) as exc:
        raise InputFileError(source, f"{where}: {exc}") from None


def _path(source: str, base: Path, value: str, where: str) -> str:
    p = Path(value).expanduser()
    p = p if p.is_absolute() else base / p
    if not p.exists():
        raise InputFileError(source, f"{where}: file not found: {p}")
    return str(p.resolve())


def _subject(source: str, sub, i: int, base: Path, batch_values: dict) -> SubjectSpec:
    where = f"in [[subject]] #{i + 1}"
    _check_keys(source, where, sub, _SUBJECT)
    name = sub.get("name")
    if not name or not _NAME.match(name):
        raise InputFileError(source, f"{where}: 'name' is required: letters, digits, '_', '-', '.', '+' "
                                     f"(it names the output folder), got {name!r}")
    where = f"in subject {name!r}"
    if "model" not in sub:
        raise InputFileError(source, f"{where}: 'model' is required (an .osim file or {BUILTIN_MODEL!r})")
    model = sub["model"] if sub["model"] == BUILTIN_MODEL else _path(source, base, sub["model"], f"{where}: model")
    values = dict(batch_values)
    if "config" in sub:
        values.update(_config_values(source, sub["config"], base, f"subject {name!r} config"))
    config = _make_config(source, values, f"subject {name!r} config")
    mass = sub.get("mass")
    if mass is not None and not mass > 0:
        raise InputFileError(source, f"{where}: mass must be > 0 kg, got {mass!r}")
    side = sub.get("side")
    if side is not None and side not in ("l", "r", "both"):
        raise InputFileError(source, f"{where}: side must be 'l', 'r' or 'both', got {side!r}")
    files = {k: _path(source, base, sub[k], f"{where}: {k}") for k in ("static", "scale_setup", "marker_set") if k in sub}
    if ("scale_setup" in files or "marker_set" in files) and "static" not in files:
        raise InputFileError(source, f"{where}: scale_setup and marker_set need a static trial (static = ...)")
    trials = []
    for j, entry in enumerate(sub.get("trial") or []):
        trials.extend(_trials(source, entry, f"{where}, [[subject.trial]] #{j + 1}", base))
    if not trials:
        raise InputFileError(source, f"{where}: no trials ([[subject.trial]] with trial, markers, kinematics or builtin)")
    seen: dict[str, int] = {}
    for t in trials:
        seen[t.name] = seen.get(t.name, 0) + 1
    dup = sorted(n for n, c in seen.items() if c > 1)
    if dup:
        raise InputFileError(source, f"{where}: trial names {dup} occur twice (give name = ... per trial)")
    if side is not None and config.side in (None, "auto"):  # the run's analysed side (RunConfig.side, trial.side)
        config = config.replace(side=side)
    return SubjectSpec(name, model, config, tuple(trials), static=files.get("static"),
                       mass=None if mass is None else float(mass), side=side,
                       scale_setup=files.get("scale_setup"), marker_set=files.get("marker_set"))


def _trials(source: str, entry, where: str, base: Path) -> list[TrialSpec]:
    _check_keys(source, where, entry, _TRIAL)
    if "builtin" in entry:
        if entry["builtin"] != BUILTIN_TRIAL or set(entry) - {"builtin", "name"}:
            raise InputFileError(source, f"{where}: builtin = {BUILTIN_TRIAL!r} is the only built-in trial and takes "
                                         "no input files")
        return [TrialSpec(entry.get("name", BUILTIN_TRIAL), builtin=BUILTIN_TRIAL)]
    main = next((k for k in _MAIN if k in entry), None)
    if main is None:
        raise InputFileError(source, f"{where}: give trial (C3D/TRC), markers (+ grf) or kinematics (+ grf)")
    if "trial" in entry and "markers" in entry:
        raise InputFileError(source, f"{where}: give trial or markers, not both")
    if "external_loads" in entry and "grf" not in entry:
        raise InputFileError(source, f"{where}: external_loads needs the GRF data file it names (grf = ...)")
    if main != "trial" and "grf" not in entry:
        raise InputFileError(source, f"{where}: {main} without a trial file needs grf = ... (ground reactions)")
    pattern = entry[main]
    full = pattern if Path(pattern).expanduser().is_absolute() else str(base / pattern)
    if not _glob.has_magic(pattern):
        matches, star = [full], None
    else:
        matches = sorted(_glob.glob(str(Path(full).expanduser())))
        if not matches:
            raise InputFileError(source, f"{where}: {main} = {pattern!r} matches no file (in {base})")
        star = full if full.count("*") == 1 and not re.search(r"[?\[]", full) else None
    uses_star = any("{*}" in str(v) for k, v in entry.items() if k != main)
    if uses_star and star is None:
        raise InputFileError(source, f"{where}: {{*}} needs {main} to be a pattern with exactly one '*'")
    out = []
    for m in matches:
        text = m[len(star.split("*")[0]): len(m) - len(star.split("*")[1])] if star else ""
        fields = {}
        for k in _FILES:
            if k == main:
                fields[k] = _path(source, base, m, f"{where}: {k}")
            elif k in entry:
                fields[k] = _path(source, base, entry[k].replace("{*}", text), f"{where}: {k}")
        name = entry["name"].replace("{*}", text) if "name" in entry else Path(m).stem
        if not _NAME.match(name):
            raise InputFileError(source, f"{where}: trial name {name!r} is not a folder name (letters, digits, "
                                         "'_', '-', '.', '+')")
        out.append(TrialSpec(name, **fields))
    return out
