"""Inverse dynamics on an OpenSim model: net generalized forces from kinematics and ground reactions.

For every frame the generalized forces ``tau = M(q) qdd + C(q, qd) + G(q) - J^T F_ext`` are computed
by OpenSim's :class:`opensim.InverseDynamicsSolver` (the engine of the InverseDynamicsTool), with
muscles excluded and the ground reactions applied as OpenSim ``ExternalForce`` objects. The
kinematics are those given (or re-differentiated after the optional low-pass); the ground reactions
are low-pass filtered with the same cut-off, and both steps are recorded.

References
----------
Delp SL et al. (2007) OpenSim: open-source software to create and analyze dynamic simulations of
movement. IEEE Trans Biomed Eng 54(11):1940-1950.
Kristianslund E, Krosshaug T, van den Bogert AJ (2012) Effect of low pass filtering on joint moments
from inverse dynamics: implications for injury prevention. J Biomech 45(4):666-671 (same cut-off
for kinematics and forces).
"""

from __future__ import annotations

import re
import tempfile
import warnings
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..backends import import_opensim
from ..data.kinematics import JointMoments, Kinematics
from ..data.timeseries import TimeSeries
from ..data.limits import check_kinematics
from ..data.trial import ProvenanceStep
from ..errors import DataQualityWarning, InputDataError, InputFileError, ModelError
from .external_loads import prepare_external_loads, read_grf_source
from .ik import check_coordinate_ranges, differentiate_coordinates
from .osim import OsimModel, floating_base_coordinates, quiet_opensim, as_model

__all__ = ["inverse_dynamics", "read_kinematics", "floating_base_coordinates", "enforce_coupled_coordinates",
           "independent_generalized_forces", "mobility_order"]

_PATH_VALUE = re.compile(r"^/jointset/[^/]+/([^/]+)/value$")


def read_kinematics(path, model: OsimModel, *, lowpass: float | None = None,
                    missing_coordinates: str = "raise") -> Kinematics:
    """Kinematics from an OpenSim coordinates file (IK ``.mot`` or states ``.sto``).

    Columns named after a model coordinate (or ``/jointset/<joint>/<coordinate>/value``) are
    used; with ``inDegrees=yes`` the Rotational coordinates are converted from degrees, and only they,
    as OpenSim converts them (a coupled coordinate such as the Rajagopal patella angle is read as
    written, in radians; docs/file_formats.md). Speeds and
    accelerations come from :func:`~myoforce.model.ik.differentiate_coordinates`.

    Parameters
    ----------
    missing_coordinates : {"raise", "default"}
        An unlocked, unconstrained model coordinate absent from the file raises
        InputFileError, or (``"default"``) is held at its default value with a warning.

    Raises
    ------
    InputFileError
        If an unlocked model coordinate is missing from the file (``missing_coordinates="raise"``).
    """
    p = Path(path)
    rotational = {c.name for c in model.coordinates if c.motion_type == "rotational"}

    def coordinate_of(label: str) -> str:
        match = _PATH_VALUE.match(label)
        return match.group(1) if match else label

    from ..io.sto import read_sto, read_sto_header

    # the model says which columns are angles (converted from degrees when the file is in degrees)
    labels = read_sto_header(p)["labels"][1:]
    ts = read_sto(p, rotational=[x for x in labels if coordinate_of(x) in rotational])
    labels = [coordinate_of(x) for x in ts.labels]
    ts = ts.with_values(ts.values, labels=labels)
    names = [c.name for c in model.coordinates]
    missing = [c.name for c in model.coordinates if c.name not in labels and not c.locked and not c.constrained]
    if missing and missing_coordinates != "default":
        raise InputFileError(p, f"coordinates of model {model.label!r} missing from the file: {missing} "
                                "(missing_coordinates='default' holds them at their default values)")
    use = [n for n in names if n in labels]
    ts = ts.select(use)
    units = [model.coordinate(n).unit for n in use]
    ts = _with_defaults(TimeSeries(ts.time, ts.values, use, units, frame="opensim", name=p.name), model,
                        str(p))
    step = ProvenanceStep("read_kinematics", {"file": str(p)})
    try:
        return differentiate_coordinates(ts, lowpass=lowpass, provenance=(step,))
    except ValueError as exc:  # not uniformly sampled, a cut-off above Nyquist: a property of the file
        raise InputFileError(p, str(exc)) from None


