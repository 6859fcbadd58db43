"""musculotendon_geometry on gait2392 subject01 against OpenSim's own getLength/computeMomentArm.

Oracle: OpenSim 4.6 itself (``Muscle.getLength`` and ``Muscle.computeMomentArm``) on a separately
loaded copy of the model, and central differences of OpenSim path lengths for the velocities.
"""

from __future__ import annotations


import numpy as np
import pytest

from myoforce.data import Kinematics, TimeSeries
from myoforce.errors import ChannelError
from myoforce.model.geometry import clear_geometry_cache, musculotendon_geometry


def _load_kinematics(mot_path, osim_model, *, step=1) -> Kinematics:
    """Minimal test loader: OpenSim's TimeSeriesTable, degrees -> rad, speeds by np.gradient."""
    import opensim

    table = opensim.TimeSeriesTable(str(mot_path))
    in_deg = table.hasTableMetaDataKey("inDegrees") and table.getTableMetaDataAsString("inDegrees") == "yes"
    labels = list(table.getColumnLabels())
    t = np.array(table.getIndependentColumn())[::step]
    q = table.getMatrix().to_numpy()[::step].copy()
    cs = osim_model.getCoordinateSet()
    units = []
    for j, name in enumerate(labels):
        rotational = cs.get(name).getMotionType() == 1
        if rotational and in_deg:
            q[:, j] = np.deg2rad(q[:, j])
        units.append("rad" if rotational else "m")
    qd = np.gradient(q, t, axis=0)
    coords = TimeSeries(t, q, labels, units)
    return Kinematics(coords, coords.with_values(qd, units=[u + "/s" for u in units]),
                      coords.with_values(np.gradient(qd, t, axis=0), units=[u + "/s^2" for u in units]))


@pytest.fixture(scope="module")
def setup(shared_data):
    import opensim

    folder = shared_data("opensim-gait2392-subject01")
    model_path = folder / "OutputReference" / "subject01_simbody.osim"
    ref = opensim.Model(str(model_path))
    state = ref.initSystem()
    kin = _load_kinematics(folder / "opensim-results" / "subject01_walk1_ik.mot", ref)
    return model_path, ref, state, kin


def _pose(ref, state, kin, frame):
    cs = ref.getCoordinateSet()
    for j, name in enumerate(kin.coordinates.labels):
        cs.get(name).setValue(state, float(kin.coordinates.values[frame, j]), False)
    ref.realizePosition(state)


def test_walk_lengths_and_moment_arms_equal_opensim(setup):
    model_path, ref, state, kin = setup
    clear_geometry_cache()
    all_coords = [ref.getCoordinateSet().get(i).getName() for i in range(ref.getCoordinateSet().getSize())]
    g = musculotendon_geometry(model_path, kin, coordinates=all_coords, cache=False)
    # PROVENANCE.md: the IK has 121 frames; gait2392 has 92 muscles and 23 coordinates
    assert g.moment_arms.shape == (121, 92, 23)
    # (its speed is measured in benchmarks/bench_static_optimization.py, not asserted here: the brief's
    # rule, machines are noisy; under load this took 6 s)
    muscles = ref.getMuscles()
    cs = ref.getCoordinateSet()
    for frame in range(kin.coordinates.n_frames):
        _pose(ref, state, kin, frame)
        expected = [muscles.get(name).getLength(state) for name in g.muscles]
        # the same OpenSim path evaluation at the same pose: identical up to rounding
        np.testing.assert_allclose(g.lengths.values[frame], expected, rtol=0, atol=1e-12)
    # computeMomentArm costs ~0.2 ms per pair: check all 92 x 23 pairs at 4 frames spread over the walk
    worst = 0.0
    for frame in (0, 40, 80, 120):
        _pose(ref, state, kin, frame)
        for i, name in enumerate(g.muscles):
            mu = muscles.get(name)
            for k, c in enumerate(all_coords):
                worst = max(worst, abs(mu.computeMomentArm(state, cs.get(c)) - g.moment_arms[frame, i, k]))
    # acceptance: 1e-4 m; gait2392 has no wrapping surfaces, so both methods are exact derivatives and
    # agree to rounding (observed ~1e-16); 1e-9 m still leaves room for platform differences.
    assert worst < 1e-9, worst


