"""Physics section: particle-substeps per second of the Simulator against the seed's loop."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from msenv.bench.naive import Volume
from msenv.physics import Body, PhysicsParams, Simulator

SUBSTEPS_PER_CALL = 10


def _median_rate(run, work_per_run: float, repeats: int, min_seconds: float) -> float:
    """Median of `repeats` rates (work per second), each over at least `min_seconds`."""
    rates = []
    for _ in range(repeats):
        count, start = 0, time.perf_counter()
        while True:
            run()
            count += 1
            elapsed = time.perf_counter() - start
            if elapsed >= min_seconds:
                break
        rates.append(work_per_run * count / elapsed)
    return float(np.median(rates))


def naive_rate(resolution: int, repeats: int, min_seconds: float) -> float:
    """Particle-substeps per second of the plain-Python seed loop."""
    body = Body.cube(resolution=resolution).translated((0.0, 1.0, 0.0))
    params = PhysicsParams(integrator="euler")
    volume = Volume(body, params)
    return _median_rate(lambda: volume.euler_step(params.dt), body.num_particles, repeats,
                        min_seconds)


def simulator_rate(resolution: int, num_envs: int, repeats: int, min_seconds: float,
                   integrator: str = "semi-implicit") -> float:
    """Particle-substeps per second of Simulator.step(10) on B cubes."""
    body = Body.cube(resolution=resolution).translated((0.0, 1.0, 0.0))
    sim = Simulator(body, PhysicsParams(integrator=integrator), num_envs=num_envs)
    sim.step(SUBSTEPS_PER_CALL)  # compile or load the kernel outside the timing
    work = num_envs * body.num_particles * SUBSTEPS_PER_CALL

    def run():
        sim.step(SUBSTEPS_PER_CALL)
        if sim.time[0] > 2.0:  # keep the cubes near the floor, as in an episode
            sim.reset()

    return _median_rate(run, work, repeats, min_seconds)


_FIRST_STEP = (
    "import time; t = time.perf_counter(); "
    "from msenv.physics import Body, Simulator; "
    "s = Simulator(Body.cube(), num_envs={num_envs}); s.step(10); "
    "print(time.perf_counter() - t)"
)


def first_call_seconds(cache_dir: str | None, num_envs: int = 1) -> float:
    """Seconds to import msenv and take a first step in a fresh process."""
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    out = subprocess.run([sys.executable, "-c", _FIRST_STEP.format(num_envs=num_envs)], env=env,
                         check=True, capture_output=True, text=True)
    return float(out.stdout.strip().splitlines()[-1])


def run(quick: bool = False) -> list[dict]:
    """All rows of the physics section."""
    repeats, min_seconds = (3, 0.05) if quick else (7, 0.3)
    rows = []
    naive = naive_rate(1, repeats, min_seconds)
    rows.append(dict(section="physics", name="seed loop, plain Python (explicit Euler)",
                     resolution=1, num_envs=1, particle_substeps_per_s=naive, ratio_to_naive=1.0))
    cases = [(1, 1), (1, 64), (1, 1024), (1, 4096), (2, 256), (4, 256)]
    if quick:
        cases = [(1, 1), (1, 64), (1, 1024), (2, 256)]
    for resolution, num_envs in cases:
        rate = simulator_rate(resolution, num_envs, repeats, min_seconds)
        particles = (resolution + 1) ** 3
        rows.append(dict(section="physics", name="msenv Simulator (semi-implicit)",
                         resolution=resolution, num_envs=num_envs,
                         particle_substeps_per_s=rate,
                         body_substeps_per_s=rate / particles,
                         ratio_to_naive=rate / naive))
    with tempfile.TemporaryDirectory() as empty_cache:
        cold = first_call_seconds(empty_cache)
        warm = first_call_seconds(empty_cache)
    rows.append(dict(section="physics", name="import + first step, cold (compiles the kernel)",
                     seconds=cold))
    rows.append(dict(section="physics", name="import + first step, warm (cached kernel)",
                     seconds=warm))
    return rows
