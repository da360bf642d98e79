"""SoftLanding: a body dropped onto the floor must land softly, without bounce or collapse."""

from __future__ import annotations

import numpy as np

from msenv.physics.params import check_range
from msenv.tasks.base import WEIGHT_LIMIT, Task, check_interval, random_rotation


class SoftLanding(Task):
    """`msenv/SoftLanding-v0`: land a falling body softly, then stand firm.

    ## Description
    A mass-spring cube (or `body="four_cubes"`) falls onto the floor. Its springs must cushion
    the payload, the body's top layer of particles, and then hold the rest shape: a small
    payload load, no bounce, no collapse, and at rest every cell within
    `settle_shape_tolerance` (3 %) of its volume. Soft springs cushion the impact but sag
    under the payload; springs firm enough to hold the rest shape land hard. No constant
    setting does both (a grid search over the three constants is the baseline in
    `agents.heuristics`); softening for the impact and firming up afterwards does.

    ## Action Space
    Default `action_mode="stiffness"`: Box(-1, 1, (3,), float32) setting the REGULAR, FACE and
    DIAGONAL spring constants, mapped log-linearly onto `stiffness_range` (10 to 20,000 N/m).
    `action_mode="force"` applies forces instead (see `MassSpringVectorEnv`). Actions outside
    the box are clipped; NaN or infinite actions raise ValueError.

    ## Observation Space
    Box(float32) of 6 + 6N + 3 + 2 entries (59 for the cube): centroid (3, m), centroid
    velocity (3, m/s), particle positions relative to the centroid (3N) and velocities relative
    to the centroid velocity (3N), the spring constants mapped like the action (3), then
    `lowest_height` (m) and `payload_load` (g). Bounded by +-1000.

    ## Rewards
    The sum of these terms, each in `info` as `reward_<name>` (dt is the 20 ms control step):
    - `impact`: -impact_weight * max(0, load - 1)^2 * dt, the load being the payload's upward
      acceleration plus g, in g (1 at rest, 0 in free fall), from its mean velocity change
      over the control step;
    - `bounce`: -bounce_weight * max(0, centroid upward speed) * dt while the body is in the
      air (its lowest point above `bounce_clearance`) after it first touched;
    - `shape`: -shape_weight * mean |cell volume ratio - 1| * dt;
    - `settled`: +settle_bonus on the step it settles (success);
    - `collapse`: -collapse_penalty on the step a cell falls below `min_volume_ratio` (failure);
    - `unstable`, `escaped`: -10 if the simulation blows up or the body leaves the arena.

    ## Starting State
    The body at rest in shape, its lowest particle at a height drawn from
    `drop_height_range` (1 to 2 m), tilted by a random rotation of up to `max_tilt` (0.2 rad),
    with a lateral velocity of up to `max_lateral_speed` (0.5 m/s) in a random direction.

    ## Episode End
    Terminated when it has settled (touched, every particle slower than `settle_speed`, every
    cell within `settle_shape_tolerance` of its rest volume: `is_success`), when a cell
    collapses, when the simulation becomes unstable or the body leaves the arena. Truncated
    after 250 steps (5 s) by `gymnasium.make`'s TimeLimit.

    ## Arguments
    This task's keyword arguments (the env's own, shared by every task, follow in the
    factory's docstring, `help(msenv.envs.make_soft_landing)`); invalid values raise
    ValueError naming the argument:

    | argument | default | meaning |
    |---|---|---|
    | `drop_height_range` | `(1.0, 2.0)` | (low, high) m: the lowest particle's start height |
    | `max_tilt` | `0.2` | largest start tilt in rad, about a random horizontal axis |
    | `max_lateral_speed` | `0.5` | largest start speed along the floor in m/s |
    | `impact_weight` | `2.0` | weight of the `impact` term |
    | `bounce_weight` | `5.0` | weight of the `bounce` term |
    | `shape_weight` | `2.0` | weight of the `shape` term |
    | `settle_bonus` | `5.0` | reward on the step the body settles |
    | `collapse_penalty` | `10.0` | penalty on the step a cell collapses |
    | `min_volume_ratio` | `0.3` | a cell below this fraction of its rest volume collapses |
    | `settle_speed` | `0.05` | m/s every particle must be below to settle |
    | `settle_shape_tolerance` | `0.03` | largest cell volume error when settled |
    | `bounce_clearance` | `0.01` | m above the floor from which the body counts as airborne |

    ## Version History
    - v0: initial version.
    """

    default_action_mode = "stiffness"
    # From too soft to collapse under a 2 m drop (10 N/m) to far stiffer than the default.
    default_stiffness_range = (10.0, 20000.0)
    extra_names = ("lowest_height", "payload_load")

    def __init__(self, drop_height_range=(1.0, 2.0), max_tilt: float = 0.2,
                 max_lateral_speed: float = 0.5, impact_weight: float = 2.0,
                 bounce_weight: float = 5.0, shape_weight: float = 2.0,
                 settle_bonus: float = 5.0, collapse_penalty: float = 10.0,
                 min_volume_ratio: float = 0.3, settle_speed: float = 0.05,
                 settle_shape_tolerance: float = 0.03, bounce_clearance: float = 0.01):
        self.drop_height_range = check_interval("drop_height_range", drop_height_range, 0.0, 100.0)
        self.max_tilt = check_range("max_tilt", max_tilt, 0.0, np.pi, True, True)
        self.max_lateral_speed = check_range("max_lateral_speed", max_lateral_speed, 0.0, 100.0,
                                             True, True)
        self.impact_weight = check_range("impact_weight", impact_weight, 0.0, WEIGHT_LIMIT, True, True)
        self.bounce_weight = check_range("bounce_weight", bounce_weight, 0.0, WEIGHT_LIMIT, True, True)
        self.shape_weight = check_range("shape_weight", shape_weight, 0.0, WEIGHT_LIMIT, True, True)
        self.settle_bonus = check_range("settle_bonus", settle_bonus, 0.0, WEIGHT_LIMIT, True, True)
        self.collapse_penalty = check_range("collapse_penalty", collapse_penalty, 0.0, WEIGHT_LIMIT,
                                            True, True)
        self.min_volume_ratio = check_range("min_volume_ratio", min_volume_ratio, 0.0, 1.0)
        self.settle_speed = check_range("settle_speed", settle_speed, 0.0, 1e3, False, True)
        self.settle_shape_tolerance = check_range("settle_shape_tolerance",
                                                  settle_shape_tolerance, 0.0, 1.0, False)
        self.bounce_clearance = check_range("bounce_clearance", bounce_clearance, 0.0, 100.0, True,
                                            True)

    def bind(self, body, num_envs, control_dt, action_mode):
        super().bind(body, num_envs, control_dt, action_mode)
        self.payload = body.top_particles()
        self.centre = body.positions.mean(axis=0)
        self.touched = np.zeros(num_envs, dtype=bool)
        self.payload_velocity = np.zeros(num_envs)
        self.load = np.zeros(num_envs)

    def check_arena(self, arena_size):
        # The centroid starts at most the body's reach above its lowest particle.
        reach = float(np.linalg.norm(self.body.positions - self.centre, axis=1).max())
        if self.drop_height_range[1] + reach > arena_size:
            raise ValueError(f"drop_height_range must start the body inside the arena: a drop "
                             f"from {self.drop_height_range[1]:g} m puts its centroid up to "
                             f"{self.drop_height_range[1] + reach:g} m high, beyond arena_size "
                             f"{arena_size:g} m")

    def initial_state(self, index, rng):
        rotation = random_rotation(rng, self.max_tilt)
        shape = (self.body.positions - self.centre) @ rotation.T
        height = rng.uniform(*self.drop_height_range)
        positions = shape + np.array([0.0, height - shape[:, 1].min(), 0.0])
        heading = rng.uniform(0.0, 2 * np.pi)
        speed = rng.uniform(0.0, self.max_lateral_speed)
        velocity = speed * np.array([np.cos(heading), 0.0, np.sin(heading)])
        self.touched[index] = False
        self.payload_velocity[index] = 0.0
        self.load[index] = 0.0
        return positions, np.broadcast_to(velocity, positions.shape)

    def before_step(self, sim):
        self.payload_velocity = sim.centroid_velocity(self.payload)[:, 1]

    def extras(self, sim):
        return np.stack([sim.lowest_height(), self.load], axis=1)

    def extra_bounds(self):
        return np.array([-1.0, -100.0]), np.array([100.0, 100.0])

    def outcome(self, sim, action):
        dt = self.control_dt
        after = sim.centroid_velocity(self.payload)[:, 1]
        # In units of the simulator's g; in zero gravity (no weight to compare with) in m/s^2.
        g = sim.params.gravity or 1.0
        self.load = (after - self.payload_velocity) / (dt * g) + 1.0
        lowest = sim.lowest_height()
        self.touched |= lowest < 0.0
        airborne = self.touched & (lowest > self.bounce_clearance)
        rising = np.maximum(sim.centroid_velocity()[:, 1], 0.0) * airborne
        ratios = sim.volume_ratio()
        error = np.abs(ratios - 1.0)
        shape_error = np.add.reduce(error, axis=1) * (1.0 / error.shape[1])
        collapsed = ratios.min(axis=1) < self.min_volume_ratio
        settled = (self.touched & (sim.max_speed() < self.settle_speed)
                   & (error.max(axis=1) < self.settle_shape_tolerance) & ~collapsed)
        terms = {
            "impact": -self.impact_weight * np.maximum(self.load - 1.0, 0.0) ** 2 * dt,
            "bounce": -self.bounce_weight * rising * dt,
            "shape": -self.shape_weight * shape_error * dt,
            "settled": self.settle_bonus * settled,
            "collapse": -self.collapse_penalty * collapsed,
        }
        return terms, collapsed | settled, settled
