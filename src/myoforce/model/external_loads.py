"""Ground reaction forces as OpenSim external loads.

Force-plate data enter as :class:`PlateLoad` objects (force, centre of pressure and free moment of
one plate, in OpenSim's ground frame), made from the force plates of a Trial
(:func:`plates_from_trial`) or from the triplets of a GRF ``.mot`` file (:func:`plates_from_mot`).
:func:`assign_plates` decides which foot each contact of each plate belongs to, by the horizontal
distance between the centre of pressure and the foot segments of the model moved through the
kinematics; :func:`write_external_loads` writes the data file and the OpenSim ``ExternalLoads``
XML that inverse dynamics reads. :func:`prepare_external_loads` is the whole preparation (an
ExternalLoads XML with its GRF table, or plates assigned to the feet; gaps filled, forces and
torques low-pass filtered), shared by inverse dynamics (:mod:`myoforce.model.id`) and the joint
reactions (:mod:`myoforce.contact`).

Rules (also in docs/model_layer.md):

* A *contact* is a run of samples whose vertical force exceeds ``threshold`` (20 N by default).
* A contact goes to the foot whose segment (heel body origin to toe body origin, in the ground
  plane; for a one-body foot its rearmost to foremost model marker) is nearest to the COP in most
  of its samples. A contact whose COP stays farther than
  ``max_distance`` from every foot is not applied (warning).
* A plate loaded by both feet at once (the nearest foot changes within one contact for more than
  ``switch_fraction`` of it) is refused: :class:`PlateAssignmentError`. The loads of two feet
  cannot be separated from one plate; pass ``assignment=`` to force a choice.
* Outside contacts the applied force and torque are zero.
"""

from __future__ import annotations

import re
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..backends import import_opensim
from ..data.timeseries import TimeSeries
from ..errors import DataQualityWarning, InputDataError, InputFileError, ModelError, PlateAssignmentError
from ..io.atomic import atomic_write
from ..io.sto import write_sto
from ..signal.filters import lowpass as lowpass_filter
from .ik import _uniform_step
from .osim import OsimModel, check_opensim_xml, quiet_opensim, _rotation_matrix

__all__ = [
    "PlateLoad",
    "LoadAssignment",
    "PlateAssignmentError",
    "plates_from_trial",
    "plates_from_mot",
    "read_storage",
    "default_feet",
    "assign_plates",
    "write_external_loads",
    "contact_intervals",
    "external_loads_bodies",
    "check_external_loads_bodies",
    "read_grf_source",
    "fill_grf_gaps",
    "lowpass_plates",
    "lowpass_grf_table",
    "grf_filter_record",
    "PreparedLoads",
    "prepare_external_loads",
    "check_grf_table",
]


@dataclass(frozen=True, eq=False)
class PlateLoad:
    """The load of one force plate on the subject, in OpenSim's ground frame.

    Attributes
    ----------
    name : str
        ``"FP1"`` or the column prefix of a GRF file (``"ground"``, ``"1_ground"``).
    time : ndarray of shape (n_samples,), s
    force : ndarray of shape (n_samples, 3), N
        Applied by the plate on the subject.
    point : ndarray of shape (n_samples, 3), m
        Centre of pressure; NaN where undefined.
    torque : ndarray of shape (n_samples, 3), N*m
        Free moment at the COP (along the vertical); 0 where the COP is undefined.
    corners : ndarray of shape (4, 3) or None, m
        Plate outline in the ground frame, when known.
    """

    name: str
    time: np.ndarray
    force: np.ndarray
    point: np.ndarray
    torque: np.ndarray
    corners: np.ndarray | None = None

    def __post_init__(self):
        n = np.asarray(self.time).shape[0]
        for f in ("force", "point", "torque"):
            a = np.array(getattr(self, f), dtype=float)
            if a.shape != (n, 3):
                raise ValueError(f"PlateLoad {self.name}: {f} must be ({n}, 3), got {a.shape}")
            a.setflags(write=False)
            object.__setattr__(self, f, a)
        t = np.array(self.time, dtype=float)
        t.setflags(write=False)
        object.__setattr__(self, "time", t)


@dataclass(frozen=True)
class LoadAssignment:
    """One contact of one plate applied to one body from ``start`` to ``stop`` (s).

    ``body`` is None for a contact that is not applied; ``distance`` is the median horizontal COP
    distance (m) to the chosen foot; ``source`` is ``"auto"`` or ``"user"``.
    """

    plate: str
    start: float
    stop: float
    body: str | None
    distance: float = float("nan")
    source: str = "auto"


# ----------------------------------------------------------------------------- inputs
def read_storage(path) -> TimeSeries:
    """Read a GRF ``.mot``/``.sto`` file into SI units (:func:`myoforce.io.sto.read_sto`).

    Raises
    ------
    InputFileError
        Besides the reader's checks: a NaN in a force (N) or torque (N*m) column
        (:func:`check_grf_table`). NaN in a point (COP) column is allowed: it is undefined
        where the foot is off the plate.
    """
    from ..io.sto import read_sto

    ts = read_sto(path)
    check_grf_table(ts, path)
    return ts