def independent_generalized_forces(osim_model, moments: TimeSeries, coordinates: TimeSeries):
    """Generalized forces of the independent, unlocked coordinates, as muscles must balance them.

    Inverse dynamics (OpenSim's and ours) reports a generalized force for every coordinate. A
    locked coordinate's (GC5's subtalar and mtp) is carried by the lock, a reaction no actuator
    supplies: it is dropped. A coordinate driven by a CoordinateCouplerConstraint
    ``q_d = s f(q_i)`` (the patella ``knee_angle_*_beta`` of Rajagopal 2015 models) moves only
    with its independent coordinate, so by virtual work its generalized force is added to the
    independent one's with the factor ``s f'(q_i)``: the moment arms of ``computeMomentArm``
    about ``q_i`` include the dependent share likewise (``docs/geometry.md``).

    Parameters
    ----------
    osim_model : opensim.Model
        Initialized.
    moments : TimeSeries
        Channels ``<coordinate>_moment`` / ``<coordinate>_force`` (or the bare names), N*m or N.
    coordinates : TimeSeries
        The coordinates (rad, m) on the same frames, with every independent coordinate of a coupler.

    Returns
    -------
    moments : TimeSeries
        Without the locked and dependent channels; folded onto the independent ones.
    notes : dict
        ``{"locked": [...], "folded": {dependent: independent}}`` (coordinate names).
    """
    from ._geometry_topology import _couplers

    osim = import_opensim()
    cs = osim_model.getCoordinateSet()
    names = [cs.get(i).getName() for i in range(cs.getSize())]
    index = {n: i for i, n in enumerate(names)}
    strip = lambda lab: re.sub(r"_(moment|force)$", "", lab)
    coord_of = {lab: strip(lab) for lab in moments.labels}
    channel = {c: lab for lab, c in coord_of.items()}
    values = np.array(moments.values, dtype=float, copy=True)
    col = {lab: j for j, lab in enumerate(moments.labels)}
    locked, folded = [], {}
    for c in (x for x in coord_of.values() if x in index):
        if cs.get(c).getDefaultLocked():
            locked.append(c)
    cons = osim_model.getConstraintSet()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # other constraint types are warned about by the geometry
        couplers = _couplers(osim, osim_model, index)
    for cp in couplers:
        dep = names[cp.dependent]
        if dep not in channel:
            continue
        if len(cp.independent) != 1:
            raise ModelError(f"coupled coordinate {dep!r} depends on {len(cp.independent)} coordinates; only "
                             "one independent coordinate is supported when folding its generalized force")
        ind = names[cp.independent[0]]
        if ind not in channel:
            raise ModelError(f"generalized force of the coupled coordinate {dep!r} cannot be folded: its "
                             f"independent coordinate {ind!r} has no channel in the moments")
        if ind not in coordinates.labels:
            raise ValueError(f"coordinates lack {ind!r}, the independent coordinate of {dep!r}")
        con = cons.get(cp.name)
        scale = (float(osim.PropertyHelper.getValueDouble(con.getPropertyByName("scale_factor")))
                 if con.hasProperty("scale_factor") else 1.0)
        q = coordinates.channel(ind)
        slope = scale * np.array([cp.gradient(osim, np.array([v]))[0] for v in q])
        values[:, col[channel[ind]]] += slope * values[:, col[channel[dep]]]
        folded[dep] = ind
    drop = {channel[c] for c in locked} | {channel[d] for d in folded}
    keep = [j for j, lab in enumerate(moments.labels) if lab not in drop]
    out = TimeSeries(moments.time, values[:, keep], [moments.labels[j] for j in keep],
                     [moments.units[j] for j in keep], frame=moments.frame, name=moments.name)
    return out, {"locked": locked, "folded": folded}


def _with_defaults(q: TimeSeries, model: OsimModel, where: str) -> TimeSeries:
    """``q`` with every unlocked, unconstrained model coordinate it lacks added at its default
    value (warning), in model order."""
    missing = [c for c in model.coordinates if c.name not in q.labels and not c.locked and not c.constrained]
    if not missing:
        return q
    warnings.warn(f"{where}: coordinates of model {model.label!r} absent from the kinematics are held at their "
                  f"default values: {[c.name for c in missing]}", DataQualityWarning, stacklevel=4)
    names = [c.name for c in model.coordinates if c.name in q.labels or c in missing]
    cols = [q.channel(n) if n in q.labels else np.full(q.n_frames, model.coordinate(n).default_value) for n in names]
    return TimeSeries(q.time, np.column_stack(cols), names, [model.coordinate(n).unit for n in names],
                      frame=q.frame, name=q.name)


