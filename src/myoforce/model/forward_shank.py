"""Forward dynamics of the knee driven by a knee moment, every other coordinate prescribed.

The knee coordinate's equation of motion is that of the full OpenSim model (Simbody's
multibody equations), with every other coordinate -- pelvis, hip (thigh), ankle, subtalar, mtp,
the other leg, the trunk -- prescribed from the kinematics (q, q̇, q̈), the ground reactions
applied to the feet as in inverse dynamics, muscles off (their moment is the driving moment),
and the dependent coordinates of CoordinateCouplerConstraints on the knee
(``knee_angle_l_beta``, the patella of Rajagopal-type models) following their constraint
``q_d = s f(q_k)``. So the foot keeps its measured angles relative to the shank, the thigh
moves as measured, and the knee's coupled translations, the thigh's angular velocity and the
patella enter exactly as OpenSim has them.

Equation. With all coordinates but the knee set at time t and the knee at (q_k, q̇_k), let
``g(q̈_k)`` be OpenSim's inverse dynamics (``InverseDynamicsSolver``: M u̇ + bias − applied
forces, constraints ignored) with every acceleration the prescribed one, the knee's q̈_k, and the
dependent ones ``q̈_d = s (f'' q̇_k² + f' q̈_k)``. The admissible motion of the knee is the
direction ``e`` (1 on the knee, ``s f'(q_k)`` on each dependent coordinate, 0 elsewhere); the
constraint forces do no work along it and the prescribed coordinates take whatever force their
motion needs, so the knee's equation is the projection on ``e`` (virtual work):

    eᵀ M e q̈_k = τ − eᵀ g(0),

with ``eᵀ M e`` from ``SimbodyMatterSubsystem.multiplyByM`` and τ the generalized force of the
knee coordinate including the share of its coupled coordinates -- the moment that muscle moment
arms from OpenSim's ``computeMomentArm`` (:func:`~myoforce.model.geometry.musculotendon_geometry`)
give. The knee moment of :func:`~myoforce.model.id.inverse_dynamics` is the knee row of ``g``
alone; the dependent coordinate's row (the ``knee_angle_l_beta`` moment, the patella's inertia
and weight) is reported separately and is small (≤ 0.07 N·m on GC5-PS).

The prescribed coordinates are the piecewise quintic Hermite interpolants of the kinematics'
(q, q̇, q̈) on their frames: on a uniform grid these equal the quintic spline that
:func:`~myoforce.model.ik.differentiate_coordinates` differentiates, so at every frame the
simulation sees exactly the state inverse dynamics used. The driving moment, known on the frames,
is a cubic spline between them. Driven by the inverse-dynamics moment from IK, the simulation
reproduces IK up to what that interpolation misses (the ground reaction steps to zero at foot off,
between frames) and the integrator tolerance.

Inputs are made on the OpenSim side (:func:`shank_foot_inputs`), which builds one private copy of
the model with its external loads; :func:`simulate_shank_foot` integrates with SciPy and evaluates
OpenSim at each right-hand side (no CasADi).

References
----------
.. [1] Delp SL et al. (2007). OpenSim: open-source software to create and analyze dynamic
   simulations of movement. IEEE Trans Biomed Eng 54(11):1940-1950.
.. [2] Sherman MA, Seth A, Delp SL (2011). Simbody: multibody dynamics for biomedical research.
   Procedia IUTAM 2:241-261 (prescribed motion, coordinate-coupler constraints).
.. [3] Winter DA (2009). Biomechanics and Motor Control of Human Movement, 4th ed., Wiley,
   ch. 5 (segment dynamics with a moving proximal joint).
"""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..data.kinematics import Kinematics
from ..errors import ModelError

__all__ = ["ShankFootInputs", "ShankFootSimulation", "shank_foot_inputs", "simulate_shank_foot", "knee_acceleration"]