def check_grf_table(ts: TimeSeries, source, *, from_file: bool = True, allow_nan: bool = False) -> None:
    """Raise unless every force (N) and torque (N*m) sample of a GRF table is a plausible number: a
    force cannot be interpolated across a gap the way a centre of pressure is (docs/robustness.md).

    ``source`` names the file (InputFileError) or, with ``from_file=False``, the series
    (InputDataError). ``allow_nan``: NaN passes (the in-memory data of an ExternalLoads XML, whose
    gaps :func:`fill_grf_gaps` repairs with a warning); infinite and implausible values do not."""
    from ..data.limits import check_values

    cols = [j for j, u in enumerate(ts.units) if u in ("N", "N*m")]
    if cols:
        check_values(np.asarray(ts.values)[:, cols], [ts.labels[j] for j in cols], [ts.units[j] for j in cols],
                     source, time=ts.time, allow_nan=allow_nan, from_file=from_file)


def plates_from_mot(grf, *, threshold: float = 20.0) -> list[PlateLoad]:
    """Plates (force sets) of a GRF table with OpenSim column names.

    Each set of ``<prefix>force_v[xyz]``, ``<prefix>force_p[xyz]`` and ``<prefix>torque_[xyz]``
    columns is one plate named ``<prefix>`` without its trailing ``_`` (``ground_force_vx`` ->
    ``"ground"``, ``1_ground_force_vx`` -> ``"1_ground"``). A missing torque triplet is zero. The
    table is taken to be in OpenSim's ground frame (y up). Where the vertical force is below
    ``threshold`` the COP is set to NaN.

    Parameters
    ----------
    grf : TimeSeries or path
        From :func:`read_storage`.
    """
    if isinstance(grf, TimeSeries):
        ts = grf
        check_grf_table(ts, ts.name or "GRF TimeSeries", from_file=False)
    else:
        ts = read_storage(grf)
    prefixes = []
    for lab in ts.labels:
        m = re.match(r"^(.*)force_v([xyz])$", lab)
        if m and m.group(1) not in prefixes:
            prefixes.append(m.group(1))
    if not prefixes:
        raise InputFileError(ts.name or "GRF", "no '<prefix>force_vx/vy/vz' columns (OpenSim GRF naming)")
    out = []
    for pre in prefixes:
        def trip(stem, required=True):
            labs = [f"{pre}{stem}{a}" for a in "xyz"]
            if not all(x in ts.labels for x in labs):
                if required:
                    raise InputFileError(ts.name or "GRF", f"plate {pre!r}: columns {labs} not all present")
                return np.zeros((ts.n_frames, 3))
            return np.column_stack([ts.channel(x) for x in labs])
        force = trip("force_v")
        point = trip("force_p")
        torque = trip("torque_", required=False)
        off = ~(force[:, 1] > threshold)
        point = point.copy()
        point[off] = np.nan
        out.append(PlateLoad(pre.rstrip("_") or "plate", ts.time, force, point, torque))
    return out


def plates_from_trial(trial, *, lab_to_opensim="auto", threshold: float | None = None) -> list[PlateLoad]:
    """Plates of a Trial (C3D force platforms), rotated into OpenSim's ground frame.

    The free-moment vector at the COP is computed as ``M_c - (COP - c) x F`` (``M_c``: moment
    about the plate's surface centre ``c``), which only has a component along the plate normal
    when the COP is consistent; this avoids any sign convention of a scalar free moment.

    Parameters
    ----------
    lab_to_opensim : {"auto", "z-up", "y-up"} or ndarray of shape (3, 3)
        As for markers (:func:`myoforce.model.osim.markers_to_opensim`); under "auto" the walking
        direction is taken from the trial's markers, so plates and markers of one trial get the
        same rotation.
    threshold : float or None, N
        COP undefined below this vertical force; default the plate's own ``threshold``.
    """
    plates = getattr(trial, "force_plates", None)
    if not plates:
        raise ValueError(f"trial {getattr(trial, 'source', '')!r} has no force plates")
    out = []
    for fp in plates:
        r = _rotation_matrix(fp.force, lab_to_opensim, heading_from=getattr(trial, "markers", None))
        n = fp.force.n_frames
        f = np.asarray(fp.force.values, dtype=float).reshape(n, 3)
        mc = np.asarray(fp.moment.values, dtype=float).reshape(n, 3)
        cop = np.asarray(fp.cop.values, dtype=float).reshape(n, 3)
        arm = cop - fp.center
        free = mc - np.cross(arm, f)
        free[np.isnan(free).any(axis=1)] = 0.0
        force, point, torque = f @ r.T, cop @ r.T, free @ r.T
        thr = fp.threshold if threshold is None else threshold
        point[~(force[:, 1] > thr)] = np.nan
        out.append(PlateLoad(fp.name, fp.force.time, force, point, torque, fp.corners @ r.T))
    return out


