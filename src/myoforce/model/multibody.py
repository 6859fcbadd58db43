"""The multibody definition of an OpenSim model as plain arrays: bodies, joints, coordinates, points.

A :class:`MultibodyDefinition` holds what a skeletal model is made of (masses, centres of mass,
inertias, joint frames, the spatial transforms of CustomJoints with their functions of the
coordinates, markers) and nothing that needs OpenSim to evaluate. It is read from an OpenSim model
here, in the process that holds OpenSim, and pickled to the CasADi worker, where
:mod:`myoforce.optimal_control.skeletal` turns it into differentiable functions (docs/decisions.md:
OpenSim and CasADi cannot share a process).

Supported: PinJoint, SliderJoint, PlanarJoint, WeldJoint and CustomJoint; transform-axis functions
Constant, LinearFunction, SimmSpline, PolynomialFunction and MultiplierFunction of those, each of at
most one coordinate. Anything else raises :class:`~myoforce.errors.ModelError` naming the joint and
the function. Kinematic constraints are not supported (ModelError); locked coordinates stay
generalized coordinates (the caller holds them).

The SimmSpline coefficients are computed here with the same cubic spline that OpenSim's
``SimmSpline`` uses (Forsythe, Malcolm & Moler 1977, "spline": end conditions that match the third
derivatives of the cubics through the first and last four points; linear extrapolation with the end
slopes), so the transforms equal OpenSim's exactly, not a refit.

References
----------
Forsythe GE, Malcolm MA, Moler CB. Computer Methods for Mathematical Computations. Prentice-Hall,
1977 (subroutines SPLINE and SEVAL).
Seth A et al. OpenSim: simulating musculoskeletal dynamics and neuromuscular control to study human
and animal movement. PLoS Comput Biol 14:e1006223, 2018 (CustomJoint spatial transforms).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..backends import import_opensim
from ..errors import ModelError
from .osim import OsimModel, as_model, quiet_opensim

__all__ = ["ScalarFunction", "TransformAxis", "BodyDefinition", "JointDefinition", "PointDefinition",
           "MultibodyDefinition", "multibody_definition", "simm_spline_coefficients", "ContactSphereDefinition",
           "contact_spheres", "CoordinateActuatorDefinition", "coordinate_actuators"]


@dataclass(frozen=True)
class ScalarFunction:
    """A function of one coordinate, as OpenSim evaluates it.

    Attributes
    ----------
    kind : {"constant", "polynomial", "cubic_spline"}
    coefficients : ndarray
        constant: shape (1,); polynomial: shape (k,), highest power first (numpy.polyval order);
        cubic_spline: shape (n_knots, 4), per knot ``(y, b, c, d)`` so that on
        ``[x_i, x_{i+1}]`` the value is ``y + b dx + c dx^2 + d dx^3`` with ``dx = x - x_i``;
        outside the knots the value is extrapolated linearly with the end slopes ``b``.
    knots : ndarray of shape (n_knots,) or None
    """

    kind: str
    coefficients: np.ndarray
    knots: np.ndarray | None = None

    def evaluate(self, x) -> np.ndarray:
        """Value at ``x`` (NumPy; the CasADi version is in optimal_control.skeletal)."""
        x = np.asarray(x, dtype=float)
        if self.kind == "constant":
            return np.full_like(x, float(self.coefficients[0]))
        if self.kind == "polynomial":
            return np.polyval(self.coefficients, x)
        xk, c = self.knots, self.coefficients
        k = np.clip(np.searchsorted(xk, x, side="right") - 1, 0, xk.size - 2)
        dx = x - xk[k]
        inside = c[k, 0] + dx * (c[k, 1] + dx * (c[k, 2] + dx * c[k, 3]))
        below = c[0, 0] + (x - xk[0]) * c[0, 1]
        above = c[-1, 0] + (x - xk[-1]) * c[-1, 1]
        return np.where(x < xk[0], below, np.where(x > xk[-1], above, inside))

    def scaled(self, scale: float) -> "ScalarFunction":
        return ScalarFunction(self.kind, np.asarray(self.coefficients, dtype=float) * scale, self.knots)


@dataclass(frozen=True)
class TransformAxis:
    """One axis of a joint's spatial transform.

    Rotations are applied in order about their axes, each expressed in the frame rotated by the
    previous ones (body-fixed sequence); translations are along their axes expressed in the joint's
    parent frame (OpenSim's CustomJoint / Simbody FunctionBased mobilizer).
    """

    kind: str  # "rotation" or "translation"
    axis: np.ndarray  # (3,), unit
    coordinate: int | None  # index into MultibodyDefinition.coordinates; None for a constant
    function: ScalarFunction


@dataclass(frozen=True)
class BodyDefinition:
    """mass kg; mass_center (3,) m in the body frame; inertia (3, 3) kg*m^2 about the centre of mass,
    in the body frame (OpenSim's convention)."""

    name: str
    mass: float
    mass_center: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True)
class JointDefinition:
    """parent/child: body indices (-1 = ground). parent_offset, child_offset: (4, 4) homogeneous
    transforms of the joint's parent frame in the parent body and of its child frame in the child
    body. The child body's pose is ``X_G,parent @ parent_offset @ X_FM(q) @ inv(child_offset)``."""

    name: str
    joint_type: str
    parent: int
    child: int
    parent_offset: np.ndarray
    child_offset: np.ndarray
    axes: tuple[TransformAxis, ...]


@dataclass(frozen=True)
class PointDefinition:
    """A point fixed in a body: a marker or a contact point. location (3,) m in the body frame."""

    name: str
    body: int
    location: np.ndarray


@dataclass(frozen=True)
class MultibodyDefinition:
    """Everything needed to evaluate a tree of rigid bodies (see the module docstring).

    Attributes
    ----------
    coordinates : tuple of str
        Generalized coordinates, in the model's CoordinateSet order (the order of every q, qd, qdd
        and generalized-force vector).
    rotational : ndarray of bool, shape (n_coordinates,)
    ranges : ndarray of shape (n_coordinates, 2), rad or m
    default_values : ndarray of shape (n_coordinates,)
    locked : ndarray of bool, shape (n_coordinates,)
    gravity : ndarray of shape (3,), m/s^2
    bodies, joints, markers
        Joints are in topological order (a joint's parent body is placed by an earlier joint).
    """

    name: str
    coordinates: tuple[str, ...]
    rotational: np.ndarray
    ranges: np.ndarray
    default_values: np.ndarray
    locked: np.ndarray
    gravity: np.ndarray
    bodies: tuple[BodyDefinition, ...]
    joints: tuple[JointDefinition, ...]
    markers: tuple[PointDefinition, ...] = field(default=())

    @property
    def n_coordinates(self) -> int:
        return len(self.coordinates)

    @property
    def body_names(self) -> tuple[str, ...]:
        return tuple(b.name for b in self.bodies)

    def body_index(self, name: str) -> int:
        """Index of body ``name`` (``"ground"`` is -1); ModelError when the model lacks it."""
        if name == "ground":
            return -1
        try:
            return self.body_names.index(name)
        except ValueError:
            raise ModelError(f"multibody definition {self.name!r} has no body {name!r} "
                             f"(bodies: {', '.join(self.body_names)})") from None

    def coordinate_index(self, name: str) -> int:
        try:
            return self.coordinates.index(name)
        except ValueError:
            raise ModelError(f"multibody definition {self.name!r} has no coordinate {name!r}") from None

    def point(self, name: str, body: str, location) -> PointDefinition:
        """A point of ``body`` at ``location`` (3,) m in the body frame."""
        loc = np.asarray(location, dtype=float).reshape(3)
        return PointDefinition(name, self.body_index(body), loc)

    def marker(self, name: str) -> PointDefinition:
        for m in self.markers:
            if m.name == name:
                return m
        raise ModelError(f"multibody definition {self.name!r} has no marker {name!r}")


def simm_spline_coefficients(x, y) -> np.ndarray:
    """Per-knot cubic coefficients ``(y, b, c, d)`` of OpenSim's SimmSpline through ``(x, y)``.

    The FMM spline (Forsythe, Malcolm & Moler 1977): a tridiagonal system for the second
    derivatives with end conditions that take the third derivatives at both ends from divided
    differences of the first and last four points (for fewer than four points the end second
    derivatives are free, and two points give a line).

    Returns
    -------
    ndarray of shape (n, 4)
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    n = x.size
    if n < 2 or y.size != n:
        raise ModelError(f"a SimmSpline needs at least 2 points with one y per x, got {n} x and {y.size} y")
    tiny = 1e-11  # OpenSim's TINY_NUMBER guard against coincident knots
    h = np.maximum(np.diff(x), tiny)
    if n == 2:
        slope = (y[1] - y[0]) / h[0]
        return np.array([[y[0], slope, 0.0, 0.0], [y[1], slope, 0.0, 0.0]])
    slopes = np.diff(y) / h
    # unknowns sigma_i (= second derivative / 6 at knot i): rows i = 1..n-2 are the continuity
    # equations h_{i-1} s_{i-1} + 2 (h_{i-1} + h_i) s_i + h_i s_{i+1} = slope_i - slope_{i-1}
    a = np.zeros((n, n))
    r = np.zeros(n)
    for i in range(1, n - 1):
        a[i, i - 1], a[i, i], a[i, i + 1] = h[i - 1], 2.0 * (h[i - 1] + h[i]), h[i]
        r[i] = slopes[i] - slopes[i - 1]
    # end rows: -h0 s0 + h0 s1 = h0^2 * (third divided difference); likewise at the right end
    a[0, 0], a[0, 1] = -h[0], h[0]
    a[-1, -2], a[-1, -1] = h[-1], -h[-1]
    if n > 3:
        dd_left = ((r[2] / max(x[3] - x[1], tiny)) - (r[1] / max(x[2] - x[0], tiny))) / max(x[3] - x[0], tiny)
        dd_right = ((r[-2] / max(x[-1] - x[-3], tiny)) - (r[-3] / max(x[-2] - x[-4], tiny))) / max(x[-1] - x[-4], tiny)
        r[0] = h[0] ** 2 * dd_left
        r[-1] = -h[-1] ** 2 * dd_right
    sigma = np.linalg.solve(a, r)
    out = np.zeros((n, 4))
    out[:, 0] = y
    out[:-1, 1] = slopes - h * (sigma[1:] + 2.0 * sigma[:-1])
    out[-1, 1] = slopes[-1] + h[-1] * (sigma[-2] + 2.0 * sigma[-1])
    out[:-1, 3] = (sigma[1:] - sigma[:-1]) / h
    out[-1, 3] = out[-2, 3]
    out[:, 2] = 3.0 * sigma
    return out


# --------------------------------------------------------------------------------------------- #
# reading an OpenSim model


def _vec(v) -> np.ndarray:
    return np.array([v.get(0), v.get(1), v.get(2)], dtype=float)


def _transform(x) -> np.ndarray:
    """SimTK Transform -> (4, 4)."""
    out = np.eye(4)
    m = x.R().asMat33()
    out[:3, :3] = [[m.get(i, j) for j in range(3)] for i in range(3)]
    out[:3, 3] = _vec(x.p())
    return out


def _function(osim, f, where: str) -> ScalarFunction:
    name = f.getConcreteClassName()
    if name == "Constant":
        return ScalarFunction("constant", np.array([osim.Constant.safeDownCast(f).getValue()]))
    if name == "LinearFunction":
        lf = osim.LinearFunction.safeDownCast(f)
        return ScalarFunction("polynomial", np.array([lf.getSlope(), lf.getIntercept()]))
    if name == "PolynomialFunction":
        c = osim.PolynomialFunction.safeDownCast(f).getCoefficients()
        return ScalarFunction("polynomial", np.array([c.get(i) for i in range(c.size())], dtype=float))
    if name == "SimmSpline":
        sp = osim.SimmSpline.safeDownCast(f)
        xs, ys = sp.getX(), sp.getY()
        x = np.array([xs.get(i) for i in range(xs.getSize())])
        y = np.array([ys.get(i) for i in range(ys.getSize())])
        return ScalarFunction("cubic_spline", simm_spline_coefficients(x, y), x)
    if name == "MultiplierFunction":
        mf = osim.MultiplierFunction.safeDownCast(f)
        return _function(osim, mf.getFunction(), where).scaled(mf.getScale())
    raise ModelError(f"{where}: transform function {name} is not supported by the multibody definition "
                     "(Constant, LinearFunction, SimmSpline, PolynomialFunction, MultiplierFunction)")


_Z = np.array([0.0, 0.0, 1.0])
_X = np.array([1.0, 0.0, 0.0])
_Y = np.array([0.0, 1.0, 0.0])
_IDENTITY = ScalarFunction("polynomial", np.array([1.0, 0.0]))


def _axes(osim, joint, coord_index) -> tuple[TransformAxis, ...]:
    kind = joint.getConcreteClassName()
    coords = [joint.get_coordinates(k).getName() for k in range(joint.numCoordinates())]
    idx = [coord_index[c] for c in coords]
    if kind == "WeldJoint":
        return ()
    if kind == "PinJoint":
        return (TransformAxis("rotation", _Z, idx[0], _IDENTITY),)
    if kind == "SliderJoint":
        return (TransformAxis("translation", _X, idx[0], _IDENTITY),)
    if kind == "PlanarJoint":
        return (TransformAxis("rotation", _Z, idx[0], _IDENTITY),
                TransformAxis("translation", _X, idx[1], _IDENTITY),
                TransformAxis("translation", _Y, idx[2], _IDENTITY))
    if kind != "CustomJoint":
        raise ModelError(f"joint {joint.getName()!r}: {kind} is not supported by the multibody definition "
                         "(PinJoint, SliderJoint, PlanarJoint, WeldJoint, CustomJoint)")
    st = osim.CustomJoint.safeDownCast(joint).getSpatialTransform()
    out = []
    for k in range(6):
        ta = st.getTransformAxis(k)
        names = ta.getCoordinateNamesInArray()
        names = [names.get(i) for i in range(names.getSize())]
        where = f"joint {joint.getName()!r} axis {ta.getName()!r}"
        if len(names) > 1:
            raise ModelError(f"{where}: a function of {len(names)} coordinates is not supported")
        func = _function(osim, ta.get_function(), where)
        axis = _vec(ta.getAxis())
        axis = axis / np.linalg.norm(axis)
        coordinate = coord_index[names[0]] if names else None
        if coordinate is None and func.kind != "constant":
            func = ScalarFunction("constant", np.array([float(func.evaluate(0.0))]))
        out.append(TransformAxis("rotation" if k < 3 else "translation", axis, coordinate, func))
    return tuple(out)


def multibody_definition(model) -> MultibodyDefinition:
    """The multibody definition of an OpenSim model (see the module docstring).

    Parameters
    ----------
    model : OsimModel or path of an .osim file

    Returns
    -------
    MultibodyDefinition
        With every model marker.

    Raises
    ------
    ModelError
        An unsupported joint type or transform function, a function of several coordinates, or an
        enforced kinematic constraint.
    """
    osim = import_opensim()
    m: OsimModel = as_model(model)
    om = m.opensim_model
    with quiet_opensim(osim):
        om.initSystem()
    cons = om.getConstraintSet()
    if cons.getSize():
        names = [cons.get(i).getName() for i in range(cons.getSize())]
        raise ModelError(f"model {m.name!r}: kinematic constraints {names} are not supported by the "
                         "multibody definition")
    cs = om.getCoordinateSet()
    coordinates = tuple(cs.get(i).getName() for i in range(cs.getSize()))
    coord_index = {c: i for i, c in enumerate(coordinates)}
    rotational = np.array([m.coordinate(c).unit == "rad" for c in coordinates])
    ranges = np.array([m.coordinate(c).range for c in coordinates], dtype=float)
    defaults = np.array([m.coordinate(c).default_value for c in coordinates], dtype=float)
    locked = np.array([m.coordinate(c).locked for c in coordinates], dtype=bool)

    bs = om.getBodySet()
    body_names = [bs.get(i).getName() for i in range(bs.getSize())]
    bodies = []
    for i in range(bs.getSize()):
        b = bs.get(i)
        inertia = b.getInertia()
        mom, prod = _vec(inertia.getMoments()), _vec(inertia.getProducts())
        tensor = np.diag(mom)
        tensor[0, 1] = tensor[1, 0] = prod[0]
        tensor[0, 2] = tensor[2, 0] = prod[1]
        tensor[1, 2] = tensor[2, 1] = prod[2]
        bodies.append(BodyDefinition(b.getName(), float(b.getMass()), _vec(b.getMassCenter()), tensor))
    index = {n: i for i, n in enumerate(body_names)}
    index[om.getGround().getName()] = -1

    js = om.getJointSet()
    pending = []
    for i in range(js.getSize()):
        j = js.get(i)
        pf, cf = j.getParentFrame(), j.getChildFrame()
        parent, child = pf.findBaseFrame().getName(), cf.findBaseFrame().getName()
        pending.append(JointDefinition(
            j.getName(), j.getConcreteClassName(), index[parent], index[child],
            _transform(pf.findTransformInBaseFrame()), _transform(cf.findTransformInBaseFrame()),
            _axes(osim, j, coord_index)))
    joints, placed = [], {-1}
    while pending:  # topological order: a joint whose parent body is already placed
        ready = [j for j in pending if j.parent in placed]
        if not ready:
            raise ModelError(f"model {m.name!r}: joints {[j.name for j in pending]} do not form a tree from ground")
        for j in ready:
            joints.append(j)
            placed.add(j.child)
            pending.remove(j)
    if len(placed) != len(bodies) + 1:
        missing = [b.name for k, b in enumerate(bodies) if k not in placed]
        raise ModelError(f"model {m.name!r}: bodies {missing} are not connected to ground by a joint")

    ms = om.getMarkerSet()
    markers = []
    for i in range(ms.getSize()):
        mk = ms.get(i)
        frame = mk.getParentFrame()
        base = frame.findBaseFrame().getName()
        x = _transform(frame.findTransformInBaseFrame())
        loc = x[:3, :3] @ _vec(mk.get_location()) + x[:3, 3]
        markers.append(PointDefinition(mk.getName(), index[base], loc))
    g = _vec(om.getGravity())
    return MultibodyDefinition(m.name, coordinates, rotational, ranges, defaults, locked, g, tuple(bodies),
                               tuple(joints), tuple(markers))


@dataclass(frozen=True)
class ContactSphereDefinition:
    """A smooth sphere-on-ground contact (OpenSim's SmoothSphereHalfSpaceForce) as plain numbers.

    Attributes
    ----------
    name : str
    body : int
        Index of the body that carries the sphere.
    location : ndarray of shape (3,), m
        Sphere centre in the body frame.
    radius : float, m
    plane_normal : ndarray of shape (3,)
        Unit normal of the ground half space, in ground, pointing into the ground (the half space
        frame's x axis: OpenSim's "direction of contact").
    plane_point : ndarray of shape (3,), m
        A point of the ground plane, in ground.
    stiffness : float, N/m^2
    dissipation : float, s/m
    static_friction, dynamic_friction : float
    viscous_friction : float, s/m
    transition_velocity : float, m/s
    constant_contact_force : float
        The smoothing constant ``cf`` (OpenSim's ``derivative_smoothing``).
    hertz_smoothing, hunt_crossley_smoothing : float
        ``bd`` (1/m) and ``bv`` (s/m).
    """

    name: str
    body: int
    location: np.ndarray
    radius: float
    plane_normal: np.ndarray
    plane_point: np.ndarray
    stiffness: float
    dissipation: float
    static_friction: float
    dynamic_friction: float
    viscous_friction: float
    transition_velocity: float
    constant_contact_force: float = 1e-5
    hertz_smoothing: float = 300.0
    hunt_crossley_smoothing: float = 50.0


def contact_spheres(model) -> tuple[ContactSphereDefinition, ...]:
    """The SmoothSphereHalfSpaceForce components of an OpenSim model, in model order.

    Each force's sphere (ContactSphere on a body) and half space (ContactHalfSpace fixed to
    ground) are read through its sockets; disabled forces are skipped.

    Raises
    ------
    ModelError
        A half space that is not fixed to ground.
    """
    osim = import_opensim()
    m: OsimModel = as_model(model)
    om = m.opensim_model
    with quiet_opensim(osim):
        om.initSystem()
    bs = om.getBodySet()
    index = {bs.get(i).getName(): i for i in range(bs.getSize())}
    out = []
    # the force set and the model's own components (Moco's 2D_gait.osim keeps its contacts there)
    for f in om.getComponentsList():
        if f.getConcreteClassName() != "SmoothSphereHalfSpaceForce":
            continue
        s = osim.SmoothSphereHalfSpaceForce.safeDownCast(f)
        if not s.get_appliesForce():
            continue
        sphere = osim.ContactSphere.safeDownCast(s.getConnectee("sphere"))
        half = osim.ContactHalfSpace.safeDownCast(s.getConnectee("half_space"))
        where = f"SmoothSphereHalfSpaceForce {f.getName()!r}"
        if half.getFrame().findBaseFrame().getName() != om.getGround().getName():
            raise ModelError(f"{where}: the half space is not fixed to ground")
        body = sphere.getFrame().findBaseFrame().getName()
        if body not in index:
            raise ModelError(f"{where}: the sphere's frame is not on a body of the model")
        xs = _transform(sphere.getFrame().findTransformInBaseFrame())
        centre = xs[:3, :3] @ _vec(sphere.get_location()) + xs[:3, 3]
        xh = _transform(half.getFrame().findTransformInBaseFrame())
        rot = half.getTransform()  # the half space's own frame in its frame (orientation, location)
        xo = xh @ _transform(rot)
        out.append(ContactSphereDefinition(
            f.getName(), index[body], centre, float(sphere.getRadius()), xo[:3, 0].copy(), xo[:3, 3].copy(),
            float(s.get_stiffness()), float(s.get_dissipation()), float(s.get_static_friction()),
            float(s.get_dynamic_friction()), float(s.get_viscous_friction()), float(s.get_transition_velocity()),
            float(s.get_constant_contact_force()), float(s.get_hertz_smoothing()),
            float(s.get_hunt_crossley_smoothing())))
    return tuple(out)


@dataclass(frozen=True)
class CoordinateActuatorDefinition:
    """An ideal actuator of one coordinate: generalized force ``optimal_force * control``.

    optimal_force : N*m or N; min_control, max_control : bounds of the control (1).
    """

    name: str
    coordinate: str
    optimal_force: float
    min_control: float = -np.inf
    max_control: float = np.inf


def coordinate_actuators(model) -> tuple[CoordinateActuatorDefinition, ...]:
    """The enabled CoordinateActuators of an OpenSim model (force set and model components)."""
    osim = import_opensim()
    m: OsimModel = as_model(model)
    om = m.opensim_model
    with quiet_opensim(osim):
        om.initSystem()
    out = []
    for c in om.getComponentsList():
        if c.getConcreteClassName() != "CoordinateActuator":
            continue
        a = osim.CoordinateActuator.safeDownCast(c)
        if not a.get_appliesForce():
            continue
        lo, hi = float(a.getMinControl()), float(a.getMaxControl())
        out.append(CoordinateActuatorDefinition(a.getName(), a.get_coordinate(), float(a.getOptimalForce()),
                                                lo if np.isfinite(lo) else -np.inf, hi if np.isfinite(hi) else np.inf))
    return tuple(out)
