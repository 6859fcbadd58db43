"""gait2392 subject01 walk: the collocation layer against a known answer, and a problem it cannot solve.

(a) With rigid tendons and no activation dynamics the OCP has no state: it separates into one
static optimization per collocation point. With OpenSim's static-optimization strength
(``muscle_model="opensim"``: Thelen2003 F_max f_L f_V cos φ, no passive force, minimum activation
0.01) and exponent 2 it is exactly the problem ``so-opensim`` solves per frame with its own
batched dual QP solver (which reproduces OpenSim 4.6's StaticOptimization, tests/solvers/
test_solver_gait2392.py). Acceptance of issue 14: activations within 0.02 RMS on the same frames.
Observed ~1e-4 (IPOPT stops at tol 1e-4 and stays strictly inside the bound 0.01 where the QP
solution sits on it).

(b) The same model with 5 % of its maximum isometric forces and no reserves cannot produce the
joint moments: the result must say so (success False with IPOPT's status) and name the
collocation points and coordinates whose generalized force is unmet.

The problem is built from the shared files with the model layer (our inverse dynamics of the
6 Hz-filtered IK, the GRF of subject01_walk1_grf.xml, our geometry, the weak residuals of
gait2392_SO_weak_Residual_Actuators.xml), not with the CLI.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from myoforce.errors import ConvergenceWarning

N_FRAMES = 40  # a window of the walk (0.5-1.15 s at 60 Hz): the comparison is on the same frames


def _problem(d, *, strength_scale=1.0, residuals=True, n_frames=N_FRAMES):
    from myoforce.data import JointMoments
    from myoforce.model.geometry import musculotendon_geometry
    from myoforce.model.id import floating_base_coordinates, inverse_dynamics, read_kinematics
    from myoforce.model.muscle_parameters import read_muscle_parameters
    from myoforce.model.osim import load_model
    from myoforce.solvers import MuscleProblem, model_coordinate_actuators, read_actuators_xml

    model = load_model(d / "OutputReference/subject01_simbody.osim")
    kin = read_kinematics(d / "opensim-results/subject01_walk1_ik.mot", model, lowpass=6.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        jm = inverse_dynamics(model, kin, grf=d / "subject01_walk1_grf.mot",
                              external_loads_xml=d / "subject01_walk1_grf.xml", lowpass=6.0)
        geo = musculotendon_geometry(model, kin)
    keep = slice(0, n_frames)
    from myoforce.data import Kinematics, MusculotendonGeometry, TimeSeries

    def cut(ts: TimeSeries) -> TimeSeries:
        return TimeSeries(ts.time[keep], ts.values[keep], ts.labels, ts.units, name=ts.name)

    geo = MusculotendonGeometry(cut(geo.lengths), cut(geo.velocities), geo.moment_arms[keep], geo.coordinates)
    kin = Kinematics(cut(kin.coordinates), cut(kin.speeds), cut(kin.accelerations))
    params = read_muscle_parameters(model)
    params = params.replace(max_isometric_force=params.max_isometric_force * strength_scale)
    base = floating_base_coordinates(model)
    acts = (model_coordinate_actuators(model.opensim_model, base)
            + (read_actuators_xml(d / "gait2392_SO_weak_Residual_Actuators.xml") if residuals else ()))
    return MuscleProblem(joint_moments=JointMoments(cut(jm.moments)), geometry=geo, muscles=params, kinematics=kin,
                         actuators=acts, floating_base=base)


SPECIAL_CASE = dict(tendon="rigid", activation_dynamics=False, muscle_model="opensim", passive_fiber_force=False)


@pytest.fixture(scope="module")
def gait(shared_data):
    return shared_data("opensim-gait2392-subject01")


def test_ocp_gait2392_special_case_equals_so_opensim(gait):
    from myoforce.solvers import make_solver

    problem = _problem(gait)
    so = make_solver("so-opensim", exponent=2).solve(problem)
    for scheme in ("hermite-simpson", "trapezoidal"):
        dyn = make_solver("dynamic-inverse", transcription=scheme, **SPECIAL_CASE).solve(problem)
        assert dyn.success.all(), dyn.message
        np.testing.assert_array_equal(dyn.time, so.time)
        d = dyn.activations.values - so.activations.values
        rms = float(np.sqrt(np.mean(d ** 2)))
        assert rms <= 0.02, (scheme, rms)          # issue 14 acceptance
        assert np.max(np.abs(d)) <= 0.05, scheme   # and no single muscle far off (observed ~1e-3)
        # without states every point is its own static optimization: excitation = activation
        np.testing.assert_array_equal(dyn.excitations.values, dyn.activations.values)
        assert np.abs(dyn.constraint_violation.values).max() < 1e-3  # N*m; IPOPT rows 1e-6 of the peak


def test_ocp_gait2392_too_weak_model_fails_loudly(gait):
    from myoforce.solvers import make_solver

    # 12 frames (0.18 s): IPOPT needs ~60 iterations to declare the strict problem infeasible
    problem = _problem(gait, strength_scale=0.05, residuals=False, n_frames=12)
    with pytest.warns(ConvergenceWarning, match="frames failed"):
        sol = make_solver("dynamic-inverse", tendon="rigid", max_iterations=200).solve(problem)
    ocp = sol.details["ocp"]
    assert not sol.success.all() and not ocp.success
    # IPOPT's own status of the strict problem, and the relaxed problem that locates the violations
    assert ocp.status not in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert sol.details["ipopt_status"] == ocp.status and ocp.status in sol.message
    assert ocp.relaxed
    bad = ocp.violations()
    assert bad and all(v["kind"] == "generalized force" and abs(v["value"]) > ocp.moment_tolerance for v in bad)
    # each violation names a collocation point (and its time) and a coordinate of the problem
    ph = ocp.phases[0]
    for v in bad:
        assert v["name"] in ph.coordinates and ph.time[v["point"]] == v["time"]
    assert f"at point {bad[0]['point']}" in sol.message and bad[0]["name"] in sol.message
    # the frames of those points are failed (status 2: infeasible), with the unmet moment reported
    failed = {int(np.argmin(np.abs(sol.time - v["time"]))) for v in bad}
    for k in failed:
        assert not sol.success[k] and sol.status[k] == 2
    assert np.all(np.isfinite(sol.activations.values))
    worst = bad[0]
    k = int(np.argmin(np.abs(sol.time - worst["time"])))
    j = sol.coordinates.index(worst["name"])
    assert abs(sol.constraint_violation.values[k, j]) > ocp.moment_tolerance
