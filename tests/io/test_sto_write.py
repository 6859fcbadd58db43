"""write_sto: files OpenSim 4.6 reads back (TimeSeriesTable and Storage), units in the header,
degrees on request, vector channels, atomic writes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from myoforce import TimeSeries
from myoforce.backends import import_opensim
from myoforce.errors import ChannelError
from myoforce.io import sto as sto_module
from myoforce.io.sto import read_sto, read_sto_header, write_sto

DEG = math.pi / 180.0


def opensim_table(path):
    osim = import_opensim()
    table = osim.TimeSeriesTable(str(path))
    return table, np.array(table.getIndependentColumn()), np.array(table.getMatrix().to_numpy())


def storage_columns(storage, labels):
    osim = import_opensim()
    out = []
    for label in labels:
        column = osim.ArrayDouble()
        storage.getDataColumn(label, column)
        out.append([column.get(i) for i in range(column.getSize())])
    return np.array(out).T


@pytest.fixture(scope="module")
def kinematics(shared_data):
    """Real coordinates in SI (rad and m): the GC5 IK output of trial ss1 and its model."""
    folder = shared_data("knee-grand-challenge-GC5-PS")
    return read_sto(folder / "PS_ngait_og_ss1_kinematics.mot"), folder / "model" / "GC5.osim"


def test_sto_write_radians_read_by_opensim(tmp_path, kinematics):
    ts, _ = kinematics
    out = tmp_path / "q.sto"
    write_sto(out, ts)
    table, time, values = opensim_table(out)
    assert list(table.getColumnLabels()) == list(ts.labels)
    np.testing.assert_array_equal(time, ts.time)
    np.testing.assert_array_equal(values, ts.values)  # shortest round-trip text: exact
    assert table.getTableMetaDataAsString("inDegrees") == "no"
    assert table.getTableMetaDataAsString("units").split("\t") == ["s", *ts.units]
    storage = import_opensim().Storage(str(out))
    assert not storage.isInDegrees()
    assert storage.getSize() == ts.n_frames
    np.testing.assert_array_equal(storage_columns(storage, ts.labels), ts.values)
    back = read_sto(out)
    assert back.labels == ts.labels and back.units == ts.units
    np.testing.assert_array_equal(back.values, ts.values)


def test_sto_write_degrees_read_by_opensim(tmp_path, kinematics):
    ts, model_file = kinematics
    out = tmp_path / "q.mot"
    write_sto(out, ts, in_degrees=True)
    header = read_sto_header(out)
    assert header["inDegrees"] == "yes"
    assert header["units"].split("\t") == ["s"] + ["deg" if u == "rad" else u for u in ts.units]
    _, _, values = opensim_table(out)
    rad = np.array(ts.units) == "rad"
    # rad -> deg is one multiplication (1 ulp); translations are written as they are
    np.testing.assert_allclose(values[:, rad], ts.values[:, rad] / DEG, rtol=2.3e-16, atol=1e-300)
    np.testing.assert_array_equal(values[:, ~rad], ts.values[:, ~rad])
    # OpenSim's own degree handling: Storage + the model's convertDegreesToRadians
    osim = import_opensim()
    model = osim.Model(str(model_file))
    model.initSystem()
    storage = osim.Storage(str(out))
    assert storage.isInDegrees()
    model.getSimbodyEngine().convertDegreesToRadians(storage)
    cs = model.getCoordinateSet()
    rotational = [x for x in ts.labels
                  if cs.get(x).getMotionType() == osim.Coordinate.Rotational]
    idx = [ts.index(x) for x in rotational]
    # deg -> rad -> deg: each conversion one rounding: 4 ulp in all
    np.testing.assert_allclose(storage_columns(storage, rotational), ts.values[:, idx],
                               rtol=4.5e-16, atol=1e-300)
    back = read_sto(out)  # ours: the units line says which columns are in deg
    assert back.units == ts.units
    np.testing.assert_allclose(back.values, ts.values, rtol=4.5e-16, atol=1e-300)


def test_sto_write_rotational_subset(tmp_path):
    ts = TimeSeries([0.0, 0.01], [[math.pi, math.pi / 2, 0.5], [0.0, -math.pi, 0.25]],
                    ["a", "b", "c"], ["rad", "rad", "m"])
    out = tmp_path / "s.sto"
    write_sto(out, ts, in_degrees=True, rotational=["a"])
    _, _, values = opensim_table(out)
    # hand derivation: pi rad = 180 deg; only "a" is converted
    np.testing.assert_allclose(values[:, 0], [180.0, 0.0], rtol=1e-15)
    np.testing.assert_array_equal(values[:, 1:], ts.values[:, 1:])
    back = read_sto(out)
    np.testing.assert_allclose(back.values, ts.values, rtol=4.5e-16)
    assert back.units == ("rad", "rad", "m")
    with pytest.raises(ChannelError, match=r"\['zz'\]"):
        write_sto(out, ts, in_degrees=True, rotational=["zz"])
    with pytest.raises(ValueError, match=r"must be in rad.*\['c'\]"):
        write_sto(out, ts, in_degrees=True, rotational=["c"])


def test_sto_write_vectors_and_nan(tmp_path):
    values = np.arange(2 * 2 * 3, dtype=float).reshape(2, 2, 3)
    values[1, 0, 2] = np.nan
    ts = TimeSeries([0.0, 0.5], values, ["F1", "F2"], "N", frame="opensim", name="forces",
                    missing="plate not loaded")
    out = tmp_path / "f.sto"
    write_sto(out, ts)
    assert "nan=plate not loaded\n" in out.read_text()  # the meaning of NaN is in the header
    table, _, back_values = opensim_table(out)
    assert list(table.getColumnLabels()) == ["F1_x", "F1_y", "F1_z", "F2_x", "F2_y", "F2_z"]
    np.testing.assert_array_equal(back_values, values.reshape(2, 6))  # NaN == NaN here
    storage = import_opensim().Storage(str(out))  # Storage reads NaN from a version=3 file
    assert storage.getName() == "forces" and storage.getSize() == 2
    np.testing.assert_array_equal(storage_columns(storage, ["F1_z"]).ravel(), [2.0, np.nan])
    back = read_sto(out)
    assert back.labels == ("F1_x", "F1_y", "F1_z", "F2_x", "F2_y", "F2_z")
    assert set(back.units) == {"N"}
    assert back.missing == "plate not loaded"


def test_sto_write_is_atomic(tmp_path, kinematics, monkeypatch):
    ts, _ = kinematics
    out = tmp_path / "keep.sto"
    out.write_text("old content\n")

    def boom(x):
        if boom.calls > 100:
            raise RuntimeError("disk full")
        boom.calls += 1
        return repr(x)

    boom.calls = 0
    monkeypatch.setattr(sto_module, "format_float", boom)
    with pytest.raises(RuntimeError, match="disk full"):
        write_sto(out, ts)
    assert out.read_text() == "old content\n"
    assert [p.name for p in tmp_path.iterdir()] == ["keep.sto"]


def test_sto_write_bad_arguments(tmp_path):
    ts = TimeSeries([0.0, 0.01], [[1.0], [2.0]], ["a"], "N")
    with pytest.raises(ValueError, match="kind='mot' but the file name 'x.sto'"):
        write_sto(tmp_path / "x.sto", ts, kind="mot")
    with pytest.raises(ValueError, match="kind must be"):
        write_sto(tmp_path / "x.sto", ts, kind="csv")
    with pytest.raises(TypeError):
        write_sto(tmp_path / "x.sto", ts.values)
    with pytest.raises(TypeError):
        write_sto(tmp_path / "x.sto", ts, in_degrees="yes")
    bad = TimeSeries([0.0], [[1.0]], ["a\tb"], "N")
    with pytest.raises(ValueError, match="tab"):
        write_sto(tmp_path / "x.sto", bad)
    assert not (tmp_path / "x.sto").exists()


def test_sto_write_speeds_in_degrees(tmp_path):
    ts = TimeSeries([0.0, 0.01], [[math.pi, 1.0], [-math.pi / 2, 2.0]], ["knee_angle_r", "v"],
                    ["rad/s", "m/s"], name="Speeds")
    out = tmp_path / "u.sto"
    write_sto(out, ts, in_degrees=True)
    assert read_sto_header(out)["units"].split("\t") == ["s", "deg/s", "m/s"]
    _, _, values = opensim_table(out)
    # hand derivation: pi rad/s = 180 deg/s
    np.testing.assert_allclose(values[:, 0], [180.0, -90.0], rtol=1e-15)
    back = read_sto(out)
    assert back.units == ("rad/s", "m/s")
    np.testing.assert_allclose(back.values, ts.values, rtol=4.5e-16)
