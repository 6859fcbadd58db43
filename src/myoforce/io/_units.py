"""Unit strings found in gait-lab files (C3D POINT:UNITS and ANALOG:UNITS, the unit rows and
headers of .sto/.mot/.trc/.csv files) and their factor to SI: the one unit table of the readers.

Private to :mod:`myoforce.io`: the readers convert on read, nothing else in the library sees
millimetres or millivolts.
"""

from __future__ import annotations

import math

__all__ = ["si_factor", "si_scale", "UNIT_KINDS"]

# normalized unit string -> (factor to SI, SI unit string, kind)
_UNITS: dict[str, tuple[float, str, str]] = {
    "m": (1.0, "m", "length"),
    "mm": (1e-3, "m", "length"),
    "cm": (1e-2, "m", "length"),
    "V": (1.0, "V", "voltage"),
    "mV": (1e-3, "V", "voltage"),
    "uV": (1e-6, "V", "voltage"),
    "\u00b5V": (1e-6, "V", "voltage"),  # micro sign
    "\u03bcV": (1e-6, "V", "voltage"),  # greek mu
    "N": (1.0, "N", "force"),
    "kN": (1e3, "N", "force"),
    "Nm": (1.0, "N*m", "moment"),
    "Ncm": (1e-2, "N*m", "moment"),
    "Nmm": (1e-3, "N*m", "moment"),
    "kNm": (1e3, "N*m", "moment"),
    "deg": (math.pi / 180.0, "rad", "angle"),
    "rad": (1.0, "rad", "angle"),
    "rad/s": (1.0, "rad/s", "angular velocity"),
    "deg/s": (math.pi / 180.0, "rad/s", "angular velocity"),
    "rad/s^2": (1.0, "rad/s^2", "angular acceleration"),
    "deg/s^2": (math.pi / 180.0, "rad/s^2", "angular acceleration"),
    "m/s": (1.0, "m/s", "velocity"),
    "mm/s": (1e-3, "m/s", "velocity"),
    "m/s^2": (1.0, "m/s^2", "acceleration"),
    "mm/s^2": (1e-3, "m/s^2", "acceleration"),
    "W": (1.0, "W", "power"),
    "s": (1.0, "s", "time"),
    "ms": (1e-3, "s", "time"),
    "Hz": (1.0, "Hz", "frequency"),
    "kg": (1.0, "kg", "mass"),
    "Pa": (1.0, "Pa", "pressure"),
    "1": (1.0, "1", "dimensionless"),
    "%": (1.0, "%", "dimensionless"),
}
_UNITS_LOWER = {}
for _k, _v in _UNITS.items():
    _UNITS_LOWER.setdefault(_k.lower(), _v)
_UNITS_LOWER["degrees"] = _UNITS["deg"]
_UNITS_LOWER["\u00b0"] = _UNITS["deg"]

UNIT_KINDS = frozenset(v[2] for v in _UNITS.values())


def _normalize(unit: str) -> str:
    out = unit.strip()
    for sep in (" ", ".", "*", "\u00b7", "\u22c5", "-"):
        out = out.replace(sep, "")
    return out


def si_factor(unit: str) -> tuple[float, str, str] | None:
    """``(factor, si_unit, kind)`` for a unit string of a C3D file, or None when unknown.

    ``value_si = value_file * factor``. Separators are ignored (``N.mm``, ``N*mm``, ``N mm``,
    ``N·mm`` are all ``Nmm``); case is respected first (``mV``) and ignored as a fallback
    (``MV`` is read as millivolts, megavolts never occur in gait labs).
    """
    key = _normalize(unit)
    if not key:
        return None
    return _UNITS.get(key) or _UNITS_LOWER.get(key.lower())


def si_scale(unit: str) -> tuple[str, float] | None:
    """``(si_unit, factor)`` for a unit string of a text file header, or None when unknown.

    The file value times ``factor`` is the value in ``si_unit`` (``"mm" -> ("m", 1e-3)``,
    ``"deg" -> ("rad", pi/180)``); the same table and matching as :func:`si_factor`.
    """
    hit = si_factor(unit)
    return None if hit is None else (hit[1], hit[0])
