"""Read and write musculotendon parameters of an OpenSim model.

:func:`read_muscle_parameters` collects the five Hill-model parameters of every muscle, its OpenSim
class and the class-specific constants (activation time constants, tendon strain at maximum
isometric force, fiber damping, ...) into a :class:`~myoforce.data.MuscleParameters`.
:func:`write_muscle_parameters` writes modified parameters into a *copy* of the model.

A model is given as a path to an ``.osim`` file, an ``opensim.Model``, or any object with an
``opensim_model`` attribute (``myoforce.model.osim.OsimModel``). The caller's model is never
modified: both functions work on a copy.
"""

from __future__ import annotations

import hashlib
import math
import os
import tempfile
from pathlib import Path

import numpy as np

from ..backends import import_opensim
from ..data import MuscleParameters
from ..errors import ChannelError, ModelError
from .osim import opensim_message, quiet_opensim, read_osim_file

__all__ = ["read_muscle_parameters", "write_muscle_parameters", "EXTRA_PARAMETERS"]

#: Class-specific parameters read into ``MuscleParameters.extras``: our name -> (unit, OpenSim
#: property path per muscle class). A path ``"Curve/prop"`` is a property of a sub-object. A muscle
#: whose class lacks the parameter gets NaN. Booleans are stored as 0.0 / 1.0.
EXTRA_PARAMETERS: dict[str, tuple[str, dict[str, str]]] = {
    "activation_time_constant": ("s", {"*": "activation_time_constant"}),
    "deactivation_time_constant": ("s", {"*": "deactivation_time_constant"}),
    "minimum_activation": ("1", {"*": "minimum_activation"}),
    "maximum_pennation_angle": ("rad", {"*": "maximum_pennation_angle"}),
    "fiber_damping": ("1", {"*": "fiber_damping"}),
    "tendon_strain_at_max_isometric_force": ("1", {
        "Thelen2003Muscle": "FmaxTendonStrain",
        "DeGrooteFregly2016Muscle": "tendon_strain_at_one_norm_force",
        "Millard2012EquilibriumMuscle": "TendonForceLengthCurve/strain_at_one_norm_force",
        "Millard2012AccelerationMuscle": "TendonForceLengthCurve/strain_at_one_norm_force",
    }),
    "passive_fiber_strain_at_max_isometric_force": ("1", {
        "Thelen2003Muscle": "FmaxMuscleStrain",
        "DeGrooteFregly2016Muscle": "passive_fiber_strain_at_one_norm_force",
        "Millard2012EquilibriumMuscle": "FiberForceLengthCurve/strain_at_one_norm_force",
        "Millard2012AccelerationMuscle": "FiberForceLengthCurve/strain_at_one_norm_force",
    }),
    "active_force_length_shape_factor": ("1", {"Thelen2003Muscle": "KshapeActive"}),
    "passive_force_length_shape_factor": ("1", {"Thelen2003Muscle": "KshapePassive"}),
    "force_velocity_shape_factor": ("1", {"Thelen2003Muscle": "Af"}),
    "max_lengthening_force_normalized": ("1", {"Thelen2003Muscle": "Flen"}),
    "active_force_width_scale": ("1", {"DeGrooteFregly2016Muscle": "active_force_width_scale"}),
    "ignore_tendon_compliance": ("1", {"*": "ignore_tendon_compliance"}),
    "ignore_activation_dynamics": ("1", {"*": "ignore_activation_dynamics"}),
}

