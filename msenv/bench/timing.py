"""Timing helpers shared by the sections: medians of repeats, rivals interleaved.

A figure that is compared with another is measured interleaved with it: repeat 1 of A, repeat 1
of B, repeat 2 of A, ... so that both see the same machine (other load drifts over seconds);
each figure is the median of its repeats.
"""

from __future__ import annotations

import contextlib
import gc
import time
from typing import Callable

import numpy as np

Runner = tuple[Callable[[], object], float]
"""(run, work): a call to time and the work it does (particle-substeps, env steps, ...)"""


def rate_once(run: Callable[[], object], work: float, min_seconds: float) -> float:
    """Work per second of `run`, called until at least `min_seconds` have passed (once at least).

    The garbage collector is off while timing, as in `timeit`: otherwise a collection of the
    objects of another runner (1,024 Gymnasium envs under SyncVectorEnv) lands in this one.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        count, start = 0, time.perf_counter()
        while True:
            run()
            count += 1
            elapsed = time.perf_counter() - start
            if elapsed >= min_seconds:
                return work * count / elapsed
    finally:
        if enabled:
            gc.enable()


def interleaved(runners: dict[str, Runner], repeats: int, min_seconds: float) -> dict[str, float]:
    """Median rate of each runner over `repeats`, the runners taking turns repeat by repeat."""
    rates = {name: [] for name in runners}
    for _ in range(repeats):
        for name, (run, work) in runners.items():
            rates[name].append(rate_once(run, work, min_seconds))
    return {name: float(np.median(values)) for name, values in rates.items()}


def median_rate(run: Callable[[], object], work: float, repeats: int, min_seconds: float) -> float:
    """Median over `repeats` of the rate of one runner."""
    return interleaved({"run": (run, work)}, repeats, min_seconds)["run"]


def enter(stack: contextlib.ExitStack, runner) -> Runner:
    """(run, work, close) -> (run, work), `close` called when `stack` exits, error or not."""
    run, work, close = runner
    stack.callback(close)
    return run, work