@dataclass(frozen=True, eq=False)
class ShankFootInputs:
    """Prescribed motion and loads of the knee simulation, on the kinematics frames.

    Attributes
    ----------
    time : ndarray of shape (n_frames,), s
    knee_angle : ndarray of shape (n_frames,), rad
        Knee coordinate of the kinematics (the reference the simulation is compared with).
    knee_speed : ndarray of shape (n_frames,), rad/s
    shank_centre_of_mass : ndarray of shape (n_frames, 3), m
        Centre of mass of the knee's child body (``tibia_<side>``) in ground, kinematics pose.
    mass : float, kg
        Mass of the bodies outboard of the knee (shank and foot).
    grf_time : ndarray of shape (n_samples,), s
    grf_force : ndarray of shape (n_samples, 3), N
        Ground reaction on the bodies outboard of the knee, as inverse dynamics applies it
        (filtered, then zero outside the contacts).
    grf_moment_origin : ndarray of shape (n_samples, 3), N*m
        Its moment about the ground origin (free moment included).
    coordinate : str
        The knee coordinate (``knee_angle_<side>``).
    bodies : tuple of str
        Bodies outboard of the knee.
    dynamics : object
        The OpenSim side (a private model copy with the loads, its state and the prescribed
        motion) that :func:`simulate_shank_foot` evaluates; one state, so not thread-safe.
    """

    time: np.ndarray
    knee_angle: np.ndarray
    knee_speed: np.ndarray
    shank_centre_of_mass: np.ndarray
    mass: float
    grf_time: np.ndarray
    grf_force: np.ndarray
    grf_moment_origin: np.ndarray
    coordinate: str = "knee_angle_l"
    bodies: tuple = ()
    dynamics: object = field(default=None, repr=False)


@dataclass(frozen=True, eq=False)
class ShankFootSimulation:
    """Result of :func:`simulate_shank_foot` on the input frames ``start:``: the trajectories (the
    agreement with the kinematics is the caller's to compute, e.g.
    :func:`myoforce.pipeline.emg_driven.shank_agreement`).

    Attributes
    ----------
    time : ndarray of shape (n_frames,), s
    knee_angle : ndarray of shape (n_frames,), rad
        Simulated (NaN after a failed integration); ``knee_angle_ik``: the kinematics' one.
    shank_centre_of_mass : ndarray of shape (n_frames, 3), m
        Centre of mass of the knee's child body in ground, zeroed at the first frame (initial
        contact for a cycle from foot strike); ``shank_centre_of_mass_ik`` likewise for the
        kinematics pose.
    success : bool
    message : str
    """

    time: np.ndarray
    knee_angle: np.ndarray
    knee_angle_ik: np.ndarray
    shank_centre_of_mass: np.ndarray
    shank_centre_of_mass_ik: np.ndarray
    success: bool
    message: str


def _vec(v) -> np.ndarray:
    return np.array([v.get(0), v.get(1), v.get(2)])


