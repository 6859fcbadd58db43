"""Reserve and residual actuators: specifications and the OpenSim actuator XML reader.

Every non-muscle actuator is represented as a *coordinate actuator*: it adds
``gain * optimal_force * control`` to the generalized force of one coordinate, with
``min_control <= control <= max_control``. Static optimization penalizes ``|control|**p`` like an
activation (OpenSim's convention), so a small ``optimal_force`` makes an actuator expensive.

OpenSim ``CoordinateActuator`` entries map exactly. ``PointActuator`` and ``TorqueActuator``
entries on the floating-base body (residual actuators such as ``gait2392_SO_weak_Residual_
Actuators.xml``) are mapped onto the floating-base coordinate whose axis they share, by the
dominant component of their ``direction``/``axis``: forces along ground x, y, z onto
``<base>_tx/_ty/_tz`` and torques about x, y, z onto the rotational base coordinates given by
``rotation_axes`` (default: the gait2392/Rajagopal pelvis convention x -> ``pelvis_list``,
y -> ``pelvis_rotation``, z -> ``pelvis_tilt``). This is exact for the translational residuals of
a model whose base translations are along ground axes and an approximation for the rotational
ones (pelvis Euler angles are not ground axes); muscles cannot act on the floating base, so the
approximation changes only the reported residual controls, never the muscle solution.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Mapping

import numpy as np

from ..errors import InputFileError
from ..io.files import check_xml_file

__all__ = ["CoordinateActuatorSpec", "read_actuators_xml", "reserve_actuators", "model_coordinate_actuators"]

DEFAULT_TRANSLATION_AXES = {"x": "pelvis_tx", "y": "pelvis_ty", "z": "pelvis_tz"}
DEFAULT_ROTATION_AXES = {"x": "pelvis_list", "y": "pelvis_rotation", "z": "pelvis_tilt"}


@dataclass(frozen=True)
class CoordinateActuatorSpec:
    """One reserve or residual actuator acting on one coordinate.

    Parameters
    ----------
    name : str
    coordinate : str
    optimal_force : float, N*m or N
        Generalized force per unit control; must be > 0.
    min_control, max_control : float
        Control bounds (may be infinite).
    gain : {1.0, -1.0}
        Sign of the generalized force per unit control (an OpenSim actuator whose direction is
        ``-1 0 0`` has gain -1).
    kind : {"reserve", "residual"}
    """

    name: str
    coordinate: str
    optimal_force: float
    min_control: float = -math.inf
    max_control: float = math.inf
    gain: float = 1.0
    kind: Literal["reserve", "residual"] = "reserve"

    def __post_init__(self):
        if not (self.optimal_force > 0 and math.isfinite(self.optimal_force)):
            raise ValueError(f"actuator {self.name!r}: optimal_force must be finite and > 0, got {self.optimal_force}")
        if not self.min_control <= self.max_control:
            raise ValueError(
                f"actuator {self.name!r}: min_control {self.min_control} > max_control {self.max_control}"
            )
        if self.gain not in (1.0, -1.0):
            raise ValueError(f"actuator {self.name!r}: gain must be +1 or -1, got {self.gain}")
        if self.kind not in ("reserve", "residual"):
            raise ValueError(f"actuator {self.name!r}: kind must be 'reserve' or 'residual', got {self.kind!r}")


def reserve_actuators(coordinates, optimal_force: float = 1.0, max_control: float = math.inf) -> tuple[CoordinateActuatorSpec, ...]:
    """One reserve actuator ``<coordinate>_reserve`` per coordinate (controls in ±max_control)."""
    return tuple(
        CoordinateActuatorSpec(f"{c}_reserve", c, float(optimal_force), -max_control, max_control)
        for c in coordinates
    )


def _text(elem, tag, default=None):
    child = elem.find(tag)
    if child is None or child.text is None:
        return default
    return child.text.strip()


def _float(path, elem, tag, default):
    raw = _text(elem, tag)
    if raw is None or raw == "":
        return default
    low = raw.lower()
    if low in ("inf", "infinity", "+inf", "+infinity"):
        return math.inf
    if low in ("-inf", "-infinity"):
        return -math.inf
    try:
        value = float(raw)
    except ValueError:
        value = math.nan
    if math.isnan(value):
        raise InputFileError(path, f"actuator {elem.get('name')!r}: <{tag}> must be a number, found {raw!r}")
    return value


def _spec(path, *fields) -> CoordinateActuatorSpec:
    """A CoordinateActuatorSpec read from ``path``: its value checks name the file."""
    try:
        return CoordinateActuatorSpec(*fields)
    except ValueError as exc:
        raise InputFileError(path, str(exc)) from None


def _axis(path, elem, tag):
    raw = _text(elem, tag)
    if raw is None:
        raise InputFileError(path, f"actuator {elem.get('name')!r}: <{tag}> is missing")
    try:
        v = np.array([float(x) for x in raw.split()])
    except ValueError:
        raise InputFileError(path, f"actuator {elem.get('name')!r}: <{tag}> must hold 3 numbers, found {raw!r}") from None
    if v.shape != (3,) or not np.any(v):
        raise InputFileError(path, f"actuator {elem.get('name')!r}: <{tag}> must be a non-zero 3-vector, found {raw!r}")
    k = int(np.argmax(np.abs(v)))
    off = np.delete(np.abs(v), k)
    if np.any(off > 1e-9 * abs(v[k])):
        raise InputFileError(
            path,
            f"actuator {elem.get('name')!r}: <{tag}> {raw!r} is not along a ground axis; only axis-aligned "
            "point/torque actuators can be mapped onto coordinates",
        )
    return "xyz"[k], math.copysign(1.0, v[k])


def read_actuators_xml(
    path,
    *,
    base_body: str = "pelvis",
    translation_axes: Mapping[str, str] | None = None,
    rotation_axes: Mapping[str, str] | None = None,
) -> tuple[CoordinateActuatorSpec, ...]:
    """Read reserve/residual actuators from an OpenSim ``ForceSet`` XML file.

    Parameters
    ----------
    path : str or os.PathLike
        E.g. ``gait2392_SO_weak_Residual_Actuators.xml`` or a CMC/RRA actuators file.
    base_body : str, default "pelvis"
        The floating-base body; point/torque actuators on other bodies are rejected.
    translation_axes, rotation_axes : mapping of {"x", "y", "z"} to coordinate name, optional
        Which base coordinate a force along / torque about a ground axis acts on (see module
        docstring for the defaults).

    Returns
    -------
    tuple of CoordinateActuatorSpec
        In file order; disabled actuators (``isDisabled`` true or ``appliesForce`` false) are
        skipped. ``CoordinateActuator`` -> kind "reserve", point/torque actuators -> "residual".

    Raises
    ------
    InputFileError
        Missing or malformed file, an actuator without coordinate/optimal force, an actuator
        type that cannot be expressed on one coordinate.
    """
    path = Path(path)
    if not path.exists() and not path.is_symlink():
        raise InputFileError(path, "actuator file not found")
    check_xml_file(path, "actuator (ForceSet) file")  # regular, bounded, no DTD, finite numbers
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise InputFileError(path, f"not a well-formed XML file ({exc})") from None
    objects = None
    for fs in root.iter("ForceSet"):
        objects = fs.find("objects")
        break
    if objects is None:
        raise InputFileError(path, "no <ForceSet><objects> element: not an OpenSim actuator file")
    tr = dict(DEFAULT_TRANSLATION_AXES if translation_axes is None else translation_axes)
    rot = dict(DEFAULT_ROTATION_AXES if rotation_axes is None else rotation_axes)
    out = []
    for elem in objects:
        name = elem.get("name") or ""
        disabled = (_text(elem, "isDisabled", "false") or "false").lower() == "true"
        applies = (_text(elem, "appliesForce", "true") or "true").lower() == "true"
        if disabled or not applies:
            continue
        fopt = _float(path, elem, "optimal_force", None)
        if fopt is None:
            raise InputFileError(path, f"actuator {name!r} ({elem.tag}) has no <optimal_force>")
        lo = _float(path, elem, "min_control", -math.inf)
        hi = _float(path, elem, "max_control", math.inf)
        if elem.tag == "CoordinateActuator":
            coord = _text(elem, "coordinate")
            if not coord:
                raise InputFileError(path, f"CoordinateActuator {name!r} has no <coordinate>")
            out.append(_spec(path, name, coord, fopt, lo, hi, 1.0, "reserve"))
        elif elem.tag == "PointActuator":
            body = _text(elem, "body")
            if body != base_body:
                raise InputFileError(path, f"PointActuator {name!r} acts on body {body!r}, expected the base body {base_body!r}")
            if (_text(elem, "force_is_global", "false") or "").lower() != "true":
                raise InputFileError(path, f"PointActuator {name!r}: only force_is_global=true is supported")
            ax, sign = _axis(path, elem, "direction")
            out.append(_spec(path, name, tr[ax], fopt, lo, hi, sign, "residual"))
        elif elem.tag == "TorqueActuator":
            body = _text(elem, "bodyA")
            if body != base_body:
                raise InputFileError(path, f"TorqueActuator {name!r} acts on body {body!r}, expected the base body {base_body!r}")
            ax, sign = _axis(path, elem, "axis")
            out.append(_spec(path, name, rot[ax], fopt, lo, hi, sign, "residual"))
        else:
            raise InputFileError(
                path,
                f"actuator {name!r} is a {elem.tag}; supported: CoordinateActuator, PointActuator, TorqueActuator",
            )
    return tuple(out)


def model_coordinate_actuators(osim_model, floating_base=()) -> tuple[CoordinateActuatorSpec, ...]:
    """The enabled CoordinateActuators of an OpenSim model's force set, as solver specs.

    OpenSim's StaticOptimization uses them (its model force set) next to the muscles; those on
    ``floating_base`` coordinates are residuals, the others reserves.
    """
    from ..backends import import_opensim

    osim = import_opensim()
    fs = osim_model.getForceSet()
    base = set(floating_base)
    out = []
    for i in range(fs.getSize()):
        f = fs.get(i)
        if f.getConcreteClassName() != "CoordinateActuator" or not f.get_appliesForce():
            continue
        ca = osim.CoordinateActuator.safeDownCast(f)
        c = ca.get_coordinate()
        out.append(CoordinateActuatorSpec(ca.getName(), c, float(ca.getOptimalForce()), float(ca.getMinControl()),
                                          float(ca.getMaxControl()), kind="residual" if c in base else "reserve"))
    return tuple(out)
