"""Writers never write a non-finite value silently (docs/robustness.md, "NaN in inputs and outputs")."""

from __future__ import annotations

import numpy as np
import pytest

from myoforce.data import TimeSeries
from myoforce.errors import OutputError
from myoforce.io import read_sto, write_csv, write_sto


def _ts(missing=""):
    v = np.array([[1.0, 2.0], [np.nan, 3.0]])
    return TimeSeries([0.0, 0.01], v, ["knee_r_fx", "knee_r_fy"], "N", name="contact", missing=missing)


@pytest.mark.parametrize("writer, name", [(write_sto, "c.sto"), (write_csv, "c.csv")])
def test_undeclared_nan_is_refused_and_nothing_written(tmp_path, writer, name):
    out = tmp_path / name
    with pytest.raises(OutputError, match=rf"{name}: not written: column 'knee_r_fx' holds NaN at t = 0.01 s \(frame 2"):
        writer(out, _ts())
    assert list(tmp_path.iterdir()) == []  # no output, no temporary file


def test_declared_nan_is_written_with_its_meaning(tmp_path):
    out = tmp_path / "c.sto"
    write_sto(out, _ts("joint not loaded"))
    assert "nan=joint not loaded\n" in out.read_text()
    back = read_sto(out)
    assert back.missing == "joint not loaded" and np.isnan(back.values[1, 0])


def test_nan_in_an_input_sto(tmp_path):
    from myoforce.errors import InputFileError

    p = tmp_path / "ik.mot"
    p.write_text("Coordinates\nversion=1\ninDegrees=no\nendheader\ntime\tknee_angle_r\n0\t0.1\n0.01\tnan\n")
    with pytest.raises(InputFileError, match=r"ik.mot: line 7, column 'knee_angle_r': NaN"):
        read_sto(p)
    assert np.isnan(read_sto(p, allow_nan=True).values[1, 0])
