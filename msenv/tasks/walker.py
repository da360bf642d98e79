"""Walker: walk forward (+x) on flat ground with muscles (EvoGym's Walker, in 3-D)."""

from __future__ import annotations

import numpy as np

from msenv.physics.params import check_range
from msenv.tasks.base import WEIGHT_LIMIT
from msenv.tasks.robot import RobotTask, control_cost


class Walker(RobotTask):
    """`msenv/Walker-v0`: walk forward on flat ground by contracting and extending muscles.

    ## Description
    A soft voxel robot stands on the floor: by default `body="walker"`, a torso of three
    cells on a hind and a fore leg (3 x 2 x 1 cells of 1 m, 24 particles), every cell a muscle.
    It must move its centroid forward, along +x, as far as it can in 5 s. The open-loop gait
    of `agents.heuristics.periodic_gait` (every muscle a sine wave, with a searched frequency
    and phases) is the baseline to beat.

    ## Action Space
    `action_mode="muscle"` (the only mode): Box(-1, 1, (A,), float32), one entry per muscle
    (A = 5 for the walker), held over the 20 ms control step: a muscle cell's springs rest at
    L0 (1 + muscle_strength a), muscle_strength 0.3: -1 contracts the cell to 70 % of its
    size, +1 extends it to 130 %. Actions outside the box are clipped; NaN or infinite
    actions raise ValueError.

    ## Observation Space
    Box(float32) of 6 + 6N + 3 + A entries (158 for the walker): the centroid (3, m), its
    velocity (3, m/s), every particle's position and velocity relative to them (6N), the
    spring constants mapped as a stiffness action would (3, constant here), then `actuation`
    (A, the muscles' current actuation in [-1, 1]). `observation_layout` names every slice.

    ## Rewards
    The sum of these terms, each in `info` as `reward_<name>` (dt is the 20 ms control step):
    - `forward`: the robot centroid's displacement along x over the step (m): an episode's
      sum is the distance walked (EvoGym's Walker reward);
    - `ctrl`: -ctrl_weight * mean(action^2) * dt;
    - `unstable`, `escaped`: -10 if the simulation blows up or the robot leaves the arena.

    ## Starting State
    The robot at rest on the floor in its rest shape, its min corner at the origin, every
    particle moved along the floor (x and z) by a uniform draw of up to `start_noise`.

    ## Episode End
    Truncated after 250 steps (5 s) by `gymnasium.make`'s TimeLimit; `is_success` when the
    centroid is `success_distance` (4 m) or more ahead of its start. Terminated early only
    when the simulation becomes unstable or the robot leaves the arena.

    ## Arguments
    This task's keyword arguments (the env's own, shared by every task, follow in the
    factory's docstring, `help(msenv.envs.make_walker)`; this task's defaults of them:
    `body="walker"`, every spring constant 200 N/m); invalid values raise ValueError naming
    the argument. A `body=` of one's own is a voxel mask with `actuated=` its muscle cells.

    | argument | default | meaning |
    |---|---|---|
    | `ctrl_weight` | `0.1` | weight of the `ctrl` term |
    | `success_distance` | `4.0` | m the centroid must move forward for a success |
    | `start_noise` | `0.02` | m: largest start offset of a particle along the floor, in [0, 0.25] |

    ## Version History
    - v0: initial version.
    """

    env_defaults = {**RobotTask.env_defaults, "body": "walker"}

    def __init__(self, ctrl_weight: float = 0.1, success_distance: float = 4.0,
                 start_noise: float = 0.02):
        self.ctrl_weight = check_range("ctrl_weight", ctrl_weight, 0.0, WEIGHT_LIMIT, True, True)
        self.success_distance = check_range("success_distance", success_distance, 0.0, 1e4,
                                            False, True)
        self._set_start_noise(start_noise)

    def bind(self, body, num_envs, control_dt, action_mode):
        super().bind(body, num_envs, control_dt, action_mode)
        self.start_x = np.zeros(num_envs)
        self.last_x = np.zeros(num_envs)
        self._never = np.zeros(num_envs, dtype=bool)
        self._never.flags.writeable = False

    def initial_state(self, index, rng):
        positions = self.start_positions(rng)
        self.start_x[index] = self.last_x[index] = self.robot_centroid_at(positions)[0]
        return positions, self._at_rest

    def outcome(self, sim, action):
        x = self.robot_centroid(sim)[:, 0]
        terms = {"forward": x - self.last_x,
                 "ctrl": control_cost(action, self.ctrl_weight, self.control_dt)}
        self.last_x = x
        return terms, self._never, x - self.start_x >= self.success_distance
