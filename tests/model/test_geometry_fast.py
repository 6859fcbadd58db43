"""Moment arms from OpenSim's unit-tension equivalent forces ("forces") vs the lengthening-speed method.

The default geometry evaluation takes the moment arms of wrap-free paths from
``GeometryPath.addInEquivalentForces`` mapped to generalized forces by
``multiplyBySystemJacobianTranspose`` (one Jacobian-transpose product per group of muscles that
share no coordinate). The reference is the previous method, kept as ``method="speeds"``: unit
generalized speeds, ``realizeVelocity`` and ``-GeometryPath.getLengtheningSpeed``, itself checked
against OpenSim's ``computeMomentArm`` in test_geometry_gait2392.py / test_geometry_rajagopal.py.
Here, too, OpenSim's ``computeMomentArm`` is the independent oracle where the coupler matters.

Tolerances: both methods are exact derivatives of the same OpenSim path at the same pose, so they
differ only by rounding. The forces method takes each group's generalized forces as a difference of
running sums over <= 27 groups of unit-tension forces (each <= ~0.1 m about a coordinate, sum
<= ~3 m), i.e. ~1e-15 m of rounding (observed 1.8e-15 m on gait2392); 1e-12 m leaves a factor
~500 for other platforms. Velocities are sum_k r_k qdot_k with |qdot| < ~15 rad/s over <= 23
coordinates: 1e-11 m/s. Lengths come from the same getLength calls in both: 1e-12 m (the brief's
bound; observed identical).
"""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from myoforce.data import Kinematics, TimeSeries
from myoforce.errors import DataQualityWarning
from myoforce.model import geometry as G
from myoforce.model._geometry_topology import analyze_model
from myoforce.model.muscle_parameters import load_model_copy, model_muscles

WINDOW = np.deg2rad(1.0)


def _kinematics_from_table(table_path, osim_model, rows=slice(None), *, speeds_seed=None) -> Kinematics:
    """Coordinates from an OpenSim table (degrees -> rad when the header says so).

    Speeds: np.gradient of the coordinates, or (``speeds_seed``) random normal ones, so that every
    coordinate's moment-arm column enters the velocities.
    """
    import opensim

    table = opensim.TimeSeriesTable(str(table_path))
    in_deg = table.hasTableMetaDataKey("inDegrees") and table.getTableMetaDataAsString("inDegrees") == "yes"
    cs = osim_model.getCoordinateSet()
    labels, cols, units = [], [], []
    for j, lab in enumerate(table.getColumnLabels()):
        name = lab.split("/")[-2] if lab.startswith("/") else lab
        if not cs.contains(name):
            continue
        labels.append(lab)
        cols.append(j)
        units.append("rad" if cs.get(name).getMotionType() == 1 else "m")  # as the geometry reads it
    t = np.array(table.getIndependentColumn())[rows]
    q = table.getMatrix().to_numpy()[rows][:, cols].copy()
    if in_deg:
        for j, u in enumerate(units):
            if u == "rad":
                q[:, j] = np.deg2rad(q[:, j])
    if speeds_seed is None:
        qd = np.gradient(q, t, axis=0)
    else:
        qd = np.random.default_rng(speeds_seed).normal(scale=3.0, size=q.shape)
    coords = TimeSeries(t, q, labels, units)
    return Kinematics(coords, coords.with_values(qd, units=[u + "/s" for u in units]),
                      coords.with_values(np.zeros_like(q), units=[u + "/s^2" for u in units]))


def _both(model, kin, coordinates, missing="error"):
    """(speeds, forces) geometry of one loaded copy of ``model``, and its topology."""
    import opensim

    m, state, label, _ = load_model_copy(model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)
        ref = G._compute_loaded(m, state, label, kin, None, coordinates, missing, WINDOW, method="speeds")
        new = G._compute_loaded(m, state, label, kin, None, coordinates, missing, WINDOW, method="forces")
    topo = analyze_model(opensim, m, state, model_muscles(m))
    return ref, new, topo, m, state