# ----------------------------------------------------------------------------- contacts and feet
def contact_intervals(plate: PlateLoad, threshold: float = 20.0, *, min_gap: float = 0.01,
                      min_duration: float = 0.01) -> list[tuple[int, int]]:
    """Index ranges ``[i0, i1)`` where the vertical force exceeds ``threshold`` (N).

    Runs separated by less than ``min_gap`` s are merged (force noise around the threshold at a
    foot off), then runs shorter than ``min_duration`` s are dropped (single-sample spikes).
    """
    on = np.asarray(plate.force[:, 1] > threshold, dtype=np.int8)
    edges = np.diff(np.concatenate([[0], on, [0]]))
    runs = [list(r) for r in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1))]
    t = plate.time
    merged: list[list[int]] = []
    for r in runs:
        if merged and t[r[0]] - t[merged[-1][1] - 1] < min_gap:
            merged[-1][1] = r[1]
        else:
            merged.append(r)
    return [(int(i0), int(i1)) for i0, i1 in merged if t[i1 - 1] - t[i0] >= min_duration]


def default_feet(model: OsimModel) -> dict[str, tuple[str, ...]]:
    """Foot bodies of a model: side -> (body the load is applied to, bodies spanning the foot).

    ``calcn_r``/``toes_r`` (gait2392, Rajagopal, gait10dof18musc) or ``foot_r`` (and the same for
    ``_l``). Raises ModelError when no foot is found.
    """
    names = set(model.body_names)
    feet = {}
    for side in ("r", "l"):
        for combo in ((f"calcn_{side}", f"toes_{side}"), (f"foot_{side}", f"toes_{side}"), (f"foot_{side}",),
                      (f"calcn_{side}",)):
            if all(b in names for b in combo):
                feet[side] = combo
                break
    if not feet:
        raise ModelError(f"model {model.name!r} has no foot bodies (calcn_r/l, foot_r/l); pass feet= "
                         f"explicitly (bodies: {', '.join(model.body_names)})")
    return feet


def _heel_toe_stations(osim, om, state, body) -> tuple[object, object] | None:
    """For a one-body foot: the body-frame positions of its rearmost and foremost model markers
    (along the body's x axis, anterior in OpenSim's convention), or None with fewer than 2 markers."""
    ms = om.getMarkerSet()
    pts = []
    for k in range(ms.getSize()):
        mk = ms.get(k)
        if mk.getParentFrame().findBaseFrame().getName() != body.getName():
            continue
        loc = mk.findLocationInFrame(state, body)
        pts.append((loc.get(0), loc.get(1), loc.get(2)))
    if len(pts) < 2:
        return None
    pts.sort(key=lambda p: p[0])
    heel, toe = pts[0], pts[-1]
    if toe[0] - heel[0] < 0.05:  # markers not spread along the foot: keep the body origin
        return None
    return osim.Vec3(*heel), osim.Vec3(*toe)


