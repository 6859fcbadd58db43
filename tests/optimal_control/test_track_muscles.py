"""``myoforce track`` (muscle-driven tracking of markers, EMG and GRF, Moissenet et al. 2019) on one
equinus cycle with a tiny mesh (8 intervals), through the CLI.

Oracles:

* IPOPT's own status: "Solve_Succeeded" (exit status 0), not acceptable-level or the iteration
  limit;
* dynamic consistency checked by OpenSim, from the written files alone: OpenSim's inverse dynamics
  of the written kinematics, speeds, accelerations and ground reaction (applied at the written
  point) equals, on every joint coordinate, the sum over muscles of OpenSim's moment arm (its
  GeometryPath, ``model.geometry``) times the written musculotendon force. Tolerance: the problem
  uses polynomial moment arms fitted to OpenSim, so the two sides differ by sum_i |F_i| |Δr_i|;
  the fit's stated per-muscle moment-arm RMSE times 4 bounds |Δr_i| on the cycle's poses (the
  geometry test finds held-out errors of the size of the stated RMSE; its max is below 4x), plus
  1e-2 N*m for the NLP's dynamics tolerance (1e-6 on forces scaled by 100 N*m, with accelerations
  written to 17 digits);
* the identified strengths: the written maximum isometric forces are the scale factors times the
  model's (OpenSim's) values, and every scale factor lies within the stated bounds;
* the contact mode's invariant: the written contact point is the same ground point at every node
  of the contact window;
* the excitations of the EMG muscles follow their EMG: CC above 50 % — a 8-interval mesh (114 ms)
  resolves little of a 0.9 s cycle, so this is a sanity bound, far below the paper's 76.8 %
  (benchmarks/bench_track_muscles.py measures the paper's figures on the full mesh).
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from myoforce.cli import main as cli_main
from myoforce.data import Kinematics, TimeSeries
from myoforce.errors import InputFileError
from myoforce.io.sto import read_sto

N_INTERVALS = 8


@pytest.fixture(scope="module")
def tracked(shared_data, tmp_path_factory):
    d = shared_data("equinus-gait-moissenet2019")
    out = tmp_path_factory.mktemp("track") / "equinus01"
    rc = cli_main(["track", "--trial", str(d / "equinus01_out.c3d"), "--static", str(d / "static01_out.c3d"),
                   "--out", str(out), "--intervals", str(N_INTERVALS), "--contact-window", "still", "--no-progress"])
    return d, out, rc


def test_track_converges_and_writes_every_output_with_units(tracked):
    _, out, rc = tracked
    summary = json.loads((out / "track.json").read_text())
    assert rc == 0 and summary["success"] and summary["status"] == "Solve_Succeeded", summary["violation_report"]
    for name in ("kinematics", "speeds", "accelerations", "grf", "excitations", "activations", "forces",
                 "contact_forces", "strengths", "emg"):
        text = (out / f"{name}.sto").read_text()
        assert "units=" in text.split("endheader")[0], name
    assert (out / "report.html").stat().st_size > 10_000
    exc = read_sto(out / "excitations.sto")
    act = read_sto(out / "activations.sto")
    assert exc.n_frames == N_INTERVALS + 1 and exc.labels == act.labels
    # bounds [0.01, 1]: IPOPT may relax a bound by 1e-8 (bound_relax_factor) and the file keeps 17 digits
    assert np.all(exc.values >= 0.01 - 1e-7) and np.all(exc.values <= 1 + 1e-7)
    m = summary["metrics"]["result"]
    assert m["excitation_cc_percent"] > 50.0, m["emg"]


def test_track_solution_is_dynamically_consistent_with_opensim(tracked, tmp_path):
    from myoforce.model.external_loads import write_external_loads
    from myoforce.model.geometry import musculotendon_geometry
    from myoforce.model.id import inverse_dynamics
    from myoforce.model.osim import load_model

    _, out, rc = tracked
    assert rc == 0
    model = load_model(out / "scaled_model.osim")
    q = read_sto(out / "kinematics.sto")
    qd = read_sto(out / "speeds.sto")
    qdd = read_sto(out / "accelerations.sto")
    names = list(q.labels)
    units = ["rad" if model.coordinate(c).unit == "rad" else "m" for c in names]
    ts = lambda s, suffix: TimeSeries(q.time, s.select(names).values, names, [u + suffix for u in units],
                                      frame="opensim")
    kin = Kinematics(ts(q, ""), ts(qd, "/s"), ts(qdd, "/s^2"))
    grf = read_sto(out / "grf.sto")
    body = grf.labels[0].split("_force_")[0]
    loads = {("sol", body): {"force": grf.select([f"{body}_force_v{a}" for a in "xyz"]).values,
                             "point": grf.select([f"{body}_force_p{a}" for a in "xyz"]).values,
                             "torque": grf.select([f"{body}_torque_{a}" for a in "xyz"]).values}}
    xml, mot = write_external_loads(tmp_path, q.time, loads)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tau = inverse_dynamics(model, kin, grf=mot, external_loads_xml=xml, lowpass=None, filter_grf=False)
    forces = read_sto(out / "forces.sto")
    geo = musculotendon_geometry(model, kin, cache=False)
    muscles = list(geo.lengths.labels)
    F = forces.select(muscles).values
    joints = [c for c in geo.coordinates if not c.startswith("pelvis")]
    arms = geo.moment_arms[:, :, [list(geo.coordinates).index(c) for c in joints]]
    tau_muscles = np.einsum("tm,tmc->tc", F, arms)
    summary = json.loads((out / "track.json").read_text())
    rmse = np.array([summary["geometry_moment_arm_rmse_m"][m] for m in muscles])
    tol = 4.0 * np.abs(F) @ rmse + 1e-2
    err = np.abs(tau.moments.select(joints).values - tau_muscles)
    assert np.all(err <= tol[:, None]), (err.max(axis=0), tol.max())
    assert err.max() > 0  # the two sides are computed independently


def test_track_strengths_and_contact_point(tracked):
    from myoforce.model.muscle_parameters import read_muscle_parameters

    _, out, rc = tracked
    assert rc == 0
    summary = json.loads((out / "track.json").read_text())
    params = read_muscle_parameters(out / "scaled_model.osim")
    st = read_sto(out / "strengths.sto")
    fmax = dict(zip(params.names, params.max_isometric_force))
    lo, hi = summary["options"]["strength_bounds"]
    for k, m in enumerate(st.labels):
        assert lo - 1e-6 <= st.values[0, k] <= hi + 1e-6
        assert st.values[1, k] == pytest.approx(st.values[0, k] * fmax[m], rel=1e-12)
    c = read_sto(out / "contact_forces.sto")
    window = np.asarray(summary["contact_window_nodes"], dtype=int)
    assert window.size >= 2
    pts = c.values[window][:, 3:5]
    np.testing.assert_allclose(pts, np.repeat(pts[:1], len(window), axis=0), atol=1e-5)


def test_track_refuses_a_non_c3d_trial_and_a_missing_cycle(shared_data, tmp_path):
    from myoforce.pipeline.track import run_track

    d = shared_data("equinus-gait-moissenet2019")
    bad = tmp_path / "trial.trc"
    bad.write_text("not a c3d")
    with pytest.raises(InputFileError, match="C3D"):
        run_track(bad, out=tmp_path / "o1")
    with pytest.raises(InputFileError, match="cycle 7"):
        run_track(d / "equinus01_out.c3d", out=tmp_path / "o2", cycle=7)
    assert not (tmp_path / "o2").exists() or not any((tmp_path / "o2").iterdir())