def test_default_columns_are_spanned_independent_coordinates(setup):
    model_path, ref, state, kin = setup
    g = musculotendon_geometry(model_path, kin)
    # pelvis coordinates move every body rigidly, so no muscle spans them
    assert not any(c.startswith("pelvis") for c in g.coordinates)
    assert {"hip_flexion_r", "knee_angle_l", "ankle_angle_r", "lumbar_extension"} <= set(g.coordinates)
    k = g.coordinates.index("knee_angle_r")
    i = g.muscles.index("soleus_r")  # one-joint ankle muscle: no knee moment arm
    assert np.all(g.moment_arms[:, i, k] == 0.0)
    i = g.muscles.index("vas_int_r")  # knee extensor: spans the knee in every frame
    assert np.all(g.moment_arms[:, i, k] != 0.0)
    # conditional path points (gait2392 knee muscles) flag frames within 1 degree of their switch
    assert g.flagged.shape == (121, 92)


def test_velocities_are_the_time_derivative_of_length(setup):
    """v = -sum r qdot must equal dl/dt of OpenSim's path length along an analytic motion."""
    model_path, ref, state, kin = setup
    names = list(kin.coordinates.labels)
    q0 = kin.coordinates.values[30]
    t = np.linspace(0.0, 1.0, 21)
    amp = np.zeros(len(names))
    for c in ("hip_flexion_r", "knee_angle_r", "ankle_angle_r", "hip_adduction_l", "lumbar_bending"):
        amp[names.index(c)] = 0.2
    omega = 2 * np.pi
    q = q0 + amp * np.sin(omega * t)[:, None]
    qd = amp * omega * np.cos(omega * t)[:, None]
    coords = TimeSeries(t, q, names, kin.coordinates.units)
    k = Kinematics(coords, coords.with_values(qd, units=kin.speeds.units),
                   coords.with_values(np.zeros_like(q), units=kin.accelerations.units))
    g = musculotendon_geometry(model_path, k, cache=False)
    muscles = ref.getMuscles()
    cs = ref.getCoordinateSet()
    dt = 1e-6  # central difference in time: truncation ~dt^2 * l''' ~ 1e-12 m/s, rounding ~1e-16/1e-6 = 1e-10 m/s
    for f, tf in enumerate(t):
        lengths = []
        for sign in (1, -1):
            qq = q0 + amp * np.sin(omega * (tf + sign * dt))
            for j, name in enumerate(names):
                cs.get(name).setValue(state, float(qq[j]), False)
            ref.realizePosition(state)
            lengths.append(np.array([muscles.get(m).getLength(state) for m in g.muscles]))
        fd = (lengths[0] - lengths[1]) / (2 * dt)
        ok = ~g.flagged[f]  # a conditional path point switching inside +-dt makes l non-differentiable
        np.testing.assert_allclose(g.velocities.values[f, ok], fd[ok], rtol=0, atol=1e-8)


def test_cache_memory_and_disk(setup, tmp_path):
    model_path, ref, state, kin = setup
    clear_geometry_cache()
    cache_dir = tmp_path / "new" / "cache"  # created on first use
    a = musculotendon_geometry(model_path, kin, cache_dir=cache_dir)
    assert musculotendon_geometry(model_path, kin) is a
    assert len(list(cache_dir.glob("geometry-*.npz"))) == 1
    clear_geometry_cache()
    b = musculotendon_geometry(model_path, kin, cache_dir=cache_dir)  # from disk
    assert b is not a
    np.testing.assert_array_equal(b.moment_arms, a.moment_arms)
    np.testing.assert_array_equal(b.velocities.values, a.velocities.values)
    assert b.coordinates == a.coordinates and b.muscles == a.muscles
    # other kinematics content: another entry
    shifted = Kinematics(kin.coordinates.with_values(kin.coordinates.values + 0.01), kin.speeds, kin.accelerations)
    c = musculotendon_geometry(model_path, shifted)
    assert c is not a and not np.array_equal(c.lengths.values, a.lengths.values)