def foot_segments(model: OsimModel, coordinates: TimeSeries,
                  feet: Mapping[str, Sequence[str]]) -> dict[str, np.ndarray]:
    """Ground positions (n_frames, 2, 3), m, of the two ends of each foot.

    The ends are the origins of the first and last body of the foot (heel body, toe body). A foot
    of a single body (``foot_r`` of the example model) would give a single point, its origin at
    the ankle, far from a forefoot centre of pressure (toe walking); its segment then spans its
    rearmost and foremost model markers (along the body's x axis) when it has markers at least
    5 cm apart.
    """
    osim = import_opensim()
    om = model.fresh(initialize=False)  # initialized once, just below
    with quiet_opensim(osim):
        state = om.initSystem()
    cs = om.getCoordinateSet()
    idx = [(cs.get(name), j) for j, name in enumerate(coordinates.labels) if cs.contains(name)]
    zero = osim.Vec3(0.0, 0.0, 0.0)
    ends = {}
    for side, b in feet.items():
        first, last = om.getBodySet().get(b[0]), om.getBodySet().get(b[-1])
        stations = _heel_toe_stations(osim, om, state, first) if b[0] == b[-1] else None
        ends[side] = (first, stations[0], last, stations[1]) if stations else (first, zero, last, zero)
    out = {side: np.empty((coordinates.n_frames, 2, 3)) for side in feet}
    for i in range(coordinates.n_frames):
        for c, j in idx:
            c.setValue(state, float(coordinates.values[i, j]), False)
        om.realizePosition(state)
        for side, (a, sa, b, sb) in ends.items():
            pa, pb = a.findStationLocationInGround(state, sa), b.findStationLocationInGround(state, sb)
            out[side][i, 0] = [pa.get(0), pa.get(1), pa.get(2)]
            out[side][i, 1] = [pb.get(0), pb.get(1), pb.get(2)]
    return out


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Horizontal (x-z plane of ground) distance from points p to segments ab; all (n, 3)."""
    p2, a2, b2 = p[:, [0, 2]], a[:, [0, 2]], b[:, [0, 2]]
    ab = b2 - a2
    den = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12)
    s = np.clip(np.einsum("ij,ij->i", p2 - a2, ab) / den, 0.0, 1.0)
    return np.linalg.norm(p2 - (a2 + s[:, None] * ab), axis=1)


def assign_plates(model: OsimModel, coordinates: TimeSeries, plates: Sequence[PlateLoad], *,
                  feet: Mapping[str, Sequence[str]] | None = None, threshold: float = 20.0,
                  max_distance: float = 0.15, switch_fraction: float = 0.1,
                  assignment: Mapping[str, str | None] | None = None) -> list[LoadAssignment]:
    """Assign each contact of each plate to a foot by COP proximity.

    Parameters
    ----------
    model : OsimModel
    coordinates : TimeSeries
        Model coordinates (rad, m) over the trial, to place the feet.
    plates : sequence of PlateLoad
    feet : mapping side -> (apply body, ..., toe body), optional
        Default :func:`default_feet`.
    threshold : float, N
        Vertical force that defines a contact.
    max_distance : float, m
        A contact whose median COP distance to the nearest foot exceeds this is not applied.
    switch_fraction : float
        A contact in which the nearest foot differs from the majority foot in more than this
        fraction of samples is a plate loaded by both feet (refused).
    assignment : mapping plate name -> body name or None, optional
        User override for whole plates (``None``: do not apply that plate). Overridden plates are
        not checked.

    Returns
    -------
    list of LoadAssignment
        One per contact that overlaps the kinematics time span.

    Raises
    ------
    PlateAssignmentError
        A plate loaded by both feet at once, or no plate loaded at all.
    """
    feet = dict(feet) if feet is not None else default_feet(model)
    assignment = dict(assignment or {})
    unknown = sorted(set(assignment) - {p.name for p in plates})
    if unknown:
        raise ValueError(f"assignment names plates {unknown} that do not exist "
                         f"(plates: {[p.name for p in plates]})")
    bodies = set(model.body_names)
    for plate, body in assignment.items():
        if body is not None and body not in bodies:
            raise ModelError(f"assignment: plate {plate!r} -> body {body!r}, which model {model.name!r} lacks")
    t0, t1 = float(coordinates.time[0]), float(coordinates.time[-1])
    segments = None
    out: list[LoadAssignment] = []
    loaded_any = False
    for plate in plates:
        for i0, i1 in contact_intervals(plate, threshold):
            loaded_any = True
            ts, te = float(plate.time[i0]), float(plate.time[i1 - 1])
            if te < t0 or ts > t1:
                continue  # outside the motion
            if plate.name in assignment:
                out.append(LoadAssignment(plate.name, ts, te, assignment[plate.name], source="user"))
                continue
            if segments is None:
                segments = foot_segments(model, coordinates, feet)
            sel = np.arange(i0, i1)
            sel = sel[(plate.time[sel] >= t0) & (plate.time[sel] <= t1) & np.isfinite(plate.point[sel]).all(axis=1)]
            if sel.size == 0:
                continue
            tt = plate.time[sel]
            dist = {}
            for side, seg in segments.items():
                a = np.column_stack([np.interp(tt, coordinates.time, seg[:, 0, k]) for k in range(3)])
                b = np.column_stack([np.interp(tt, coordinates.time, seg[:, 1, k]) for k in range(3)])
                dist[side] = _segment_distance(plate.point[sel], a, b)
            sides = list(dist)
            d = np.vstack([dist[s] for s in sides])
            nearest = np.argmin(d, axis=0)
            major = int(np.bincount(nearest, minlength=len(sides)).argmax())
            med = float(np.median(d[major]))
            other = float(np.mean(nearest != major))
            body = feet[sides[major]][0]
            if other > switch_fraction:
                raise PlateAssignmentError(
                    f"plate {plate.name!r} is loaded by both feet between {ts:.3f} and {te:.3f} s: the "
                    f"centre of pressure is nearest to foot {sides[major]!r} in {100 * (1 - other):.0f} % "
                    f"of the contact and to another foot in {100 * other:.0f} %. One plate cannot separate "
                    "two feet; drop this plate or pass assignment={plate: body}")
            if med > max_distance:
                warnings.warn(
                    f"plate {plate.name!r} contact {ts:.3f}-{te:.3f} s: the centre of pressure is "
                    f"{med:.3f} m (median) from the nearest foot {sides[major]!r} (limit {max_distance} m); "
                    "this contact is not applied", DataQualityWarning, stacklevel=2)
                out.append(LoadAssignment(plate.name, ts, te, None, med))
                continue
            out.append(LoadAssignment(plate.name, ts, te, body, med))
    if not loaded_any:
        raise PlateAssignmentError(
            f"no force plate is ever loaded above {threshold} N (plates {[p.name for p in plates]}); "
            "check the plate data or the threshold")
    if not any(a.body for a in out):
        warnings.warn(f"no plate contact is applied during the motion {t0:.3f}-{t1:.3f} s",
                      DataQualityWarning, stacklevel=2)
    return out


# ----------------------------------------------------------------------------- writing
def _fill_points(point: np.ndarray) -> np.ndarray:
    """COP with NaN gaps filled linearly between defined samples, held at the ends (0 when never defined)."""
    p = np.array(point, dtype=float)
    ok = np.isfinite(p).all(axis=1)
    if not ok.any():
        return np.zeros_like(p)
    idx = np.arange(len(p))
    for k in range(3):
        p[:, k] = np.interp(idx, idx[ok], p[ok, k])
    return p


def applied_loads(plates: Sequence[PlateLoad], assignments: Sequence[LoadAssignment],
                  threshold: float = 20.0) -> tuple[np.ndarray, dict[tuple[str, str], dict[str, np.ndarray]]]:
    """Per (plate, body) pair: force, point, torque (n_samples, 3) with zeros outside its contacts."""
    by_name = {p.name: p for p in plates}
    time = plates[0].time
    for p in plates[1:]:
        if p.time.shape != time.shape or not np.allclose(p.time, time, atol=1e-9):
            raise ValueError("all plates must share one time axis")
    out: dict[tuple[str, str], dict[str, np.ndarray]] = {}
    for a in assignments:
        if a.body is None:
            continue
        p = by_name[a.plate]
        key = (a.plate, a.body)
        if key not in out:
            out[key] = {"force": np.zeros_like(p.force), "torque": np.zeros_like(p.torque),
                        "mask": np.zeros(len(time), dtype=bool)}
        mask = (time >= a.start - 1e-9) & (time <= a.stop + 1e-9)
        if a.source == "user":
            mask &= p.force[:, 1] > threshold
        out[key]["mask"] |= mask
    for (plate, body), d in out.items():
        p = by_name[plate]
        m = d.pop("mask")
        d["force"][m] = p.force[m]
        d["torque"][m] = p.torque[m]
        pt = np.where(m[:, None], p.point, np.nan)
        d["point"] = _fill_points(pt)
    return time, out


def write_external_loads(folder, time: np.ndarray, loads: Mapping[tuple[str, str], Mapping[str, np.ndarray]],
                         *, stem: str = "external_loads") -> tuple[Path, Path]:
    """Write ``<stem>.mot`` (data) and ``<stem>.xml`` (OpenSim ExternalLoads) in ``folder``.

    One ExternalForce per (plate, body) pair, force and point expressed in ground, columns
    ``<plate>_<body>_force_v[xyz]``, ``..._force_p[xyz]`` (m), ``..._torque_[xyz]`` (N*m).
    """
    folder = Path(folder)
    cols, data = [], [np.asarray(time, dtype=float)[:, None]]
    forces = []
    for (plate, body), d in loads.items():
        pre = f"{plate}_{body}_"
        cols += [f"{pre}force_v{a}" for a in "xyz"] + [f"{pre}force_p{a}" for a in "xyz"] + \
                [f"{pre}torque_{a}" for a in "xyz"]
        data += [d["force"], d["point"], d["torque"]]
        forces.append((f"{plate}_on_{body}", body, pre))
    table = np.hstack(data)
    mot = folder / f"{stem}.mot"
    with atomic_write(mot) as fh:
        fh.write(f"{stem}\nversion=1\nnRows={table.shape[0]}\nnColumns={table.shape[1]}\ninDegrees=no\n")
        fh.write("units=s\t" + "\t".join("N" if "_force_v" in c else "m" if "_force_p" in c else "N*m"
                                         for c in cols) + "\n")
        fh.write("endheader\n")
        fh.write("time\t" + "\t".join(cols) + "\n")
        for row in table:
            fh.write("\t".join(repr(float(x)) for x in row) + "\n")
    root = ET.Element("OpenSimDocument", Version="40000")
    el = ET.SubElement(root, "ExternalLoads", name=stem)
    objs = ET.SubElement(el, "objects")
    for name, body, pre in forces:
        ef = ET.SubElement(objs, "ExternalForce", name=name)
        for tag, text in (("applied_to_body", body), ("force_expressed_in_body", "ground"),
                          ("point_expressed_in_body", "ground"), ("force_identifier", f"{pre}force_v"),
                          ("point_identifier", f"{pre}force_p"), ("torque_identifier", f"{pre}torque_"),
                          ("data_source_name", "Unassigned")):
            ET.SubElement(ef, tag).text = text
    ET.SubElement(el, "groups")
    ET.SubElement(el, "datafile").text = mot.name
    xml = folder / f"{stem}.xml"
    with atomic_write(xml) as fh:
        fh.write(ET.tostring(root, encoding="unicode"))
    return xml, mot


def external_loads_bodies(xml_path) -> list[tuple[str, str, str]]:
    """(name, applied_to_body, force_identifier) of each ExternalForce of an ExternalLoads XML."""
    p = check_opensim_xml(xml_path, "ExternalLoads XML")
    try:
        root = ET.parse(p).getroot()
    except (ET.ParseError, OSError) as exc:  # pragma: no cover - checked just above
        raise InputFileError(p, f"cannot read ExternalLoads XML: {exc}") from None
    out = []
    for ef in root.iter("ExternalForce"):
        out.append((ef.get("name", ""), (ef.findtext("applied_to_body") or "").strip(),
                    (ef.findtext("force_identifier") or "").strip()))
    if not out:
        raise InputFileError(p, "no ExternalForce in this file (expected an OpenSim ExternalLoads XML)")
    return out


def check_external_loads_bodies(xml, model: OsimModel) -> list[tuple[str, str, str]]:
    """The ExternalForces of an ExternalLoads XML as (name, body, force identifier), after checking
    that ``model`` has every body they act on.

    Raises
    ------
    ModelError
        An ExternalForce acts on a body the model lacks.
    """
    forces = external_loads_bodies(xml)
    bodies = set(model.body_names)
    bad = [(n, b) for n, b, _ in forces if b not in bodies]
    if bad:
        raise ModelError(f"{xml}: ExternalForce(s) applied to bodies that model {model.label!r} lacks: {bad}")
    return forces


def _is_point(label: str) -> bool:
    return re.search(r"_p[xyz]$", label) is not None


def fill_grf_gaps(values: np.ndarray, labels: Sequence[str], name: str) -> np.ndarray:
    """NaN samples of a GRF table: points (``*_p[xyz]``) interpolated linearly across gaps (held at
    the ends), every other column (forces, torques) set to 0, in place; a DataQualityWarning names the
    columns. Returns ``values``."""
    bad = np.flatnonzero(np.isnan(values).any(axis=0))
    if bad.size == 0:
        return values
    idx = np.arange(values.shape[0])
    for j in bad:
        col = values[:, j]
        ok = np.isfinite(col)
        if _is_point(labels[j]) and ok.any():
            values[:, j] = np.interp(idx, idx[ok], col[ok])
        else:
            values[~ok, j] = 0.0
    warnings.warn(f"GRF {name!r}: NaN samples in {[labels[j] for j in bad]}; forces/torques set to 0 and points "
                  "interpolated across the gaps", DataQualityWarning, stacklevel=3)
    return values


def _grf_lowpass(values: np.ndarray, dt: float, cutoff: float, order: int) -> np.ndarray:
    """The ground-reaction filter: zero-lag Butterworth (designed ``order``, forward-backward), edges
    padded over three cutoff periods, the model layer's rule (:func:`myoforce.signal.lowpass`)."""
    return lowpass_filter(values, cutoff, 1.0 / dt, order=order, padding="cutoff_periods")


