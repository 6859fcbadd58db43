"""Shared fixtures: where the real datasets are.

Real data live in ../shared/data/<dataset>/ (or $MYOFORCE_SHARED_DATA). When a dataset is absent
the tests that need it skip with the reason; when CI=true they fail instead, so that real-data
tests always run in CI.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

_REPO = Path(__file__).resolve().parents[1]


def pytest_configure(config):
    # OpenSim and CasADi cannot share a process (docs/decisions.md). Loading OpenSim first, for the
    # whole session, makes every CasADi computation in the suite go through the spawned worker of
    # myoforce.backends.call_with_casadi, whatever order the tests run in.
    from myoforce.backends import import_opensim

    import_opensim()


@pytest.fixture(scope="session")
def chromium() -> list[str]:
    """Headless Chromium (Debian's ``chromium``) as a command: the executable and its flags (no
    sandbox, GPU or network in the container). Skips without it; fails instead when CI=true, so that
    CI always renders the reports."""
    import shutil

    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        reason = "chromium not installed (apt-get install -y chromium)"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"CI=true but {reason}")
        pytest.skip(reason)
    return [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def shared_data_root() -> Path:
    env = os.environ.get("MYOFORCE_SHARED_DATA")
    return Path(env) if env else _REPO.parent / "shared" / "data"


@pytest.fixture(scope="session")
def shared_data():
    """``shared_data("knee-grand-challenge-GC5-PS") -> Path`` of that dataset folder."""

    def get(dataset: str) -> Path:
        folder = shared_data_root() / dataset
        if not folder.is_dir():
            reason = f"dataset {dataset!r} not found at {folder} (set MYOFORCE_SHARED_DATA)"
            if os.environ.get("CI", "").lower() == "true":
                pytest.fail(f"CI=true but {reason}")
            pytest.skip(reason)
        return folder

    return get


@pytest.fixture(scope="session")
def validation_harness():
    """``validation_harness("gc5")``: the module ``validation/gc5.py`` of the repository (the dataset
    harnesses live beside their scripts, outside the library)."""
    import importlib.util
    import sys

    def load(name: str):
        key = f"myoforce_validation_{name}"
        if key not in sys.modules:
            spec = importlib.util.spec_from_file_location(key, _REPO / "validation" / f"{name}.py")
            module = importlib.util.module_from_spec(spec)
            sys.modules[key] = module
            spec.loader.exec_module(module)
        return sys.modules[key]

    return load