def _assert_same(ref, new):
    assert new.muscles == ref.muscles and new.coordinates == ref.coordinates
    np.testing.assert_allclose(new.lengths.values, ref.lengths.values, rtol=0, atol=1e-12)
    np.testing.assert_allclose(new.moment_arms, ref.moment_arms, rtol=0, atol=1e-12)
    np.testing.assert_allclose(new.velocities.values, ref.velocities.values, rtol=0, atol=1e-11)
    np.testing.assert_array_equal(new.flagged, ref.flagged)
    # exactly 0 where a muscle does not span a coordinate, in both
    np.testing.assert_array_equal(new.moment_arms == 0, ref.moment_arms == 0)


@pytest.fixture(scope="module")
def gait2392(shared_data):
    import opensim

    folder = shared_data("opensim-gait2392-subject01")
    model_path = folder / "OutputReference" / "subject01_simbody.osim"
    probe = opensim.Model(str(model_path))
    kin = _kinematics_from_table(folder / "opensim-results" / "subject01_walk1_ik.mot", probe)
    cs = probe.getCoordinateSet()
    return model_path, kin, [cs.get(i).getName() for i in range(cs.getSize())]


def test_gait2392_forces_equal_speeds_all_frames_and_pairs(gait2392):
    model_path, kin, names = gait2392
    ref, new, topo, *_ = _both(model_path, kin, names)
    # PROVENANCE.md: 121 IK frames in opensim-results, 92 muscles, 23 coordinates; no wrapping
    assert new.moment_arms.shape == (121, 92, 23)
    # every gait2392 path qualifies, incl. the 6 quadriceps with a moving insertion (knee_angle) and
    # the knee/hip muscles with conditional points: all 92 go through the new method
    assert topo.force_exact.all() and not topo.has_wrap.any()
    _assert_same(ref, new)
    assert np.abs(new.moment_arms).max() > 0.05  # real moment arms, not two empty arrays


def test_gait2392_public_function_uses_forces(gait2392):
    model_path, kin, names = gait2392
    short = Kinematics(*(ts.between(0.8, 1.0) for ts in (kin.coordinates, kin.speeds, kin.accelerations)))
    m, state, label, _ = load_model_copy(model_path)
    ref = G._compute_loaded(m, state, label, short, None, None, "error", WINDOW, method="speeds")
    pub = G.musculotendon_geometry(model_path, short, cache=False)
    _assert_same(ref, pub)
    with pytest.raises(ValueError, match="method"):
        G._compute_loaded(m, state, label, short, None, None, "error", WINDOW, method="jacobian")


def test_moving_point_sharing_its_body_falls_back_to_speeds(gait2392):
    """A moving point next to a point on the same body: OpenSim's equivalent forces skip that
    segment although its length changes with the knee angle, so the path must not use them."""
    import opensim

    model_path, kin, names = gait2392
    osim_model = opensim.Model(str(model_path))
    path = osim_model.getMuscles().get("vas_int_r").getGeometryPath()
    tibia = osim_model.getBodySet().get("tibia_r")
    path.appendNewPathPoint("vas_int_r-extra", tibia, opensim.Vec3(0.0, -0.05, 0.0))
    osim_model.finalizeConnections()
    frames = Kinematics(*(ts.between(0.9, 1.0) for ts in (kin.coordinates, kin.speeds, kin.accelerations)))
    ref, new, topo, m, state = _both(osim_model, frames, names)
    i = topo.muscle_names.index("vas_int_r")
    assert not topo.force_exact[i] and topo.force_exact.sum() == 91
    _assert_same(ref, new)
    # oracle: the slope of OpenSim's own length of the modified path about the knee. OpenSim's
    # computeMomentArm is no oracle here: it maps the same equivalent forces, skips the segment
    # too and is off by ~0.01 m, which is why such paths keep the lengthening-speed method.
    mu = m.getMuscles().get("vas_int_r")
    knee = m.getCoordinateSet().get("knee_angle_r")
    k = new.coordinates.index("knee_angle_r")
    cs = m.getCoordinateSet()
    h = 1e-6  # central difference: truncation ~h^2 l'''/6 < 1e-13 m, rounding ~1e-16 m / h = 1e-10 m
    off, checked = 0.0, 0
    for f in range(frames.coordinates.n_frames):
        if new.flagged[f, i]:  # a conditional point switches within 1 degree: l(q) may have a kink
            continue
        lengths = []
        for dq in (h, -h, 0.0):
            for j, lab in enumerate(frames.coordinates.labels):
                cs.get(lab).setValue(state, float(frames.coordinates.values[f, j]), False)
            knee.setValue(state, knee.getValue(state) + dq, False)
            m.realizePosition(state)
            lengths.append(mu.getLength(state))
        assert abs(-(lengths[0] - lengths[1]) / (2 * h) - new.moment_arms[f, i, k]) < 1e-8, f
        off = max(off, abs(mu.computeMomentArm(state, knee) - new.moment_arms[f, i, k]))
        checked += 1
    assert checked >= 3
    assert off > 1e-3  # the equivalent forces would indeed have been wrong for this path


