"""graspbed.env.GraspEnv: reset and step."""

import math

import numpy as np
import pytest

import graspbed
from graspbed.env import GraspEnv


def planned_grasp(scenario, trial):
    """The grasp graspbed's own policy executed in this trial (from a run's record)."""
    record = graspbed.run(scenario, trials=trial + 1).records[trial]
    return record, record["executed"]["planned"]["grasp"]


def test_reset_observes_the_scenarios_trial_and_step_executes_a_grasp(scenario):
    env = GraspEnv(scenario)
    obs, info = env.reset(seed=scenario.seed)
    assert info["trial"] == 0 and info["scenario"] == "mug_handle"
    assert obs["points"].shape == (2048, 3) and obs["points"].dtype == np.float32
    assert obs["normals"].shape == (2048, 3)
    assert obs["instruction"] == "Which part of the mug should I hold?"
    assert len(obs["depth"]) == len(obs["K"]) == len(obs["camera_pose"]) == 2
    assert obs["depth"][0].shape == (240, 320) and (obs["depth"][0] > 0).any()
    # The affordance policy's grasp of trial 0, replayed through the env, gives the same
    # outcome as in the run (the scene is the same seeded scene).
    record, grasp = planned_grasp(scenario, 0)
    _, reward, terminated, truncated, info = env.step({**grasp["tcp"], "width": grasp["width"]})
    assert terminated is True and truncated is False
    assert info["executed"]["outcome"] == record["executed"]["outcome"]
    assert reward == (1.0 if record["score"]["task_success"] else 0.0) == 1.0
    # The next reset is the next trial; a grasp high above the table holds nothing.
    obs, info = env.reset()
    assert info["trial"] == 1
    pose = np.eye(4)
    pose[:3, :3] = np.diag([1.0, -1.0, -1.0])  # TCP z (approach) pointing down
    pose[:3, 3] = [0.0, 0.0, 0.5]
    _, reward, *_, info = env.step({"pose": pose})
    assert reward == 0.0 and info["score"]["held"] is False


def test_bad_grasps_are_argument_errors(scenario):
    env = GraspEnv(scenario)
    with pytest.raises(graspbed.ArgumentError, match="reset"):
        env.step({"pose": np.eye(4)})
    env.reset()
    with pytest.raises(graspbed.ArgumentError, match="rigid transform"):
        env.step({"pose": np.full((4, 4), 2.0)})
    with pytest.raises(graspbed.ArgumentError, match="unit quaternion"):
        env.step({"xyz": [0, 0, 0.1], "quat_wxyz": [2, 0, 0, 0]})


def test_gymnasium_spaces_when_gymnasium_is_installed(scenario):
    gymnasium = pytest.importorskip("gymnasium")
    env = GraspEnv(scenario)
    assert isinstance(env, gymnasium.Env)
    obs, _ = env.reset(seed=3)
    assert env.observation_space["points"].contains(obs["points"])
    assert env.action_space["pose"].shape == (4, 4)
    assert math.isclose(env.action_space["width"].high, env._episodes.max_opening, rel_tol=1e-6)