def _check_names(kin: Kinematics, model: OsimModel, missing_coordinates: str) -> Kinematics:
    missing = [c.name for c in model.coordinates
               if c.name not in kin.names and not c.locked and not c.constrained]
    if not missing:
        return kin
    if missing_coordinates != "default":
        raise ValueError(f"kinematics lack coordinates of model {model.label!r}: {missing} "
                         f"(they have {', '.join(kin.names[:12])}{', ...' if len(kin.names) > 12 else ''}); "
                         "missing_coordinates='default' holds them at their default values")
    q = _with_defaults(kin.coordinates, model, "kinematics")

    def pad(ts, unit_suffix):
        cols = [ts.channel(n) if n in ts.labels else np.zeros(ts.n_frames) for n in q.labels]
        return TimeSeries(ts.time, np.column_stack(cols), q.labels, [u + unit_suffix for u in q.units],
                          frame=ts.frame, name=ts.name)
    return Kinematics(q, pad(kin.speeds, "/s"), pad(kin.accelerations, "/s^2"), kin.marker_errors,
                      provenance=kin.provenance)


def enforce_coupled_coordinates(model: OsimModel, kin: Kinematics, *, tolerance: float = 1e-3) -> Kinematics:
    """Kinematics whose dependent coordinates (``knee_angle_r_beta`` of Rajagopal models ...) follow
    the model's constraints.

    For each frame the independent coordinates are set and the model assembled (OpenSim's
    ``Model.assemble``); the dependent values so found replace those of ``kin``, and their speeds
    and accelerations are re-derived from them (:func:`differentiate_coordinates`, no filter). A
    warning names the dependent coordinates whose given values were farther than ``tolerance``
    (rad or m) from the constraint.
    """
    dependent = [c.name for c in model.coordinates if c.constrained]
    if not dependent:
        return kin
    osim = import_opensim()
    om = model.fresh(initialize=False)  # initialized once, just below
    with quiet_opensim(osim):
        state = om.initSystem()
    cs = om.getCoordinateSet()
    q = kin.coordinates
    values = np.empty((kin.time.size, len(dependent)))
    # CoordinateCouplerConstraint: dependent = f(independent), evaluated directly
    couplers = {}
    cons = om.getConstraintSet()
    for i in range(cons.getSize()):
        cc = osim.CoordinateCouplerConstraint.safeDownCast(cons.get(i))
        if cc is None or not cc.isEnforced(state):
            continue
        ind = cc.getIndependentCoordinateNames()
        names = [ind.get(k) for k in range(ind.getSize())]
        if cc.getDependentCoordinateName() in dependent and all(n in q.labels for n in names):
            couplers[cc.getDependentCoordinateName()] = (cc.getFunction(), names)
    for k, name in enumerate(dependent):
        if name in couplers:
            func, names = couplers[name]
            x = osim.Vector(len(names), 0.0)
            cols = [q.channel(n) for n in names]
            for i in range(kin.time.size):
                for j, col in enumerate(cols):
                    x.set(j, float(col[i]))
                values[i, k] = func.calcValue(x)
    others = [k for k, name in enumerate(dependent) if name not in couplers]
    if others:  # any other constraint: assemble the model at each frame
        independent = [(cs.get(n), j) for j, n in enumerate(q.labels) if n not in dependent and cs.contains(n)
                       and not cs.get(n).getDefaultLocked()]
        with quiet_opensim(osim):
            for i in range(kin.time.size):
                for c, j in independent:
                    c.setValue(state, float(q.values[i, j]), False)
                om.assemble(state)
                for k in others:
                    values[i, k] = cs.get(dependent[k]).getValue(state)
    off = {}
    for k, name in enumerate(dependent):
        if name in kin.names:
            d = float(np.max(np.abs(kin.coordinates.channel(name) - values[:, k])))
            if d > tolerance:
                off[name] = d
    if off:
        warnings.warn("dependent coordinates in the kinematics disagree with the model's constraints (max "
                      "difference " + ", ".join(f"{n}: {d:.4g}" for n, d in off.items()) +
                      "); inverse dynamics uses the values the constraints give", DataQualityWarning, stacklevel=3)
    units = [model.coordinate(n).unit for n in dependent]
    dep_kin = differentiate_coordinates(TimeSeries(kin.time, values, dependent, units, frame="opensim"))
    names = list(kin.names) + [n for n in dependent if n not in kin.names]

    def merged(ts, dep_ts):
        cols = [dep_ts.channel(n) if n in dependent else ts.channel(n) for n in names]
        unit = [dep_ts.unit(n) if n in dependent else ts.unit(n) for n in names]
        return TimeSeries(ts.time, np.column_stack(cols), names, unit, frame=ts.frame, name=ts.name)
    steps = kin.provenance + (ProvenanceStep("enforce_coupled_coordinates", {"coordinates": dependent,
                                                                             "replaced_max_difference": off}),)
    return Kinematics(merged(kin.coordinates, dep_kin.coordinates), merged(kin.speeds, dep_kin.speeds),
                      merged(kin.accelerations, dep_kin.accelerations), kin.marker_errors, provenance=steps)


