"""Helpers of the hostile-input regression tests: build the corrupted inputs of
../shared/reliability-cases from the shared data (the cases' own files are not copied), run a
command in a subprocess with a time and memory limit, and check its one-line error."""

from __future__ import annotations

import os
import re
import resource
import shutil
import struct
import subprocess
import sys
from pathlib import Path

import pytest

from myoforce.io._c3d_check import check_signature, read_parameters

_REPO = Path(__file__).resolve().parents[2]


def c3d_parameter_offsets(path: Path, group: str, name: str) -> tuple[int, int]:
    """(file offset of the type byte, file offset of the first data byte) of GROUP:NAME."""
    header = check_signature(path)
    params, _ = read_parameters(path, header)
    p = params[(group, name)]
    data = path.read_bytes()
    name_len = abs(struct.unpack("b", data[p.byte:p.byte + 1])[0])
    type_at = p.byte + 2 + name_len + 2
    n_dims = data[type_at + 1]
    return type_at, type_at + 2 + n_dims


def copy_edited(src: Path, dest: Path, edits: dict[int, bytes]) -> Path:
    """``src`` copied to ``dest`` with bytes replaced at the given offsets."""
    blob = bytearray(src.read_bytes())
    for offset, value in edits.items():
        blob[offset:offset + len(value)] = value
    dest.write_bytes(bytes(blob))
    return dest


def _limits():
    resource.setrlimit(resource.RLIMIT_AS, (6 * 1024 ** 3, 6 * 1024 ** 3))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))


def run_limited(argv, cwd, timeout: float = 180.0) -> subprocess.CompletedProcess:
    """Run ``argv`` (``myoforce ...`` or ``python -c ...``) with a time limit and a 6 GB address
    space: a hang fails the test by TimeoutExpired, a runaway allocation fails inside the child."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(_REPO / "src") + os.pathsep + env.get("PYTHONPATH", "")
    if argv[0] == "myoforce":
        argv = [sys.executable, "-c", "import sys; from myoforce.cli import main; sys.exit(main(sys.argv[1:]))",
                *argv[1:]]
    return subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout,
                          preexec_fn=_limits, stdin=subprocess.DEVNULL)


ERROR = re.compile(r"^myoforce (\S+): error: (.*) \((\w+)\)$")


def one_error_line(proc: subprocess.CompletedProcess, *, names: str, cls=("InputFileError",)) -> str:
    """The run failed (exit 1) with exactly one error line of a typed error naming ``names``;
    every other stderr line is a one-line warning."""
    assert proc.returncode == 1, (proc.returncode, proc.stderr[-2000:])
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    errors = [ln for ln in lines if ": error:" in ln]
    assert len(errors) == 1, proc.stderr
    assert all(": warning:" in ln for ln in lines if ln not in errors), proc.stderr
    m = ERROR.match(errors[0])
    assert m and m.group(3) in cls, errors[0]
    assert names in m.group(2), errors[0]
    return m.group(2)


@pytest.fixture
def case_dir(tmp_path):
    """A scratch folder with an empty out/ (what the reproducers use)."""
    (tmp_path / "out").mkdir()
    return tmp_path


@pytest.fixture
def copy_from(shared_data):
    """``copy_from(dataset, relative_name, dest_folder) -> Path`` of the copy."""

    def copy(dataset: str, name: str, folder: Path) -> Path:
        src = shared_data(dataset) / name
        dest = folder / Path(name).name
        shutil.copy(src, dest)
        return dest

    return copy


@pytest.fixture(scope="session")
def tools():
    """The helpers above, for the test modules (conftest functions are not importable there)."""
    from types import SimpleNamespace

    return SimpleNamespace(c3d_parameter_offsets=c3d_parameter_offsets, copy_edited=copy_edited,
                           run_limited=run_limited, one_error_line=one_error_line)
