"""The MuJoCo peer of the physics section: the same mass-spring cube, built in MJCF.

Every particle is a body on three slide joints (x, y, z) with a small sphere geom of the
particle's mass; every msenv spring is a spatial tendon between sites at the two particle
centres, with `stiffness` = k, `damping` = kd and `springlength` = the rest length (MuJoCo's
passive tendon spring-damper: f = -k (L - L0) - kd dL/dt along the tendon, which is msenv's
damped spring). The per-particle drag is joint damping on the slide joints. Gravity points down
MuJoCo's z (msenv's y). The floor is a plane; contact with it is MuJoCo's soft constraint contact
(default solref/solimp, condim 3, friction mu), not msenv's penalty floor, so the two agree in
the air and only approximately on the floor. Spheres collide with the floor only, not with each
other. The integrator is MuJoCo's "Euler" (semi-implicit Euler with implicit joint damping): the
closest to msenv's semi-implicit Euler, and the fastest of MuJoCo's integrators on this model.

Throughput is in particle-substeps per second, like the rest of the physics section: one
`mj_step` of a cube of N particles is N particle-substeps.
"""

from __future__ import annotations

import os

import numpy as np

from msenv.physics import Body, PhysicsParams, Simulator

SUBSTEPS_PER_CALL = 10
CYCLE_SECONDS = 2.0  # a body is reset after this much simulated time (it falls 1 m, lands, rests)
HEIGHT = 1.0  # m from the floor to the cube's bottom at reset
RADIUS = 0.02  # m, the sphere geom of a particle (only its contact with the floor matters)
INTEGRATOR = "Euler"

try:
    import mujoco
except ImportError:  # pragma: no cover - exercised only without the bench extra
    mujoco = None


def available() -> bool:
    """Whether MuJoCo can be imported."""
    return mujoco is not None


def _num(value: float) -> str:
    return f"{float(value):.17g}"


def cube_mjcf(resolution: int = 1, params: PhysicsParams | None = None,
              height: float = HEIGHT) -> str:
    """MJCF of `Body.cube(resolution=resolution)` with msenv's parameters (see the module doc)."""
    params = PhysicsParams() if params is None else params
    body = Body.cube(resolution=resolution)
    # msenv's y is up, MuJoCo's z: (x, y, z) -> (x, z, y). The swap mirrors the scene, which
    # changes nothing for a cube that falls straight down (spring_check maps positions back).
    p = body.positions
    centres = np.stack([p[:, 0], p[:, 2], p[:, 1] + height], axis=1)
    drag = _num(params.drag)
    lines = [
        '<mujoco model="msenv_cube">',
        f'  <option timestep="{_num(params.dt)}" gravity="0 0 {_num(-params.gravity)}" '
        f'integrator="{INTEGRATOR}"/>',
        "  <worldbody>",
        '    <geom name="floor" type="plane" size="0 0 1" contype="0" conaffinity="1" '
        f'friction="{_num(params.friction)} 0.005 0.0001"/>',
    ]
    for i, (x, y, z) in enumerate(centres):
        lines.append(
            f'    <body name="p{i}" pos="{_num(x)} {_num(y)} {_num(z)}">'
            f'<joint type="slide" axis="1 0 0" damping="{drag}"/>'
            f'<joint type="slide" axis="0 1 0" damping="{drag}"/>'
            f'<joint type="slide" axis="0 0 1" damping="{drag}"/>'
            f'<geom type="sphere" size="{_num(RADIUS)}" mass="{_num(params.mass)}" '
            'contype="1" conaffinity="0"/>'
            f'<site name="s{i}"/></body>'
        )
    lines += ["  </worldbody>", "  <tendon>"]
    stiffness = params.stiffness
    for (a, b), kind, rest in zip(body.springs, body.spring_types, body.rest_lengths):
        lines.append(
            f'    <spatial stiffness="{_num(stiffness[kind])}" damping="{_num(params.damping)}" '
            f'springlength="{_num(rest)}"><site site="s{a}"/><site site="s{b}"/></spatial>'
        )
    lines += ["  </tendon>", "</mujoco>"]
    return "\n".join(lines)


def build(resolution: int = 1, params: PhysicsParams | None = None):
    """(MjModel, MjData, Body) of the cube at rest `HEIGHT` above the floor."""
    model = mujoco.MjModel.from_xml_string(cube_mjcf(resolution, params))
    return model, mujoco.MjData(model), Body.cube(resolution=resolution)


