"""Pusher: push a passive soft box forward across the floor (EvoGym's Pusher, in 3-D)."""

from __future__ import annotations

import numpy as np

from msenv.physics.params import check_range
from msenv.tasks.base import WEIGHT_LIMIT
from msenv.tasks.robot import BoxTask, control_cost


class Pusher(BoxTask):
    """`msenv/Pusher-v0`: push a soft box forward along the floor, staying with it.

    ## Description
    The walker robot (`body="walker"`: a torso of three cells on a hind and a fore leg, 3 x 2 x 1
    cells of 1 m, every cell a muscle) starts behind a passive soft box (a cube of `box_size`,
    1 m: 8 particles of the robot's particle mass, its springs the robot's) resting on the
    floor `box_distance` (0.1 m) ahead of it. Box and robot collide (msenv's contact between
    bodies, with friction); the box slides on the floor with the floor's friction. The robot
    must push the box forward (+x) and keep up with it.

    ## Action Space
    `action_mode="muscle"` (the only mode): Box(-1, 1, (A,), float32), one entry per muscle
    (A = 5 for the walker), held over the 20 ms control step: a muscle cell's springs rest at
    L0 (1 + muscle_strength a), muscle_strength 0.3. Actions outside the box are clipped;
    NaN or infinite actions raise ValueError.

    ## Observation Space
    Box(float32) of 6 + 6N + 3 + 6 + A entries, N counting the robot's and the box's particles
    (212 for the walker and a box): the scene's centroid (3, m) and its velocity (3, m/s),
    every particle's position and velocity relative to them (6N, the robot's particles first),
    the spring constants mapped as a stiffness action would (3, constant here),
    `box_position` and `box_velocity` (3 + 3, the box's centroid relative to the robot's),
    then `actuation` (A, the muscles' actuation in [-1, 1]).

    ## Rewards
    The sum of these terms, each in `info` as `reward_<name>` (dt is the 20 ms control step):
    - `box`: box_weight (0.5) times the box centroid's x displacement over the step (m);
    - `robot`: robot_weight (0.5) times the robot centroid's x displacement (m);
    - `separation`: -separation_weight (1) times the growth over the step of the horizontal
      (x-z) distance between the robot's and the box's centroids (m): losing contact costs,
      closing in pays it back (EvoGym's Pusher);
    - `ctrl`: -ctrl_weight * mean(action^2) * dt;
    - `unstable`, `escaped`: -10 if the simulation blows up or the scene leaves the arena.

    ## Starting State
    The robot at rest on the floor in its rest shape, its min corner at the origin, every
    particle of it moved along the floor (x and z) by up to `start_noise`; the box at rest on
    the floor, `box_distance` ahead of the robot's front (its largest x), centred on the
    robot's depth (z).

    ## Episode End
    Truncated after 250 steps (5 s) by `gymnasium.make`'s TimeLimit; `is_success` when the
    box is `success_distance` (2 m) or more ahead of its start. Terminated early only when
    the simulation becomes unstable or the scene leaves the arena.

    ## Arguments
    This task's keyword arguments (the env's own, shared by every task, follow in the
    factory's docstring, `help(msenv.envs.make_pusher)`; this task's defaults of them:
    `body="walker"`, every spring constant 200 N/m); invalid values raise ValueError naming
    the argument. A `body=` of one's own is a voxel mask with `actuated=` its muscle cells.

    | argument | default | meaning |
    |---|---|---|
    | `box_size` | `1.0` | m: edge of the box, in [0.1, 10] |
    | `box_distance` | `0.1` | m: the box's start distance ahead of the robot, in [0, 100]; contact pushes from 5 % of the shortest cell edge |
    | `box_weight` | `0.5` | weight of the `box` term |
    | `robot_weight` | `0.5` | weight of the `robot` term |
    | `separation_weight` | `1.0` | weight of the `separation` term |
    | `ctrl_weight` | `0.1` | weight of the `ctrl` term |
    | `success_distance` | `2.0` | m the box must move forward for a success |
    | `start_noise` | `0.02` | m: largest start offset of a particle along the floor, in [0, 0.25] |

    ## Version History
    - v0: initial version.
    """

    env_defaults = {**BoxTask.env_defaults, "body": "walker"}
    placement_hint = "the box starts box_distance ahead of its largest x"

    def __init__(self, box_size: float = 1.0, box_distance: float = 0.1,
                 box_weight: float = 0.5, robot_weight: float = 0.5,
                 separation_weight: float = 1.0, ctrl_weight: float = 0.1,
                 success_distance: float = 2.0, start_noise: float = 0.02):
        self._set_box_size(box_size)
        if (isinstance(box_distance, (int, float)) and not isinstance(box_distance, bool)
                and box_distance < 0):
            raise ValueError(f"box_distance must be >= 0 (a negative distance starts the robot "
                             f"inside the box), got {box_distance!r}")
        self.box_distance = check_range("box_distance", box_distance, 0.0, 100.0, True, True)
        self.box_weight = check_range("box_weight", box_weight, 0.0, WEIGHT_LIMIT, True, True)
        self.robot_weight = check_range("robot_weight", robot_weight, 0.0, WEIGHT_LIMIT, True,
                                        True)
        self.separation_weight = check_range("separation_weight", separation_weight, 0.0,
                                             WEIGHT_LIMIT, True, True)
        self.ctrl_weight = check_range("ctrl_weight", ctrl_weight, 0.0, WEIGHT_LIMIT, True, True)
        self.success_distance = check_range("success_distance", success_distance, 0.0, 1e4,
                                            False, True)
        self._set_start_noise(start_noise)

    def box_origin(self, robot):
        low, high = robot.positions.min(axis=0), robot.positions.max(axis=0)
        centre_z = 0.5 * (low[2] + high[2])
        return np.array([high[0] + self.box_distance, 0.0, centre_z - 0.5 * self.box_size])

    def bind(self, body, num_envs, control_dt, action_mode):
        super().bind(body, num_envs, control_dt, action_mode)
        self.start_box_x = np.zeros(num_envs)
        self.last_box = np.zeros((num_envs, 3))
        self.last_robot = np.zeros((num_envs, 3))

    def initial_state(self, index, rng):
        positions = self.start_positions(rng)
        self.last_box[index] = positions[self.box_particles].mean(axis=0)
        self.start_box_x[index] = self.last_box[index, 0]
        self.last_robot[index] = self.robot_centroid_at(positions)
        return positions, self._at_rest

    def outcome(self, sim, action):
        robot, box = self.robot_centroid(sim), self.box_centroid(sim)
        terms = {"box": self.box_weight * (box[:, 0] - self.last_box[:, 0]),
                 "robot": self.robot_weight * (robot[:, 0] - self.last_robot[:, 0]),
                 "separation": -self.separation_weight * (_apart(box, robot)
                                                          - _apart(self.last_box, self.last_robot)),
                 "ctrl": control_cost(action, self.ctrl_weight, self.control_dt)}
        self.last_box, self.last_robot = box, robot
        return terms, self._never, box[:, 0] - self.start_box_x >= self.success_distance


def _apart(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """(B,) horizontal (x-z) distance in m between (B, 3) points."""
    dx, dz = first[:, 0] - second[:, 0], first[:, 2] - second[:, 2]
    return np.sqrt(dx * dx + dz * dz)
