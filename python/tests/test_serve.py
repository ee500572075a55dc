"""graspbed.serve driven by graspbed itself: model files using serve() run by the real binary
(`graspbed run ... --model "external:python model.py"` and `--model http://...`), their
records compared across the protocol's forms and with a Rust model; then the server's
answers to requests graspbed never sends from the command line (batches, malformed clouds).
The batch path is also driven by graspbed's own client in tests/external.rs, through
examples/reference_server.py."""

import base64
import json
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from graspbed.serve import ModelServer, parse_address

SCENARIO = "scenarios/mug_handle.toml"
INSTRUCTION = "Which part of the mug should I hold?"
TRIALS = 4

# A model file, as a user writes it; {options} are serve()'s keywords. Each call appends what
# predict was given to $CALLS, so the test sees that graspbed's clouds reached the function.
ONE_CLOUD = """\
import json, os, numpy as np
from graspbed.serve import serve
def predict(points, instruction):
    log(points, instruction)
    return {body}
def log(points, instruction):
    with open(os.environ["CALLS"], "a") as f:
        f.write(json.dumps([os.getpid(), str(points.dtype), points.shape, instruction]) + "\\n")
serve(predict, {options})
"""

# The same model taking lists (serve(batch=True)).
BATCHED = ONE_CLOUD.replace(
    "def predict(points, instruction):\n    log(points, instruction)\n    return {body}",
    "def predict(clouds, instructions):\n"
    "    return [one(p, i) for p, i in zip(clouds, instructions)]\n"
    "def one(points, instruction):\n    log(points, instruction)\n    return {body}",
)

# Normalised height: a deterministic function of the cloud that steers the policy.
HEIGHT = "(points[:, 2] - points[:, 2].min()) / np.ptp(points[:, 2])"
HALF = "np.full(len(points), 0.5)"


# The same model calling the package's top-level name, as the five-line file does.
TOP_LEVEL = ONE_CLOUD.replace("from graspbed.serve import serve", "import graspbed").replace(
    "\nserve(predict", "\ngraspbed.serve(predict")


def write_model(folder: Path, body: str, batch: bool, options: str, template=None) -> Path:
    text = (template or (BATCHED if batch else ONE_CLOUD)).format(body=body, options=options)
    path = folder / ("batched.py" if batch else "model.py")
    path.write_text(text)
    return path


class HttpServer:
    """A model file serving HTTP on a free port, started and stopped by the test."""

    def __init__(self, model: Path, env: dict):
        self.log = model.with_suffix(".stderr")
        with open(self.log, "w") as err:
            self.process = subprocess.Popen([sys.executable, str(model)], env=env, stderr=err)
        deadline = time.monotonic() + 30
        while "http://" not in self.log.read_text():
            if self.process.poll() is not None or time.monotonic() > deadline:
                self.stop()
                pytest.fail(f"the HTTP model did not come up:\n{self.log.read_text()}")
            time.sleep(0.05)
        self.url = re.search(r"http://\S+", self.log.read_text()).group(0)
        assert self.url.startswith("http://127.0.0.1:") and self.url.endswith("/predict")

    def stop(self):
        self.process.terminate()
        self.process.wait(timeout=10)


def run(graspbed_bin, repo, folder: Path, model: str, env: dict) -> dict:
    """`graspbed run` of the scenario with `model`; returns report.json."""
    out = folder / "report"
    done = subprocess.run(
        [graspbed_bin, "run", str(repo / SCENARIO), "--model", model, "--trials", str(TRIALS),
         "--no-pictures", "--out", str(out)],
        cwd=folder, env=env, capture_output=True, text=True, timeout=600,
    )
    assert done.returncode == 0, f"graspbed run failed:\n{done.stdout}\n{done.stderr}"
    return json.loads((out / "report.json").read_text())


def cell(report: dict) -> dict:
    [scenario] = report["scenarios"]
    [only] = scenario["cells"]
    return only


def records(report: dict) -> list:
    """The trial records without what may differ between equal runs: timings."""
    trials = [dict(t) for t in cell(report)["trials"]]
    for t in trials:
        del t["timings"]
    return trials


def serve_run(graspbed_bin, repo, tmp_path, package_env, *, body, transport, batch, binary,
              name="height", tag="", template=None):
    """Writes the model file, runs graspbed with it over `transport`; returns (report, the
    calls predict logged)."""
    folder = tmp_path / f"{tag}{transport}-batch{int(batch)}-binary{int(binary)}"
    folder.mkdir()
    env = dict(package_env, CALLS=str(folder / "calls.jsonl"))
    options = f"batch={batch}, binary={binary}, name={name!r}"
    if transport == "http":
        options += ", http=0"
    model = write_model(folder, body, batch, options, template)
    if transport == "stdio":
        report = run(graspbed_bin, repo, folder, f"external:{sys.executable} {model}", env)
    else:
        server = HttpServer(model, env)
        try:
            report = run(graspbed_bin, repo, folder, server.url, env)
        finally:
            server.stop()
    calls = [json.loads(ln) for ln in (folder / "calls.jsonl").read_text().splitlines()]
    return report, calls