class _KneeDynamics:
    """OpenSim side of the simulation: one model copy, its state, and the prescribed motion.

    Not thread-safe (one OpenSim state is reused for every evaluation).
    """

    def __init__(self, osim, om, state, knee: str, names: Sequence[str], kin: Kinematics, couplers, mbt):
        from scipy.interpolate import BPoly

        from .ik import _uniform_step

        self.osim, self.om, self.state, self.knee = osim, om, state, knee
        cs = om.getCoordinateSet()
        self.coords = [cs.get(n) for n in names]
        self.locked = [bool(c.getLocked(state)) for c in self.coords]
        self.k = list(names).index(knee)
        # dependent coordinates on the knee: (column, function, scale)
        self.couplers = [(list(names).index(d), f, s) for d, f, s in couplers]
        t = np.asarray(kin.time, dtype=float)
        dt = _uniform_step(t)
        grid = t[0] + dt * np.arange(t.size)  # the uniform grid differentiate_coordinates uses
        values = np.stack([kin.coordinates.values, kin.speeds.values, kin.accelerations.values], axis=1)
        self.prescribed = BPoly.from_derivatives(grid, values)  # piecewise quintic, C2 at the frames
        self.col_of_mobility = [list(names).index(n) for n in mbt]
        nu = len(mbt)
        self.mobility = {n: k for k, n in enumerate(mbt)}
        self.solver = osim.InverseDynamicsSolver(om)
        self.matter = om.getMatterSubsystem()
        self.udot = osim.Vector(nu, 0.0)
        self.direction = osim.Vector(nu, 0.0)
        self.m_direction = osim.Vector(nu, 0.0)
        self.x = osim.Vector(1, 0.0)
        self.child = cs.get(knee).getJoint().getChildFrame().findBaseFrame().getName()
        self.child_body = om.getBodySet().get(self.child)
        self.child_mass_centre = self.child_body.getMassCenter()

    def _set(self, t: float, qk: float, uk: float, realize_velocity: bool = True) -> tuple[np.ndarray, list]:
        """Set the state at time t with the knee at (qk, uk); returns the accelerations (the knee's
        0, its dependents' at q̈_k = 0) and the direction e as a list of (mobility, weight)."""
        q, u, a = self.prescribed(t), self.prescribed(t, 1), self.prescribed(t, 2)
        q[self.k], u[self.k], a[self.k] = qk, uk, 0.0
        weights = [(self.mobility[self.knee], 1.0)]
        for j, f, s in self.couplers:
            self.x.set(0, qk)
            f0, f1, f2 = f.calcValue(self.x), f.calcDerivative([0], self.x), f.calcDerivative([0, 0], self.x)
            q[j], u[j], a[j] = s * f0, s * f1 * uk, s * f2 * uk * uk
            weights.append((self.mobility[self.coords[j].getName()], s * f1))
        st = self.state
        st.setTime(float(t))
        for c, lock, qv, uv in zip(self.coords, self.locked, q, u):
            if not lock:
                c.setValue(st, float(qv), False)
                c.setSpeedValue(st, float(uv))
        if realize_velocity:
            self.om.realizeVelocity(st)
        return a, weights

    def acceleration(self, t: float, qk: float, uk: float, tau: float) -> float:
        """q̈_k of the knee under the generalized force ``tau`` (N*m)."""
        a, weights = self._set(t, qk, uk)
        for k, j in enumerate(self.col_of_mobility):
            self.udot.set(k, float(a[j]))
        g = self.solver.solve(self.state, self.udot)
        self.direction.setToZero()
        for k, w in weights:
            self.direction.set(k, w)
        self.matter.multiplyByM(self.state, self.direction, self.m_direction)
        inertia = sum(w * self.m_direction.get(k) for k, w in weights)
        bias = sum(w * g.get(k) for k, w in weights)
        if not inertia > 0:
            raise ModelError(f"{self.knee}: effective inertia {inertia:g} kg*m^2 is not positive at t={t:.4f} s")
        return (tau - bias) / inertia

    def centre_of_mass(self, t: float, qk: float) -> np.ndarray:
        """Ground position (m) of the centre of mass of the knee's child body."""
        self._set(t, qk, 0.0, realize_velocity=False)
        self.om.realizePosition(self.state)
        return _vec(self.child_body.findStationLocationInGround(self.state, self.child_mass_centre))


def _outboard_bodies(om, root: str) -> list[str]:
    """``root`` and every body whose chain of joints leads to it."""
    js = om.getJointSet()
    children = {}
    for i in range(js.getSize()):
        j = js.get(i)
        children.setdefault(j.getParentFrame().findBaseFrame().getName(), []).append(
            j.getChildFrame().findBaseFrame().getName())
    out, todo = [], [root]
    while todo:
        b = todo.pop()
        out.append(b)
        todo += children.get(b, [])
    return out


