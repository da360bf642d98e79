"""Carrier: walk forward carrying a passive soft box on top (EvoGym's Carrier, in 3-D)."""

from __future__ import annotations

import numpy as np

from msenv.physics.params import check_range
from msenv.tasks.base import WEIGHT_LIMIT
from msenv.tasks.robot import CONTACT_MARGIN, BoxTask, control_cost


class Carrier(BoxTask):
    """`msenv/Carrier-v0`: walk forward with a soft box resting on the robot's back.

    ## Description
    The walker robot (`body="walker"`: a torso of three cells on a hind and a fore leg, 3 x 2 x 1
    cells of 1 m, every cell a muscle) starts with a passive soft box (a cube of `box_size`,
    1 m: 8 particles of the robot's particle mass, its springs the robot's) resting on its
    back, centred over it. Box and robot collide (msenv's contact between bodies, with
    friction). The robot must carry the box forward (+x) without dropping it.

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
    - `robot`: robot_weight (0.5) times the robot centroid's x displacement (m) (EvoGym's
      Carrier pays half of each);
    - `ctrl`: -ctrl_weight * mean(action^2) * dt;
    - `fall`: -fall_penalty (5) on the step the box falls;
    - `unstable`, `escaped`: -10 if the simulation blows up or the scene leaves the arena.

    ## Starting State
    The robot at rest on the floor in its rest shape, its min corner at the origin, every
    particle of it moved along the floor (x and z) by up to `start_noise`; the box at rest
    over the robot's footprint, centred, `box_gap` (0) above where it rests: contact between
    bodies pushes from 5 % of the shortest cell edge outside a face, so the box starts that
    far above the robot's highest point, plus `box_gap`.

    ## Episode End
    Terminated when the box falls, its centroid dropping below the robot's (a failure);
    truncated after 250 steps (5 s) by `gymnasium.make`'s TimeLimit. `is_success` when the
    box is `success_distance` (2 m) or more ahead of its start and has not fallen. Also
    terminated when the simulation becomes unstable or the scene leaves the arena.

    ## Arguments
    This task's keyword arguments (the env's own, shared by every task, follow in the
    factory's docstring, `help(msenv.envs.make_carrier)`; this task's defaults of them:
    `body="walker"`, every spring constant 200 N/m); invalid values raise ValueError naming
    the argument. A `body=` of one's own is a voxel mask with `actuated=` its muscle cells.

    | argument | default | meaning |
    |---|---|---|
    | `box_size` | `1.0` | m: edge of the box, in [0.1, 10] |
    | `box_gap` | `0.0` | m: the box's start height above its resting height, in [0, 10] |
    | `box_weight` | `0.5` | weight of the `box` term |
    | `robot_weight` | `0.5` | weight of the `robot` term |
    | `ctrl_weight` | `0.1` | weight of the `ctrl` term |
    | `fall_penalty` | `5.0` | the `fall` term on the step the box falls |
    | `success_distance` | `2.0` | m the box must move forward for a success |
    | `start_noise` | `0.02` | m: largest start offset of a particle along the floor, in [0, 0.25] |

    ## Version History
    - v0: initial version.
    """

    env_defaults = {**BoxTask.env_defaults, "body": "walker"}
    placement_hint = "the box starts box_gap above its highest point"

    def __init__(self, box_size: float = 1.0, box_gap: float = 0.0, box_weight: float = 0.5,
                 robot_weight: float = 0.5, ctrl_weight: float = 0.1, fall_penalty: float = 5.0,
                 success_distance: float = 2.0, start_noise: float = 0.02):
        self._set_box_size(box_size)
        if isinstance(box_gap, (int, float)) and not isinstance(box_gap, bool) and box_gap < 0:
            raise ValueError(f"box_gap must be >= 0 (a negative gap starts the box inside the "
                             f"robot), got {box_gap!r}")
        self.box_gap = check_range("box_gap", box_gap, 0.0, 10.0, True, True)
        self.box_weight = check_range("box_weight", box_weight, 0.0, WEIGHT_LIMIT, True, True)
        self.robot_weight = check_range("robot_weight", robot_weight, 0.0, WEIGHT_LIMIT, True,
                                        True)
        self.ctrl_weight = check_range("ctrl_weight", ctrl_weight, 0.0, WEIGHT_LIMIT, True, True)
        self.fall_penalty = check_range("fall_penalty", fall_penalty, 0.0, WEIGHT_LIMIT, True,
                                        True)
        self.success_distance = check_range("success_distance", success_distance, 0.0, 1e4,
                                            False, True)
        self._set_start_noise(start_noise)

    def box_origin(self, robot):
        low, high = robot.positions.min(axis=0), robot.positions.max(axis=0)
        centre = 0.5 * (low + high)
        half = 0.5 * self.box_size
        # Contact pushes from `margin` outside a face (kernels/stages/contact.py): a box
        # placed closer would start pressed in, and be thrown off.
        edges = robot.rest_lengths[robot.spring_types == 0]
        margin = CONTACT_MARGIN * min(edges.min(initial=self.box_size), self.box_size)
        return np.array([centre[0] - half, high[1] + margin + self.box_gap, centre[2] - half])

    def bind(self, body, num_envs, control_dt, action_mode):
        super().bind(body, num_envs, control_dt, action_mode)
        self.start_box_x = np.zeros(num_envs)
        self.last_box_x = np.zeros(num_envs)
        self.last_robot_x = np.zeros(num_envs)

    def initial_state(self, index, rng):
        positions = self.start_positions(rng)
        self.start_box_x[index] = self.last_box_x[index] = positions[self.box_particles, 0].mean()
        self.last_robot_x[index] = self.robot_centroid_at(positions)[0]
        return positions, self._at_rest

    def outcome(self, sim, action):
        robot, box = self.robot_centroid(sim), self.box_centroid(sim)
        fallen = box[:, 1] < robot[:, 1]
        terms = {"box": self.box_weight * (box[:, 0] - self.last_box_x),
                 "robot": self.robot_weight * (robot[:, 0] - self.last_robot_x),
                 "ctrl": control_cost(action, self.ctrl_weight, self.control_dt),
                 "fall": -self.fall_penalty * fallen}
        self.last_box_x, self.last_robot_x = box[:, 0], robot[:, 0]
        success = (box[:, 0] - self.start_box_x >= self.success_distance) & ~fallen
        return terms, fallen, success
