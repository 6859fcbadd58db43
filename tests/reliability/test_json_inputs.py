"""JSON inputs: a corrupted EMG-driven parameter file (``myoforce emg-driven predict --params``)
is refused at load, naming the file — the fuzz run of issue 12 (seed 1, cases 1228 and 1344) found
a NaN and a string in place of a number passing the loader and failing later as an untyped
ValueError that named no file — and a solve folder's solution.json read back by ``myoforce
report`` names itself when it is not JSON."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from myoforce.errors import InputFileError
from myoforce.pipeline.emg_driven import read_parameters
from myoforce.solvers import EMGDrivenParameters


def _params() -> EMGDrivenParameters:
    two = lambda v: np.array([v, v], dtype=float)  # noqa: E731
    return EMGDrivenParameters(
        muscles=("vasti", "hamstrings"), channels=("VL", "BF"), coefficient=np.array([0.6, 0.4]), damping=two(0.1),
        optimal_fiber_length_scale=two(1.0), tendon_slack_length_scale=two(1.0), gamma1=two(-0.6), gamma2=two(-0.3),
        shape_factor=two(-1.0), optimal_length_factor=two(0.15), delay_samples=20, emg_rate=1000.0,
        emg_peaks={"VL": 1.0, "BF": 1.0}, max_isometric_force=np.array([3000.0, 1500.0]),
        optimal_fiber_length=np.array([0.09, 0.11]), tendon_slack_length=np.array([0.30, 0.25]),
        pennation_angle_at_optimal=np.array([0.05, 0.2]), max_contraction_velocity=two(10.0),
        coordinates=("knee_angle_l",), identifiable=np.ones(2, bool))


def _file(tmp_path, text=None):
    p = tmp_path / "params.json"
    p.write_text(json.dumps(_params().payload()) if text is None else text)
    return p


def test_written_parameters_read_back(tmp_path):
    back = read_parameters(_file(tmp_path))
    np.testing.assert_array_equal(back.max_isometric_force, [3000.0, 1500.0])


@pytest.mark.parametrize("value, match", [
    ("NaN", "non-finite number NaN"),
    ("-Infinity", "non-finite number -Infinity"),
    ('"x"', "could not convert string to float"),
    ("1e308", r"damping\[0\] = 1e\+308 is beyond the plausible magnitude"),
])
def test_a_corrupt_number_is_refused_naming_the_file(tmp_path, value, match):
    text = json.dumps(_params().payload())
    corrupted = text.replace('"damping": [0.1', f'"damping": [{value}', 1)
    assert corrupted != text
    p = _file(tmp_path, corrupted)
    with pytest.raises(InputFileError, match=match) as info:
        read_parameters(p)
    assert str(p) in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("text", ["[1, 2]", '{"format": "myoforce-emg-driven-parameters", "parameters": []}',
                                  '{"format": "myoforce-emg-driven-parameters", "parameters": {"muscles": 3}}'])
def test_a_wrong_structure_is_refused_naming_the_file(tmp_path, text):
    with pytest.raises(InputFileError, match="params.json"):
        read_parameters(_file(tmp_path, text))


def test_a_fifo_is_refused_not_read(tmp_path):
    p = tmp_path / "params.json"
    os.mkfifo(p)
    with pytest.raises(InputFileError, match="named pipe"):
        read_parameters(p)


def test_report_folder_solution_json_not_json_names_the_file(tmp_path):
    """``myoforce report DIR`` reads a solve folder's solution.json back: garbage in it is one typed
    error naming that file (it was a JSONDecodeError naming nothing for metrics.json)."""
    from myoforce.pipeline.report_folder import read_solution_folder

    (tmp_path / "solution.json").write_bytes(b"\xff{not json")
    with pytest.raises(InputFileError, match="solution.json: cannot read"):
        read_solution_folder(tmp_path)