#: Millard2012 curve properties (myoforce.muscle.curves_millard2012): our name -> property path of
#: the curve sub-object. Optional properties that a model leaves empty (the fitted-curve defaults of
#: FiberForceLengthCurve and TendonForceLengthCurve) are read as NaN.
_MILLARD_CURVE_PROPERTIES = {
    "min_norm_active_fiber_length": "ActiveForceLengthCurve/min_norm_active_fiber_length",
    "transition_norm_fiber_length": "ActiveForceLengthCurve/transition_norm_fiber_length",
    "max_norm_active_fiber_length": "ActiveForceLengthCurve/max_norm_active_fiber_length",
    "shallow_ascending_slope": "ActiveForceLengthCurve/shallow_ascending_slope",
    "active_force_length_minimum_value": "ActiveForceLengthCurve/minimum_value",
    "concentric_slope_at_vmax": "ForceVelocityCurve/concentric_slope_at_vmax",
    "concentric_slope_near_vmax": "ForceVelocityCurve/concentric_slope_near_vmax",
    "isometric_slope": "ForceVelocityCurve/isometric_slope",
    "eccentric_slope_at_vmax": "ForceVelocityCurve/eccentric_slope_at_vmax",
    "eccentric_slope_near_vmax": "ForceVelocityCurve/eccentric_slope_near_vmax",
    "max_eccentric_velocity_force_multiplier": "ForceVelocityCurve/max_eccentric_velocity_force_multiplier",
    "concentric_curviness": "ForceVelocityCurve/concentric_curviness",
    "eccentric_curviness": "ForceVelocityCurve/eccentric_curviness",
    "passive_fiber_strain_at_zero_force": "FiberForceLengthCurve/strain_at_zero_force",
    "passive_fiber_stiffness_at_low_force": "FiberForceLengthCurve/stiffness_at_low_force",
    "passive_fiber_stiffness_at_one_norm_force": "FiberForceLengthCurve/stiffness_at_one_norm_force",
    "passive_fiber_curviness": "FiberForceLengthCurve/curviness",
    "tendon_stiffness_at_one_norm_force": "TendonForceLengthCurve/stiffness_at_one_norm_force",
    "tendon_norm_force_at_toe_end": "TendonForceLengthCurve/norm_force_at_toe_end",
    "tendon_curviness": "TendonForceLengthCurve/curviness",
}
EXTRA_PARAMETERS.update({
    key: ("1", {"Millard2012EquilibriumMuscle": path, "Millard2012AccelerationMuscle": path})
    for key, path in _MILLARD_CURVE_PROPERTIES.items()
})


# --------------------------------------------------------------------------- model input
def _opensim_model_of(model):
    """The ``opensim.Model`` inside ``model`` and a label for messages (no copy, no init)."""
    osim = import_opensim()
    if isinstance(model, (str, os.PathLike)):
        path = Path(model)
        return read_osim_file(path), str(path), path
    inner = getattr(model, "opensim_model", model)
    if not isinstance(inner, osim.Model):
        raise TypeError(
            "model must be a path to an .osim file, an opensim.Model or an object with an "
            f"'opensim_model' attribute (OsimModel); got {type(model).__name__}"
        )
    src = getattr(model, "path", None)
    return inner, (str(src) if src else f"model {inner.getName()!r}"), None


def load_model_copy(model, *, digest: bool = False):
    """A private, initialized copy of ``model``, its initial state, a label and a content hash.

    Returns
    -------
    (opensim.Model, SimTK.State, str, str or None)
        The copy, its default state, a label for messages (file path or model name), and (with
        ``digest=True``) the SHA-256 of the model's XML (file bytes for a path, the serialized
        model otherwise).
    """
    osim = import_opensim()
    m, label, path = _opensim_model_of(model)
    if path is not None:
        copy = m  # freshly loaded: already private
        digest = hashlib.sha256(path.read_bytes()).hexdigest() if digest else None
    else:
        copy = osim.Model(m)
        digest = _model_digest(copy) if digest else None
    try:
        with quiet_opensim(osim):
            state = copy.initSystem()
    except Exception as exc:
        raise ModelError(f"{label}: OpenSim cannot initialize the model: {opensim_message(exc)}") from None
    return copy, state, label, digest


def _model_digest(m) -> str:
    with tempfile.TemporaryDirectory(prefix="myoforce-model-") as tmp:
        out = Path(tmp) / "model.osim"
        m.printToXML(str(out))
        return hashlib.sha256(out.read_bytes()).hexdigest()


def model_muscles(m) -> list:
    """All muscles of an initialized model, in model order."""
    return [x for x in m.getMuscleList()]


