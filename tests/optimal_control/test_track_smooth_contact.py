"""Smooth sphere-on-ground contact (optimal_control.smooth_contact) against OpenSim's own force.

Oracle: OpenSim 4.6's SmoothSphereHalfSpaceForce on Moco's 2-D walking model (2D_gait.osim, four
spheres under the two feet), ``Force.getRecordValues`` after ``realizeDynamics``: the force on the
sphere's body (3) and its moment about the body origin (3), in ground. The states are random, with
the pelvis lowered until a sphere penetrates the ground by 1–10 mm so that most states load at
least one sphere (heel, forefoot, both feet, or none), at random speeds (σ 1 rad/s, m/s) so that the
Hunt–Crossley damping, the smoothing tanh terms and the friction branches (below and above the
transition velocity) are all exercised.

Tolerance 1e-9 N (and N*m): both sides evaluate the same double-precision formula (the
differences seen are below 1e-12 of forces up to 3e3 N).
"""

from __future__ import annotations

import numpy as np
import pytest

from myoforce.backends import call_with_casadi, import_opensim
from myoforce.model.multibody import contact_spheres, multibody_definition
from myoforce.model.osim import load_model
from myoforce.optimal_control.smooth_contact import evaluate_contact_forces

TOL = 1e-9


def _vec(v):
    return np.array([v.get(0), v.get(1), v.get(2)])


@pytest.fixture(scope="module")
def moco2d(shared_data):
    path = shared_data("opensim-gait10dof18musc") / "moco-example2DWalking" / "2D_gait.osim"
    m = load_model(path)
    return path, multibody_definition(m), contact_spheres(m)


def test_contact_spheres_are_read_from_the_model(moco2d):
    _, defn, spheres = moco2d
    assert [s.name for s in spheres] == ["contactHeel_r", "contactHeel_l", "contactFront_r", "contactFront_l"]
    heel = spheres[0]
    assert defn.bodies[heel.body].name == "calcn_r"
    assert heel.radius == pytest.approx(0.035) and heel.stiffness == pytest.approx(3067776)
    np.testing.assert_allclose(heel.plane_normal, [0, -1, 0], atol=1e-12)  # into the ground


def test_smooth_contact_forces_equal_opensim(moco2d):
    osim = import_opensim()
    path, defn, spheres = moco2d
    om = osim.Model(str(path))
    state = om.initSystem()
    cs = om.getCoordinateSet()
    forces = [osim.Force.safeDownCast(c) for c in om.getComponentsList()
              if c.getConcreteClassName() == "SmoothSphereHalfSpaceForce"]
    rng = np.random.default_rng(7)
    iy = defn.coordinates.index("pelvis_ty")
    qs, qds, ref, origins = [], [], [], []
    for _ in range(10):
        q = rng.uniform(-0.4, 0.4, defn.n_coordinates)
        qd = rng.normal(0.0, 1.0, defn.n_coordinates)
        depth = rng.uniform(0.001, 0.010)
        for i in range(cs.getSize()):
            cs.get(i).setValue(state, q[i], False)
            cs.get(i).setSpeedValue(state, qd[i])
        for ty in np.linspace(1.2, 0.4, 800):  # lower the pelvis until the lowest sphere is `depth` in
            cs.get(iy).setValue(state, ty, False)
            om.realizePosition(state)
            low = min(_vec(om.getBodySet().get(s.body).findStationLocationInGround(state, osim.Vec3(*s.location)))[1]
                      - s.radius for s in spheres)
            if low < -depth:
                q[iy] = ty
                break
        om.realizeDynamics(state)
        ref.append([[f.getRecordValues(state).get(i) for i in range(6)] for f in forces])
        origins.append([_vec(om.getBodySet().get(s.body).getPositionInGround(state)) for s in spheres])
        qs.append(q)
        qds.append(qd)
    ref, origins = np.array(ref), np.array(origins)
    force, point, _ = call_with_casadi(evaluate_contact_forces, defn, spheres, np.array(qs), np.array(qds))
    loaded = np.linalg.norm(ref[:, :, :3], axis=2) > 1.0
    assert loaded.sum() >= 8  # the states do load spheres
    np.testing.assert_allclose(force, ref[:, :, :3], atol=TOL, rtol=0)
    moment = np.cross(point - origins, force)
    np.testing.assert_allclose(moment, ref[:, :, 3:], atol=TOL, rtol=0)
