"""RopeReach: drive the top end of a hanging rope so that its free end reaches a target point."""

from __future__ import annotations

import numpy as np

from msenv.actuators import MAX_SPEED_LIMIT
from msenv.physics import Body
from msenv.physics.params import check_integer, check_range
from msenv.tasks.base import WEIGHT_LIMIT, Task

ROPE_STIFFNESS = 5000.0
"""N/m of every segment: the rope hangs 4 % longer than at rest under its own weight (20
segments of 0.05 kg), and its segment mode, 2 sqrt(k / m) = 632 rad/s, is resolved by the
1 ms substep (0.63 of symplectic Euler's limit of 2)"""
ROPE_PHYSICS = {"mass": 0.05, "k_regular": ROPE_STIFFNESS, "damping": 0.2, "drag": 0.05,
                "dt": 1e-3, "substeps": 20}
"""the env arguments of RopeReach: 0.05 kg per particle; damping 0.2 N s/m (under 1 % of a
segment's critical damping) calms the stretch waves; drag 0.05 N s/m per particle (a
1 s time constant) lets a swing die out in a few seconds. The substep is 1 ms, not the env's
2 ms, for the whip: a chain without bending stiffness flicks its free end at up to about
10 m/s (measured) when the top is driven at 1 m/s near a swing's resonance, and the simulator
flags a body whose particle travels half a segment in a substep (6 m/s at 2 ms, 12.5 m/s at
1 ms)"""
START_HEIGHT = 0.7
"""m: the held end starts at y = length + START_HEIGHT, the free end START_HEIGHT above
the floor"""


