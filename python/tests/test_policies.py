"""Grasp planners from Python: ``policy=`` takes a SPEC (``external:...`` started for real) or
a callable ``f(request) -> answer``; a callable's answer is read and validated as an external
planner's, and its failures are the trial's ``PlannerError``."""

import sys

import numpy as np
import pytest

import graspbed
from conftest import REPO


def top_down(request):
    """A top-down pinch over the best-scored point, closing along world y."""
    points, scores = request["points"], request["scores"]
    assert points.dtype == np.float32 and points.shape[1] == 3
    assert len(scores) == len(points)
    assert request["cameras"][0]["K"].shape == (3, 3)
    lo, hi = request["gripper"]["opening_range"]
    best = points[int(np.argmax(scores))]
    pose = np.eye(4)
    pose[:3, :3] = [[-1, 0, 0], [0, 1, 0], [0, 0, -1]]  # x, y (closing), z (approach: down)
    pose[:3, 3] = best
    return {"grasps": [{"matrix": pose, "width": np.float32(min(0.06, hi)), "score": 1.0}]}


def test_a_callable_planner_runs_its_grasps_in_physics(scenario):
    report = graspbed.run(scenario, policy=top_down, trials=3, seed=2)
    assert len(report.records) == 3
    assert {r["policy"] for r in report.records} == {"python:top_down"}
    executed = [r for r in report.records if r["executed"] is not None]
    assert executed, report.records
    tcp = executed[0]["executed"]["planned"]["grasp"]
    assert tcp["width"] == pytest.approx(0.06, abs=1e-6)


def test_a_callable_planners_bad_answers_are_planner_errors(scenario):
    def skewed(request):
        answer = top_down(request)
        answer["grasps"][0]["matrix"][:3, :3] *= 1.5
        return answer

    def raises(request):
        raise RuntimeError("no GPU here")

    for f, says in ((skewed, "not orthonormal"), (raises, "RuntimeError: no GPU here"),
                    (lambda r: [1, 2], "returns a dict")):
        report = graspbed.run(scenario, policy=f, trials=2, seed=2)
        for r in report.records:
            assert r["score"]["failure"] == "PlannerError", r
            assert says in r["error"], r["error"]


def test_policy_specs_and_comparisons_take_outside_planners(scenario):
    spec = f"external:{sys.executable} {REPO / 'examples' / 'reference_policy.py'}"
    report = graspbed.run(scenario, policy=spec, trials=2, seed=2)
    assert all(r["score"]["failure"] != "PlannerError" for r in report.records), report.records
    c = graspbed.compare(scenario, ["antipodal", spec, top_down], trials=2)
    assert {r["policy"] for r in c.rows if r["scenario"] != "overall"} == {
        "antipodal", spec, "python:top_down"}
    with pytest.raises(graspbed.ArgumentError, match="cannot start policy"):
        graspbed.run(scenario, policy="external:/no/such/planner", trials=1)
    with pytest.raises(graspbed.ArgumentError, match="unknown policy"):
        graspbed.run(scenario, policy="antipodall", trials=1)
    with pytest.raises(graspbed.ArgumentError, match="policy must be"):
        graspbed.run(scenario, policy=42, trials=1)


PLANNER_FILE = '''
import numpy as np
from graspbed.serve import serve_policy

def plan(request):
    for camera in request["cameras"]:
        assert camera["depth"].shape == (camera["height"], camera["width"]), camera["depth"].shape
        assert camera["depth"].dtype == np.float32 and (camera["depth"] > 0).any()
    assert request["points"].dtype == np.float32 and request["points"].shape[1] == 3
    best = request["points"][int(np.argmax(request["scores"]))]
    pose = np.eye(4)
    pose[:3, :3] = [[-1, 0, 0], [0, 1, 0], [0, 0, -1]]
    pose[:3, 3] = best
    # In the first camera's frame, as camera-cloud planners answer.
    in_camera = np.linalg.inv(request["cameras"][0]["pose"]) @ pose
    return {"frame": "cam0", "grasps": [{"matrix": in_camera, "width": 0.06, "score": 0.5}]}

serve_policy(plan, binary=True, depth=True, name="served_top_down")
'''


def test_a_planner_served_with_serve_policy_runs_as_a_callable_does(scenario, tmp_path):
    planner = tmp_path / "planner.py"
    planner.write_text(PLANNER_FILE)
    served = graspbed.run(scenario, policy=f"external:{sys.executable} {planner}", trials=2,
                          seed=2)
    called = graspbed.run(scenario, policy=top_down, trials=2, seed=2)
    for a, b in zip(served.records, called.records):
        assert a["error"] is None, a["error"]
        ga, gb = a["executed"]["planned"]["grasp"], b["executed"]["planned"]["grasp"]
        assert np.allclose(ga["tcp"]["xyz"], gb["tcp"]["xyz"], atol=1e-5), (ga, gb)
        assert a["score"]["held"] == b["score"]["held"]
