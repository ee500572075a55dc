"""Shared by graspbed's Python tests: where the package and the graspbed binary come from.

The package: an installed graspbed (`pip install .`, as CI does) when there is one, else the
checkout's python/ folder, whose pure-Python modules (graspbed.serve, graspbed.datasets) work
without the compiled extension.

The binary: $GRASPBED_BIN, else the checkout's target/release/graspbed (`cargo build
--release`), else a `graspbed` on PATH (the wheel's console script).
"""

import importlib.util
import os
import shutil
import sys
from pathlib import Path

import pytest

PYTHON_DIR = Path(__file__).resolve().parents[1]
REPO = PYTHON_DIR.parent

if importlib.util.find_spec("graspbed") is None:
    sys.path.insert(0, str(PYTHON_DIR))


@pytest.fixture(scope="session")
def graspbed_bin() -> str:
    """The graspbed command the tests drive."""
    for candidate in (os.environ.get("GRASPBED_BIN"), REPO / "target" / "release" / "graspbed"):
        if candidate and Path(candidate).is_file():
            return str(candidate)
    found = shutil.which("graspbed")
    if found:
        return found
    pytest.fail("no graspbed binary: build it with `cargo build --release` or set GRASPBED_BIN")


@pytest.fixture(scope="session")
def repo() -> Path:
    """The checkout's root (scenarios/, objects/, robots/)."""
    return REPO


@pytest.fixture(scope="session")
def package_env() -> dict:
    """The environment for a Python subprocess that must import the same graspbed as the
    tests (a model file that graspbed starts, say)."""
    import graspbed.serve

    root = str(Path(graspbed.serve.__file__).resolve().parents[1])
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
    return env
