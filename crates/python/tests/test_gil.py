"""Long calls release the GIL: a Python thread keeps running during them."""

import threading
import time

import numpy as np

import dfacs


def ticks_during(call):
    """Runs `call` in a thread while this thread ticks; returns the call's
    duration and the longest gap between two ticks."""
    started, done = threading.Event(), threading.Event()

    def work():
        started.set()
        try:
            call()
        finally:
            done.set()

    t = threading.Thread(target=work)
    t.start()
    started.wait()
    begin = last = time.perf_counter()
    longest = 0.0
    while not done.is_set():
        now = time.perf_counter()
        longest = max(longest, now - last)
        last = now
    t.join()
    return time.perf_counter() - begin, longest


def long_enough(call_of_size, size):
    """`ticks_during` of `call_of_size(size)`, the size quadrupled (at most
    four times) until the call lasts over 0.2 s, long enough to tell a
    released GIL from a held one on a fast machine as on a loaded one."""
    for _ in range(5):
        duration, gap = ticks_during(lambda: call_of_size(size))
        if duration > 0.2:
            return duration, gap
        size *= 4
    raise AssertionError(f"the call took {duration} s at size {size // 4}: too short to tell")


def test_a_budget_runs_with_the_gil_released():
    s = dfacs.Scenario.nominal()
    duration, gap = long_enough(lambda n: dfacs.budget(s, "F_y1", points=n, threads=1), 6000)
    # Holding the GIL, the call would stop this thread for all of it.
    assert gap < 0.5 * duration, f"this thread stood still {gap:.3f} s of {duration:.3f} s"


def test_a_frequency_response_runs_with_the_gil_released():
    cl = dfacs.ClosedLoop(dfacs.Scenario.nominal())
    duration, gap = long_enough(
        lambda n: cl.frequency_response(cl.inputs, ["F_y1"], np.logspace(-4, -1, n), threads=1), 4000
    )
    assert gap < 0.5 * duration, f"this thread stood still {gap:.3f} s of {duration:.3f} s"


def test_ctrl_c_stops_a_long_campaign_within_two_seconds(ctrl_c):
    campaign = dfacs.Scenario.nominal().with_overrides(
        {"montecarlo": {"seed": 7, "work": ["isolation_residual"], "dispersion": [
            {"path": "geometry.opening_angle_deg", "distribution": "uniform", "low": 59.0, "high": 61.0}]}}
    )
    # 5000 realisations: over a minute on one thread; interrupted after 0.5 s.
    latency, took = ctrl_c(0.5, lambda: dfacs.montecarlo(campaign, 5000, threads=1))
    assert latency < 2.0, f"stopped {latency:.2f} s after Ctrl-C"
    assert took < 10.0


def test_ctrl_c_stops_a_long_run_within_two_seconds(ctrl_c):
    cl = dfacs.ClosedLoop(dfacs.Scenario.nominal())
    # 16 realisations x 1e6 steps: several seconds; interrupted after 0.5 s.
    latency, _ = ctrl_c(0.5, lambda: cl.simulate("F_y1", 1_000_000, realizations=16))
    assert latency < 2.0, f"stopped {latency:.2f} s after Ctrl-C"


def test_an_experiment_runs_with_the_gil_released():
    s = dfacs.Scenario.nominal()
    duration, gap = long_enough(lambda n: dfacs.force_injection(s, duration_s=n, threads=1), 5000)
    assert gap < 0.5 * duration, f"this thread stood still {gap:.3f} s of {duration:.3f} s"
