"""Scenarios and runs: the records equal those of `graspbed run` for the same seed."""

import json
import subprocess

import pytest

import graspbed
from conftest import SCENARIO, without_timings


def test_run_records_equal_the_command_lines_report(scenario, console_script, tmp_path):
    out = tmp_path / "report"
    subprocess.run(
        [console_script, "run", SCENARIO, "--trials", "3", "--seed", "5", "--no-pictures",
         "--out", str(out)],
        check=True, capture_output=True,
    )
    cli = json.loads((out / "report.json").read_text())
    report = graspbed.run(scenario, trials=3, seed=5)
    cli_records = [
        {"scenario": s["name"], "policy": c["policy"], "model": c["model"], **t}
        for s in cli["scenarios"] for c in s["cells"] for t in c["trials"]
    ]
    assert len(report.records) == 3
    assert [without_timings(r) for r in report.records] == [without_timings(r) for r in cli_records]
    # The rest of the document too, once the mean timings are dropped.
    strip = lambda doc: json.loads(json.dumps(doc), object_hook=lambda d: {
        k: v for k, v in d.items() if k not in ("timings", "mean_plan_ms", "mean_model_ms",
                                                "mean_trial_ms")})
    assert strip(report.json) == strip(cli)
    assert "mug_handle" in report.table and report.failed_scenarios == []


def test_scenario_from_fields_equals_the_file_it_describes(scenario):
    built = graspbed.Scenario(
        name="mug_handle", gripper="robots/franka_like",
        instruction="Which part of the mug should I hold?", seed=1, affordance="grasp",
        description=scenario.to_dict()["description"],
        object=[{"path": "objects/mug_000", "x": [-0.02, 0.02], "y": [-0.02, 0.02],
                 "yaw_deg": [-30.0, 30.0]}],
        camera=[{"azimuth_deg": 45.0, "elevation_deg": 35.0},
                {"azimuth_deg": -45.0, "elevation_deg": 35.0}],
        sensor={"noise": "kinect"},
        expect={"min_success_rate": 0.8, "min_task_success_rate": 0.8},
    )
    a, b = built.to_dict(), scenario.to_dict()
    for d in (a, b):
        d.pop("file"), d.pop("affordance_line"), d["model"].pop("line"), d["policy"].pop("line")
    assert a == b
    # Same scenario, same seeded trials: the built one runs exactly as the file.
    ra = graspbed.run(built, trials=2).records
    rb = graspbed.run(scenario, trials=2).records
    assert [without_timings(r) for r in ra] == [without_timings(r) for r in rb]


def test_bad_scenarios_and_models_raise_graspbed_errors(scenario):
    with pytest.raises(graspbed.ScenarioError, match="field `policy`") as e:
        graspbed.Scenario(name="x", gripper="robots/franka_like", instruction="hold the mug",
                          object=[{"path": "objects/mug_000"}], policy="antipodall")
    assert isinstance(e.value, graspbed.GraspbedError)
    with pytest.raises(graspbed.ScenarioError, match="object"):
        graspbed.Scenario(name="x", gripper="robots/franka_like", instruction="hold the mug")
    with pytest.raises(graspbed.ScenarioError, match="no_such.toml"):
        graspbed.Scenario.load("no_such.toml")
    with pytest.raises(graspbed.ModelError, match="magic"):
        graspbed.run(scenario, trials=1, model="magic")
    with pytest.raises(graspbed.ArgumentError, match="model must be"):
        graspbed.run(scenario, trials=1, model=42)
    with pytest.raises(graspbed.CompareError, match="policy"):
        graspbed.compare(scenario, [], trials=1)


def test_compare_pairs_policies_and_models(scenario):
    c = graspbed.compare(scenario, ["affordance", "antipodal"], models=["oracle", "uniform"],
                         trials=2)
    cells = {(r["policy"], r["model"]) for r in c.rows}
    assert cells == {(p, m) for p in ("affordance", "antipodal") for m in ("oracle", "uniform")}
    assert len(c.records) == 8
    # Paired: every cell's trial k has the same seed.
    seeds = {}
    for r in c.records:
        seeds.setdefault(r["trial"], set()).add(r["policy"] + r["model"])
    assert all(len(v) == 4 for v in seeds.values())
    assert "overall" in c.table


def test_the_console_script_is_the_command_line(console_script):
    version = subprocess.run([console_script, "--version"], capture_output=True, text=True,
                             check=True)
    assert version.stdout.startswith("graspbed ")
    resolved = subprocess.run([console_script, "resolve", "Which part should I hold?"],
                              capture_output=True, text=True, check=True)
    assert json.loads(resolved.stdout)["label"] == "grasp"
    bad = subprocess.run([console_script, "run", "no_such.toml"], capture_output=True,
                         text=True)
    assert bad.returncode == 1 and "no_such.toml" in bad.stderr