def _coerce_kinematics(kinematics, model: OsimModel, lowpass: float | None, missing_coordinates: str) -> Kinematics:
    if missing_coordinates not in ("raise", "default"):
        raise ValueError(f"missing_coordinates must be 'raise' or 'default', got {missing_coordinates!r}")
    if isinstance(kinematics, (str, Path)):
        kin = read_kinematics(kinematics, model, lowpass=lowpass, missing_coordinates=missing_coordinates)
    else:
        kin = _coerce_kinematics_any(kinematics, model, lowpass)
    return _check_names(kin, model, missing_coordinates)


def _coerce_kinematics_any(kinematics, model: OsimModel, lowpass: float | None) -> Kinematics:
    if isinstance(kinematics, Kinematics):
        if lowpass is None:
            return kinematics
        done = [st.parameters.get("cutoff_hz") for st in kinematics.provenance if st.step == "lowpass_coordinates"]
        if done:
            warnings.warn(f"the coordinates were already low-pass filtered at {done} Hz; filtering them again at "
                          f"{lowpass} Hz (pass lowpass=None to keep them)", DataQualityWarning, stacklevel=4)
        return differentiate_coordinates(kinematics.coordinates, lowpass=lowpass,
                                         marker_errors=kinematics.marker_errors,
                                         provenance=kinematics.provenance)
    if isinstance(kinematics, TimeSeries):
        return differentiate_coordinates(kinematics, lowpass=lowpass)
    if isinstance(kinematics, (str, Path)):
        return read_kinematics(kinematics, model, lowpass=lowpass)
    raise TypeError(f"kinematics must be Kinematics, a TimeSeries of coordinates or a path, "
                    f"got {type(kinematics).__name__}")


def _check_spans(kin: Kinematics, t_grf: np.ndarray, grf_name: str) -> Kinematics:
    """Kinematics trimmed to the GRF time span (warning), or an error when they do not overlap."""
    k0, k1 = float(kin.time[0]), float(kin.time[-1])
    g0, g1 = float(t_grf[0]), float(t_grf[-1])
    kin_name = kin.coordinates.name or "kinematics"
    if k1 < g0 or k0 > g1:
        raise InputDataError(f"kinematics {kin_name!r} ({k0:.4g}-{k1:.4g} s) and GRF {grf_name!r} "
                             f"({g0:.4g}-{g1:.4g} s) do not overlap in time")
    tol = 0.5 * float(np.median(np.diff(t_grf))) if t_grf.size > 1 else 0.0
    if k0 < g0 - tol or k1 > g1 + tol:
        keep = (kin.time >= g0 - tol) & (kin.time <= g1 + tol)
        if keep.sum() < 2:
            raise InputDataError(f"kinematics {kin_name!r} ({k0:.4g}-{k1:.4g} s) and GRF {grf_name!r} "
                                 f"({g0:.4g}-{g1:.4g} s) overlap in fewer than 2 frames")
        warnings.warn(f"kinematics span {k0:.4g}-{k1:.4g} s but GRF {grf_name!r} only {g0:.4g}-{g1:.4g} s; "
                      f"inverse dynamics is computed over the overlap ({keep.sum()} of {kin.time.size} frames)",
                      DataQualityWarning, stacklevel=3)

        def cut(ts):
            return None if ts is None else ts.with_values(ts.values[keep], time=ts.time[keep])
        kin = Kinematics(cut(kin.coordinates), cut(kin.speeds), cut(kin.accelerations),
                         cut(kin.marker_errors), provenance=kin.provenance)
    return kin