def spring_check() -> dict:
    """Does MuJoCo's tendon spring do what msenv's spring does? Two checks on a res-1 cube.

    1. Without gravity, one particle pulled 0.1 m out: the most stretched tendon's length must
       oscillate about its springlength (zero crossings of L - L0 in 1 s) and decay.
    2. The same deformed cube in free fall for 0.3 s in both simulators: the largest particle
       position difference in m (small when the models agree; MuJoCo's drag is implicit).
    """
    model, data, body = build(1)
    model.opt.gravity[:] = 0.0
    data.qpos[3 * 7] = 0.1
    mujoco.mj_forward(model, data)
    rest = model.tendon_lengthspring[:, 0].copy()
    stretch = []
    for _ in range(1000):
        mujoco.mj_step(model, data)
        stretch.append(data.ten_length - rest)
    stretch = np.array(stretch)
    tendon = int(np.argmax(np.abs(stretch[0])))
    crossings = int((np.diff(np.sign(stretch[:, tendon])) != 0).sum())
    decay = float(np.abs(stretch[-100:, tendon]).max() / np.abs(stretch[0, tendon]))

    model, data, body = build(1)
    data.qpos[3 * 7] = 0.1
    sim = Simulator(body.translated((0.0, HEIGHT, 0.0)), PhysicsParams())
    x0 = sim.x[0].copy()
    x0[7, 0] += 0.1
    sim.reset(positions=x0)
    for _ in range(300):
        mujoco.mj_step(model, data)
        sim.step(1)
    mujoco_x = data.xpos[1:][:, [0, 2, 1]]  # back to msenv's frame
    deviation = float(np.abs(sim.x[0] - mujoco_x).max())
    return dict(zero_crossings_1s=crossings, amplitude_left_after_1s=decay,
                free_fall_deviation_m=deviation,
                oscillates=bool(crossings >= 4 and decay < 0.5))


def single_runner(resolution: int):
    """(run, work): `mj_step(nstep=10)` on one model in this process, reset every 2 s."""
    model, data, body = build(resolution)
    mujoco.mj_step(model, data, nstep=SUBSTEPS_PER_CALL)

    def run():
        mujoco.mj_step(model, data, nstep=SUBSTEPS_PER_CALL)
        if data.time > CYCLE_SECONDS:  # keep it near the floor, as msenv's bench does
            mujoco.mj_resetData(model, data)

    return run, body.num_particles * SUBSTEPS_PER_CALL


def _cycle_states(model, count: int) -> np.ndarray:
    """`count` full physics states spread evenly over one fall-land-rest cycle."""
    data = mujoco.MjData(model)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    size = mujoco.mj_stateSize(model, spec)
    steps = int(round(CYCLE_SECONDS / model.opt.timestep))
    states = np.empty((steps, size))
    for t in range(steps):
        mujoco.mj_getState(model, data, states[t], spec)
        mujoco.mj_step(model, data)
    return states[np.linspace(0, steps - 1, count).astype(np.int64)]


def threads() -> int:
    """Threads for the batched peer: one per core."""
    return max(1, os.cpu_count() or 1)


def batch_runner(resolution: int, num_envs: int, nthread: int | None = None):
    """(run, work, close): B bodies stepped by `mujoco.rollout` on a pool of threads.

    Each call rolls all B bodies forward 10 substeps from states spread over the fall-land-rest
    cycle (the same mix of free flight and floor contact as msenv's batch), in MuJoCo's C++
    thread pool: one MjData per thread, no Python in the loop. `close` stops the pool.
    """
    from mujoco import rollout

    nthread = threads() if nthread is None else nthread
    model, _, body = build(resolution)
    initial = _cycle_states(model, num_envs)
    datas = [mujoco.MjData(model) for _ in range(nthread)]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    out = np.empty((num_envs, SUBSTEPS_PER_CALL, mujoco.mj_stateSize(model, spec)))
    pool = rollout.Rollout(nthread=nthread if nthread > 1 else 0)

    def run():
        pool.rollout(model, datas, initial, nstep=SUBSTEPS_PER_CALL, state=out)

    run()  # thread start-up outside the timing
    return run, num_envs * body.num_particles * SUBSTEPS_PER_CALL, pool.close
