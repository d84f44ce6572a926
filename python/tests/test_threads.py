"""Long calls release the GIL: another Python thread runs during a fit."""

import threading
import time

import numpy as np

import calib


def test_other_threads_run_during_a_fit():
    rng = np.random.default_rng(1)
    n = 20000
    logit = rng.normal(0, 2, n)
    matched = rng.uniform(size=n) < 1 / (1 + np.exp(-0.5 * logit))
    density = rng.uniform(size=n)
    ticks = []
    done = threading.Event()

    def tick():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    ticker = threading.Thread(target=tick)
    ticker.start()
    start = time.perf_counter()
    try:
        # DE: a fit long enough to see (auto takes a few milliseconds).
        calib.ConfidenceCalibrator(method="DA-PS", scope="global", fitter="de").fit(
            logit, matched, density=density)
    finally:
        end = time.perf_counter()
        done.set()
        ticker.join()
    during = [t for t in ticks if start < t < end]
    # With the GIL held the ticker would stop for the whole fit; released,
    # it runs every few milliseconds throughout (generous for a busy machine).
    assert end - start > 0.05
    assert len(during) >= 0.1 * (end - start) / 0.001 or len(during) >= 20
    gaps = np.diff([start] + during + [end])
    assert gaps.max() < max(0.5, 0.5 * (end - start))
