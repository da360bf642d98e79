"""Physics section: particle-substeps per second of the Simulator, the seed's loop and MuJoCo.

Rows: the plain-Python seed loop (the reference of `ratio_to_naive`); the Simulator over a sweep
of B at resolution 1 and over resolutions 1 to 4 at B = 1 and 4096; the MuJoCo peer
(`msenv.bench.mujoco_peer`) at equal total work, measured interleaved with the msenv figure it is
compared with; muscles and contact against their passive and far-apart bodies; a 32 x 32 cloth
and a 64-segment rope (each with and without its bending and twist) against the cube; the time
to a first step. `scaling_figure` draws docs/scaling.png from the rows.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import tempfile

import numpy as np

from msenv.bench.naive import Volume
from msenv.bench.timing import interleaved, median_rate
from msenv.physics import Body, PhysicsParams, Simulator
from msenv.physics.simulator import _PARALLEL_MIN_BODIES

SUBSTEPS_PER_CALL = 10


def naive_rate(resolution: int, repeats: int, min_seconds: float) -> float:
    """Particle-substeps per second of the plain-Python seed loop."""
    body = Body.cube(resolution=resolution).translated((0.0, 1.0, 0.0))
    params = PhysicsParams(integrator="euler")
    volume = Volume(body, params)
    return median_rate(lambda: volume.euler_step(params.dt), body.num_particles, repeats,
                       min_seconds)


def simulator_runner(resolution: int, num_envs: int, integrator: str = "semi-implicit"):
    """(run, work): Simulator.step(10) on B cubes falling from 1 m, reset every CYCLE_SECONDS."""
    body = Body.cube(resolution=resolution).translated((0.0, 1.0, 0.0))
    sim = Simulator(body, PhysicsParams(integrator=integrator), num_envs=num_envs)
    sim.step(SUBSTEPS_PER_CALL)  # compile or load the kernel outside the timing

    from msenv.bench.mujoco_peer import CYCLE_SECONDS

    calls = 0
    cycle = round(CYCLE_SECONDS / (sim.params.dt * SUBSTEPS_PER_CALL))

    def run():
        nonlocal calls
        sim.step(SUBSTEPS_PER_CALL)
        calls += 1
        if calls == cycle:  # back to the drop, as MuJoCo's runner: keep the cubes near the floor
            calls = 0
            sim.reset()

    return run, num_envs * body.num_particles * SUBSTEPS_PER_CALL


WALKER_MASK = np.ones((4, 1, 2), dtype=bool)
"""the muscle rows' body: a 4 x 1 x 2 slab of voxels (30 particles)"""
WALKER_MUSCLES = np.zeros((4, 1, 2), dtype=bool)
WALKER_MUSCLES[[0, 1, 2, 3], 0, [0, 1, 0, 1]] = True  # 4 actuated cells, alternating sides


def muscle_runner(num_envs: int, actuated: bool, seed: int = 0):
    """(run, work): Simulator.step(10) on B walkers standing on the floor; with `actuated`
    their 4 muscles get new random actuations every call (the passive body is the same shape
    without muscles)."""
    body = Body.from_voxels(WALKER_MASK, cell_size=0.25,
                            actuated=WALKER_MUSCLES if actuated else None)
    sim = Simulator(body, PhysicsParams(), num_envs=num_envs)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1.0, 1.0, (64, num_envs, 4))
    sim.step(SUBSTEPS_PER_CALL)
    calls = 0

    def run():
        nonlocal calls
        if actuated:
            sim.set_actuation(actions[calls % 64])
        sim.step(SUBSTEPS_PER_CALL)
        calls += 1

    return run, num_envs * body.num_particles * SUBSTEPS_PER_CALL


def muscle_rows(quick: bool, repeats: int, min_seconds: float) -> list[dict]:
    """Muscle-driven walkers against the same bodies without muscles, measured interleaved."""
    rows = []
    for num_envs in ((1, 64) if quick else (1, 1024, 4096)):
        rates = interleaved({"muscles": muscle_runner(num_envs, True),
                             "passive": muscle_runner(num_envs, False)}, repeats, min_seconds)
        cost = rates["passive"] / rates["muscles"]
        rows.append(dict(section="physics", name="msenv walker, 4 muscles actuated every step",
                         engine="msenv-muscles", resolution=1, particles=30, num_envs=num_envs,
                         threads=_threads(num_envs), particle_substeps_per_s=rates["muscles"],
                         body_substeps_per_s=rates["muscles"] / 30,
                         passive_particle_substeps_per_s=rates["passive"],
                         cost_over_passive=cost, target="<= 1.3x",
                         met="yes" if cost <= 1.3 else "no"))
    return rows


