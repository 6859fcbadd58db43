"""What myoforce needs to know about a model beyond its ``.osim`` file: its profile.

A planar model needs its trials moved onto its sagittal plane; a partial-body model (one leg and
the pelvis) is not a body mass; a model may come with its own scale setup and with the EMG channel
names of the labs that use it. OpenSim's file has no place for these, so they live in a TOML file
beside the model, ``<model stem>.myoforce.toml`` (docs/model_profile.md), read with unknown keys
rejected. A model without one is used as it is. The pipeline applies a profile the same way for
every model; the built-in example model ships one.

Example
-------
::

    [frame]                     # a planar model: trials moved onto its sagittal plane
    sagittal_plane = true
    heading_front = ["L_IAS", "R_IAS"]
    heading_back = ["L_IPS", "R_IPS"]

    [body]                      # the segments stand for this share of the body mass
    mass_fraction = 0.3103
    non_body_mass_kg = 0.1      # model mass that is not the subject's (e.g. a nominal patella)

    [scale]
    setup = "scale_setup.xml"   # relative to this file

    [emg.mapping]               # EMG channel -> model muscles
    R_Soleus = ["soleus_r"]
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

from ..errors import InputFileError

__all__ = ["ModelProfile", "profile_path", "read_model_profile", "write_model_profile"]

_KEYS = {
    "frame": {"sagittal_plane": bool, "heading_front": list, "heading_back": list},
    "body": {"mass_fraction": (int, float), "non_body_mass_kg": (int, float)},
    "scale": {"setup": str},
    "emg": {"mapping": dict},
}


@dataclass(frozen=True)
class ModelProfile:
    """A model's profile (all fields optional; see the module docstring).

    Parameters
    ----------
    sagittal_plane : bool
        Planar model: move every trial onto its sagittal plane with the heading markers.
    heading_front, heading_back : tuple of str
        Anterior and posterior heading markers (:func:`myoforce.model.planar_frame.to_sagittal_plane`).
    mass_fraction : float or None
        Share of the body mass the model's segments stand for (0, 1].
    non_body_mass_kg : float, kg
        Model mass that is not the subject's.
    scale_setup : str or None
        OpenSim ScaleTool setup for this model (an absolute path once read).
    emg_mapping : mapping of str to tuple of str
        EMG channel -> model muscles it is compared with.
    source : str
        The file it was read from.
    """

    sagittal_plane: bool = False
    heading_front: tuple[str, ...] = ()
    heading_back: tuple[str, ...] = ()
    mass_fraction: float | None = None
    non_body_mass_kg: float = 0.0
    scale_setup: str | None = None
    emg_mapping: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    source: str = ""

    def __post_init__(self):
        where = self.source or "model profile"
        if self.sagittal_plane and (not self.heading_front or not self.heading_back):
            raise ValueError(f"{where}: [frame] sagittal_plane needs heading_front and heading_back markers")
        f = self.mass_fraction
        if f is not None and not (math.isfinite(f) and 0 < f <= 1):
            raise ValueError(f"{where}: [body] mass_fraction must be in (0, 1], got {f!r}")
        if not (math.isfinite(self.non_body_mass_kg) and self.non_body_mass_kg >= 0):
            raise ValueError(f"{where}: [body] non_body_mass_kg must be >= 0, got {self.non_body_mass_kg!r}")
        mapping = {}
        for ch, ms in dict(self.emg_mapping).items():
            ms = (ms,) if isinstance(ms, str) else tuple(ms)
            if not ms or not all(isinstance(m, str) and m for m in ms):
                raise ValueError(f"{where}: [emg.mapping] {ch!r} must name muscles, got {ms!r}")
            mapping[str(ch)] = ms
        object.__setattr__(self, "emg_mapping", MappingProxyType(mapping))
        object.__setattr__(self, "heading_front", tuple(self.heading_front))
        object.__setattr__(self, "heading_back", tuple(self.heading_back))

    def body_mass(self, model_mass: float) -> tuple[float, str] | None:
        """The body mass (kg) the model's mass stands for, with a sentence saying how; None without a fraction."""
        if self.mass_fraction is None:
            return None
        mass = (float(model_mass) - self.non_body_mass_kg) / self.mass_fraction
        extra = f" - {self.non_body_mass_kg:g} kg not of the body" if self.non_body_mass_kg else ""
        return mass, (f"Body weight: the trial has no subject mass and the model's segments stand for "
                      f"{100 * self.mass_fraction:.2f} % of the body mass (model profile {Path(self.source).name}), "
                      f"so the body mass is taken as (model mass {model_mass:.2f} kg{extra}) / "
                      f"{self.mass_fraction:.4f} = {mass:.1f} kg.")

    def as_dict(self) -> dict:
        return {"source": self.source, "sagittal_plane": self.sagittal_plane,
                "heading_front": list(self.heading_front), "heading_back": list(self.heading_back),
                "mass_fraction": self.mass_fraction, "non_body_mass_kg": self.non_body_mass_kg,
                "scale_setup": self.scale_setup, "emg_mapping": {k: list(v) for k, v in self.emg_mapping.items()}}