def lowpass_grf_table(values: np.ndarray, labels: Sequence[str], dt: float, cutoff: float, order: int) -> np.ndarray:
    """``values`` (n_frames, n_columns) of a GRF table with every column but the points (``*_p[xyz]``)
    low-pass filtered (``dt`` s, ``cutoff`` Hz, designed ``order`` per pass), in place; returned."""
    cols = [j for j, lab in enumerate(labels) if not _is_point(lab)]
    values[:, cols] = _grf_lowpass(values[:, cols], dt, cutoff, order)
    return values


def lowpass_plates(plates: Sequence[PlateLoad], dt: float, cutoff: float, order: int) -> list[PlateLoad]:
    """New PlateLoads with force and torque low-pass filtered (not the centre of pressure)."""
    return [PlateLoad(p.name, p.time, _grf_lowpass(p.force, dt, cutoff, order),
                      p.point, _grf_lowpass(p.torque, dt, cutoff, order), p.corners)
            for p in plates]


def grf_filter_record(cutoff: float, order: int) -> dict:
    """Provenance record of the ground-reaction low-pass filter."""
    return {"filter": "butterworth", "order_per_pass": order, "passes": 2, "cutoff_hz": float(cutoff),
            "applied_to": "force and torque (not COP)"}


@dataclass(frozen=True)
class PreparedLoads:
    """What to add to a model: an ExternalLoads XML and its data file (None: no loads).

    Attributes
    ----------
    xml, mot : Path or None
        The ExternalLoads XML and the GRF data file OpenSim reads with it.
    span : (float, float) or None, s
        Time span of the data.
    record : dict
        Provenance: ``mode`` ("none", "xml", "automatic"), the source, assignments or forces, filter.
    """

    xml: Path | None
    mot: Path | None
    span: tuple[float, float] | None
    record: dict


