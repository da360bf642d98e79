"""ClothFold: fold a square cloth lying on the floor in half by moving two held corners."""

from __future__ import annotations

import numpy as np

from msenv.actuators import MAX_SPEED_LIMIT
from msenv.physics import Body
from msenv.physics.params import check_integer, check_range
from msenv.tasks.base import WEIGHT_LIMIT, Task

CLOTH_PHYSICS = {"mass": 1.0, "k_regular": 4.0e4, "k_face": 2.0e4, "damping": 2.0,
                 "drag": 1.0, "dt": 1e-3, "substeps": 20}
"""the env arguments of ClothFold. The motion of a mass-spring cloth depends on the ratios
k / m, damping / m and drag / m, and on gravity and friction, which act per unit mass; only
the floor's penalty constants (50,000 N/m and 200 N s/m per particle, PhysicsParams'
defaults, not env arguments) are absolute. So the mass scale is chosen for the floor: a free
corner particle weighs mass / 4, and symplectic Euler damps the floor's 200 N s/m stably for
dt < 2 m / c, 1.25 ms at 0.25 kg. The stretch springs (k/m = 40,000 s^-2: a 3 cm spring's
mode, 2 sqrt(k / m_corner) = 800 rad/s, is resolved by the 1 ms substep, 0.8 of the limit
of 2) keep a corner that lifts half the cloth within 15 % strain while it swings up
and 0.6 % at rest; the shear springs, half as stiff, carry the cloth hanging from a corner
along its diagonal. damping 2 N s/m (under 1 % of a spring's critical damping) calms the
stretch waves, drag 1 N s/m per particle (a 1 s time constant) the swinging flap."""


