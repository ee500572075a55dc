"""Shared by graspbed's Python tests: where the package and the graspbed binary come from,
and the shipped mug, hand and mug-handle scenario.

The package: an installed graspbed (`scripts/test-python.sh` builds and installs the wheel)
when there is one, else the checkout's python/ folder, whose pure-Python modules
(graspbed.serve, graspbed.datasets) work without the compiled extension.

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
SCENARIO = "scenarios/mug_handle.toml"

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


# The compiled package's fixtures: the shipped assets, found among those embedded in the
# extension from any folder, loaded once per session.


@pytest.fixture(scope="session")
def mug():
    import graspbed

    return graspbed.load_object("objects/mug_000")


@pytest.fixture(scope="session")
def hand():
    import graspbed

    return graspbed.load_gripper("robots/franka_like")


@pytest.fixture(scope="session")
def scenario():
    import graspbed

    return graspbed.Scenario.load(SCENARIO)


@pytest.fixture(scope="session")
def console_script():
    """The `graspbed` command the wheel installed beside this interpreter."""
    path = os.path.join(os.path.dirname(sys.executable), "graspbed")
    assert os.path.exists(path), f"the wheel's console script is missing: {path}"
    return path


def without_timings(record):
    """A trial record without its wall-clock fields (the only ones that vary run to run)."""
    return {k: v for k, v in record.items() if k != "timings"}