def _xml_datafile(xml: Path) -> Path:
    xml = check_opensim_xml(xml, "ExternalLoads XML")
    try:
        root = ET.parse(xml).getroot()
    except (ET.ParseError, OSError) as exc:  # pragma: no cover - checked just above
        raise InputFileError(xml, f"cannot read ExternalLoads XML: {exc}") from None
    text = (root.findtext(".//ExternalLoads/datafile") or "").strip()
    if not text:
        raise InputFileError(xml, "the ExternalLoads XML names no <datafile>; pass grf= (the GRF .mot)")
    p = Path(text)
    return p if p.is_absolute() else xml.parent / p


def _grf_table(grf) -> tuple[TimeSeries, str]:
    if isinstance(grf, TimeSeries):
        return grf, _checked_table(grf, allow_nan=True)  # its NaN gaps: fill_grf_gaps (warned)
    if not isinstance(grf, (str, Path)):
        raise TypeError(f"the GRF of an ExternalLoads XML must be a GRF table (.mot/.sto path or TimeSeries), "
                        f"got {type(grf).__name__}")
    p = Path(grf)
    if not p.exists() and not p.is_symlink():  # other kinds of file: the reader's guard names them
        raise InputFileError(p, "GRF file not found")
    return read_storage(p), str(p)


