"""Solvers that use muscle strengths follow each muscle's class (Thelen 2003 / Millard 2012)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from myoforce.data import JointMoments, MuscleParameters, MusculotendonGeometry, TimeSeries
from myoforce.errors import DataQualityWarning, SolverError
from myoforce.muscle import FiberForceLengthActiveMillard2012, FiberForceLengthActiveThelen2003
from myoforce.solvers import MuscleProblem, make_solver

N = 12
R = np.array([0.05, 0.03, 0.04])  # m, all on one side of the hinge


def _problem(muscle_class):
    t = np.arange(N) * 0.01
    names = ("a", "b", "c")
    # optimal fiber 0.1 m, tendon slack 0.2 m, no pennation, at rest: l_MT 0.32 m puts every fiber
    # at 1.2 optimal lengths, where the Thelen and Millard active curves differ
    geo = MusculotendonGeometry(TimeSeries(t, np.full((N, 3), 0.32), names, "m"),
                                TimeSeries(t, np.zeros((N, 3)), names, "m/s"),
                                np.broadcast_to(R.reshape(1, 3, 1), (N, 3, 1)).copy(), ("hinge",))
    tau = 20.0 + 5.0 * np.sin(np.linspace(0, np.pi, N))
    jm = JointMoments(TimeSeries(t, tau[:, None], ("hinge_moment",), "N*m"))
    mp = MuscleParameters(names, np.array([1000.0, 800.0, 900.0]), np.full(3, 0.1), np.full(3, 0.2), np.zeros(3),
                          np.full(3, 10.0), muscle_class=(muscle_class,) * 3)
    return MuscleProblem(joint_moments=jm, geometry=geo, muscles=mp)


def test_synergy_uses_the_millard_strength_for_millard_muscles():
    # expected strength: F_max f_L(1.2) (f_V(0) = 1, cos 0 = 1), the curve checked against
    # OpenSim's ActiveForceLengthCurve in tests/muscle/test_curves_millard2012.py; OpenSim
    # finalizes a rigid-tendon Millard muscle's active curve with minimum value 0
    fl_m = float(FiberForceLengthActiveMillard2012(minimum_value=0.0)(1.2))
    fl_t = float(FiberForceLengthActiveThelen2003()(1.2))
    assert abs(fl_m - fl_t) > 0.01  # the test can tell the two apart
    sol = make_solver("synergy").solve(_problem("Millard2012EquilibriumMuscle"))
    a, f = sol.activations.values, sol.forces.values
    on = a > 1e-3
    ratio = f[on] / (a[on] * np.broadcast_to([1000.0, 800.0, 900.0], a.shape)[on])
    # rtol 1e-9: forces are activations times the strength, computed in floating point
    np.testing.assert_allclose(ratio, fl_m, rtol=1e-9)


def test_synergy_refuses_an_unsupported_muscle_class():
    with pytest.raises(SolverError, match="DeGrooteFregly2016Muscle"):
        make_solver("synergy").solve(_problem("DeGrooteFregly2016Muscle"))


def test_phy1_says_it_uses_thelen_curves_on_millard_muscles():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        make_solver("phy1").solve(_problem("Millard2012EquilibriumMuscle"))
    assert any(issubclass(w.category, DataQualityWarning) and "Millard2012EquilibriumMuscle" in str(w.message)
               and "phy1" in str(w.message) for w in caught)