CLOTH_CELLS = 32
"""cells along each side of the cloth rows' 1 m square: 33 x 33 = 1,089 particles"""
ROPE_SEGMENTS = 64
"""segments of the rope rows' 1 m rope: 65 particles, 193 with its twist's ghosts"""
THIN_PARAMS = {
    "cloth": PhysicsParams(mass=0.001, k_regular=500.0, k_face=500.0, damping=0.01,
                           drag=1e-4, dt=2.5e-4),
    "rope": PhysicsParams(mass=0.004, k_regular=2000.0, damping=0.05, drag=4e-4, dt=2.5e-4),
}
"""the thin bodies' physics: a 1.1 kg/m^2 cloth, a 0.26 kg rope hanging 8 % longer than at
rest, at a 0.25 ms substep, under their stretch springs' and ghosts' stability limits (a
flagged body would be timed frozen); drag with a 10 s time constant (the default 0.1 N s/m
would hold a 1 g particle to 0.1 m/s). A substep costs the same at any dt."""
THIN_BODIES = {
    "cube": "a cube (resolution 1), falling from 1 m",
    "cloth": "32 x 32 cloth, stretch + shear springs, held at two corners",
    "cloth, bending": "32 x 32 cloth with bending (dihedral folds), held at two corners",
    "rope": "64-segment rope, stretch springs only, held at one end",
    "rope, bending": "64-segment rope with bending (hinges), held at one end",
    "rope, bending + twist": "64-segment rod with bending and twist (ghost particles), "
                             "held at one end",
}
"""the rows of `thin_rows`: name -> what is timed"""


def thin_body(name: str) -> tuple[Body, PhysicsParams]:
    """The Body and PhysicsParams of a THIN_BODIES row: a level cloth or rope at 1.5 m that
    swings down from its held particles (reset to level every CYCLE_SECONDS)."""
    if name == "cube":
        return Body.cube().translated((0.0, 1.0, 0.0)), PhysicsParams()
    if name.startswith("cloth"):
        bending = {"bending_stiffness": 1e-4} if "bending" in name else {}
        cloth = Body.cloth(1.0, 1.0, CLOTH_CELLS, CLOTH_CELLS, origin=(0.0, 1.5, 0.0), **bending)
        return cloth.with_pinned([0, CLOTH_CELLS]), THIN_PARAMS["cloth"]
    mechanics = {}
    if "bending" in name:
        mechanics["bending_stiffness"] = 1e-3
    if "twist" in name:
        mechanics["twisting_stiffness"] = 1e-3
    rope = Body.rope(1.0, ROPE_SEGMENTS, origin=(0.0, 1.5, 0.0), **mechanics)
    return rope.with_pinned([0]), THIN_PARAMS["rope"]


def thin_runner(name: str, num_envs: int):
    """(run, work): Simulator.step(10) on B copies of a THIN_BODIES row, reset every
    CYCLE_SECONDS as the cube rows are (tests/bench checks that no body goes unstable over
    a cycle)."""
    from msenv.bench.mujoco_peer import CYCLE_SECONDS

    body, params = thin_body(name)
    sim = Simulator(body, params, num_envs=num_envs)
    sim.step(SUBSTEPS_PER_CALL)  # compile or load the kernel outside the timing
    cycle = round(CYCLE_SECONDS / (params.dt * SUBSTEPS_PER_CALL))
    calls = 0

    def run():
        nonlocal calls
        sim.step(SUBSTEPS_PER_CALL)
        calls += 1
        if calls == cycle:
            calls = 0
            sim.reset()

    return run, num_envs * body.num_particles * SUBSTEPS_PER_CALL


THIN_TARGET = 2.0
"""the cloth's and rope's cost per particle-substep over the cube's, at most"""