def _knee_couplers(osim, om, state, knee: str) -> list:
    """(dependent, function, scale) of each CoordinateCouplerConstraint whose independent coordinate
    is ``knee``; ModelError for constraints the knee equation cannot handle."""
    cons = om.getConstraintSet()
    couplers, unsupported = [], []
    for i in range(cons.getSize()):
        c = cons.get(i)
        if not c.isEnforced(state):
            continue
        cc = osim.CoordinateCouplerConstraint.safeDownCast(c)
        if cc is None:
            unsupported.append(f"{c.getName()} ({c.getConcreteClassName()})")
            continue
        ind = cc.getIndependentCoordinateNames()
        couplers.append((cc, cc.getDependentCoordinateName(), [ind.get(k) for k in range(ind.getSize())]))
    if unsupported:
        raise ModelError(f"model {om.getName()!r}: enforced constraints other than CoordinateCouplerConstraint are "
                         f"not supported by the knee simulation: {unsupported}")
    on_knee = []
    for cc, dep, independent in couplers:
        if dep == knee:
            raise ModelError(f"{knee} is the dependent coordinate of constraint {cc.getName()}; the knee simulation "
                             "needs an independent knee coordinate")
        if knee in independent:
            if len(independent) != 1:
                raise ModelError(f"constraint {cc.getName()} couples {dep} to {independent}; only a function of "
                                 f"{knee} alone is supported")
            # OpenSim's coupler: q_dep = scale_factor * f(q_independent)
            scale = osim.PropertyHelper.getValueDouble(cc.getPropertyByName("scale_factor"))
            on_knee.append((dep, cc.getFunction(), float(scale)))
    knee_dependent = {d for d, _f, _s in on_knee}
    chained = [dep for _cc, dep, independent in couplers if knee_dependent & set(independent)]
    if chained:
        raise ModelError(f"coupled coordinates {chained} depend on the knee through a chain of constraints "
                         "(not supported)")
    return on_knee


