#!/usr/bin/env python3
"""The Python package's speed targets (issue 16), measured as BENCHMARKS.md quotes them.

1. A Python callable model on 2048 points costs at most 1 ms per trial more than the same
   scores from a Rust model: `graspbed.run` with the built-in `uniform` model (0.5 on every
   point) against a callable returning 0.5 on every point, one thread, so the per-trial
   difference is the boundary crossing (GIL, array in, array out, validation) and nothing
   else. The records of both runs must be equal once timings are removed, or the figure
   would compare different trials.
2. `graspbed.run` with the oracle is within 10 % of the command line on the same scenario:
   wall time of the call in this (already started) interpreter against wall time of
   `graspbed run SCENARIO --no-pictures` as a subprocess, same trials, same threads.

Each pair runs alternately REPEATS times and the medians are compared, because this kind of
machine drifts by several percent over minutes. Run from the repository root, with the
package installed (scripts/test-python.sh installs it into target/test-venv):

    target/test-venv/bin/python scripts/bench-python.py [--trials 40] [--repeats 3]
"""

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import graspbed

SCENARIO = "scenarios/mug_handle.toml"


def uniform(points, instruction):
    return np.full(len(points), 0.5, dtype=np.float32)


def strip(record):
    # Timings differ run to run; the model's name differs by design.
    return {k: v for k, v in record.items()
            if k not in ("timings", "model") and not k.endswith("_ms")}


def timed(f):
    start = time.perf_counter()
    value = f()
    return time.perf_counter() - start, value


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    scenario = graspbed.Scenario.load(SCENARIO)
    cli = shutil.which("graspbed")
    if cli is None:
        sys.exit("bench-python: the `graspbed` console script is not on PATH")

    rust, python = [], []
    for _ in range(args.repeats):
        t_rust, a = timed(lambda: graspbed.run(scenario, model="uniform", trials=args.trials,
                                               threads=args.threads))
        t_py, b = timed(lambda: graspbed.run(scenario, model=uniform, trials=args.trials,
                                             threads=args.threads))
        assert [strip(r) for r in a.records] == [strip(r) for r in b.records], \
            "the callable and the Rust model ran different trials"
        rust.append(t_rust)
        python.append(t_py)
    per_trial_ms = (statistics.median(python) - statistics.median(rust)) / args.trials * 1e3

    lib, cmd = [], []
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, RAYON_NUM_THREADS=str(args.threads))
        for _ in range(args.repeats):
            t_lib, _ = timed(lambda: graspbed.run(scenario, trials=args.trials,
                                                  threads=args.threads))
            t_cmd, _ = timed(lambda: subprocess.run(
                [cli, "run", SCENARIO, "--trials", str(args.trials), "--no-pictures",
                 "--out", os.path.join(tmp, "report")],
                check=True, capture_output=True, env=env))
            lib.append(t_lib)
            cmd.append(t_cmd)
    ratio = statistics.median(lib) / statistics.median(cmd)

    print(json.dumps({
        "trials": args.trials, "threads": args.threads, "repeats": args.repeats,
        "uniform_rust_s": rust, "uniform_callable_s": python,
        "callable_overhead_ms_per_trial": round(per_trial_ms, 3),
        "oracle_graspbed_run_s": lib, "oracle_cli_s": cmd,
        "graspbed_run_over_cli": round(ratio, 3),
        "targets_met": per_trial_ms <= 1.0 and ratio <= 1.10,
    }, indent=2))


if __name__ == "__main__":
    main()