@pytest.fixture(scope="module")
def rajagopal(shared_data):
    import opensim

    folder = shared_data("opensim-rajagopal-walk-emg")
    model_path = folder / "subject_walk_scaled.osim"
    probe = opensim.Model(str(model_path))
    # 5 frames spread over coordinates.sto (radians, no mtp columns: held at their defaults)
    kin = _kinematics_from_table(folder / "coordinates.sto", probe, slice(0, 1350, 300), speeds_seed=1)
    cs = probe.getCoordinateSet()
    return model_path, kin, [cs.get(i).getName() for i in range(cs.getSize())]


def test_rajagopal_wrapping_and_coupler_unchanged(rajagopal):
    model_path, kin, names = rajagopal
    ref, new, topo, *_ = _both(model_path, kin, names, missing="default")
    # docs/geometry.md: 80 muscles, 42 with wrapping surfaces (central differences in both methods)
    assert topo.has_wrap.sum() == 42 and topo.force_exact.sum() == 38
    assert "knee_angle_r_beta" in new.coordinates  # asked for: the partial about the dependent one
    _assert_same(ref, new)


def test_coupled_knee_through_equivalent_forces(rajagopal, tmp_path_factory):
    """Wrap-free quadriceps on the patella (wraps removed in a copy): the coupled patellofemoral
    term f'(q) g_beta enters the knee moment arm. Oracles: the lengthening-speed method (unit
    speeds knee + f'(q) beta, no equivalent forces involved) and OpenSim's computeMomentArm (its
    own projection of the speeds onto the coupler constraint)."""
    import opensim

    model_path, kin, names = rajagopal
    muscles = ["recfem_r", "vasint_r", "vaslat_l"]
    # the copy is edited as XML (WrapSet.clearAndDestroy + finalizeConnections crashes OpenSim 4.6)
    tree = ET.parse(model_path)
    for name in muscles:
        (wraps,) = [el for el in tree.iter() if el.get("name") == name]
        for objects in wraps.iter("PathWrapSet"):
            for child in list(objects):
                objects.remove(child)
    edited = tmp_path_factory.mktemp("nowrap") / "subject_walk_scaled_nowrap.osim"
    tree.write(edited)
    ref, new, topo, m, state = _both(edited, kin, names, missing="default")
    rows = [topo.muscle_names.index(n) for n in muscles]
    assert topo.force_exact[rows].all()
    _assert_same(ref, new)
    kb = new.coordinates.index("knee_angle_r_beta")
    assert np.abs(new.moment_arms[:, rows[0], kb]).min() > 1e-3  # the patella term is not 0
    cs = m.getCoordinateSet()
    knee, beta = cs.get("knee_angle_r"), cs.get("knee_angle_r_beta")
    con = opensim.CoordinateCouplerConstraint.safeDownCast(m.getConstraintSet().get("patellofemoral_knee_angle_r_con"))
    k = new.coordinates.index("knee_angle_r")
    for f in (0, 2, 4):
        for j, lab in enumerate(kin.coordinates.labels):
            cs.get(lab.split("/")[-2]).setValue(state, float(kin.coordinates.values[f, j]), False)
        beta.setValue(state, con.getFunction().calcValue(opensim.Vector(1, knee.getValue(state))), False)
        m.realizePosition(state)
        for name, i in zip(muscles[:2], rows[:2]):
            expected = m.getMuscles().get(name).computeMomentArm(state, knee)
            # both exact derivatives incl. the coupler (computeMomentArm projects the speeds onto the
            # constraint); the coupler slope in ours is a 1e-7 central difference (error < 1e-9)
            assert abs(expected - new.moment_arms[f, i, k]) < 1e-8, (name, f)