def mobility_order(om, state, who: str, needs: str) -> tuple[list, int]:
    """Coordinate names in multibody-tree order and the number of mobilities of ``om``; ModelError
    ("<who> has N mobilities but M coordinates; <needs>") unless there is one mobility per coordinate."""
    arr = om.getCoordinateNamesInMultibodyTreeOrder()
    mbt = [arr.getElt(k) for k in range(arr.size())]
    nu = state.getNU()
    if nu != len(mbt):
        raise ModelError(f"{who} has {nu} mobilities but {len(mbt)} coordinates; {needs}")
    return mbt, nu


def inverse_dynamics(model, kinematics, *, grf, external_loads_xml=None, lowpass: float | None = None,
                     filter_grf: bool = True, filter_order: int = 2, assignment: Mapping[str, str | None] | None = None,
                     feet: Mapping[str, Sequence[str]] | None = None, threshold: float = 20.0,
                     lab_to_opensim="auto", exclude_muscles: bool = True,
                     missing_coordinates: str = "raise") -> JointMoments:
    """Net joint moments (and forces) by inverse dynamics with OpenSim.

    Parameters
    ----------
    model : OsimModel or path
    kinematics : Kinematics, TimeSeries of coordinates, or path (.mot/.sto)
        Coordinates in rad/m on the model's coordinate names.
    grf : Trial, path (.c3d, .mot, .sto), GRF TimeSeries, or list of PlateLoad
        Ground reactions. Without ``external_loads_xml`` each plate (C3D platform, or each
        ``<prefix>force_v*`` set of a GRF file) is assigned to a foot automatically
        (:func:`~myoforce.model.external_loads.assign_plates`; override with ``assignment``).
    external_loads_xml : path, optional
        An OpenSim ExternalLoads XML naming the columns of ``grf`` (a GRF table) and the bodies
        they act on; its own ``datafile`` is replaced by ``grf``.
    lowpass : float or None, Hz
        Zero-lag Butterworth cut-off applied to the coordinates (then re-differentiated) and, when
        ``filter_grf``, to the ground-reaction forces and torques (not to the COP).
    filter_grf : bool, default True
        Filter the GRF with the same cut-off as the kinematics.
    filter_order : int, default 2
        Order per pass (effective order ``2 * filter_order``).
    assignment : mapping plate -> body or None, optional
        Override the automatic foot assignment for whole plates.
    feet : mapping side -> bodies, optional
        Foot bodies for the automatic assignment (default ``calcn_*``/``toes_*``).
    threshold : float, N
        Vertical force that defines a plate contact.
    lab_to_opensim : {"auto", "z-up", "y-up"} or ndarray of shape (3, 3)
        Rotation of C3D force-plate data into OpenSim's frame.
    exclude_muscles : bool, default True
        Muscles apply no force (the usual inverse dynamics); other passive forces stay.
    missing_coordinates : {"raise", "default"}
        An unlocked model coordinate absent from the kinematics raises ValueError (InputFileError
        for a file), or (``"default"``) is held at its default value with zero speed and
        acceleration, with a warning (what OpenSim's InverseDynamicsTool does silently).

    Returns
    -------
    JointMoments
        ``moments`` of shape (n_frames, n_coordinates): N*m for rotational and N for translational
        coordinates, on the (possibly trimmed) kinematics frames, CoordinateSet order;
        ``residuals``: the floating-base subset (pelvis forces and moments).

    Raises
    ------
    ValueError
        Kinematics and GRF do not overlap in time.
    PlateAssignmentError
        A plate loaded by both feet at once, or no plate ever loaded.

    Warns
    -----
    DataQualityWarning
        Kinematics longer than the GRF (trimmed), coordinates out of range, contacts far from
        every foot.
    """
    osim = import_opensim()
    m = as_model(model)
    kin = _coerce_kinematics(kinematics, m, lowpass, missing_coordinates)
    check_kinematics(kin)  # the entry check of the stage (docs/robustness.md)
    kin = enforce_coupled_coordinates(m, kin)
    check_coordinate_ranges(m, kin.coordinates)
    kind, data, grf_name = read_grf_source(grf, lab_to_opensim=lab_to_opensim)
    t_grf = data[0].time if kind == "plates" else data.time
    kin = _check_spans(kin, t_grf, grf_name)
    steps = list(kin.provenance)
    if external_loads_xml is not None and kind != "table":
        raise ValueError("external_loads_xml needs grf as a GRF table (.mot/.sto or TimeSeries), "
                         "not force plates")
    if external_loads_xml is not None and Path(external_loads_xml).suffix.lower() != ".xml":
        raise InputFileError(Path(external_loads_xml), "external_loads_xml must be an OpenSim ExternalLoads .xml")

    with tempfile.TemporaryDirectory(prefix="myoforce_id_") as tmp:
        xml_mode = external_loads_xml is not None
        loads = prepare_external_loads(
            m, kin.coordinates, external_loads_xml if xml_mode else data, data if xml_mode else None, Path(tmp),
            lowpass=lowpass if filter_grf else None, filter_order=filter_order, threshold=threshold,
            assignment=assignment, feet=feet, lab_to_opensim=lab_to_opensim, source_name=grf_name)
        steps.append(ProvenanceStep("external_loads", loads.record))
        tau, labels = _solve(osim, m, kin, loads.xml, loads.mot, exclude_muscles)
    if not np.all(np.isfinite(tau)):
        k, j = (int(x) for x in np.argwhere(~np.isfinite(tau))[0])
        raise InputDataError(f"inverse dynamics of kinematics {kin.coordinates.name or 'kinematics'!r} with GRF "
                             f"{grf_name!r} on model {str(m.path or m.name)!r} gave {tau[k, j]!r} for {labels[j]} at "
                             f"t = {float(kin.time[k]):.6g} s; check these inputs near that time")

    units = [m.coordinate(x).unit for x in labels]
    units = ["N" if u == "m" else "N*m" for u in units]
    moments = TimeSeries(kin.time, tau, labels, units, frame="opensim", name="inverse_dynamics")
    base = [x for x in floating_base_coordinates(m) if x in labels]
    residuals = moments.select(base) if base else None
    steps.append(ProvenanceStep("inverse_dynamics", {
        "engine": "opensim.InverseDynamicsSolver", "model": str(m.path), "muscles_excluded": exclude_muscles,
        "lowpass_hz": lowpass, "grf_filtered": loads.record["filter"] is not None}))
    return JointMoments(moments, residuals, provenance=tuple(steps))


