"""Shared fixtures: the shipped mug, hand and mug-handle scenario (found among the assets
embedded in the extension from any folder), loaded once per session."""

import os
import sys

import pytest

import graspbed

SCENARIO = "scenarios/mug_handle.toml"


@pytest.fixture(scope="session")
def mug():
    return graspbed.load_object("objects/mug_000")


@pytest.fixture(scope="session")
def hand():
    return graspbed.load_gripper("robots/franka_like")


@pytest.fixture(scope="session")
def scenario():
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
