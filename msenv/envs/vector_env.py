"""The native vector environment: B bodies in one Simulator, composed with a Task.

The single environment (`MassSpringEnv`) is this class with B = 1: dynamics, observations and
rewards are written once, here.
"""

from __future__ import annotations

import inspect

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numba import njit

from msenv.actuators import (ACTUATORS, FORCE_MODES, DrivenActuator, ForceActuator,
                             MuscleActuator, StiffnessActuator)
from msenv.physics import Body, PhysicsParams, Simulator
from msenv.physics.body import CELL_SIZE_RANGE, MAX_RESOLUTION, voxel_mask
from msenv.physics.params import RANGES, check_integer, check_range
from msenv.physics.simulator import MAX_BODIES, MAX_SUBSTEPS, compiled_call, real_array
from msenv.tasks.base import Task, check_choice, check_interval
from msenv.tasks.robots import ROBOTS

ACTION_MODES = tuple(ACTUATORS)
BODY_PRESETS = {
    "cube": None,  # Body.cube(size, resolution)
    "four_cubes": None,  # the seed's 2 x 1 x 2 slab
    "two_cubes": (2, "row"),
    "row_of_four": (4, "row"),
    "tower_of_three": (3, "tower"),
    "slab_of_nine": (9, "slab"),
}
"""body= names: the seed's two, and attached cubes (count, layout) of edge `size`"""
BODIES = tuple(BODY_PRESETS) + tuple(ROBOTS)
OBSERVATION_LIMIT = 1.0e3
"""bound of every particle-state entry (m, m/s); the physics keeps them inside (see below)"""
UNSTABLE_PENALTY = 10.0
ESCAPE_PENALTY = 10.0
RENDER_SIZE_RANGE = (16, 4096)
"""allowed render_width and render_height in pixels"""
MAX_FORCE_LIMIT = 1e12
"""largest max_force in N"""
ARENA_LIMIT = OBSERVATION_LIMIT
"""largest arena_size in m: a centroid inside the arena is observed without clipping"""


def observation_layout(num_particles: int, extra_names=()) -> dict[str, slice]:
    """Name -> slice of each entry of a msenv observation, for a body (or scene) of
    `num_particles` particles and a task with observation extras `extra_names` (in that
    order): each a name of one entry or a (name, size) pair (`Task.extra_layout`).

    "centroid" (3, m), "centroid_velocity" (3, m/s), "positions" (3N, m, particle by
    particle, relative to the centroid), "velocities" (3N, m/s, relative to the centroid
    velocity), "stiffness" (3, the spring constants mapped like the stiffness action), then
    the extras.
    """
    n3 = 3 * num_particles
    extras = [(item, 1) if isinstance(item, str) else tuple(item) for item in extra_names]
    sizes = [("centroid", 3), ("centroid_velocity", 3), ("positions", n3), ("velocities", n3),
             ("stiffness", 3)] + extras
    layout, start = {}, 0
    for name, size in sizes:
        layout[name] = slice(start, start + size)
        start += size
    return layout


@njit(cache=True, error_model="numpy")
def _observation_tail(stiffness, extras, low, high, out, column):
    """out[b, column:] = stiffness[b] (B, 3) then the task's extras[b] (B, E), each clipped to
    the observation bounds low, high (3 + E,).

    One compiled pass instead of a few numpy calls: most of a one-body step is call overhead.
    """
    for b in range(stiffness.shape[0]):
        for t in range(3):
            out[b, column + t] = min(max(stiffness[b, t], low[t]), high[t])
        for e in range(extras.shape[1]):
            out[b, column + 3 + e] = min(max(extras[b, e], low[3 + e]), high[3 + e])


@njit(cache=True, error_model="numpy")
def _judge(centroid, unstable, arena, task_terminated, task_success, elapsed, max_steps,
           terms, ends):
    """The env's own judgement of a step, for each env b: elapsed[b] += 1; terms[0, b], [1, b]
    the unstable and escaped penalties (an env escapes when its centroid (3, B) leaves the
    arena along an axis; an unstable one does not count as escaped too); ends[0, b], [1, b],
    [2, b] terminated (the task's, or failed), truncated (elapsed reached max_steps >= 0 and
    not terminated) and success (the task's, and not failed).

    One compiled pass: at B = 1 each of its dozen numpy expressions cost about as much as
    this call.
    """
    for b in range(unstable.shape[0]):
        elapsed[b] += 1
        escaped = (abs(centroid[0, b]) > arena or abs(centroid[1, b]) > arena
                   or abs(centroid[2, b]) > arena)
        failed = unstable[b] or escaped
        # flag * -penalty, as numpy's bool * float: -0.0 where the flag is off.
        terms[0, b] = (1.0 if unstable[b] else 0.0) * -UNSTABLE_PENALTY
        terms[1, b] = (1.0 if escaped and not unstable[b] else 0.0) * -ESCAPE_PENALTY
        terminated = task_terminated[b] or failed
        ends[0, b] = terminated
        ends[1, b] = max_steps >= 0 and elapsed[b] >= max_steps and not terminated
        ends[2, b] = task_success[b] and not failed