def thin_rows(quick: bool, repeats: int, min_seconds: float) -> list[dict]:
    """The cloth and rope rows against the cube at the same B, all measured interleaved."""
    rows = []
    for num_envs in ((1, 16) if quick else (1, 64, 1024)):
        rates = interleaved({name: thin_runner(name, num_envs) for name in THIN_BODIES},
                            repeats, min_seconds)
        for name, what in THIN_BODIES.items():
            particles = thin_body(name)[0].num_particles
            row = dict(section="physics", name=f"msenv {what}", engine="msenv-thin", body=name,
                       particles=particles, num_envs=num_envs, threads=_threads(num_envs),
                       particle_substeps_per_s=rates[name],
                       body_substeps_per_s=rates[name] / particles)
            if name != "cube":
                cost = rates["cube"] / rates[name]
                row.update(cost_over_cube=cost, target=f"<= {THIN_TARGET:g}x",
                           met="yes" if cost <= THIN_TARGET else "no")
            rows.append(row)
    return rows


def _pile(count: int, apart: bool) -> Body:
    """`count` bodies of two attached cubes (0.5 m), in a pile or spread 3 m apart on the floor."""
    bodies = []
    for k in range(count):
        if apart:
            offset = (3.0 * (k % 4), 0.0, 3.0 * (k // 4))
        else:  # layer by layer, each layer turned a quarter and lifted above the last
            offset = (0.25 * (k % 2), 0.05 + 0.55 * k, 0.25 * ((k // 2) % 2))
        bodies.append(Body.attached_cubes(2, size=0.5, layout="row" if k % 2 else "slab")
                      .translated(offset))
    return Body.combine(*bodies)


def contact_runner(scene: str, num_envs: int, apart: bool):
    """(run, work): Simulator.step(10) on B copies of a scene whose bodies rest on each other
    (settled once, copied to every env) or the same bodies far apart."""
    if scene == "two cubes":
        body = Body.combine(Body.cube(), Body.cube().translated(
            (5.0, 0.0, 0.0) if apart else (0.0, 1.05, 0.0)))
    elif scene.startswith("2 rows of"):  # a row of attached cubes resting on another
        count = int(scene.split()[3])
        cubes = Body.attached_cubes(count, layout="row")
        body = Body.combine(cubes, cubes.translated((0.3, 0.0, 5.0) if apart
                                                    else (0.3, 1.05, 0.0)))
    else:
        body = _pile(int(scene.split()[0]), apart)
    settle = Simulator(body, PhysicsParams())
    settle.step(3000)
    sim = Simulator(body, PhysicsParams(), num_envs=num_envs)
    sim.x, sim.v = settle.x[0], settle.v[0]
    sim.step(SUBSTEPS_PER_CALL)

    def run():
        sim.step(SUBSTEPS_PER_CALL)

    return run, num_envs * body.num_particles * SUBSTEPS_PER_CALL


def contact_rows(quick: bool, repeats: int, min_seconds: float) -> list[dict]:
    """Scenes in contact against the same bodies far apart, measured interleaved."""
    rows = []
    # The rows of n cubes: the contact's cost per particle-substep stays level as n (and the
    # particles in contact with it) grows when that cost grows linearly.
    cases = ([("two cubes", 1), ("two cubes", 64), ("4 bodies", 1), ("2 rows of 4 cubes", 16),
              ("2 rows of 16 cubes", 16)] if quick else
             [("two cubes", 1), ("two cubes", 1024), ("two cubes", 4096), ("4 bodies", 1),
              ("4 bodies", 1024), ("16 bodies", 1), ("16 bodies", 256),
              ("2 rows of 4 cubes", 64), ("2 rows of 16 cubes", 64), ("2 rows of 64 cubes", 64)])
    for scene, num_envs in cases:
        rates = interleaved({"contact": contact_runner(scene, num_envs, False),
                             "apart": contact_runner(scene, num_envs, True)}, repeats,
                            min_seconds)
        ratio = rates["contact"] / rates["apart"]
        row = dict(section="physics", name=f"msenv scene of {scene}, resting on each other",
                   engine="msenv-contact", scene=scene, num_envs=num_envs,
                   threads=_threads(num_envs), particle_substeps_per_s=rates["contact"],
                   apart_particle_substeps_per_s=rates["apart"], contact_over_apart=ratio)
        if scene == "two cubes" and num_envs == 1024:
            row.update(target=">= 0.5", met="yes" if ratio >= 0.5 else "no")
        rows.append(row)
    return rows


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


def _threads(num_envs: int) -> int:
    """Threads the Simulator steps B bodies on (one below its parallel threshold)."""
    import numba

    return numba.get_num_threads() if num_envs >= _PARALLEL_MIN_BODIES else 1


def _cases(quick: bool) -> list[tuple[int, int]]:
    """(resolution, B) of the msenv rows: a sweep over B at resolution 1, then over resolution."""
    if quick:
        return [(1, 1), (1, 64), (1, 1024), (2, 1), (2, 64), (3, 1), (3, 64)]
    sweep = [(1, b) for b in (1, 4, 16, 64, 256, 1024, 4096)]
    return sweep + [(r, b) for r in (2, 3, 4) for b in (1, 4096)]


def _mujoco_cases(quick: bool) -> list[tuple[int, int]]:
    """(resolution, B) of the MuJoCo rows (each also an msenv case); B = 1 is one model."""
    if quick:
        return [(1, 1), (2, 1), (3, 1), (1, 64), (2, 64), (3, 64)]
    return [(1, 1), (2, 1), (3, 1), (1, 64), (1, 1024), (1, 4096), (2, 4096), (3, 4096)]


# Targets of the benchmark issue: msenv over MuJoCo at equal work, (resolution, B) -> ratio.
MUJOCO_TARGETS = {(1, 1): 10.0, (1, 4096): 50.0}
MUJOCO_NOTE = "Euler integrator, tendon springs, soft-constraint floor contact"


def _mujoco_runner(resolution: int, num_envs: int, stack):
    """(run, work, threads) of the MuJoCo peer; its thread pool is closed by `stack`."""
    from msenv.bench import mujoco_peer

    if num_envs == 1:
        return (*mujoco_peer.single_runner(resolution), 1)
    threads = mujoco_peer.threads()
    run, work, close = mujoco_peer.batch_runner(resolution, num_envs, threads)
    stack.callback(close)
    return run, work, threads


def _mujoco_row(resolution, num_envs, threads, rate, msenv_rate) -> dict:
    particles = (resolution + 1) ** 3
    name = ("MuJoCo mj_step(nstep=10), one model, one process" if num_envs == 1
            else f"MuJoCo rollout, B models on {threads} threads")
    row = dict(section="physics", name=name, engine="mujoco", resolution=resolution,
               particles=particles, num_envs=num_envs, threads=threads,
               particle_substeps_per_s=rate, body_substeps_per_s=rate / particles,
               msenv_over_mujoco=msenv_rate / rate)
    target = MUJOCO_TARGETS.get((resolution, num_envs))
    if target is not None:
        row["target"] = f">= {target:g}x"
        row["met"] = "yes" if msenv_rate / rate >= target else "no"
    row["note"] = MUJOCO_NOTE
    return row


def _spring_check_row() -> dict:
    from msenv.bench import mujoco_peer

    check = mujoco_peer.spring_check()
    return dict(section="physics", name="MuJoCo tendon spring check", engine="mujoco",
                resolution=1, particles=8, zero_crossings_1s=check["zero_crossings_1s"],
                free_fall_deviation_m=check["free_fall_deviation_m"],
                note=("a stretched tendon oscillates about springlength and decays"
                      if check["oscillates"] else "TENDON SPRING DID NOT OSCILLATE")
                + "; deformed cube, 0.3 s free fall: largest position gap to msenv")


def peer_rows(quick: bool, measured: dict) -> list[dict]:
    """The MuJoCo peer's rows, or one row saying it is missing.

    measured: (resolution, B) -> (threads, MuJoCo rate, msenv rate), taken interleaved in `run`.
    """
    from msenv.bench import mujoco_peer

    if not mujoco_peer.available():
        return [_missing_mujoco_row()]
    return [_spring_check_row()] + [_mujoco_row(resolution, num_envs, *measured[resolution, num_envs])
                                    for resolution, num_envs in _mujoco_cases(quick)]


def _missing_mujoco_row() -> dict:
    return dict(section="physics", name="MuJoCo peer", engine="mujoco",
                note="mujoco not installed (pip install 'msenv[bench]'): rows skipped")


def run(quick: bool = False) -> list[dict]:
    """All rows of the physics section."""
    from msenv.bench import mujoco_peer

    repeats, min_seconds = (3, 0.05) if quick else (7, 0.3)
    rows = []
    naive = naive_rate(1, repeats, min_seconds)
    rows.append(dict(section="physics", name="seed loop, plain Python (explicit Euler)",
                     engine="seed", resolution=1, particles=8, num_envs=1, threads=1,
                     particle_substeps_per_s=naive, body_substeps_per_s=naive / 8,
                     ratio_to_naive=1.0))
    peer_cases = set(_mujoco_cases(quick)) if mujoco_peer.available() else set()
    measured = {}
    for resolution, num_envs in _cases(quick):
        with contextlib.ExitStack() as stack:
            runners = {"msenv": simulator_runner(resolution, num_envs)}
            if (resolution, num_envs) in peer_cases:
                run_, work, threads = _mujoco_runner(resolution, num_envs, stack)
                runners["mujoco"] = (run_, work)
            rates = interleaved(runners, repeats, min_seconds)
        particles = (resolution + 1) ** 3
        rows.append(dict(section="physics", name="msenv Simulator (semi-implicit)",
                         engine="msenv", resolution=resolution, particles=particles,
                         num_envs=num_envs, threads=_threads(num_envs),
                         particle_substeps_per_s=rates["msenv"],
                         body_substeps_per_s=rates["msenv"] / particles,
                         ratio_to_naive=rates["msenv"] / naive))
        if "mujoco" in rates:
            measured[resolution, num_envs] = (threads, rates["mujoco"], rates["msenv"])
    rows += peer_rows(quick, measured)
    rows += muscle_rows(quick, repeats, min_seconds)
    rows += contact_rows(quick, repeats, min_seconds)
    rows += thin_rows(quick, repeats, min_seconds)
    with tempfile.TemporaryDirectory() as empty_cache:
        cold = first_call_seconds(empty_cache)
        warm = first_call_seconds(empty_cache)
    rows.append(dict(section="physics", name="import + first step, cold (compiles the kernel)",
                     engine="msenv", seconds=cold))
    rows.append(dict(section="physics", name="import + first step, warm (cached kernel)",
                     engine="msenv", seconds=warm))
    return rows


def scaling_figure(rows: list[dict], path) -> None:
    """docs/scaling.png: particle-substeps/s against B and against particles per body."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    def series(engine, resolution=None, num_envs=None):
        picked = [r for r in rows if r.get("engine") == engine and "particle_substeps_per_s" in r
                  and (resolution is None or r.get("resolution") == resolution)
                  and (num_envs is None or r.get("num_envs") == num_envs)]
        key = "num_envs" if resolution is not None else "particles"
        picked.sort(key=lambda r: r[key])
        return [r[key] for r in picked], [r["particle_substeps_per_s"] for r in picked]

    figure = Figure(figsize=(11, 4.4), dpi=110)
    FigureCanvasAgg(figure)  # Agg, whatever pyplot's backend is
    left, right = figure.subplots(1, 2)
    style = dict(msenv=dict(color="C0", marker="o"), mujoco=dict(color="C3", marker="s"))
    x, y = series("msenv", resolution=1)
    threads = max(r["threads"] for r in rows if r.get("engine") == "msenv" and "threads" in r)
    left.plot(x, y, label=f"msenv Simulator (numba, {threads} threads from B = {_PARALLEL_MIN_BODIES})",
              **style["msenv"])
    x, y = series("mujoco", resolution=1)
    if x:
        left.plot(x, y, label="MuJoCo (mj_step at B = 1, rollout threads above)",
                  **style["mujoco"])
    x, y = series("seed", resolution=1)
    left.plot(x, y, "k^", label="seed loop, plain Python")
    left.set(xscale="log", yscale="log", xlabel="bodies B (resolution-1 cubes, 8 particles)",
             ylabel="particle-substeps / s", title="throughput against batch size")
    left.grid(True, which="both", alpha=0.3)
    left.legend(fontsize=8)

    sizes = sorted({r["num_envs"] for r in rows if r.get("engine") == "msenv"
                    and r.get("resolution", 1) > 1 and "num_envs" in r})
    for engine, label in (("msenv", "msenv"), ("mujoco", "MuJoCo")):
        for num_envs in sizes:
            x, y = series(engine, num_envs=num_envs)
            if len(x) > 1:
                right.plot(x, y, label=f"{label}, B = {num_envs}",
                           linestyle="-" if num_envs == max(sizes) else "--", **style[engine])
    right.set(xscale="log", yscale="log", xlabel="particles per body (cube resolution 1 to 4)",
              ylabel="particle-substeps / s", title="throughput against body size")
    ticks = sorted({r["particles"] for r in rows if "particles" in r})
    right.set_xticks(ticks, [str(t) for t in ticks])
    right.minorticks_off()
    right.grid(True, which="both", alpha=0.3)
    right.legend(fontsize=8)
    figure.suptitle("msenv vs MuJoCo, same cube, dt = 1 ms (median of repeats)")
    figure.tight_layout()
    figure.savefig(path)
