"""Long calls release the GIL, and Ctrl-C stops them."""

import os
import signal
import subprocess
import sys
import threading
import time

import graspbed


def test_other_python_threads_run_while_graspbed_runs(scenario):
    counter = [0]
    stop = threading.Event()

    def count():
        while not stop.is_set():
            counter[0] += 1

    t = threading.Thread(target=count)
    t.start()
    try:
        # Enough trials (about 20 ms each on one thread) for the run to last a while.
        before, start = counter[0], time.monotonic()
        report = graspbed.run(scenario, trials=24, model="geometric", threads=1)
        elapsed = time.monotonic() - start
        during = counter[0] - before
    finally:
        stop.set()
        t.join()
    assert len(report.records) == 24 and elapsed > 0.2, elapsed
    # A pure-Python loop manages millions of increments a second; with the GIL held by the
    # run it would manage none.
    assert during > 100_000 * elapsed, (during, elapsed)


def test_ctrl_c_stops_a_long_run_with_keyboard_interrupt():
    code = (
        "import graspbed, sys\n"
        "print('running', flush=True)\n"
        "graspbed.run('scenarios/mug_handle.toml', trials=5000, threads=2)\n"
        "print('finished', flush=True)\n"
    )
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "running"
    time.sleep(1.5)  # well into the trials
    assert p.poll() is None, p.stderr.read()
    start = time.monotonic()
    os.kill(p.pid, signal.SIGINT)
    out, err = p.communicate(timeout=10)
    took = time.monotonic() - start
    assert took < 2.0, took
    assert "KeyboardInterrupt" in err and "finished" not in out
    assert p.returncode != 0