def make_body(body, resolution: int, size: float, actuated=None) -> Body:
    """The body named by a preset (BODY_PRESETS, or a robot of ROBOTS) or given as an
    (X, Y, Z) voxel mask of cells of edge `size`, its min corner at the origin; `actuated`, an
    (X, Y, Z) bool mask of the voxel mask's muscle cells (None: none)."""
    if not isinstance(body, str):
        try:
            mask = voxel_mask("body", body)
        except ValueError as error:
            raise ValueError(f"body must be one of {', '.join(map(repr, BODIES))} or an "
                             f"(X, Y, Z) voxel mask of bools: {error}") from None
        if check_integer("resolution", resolution) != 1:
            raise ValueError(f"resolution must be 1 for a voxel-mask body, got {resolution!r}")
        # from_voxels checks `actuated` against the mask, naming it.
        return Body.from_voxels(mask, cell_size=check_range("size", size, *CELL_SIZE_RANGE,
                                                             True, True), actuated=actuated)
    check_choice("body", body, BODIES)
    if actuated is not None:
        raise ValueError(f"actuated is for a voxel-mask body; body={body!r} is a preset "
                         f"(its muscles, if any, are its own)")
    if body in ROBOTS:
        if check_integer("resolution", resolution, high=MAX_RESOLUTION) != 1:
            raise ValueError(f"resolution must be 1 for body={body!r}, got {resolution!r}")
        mask, muscles = ROBOTS[body]
        return Body.from_voxels(mask, cell_size=check_range("size", size, *CELL_SIZE_RANGE,
                                                             True, True), actuated=muscles)
    if body == "cube":
        return Body.cube(size=size, resolution=resolution)
    if check_integer("resolution", resolution) != 1:
        raise ValueError(f"resolution must be 1 for body={body!r}, got {resolution!r}")
    if body == "four_cubes":
        return Body.four_cubes(size=size)
    count, layout = BODY_PRESETS[body]
    return Body.attached_cubes(count, size=size, layout=layout)


ENV_ARGUMENTS = {
    "body": ('a preset: "cube", "four_cubes" (the seed\'s 2 x 1 x 2 slab), "two_cubes", '
             '"row_of_four", "tower_of_three", "slab_of_nine" (attached cubes), a robot '
             '("walker", "jumper": every cell a muscle); or an (X, Y, Z) bool voxel mask'),
    "actuated": "(X, Y, Z) bool mask of a voxel-mask body's muscle cells; None: none",
    "resolution": "cells per cube edge, in [1, 64] (1 for every other body)",
    "size": "edge of the cube (of each cube, or voxel cell, for the other bodies) in m",
    "mass": "mass of every particle in kg, in [1e-6, 1e6]",
    "k_regular": "REGULAR (edge) spring constant in N/m, in [0, 1e9]",
    "k_face": "FACE (face diagonal) spring constant in N/m, in [0, 1e9]",
    "k_diagonal": "DIAGONAL (body diagonal) spring constant in N/m, in [0, 1e9]",
    "damping": "spring damping in N s/m, in [0, 1e9]",
    "stiffness_damping": "Rayleigh beta in s: each spring's damping is damping + beta k",
    "drag": "viscous drag per particle in N s/m, in [0, 1e9]",
    "dt": "physics substep in s, in [1e-7, 1]",
    "substeps": "substeps per env step, in [1, 1e6]",
    "integrator": '"euler", "semi-implicit", "rk4" or "implicit"',
    "muscle_strength": "reach of a muscle: its springs rest at L0 (1 + strength a), in [0, 0.9]",
    "action_mode": '"stiffness", "force", "muscle" or "driven" (those the task allows); '
                   'None: the task\'s default',
    "force_mode": '"particle" (3N actions) or "body" (3); None: the task\'s default',
    "max_force": "force per particle and axis of an action of 1, in N; None: 2 m g",
    "stiffness_range": "(low, high) N/m that the stiffness action spans; None: the task's",
    "mass_range": "(low, high) kg: each episode draws the particle mass; None: fixed",
    "stiffness_scale_range": "(low, high): each episode scales the spring constants; None: 1",
    "arena_size": "m, at most 1000: a centroid farther from the origin along an axis ends the "
                  "episode; a start's centroid must lie in it",
    "render_mode": '"rgb_array" (the single env also "human") or None',
    "render_width": "frame width in pixels, in [16, 4096]",
    "render_height": "frame height in pixels, in [16, 4096]",
}
"""one line on each keyword argument that every env takes (besides its task's own)"""


