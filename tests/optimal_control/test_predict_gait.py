"""``myoforce predict-gait`` on the built-in model with a tiny mesh (8 intervals), through the CLI.

Oracles (laws the written files must obey, not numbers of an earlier run):

* IPOPT's own status "Solve_Succeeded" (exit status 0);
* the prescribed average speed: (pelvis_tx at the end - at the start) / duration from the written
  kinematics equals ``--speed`` (an equality constraint of the NLP, tolerance 1e-4 m on the
  displacement: IPOPT's constraint tolerance; the file keeps 17 digits);
* periodicity of a full cycle: the last written node equals the first in every coordinate but the
  forward translation (1e-4, the constraint tolerance);
* vertical momentum over a periodic cycle: the mean of the ground reaction plus the pelvis force
  along ground y equals the model's weight m g (Newton's second law integrated over the cycle,
  the momentum being periodic). Tolerance 5 % of m g: the trapezoidal mean over 8 intervals of
  forces that switch on and off within an interval is only first-order accurate, and the
  momentum is periodic only through the periodicity of q and qd (the body's segment velocities
  are nonlinear in them).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from myoforce.cli import main as cli_main
from myoforce.io.sto import read_sto

SPEED = 1.3


@pytest.fixture(scope="module")
def predicted(tmp_path_factory):
    out = tmp_path_factory.mktemp("predict") / "builtin"
    rc = cli_main(["predict-gait", "--speed", str(SPEED), "--out", str(out), "--intervals", "8", "--no-progress"])
    return out, rc


def test_predict_gait_converges_at_the_prescribed_speed_and_is_periodic(predicted):
    out, rc = predicted
    summary = json.loads((out / "prediction.json").read_text())
    assert rc == 0 and summary["status"] == "Solve_Succeeded", summary["max_violations"]
    q = read_sto(out / "kinematics.sto")
    tx = q.channel("pelvis_tx")
    duration = q.time[-1] - q.time[0]
    assert abs((tx[-1] - tx[0]) - SPEED * duration) <= 1e-4
    assert summary["speed_m_per_s"] == pytest.approx(SPEED, abs=1e-3)
    for k, c in enumerate(q.labels):
        if c != "pelvis_tx":
            assert abs(q.values[-1, k] - q.values[0, k]) <= 1e-4, c
    comp = summary["comparison_with_reference"]["per_coordinate"]
    assert set(comp) >= {"hip_flexion_r", "knee_angle_r", "ankle_angle_r"}


def test_predict_gait_vertical_momentum_balance(predicted):
    from myoforce.examples import example_model_path
    from myoforce.model.multibody import multibody_definition
    from myoforce.model.osim import load_model

    out, rc = predicted
    assert rc == 0
    defn = multibody_definition(load_model(example_model_path()))
    mass = sum(b.mass for b in defn.bodies)
    g = float(np.linalg.norm(defn.gravity))
    grf = read_sto(out / "grf.sto")
    fy = sum(grf.channel(c) for c in grf.labels if c.endswith("_force_vy"))
    pelvis = read_sto(out / "pelvis_forces.sto").channel("pelvis_ty_pelvis_force")
    t = grf.time
    mean = np.trapezoid(fy + pelvis, t) / (t[-1] - t[0])
    assert mean == pytest.approx(mass * g, rel=0.05)
