"""myoforce.data.limits: the one time-grid and value check of readers and stage entries."""

from __future__ import annotations

import numpy as np
import pytest

from myoforce.data import TimeSeries
from myoforce.data.limits import check_rate, check_series, check_time_grid, check_values
from myoforce.errors import InputDataError, InputFileError


def test_a_gait_trial_grid_passes():
    check_time_grid(np.arange(300) / 100.0, "t.mot")
    check_time_grid([5.083], "t.c3d")  # one frame


@pytest.mark.parametrize("time, match", [
    ([], "no samples"),
    ([0.0, np.nan, 0.2], r"sample 2: time is nan"),
    ([0.0, 0.1, 1e308], r"time 1e\+308 s is beyond \+-1e\+07 s"),
    ([0.0, 0.2, 0.1], r"time 0.1 s does not follow the previous 0.2 s"),
    ([0.0, 0.1, 0.1], r"does not follow"),
    ([0.0, 1.0, 1e5], r"spans 100000 s .* longer than the 86400 s limit"),
    ([0.0, 1e3], r"2 samples in 1000 s, a mean rate of 0.001 Hz outside"),
    ([0.0, 1e-12, 2e-12], r"mean rate of 1e\+12 Hz outside"),
    ([0.0, 1e-9, 1.0, 2.0], r"step 1e-09 s in a span of 2 s would need 2e\+09 samples"),
])
def test_bad_grids(time, match):
    with pytest.raises(InputFileError, match=match):
        check_time_grid(time, "t.mot")
    with pytest.raises(InputDataError, match="^kinematics: "):
        check_time_grid(time, "kinematics", from_file=False)


def test_locate_names_the_line():
    with pytest.raises(InputFileError, match="t.sto: line 12: time 0.1 s does not follow"):
        check_time_grid([0.0, 0.2, 0.1], "t.sto", locate=["line 10", "line 11", "line 12"])


@pytest.mark.parametrize("rate", [float("nan"), 0.0, 1e-40, float("inf"), -5.0, "abc", 1e7])
def test_bad_rates(rate):
    with pytest.raises(InputFileError, match="DataRate"):
        check_rate(rate, "t.trc", "header DataRate")
    assert check_rate("60", "t.trc", "header DataRate") == 60.0


def test_values():
    v = np.zeros((3, 2))
    check_values(v, ["a_moment", "b"], ["N*m", "1"], "id.sto")
    v[1, 0] = 2e6
    with pytest.raises(InputFileError, match=r"sample 2 \(t = 0.1 s\), column 'a_moment': 2e\+06 N\*m is beyond "
                                             r"the plausible range \+-1e\+06 N\*m"):
        check_values(v, ["a_moment", "b"], ["N*m", "1"], "id.sto", time=[0.0, 0.1, 0.2])
    v[1, 0] = 0.0
    v[2, 1] = np.nan
    check_values(v, ["a_moment", "b"], ["N*m", "1"], "id.sto")  # NaN allowed unless refused
    with pytest.raises(InputFileError, match="column 'b': NaN"):
        check_values(v, ["a_moment", "b"], ["N*m", "1"], "id.sto", allow_nan=False)
    v[2, 1] = np.inf
    with pytest.raises(InputFileError, match="infinite value"):
        check_values(v, ["a_moment", "b"], ["N*m", "1"], "id.sto")
    markers = np.zeros((2, 1, 3))
    markers[1, 0, 2] = 1.4e5  # 140 km: a marker read 1000x off
    with pytest.raises(InputFileError, match="point 'LASI' z: 140000 m"):
        check_values(markers, ["LASI"], ["m"], "t.c3d", what="point")


def test_check_series_names_the_series():
    ts = TimeSeries([0.0, 0.01, 0.02], np.array([[0.0], [np.nan], [0.0]]), ["knee_angle_r"], "rad", name="ik.mot")
    with pytest.raises(InputDataError, match=r"^ik.mot: sample 2 \(t = 0.01 s\), coordinate 'knee_angle_r': NaN"):
        check_series(ts, what="coordinate")
    check_series(ts, allow_nan=True)


def test_timeseries_missing_field():
    ts = TimeSeries([0.0], [[np.nan]], ["m"], "m", missing="marker not visible")
    assert ts.with_values([[1.0]]).missing == "marker not visible"  # derived series keep it
    with pytest.raises(ValueError, match="one-line"):
        TimeSeries([0.0], [[1.0]], ["m"], "m", missing="a\nb")