def profile_path(model_path) -> Path:
    """``<folder>/<model stem>.myoforce.toml``: where the profile of ``model_path`` lives."""
    p = Path(model_path)
    return p.with_name(p.stem + ".myoforce.toml")


def read_model_profile(model_path) -> ModelProfile:
    """The profile beside ``model_path``, or an empty profile when there is none.

    Raises
    ------
    InputFileError
        The profile is not valid TOML, has an unknown section or key, or a value of the wrong type.
    """
    from ..io.files import read_input_bytes

    path = profile_path(model_path)
    if not path.exists() and not path.is_symlink():
        return ModelProfile()
    data = read_input_bytes(path, "model profile")  # a FIFO or a folder by that name is refused, not ignored
    try:
        raw = tomllib.loads(data.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputFileError(path, f"not a valid model profile (TOML: {exc})") from None
    values: dict = {}
    for section, content in raw.items():
        if section not in _KEYS or not isinstance(content, dict):
            raise InputFileError(path, f"unknown section [{section}]; known: {', '.join(sorted(_KEYS))}")
        for key, value in content.items():
            if key not in _KEYS[section]:
                raise InputFileError(path, f"unknown key {key!r} in [{section}]; known: "
                                           f"{', '.join(sorted(_KEYS[section]))}")
            types = _KEYS[section][key]
            if not isinstance(value, types) or (types in ((int, float),) and isinstance(value, bool)):
                raise InputFileError(path, f"[{section}] {key} has the wrong type ({type(value).__name__})")
            values[key] = value
    if "setup" in values:
        setup = Path(values.pop("setup"))
        values["scale_setup"] = str(setup if setup.is_absolute() else path.parent / setup)
    if "mapping" in values:
        values["emg_mapping"] = values.pop("mapping")
    try:
        return ModelProfile(**values, source=str(path))
    except (TypeError, ValueError) as exc:
        raise InputFileError(path, str(exc).removeprefix(f"{path}: ")) from None


def write_model_profile(model_path, profile: ModelProfile) -> Path:
    """Write ``profile`` beside ``model_path`` (atomically); the scale setup is stored relative to it."""
    from ..io.atomic import atomic_write

    path = profile_path(model_path)
    q = lambda s: '"' + str(s).replace("\\", "\\\\").replace('"', '\\"') + '"'
    lines = []
    if profile.sagittal_plane:
        lines += ["[frame]", "sagittal_plane = true",
                  f"heading_front = [{', '.join(map(q, profile.heading_front))}]",
                  f"heading_back = [{', '.join(map(q, profile.heading_back))}]", ""]
    if profile.mass_fraction is not None:
        lines += ["[body]", f"mass_fraction = {profile.mass_fraction!r}",
                  f"non_body_mass_kg = {float(profile.non_body_mass_kg)!r}", ""]
    if profile.scale_setup:
        setup = Path(profile.scale_setup)
        rel = setup.name if setup.parent == path.parent else str(setup)
        lines += ["[scale]", f"setup = {q(rel)}", ""]
    if profile.emg_mapping:
        lines += ["[emg.mapping]"] + [f"{q(ch)} = [{', '.join(map(q, ms))}]" for ch, ms in profile.emg_mapping.items()]
    with atomic_write(path) as fh:
        fh.write("\n".join(lines).rstrip() + "\n")
    return path
