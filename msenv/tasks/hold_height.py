"""HoldHeight: keep the body's centroid at a target height drawn per episode."""

from __future__ import annotations

import numpy as np

from msenv.physics.params import check_range
from msenv.tasks.base import WEIGHT_LIMIT, Task, check_interval


class HoldHeight(Task):
    """`msenv/HoldHeight-v0`: keep the body's centroid at a target height.

    ## Description
    A mass-spring cube starts at rest on the floor; forces (or, in stiffness mode, its spring
    constants) must bring its centroid to a target height drawn per episode and hold it there.

    ## Action Space
    Default `action_mode="force"`, `force_mode="body"`: Box(-1, 1, (3,), float32), one force
    per axis applied alike to every particle, up to `max_force` (2 m g) per particle: 0.5 on
    the y axis holds the body's weight. `force_mode="particle"`: Box(-1, 1, (3N,)).
    `action_mode="stiffness"`: Box(-1, 1, (3,)) setting the three spring constants over
    `stiffness_range` (20 to 20,000 N/m). Actions outside the box are clipped; NaN or
    infinite actions raise ValueError.

    ## Observation Space
    Box(float32) of 6 + 6N + 3 + 2 entries (59 for the cube): centroid (3, m), centroid
    velocity (3, m/s), particle positions and velocities relative to the centroid (6N), the
    spring constants mapped like the stiffness action (3), then `target_height` (m) and
    `height_error` = target - centroid height (m). Bounded by +-1000.

    ## Rewards
    The sum of these terms, each in `info` as `reward_<name>` (dt is the 20 ms control step):
    - `height`: -|centroid height - target| * dt (m s);
    - `ctrl`: -ctrl_weight * mean(action^2) * dt;
    - `unstable`, `escaped`: -10 if the simulation blows up or the body leaves the arena.

    ## Starting State
    The body at rest in its rest shape on the floor, centred over the origin. The target is
    drawn from `target_range`: by default 1.6 to 4 times the rest centroid height (0.8 to
    2.0 m for the unit cube) in force mode, 0.7 to 0.95 times it (squashing the body on the
    floor) in stiffness mode.

    ## Episode End
    Truncated after 250 steps (5 s) by `gymnasium.make`'s TimeLimit; `is_success` when the
    error stayed below `tolerance` (5 cm) over the last `hold_time` (1 s). Terminated early
    only when the simulation becomes unstable or the body leaves the arena.

    ## Arguments
    This task's keyword arguments (the env's own, shared by every task, follow in the
    factory's docstring, `help(msenv.envs.make_hold_height)`); invalid values raise
    ValueError naming the argument:

    | argument | default | meaning |
    |---|---|---|
    | `target_range` | `None` | (low, high) m of the target; None: see Starting State |
    | `ctrl_weight` | `0.05` | weight of the `ctrl` term |
    | `tolerance` | `0.05` | m: the height error of a success |
    | `hold_time` | `1.0` | s the error must stay within `tolerance` at the end |

    ## Version History
    - v0: initial version.
    """

    default_action_mode = "force"
    default_force_mode = "body"
    # Soft enough that the unit cube squashes to 0.35 m on the floor (70 % of its rest height).
    default_stiffness_range = (20.0, 20000.0)
    extra_names = ("target_height", "height_error")

    def __init__(self, target_range=None, ctrl_weight: float = 0.05, tolerance: float = 0.05,
                 hold_time: float = 1.0):
        self.target_range = target_range
        self.ctrl_weight = check_range("ctrl_weight", ctrl_weight, 0.0, WEIGHT_LIMIT, True, True)
        self.tolerance = check_range("tolerance", tolerance, 0.0, 100.0, False, True)
        self.hold_time = check_range("hold_time", hold_time, 0.0, 1e6, False, True)

    def bind(self, body, num_envs, control_dt, action_mode):
        super().bind(body, num_envs, control_dt, action_mode)
        rest_height = body.positions[:, 1].mean() - body.positions[:, 1].min()
        if self.target_range is None:
            # Forces can lift the body; stiffness can only squash it on the floor (the range
            # below is reachable within the default stiffness_range: measured 0.35 to 0.50 m).
            low, high = (1.6, 4.0) if action_mode == "force" else (0.7, 0.95)
            self.range = (low * rest_height, high * rest_height)
        else:
            self.range = check_interval("target_range", self.target_range, 0.0, 100.0)
        self.centre = body.positions.mean(axis=0)
        self.bottom = body.positions[:, 1].min()
        self.targets = np.zeros(num_envs)
        self.hold_steps = max(1, round(self.hold_time / control_dt))
        self.steps_within = np.zeros(num_envs, dtype=np.int64)
        self._never = np.zeros(num_envs, dtype=bool)  # no early end of its own (shared)
        self._never.flags.writeable = False
        # Every episode starts from the same state (read-only: shared by all envs).
        self._start = body.positions - np.array([self.centre[0], self.bottom, self.centre[2]])
        self._at_rest = np.zeros_like(self._start)
        self._start.flags.writeable = self._at_rest.flags.writeable = False

    def check_arena(self, arena_size):
        if self.range[1] > arena_size:  # a centroid beyond arena_size escapes
            default = ("" if self.target_range is not None else
                       " (by default 1.6 to 4 times the rest centroid height of the body and "
                       "size given, in force mode; 0.7 to 0.95 in stiffness mode)")
            raise ValueError(f"target_range{default} must lie inside the arena: targets up to "
                             f"{self.range[1]:g} m, beyond arena_size {arena_size:g} m; pass "
                             f"a lower target_range or raise arena_size")

    def initial_state(self, index, rng):
        self.targets[index] = rng.uniform(*self.range)
        self.steps_within[index] = 0
        return self._start, self._at_rest

    def extras(self, sim):
        extras = np.empty((self.num_envs, 2))
        extras[:, 0] = self.targets
        np.subtract(self.targets, sim.centroid()[:, 1], out=extras[:, 1])
        return extras

    def extra_bounds(self):
        # Targets lie inside the arena (check_arena), itself at most 1000 m.
        return np.array([0.0, -1000.0]), np.array([max(100.0, self.range[1]), 1000.0])

    def render_guides(self, index):
        return {"target_height": float(self.targets[index])}

    def outcome(self, sim, action):
        error = np.abs(sim.centroid()[:, 1] - self.targets)
        # Steps in a row within tolerance: +1 where within, back to 0 where not.
        self.steps_within = (self.steps_within + 1) * (error < self.tolerance)
        dt = self.control_dt
        terms = {
            "height": error * -dt,
            "ctrl": np.einsum("ij,ij->i", action, action)
                    * (-self.ctrl_weight * dt / action.shape[1]),
        }
        return terms, self._never, self.steps_within >= self.hold_steps