# --------------------------------------------------------------------------- properties
def _resolve_property(obj, path: str, *, writable: bool = False):
    parts = path.split("/")
    for part in parts[:-1]:
        if not obj.hasProperty(part):
            return None
        prop = obj.updPropertyByName(part) if writable else obj.getPropertyByName(part)
        obj = prop.updValueAsObject() if writable else prop.getValueAsObject()
    if not obj.hasProperty(parts[-1]):
        return None
    return obj.updPropertyByName(parts[-1]) if writable else obj.getPropertyByName(parts[-1])


def _property_path(cls: str, paths: dict[str, str]) -> str | None:
    return paths.get(cls, paths.get("*"))


def _get_value(osim, prop) -> float:
    if prop.size() == 0:  # an optional property left empty (OpenSim then uses a computed default)
        return math.nan
    if prop.getTypeName() == "bool":
        return 1.0 if osim.PropertyHelper.getValueBool(prop) else 0.0
    return float(osim.PropertyHelper.getValueDouble(prop))


def _set_value(osim, prop, value: float, where: str) -> None:
    if prop.getTypeName() == "bool":
        if value not in (0.0, 1.0):
            raise ValueError(f"{where} is a boolean (0 or 1), got {value}")
        osim.PropertyHelper.setValueBool(bool(value), prop)
    else:
        osim.PropertyHelper.setValueDouble(float(value), prop)


# --------------------------------------------------------------------------- public API
def read_muscle_parameters(model) -> MuscleParameters:
    """Musculotendon parameters of every muscle in an OpenSim model.

    Parameters
    ----------
    model : str, os.PathLike, opensim.Model or OsimModel
        The model (not modified).

    Returns
    -------
    MuscleParameters
        One entry per muscle in model order: ``max_isometric_force`` (N),
        ``optimal_fiber_length`` (m), ``tendon_slack_length`` (m), ``pennation_angle_at_optimal``
        (rad), ``max_contraction_velocity`` (optimal fiber lengths per second), ``muscle_class``
        (``"Thelen2003Muscle"`` ...), and ``extras`` with the class-specific constants listed in
        :data:`EXTRA_PARAMETERS` (NaN for muscles whose class lacks the constant; a constant no
        muscle has is left out).

    Raises
    ------
    InputFileError
        The file does not exist or OpenSim cannot read it.
    ModelError
        The model has no muscles.

    References
    ----------
    .. [1] Thelen DG (2003). Adjustment of muscle mechanics model parameters to simulate dynamic
       contractions in older adults. J Biomech Eng 125:70-77.
    .. [2] Millard M, Uchida T, Seth A, Delp SL (2013). Flexing computational muscle: modeling and
       simulation of musculotendon dynamics. J Biomech Eng 135:021005.
    .. [3] De Groote F, Kinney AL, Rao AV, Fregly BJ (2016). Evaluation of direct collocation
       optimal control problem formulations for solving the muscle redundancy problem. Ann Biomed
       Eng 44:2922-2936.
    """
    m, _state, label, _digest = load_model_copy(model)
    return muscle_parameters_of_loaded_model(m, label)


def muscle_parameters_of_loaded_model(m, label: str = "model") -> MuscleParameters:
    """:func:`read_muscle_parameters` of an ``opensim.Model`` the caller already holds, read in place.

    Only getters are called (the model is not modified); this saves the private copy that
    :func:`read_muscle_parameters` makes (~0.05 s for gait2392), for callers that load the model once
    for several stages. ``label`` names the model in error messages.
    """
    osim = import_opensim()
    muscles = model_muscles(m)
    if not muscles:
        raise ModelError(f"{label}: the model has no muscles")
    names, classes = [], []
    base = {k: [] for k in ("fmax", "lopt", "lts", "alpha", "vmax")}
    extras = {k: [] for k in EXTRA_PARAMETERS}
    for mu in muscles:
        names.append(mu.getName())
        cls = mu.getConcreteClassName()
        classes.append(cls)
        base["fmax"].append(mu.getMaxIsometricForce())
        base["lopt"].append(mu.getOptimalFiberLength())
        base["lts"].append(mu.getTendonSlackLength())
        base["alpha"].append(mu.getPennationAngleAtOptimalFiberLength())
        base["vmax"].append(mu.getMaxContractionVelocity())
        for key, (_unit, paths) in EXTRA_PARAMETERS.items():
            path = _property_path(cls, paths)
            prop = _resolve_property(mu, path) if path else None
            extras[key].append(_get_value(osim, prop) if prop is not None else math.nan)
    extras = {k: np.array(v) for k, v in extras.items() if not np.all(np.isnan(v))}
    return MuscleParameters(
        names=tuple(names),
        max_isometric_force=base["fmax"],
        optimal_fiber_length=base["lopt"],
        tendon_slack_length=base["lts"],
        pennation_angle_at_optimal=base["alpha"],
        max_contraction_velocity=base["vmax"],
        muscle_class=tuple(classes),
        extras=extras,
    )


