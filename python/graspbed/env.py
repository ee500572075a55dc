"""``graspbed.env.GraspEnv``: a scenario as a Gymnasium-style environment, one grasp per
episode.

``reset(seed=None)`` places, settles and renders the scenario's next trial (the same scene
``graspbed.run`` gives that trial) and returns ``(obs, info)`` with ``obs = {"points",
"normals", "instruction", "depth", "K", "camera_pose"}``: the target's sampled cloud (N x 3,
world frame), the instruction, and per camera its depth image (H x W, m), intrinsics (3 x 3)
and camera-to-world pose (4 x 4). ``step(grasp)`` executes ``grasp = {"pose": 4 x 4 TCP
pose}`` (or ``{"xyz": [x, y, z], "quat_wxyz": [w, x, y, z]}``) with an optional ``"width"``
(m, default fully open) and returns ``(obs, reward, terminated, truncated, info)``: reward
1.0 for a task success (held, contacts in the instruction's region) else 0.0, terminated
True, info the trial record (report.json's layout). ``reset(seed=s)`` restarts at trial 0
of the scenario with seed ``s``. With gymnasium installed the class is a ``gymnasium.Env``
with ``observation_space`` and ``action_space``.
"""

import numpy as np

from . import _graspbed
from ._graspbed import Scenario

try:  # Gymnasium is optional: the environment works without it.
    import gymnasium
    from gymnasium import spaces
except ImportError:
    gymnasium = None

__all__ = ["GraspEnv"]

_Base = gymnasium.Env if gymnasium is not None else object


class GraspEnv(_Base):
    """A scenario (a :class:`graspbed.Scenario` or a scenario file) as an environment."""

    metadata = {"render_modes": []}

    def __init__(self, scenario):
        if not isinstance(scenario, Scenario):
            scenario = Scenario.load(scenario)
        self.scenario = scenario
        self._seed = scenario.seed
        self._episodes = _graspbed.Episodes(scenario)
        self._trial = 0
        self._obs = None
        if gymnasium is not None:
            self.observation_space, self.action_space = self._spaces()

    def _spaces(self):
        n = self._episodes.points
        cloud = spaces.Box(-np.inf, np.inf, (n, 3), np.float32)
        cams = self._episodes.image_sizes
        observation = spaces.Dict({
            "points": cloud,
            "normals": spaces.Box(-1.0, 1.0, (n, 3), np.float32),
            "instruction": spaces.Text(max_length=1024),
            "depth": spaces.Tuple([spaces.Box(0.0, np.inf, hw, np.float32) for hw in cams]),
            "K": spaces.Tuple([spaces.Box(-np.inf, np.inf, (3, 3), np.float32) for _ in cams]),
            "camera_pose": spaces.Tuple(
                [spaces.Box(-np.inf, np.inf, (4, 4), np.float32) for _ in cams]),
        })
        action = spaces.Dict({
            "pose": spaces.Box(-np.inf, np.inf, (4, 4), np.float32),
            "width": spaces.Box(0.0, self._episodes.max_opening, (), np.float32),
        })
        return observation, action

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            if seed != self._seed:
                self._episodes = _graspbed.Episodes(self.scenario, seed)
                self._seed = seed
            self._trial = 0
        raw = self._episodes.observe(self._trial)
        self._trial += 1
        info = {"trial": raw.pop("trial"), "seed": raw.pop("seed"),
                "scenario": self.scenario.name}
        self._obs = raw
        return raw, info

    def step(self, grasp):
        if self._obs is None:
            raise _graspbed.ArgumentError("call reset() before step()")
        width = grasp.get("width")
        width = None if width is None else float(width)
        if "pose" in grasp:
            pose = np.asarray(grasp["pose"], dtype=np.float32).tolist()
            record = self._episodes.execute(pose=pose, width=width)
        else:
            record = self._episodes.execute(
                xyz=[float(v) for v in grasp["xyz"]],
                quat_wxyz=[float(v) for v in grasp["quat_wxyz"]], width=width)
        obs, self._obs = self._obs, None
        reward = 1.0 if record["score"]["task_success"] else 0.0
        return obs, reward, True, False, record