class RopeReach(Task):
    """`msenv/RopeReach-v0`: move the top end of a hanging rope so its free end reaches a target.

    ## Description
    A rope of `length` m (`segments` springs, segments + 1 particles of 0.05 kg, stretch
    only: no bending stiffness) hangs from its top end, which a gripper holds: particle 0 is
    pinned and moves at the commanded velocity. The agent must bring the rope's free end
    (the last particle) within `tolerance` of a target point drawn per episode. Placing the
    gripper `length` above the target and damping the swing is the scripted baseline
    (`agents.heuristics.RopeReachController`).

    ## Action Space
    `action_mode="driven"` (the only mode): Box(-1, 1, (3,), float32), the held end's
    velocity, `max_speed` (1 m/s) times the action per axis, held over the 20 ms control step
    (`msenv.actuators.DrivenActuator`). The held end stays inside the workspace, x and z in
    [-0.5, 0.5] m, y in [length + 0.1, length + 1.1] m: a velocity that would leave it is
    clipped so that the step ends on the wall. Actions outside the box are clipped; NaN or
    infinite actions raise ValueError.

    ## Observation Space
    Box(float32) of 6 + 6N + 3 + 6 entries (141 for 20 segments), N = segments + 1: the
    centroid (3, m), its velocity (3, m/s), every particle's position and velocity relative
    to them (6N; particle 0 is the held end, particle N - 1 the free end), the spring
    constants mapped as a stiffness action would (3, constant here), then `target` (3, m,
    the target point) and `target_offset` (3, m, the target minus the free end). The env's
    `observation_layout` names each slice.

    ## Rewards
    The sum of these terms, each in `info` as `reward_<name>`:
    - `distance`: -distance_weight * |free end - target| (m) on every step;
    - `unstable`, `escaped`: -10 if the simulation blows up or the rope leaves the arena.
    An episode that does nothing scores about -75 (250 steps 0.3 m away).

    ## Starting State
    The rope hangs straight down at rest in its rest shape (not yet stretched by its
    weight: it settles within a few steps), the held end at (0, length + 0.7, 0). The target
    is drawn uniformly in the box x, z in [-0.3, 0.3] m, y in [0.3, 0.9] m, which the free
    end reaches with the rope hanging from inside the workspace.

    ## Episode End
    Terminated, as a success (`is_success`), on the first step that ends with the free end
    within `tolerance` (5 cm) of the target: reaching is the task, and ending there stops
    the distance cost, so reaching sooner pays more. Truncated after 250 steps (5 s) by
    `gymnasium.make`'s TimeLimit; terminated early, as a failure, when the simulation
    becomes unstable or the rope leaves the arena.

    ## Arguments
    This task's keyword arguments (the env's own, shared by every task, follow in the
    factory's docstring, `help(msenv.envs.make_rope_reach)`; this task's defaults of them:
    mass 0.05 kg, k_regular 5000 N/m, damping 0.2, drag 0.05, dt 1 ms, 20 substeps). The
    task makes its own body: leave `body`, `resolution`, `size` and `actuated` at their
    defaults. Invalid values raise ValueError naming the argument. The physics defaults were
    checked stable (never flagged unstable) under random and resonant driving with 20
    segments; a finer rope has shorter segments and may need a smaller `dt`.

    | argument | default | meaning |
    |---|---|---|
    | `length` | `0.5` | m, the rope's rest length, in [0.1, 1] |
    | `segments` | `20` | springs along the rope, in [2, 100] |
    | `max_speed` | `1.0` | m/s of the held end per axis for an action of 1, in (0, 1000] |
    | `tolerance` | `0.05` | m: the distance of a success, in (0, 1] |
    | `distance_weight` | `1.0` | weight of the `distance` term |

    ## Version History
    - v0: initial version.
    """

    action_modes = ("driven",)
    default_action_mode = "driven"
    env_defaults = ROPE_PHYSICS
    extra_names = ("target", "target_offset")

    TARGET_LOW = np.array([-0.3, 0.3, -0.3])
    """m: the low corner of the box the target is drawn in"""
    TARGET_HIGH = np.array([0.3, 0.9, 0.3])
    """m: the high corner of the target box"""

    def __init__(self, length: float = 0.5, segments: int = 20, max_speed: float = 1.0,
                 tolerance: float = 0.05, distance_weight: float = 1.0):
        self.length = check_range("length", length, 0.1, 1.0, True, True)
        self.segments = check_integer("segments", segments, 2, 100)
        self.max_speed = check_range("max_speed", max_speed, 0.0, MAX_SPEED_LIMIT, False, True)
        self.tolerance = check_range("tolerance", tolerance, 0.0, 1.0, False, True)
        self.distance_weight = check_range("distance_weight", distance_weight, 0.0,
                                           WEIGHT_LIMIT, True, True)
        self.workspace = (np.array([-0.5, self.length + 0.1, -0.5]),
                          np.array([0.5, self.length + 1.1, 0.5]))

    def own_body(self):
        top = (0.0, self.length + START_HEIGHT, 0.0)
        return Body.rope(self.length, self.segments, origin=top,
                         direction=(0.0, -1.0, 0.0)).with_pinned([0])

    def driven(self, body):
        return {"particles": [0], "max_speed": self.max_speed, "workspace": self.workspace}

    def extra_layout(self):
        return [("target", 3), ("target_offset", 3)]

    def bind(self, body, num_envs, control_dt, action_mode):
        super().bind(body, num_envs, control_dt, action_mode)
        self.free_end = body.num_particles - 1
        self.targets = np.zeros((num_envs, 3))
        self._never = np.zeros(num_envs, dtype=bool)
        self._never.flags.writeable = False
        # Every episode starts from the same state (read-only: shared by all envs).
        self._start = np.array(body.positions, dtype=np.float64)
        self._at_rest = np.zeros_like(self._start)
        self._start.flags.writeable = self._at_rest.flags.writeable = False

    def initial_state(self, index, rng):
        self.targets[index] = rng.uniform(self.TARGET_LOW, self.TARGET_HIGH)
        return self._start, self._at_rest

    def extras(self, sim):
        extras = np.empty((self.num_envs, 6))
        extras[:, :3] = self.targets
        np.subtract(self.targets, sim.x[:, self.free_end], out=extras[:, 3:])
        return extras

    def render_guides(self, index):
        return {"target_point": self.targets[index]}

    def extra_bounds(self):
        return np.full(6, -1000.0), np.full(6, 1000.0)

    def outcome(self, sim, action):
        distance = np.linalg.norm(sim.x[:, self.free_end] - self.targets, axis=1)
        reached = distance < self.tolerance
        return {"distance": distance * -self.distance_weight}, reached, reached
