"""Full-dynamics tracking of markers and ground reactions by direct collocation (torque-driven).

The problem (Moissenet et al. 2019, without muscles: the warm start of the muscle-driven problem):

* states ``q, qd`` at the mesh nodes; controls at the nodes: accelerations ``qdd`` (implicit
  dynamics), generalized forces ``tau`` of every coordinate (joint torques, and the pelvis
  "residual" forces and moment that stand in for the missing leg and trunk), and the ground
  reaction ``F`` (force in ground, x and y) applied to the foot at the measured centre of pressure
  with the measured free moment (``mode="measured_grf"``);
* trapezoidal collocation of ``q' = qd`` and ``qd' = qdd`` (so ``qdd`` is piecewise linear);
* path constraints: the skeletal model's inverse dynamics equal the applied forces at every node,
  ``ID(q, qd, qdd) - tau - J^T F = 0`` (optimal_control.skeletal);
* cost (trapezoidal quadrature, divided by the duration): marker tracking in the sagittal plane
  (x, y; mm) with the paper's weights (30, foot markers 50), GRF tracking (N) with the paper's
  0.05, and small regularization of the pelvis residuals, joint torques and accelerations
  (docs/optimal_control.md states and justifies the numbers);
* initial guess: the IK coordinates, their derivatives, the ID generalized forces and the measured
  GRF, at the nodes.

:func:`tracking_data` (OpenSim side: plates assigned to the foot by the model layer) prepares the
arrays; :func:`solve_tracking` builds and solves the NLP with IPOPT where CasADi can be loaded (call
it through :func:`myoforce.backends.call_with_casadi`).

References
----------
Moissenet F, Bélaise C, Piche E, Michaud B, Begon M. An optimization method tracking EMG, ground
reactions forces, and marker trajectories for musculo-tendon forces estimation in equinus gait.
Front Neurorobot 13:48, 2019.
Betts JT. Practical Methods for Optimal Control and Estimation Using Nonlinear Programming, 2nd ed.
SIAM, 2010 (trapezoidal collocation).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from ..backends import import_casadi
from ..data import JointMoments, Kinematics, Trial
from ..errors import ModelError
from ..model.multibody import MultibodyDefinition

__all__ = ["TrackingData", "TrackingOptions", "TrackingSolution", "tracking_data", "solve_tracking",
           "tracking_metrics", "marker_cost", "marker_positions", "ground_reaction_model", "FOOT_MARKER_WEIGHT",
           "MARKER_WEIGHT", "GRF_WEIGHT"]

#: Marker weights of Moissenet et al. (2019): 30, and 50 for the foot markers.
MARKER_WEIGHT = 30.0
FOOT_MARKER_WEIGHT = 50.0
#: GRF tracking weight of Moissenet et al. (2019) (w_R = 0.05; GRF in N, markers in mm here).
GRF_WEIGHT = 0.05


@dataclass(frozen=True)
class TrackingData:
    """What a tracking problem tracks and starts from, at the mesh nodes.

    Attributes
    ----------
    time : ndarray of shape (n_nodes,), s
    coordinates : tuple of str
        The model's coordinates (every array below is in this order).
    marker_names : tuple of str
    markers : ndarray of shape (n_nodes, n_markers, 3), m, in the model's frame (NaN = missing)
    marker_weights : ndarray of shape (n_markers,)
    grf_body : str
        The body the ground reaction acts on.
    grf_force, grf_point, grf_torque : ndarray of shape (n_nodes, 3)
        Measured force (N), centre of pressure (m) and free moment (N*m) in ground; force and
        torque 0 and point held at its last value outside the contact.
    stance : ndarray of bool, shape (n_nodes,)
        Nodes where the measured vertical force exceeds the contact threshold.
    q, qd, qdd : ndarray of shape (n_nodes, n_coordinates)
        IK coordinates and their derivatives (the initial guess and the reference of the metrics).
    tau : ndarray of shape (n_nodes, n_coordinates)
        ID generalized forces (the initial guess), N*m / N.
    emg : ndarray of shape (n_nodes, n_channels) or None
        Normalized EMG envelopes (1) at the nodes, the excitations tracked.
    emg_labels : tuple of str
        The channels of ``emg``.
    emg_mapping : mapping of str to tuple of str
        Channel -> the model muscles whose excitation tracks it.
    """

    time: np.ndarray
    coordinates: tuple[str, ...]
    marker_names: tuple[str, ...]
    markers: np.ndarray
    marker_weights: np.ndarray
    grf_body: str
    grf_force: np.ndarray
    grf_point: np.ndarray
    grf_torque: np.ndarray
    stance: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    emg: np.ndarray | None = None
    emg_labels: tuple[str, ...] = ()
    emg_mapping: Mapping[str, tuple[str, ...]] = field(default_factory=dict)

    @property
    def n_nodes(self) -> int:
        return int(self.time.size)


@dataclass(frozen=True)
class TrackingOptions:
    """Options of :func:`solve_tracking` (weights are per unit: markers in mm, forces in N).

    mode : {"measured_grf", "contact"}
        ``"measured_grf"``: the GRF are controls applied at the measured centre of pressure with the
        measured free moment, tracked to the measured force. ``"contact"``: the paper's stance
        contact: one point of the foot (its location in the foot identified) stays at one ground
        position (identified) at every stance node, position and velocity constrained; the GRF
        controls act at that point without a free moment and are tracked likewise.
    marker_weight, foot_marker_weight, grf_weight : float
        Moissenet et al. (2019): 30, 50, 0.05.
    residual_weight : float, 1/N^2
        On the pelvis residual forces (N) and moment (N*m).
    torque_weight : float, 1/(N*m)^2
        On the joint torques.
    acceleration_weight : float, 1/(rad/s^2)^2
    jerk_weight : float, 1/(rad/s^3)^2
        On the node-to-node rate of the accelerations (trapezoidal collocation leaves their
        node-to-node oscillation free; docs/optimal_control.md).
    contact_margins : (float, float), s
        Contact mode: the contact is enforced from this long after the first stance node to this
        long before the last one; in between the margins and the stance ends the GRF acts at the
        measured centre of pressure (as in ``"measured_grf"``). (0, 0), the default, is the paper's
        contact over the whole stance. ``"still"``: the contact holds from the first to the last
        stance node where the initial contact point (the mean centre of pressure fixed in the foot,
        moved by the IK) is slower than ``still_speed``.
    still_speed : float, m/s
        0.1: about a tenth of the foot-point speed at strike and at push-off, three times its
        mid-stance drift in the equinus IK (docs/optimal_control.md).
    tolerance : float
        IPOPT ``tol`` (the scaled NLP error).
    max_iterations : int
    print_level : int
        IPOPT's (0 silent, 5 one line per iteration).
    """

    mode: str = "measured_grf"
    marker_weight: float = MARKER_WEIGHT
    foot_marker_weight: float = FOOT_MARKER_WEIGHT
    grf_weight: float = GRF_WEIGHT
    residual_weight: float = 1e-3
    torque_weight: float = 1e-4
    acceleration_weight: float = 1e-5
    jerk_weight: float = 1e-6
    tolerance: float = 1e-6
    contact_margins: tuple[float, float] | str = (0.0, 0.0)
    still_speed: float = 0.1
    max_iterations: int = 1000
    print_level: int = 0


@dataclass(frozen=True)
class TrackingSolution:
    """Result of :func:`solve_tracking`: same node grid as the data.

    q, qd, qdd, tau : (n_nodes, n_coordinates); grf_force : (n_nodes, 3) N; markers :
    (n_nodes, n_markers, 3) m of the model. success is True only for IPOPT's "Solve_Succeeded".
    defects : (n_nodes - 1,) max |collocation defect| per interval (rad, m, rad/s, m/s);
    dynamics_violation : (n_nodes,) max |ID - applied| per node (N*m, N).
    """

    time: np.ndarray
    coordinates: tuple[str, ...]
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    grf_force: np.ndarray
    markers: np.ndarray
    success: bool
    status: str
    iterations: int
    solve_time: float
    build_time: float
    objective: float
    defects: np.ndarray
    dynamics_violation: np.ndarray
    grf_point: np.ndarray
    grf_torque: np.ndarray
    options: TrackingOptions = field(default_factory=TrackingOptions)
    contact_location: np.ndarray | None = None
    contact_ground: np.ndarray | None = None


def _interp(t_nodes, t, values):
    v = np.asarray(values, dtype=float)
    flat = v.reshape(v.shape[0], -1)
    out = np.column_stack([np.interp(t_nodes, t, flat[:, j]) if np.isfinite(flat[:, j]).sum() >= 2
                           else np.full(t_nodes.size, np.nan) for j in range(flat.shape[1])])
    return out.reshape((t_nodes.size,) + v.shape[1:])


def tracking_data(model, trial: Trial, kinematics: Kinematics, moments: JointMoments, *,
                  cycle: tuple[float, float], n_intervals: int = 50, grf_body: str | None = None,
                  markers: Sequence[str] | None = None, foot_markers: Sequence[str] | None = None,
                  marker_weight: float = MARKER_WEIGHT, foot_marker_weight: float = FOOT_MARKER_WEIGHT,
                  threshold: float = 20.0) -> TrackingData:
    """The arrays of a tracking problem over one cycle, from a trial in the model's frame.

    Parameters
    ----------
    model : OsimModel or path
    trial : Trial
        Markers and force plates already in the model's frame (for the example model:
        ``myoforce.model.planar_frame.to_sagittal_plane``).
    kinematics : Kinematics
        IK of the trial (filtered): initial guess and reference.
    moments : JointMoments
        ID of the same kinematics with the trial's plates: initial guess of ``tau``.
    cycle : (float, float), s
        Start and end (e.g. foot strike to foot strike).
    n_intervals : int
        Mesh intervals (uniform).
    grf_body : str, optional
        The body the plates are applied to; default: the one body the plate assignment chose.
    markers : sequence of str, optional
        Markers to track (default: every model marker present in the trial).
    foot_markers : sequence of str, optional
        Markers weighted ``foot_marker_weight`` (default: the markers of ``grf_body``).

    Raises
    ------
    ModelError
        No plate contact assigned to a foot within the cycle, or several bodies when ``grf_body``
        is not given.
    ValueError
        A cycle outside the kinematics, fewer than 2 intervals.
    """
    from ..model.external_loads import applied_loads, assign_plates, plates_from_trial
    from ..model.osim import as_model

    m = as_model(model)
    t0, t1 = map(float, cycle)
    if n_intervals < 2:
        raise ValueError(f"n_intervals must be >= 2, got {n_intervals}")
    if not (kinematics.time[0] - 1e-9 <= t0 < t1 <= kinematics.time[-1] + 1e-9):
        raise ValueError(f"cycle {t0:.4g}-{t1:.4g} s is not inside the kinematics "
                         f"({kinematics.time[0]:.4g}-{kinematics.time[-1]:.4g} s)")
    nodes = np.linspace(t0, t1, n_intervals + 1)
    names = tuple(c.name for c in m.coordinates)
    cols = [kinematics.names.index(c) for c in names]
    q = _interp(nodes, kinematics.time, kinematics.coordinates.values[:, cols])
    qd = _interp(nodes, kinematics.time, kinematics.speeds.values[:, cols])
    qdd = _interp(nodes, kinematics.time, kinematics.accelerations.values[:, cols])
    tau = _interp(nodes, moments.moments.time, moments.moments.select(list(names)).values)

    plates = plates_from_trial(trial)
    assignments = assign_plates(m, kinematics.coordinates, plates, threshold=threshold)
    time, loads = applied_loads(plates, assignments, threshold)
    bodies = sorted({body for _, body in loads})
    if grf_body is None:
        if len(bodies) != 1:
            raise ModelError(f"tracking_data: plates are applied to {bodies or 'no body'}; give grf_body")
        grf_body = bodies[0]
    force = np.zeros((time.size, 3))
    torque = np.zeros((time.size, 3))
    point = np.full((time.size, 3), np.nan)
    for (plate, body), d in loads.items():
        if body != grf_body:
            continue
        on = np.abs(d["force"]).sum(axis=1) > 0
        force += d["force"]
        torque += d["torque"]
        point[on] = d["point"][on]
    f_nodes = _interp(nodes, time, force)
    stance = f_nodes[:, 1] > threshold
    if not stance.any():
        raise ModelError(f"tracking_data: no ground reaction on {grf_body!r} within {t0:.4g}-{t1:.4g} s")
    ok = np.isfinite(point[:, 0])
    p_nodes = _interp(nodes, time[ok], point[ok])
    tq_nodes = _interp(nodes, time, torque)
    f_nodes[~stance] = 0.0
    tq_nodes[~stance] = 0.0

    mk = trial.markers
    wanted = list(markers) if markers is not None else [n for n in m.marker_names if n in mk.labels]
    absent = [n for n in wanted if n not in mk.labels or n not in m.marker_names]
    if absent:
        raise ModelError(f"tracking_data: markers {absent} are not both in the model and in the trial")
    xyz = np.stack([_interp(nodes, mk.time, mk.values[:, mk.labels.index(n)]) for n in wanted], axis=1)
    if foot_markers is None:
        foot_markers = [x.name for x in m.markers if x.body == grf_body]
    weights = np.array([foot_marker_weight if n in foot_markers else marker_weight for n in wanted])
    return TrackingData(nodes, names, tuple(wanted), xyz, weights, grf_body, f_nodes, p_nodes, tq_nodes,
                        stance, q, qd, qdd, tau)


# --------------------------------------------------------------------------------------------- #
# the NLP (CasADi worker)


def marker_cost(tr, data: TrackingData, unit: float = 1e3):
    """The weighted trapezoidal mean of the sagittal (x, y) marker errors, in ``unit`` per m squared
    (1e3: mm), and the function ``q -> markers`` used (CasADi)."""
    ca = import_casadi()
    defn = tr.definition
    pts = [defn.marker(name) for name in data.marker_names]
    fn = tr.skel.point_positions(pts).map(tr.nn)
    mk = fn(tr.Q)  # (3, n_nodes * n_markers), node-major blocks
    target = np.transpose(data.markers, (2, 0, 1)).reshape(3, -1)
    valid = np.isfinite(target)
    w = np.tile(np.asarray(data.marker_weights, dtype=float), tr.nn)[None, :] * valid
    w[2, :] = 0.0  # sagittal plane: x, y only
    qw = np.repeat(tr.weights, len(pts))[None, :]
    err = (mk - ca.DM(np.where(valid, target, 0.0))) * unit
    return ca.sum2(ca.sum1(ca.DM(w * qw) * err ** 2)), fn


def marker_positions(fn, q: np.ndarray, n_markers: int) -> np.ndarray:
    """Markers (n_nodes, n_markers, 3) of ``fn`` (from :func:`marker_cost`) at ``q`` (n_nodes, n)."""
    return np.asarray(fn(q.T)).reshape(3, q.shape[0], n_markers).transpose(1, 2, 0)


def ground_reaction_model(tr, data: TrackingData, mode: str, contact_margins, still_speed: float,
                          location_guess=None):
    """The ground reaction of a tracking problem: controls at the measured centre of pressure
    (``"measured_grf"``) or at a foot point held on the ground over the contact nodes
    (``"contact"``, elsewhere in the stance at the centre of pressure).

    Returns
    -------
    dict: ``F`` (3, n_nodes) and its variables ``F_var``, ``point`` (3, n_nodes), ``torque``
    (3, n_nodes) array, ``on`` (n_nodes,) bool contact nodes, and in the contact mode the
    variables ``location``, ``ground`` and their guesses ``location0``, ``ground0``.
    """
    ca = import_casadi()
    nn = tr.nn
    cop = np.nan_to_num(np.asarray(data.grf_point, dtype=float)).T
    out = {"on": np.zeros(nn, dtype=bool)}
    if mode == "contact":
        loc0, ground0 = _contact_point_guess(tr.skel, data)
        if location_guess is not None:
            loc0 = np.asarray(location_guess[0], dtype=float)
            ground0 = np.append(np.asarray(location_guess[1], dtype=float)[:2], 0.0)
        st = _contact_nodes(data, contact_margins, tr.skel, loc0, still_speed)
        pos, R_C, P_C = tr.point_contact(data.grf_body, st)
        on = out["on"]
        on[st] = True
        point = ca.horzcat(*[pos[:, k] if on[k] else ca.DM(cop[:, k]) for k in range(nn)])
        torque = np.where(on[None, :], 0.0, data.grf_torque.T)
        out.update(location=R_C, ground=P_C, location0=loc0, ground0=ground0)
    elif mode == "measured_grf":
        point, torque = ca.DM(cop), np.asarray(data.grf_torque, dtype=float).T
    else:
        raise ValueError(f"mode must be 'measured_grf' or 'contact', got {mode!r}")
    F, F_var = tr.ground_reaction(data.grf_body, data.stance, point, torque)
    out.update(F=F, F_var=F_var, point=point, torque=torque)
    return out


def solve_tracking(definition: MultibodyDefinition, data: TrackingData,
                   options: TrackingOptions = TrackingOptions()) -> TrackingSolution:
    """Solve the torque-driven tracking problem (see the module docstring) with IPOPT.

    Parameters
    ----------
    definition : MultibodyDefinition
        The model (``data.coordinates`` must be its coordinates, same order).
    data : TrackingData
    options : TrackingOptions

    Returns
    -------
    TrackingSolution
        ``success`` only for IPOPT's "Solve_Succeeded"; otherwise the last iterate with its status
        and the per-node violations.
    """
    if tuple(data.coordinates) != tuple(definition.coordinates):
        raise ValueError(f"data coordinates {data.coordinates} differ from the model's {definition.coordinates}")
    if options.mode not in ("measured_grf", "contact"):
        raise ValueError(f"TrackingOptions.mode must be 'measured_grf' or 'contact', got {options.mode!r}")
    from .gait_nlp import SCALE, GaitTranscription, MusculoskeletalModel

    ca = import_casadi()
    # the joint torques are the "reserves" of the transcription, scaled by 100 N*m and unbounded
    tr = GaitTranscription(MusculoskeletalModel(definition), data.n_nodes, time=data.time, base_forces=True,
                           reserve_force=SCALE["tau"])
    n, nn = tr.n, tr.nn
    grf = ground_reaction_model(tr, data, options.mode, options.contact_margins, options.still_speed)
    tr.dynamics()
    j_markers, markers_fn = marker_cost(tr, data)
    F = grf["F"]
    cost = (j_markers + options.grf_weight * tr.mean((F[:2, :] - ca.DM(data.grf_force[:, :2].T)) ** 2)
            + options.acceleration_weight * tr.mean(tr.QDD ** 2) + options.jerk_weight * tr.rate(tr.QDD))
    if tr.TB is not None:
        cost = cost + options.residual_weight * tr.mean(tr.TB ** 2)
    if tr.TR is not None:
        cost = cost + options.torque_weight * tr.mean(tr.TR ** 2)
    stance = np.asarray(data.stance, dtype=bool)
    initial = {tr.Q: data.q.T, tr.QD: data.qd.T, tr.QDD: data.qdd.T}
    if tr.TB is not None:
        initial[tr.TB] = data.tau[:, tr.base].T
    if tr.TR is not None:
        initial[tr.TR] = data.tau[:, tr.joint].T
    if stance.any():
        initial[grf["F_var"]] = data.grf_force[stance, :2].T
    if options.mode == "contact":
        initial[grf["location"]] = grf["location0"][:2]
        initial[grf["ground"]] = grf["ground0"][:2]
    scale_cost = 1e-3
    res = tr.solve(cost, initial, tolerance=options.tolerance, max_iterations=options.max_iterations,
                   print_level=options.print_level, cost_scale=scale_cost)
    val = res.value
    qv, qdv, qddv = (tr.values(val, x, n) for x in (tr.Q, tr.QD, tr.QDD))
    tau = np.zeros((nn, n))
    if tr.TB is not None:
        tau[:, tr.base] = tr.values(val, tr.TB, len(tr.base))
    if tr.TR is not None:
        tau[:, tr.joint] = tr.values(val, tr.TR, len(tr.joint))
    viol = tr.violations(val)
    defects = np.maximum(viol["q defects (rad, m)"], viol["qd defects (rad/s, m/s)"])[:-1]
    extra = {}
    if options.mode == "contact":
        extra = {"contact_location": np.append(np.asarray(val(grf["location"])).ravel(), 0.0),
                 "contact_ground": np.asarray(val(grf["ground"])).ravel()}
    return TrackingSolution(data.time, data.coordinates, qv, qdv, qddv, tau, tr.values(val, F, 3),
                            marker_positions(markers_fn, qv, len(data.marker_names)), res.success, res.status,
                            res.iterations, res.solve_time, res.build_time, float(val(cost)), defects,
                            viol["dynamics (N*m, N)"], tr.values(val, grf["point"], 3), np.asarray(grf["torque"]).T.copy(),
                            options, **extra)


def _contact_nodes(data: TrackingData, margins, skel, location, still_speed: float) -> list[int]:
    """The stance nodes where the contact is enforced.

    ``margins = (a, b)`` s: from ``a`` after the first stance node to ``b`` before the last one
    ((0, 0): the whole stance). ``"still"``: from the first to the last stance node where the
    initial contact point, moved by the IK, has a horizontal speed below ``still_speed``.
    """
    idx = np.flatnonzero(data.stance)
    if isinstance(margins, str):
        if margins != "still":
            raise ValueError(f"contact_margins must be (after_strike, before_off) in s or 'still', got {margins!r}")
        pt = skel.body_point(data.grf_body)
        loc = np.append(np.asarray(location, dtype=float)[:2], 0.0)
        speed = np.array([np.hypot(*np.asarray(pt(data.q[k], data.qd[k], loc)[1]).ravel()[:2]) for k in idx])
        slow = np.flatnonzero(speed < still_speed)
        keep = np.zeros(idx.size, dtype=bool)
        if slow.size:
            keep[slow[0]:slow[-1] + 1] = True
    else:
        t = data.time[idx]
        keep = (t >= t[0] + float(margins[0]) - 1e-12) & (t <= t[-1] - float(margins[1]) + 1e-12)
    if keep.sum() < 2:
        raise ValueError(f"contact_margins {margins!r} leave fewer than 2 contact nodes in the "
                         f"{data.time[idx[-1]] - data.time[idx[0]]:.3f} s stance")
    return [int(k) for k in idx[keep]]


def _contact_point_guess(skel, data: TrackingData) -> tuple[np.ndarray, np.ndarray]:
    """Initial contact point: the mean measured centre of pressure over the stance, expressed in the
    foot frame at each stance node of the IK and averaged (location, m), and its mean ground position."""
    pose = skel.body_pose(data.grf_body)
    locs = []
    for k in np.flatnonzero(data.stance):
        r, o = (np.asarray(x) for x in pose(data.q[k]))
        locs.append(r.T @ (data.grf_point[k] - o.ravel()))
    loc = np.mean(locs, axis=0)
    pt = skel.body_point(data.grf_body)
    ground = np.mean([np.asarray(pt(data.q[k], data.qd[k], np.append(loc[:2], 0.0))[0]).ravel()
                      for k in np.flatnonzero(data.stance)], axis=0)
    return loc, ground


def tracking_metrics(solution: TrackingSolution, data: TrackingData,
                     rotational: Sequence[bool]) -> Mapping[str, float]:
    """The paper's metrics of a tracking solution against the data.

    Returns
    -------
    dict
        ``joint_angle_rmse_deg``: RMSE over the nodes and the rotational coordinates (pelvis tilt
        and joint angles) vs IK; ``per_coordinate_rmse``: each coordinate's (deg or mm);
        ``pelvis_translation_rmse_mm``: over the translational coordinates; ``grf_rmse_N``: over
        the nodes of the x and y force components vs the measured GRF; ``grf_r2``; ``marker_rmse_mm``
        (sagittal x, y); ``iterations``, ``solve_time_s``.
    """
    rot = np.asarray(rotational, dtype=bool)
    dq = solution.q - data.q
    per = {c: float(np.sqrt(np.mean(dq[:, k] ** 2)) * (180 / np.pi if rot[k] else 1e3))
           for k, c in enumerate(data.coordinates)}
    f_err = solution.grf_force[:, :2] - data.grf_force[:, :2]
    f_meas = data.grf_force[:, :2]
    ss_res = float(np.sum(f_err ** 2))
    ss_tot = float(np.sum((f_meas - f_meas.mean(axis=0)) ** 2))
    m_err = (solution.markers - data.markers)[:, :, :2]
    return {
        "joint_angle_rmse_deg": float(np.degrees(np.sqrt(np.mean(dq[:, rot] ** 2)))),
        "pelvis_translation_rmse_mm": float(1e3 * np.sqrt(np.mean(dq[:, ~rot] ** 2))) if (~rot).any() else float("nan"),
        "grf_rmse_N": float(np.sqrt(np.mean(f_err ** 2))),
        "grf_r2": 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan"),
        "marker_rmse_mm": float(1e3 * np.sqrt(np.nanmean(np.sum(m_err ** 2, axis=2)))),
        "per_coordinate_rmse": per,
        "iterations": solution.iterations,
        "solve_time_s": solution.solve_time,
    }