def test_opensim_model_and_osim_model_inputs(setup):
    import opensim

    from myoforce.model.osim import load_model

    model_path, ref, state, kin = setup
    short = Kinematics(*(ts.between(0.5, 0.6) for ts in (kin.coordinates, kin.speeds, kin.accelerations)))
    a = musculotendon_geometry(model_path, short, cache=False)
    b = musculotendon_geometry(opensim.Model(str(model_path)), short, cache=False)
    c = musculotendon_geometry(load_model(model_path), short, muscles=["soleus_r", "rect_fem_l"], cache=False)
    np.testing.assert_allclose(b.moment_arms, a.moment_arms, rtol=0, atol=1e-14)
    i = a.muscles.index("rect_fem_l")
    np.testing.assert_allclose(c.lengths.values[:, 1], a.lengths.values[:, i], rtol=0, atol=1e-14)


def test_bad_inputs_name_the_problem(setup):
    model_path, ref, state, kin = setup
    with pytest.raises(TypeError, match="Kinematics"):
        musculotendon_geometry(model_path, kin.coordinates)
    extra = kin.coordinates.values[:, :1]
    def with_extra(label, unit="rad"):
        ts = [x.with_values(np.hstack([x.values, extra]), labels=x.labels + (label,),
                            units=x.units + (unit + suffix,))
              for x, suffix in ((kin.coordinates, ""), (kin.speeds, "/s"), (kin.accelerations, "/s^2"))]
        return Kinematics(*ts)
    with pytest.raises(ChannelError, match="elbow_flex_r"):
        musculotendon_geometry(model_path, with_extra("elbow_flex_r"), cache=False)
    with pytest.raises(ChannelError, match="no_such_muscle"):
        musculotendon_geometry(model_path, kin, muscles=["soleus_r", "no_such_muscle"], cache=False)
    with pytest.raises(ChannelError, match="no_such_coordinate"):
        musculotendon_geometry(model_path, kin, coordinates=["no_such_coordinate"], cache=False)
    keep = [x for x in kin.coordinates.labels if x != "knee_angle_r"]
    partial = Kinematics(kin.coordinates.select(keep), kin.speeds.select(keep), kin.accelerations.select(keep))
    with pytest.raises(ChannelError, match="knee_angle_r"):
        musculotendon_geometry(model_path, partial, cache=False)
    with pytest.warns(Warning, match="knee_angle_r"):
        g = musculotendon_geometry(model_path, partial, missing_coordinates="default", cache=False)
    assert g.lengths.n_frames == kin.coordinates.n_frames
    deg = Kinematics(kin.coordinates.with_values(np.rad2deg(kin.coordinates.values), units="deg"),
                     kin.speeds, kin.accelerations)
    with pytest.raises(ValueError, match="expected unit 'rad'"):
        musculotendon_geometry(model_path, deg, cache=False)


def test_flags_mark_frames_near_conditional_path_point_switches(setup):
    import opensim

    model_path, ref, state, kin = setup
    g = musculotendon_geometry(model_path, kin)
    window = np.deg2rad(1.0)
    expected = np.zeros_like(g.flagged)
    muscles = ref.getMuscles()
    for i, name in enumerate(g.muscles):
        points = muscles.get(name).getGeometryPath().getPathPointSet()
        for k in range(points.getSize()):
            cond = opensim.ConditionalPathPoint.safeDownCast(points.get(k))
            if cond is None:
                continue
            q = kin.coordinates.channel(cond.getCoordinate().getName())
            for bound in (cond.get_range(0), cond.get_range(1)):
                expected[:, i] |= np.abs(q - bound) <= window
    assert expected.any()  # the walk does cross the knee switches (-25 and 10 degrees)
    np.testing.assert_array_equal(g.flagged, expected)  # gait2392 has no wrapping surfaces