def _loads_on(prepared, bodies) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time (n,), force (n, 3) N, moment about the ground origin (n, 3) N*m): the sum of the
    prepared external loads (:func:`~myoforce.model.external_loads.prepare_external_loads`,
    automatic mode: force and point in ground, columns ``<prefix>force_v[xyz]``,
    ``<prefix>force_p[xyz]``, ``<prefix>torque_[xyz]``) on ``bodies``."""
    from .external_loads import external_loads_bodies, read_storage

    table = read_storage(prepared.mot)
    t = np.asarray(table.time, dtype=float)
    F, Mo = np.zeros((t.size, 3)), np.zeros((t.size, 3))
    for _name, body, ident in external_loads_bodies(prepared.xml):
        if body not in bodies:
            continue
        pre = ident[: -len("force_v")]
        col = lambda stem: np.column_stack([table.channel(f"{pre}{stem}{a}") for a in "xyz"])
        f = col("force_v")
        F += f
        Mo += np.cross(col("force_p"), f) + col("torque_")
    return t, F, Mo


def shank_foot_inputs(model, kinematics: Kinematics, grf, *, side: str = "l", coordinate: str | None = None,
                      lowpass: float | None = 6.0, filter_order: int = 2, threshold: float = 20.0,
                      assignment: Mapping[str, str | None] | None = None,
                      feet: Mapping[str, Sequence[str]] | None = None, lab_to_opensim="auto") -> ShankFootInputs:
    """Prepare the knee simulation: model copy with the ground reactions, prescribed motion.

    Parameters
    ----------
    model : OsimModel or path
    kinematics : Kinematics
        Coordinates (rad, m) with speeds and accelerations on the model's names, on the GRF
        clock, *as inverse dynamics used them* (already low-pass filtered: they are not filtered
        again). Coupled coordinates may be absent; they are recomputed from their constraints as
        inverse dynamics does (:func:`~myoforce.model.id.enforce_coupled_coordinates`).
    grf : path (.mot, .sto, .c3d), GRF TimeSeries, Trial, list of PlateLoad, or None
        Ground reactions, assigned to the feet and low-pass filtered (``lowpass``, Hz; force and
        torque, not the COP) exactly as :func:`~myoforce.model.id.inverse_dynamics` does with the
        same options. None: no external loads.
    side : {"l", "r"}
        Knee coordinate ``knee_angle_<side>``.
    coordinate : str, optional
        Another name for the knee coordinate (overrides ``side``).
    filter_order : int, default 2
        Order per pass of the GRF low-pass (effective order ``2 * filter_order``).
    threshold, assignment, feet, lab_to_opensim
        As in :func:`~myoforce.model.id.inverse_dynamics`.

    Returns
    -------
    ShankFootInputs

    Raises
    ------
    ModelError
        No such (unlocked, independent) knee coordinate, or constraints the knee equation cannot
        handle (anything but a CoordinateCouplerConstraint of one independent coordinate).
    ValueError
        Kinematics lacking the knee or another unlocked model coordinate.
    """
    from ..backends import import_opensim
    from .external_loads import prepare_external_loads, read_grf_source
    from .id import _check_names, _check_spans, mobility_order, enforce_coupled_coordinates
    from .osim import quiet_opensim, as_model

    if not isinstance(kinematics, Kinematics):
        raise TypeError(f"kinematics must be Kinematics (q, qdot, qddot as inverse dynamics used them), "
                        f"got {type(kinematics).__name__}")
    osim = import_opensim()
    m = as_model(model)
    knee = coordinate or f"knee_angle_{side}"
    info = m.coordinate(knee)  # ModelError if absent
    if info.locked or info.constrained:
        raise ModelError(f"coordinate {knee} of model {m.name!r} is {'locked' if info.locked else 'constrained'}; "
                         "the knee simulation needs a free, independent knee coordinate")
    if knee not in kinematics.names:
        raise ValueError(f"kinematics lack coordinate {knee!r} (they have {', '.join(kinematics.names[:12])}...)")
    kin = _check_names(kinematics, m, "raise")
    kin = enforce_coupled_coordinates(m, kin)
    data = gname = None
    if grf is not None:
        kind, data, gname = read_grf_source(grf, lab_to_opensim=lab_to_opensim)
        kin = _check_spans(kin, data[0].time if kind == "plates" else data.time, gname)

    om = m.fresh(initialize=False)  # initialized once, below, with the loads
    ocs = om.updCoordinateSet()
    for i in range(ocs.getSize()):
        ocs.get(i).setDefaultIsPrescribed(False)  # the kinematics prescribe every coordinate but the knee
    fs = om.getForceSet()
    for i in range(fs.getSize()):
        f = fs.get(i)
        if osim.Muscle.safeDownCast(f) is not None:
            f.set_appliesForce(False)  # muscles: their moment is the driving moment
    tmp = Path(tempfile.mkdtemp(prefix="myoforce_knee_"))
    try:
        # the preparation inverse dynamics uses (same assignment, filter, masking)
        loads = prepare_external_loads(m, kin.coordinates, data, None, tmp, lowpass=lowpass, threshold=threshold,
                                       assignment=assignment, feet=feet, filter_order=filter_order,
                                       source_name=gname)
        with quiet_opensim(osim):
            if loads.xml is not None:
                el = osim.ExternalLoads(str(loads.xml), True)
                el.setDataFileName(str(loads.mot))
                om.addModelComponent(el)
            state = om.initSystem()  # the loads' data are read here
        if loads.xml is not None:  # the ground reactions on the shank and foot, read before the files go
            child = om.getCoordinateSet().get(knee).getJoint().getChildFrame().findBaseFrame().getName()
            applied = _loads_on(loads, set(_outboard_bodies(om, child)))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    couplers = _knee_couplers(osim, om, state, knee)
    mbt, _nu = mobility_order(om, state, f"model {m.name!r}",
                               "the knee simulation needs one mobility per coordinate (no quaternion joints)")
    cs = om.getCoordinateSet()
    names = [n for n in kin.names if cs.contains(n)]
    missing = [n for n in mbt if n not in names]
    if missing:
        raise ValueError(f"kinematics lack model coordinates {missing}")
    sel = Kinematics(kin.coordinates.select(names), kin.speeds.select(names), kin.accelerations.select(names))
    dyn = _KneeDynamics(osim, om, state, knee, names, sel, couplers, mbt)

    bodies = tuple(_outboard_bodies(om, dyn.child))
    mass = float(sum(om.getBodySet().get(b).getMass() for b in bodies if om.getBodySet().contains(b)))
    t = np.asarray(kin.time, dtype=float)
    q_k, u_k = kin.coordinates.channel(knee), kin.speeds.channel(knee)
    com = np.array([dyn.centre_of_mass(float(ti), float(qi)) for ti, qi in zip(t, q_k)])
    if loads.xml is not None:
        t_grf, F, Mo = applied
    else:
        t_grf, F, Mo = t[[0, -1]], np.zeros((2, 3)), np.zeros((2, 3))
    return ShankFootInputs(time=t, knee_angle=np.asarray(q_k, dtype=float), knee_speed=np.asarray(u_k, dtype=float),
                           shank_centre_of_mass=com, mass=mass, grf_time=np.asarray(t_grf, dtype=float),
                           grf_force=F, grf_moment_origin=Mo, coordinate=knee, bodies=bodies, dynamics=dyn)


def knee_acceleration(inputs: ShankFootInputs, time: float, knee_angle: float, knee_speed: float,
                      knee_moment: float) -> float:
    """The knee's equation of motion: q̈_k (rad/s^2) at ``time`` (s) with the knee at ``knee_angle``
    (rad) and ``knee_speed`` (rad/s) under the generalized force ``knee_moment`` (N*m), every other
    coordinate prescribed (the right-hand side :func:`simulate_shank_foot` integrates)."""
    if not isinstance(inputs, ShankFootInputs) or inputs.dynamics is None:
        raise TypeError("inputs must be the ShankFootInputs of shank_foot_inputs()")
    return inputs.dynamics.acceleration(float(time), float(knee_angle), float(knee_speed), float(knee_moment))


def simulate_shank_foot(inputs: ShankFootInputs, knee_moment, *, start: int = 0, rtol: float = 1e-8,
                        atol: float = 1e-10) -> ShankFootSimulation:
    """Integrate the knee from the kinematics' state at frame ``start``, driven by ``knee_moment``.

    Open loop: nothing pulls the simulation towards the kinematics after the first frame.

    Parameters
    ----------
    inputs : ShankFootInputs
        From :func:`shank_foot_inputs`.
    knee_moment : array_like of shape (n_frames,), N*m
        Generalized force of the knee coordinate on the input frames (model or ID moment; see
        the module notes for the share of the coupled coordinates); a cubic spline in between.
    start : int, default 0
        First frame (initial contact for a cycle that starts at foot strike; the foot-off frame
        for swing only). Outputs cover frames ``start:``; the centre of mass is zeroed there.
    rtol, atol : float
        Tolerances of SciPy's RK45 (rad, rad/s), with a step of at most one frame.

    Returns
    -------
    ShankFootSimulation
    """
    from scipy.integrate import solve_ivp
    from scipy.interpolate import CubicSpline

    if not isinstance(inputs, ShankFootInputs) or inputs.dynamics is None:
        raise TypeError("inputs must be the ShankFootInputs of shank_foot_inputs()")
    t_all = inputs.time
    tau_all = np.asarray(knee_moment, dtype=float)
    if tau_all.shape != t_all.shape:
        raise ValueError(f"knee_moment must have shape {t_all.shape} (one value per frame), got {tau_all.shape}")
    if not np.all(np.isfinite(tau_all)):
        raise ValueError("knee_moment contains NaN or infinite values")
    if not (0 <= start < t_all.size - 3):
        raise ValueError(f"start must be a frame index in [0, {t_all.size - 4}], got {start}")
    dyn = inputs.dynamics
    sl = slice(start, None)
    t = t_all[sl]
    q_ik = inputs.knee_angle[sl]
    tq = CubicSpline(t, tau_all[sl])

    def rhs(time, y):
        return [y[1], dyn.acceleration(float(time), float(y[0]), float(y[1]), float(tq(time)))]

    y0 = [float(q_ik[0]), float(inputs.knee_speed[start])]
    sol = solve_ivp(rhs, (t[0], t[-1]), y0, t_eval=t, rtol=rtol, atol=atol, method="RK45",
                    max_step=float(np.min(np.diff(t))))
    q_sim = np.full(t.shape, np.nan)
    q_sim[:sol.y.shape[1]] = sol.y[0]
    com_ik = inputs.shank_centre_of_mass[sl]
    com_sim = np.full_like(com_ik, np.nan)
    for i in range(sol.y.shape[1]):
        com_sim[i] = dyn.centre_of_mass(float(t[i]), float(q_sim[i]))
    com_ik0 = com_ik - com_ik[0]
    com_sim0 = com_sim - com_sim[0]
    return ShankFootSimulation(t, q_sim, q_ik, com_sim0, com_ik0, bool(sol.success), str(sol.message))