def _checked_table(ts: TimeSeries, *, allow_nan: bool = False) -> str:
    """The name of an in-memory GRF table after the checks a GRF file gets from :func:`read_storage`
    (time grid, no NaN force or torque unless ``allow_nan``; InputDataError naming the series)."""
    from ..data.limits import check_time_grid

    name = ts.name or "GRF TimeSeries"
    check_time_grid(ts.time, name, from_file=False)
    check_grf_table(ts, name, from_file=False, allow_nan=allow_nan)
    return name


def _grf_step(time: np.ndarray, name: str, cutoff: float) -> float:
    """The sampling step of GRF data that are low-pass filtered at ``cutoff`` Hz; InputDataError
    naming ``name`` unless uniformly sampled with the cutoff below the Nyquist frequency."""
    try:
        dt = _uniform_step(time)
    except ValueError as exc:
        raise InputDataError(f"GRF {name!r}: {exc}") from None
    if not 0 < float(cutoff) < 0.5 / dt:
        raise InputDataError(f"GRF {name!r} is sampled at {1 / dt:.6g} Hz: the lowpass cut-off {cutoff} Hz "
                             f"must be below its Nyquist frequency {0.5 / dt:.6g} Hz")
    return dt


def read_grf_source(source, *, lab_to_opensim="auto", parameter: str = "grf"):
    """A ground-reaction source as force plates or as a GRF table.

    Parameters
    ----------
    source : Trial, list of PlateLoad, TimeSeries or path (.c3d, .mot, .sto)
    lab_to_opensim : {"auto", "z-up", "y-up"} or ndarray of shape (3, 3)
        Rotation of C3D force plates into OpenSim's frame.
    parameter : str
        The caller's name of ``source``, for messages.

    Returns
    -------
    ("plates", list of PlateLoad, name) or ("table", TimeSeries, name)

    Raises
    ------
    InputFileError
        A missing file or one of another kind.
    TypeError
        Another type.
    """
    from ..data.trial import Trial

    if isinstance(source, Trial):
        return "plates", plates_from_trial(source, lab_to_opensim=lab_to_opensim), source.source or "Trial"
    if isinstance(source, (list, tuple)) and source and all(isinstance(p, PlateLoad) for p in source):
        return "plates", list(source), "PlateLoad list"
    if isinstance(source, TimeSeries):
        return "table", source, _checked_table(source)
    if isinstance(source, (str, Path)):
        p = Path(source)
        if not p.exists() and not p.is_symlink():  # other kinds of file: the reader's guard names them
            raise InputFileError(p, "GRF file not found")
        suffix = p.suffix.lower()
        if suffix == ".c3d":
            from ..io.c3d import read_c3d

            return "plates", plates_from_trial(read_c3d(p), lab_to_opensim=lab_to_opensim), str(p)
        if suffix in (".mot", ".sto"):
            return "table", read_storage(p), str(p)
        raise InputFileError(p, f"{parameter} must be a GRF .mot/.sto or .c3d file (or an ExternalLoads .xml "
                                f"with its GRF), got suffix {p.suffix!r}")
    raise TypeError(f"{parameter} must be a Trial, a list of PlateLoad, a GRF TimeSeries or a .c3d/.mot/.sto path "
                    f"(or an ExternalLoads .xml with its GRF); got {type(source).__name__}")


def _no_contact_message(m: OsimModel, assignments, feet) -> str:
    """Why no plate contact reached a foot, and what to do about it."""
    far = [a for a in assignments if a.body is None and a.source == "auto" and np.isfinite(a.distance)]
    parts = [f"no ground reaction is applied to model {m.label!r} (no contact assigned to a foot"
             f"{'' if feet is None else f' of feet={dict(feet)}'})"]
    if far:
        parts.append("contacts whose centre of pressure is too far (median, limit 0.15 m) from every foot: "
                     + ", ".join(f"{a.plate} {a.start:.3f}-{a.stop:.3f} s at {a.distance:.3f} m" for a in far))
    elif not assignments:
        parts.append("no plate contact overlaps the kinematics time span")
    parts.append("check that markers and plates share one lab_to_opensim rotation, that feet= names the "
                 "bodies under the plates and, for a planar model, that the trial was moved onto its sagittal "
                 "plane (markers and force plates with one rigid transform: "
                 "myoforce.model.planar_frame.to_sagittal_plane, applied by the pipeline from the model's "
                 "profile, docs/model_profile.md); or pass assignment={plate: body}")
    return "; ".join(parts)


