"""Which coordinates each muscle path spans, coordinate couplers, and path-point switches.

Private helper of :mod:`myoforce.model.geometry`. Everything here is computed once per model from
its topology (bodies, joints, path points, wrap objects, constraints); nothing depends on a pose.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import DataQualityWarning, ModelError

__all__ = ["ModelTopology", "analyze_model"]


@dataclass
class Coupler:
    """``q[dependent] = function(q[independent...])`` (an OpenSim CoordinateCouplerConstraint)."""

    name: str
    dependent: int
    independent: tuple[int, ...]
    function: object  # opensim.Function

    def value(self, osim, q_indep: np.ndarray) -> float:
        return float(self.function.calcValue(osim.Vector.createFromMat(np.asarray(q_indep, dtype=float))))

    def gradient(self, osim, q_indep: np.ndarray, step: float = 1e-7) -> np.ndarray:
        """d q_dependent / d q_independent by central differences (exact for linear functions).

        The step of 1e-7 (rad or m) keeps the truncation error of a smooth spline below ~1e-12 and
        the rounding error near 1e-9, far below the 1e-4 m moment-arm tolerance.
        """
        q = np.asarray(q_indep, dtype=float)
        out = np.empty(q.size)
        for j in range(q.size):
            qp, qm = q.copy(), q.copy()
            qp[j] += step
            qm[j] -= step
            out[j] = (self.value(osim, qp) - self.value(osim, qm)) / (2 * step)
        return out


@dataclass
class Switch:
    """A conditional path point of muscle ``muscle``, active while ``low <= q[coordinate] <= high``."""

    muscle: int
    coordinate: int
    low: float
    high: float


@dataclass
class ModelTopology:
    """Per-model facts the geometry evaluation needs (indices refer to model order)."""

    coordinate_names: tuple[str, ...]
    rotational: np.ndarray          # bool, (n_coordinates,)
    locked: np.ndarray              # bool, (n_coordinates,)
    default_values: np.ndarray      # (n_coordinates,), rad or m
    u_index: np.ndarray             # int, (n_coordinates,): position of each coordinate's speed in U
    muscle_names: tuple[str, ...]
    spans: np.ndarray               # bool, (n_muscles, n_coordinates)
    has_wrap: np.ndarray            # bool, (n_muscles,)
    couplers: list[Coupler]
    switches: list[Switch]
    range_min: np.ndarray           # (n_coordinates,), rad or m
    range_max: np.ndarray
    #: bool, (n_muscles,): OpenSim's ``GeometryPath.addInEquivalentForces`` of this path is the
    #: exact ``-dl/dq`` (no wrapping; only PathPoint/ConditionalPathPoint/MovingPathPoint; every
    #: moving point driven by one coordinate of a CustomJoint/PinJoint/SliderJoint and alone on
    #: its body). See :func:`_equivalent_forces_exact`.
    force_exact: np.ndarray | None = None

    @property
    def dependent(self) -> np.ndarray:
        dep = np.zeros(len(self.coordinate_names), dtype=bool)
        for c in self.couplers:
            dep[c.dependent] = True
        return dep


def _body_of(frame) -> str:
    return frame.findBaseFrame().getName()


def analyze_model(osim, model, state, muscles) -> ModelTopology:
    """Topology of an initialized ``model`` for the given ``muscles`` (opensim.Muscle list)."""
    cs = model.getCoordinateSet()
    coords = [cs.get(i) for i in range(cs.getSize())]
    names = tuple(c.getName() for c in coords)
    index = {n: i for i, n in enumerate(names)}
    rotational = np.array([c.getMotionType() == 1 for c in coords])
    locked = np.array([bool(c.getDefaultLocked()) for c in coords])
    defaults = np.array([c.getDefaultValue() for c in coords])
    u_index = _speed_indices(osim, model, state, coords)

    # joint tree: child body -> (parent body, coordinate indices of the joint)
    parent_of: dict[str, tuple[str, list[int]]] = {}
    js = model.getJointSet()
    for j in range(js.getSize()):
        joint = js.get(j)
        child = _body_of(joint.getChildFrame())
        parent = _body_of(joint.getParentFrame())
        jc = [index[joint.get_coordinates(k).getName()] for k in range(joint.numCoordinates())]
        parent_of[child] = (parent, jc)

    def ancestors(body: str) -> list[str]:
        chain, seen = [body], {body}
        while chain[-1] in parent_of:
            nxt = parent_of[chain[-1]][0]
            if nxt in seen:  # a loop in the joint set: stop rather than spin
                break
            chain.append(nxt)
            seen.add(nxt)
        return chain

    couplers = _couplers(osim, model, index)

    n_m, n_c = len(muscles), len(coords)
    spans = np.zeros((n_m, n_c), dtype=bool)
    has_wrap = np.zeros(n_m, dtype=bool)
    switches: list[Switch] = []
    force_exact = np.zeros(n_m, dtype=bool)
    for i, mu in enumerate(muscles):
        path = osim.GeometryPath.safeDownCast(mu.getPath())
        if path is None:
            raise ModelError(
                f"muscle {mu.getName()!r} has a {mu.getPath().getConcreteClassName()}, not a GeometryPath; "
                "only point-based paths are supported"
            )
        bodies = set()
        point_bodies = []
        pps = path.getPathPointSet()
        for k in range(pps.getSize()):
            pp = pps.get(k)
            point_bodies.append(_body_of(pp.getParentFrame()))
            bodies.add(point_bodies[-1])
            moving = osim.MovingPathPoint.safeDownCast(pp)
            if moving is not None:
                for has, get in (("hasXCoordinate", "getXCoordinate"), ("hasYCoordinate", "getYCoordinate"),
                                 ("hasZCoordinate", "getZCoordinate")):
                    if getattr(moving, has)():
                        spans[i, index[getattr(moving, get)().getName()]] = True
            cond = osim.ConditionalPathPoint.safeDownCast(pp)
            if cond is not None and cond.hasCoordinate():
                ci = index[cond.getCoordinate().getName()]
                spans[i, ci] = True
                switches.append(Switch(i, ci, float(cond.get_range(0)), float(cond.get_range(1))))
        ws = path.getWrapSet()
        has_wrap[i] = ws.getSize() > 0
        force_exact[i] = not has_wrap[i] and _equivalent_forces_exact(osim, pps, point_bodies)
        for k in range(ws.getSize()):
            bodies.add(_body_of(ws.get(k).getWrapObject().getFrame()))
        chains = [ancestors(b) for b in bodies]
        union = set().union(*chains)
        common = set(chains[0]).intersection(*chains[1:]) if chains else set()
        for body in union - common:
            if body in parent_of:
                spans[i, parent_of[body][1]] = True
        for c in couplers:  # a spanned dependent coordinate makes the path depend on its drivers
            if spans[i, c.dependent]:
                spans[i, list(c.independent)] = True
    return ModelTopology(names, rotational, locked, defaults, u_index, tuple(m.getName() for m in muscles),
                         spans, has_wrap, couplers, switches,
                         np.array([c.getRangeMin() for c in coords]), np.array([c.getRangeMax() for c in coords]),
                         force_exact)


#: Path point classes whose ``addInEquivalentForces`` treatment is known (OpenSim 4.6 GeometryPath).
_KNOWN_POINTS = {"PathPoint", "ConditionalPathPoint", "MovingPathPoint"}
#: Joints whose coordinates have q = u (``applyOneMobilityForce`` at the coordinate's Q index is
#: then its generalized force).
_Q_EQUALS_U_JOINTS = {"CustomJoint", "PinJoint", "SliderJoint"}


def _equivalent_forces_exact(osim, pps, bodies) -> bool:
    """Whether OpenSim's unit-tension forces of a wrap-free path are exactly ``-dl/dq``.

    ``GeometryPath::addInEquivalentForces`` applies the tension at both ends of each segment whose
    points lie on different bodies, plus, for a MovingPathPoint, the generalized force
    ``dP/dq . F`` on the coordinate of its *x* location function. Mapped to generalized forces
    (``multiplyBySystemJacobianTranspose``) this is ``-dl/dq`` (virtual work) unless a moving
    point shares its body with another point of the path (that segment is skipped although its
    length changes), or its x/y/z functions depend on different coordinates, or its coordinate's
    joint has q != u. Such paths (none in gait2392 or the Rajagopal models) keep the
    lengthening-speed method. ``bodies``: the base body of each path point, in order.
    """
    for k in range(pps.getSize()):
        pp = pps.get(k)
        if pp.getConcreteClassName() not in _KNOWN_POINTS:
            return False
        moving = osim.MovingPathPoint.safeDownCast(pp)
        if moving is None:
            continue
        if not moving.hasXCoordinate() or bodies.count(bodies[k]) > 1:
            return False
        names = {getattr(moving, get)().getName()
                 for has, get in (("hasXCoordinate", "getXCoordinate"), ("hasYCoordinate", "getYCoordinate"),
                                  ("hasZCoordinate", "getZCoordinate")) if getattr(moving, has)()}
        if len(names) != 1 or moving.getXCoordinate().getJoint().getConcreteClassName() not in _Q_EQUALS_U_JOINTS:
            return False
    return True


def _speed_indices(osim, model, state, coords) -> np.ndarray:
    probe = osim.State(state)
    nu = probe.getNU()
    out = np.empty(len(coords), dtype=int)
    for k, c in enumerate(coords):
        probe.setU(osim.Vector(nu, 0.0))
        c.setSpeedValue(probe, 1.0)
        u = probe.getU().to_numpy()
        hits = np.flatnonzero(u != 0)
        if hits.size != 1:
            raise ModelError(f"cannot locate the generalized speed of coordinate {c.getName()!r} in the state")
        out[k] = hits[0]
    return out


def _couplers(osim, model, index) -> list[Coupler]:
    out = []
    cons = model.getConstraintSet()
    for k in range(cons.getSize()):
        con = cons.get(k)
        enforced = con.get_isEnforced() if hasattr(con, "get_isEnforced") else True
        if not enforced:
            continue
        cc = osim.CoordinateCouplerConstraint.safeDownCast(con)
        if cc is None:
            warnings.warn(
                f"constraint {con.getName()!r} ({con.getConcreteClassName()}) is not a coordinate coupler; "
                "musculotendon geometry ignores it (coordinates are used as given)",
                DataQualityWarning, stacklevel=4,
            )
            continue
        indep_names = cc.getIndependentCoordinateNames()
        indep = tuple(index[indep_names.get(j)] for j in range(indep_names.getSize()))
        out.append(Coupler(cc.getName(), index[cc.getDependentCoordinateName()], indep, cc.getFunction()))
    return out