class ClothFold(Task):
    """`msenv/ClothFold-v0`: fold a square cloth lying on the floor in half with two held corners.

    ## Description
    A square cloth of `side` m (a grid of `cells` x `cells` cells, (cells + 1)^2 particles,
    stretch and shear springs, `Body.cloth`) lies flat on the floor. A gripper holds the two
    corners of one edge: those particles are pinned for the whole episode and move at the
    commanded velocities (they never let go, and forces do not move them). The agent must
    fold the cloth in half across the middle grid line parallel to that edge, bringing the
    held half onto the other, which should stay where it lies: the task of SoftGym's
    ClothFold (Lin et al. 2020), its reward included. The floor's Coulomb friction (mu 0.5)
    holds the other half. Lifting the corners, carrying them over the fold line onto the
    mirror corners along a half ellipse and lowering them is the scripted baseline
    (`agents.heuristics.ClothFoldController`).

    The cloth has no self-contact, and no bending stiffness (its fold elements would cost
    most of a step; a cloth this light in bending folds alike): the folded half passes
    through the half below and comes to rest on the floor, coincident with it, instead of on
    top of it. The fold measures the pairs' distances, which a flap lying on the other half
    a few millimetres up would change little; it does not judge which half is on top.

    ## Action Space
    `action_mode="driven"` (the only mode): Box(-1, 1, (6,), float32), the two held
    corners' velocities (x y z of corner (cells, 0), then of corner (cells, cells)),
    `max_speed` (0.5 m/s) times the action per axis, held over the 20 ms control step
    (`msenv.actuators.DrivenActuator`). The corners stay inside the workspace, x and z in
    [-r, r] with r = side / sqrt(2) + max_shift + 0.05 m (0.31 m by default), y in [0, side]
    m: a velocity that would leave it is clipped so that the step ends on the wall. The
    corners may be pulled apart farther than the cloth's side: the linear springs then
    stretch (the cloth does not tear). Actions outside the box are clipped; NaN or infinite
    actions raise ValueError.

    ## Observation Space
    Box(float32) of 6 + 6N + 3 + 8 entries (743 for 10 cells), N = (cells + 1)^2: the
    centroid (3, m), its velocity (3, m/s), every particle's position and velocity relative
    to them (6N; particle (i, j) of the grid is number i (cells + 1) + j, i along the fold
    direction: the held corners are (cells, 0) and (cells, cells), the last row's two ends),
    the spring constants mapped as a stiffness action would (3, constant here), then
    `pair_distance` (1, m) and `displacement` (1, m), the two errors of the reward below, and
    `corner_offsets` (6, m): each held corner's mirror corner, (0, 0) and (0, cells) where
    the episode started, minus that held corner. The env's `observation_layout` names each
    slice.

    ## Rewards
    The sum of these terms, each in `info` as `reward_<name>`, on every step:
    - `pair_distance`: -distance_weight times the mean distance (m) between the particles
      (i, j) of the held half, i > cells / 2, and their mirror images (cells - i, j) across
      the fold line i = cells / 2 (the particles on the line pair with none);
    - `displacement`: -displacement_weight (1.2, SoftGym's) times the mean distance (m) of
      the other half's particles, i < cells / 2, from where they lay at the start;
    - `unstable`, `escaped`: -10 if the simulation blows up or the cloth leaves the arena.
    A cloth left lying scores -18 (100 steps of 0.18 m); the scripted fold, done in 0.7 s,
    about -4.3.

    ## Starting State
    The cloth lies flat at rest on the floor (y = 0; its weight sinks it 0.2 mm into the
    penalty floor within a few steps), centred at (sx, 0, sz) and turned about the
    vertical by yaw, with yaw uniform in [-max_yaw, max_yaw] (0.25 rad, 14 degrees) and sx, sz
    uniform in [-max_shift, max_shift] (5 cm).

    ## Episode End
    Truncated after 100 steps (2 s) by `gymnasium.make`'s TimeLimit, a success
    (`is_success`) when the cloth is folded then: the mean pair distance below `tolerance`
    (3 cm; the scripted fold ends within 0.4 mm, random actions never come within 12 cm) and
    the other half's mean displacement below `displacement_tolerance` (2 cm; the scripted
    fold moves it 5.4 mm at most, 2.1 mm by the end). There is no early success: a fold must
    be held to the end. Terminated early, as a failure, when the simulation becomes
    unstable or the cloth leaves the arena.

    ## Arguments
    This task's keyword arguments (the env's own, shared by every task, follow in the
    factory's docstring, `help(msenv.envs.make_cloth_fold)`; this task's defaults of them:
    mass 1 kg (per particle inside the cloth; edge particles weigh half, corners a quarter),
    k_regular 40,000 N/m, k_face 20,000 N/m, damping 2, drag 1, dt 1 ms, 20 substeps). The
    task makes its own body: leave `body`, `resolution`, `size` and `actuated` at their
    defaults. Invalid values raise ValueError naming the argument. The physics defaults were
    checked stable (never flagged unstable) under random, bang-bang and square-wave driving
    of the corners with 10 cells; a finer or smaller cloth has shorter springs and may need a
    smaller `dt`.

    | argument | default | meaning |
    |---|---|---|
    | `side` | `0.3` | m, the cloth's edge, in [0.05, 1] |
    | `cells` | `10` | cells along an edge, even (the fold is the middle grid line), in [2, 40] |
    | `max_speed` | `0.5` | m/s of a held corner per axis for an action of 1, in (0, 1000] |
    | `max_yaw` | `0.25` | rad: the start's largest turn about the vertical, in [0, pi] |
    | `max_shift` | `0.05` | m: the start's largest shift along x and z, in [0, 0.2] |
    | `tolerance` | `0.03` | m: the largest mean pair distance of a fold, in (0, 1] |
    | `displacement_tolerance` | `0.02` | m: the other half's largest mean shift in a fold, in (0, 1] |
    | `distance_weight` | `1.0` | weight of the `pair_distance` term |
    | `displacement_weight` | `1.2` | weight of the `displacement` term |

    ## Version History
    - v0: initial version.
    """

    action_modes = ("driven",)
    default_action_mode = "driven"
    env_defaults = CLOTH_PHYSICS
    extra_names = ("pair_distance", "displacement", "corner_offsets")

    def __init__(self, side: float = 0.3, cells: int = 10, max_speed: float = 0.5,
                 max_yaw: float = 0.25, max_shift: float = 0.05,
                 tolerance: float = 0.03, displacement_tolerance: float = 0.02,
                 distance_weight: float = 1.0, displacement_weight: float = 1.2):
        self.side = check_range("side", side, 0.05, 1.0, True, True)
        self.cells = check_integer("cells", cells, 2, 40)
        if self.cells % 2:  # the fold line, the middle one, must be a grid line
            raise ValueError(f"cells must be an even integer in [2, 40], got {cells!r}")
        self.max_speed = check_range("max_speed", max_speed, 0.0, MAX_SPEED_LIMIT, False, True)
        self.max_yaw = check_range("max_yaw", max_yaw, 0.0, np.pi, True, True)
        self.max_shift = check_range("max_shift", max_shift, 0.0, 0.2, True, True)
        self.tolerance = check_range("tolerance", tolerance, 0.0, 1.0, False, True)
        self.displacement_tolerance = check_range("displacement_tolerance",
                                                  displacement_tolerance, 0.0, 1.0, False, True)
        self.distance_weight = check_range("distance_weight", distance_weight, 0.0,
                                           WEIGHT_LIMIT, True, True)
        self.displacement_weight = check_range("displacement_weight", displacement_weight, 0.0,
                                               WEIGHT_LIMIT, True, True)
        # Every corner of every start lies inside, with 5 cm to spare for a fold's overshoot.
        reach = self.side / np.sqrt(2.0) + self.max_shift + 0.05
        self.workspace = (np.array([-reach, 0.0, -reach]), np.array([reach, self.side, reach]))
        n = self.cells + 1
        grid = np.arange(n * n).reshape(n, n)  # particle (i, j) is i (cells + 1) + j
        half = self.cells // 2
        # The moving half is i > cells / 2 (the held edge i = cells), the fixed half its
        # mirror image i < cells / 2 across the fold line i = cells / 2, pair by pair.
        self.moving = grid[half + 1:].ravel()
        """(H,) particles of the held half, row by row"""
        self.fixed = grid[half - 1::-1][:half].ravel()
        """(H,) their mirror images in the other half, pair by pair"""
        # The same halves as runs of rows of the grid, so that the reward reads them as views.
        self._halves = slice((half + 1) * n, n * n), slice(0, half * n), (half, n)
        self.held = np.array([grid[-1, 0], grid[-1, -1]])
        self.held_mirrors = np.array([grid[0, 0], grid[0, -1]])

    def own_body(self):
        half = self.side / 2
        return Body.cloth(self.side, self.side, self.cells, self.cells,
                          origin=(-half, 0.0, -half)).with_pinned(self.held)

    def driven(self, body):
        return {"particles": self.held, "max_speed": self.max_speed, "workspace": self.workspace}

    def extra_layout(self):
        return [("pair_distance", 1), ("displacement", 1), ("corner_offsets", 6)]

    def bind(self, body, num_envs, control_dt, action_mode):
        super().bind(body, num_envs, control_dt, action_mode)
        # Each env's start, kept particle by particle as the simulator stores its state: (N,
        # 3, B), so that the reward reads every env's particle at once, contiguously.
        self._starts = np.zeros((body.num_particles, 3, num_envs))
        self._flat = np.array(body.positions, dtype=np.float64)
        self._at_rest = np.zeros_like(self._flat)
        self._flat.flags.writeable = self._at_rest.flags.writeable = False

    @property
    def starts(self) -> np.ndarray:
        """(B, N, 3) each env's particle positions in m at the start of its episode."""
        return self._starts.transpose(2, 0, 1)

    def initial_state(self, index, rng):
        yaw = rng.uniform(-self.max_yaw, self.max_yaw)
        shift = rng.uniform(-self.max_shift, self.max_shift, 2)
        c, s = np.cos(yaw), np.sin(yaw)
        rotation = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
        start = self._flat @ rotation.T + np.array([shift[0], 0.0, shift[1]])
        self._starts[:, :, index] = start
        return start, self._at_rest

    def fold_errors(self, sim):
        """(B,) mean pair distance in m and (B,) mean displacement of the fixed half in m."""
        moving, fixed, rows = self._halves
        x = sim.x.transpose(1, 2, 0)  # (N, 3, B): the simulator's storage, not a copy
        shape = rows + (3, self.num_envs)
        # Row i of the held half pairs with row cells - i: the fixed half's rows reversed.
        gap = x[moving].reshape(shape) - x[fixed].reshape(shape)[::-1]
        pairs = np.sqrt((gap * gap).sum(axis=2)).mean(axis=(0, 1))
        shift = x[fixed] - self._starts[fixed]
        moved = np.sqrt((shift * shift).sum(axis=1)).mean(axis=0)
        return pairs, moved

    def extras(self, sim):
        extras = np.empty((self.num_envs, 8))
        extras[:, 0], extras[:, 1] = self.fold_errors(sim)
        offsets = self._starts[self.held_mirrors].transpose(2, 0, 1) - sim.x[:, self.held]
        extras[:, 2:] = offsets.reshape(self.num_envs, 6)
        return extras

    def extra_bounds(self):
        return np.full(8, -1000.0), np.full(8, 1000.0)

    def outcome(self, sim, action):
        pairs, moved = self.fold_errors(sim)
        folded = (pairs < self.tolerance) & (moved < self.displacement_tolerance)
        terms = {"pair_distance": pairs * -self.distance_weight,
                 "displacement": moved * -self.displacement_weight}
        return terms, np.zeros(self.num_envs, dtype=bool), folded