def _solve(osim, m: OsimModel, kin: Kinematics, xml: Path, mot: Path, exclude_muscles: bool):
    model = m.fresh(initialize=False)
    if exclude_muscles:
        fs = model.getForceSet()
        for i in range(fs.getSize()):
            f = fs.get(i)
            if osim.Muscle.safeDownCast(f) is not None:
                f.set_appliesForce(False)
    with quiet_opensim(osim):
        loads = osim.ExternalLoads(str(xml), True)
        loads.setDataFileName(str(mot))
        model.addModelComponent(loads)
        state = model.initSystem()
    cs = model.getCoordinateSet()
    names = list(kin.names)
    cols = {n: j for j, n in enumerate(names)}
    coords = [(cs.get(n), cols[n]) for n in names if cs.contains(n)]
    mbt, nu = mobility_order(model, state, f"model {m.label!r}",
                              "inverse dynamics needs one mobility per coordinate (no quaternion joints)")
    out_labels = [c.name for c in m.coordinates]
    q, qd, qdd = kin.coordinates.values, kin.speeds.values, kin.accelerations.values
    acc_col = [cols.get(n) for n in mbt]
    pos_in_out = [out_labels.index(n) for n in mbt]
    tau = np.zeros((kin.time.size, len(out_labels)))
    solver = osim.InverseDynamicsSolver(model)
    udot = osim.Vector(nu, 0.0)
    with quiet_opensim(osim):
        for i, t in enumerate(kin.time):
            state.setTime(float(t))
            for c, j in coords:
                if not c.getLocked(state):
                    c.setValue(state, float(q[i, j]), False)
                    c.setSpeedValue(state, float(qd[i, j]))
            for k, j in enumerate(acc_col):
                udot.set(k, 0.0 if j is None else float(qdd[i, j]))
            gf = solver.solve(state, udot)
            for k in range(nu):
                tau[i, pos_in_out[k]] = gf.get(k)
    return tau, out_labels