FORMS = [
    (transport, batch, binary)
    for transport in ("stdio", "http")
    for batch in (False, True)
    for binary in (False, True)
]


def test_every_form_of_the_protocol_gives_the_same_records(
    graspbed_bin, repo, tmp_path, package_env
):
    runs = {
        form: serve_run(graspbed_bin, repo, tmp_path, package_env, body=HEIGHT,
                        transport=form[0], batch=form[1], binary=form[2])
        for form in FORMS
    }
    reference = records(runs[FORMS[0]][0])
    assert len(reference) == TRIALS
    for form, (report, calls) in runs.items():
        assert cell(report)["model_metadata"] == {"name": "height", "version": "1"}, form
        assert records(report) == reference, f"{form} differs from {FORMS[0]}"
        # predict was given graspbed's clouds: float32 [N, 3] with the scenario's instruction,
        # one call per trial, in one server process.
        assert len(calls) == TRIALS, (form, calls)
        assert {c[0] for c in calls} == {calls[0][0]}, "one server served every trial"
        for _, dtype, shape, instruction in calls:
            assert dtype == "float32" and shape[1] == 3 and shape[0] > 0
            assert instruction == INSTRUCTION
        # The scores steered the grasps: every trial held with a planned grasp.
        assert all(r["error"] is None and r["executed"] for r in records(report))
    # ...and they are the function's scores: constant scores plan other grasps.
    half, _ = serve_run(graspbed_bin, repo, tmp_path, package_env, body=HALF,
                        transport="stdio", batch=False, binary=True, tag="half-")
    assert records(half) != reference


def test_a_python_model_drives_the_loop_as_the_same_rust_model_does(
    graspbed_bin, repo, tmp_path, package_env
):
    # 0.5 everywhere is what graspbed's own `uniform` model answers: the records must match
    # trial for trial (bar the model's name), over stdio and over HTTP.
    rust = run(graspbed_bin, repo, tmp_path, "uniform", package_env)
    assert cell(rust)["model_metadata"]["name"] == "uniform"
    for transport in ("stdio", "http"):
        report, calls = serve_run(graspbed_bin, repo, tmp_path, package_env, body=HALF,
                                  transport=transport, batch=False, binary=True, name="half")
        assert cell(report)["model_metadata"]["name"] == "half"
        assert records(report) == records(rust), transport
        assert len(calls) == TRIALS
    # graspbed.serve(predict) itself, the module called as a function.
    assert TOP_LEVEL != ONE_CLOUD and "graspbed.serve(predict" in TOP_LEVEL
    report, _ = serve_run(graspbed_bin, repo, tmp_path, package_env, body=HALF,
                          transport="stdio", batch=False, binary=True, name="half",
                          tag="top-level-", template=TOP_LEVEL)
    assert records(report) == records(rust)


# Fails every other call: the run goes on, the failures are ModelError records with the
# exception's type and message, and the same server answers every trial.
FLAKY = """\
import os
from graspbed.serve import serve
calls = []
def predict(points, instruction):
    calls.append(1)
    with open(os.environ["CALLS"], "a") as f:
        f.write(str(os.getpid()) + "\\n")
    if len(calls) % 2:
        raise RuntimeError("the GPU is on fire")
    print("a stray print must not break the protocol")
    return [0.5] * len(points)
serve(predict, {options})
"""


@pytest.mark.parametrize("transport", ["stdio", "http"])
def test_exceptions_in_predict_are_model_errors_and_the_run_goes_on(
    graspbed_bin, repo, tmp_path, package_env, transport
):
    env = dict(package_env, CALLS=str(tmp_path / "calls.txt"))
    model = tmp_path / "flaky.py"
    model.write_text(FLAKY.format(options="http=0" if transport == "http" else ""))
    if transport == "stdio":
        report = run(graspbed_bin, repo, tmp_path, f"external:{sys.executable} {model}", env)
    else:
        server = HttpServer(model, env)
        try:
            report = run(graspbed_bin, repo, tmp_path, server.url, env)
            assert server.process.poll() is None, "the server still runs"
        finally:
            server.stop()
    trials = records(report)
    assert len(trials) == TRIALS
    failed = [t for t in trials if t["error"] is not None]
    assert len(failed) == TRIALS // 2
    for t in failed:
        assert t["score"]["failure"] == "ModelError"
        assert "RuntimeError: the GPU is on fire" in t["error"], t["error"]
    assert all(t["executed"] for t in trials if t["error"] is None)
    pids = (tmp_path / "calls.txt").read_text().split()
    assert len(pids) == TRIALS and len(set(pids)) == 1, "no restart: the server kept serving"