def write_muscle_parameters(model, params: MuscleParameters, out_path) -> Path:
    """Write ``params`` into a copy of ``model`` and save it as an ``.osim`` file.

    Muscles of the model that ``params`` does not name keep their values. For each named muscle
    the five Hill parameters are set, and each entry of ``params.extras`` that is finite and that
    the muscle's class has (:data:`EXTRA_PARAMETERS`). The file is written atomically.

    Parameters
    ----------
    model : str, os.PathLike, opensim.Model or OsimModel
        The model to copy (not modified).
    params : MuscleParameters
        New parameters; every name must be a muscle of the model.
    out_path : str or os.PathLike
        The output ``.osim``. Must not be the input file.

    Returns
    -------
    pathlib.Path
        ``out_path``.

    Raises
    ------
    ChannelError
        ``params`` names muscles the model does not have.
    ValueError
        ``out_path`` is the input model file, or an extra has an unknown name.
    """
    osim = import_opensim()
    if not isinstance(params, MuscleParameters):
        raise TypeError(f"params must be MuscleParameters, got {type(params).__name__}")
    out_path = Path(out_path)
    m, label, src = _opensim_model_of(model)
    if src is not None and out_path.resolve() == src.resolve():
        raise ValueError(f"out_path {out_path} is the input model; write to a new file (inputs are never modified)")
    unknown = sorted(set(params.extras) - set(EXTRA_PARAMETERS))
    if unknown:
        raise ValueError(f"params.extras has unknown parameters {unknown}; known: {sorted(EXTRA_PARAMETERS)}")
    copy = m if src is not None else osim.Model(m)
    try:
        with quiet_opensim(osim):
            copy.initSystem()
    except Exception as exc:
        raise ModelError(f"{label}: OpenSim cannot initialize the model: {opensim_message(exc)}") from None
    by_name = {mu.getName(): mu for mu in model_muscles(copy)}
    missing = [n for n in params.names if n not in by_name]
    if missing:
        raise ChannelError(
            f"{label}: muscles {missing[:10]}{' ...' if len(missing) > 10 else ''} of params are not in the model "
            f"({len(by_name)} muscles)"
        )
    for i, name in enumerate(params.names):
        mu = by_name[name]
        mu.setMaxIsometricForce(float(params.max_isometric_force[i]))
        mu.setOptimalFiberLength(float(params.optimal_fiber_length[i]))
        mu.setTendonSlackLength(float(params.tendon_slack_length[i]))
        mu.setPennationAngleAtOptimalFiberLength(float(params.pennation_angle_at_optimal[i]))
        mu.setMaxContractionVelocity(float(params.max_contraction_velocity[i]))
        cls = mu.getConcreteClassName()
        for key, values in params.extras.items():
            value = float(values[i])
            path = _property_path(cls, EXTRA_PARAMETERS[key][1])
            if not math.isfinite(value) or path is None:
                continue
            prop = _resolve_property(mu, path, writable=True)
            if prop is not None:
                _set_value(osim, prop, value, f"extras[{key!r}] of muscle {name!r}")
    _print_model_atomically(copy, out_path)
    return out_path


def _print_model_atomically(m, out_path: Path) -> None:
    from ..io.atomic import atomic_write

    with tempfile.TemporaryDirectory(prefix="myoforce-osim-") as tmp:
        tmp_file = Path(tmp) / out_path.name
        m.printToXML(str(tmp_file))
        data = tmp_file.read_bytes()
    with atomic_write(out_path, "wb") as fh:
        fh.write(data)