def prepare_external_loads(model: OsimModel, coordinates: TimeSeries, external_loads, grf, folder, *,
                           lowpass: float | None = None, threshold: float = 20.0,
                           assignment: Mapping[str, str | None] | None = None,
                           feet: Mapping[str, Sequence[str]] | None = None, lab_to_opensim="auto",
                           filter_order: int = 2, source_name: str | None = None) -> PreparedLoads:
    """The external loads of a motion as OpenSim reads them: an ExternalLoads XML and its data file.

    Two modes. **XML**: ``external_loads`` is an OpenSim ExternalLoads ``.xml``; its data are
    ``grf`` (a GRF table, ``.mot``/``.sto`` path or TimeSeries; default the XML's ``datafile``),
    NaN gaps filled (:func:`fill_grf_gaps`), forces and torques low-pass filtered, written as
    ``folder/grf.mot``; the XML's bodies must be the model's. **Automatic**: ``external_loads`` is
    the ground-reaction source (a Trial, a list of PlateLoad, a GRF TimeSeries or a
    ``.mot``/``.sto``/``.c3d`` path; ``grf`` must be None); each plate contact is assigned to a foot
    (:func:`assign_plates`), forces and torques filtered (:func:`lowpass_plates`) and the applied
    loads written to ``folder`` (:func:`write_external_loads`).

    Parameters
    ----------
    model : OsimModel
    coordinates : TimeSeries
        The motion (rad/m), for the foot assignment.
    external_loads : path, TimeSeries, Trial, list of PlateLoad or None
        None: no loads (``grf`` must be None too).
    grf : path, TimeSeries or None
        The data of an ExternalLoads XML.
    folder : path
        Where the files are written.
    lowpass : float or None, Hz
        Cutoff of the zero-lag Butterworth on forces and torques (not on the COP); None: unfiltered.
    threshold : float, N
        Vertical force that defines a plate contact.
    assignment, feet
        As for :func:`assign_plates`.
    lab_to_opensim : {"auto", "z-up", "y-up"} or ndarray of shape (3, 3)
        Rotation of C3D force plates into OpenSim's frame.
    filter_order : int, default 2
        Designed order per pass (effective order ``2 * filter_order``).
    source_name : str, optional
        How the record names the GRF source (default: the path, or the TimeSeries' name).

    Returns
    -------
    PreparedLoads

    Raises
    ------
    ValueError
        ``grf`` without an ExternalLoads XML, or the reverse misuse.
    InputFileError
        A missing or unreadable file.
    ModelError
        XML forces on bodies the model lacks, or no contact assigned to a foot.
    PlateAssignmentError
        A plate loaded by both feet at once.
    """
    folder = Path(folder)
    if external_loads is None:
        if grf is not None:
            raise ValueError("grf= is the data file of an ExternalLoads XML; pass external_loads= too "
                             "(the XML, or the GRF source itself for automatic foot assignment)")
        return PreparedLoads(None, None, None, {"mode": "none"})
    if isinstance(external_loads, (str, Path)) and Path(external_loads).suffix.lower() == ".xml":
        xml = Path(external_loads)
        if not xml.exists() and not xml.is_symlink():  # other kinds of file: check_opensim_xml names them
            raise InputFileError(xml, "ExternalLoads XML not found")
        forces = check_external_loads_bodies(xml, model)
        table, name = _grf_table(grf if grf is not None else _xml_datafile(xml))
        name = source_name or name
        values = fill_grf_gaps(np.array(table.values, dtype=float), table.labels, name)
        if lowpass is not None:
            values = lowpass_grf_table(values, table.labels, _grf_step(table.time, name, lowpass), lowpass,
                                       filter_order)
        mot = folder / "grf.mot"
        write_sto(mot, table.with_values(values))  # SI, as read; OpenSim's Storage reads it
        record = {"mode": "xml", "external_loads_xml": str(xml), "grf": name,
                  "forces": [{"name": n, "body": b, "force": f} for n, b, f in forces]}
        span = (float(table.time[0]), float(table.time[-1]))
    else:
        if grf is not None:
            raise ValueError("grf= is only used with an ExternalLoads XML in external_loads=")
        kind, data, name = read_grf_source(external_loads, lab_to_opensim=lab_to_opensim, parameter="external_loads")
        plates = plates_from_mot(data, threshold=threshold) if kind == "table" else data
        name = source_name or name
        assignments = assign_plates(model, coordinates, plates, feet=feet, threshold=threshold,
                                    assignment=assignment)
        if lowpass is not None:
            plates = lowpass_plates(plates, _grf_step(plates[0].time, name, lowpass), lowpass, filter_order)
        time, loads = applied_loads(plates, assignments, threshold)
        if not loads:
            raise ModelError(_no_contact_message(model, assignments, feet))
        xml, mot = write_external_loads(folder, time, loads)
        record = {"mode": "automatic", "grf": name, "assignments": [a.__dict__ for a in assignments]}
        span = (float(time[0]), float(time[-1]))
    record["filter"] = None if lowpass is None else grf_filter_record(lowpass, filter_order)
    return PreparedLoads(xml, mot, span, record)
