"""Python callables as affordance models, called in-process, and batched."""

import threading
import time

import numpy as np

import graspbed
from conftest import without_timings


def handle_side(points, instruction):
    """A deterministic model: the points on the +y half of the cloud score high."""
    return (points[:, 1] > np.median(points[:, 1])).astype(np.float32)


def test_a_callable_model_is_called_with_the_cloud_and_the_instruction(scenario):
    seen = []

    def model(points, instruction):
        seen.append((points.shape, points.dtype, instruction,
                     float(np.linalg.norm(points, axis=1).max())))
        return handle_side(points, instruction)

    report = graspbed.run(scenario, trials=2, model=model)
    assert len(seen) == 2
    for shape, dtype, instruction, radius in seen:
        assert shape == (2048, 3) and dtype == np.float32
        assert instruction == "Which part of the mug should I hold?"
        assert radius <= 1.0 + 1e-5  # normalised into the unit sphere, as the benchmark does
    assert all(r["error"] is None and r["executed"] for r in report.records)
    assert {r["model"] for r in report.records} == {"python:model"}
    # Its scores steer the policy: a constant model and this one plan different grasps.
    flat = graspbed.run(scenario, trials=2, model=lambda p, i: np.full(len(p), 0.5))
    planned = lambda rep: [r["executed"]["planned"]["grasp"] for r in rep.records]
    assert planned(flat) != planned(report)


def errors_of(report):
    return [(r["score"]["failure"], r["error"]) for r in report.records]


def test_a_raising_model_fails_its_trials_and_the_run_goes_on(scenario):
    def model(points, instruction):
        raise ValueError(f"no idea about {instruction!r}")

    report = graspbed.run(scenario, trials=3, model=model)
    assert len(report.records) == 3
    for failure, error in errors_of(report):
        assert failure == "ModelError"
        assert "ValueError: no idea about 'Which part of the mug should I hold?'" in error


def test_answers_are_validated_as_any_models(scenario):
    short = graspbed.run(scenario, trials=1, model=lambda p, i: np.zeros(len(p) - 1))
    assert "returned 2047 scores for 2048 points" in errors_of(short)[0][1]

    def nan(points, instruction):
        s = np.zeros(len(points), np.float32)
        s[7] = np.nan
        return s

    assert "score 7 is not finite" in errors_of(graspbed.run(scenario, trials=1, model=nan))[0][1]
    high = graspbed.run(scenario, trials=1, model=lambda p, i: np.full(len(p), 1.5))
    assert "outside [0, 1]" in errors_of(high)[0][1]
    wide = graspbed.run(scenario, trials=1, model=lambda p, i: np.zeros((len(p), 2)))
    assert "shape [2048, 2]" in errors_of(wide)[0][1]
    # A plain list is an answer too.
    listed = graspbed.run(scenario, trials=1, model=lambda p, i: [0.5] * len(p))
    assert errors_of(listed)[0][1] is None


def test_a_too_slow_model_hits_the_model_timeout(scenario):
    finished = threading.Event()

    def slow(points, instruction):
        time.sleep(1.0)
        finished.set()
        return np.zeros(len(points))

    start = time.monotonic()
    report = graspbed.run(scenario, trials=1, model=slow, model_timeout=0.2)
    assert time.monotonic() - start < 0.9
    failure, error = errors_of(report)[0]
    assert failure == "ModelError" and "no answer within 0.2 s" in error
    # The abandoned call finishes in the background; wait for it before the next test.
    assert finished.wait(5)


def test_batched_gives_the_records_of_the_unbatched_callable(scenario):
    sizes = []

    def batch(clouds, instructions):
        sizes.append(len(clouds))
        return [handle_side(p, i) for p, i in zip(clouds, instructions)]

    one = graspbed.run(scenario, trials=4, model=handle_side, threads=2)
    # A long wait gathers the two threads' requests into batches of two.
    many = graspbed.run(scenario, trials=4, threads=2,
                        model=graspbed.batched(batch, max_batch=2, max_wait_ms=500))
    assert sum(sizes) == 4 and max(sizes) == 2
    strip = lambda rep: [{**without_timings(r), "model": None} for r in rep.records]
    assert strip(many) == strip(one)
    assert {r["model"] for r in many.records} == {"python:batch"}


def test_a_batch_model_that_fails_fails_its_batch_only(scenario):
    def batch(clouds, instructions):
        return [np.zeros(len(c)) for c in clouds][:-1]  # one short

    report = graspbed.run(scenario, trials=2, threads=1,
                          model=graspbed.batched(batch, max_batch=4, max_wait_ms=1))
    for failure, error in errors_of(report):
        assert failure == "ModelError" and "returned 0 results for 1 clouds" in error


def test_two_callables_of_one_name_are_two_models_in_a_comparison(scenario):
    # Two lambdas share the __name__ "<lambda>": each keeps its own cell, told apart by a
    # suffix, and each cell runs its own function.
    calls = {"first": 0, "second": 0}

    def counting(key):
        def f(points, instruction):
            calls[key] += 1
            return handle_side(points, instruction)

        f.__name__ = "<lambda>"
        return f

    rep = graspbed.compare(scenario, ["affordance"], models=[counting("first"), counting("second")],
                           trials=2, threads=1)
    models = sorted({r["model"] for r in rep.records})
    assert models == ["python:<lambda>", "python:<lambda>#2"], models
    assert calls["first"] > 0 and calls["second"] > 0, calls