def arguments_table(parameters, descriptions: dict) -> str:
    """A Markdown table of keyword `parameters` (inspect.Parameter) with their defaults."""
    rows = ["| argument | default | meaning |", "|---|---|---|"]
    rows += [f"| `{p.name}` | `{p.default!r}` | {descriptions[p.name]} |" for p in parameters]
    return "\n".join(rows)


class MassSpringVectorEnv(VectorEnv):
    """B mass-spring bodies stepped by one Simulator call; the task gives rewards and ends.

    Observation (float32) of each env, in this order: the centroid (3, m), the centroid
    velocity (3, m/s), every particle's position relative to the centroid (3N, m) and velocity
    relative to the centroid velocity (3N, m/s), the spring constants mapped onto [-1, 1] like
    the stiffness action (3), then the task's extras; `observation_layout` names each slice.
    Autoreset follows Gymnasium's NEXT_STEP mode: the step after an episode ends resets that
    env, ignores its action and returns its first observation with zero reward.
    Every keyword argument is listed in `ENV_ARGUMENTS` (and in each id's factory docstring).
    """

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, task: Task, num_envs: int = 1, *, body: str = "cube", actuated=None,
                 resolution: int = 1, size: float = 1.0, mass: float = 1.0,
                 k_regular: float = 2000.0, k_face: float = 2000.0, k_diagonal: float = 2000.0,
                 damping: float = 5.0, stiffness_damping: float = 0.0, drag: float = 0.1,
                 dt: float = 2e-3, substeps: int = 10,
                 integrator: str = "semi-implicit", muscle_strength: float = 0.3,
                 action_mode: str | None = None,
                 force_mode: str | None = None, max_force: float | None = None,
                 stiffness_range=None, mass_range=None, stiffness_scale_range=None,
                 max_episode_steps: int | None = None, arena_size: float = 20.0,
                 render_mode: str | None = None, render_width: int = 480,
                 render_height: int = 480):
        num_envs = check_integer("num_envs", num_envs, high=MAX_BODIES)
        substeps = check_integer("substeps", substeps, high=MAX_SUBSTEPS)
        action_mode = task.default_action_mode if action_mode is None else action_mode
        check_choice("action_mode", action_mode, task.action_modes,
                     f"(the modes {type(task).__name__} allows)")
        force_mode = task.default_force_mode if force_mode is None else force_mode
        check_choice("force_mode", force_mode, FORCE_MODES)
        if max_episode_steps is not None:
            max_episode_steps = check_integer("max_episode_steps", max_episode_steps)
        if render_mode is not None:
            check_choice("render_mode", render_mode, self.metadata["render_modes"], "or None")
        render_width = check_integer("render_width", render_width, *RENDER_SIZE_RANGE)
        render_height = check_integer("render_height", render_height, *RENDER_SIZE_RANGE)
        self.arena_size = check_range("arena_size", arena_size, 0.0, ARENA_LIMIT, False, True)
        k_high = RANGES["k_regular"][1]
        stiffness_range = task.default_stiffness_range if stiffness_range is None else stiffness_range
        self.stiffness_range = check_interval("stiffness_range", stiffness_range, 1e-3, k_high)
        if self.stiffness_range[0] == self.stiffness_range[1]:
            raise ValueError(f"stiffness_range must have low < high, got {stiffness_range!r}")
        mass_low, mass_high = RANGES["mass"][:2]
        self.mass_range = (None if mass_range is None
                           else check_interval("mass_range", mass_range, mass_low, mass_high))
        self.stiffness_scale_range = (
            None if stiffness_scale_range is None
            else check_interval("stiffness_scale_range", stiffness_scale_range, 0.0, 1e3))

        # PhysicsParams validates the physical arguments and names any that is out of range.
        params = PhysicsParams(mass=mass, k_regular=k_regular, k_face=k_face,
                               k_diagonal=k_diagonal, damping=damping,
                               stiffness_damping=stiffness_damping, drag=drag, dt=dt,
                               integrator=integrator, muscle_strength=muscle_strength)
        # The task may add bodies of its own (a box to carry): the simulator steps its scene.
        # Checked for every task, so that a bad value gets its own error even where unused.
        self.robot = make_body(body, resolution, size, actuated)
        own = task.own_body()
        if own is not None:
            if not (isinstance(body, str) and body == "cube" and resolution == 1 and size == 1.0
                    and actuated is None):
                raise ValueError(f"body, resolution, size and actuated must be left at their "
                                 f"defaults: {type(task).__name__} makes its own body (see "
                                 f"its arguments)")
            self.robot = own
        self.body = task.scene(self.robot)
        # The observations hold the positions relative to the centroid within
        # OBSERVATION_LIMIT: a scene reaching farther at rest would be observed clipped.
        rest = self.body.positions
        extent = float(np.abs(rest - rest.mean(axis=0)).max())
        if extent > OBSERVATION_LIMIT:
            raise ValueError(f"body and size (and the task's objects) must keep every particle "
                             f"within {OBSERVATION_LIMIT:g} m of the scene's centroid, the "
                             f"observations' bound: they reach {extent:g} m")
        self.num_envs = num_envs
        self.substeps = substeps
        self.control_dt = self.substeps * params.dt
        self.action_mode = action_mode
        self.force_mode = force_mode
        self.max_episode_steps = max_episode_steps
        self.render_mode = render_mode
        self.render_size = (render_height, render_width)
        self.sim = Simulator(self.body, params, num_envs=self.num_envs)
        self.nominal_mass = params.mass
        # Each env's particle mass as set_mass takes it (sim.mass is the mean particle mass).
        self._masses = np.full(self.num_envs, params.mass)
        self.nominal_stiffness = np.array(params.stiffness)
        if self.stiffness_scale_range is not None:
            scaled = self.nominal_stiffness.max() * self.stiffness_scale_range[1]
            if scaled > k_high:  # a reset would set spring constants out of range
                raise ValueError(f"stiffness_scale_range must keep every spring constant in "
                                 f"[0, {k_high:g}]: {self.stiffness_scale_range[1]:g} x "
                                 f"{self.nominal_stiffness.max():g} N/m is {scaled:g}")
        self.max_force = (2.0 * params.mass * params.gravity if max_force is None
                          else check_range("max_force", max_force, 0.0, MAX_FORCE_LIMIT, False,
                                           True))
        # Spring constants are observed mapped like the stiffness action, in every mode.
        self._stiffness_map = StiffnessActuator(self.stiffness_range)
        if action_mode == "stiffness":
            self.actuator = self._stiffness_map
        elif action_mode == "force":
            self.actuator = ForceActuator(self.max_force, force_mode)
        elif action_mode == "muscle":
            self.actuator = MuscleActuator()
        elif action_mode == "driven":
            self.actuator = DrivenActuator(control_dt=self.control_dt, **task.driven(self.body))
        else:  # a mode a task allows but the env cannot build
            raise ValueError(f"action_mode must be one of {', '.join(map(repr, ACTION_MODES))}, "
                             f"got {action_mode!r}")
        """the `msenv.actuators.Actuator` that applies every action"""
        self.actuator.check(self.body)
        self.task = task
        task.bind(self.body, self.num_envs, self.control_dt, action_mode)
        task.check_arena(self.arena_size)
        # And a start drawn as reset draws one (from a generator of its own; every env's
        # reset then overwrites what the draw set): its centroid must lie inside the arena,
        # or every episode would end as escaped at its first step.
        start = np.asarray(task.initial_state(0, np.random.default_rng(0))[0])
        centroid = start.mean(axis=0)
        if np.abs(centroid).max() > self.arena_size:
            own = [name for name in inspect.signature(type(task).__init__).parameters
                   if name != "self"]
            raise ValueError(f"arena_size must hold the scene's start: a start's centroid is at "
                             f"{np.round(centroid, 3).tolist()} m, beyond arena_size "
                             f"{self.arena_size:g} m; raise arena_size, or start the scene "
                             f"nearer the origin (body, size, or {type(task).__name__}'s "
                             f"{', '.join(own)})")
        # An int, as Gymnasium's own envs give it; a float below 1 frame/s, where it would
        # round to 0 (a video of 0 frames/s cannot be written).
        fps = 1.0 / self.control_dt
        self.metadata = {**self.metadata, "render_fps": round(fps) if fps >= 1.0 else fps}

        n = self.body.num_particles
        action_size = self.actuator.action_size(self.body)
        self.single_action_space = spaces.Box(-1.0, 1.0, (action_size,), dtype=np.float32)
        extra_low, extra_high = task.extra_bounds()
        core = 6 + 6 * n + 3  # particle state and spring constants
        low = np.concatenate([np.full(core, -OBSERVATION_LIMIT), extra_low]).astype(np.float32)
        high = np.concatenate([np.full(core, OBSERVATION_LIMIT), extra_high]).astype(np.float32)
        self.single_observation_space = spaces.Box(low, high, dtype=np.float32)
        self.observation_layout = observation_layout(n, task.extra_layout())
        """name -> slice of every observation entry (see `observation_layout`)"""
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._obs_low, self._obs_high = low, high
        self._stiffness_column = core - 3
        self._tail_low = low[core - 3:].astype(np.float64)
        self._tail_high = high[core - 3:].astype(np.float64)
        self._stiffness_seen = -1
        self._stiffness_observed = None

        self._rngs = [seeding.np_random()[0] for _ in range(self.num_envs)]
        self._elapsed = np.zeros(self.num_envs, dtype=np.int64)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._success = np.zeros(self.num_envs, dtype=bool)
        self._renderer = None

    # ------------------------------------------------------------------------------ episodes
    def reset(self, *, seed=None, options=None):
        """Reset every env (or those in options["reset_mask"]); env i is seeded with seed + i."""
        mask = np.ones(self.num_envs, dtype=bool)
        if options is not None and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"], dtype=bool)
            if mask.shape != (self.num_envs,):
                raise ValueError(f"options['reset_mask'] must have shape ({self.num_envs},)")
        if seed is not None:
            seeds = _seeds(seed, self.num_envs)
            for i in np.flatnonzero(mask):
                self._rngs[i] = seeding.np_random(seeds[i])[0]
        self._reset_envs(np.flatnonzero(mask))
        return self._observation(), {}

    def _reset_envs(self, indices: np.ndarray) -> None:
        """Start new episodes in the envs `indices` with their own generators."""
        if indices.size == 0:
            return
        positions, velocities = [], []
        masses, stiffness = self._masses, self.sim.stiffness
        scales = np.ones(indices.size)
        # Each env's draws in a fixed order from its own generator: mass, stiffness, task.
        for n, i in enumerate(indices.tolist()):
            rng = self._rngs[i]
            if self.mass_range is not None:
                masses[i] = rng.uniform(*self.mass_range)
            if self.stiffness_scale_range is not None:
                scales[n] = rng.uniform(*self.stiffness_scale_range)
            x, v = self.task.initial_state(i, rng)
            positions.append(x)
            velocities.append(v)
        stiffness[indices] = scales[:, None] * self.nominal_stiffness
        # One validated update for all resetting envs (not one per env: that is O(B^2)).
        self.sim.set_mass(masses)
        self.sim.set_stiffness(*stiffness.T)
        self.sim.reset(indices, np.array(positions), np.array(velocities))
        self._elapsed[indices] = 0
        self._autoreset[indices] = False

    # -------------------------------------------------------------------------------- stepping
    def step(self, actions):
        """Apply (B, A) actions in [-1, 1] for one control step of `substeps` physics substeps."""
        actions = real_array("actions", actions).astype(np.float64, copy=False)
        if actions.shape != self.action_space.shape:
            raise ValueError(f"actions must have shape {self.action_space.shape}, got {actions.shape}")
        resetting = self._autoreset.copy()
        any_resetting = resetting.any()
        rewards, terms, terminated, truncated, unstable = self._advance(
            actions, resetting if any_resetting else None)
        done = terminated | truncated
        if any_resetting:
            self._reset_envs(np.flatnonzero(resetting))
        self._autoreset = done.copy()  # reset in place later: not the returned mask's array
        infos = {f"reward_{name}": value for name, value in terms.items()}
        infos["sim_unstable"] = unstable & ~resetting if any_resetting else unstable
        # Gymnasium's masks, as SyncVectorEnv gives them: every entry holds where the env
        # stepped, none where it was reset instead; is_success holds at episode ends.
        stepped = ~resetting
        for name in list(infos):
            infos["_" + name] = stepped
        infos["is_success"] = self._success & done
        infos["_is_success"] = done
        obs = self._observation()
        return obs, rewards, terminated, truncated, infos

    def _advance(self, actions: np.ndarray, resetting: np.ndarray | None = None):
        """Step the physics and judge the step: (rewards, terms, terminated, truncated,
        unstable), each (B,) but terms (name -> (B,)), for (B, A) float64 `actions` of the
        action space's shape; self._success set. resetting: (B,) bool, the envs that are reset
        instead (their terms and ends zeroed), or None for none. The vector env's step and the
        single env's (which has no autoreset and builds its own info) share it."""
        if not np.isfinite(actions).all():
            raise ValueError("actions must be finite (no NaN or inf)")
        actions = np.minimum(np.maximum(actions, -1.0), 1.0)  # np.clip, without its overhead
        forces = self.actuator.apply(self.sim, actions)
        self.task.before_step(self.sim)
        self.sim.step(self.substeps, forces=forces)

        terms, task_terminated, task_success = self.task.outcome(self.sim, actions)
        unstable = self.sim.unstable
        judged = np.empty((2, self.num_envs))
        ends = np.empty((3, self.num_envs), dtype=bool)
        compiled_call(_judge, self.sim.centroid().T, unstable, self.arena_size,
                      task_terminated, task_success, self._elapsed,
                      -1 if self.max_episode_steps is None else self.max_episode_steps,
                      judged, ends)
        # Leaving the arena ends the episode as a failure, never as a way out of step costs.
        terms["unstable"], terms["escaped"] = judged
        terminated, truncated, success = ends
        if resetting is not None:
            success = success & ~resetting
            for name in terms:
                terms[name] = np.where(resetting, 0.0, terms[name])
            terminated &= ~resetting
            truncated &= ~resetting
        self._success = success
        return sum(terms.values()), terms, terminated, truncated, unstable

    def stiffness_from_action(self, actions: np.ndarray) -> np.ndarray:
        """(B, 3) spring constants in N/m: [-1, 1] mapped log-linearly onto stiffness_range."""
        return self._stiffness_map.stiffness_from_action(actions)

    def action_from_stiffness(self, stiffness) -> np.ndarray:
        """The inverse of stiffness_from_action (not clipped)."""
        return self._stiffness_map.action_from_stiffness(stiffness)

    def _observation(self) -> np.ndarray:
        """The (B, D) float32 observations."""
        sim = self.sim
        obs = np.empty((self.num_envs, self._obs_low.size), dtype=np.float32)
        # Velocities are bounded by the instability check (max_substep_travel), relative
        # positions by max_stretch and the arena; the clips are guards, not a normal path.
        sim.relative_state(obs, OBSERVATION_LIMIT)
        if self._stiffness_seen != sim.stiffness_version:  # mapped again only when changed
            self._stiffness_seen = sim.stiffness_version
            self._stiffness_observed = self.action_from_stiffness(sim.stiffness)
        compiled_call(_observation_tail, self._stiffness_observed, self.task.extras(sim),
                      self._tail_low, self._tail_high, obs, self._stiffness_column)
        return obs

    # ------------------------------------------------------------------------------ rendering
    def render(self):
        """A tuple of (H, W, 3) uint8 frames, one per env, when render_mode is "rgb_array"."""
        if self.render_mode is None:
            return None
        return tuple(self.render_frame(i) for i in range(self.num_envs))

    def render_frame(self, index: int = 0) -> np.ndarray:
        """(H, W, 3) uint8 frame of env `index`, with the task's guides (a target, say)."""
        if self._renderer is None:
            from msenv.render import Renderer

            height, width = self.render_size
            self._renderer = Renderer(self.body, width=width, height=height)
        return self._renderer.render(self.sim.x[index], **self.task.render_guides(index))

    def close(self, **kwargs):
        """Release the renderer (its figure is not registered with pyplot: dropping it frees it)."""
        self._renderer = None

    def __getstate__(self) -> dict:
        # The renderer holds a matplotlib figure: a copy draws its own when it first renders.
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state


def _seeds(seed, num_envs: int) -> list[int]:
    """The per-env seeds of reset(seed=...): an int (numpy's too) gives seed, seed + 1, ...;
    a sequence gives one seed per env."""
    def whole(value):
        return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))

    if whole(seed):
        return [int(seed) + i for i in range(num_envs)]
    if (isinstance(seed, (list, tuple, np.ndarray)) and len(seed) == num_envs
            and all(whole(s) for s in seed)):
        return [int(s) for s in seed]
    raise ValueError(f"seed must be an int or a sequence of {num_envs} ints, got {seed!r}")