# The server's answers to requests the command line never sends: batches (graspbed's library
# sends them; tests/external.rs drives them through the reference server), malformed clouds,
# and predict results that cannot be scores.

def b64(a) -> str:
    return base64.b64encode(np.asarray(a, dtype="<f4").tobytes()).decode("ascii")


CLOUD = [[0.0, 0.0, -0.5], [0.5, 0.0, 0.0], [0.0, 0.0, 0.5]]


def scores_of(entry: dict) -> list:
    if "scores_b64" in entry:
        return np.frombuffer(base64.b64decode(entry["scores_b64"]), "<f4").tolist()
    return entry["scores"]


def test_batches_fail_per_cloud_or_whole():
    seen = []

    def predict(clouds, instructions):
        seen.append([(c.dtype, c.shape) for c in clouds])
        if "everything" in instructions[0]:
            raise MemoryError("too big")
        return [ValueError(f"refusing `{i}`") if "Refuse" in i else c[:, 2] + 0.5
                for c, i in zip(clouds, instructions)]

    server = ModelServer(predict, batch=True, binary=True, name="b")
    assert server.handshake() == {"name": "b", "version": "1", "protocol": 1, "binary": True,
                                  "batch": True}
    cloud = {"instruction": "Hold it", "n": 3, "points_b64": b64(CLOUD)}
    answer = server.answer({"id": 5, "batch": [
        cloud,
        dict(cloud, instruction="Refuse it"),
        {"instruction": "Hold it", "points": CLOUD},  # JSON although binary was announced
        dict(cloud, n=2),
    ]})
    assert answer["id"] == 5 and len(answer["batch"]) == 4
    assert scores_of(answer["batch"][0]) == [0.0, 0.5, 1.0]
    assert answer["batch"][1] == {"error": "ValueError: refusing `Refuse it`"}
    assert "binary was announced" in answer["batch"][2]["error"]
    assert "36 bytes, not 3 x n x 4 = 24" in answer["batch"][3]["error"]
    assert seen == [[(np.float32, (3, 3)), (np.float32, (3, 3))]], "only good clouds reach predict"
    # A single-cloud request to a batch server is a batch of one.
    assert scores_of(server.answer({"id": 6, **cloud})) == [0.0, 0.5, 1.0]
    # An exception raised fails the whole request with one top-level error.
    assert server.answer({"id": 7, "batch": [dict(cloud, instruction="Do everything")]}) == {
        "id": 7, "error": "MemoryError: too big"}
    wrong = ModelServer(lambda clouds, instructions: [], batch=True)
    assert "returned 0 results for 1 clouds" in wrong.answer({"id": 8, "batch": [cloud]})["error"]


def test_one_cloud_answers_in_the_announced_form():
    def predict(points, instruction):
        if instruction == "2d":
            return points
        if instruction == "nan":
            return [float("nan"), 0.5, float("inf")]
        return points[:, 0] * 2

    plain = ModelServer(predict, binary=False)
    assert "binary" not in plain.handshake() and "batch" not in plain.handshake()
    assert plain.answer({"id": 1, "instruction": "x", "points": CLOUD}) == {
        "id": 1, "scores": [0.0, 1.0, 0.0]}
    # JSON has no NaN: non-finite scores go as null, which graspbed rejects as non-finite.
    text = plain.answer_text(json.dumps({"id": 2, "instruction": "nan", "points": CLOUD}))
    assert json.loads(text) == {"id": 2, "scores": [None, 0.5, None]}
    assert "shape (3, 3), not one score per point" in plain.answer(
        {"id": 3, "instruction": "2d", "points": CLOUD})["error"]
    assert "binary was not announced" in plain.answer(
        {"id": 4, "instruction": "x", "n": 3, "points_b64": b64(CLOUD)})["error"]
    assert "batch" in plain.answer({"id": 5, "batch": []})["error"]
    assert "not JSON" in json.loads(plain.answer_text("{nope"))["error"]
    assert "shape (2,), not [N, 3]" in plain.answer(
        {"id": 6, "instruction": "x", "points": [1, 2]})["error"]
    binary = ModelServer(predict)
    assert "is not base64" in binary.answer(
        {"id": 7, "instruction": "x", "n": 1, "points_b64": "not base64!"})["error"]


def test_addresses():
    assert parse_address(8000) == ("127.0.0.1", 8000)
    assert parse_address("0.0.0.0:9000") == ("0.0.0.0", 9000)
    assert parse_address("8001") == ("127.0.0.1", 8001)
    with pytest.raises(ValueError, match="expected PORT"):
        parse_address("localhost:http")
    with pytest.raises(ValueError, match="not in 0..65535"):
        parse_address(70000)
    with pytest.raises(TypeError):
        ModelServer("not a function")
