"""Jumper: jump as high as possible in place with muscles (EvoGym's Jumper, in 3-D)."""

from __future__ import annotations

import numpy as np

from msenv.physics.params import check_range
from msenv.tasks.base import WEIGHT_LIMIT
from msenv.tasks.robot import RobotTask


class Jumper(RobotTask):
    """`msenv/Jumper-v0`: jump as high as possible, in place, by muscles alone.

    ## Description
    A soft voxel robot stands on the floor: by default `body="jumper"`, a block of four
    muscle cells (2 x 2 x 1 cells of 1 m, 18 particles). It must raise its centroid as high
    as it can above its start, without drifting along the floor. Contracting, then extending
    at once, stores and releases the springs' energy: the tuned contract-then-extend pulse of
    `agents.heuristics.jump_pulse` is the baseline to beat.

    ## Action Space
    `action_mode="muscle"` (the only mode): Box(-1, 1, (A,), float32), one entry per muscle
    (A = 4 for the jumper), held over the 20 ms control step: a muscle cell's springs rest at
    L0 (1 + muscle_strength a), muscle_strength 0.3. Actions outside the box are clipped;
    NaN or infinite actions raise ValueError.

    ## Observation Space
    Box(float32) of 6 + 6N + 3 + 1 + A entries (122 for the jumper): the centroid (3, m),
    its velocity (3, m/s), every particle's position and velocity relative to them (6N), the
    spring constants mapped as a stiffness action would (3, constant here), `best_height`
    (m, the centroid's highest rise above its start so far this episode: what the `height`
    term pays on), then `actuation` (A, the muscles' actuation in [-1, 1]).

    ## Rewards
    The sum of these terms, each in `info` as `reward_<name>`:
    - `height`: 10 times the centroid's rise above its highest point so far this episode (m):
      an episode's sum is 10 times the height of its best jump. EvoGym's Jumper pays
      10 dy on every step, whose sum is 10 times the final height: it judges where the body
      is when the time runs out, not how high it jumped. Here coming down costs nothing.
    - `drift`: -5 times the centroid's horizontal displacement over the step (m, the length
      of its x-z move; EvoGym's -5 |dx|, in 3-D);
    - `unstable`, `escaped`: -10 if the simulation blows up or the robot leaves the arena.

    ## Starting State
    The robot at rest on the floor in its rest shape, its min corner at the origin, every
    particle moved along the floor (x and z) by a uniform draw of up to `start_noise`.

    ## Episode End
    Truncated after 150 steps (3 s) by `gymnasium.make`'s TimeLimit; `is_success` once the
    centroid has risen `success_height` (1 m) above its start. Terminated early only when
    the simulation becomes unstable or the robot leaves the arena.

    ## Arguments
    This task's keyword arguments (the env's own, shared by every task, follow in the
    factory's docstring, `help(msenv.envs.make_jumper)`; this task's defaults of them:
    `body="jumper"`, every spring constant 200 N/m); invalid values raise ValueError naming
    the argument. A `body=` of one's own is a voxel mask with `actuated=` its muscle cells.

    | argument | default | meaning |
    |---|---|---|
    | `height_weight` | `10.0` | weight of the `height` term |
    | `drift_weight` | `5.0` | weight of the `drift` term |
    | `success_height` | `1.0` | m the centroid must rise for a success |
    | `start_noise` | `0.02` | m: largest start offset of a particle along the floor, in [0, 0.25] |

    ## Version History
    - v0: initial version.
    """

    env_defaults = {**RobotTask.env_defaults, "body": "jumper"}
    own_extras = (("best_height", 1),)

    def __init__(self, height_weight: float = 10.0, drift_weight: float = 5.0,
                 success_height: float = 1.0, start_noise: float = 0.02):
        self.height_weight = check_range("height_weight", height_weight, 0.0, WEIGHT_LIMIT,
                                         True, True)
        self.drift_weight = check_range("drift_weight", drift_weight, 0.0, WEIGHT_LIMIT, True,
                                        True)
        self.success_height = check_range("success_height", success_height, 0.0, 1e3, False,
                                          True)
        self._set_start_noise(start_noise)

    def bind(self, body, num_envs, control_dt, action_mode):
        super().bind(body, num_envs, control_dt, action_mode)
        self.start_height = np.zeros(num_envs)
        self.best = np.zeros(num_envs)  # highest centroid rise above the start so far
        self.last_xz = np.zeros((num_envs, 2))
        self._never = np.zeros(num_envs, dtype=bool)
        self._never.flags.writeable = False

    def initial_state(self, index, rng):
        positions = self.start_positions(rng)
        centroid = self.robot_centroid_at(positions)
        self.start_height[index] = centroid[1]
        self.best[index] = 0.0
        self.last_xz[index] = centroid[[0, 2]]
        return positions, self._at_rest

    def own_extra_bounds(self):
        return np.array([0.0]), np.array([1000.0])

    def own_extras_of(self, sim):
        return self.best[:, None]

    def outcome(self, sim, action):
        centroid = self.robot_centroid(sim)
        rise = centroid[:, 1] - self.start_height
        best = np.maximum(self.best, rise)
        xz = centroid[:, ::2]  # x and z (a view: no fancy index)
        step = xz - self.last_xz
        terms = {"height": self.height_weight * (best - self.best),
                 "drift": -self.drift_weight * np.sqrt(np.einsum("ij,ij->i", step, step))}
        self.best, self.last_xz = best, xz
        return terms, self._never, best >= self.success_height
