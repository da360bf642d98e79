"""The Task interface: what a task adds to the physics, for a batch of B environments.

A task sets each episode's initial state, adds a few observation entries, and turns the
simulator's named queries into reward terms and episode ends. It never touches integrator
internals nor indexes particle arrays by hand (dm_control's Physics / Task split).
"""

from __future__ import annotations

import numpy as np

from msenv.physics import Body, Simulator
from msenv.physics.params import real_number


WEIGHT_LIMIT = 1e6
"""largest weight of a reward term: rewards stay finite whatever the state"""


class Task:
    """Base class of the tasks; one instance serves all B environments of a vector env."""

    action_modes: tuple[str, ...] = ("stiffness", "force")
    """the action modes (`msenv.actuators.ACTUATORS` names) this task allows"""
    default_action_mode = "force"
    """one of action_modes: the action mode when the env is made without one"""
    env_defaults: dict = {}
    """defaults of the env's own keyword arguments that this task changes (its robot as
    `body`, its physics): the id's factories and their signatures use them"""
    default_force_mode = "particle"
    """"particle" or "body": the force mode when the env is made without one"""
    default_stiffness_range = (100.0, 20000.0)
    """(low, high) N/m that the stiffness action spans when the env is made without one"""
    extra_names: tuple[str, ...] = ()
    """names of the task's observation entries, appended after the particle state"""

    def bind(self, body: Body, num_envs: int, control_dt: float, action_mode: str) -> None:
        """Allocate per-environment state for `num_envs` environments of `body`."""
        self.body = body
        self.num_envs = num_envs
        self.control_dt = control_dt
        self.action_mode = action_mode

    def check_arena(self, arena_size: float) -> None:
        """Raise a ValueError naming this task's argument if it needs the centroid farther
        from the origin than `arena_size` m (a start height or target out of the arena would
        end every episode as escaped). Called after bind; nothing to check here."""

    def own_body(self) -> Body | None:
        """The body this task makes itself (a rope), used instead of the env's `body`
        argument, or None: the env's body (every task here but those of their own body)."""
        return None

    def driven(self, body: Body) -> dict:
        """Keyword arguments of `msenv.actuators.DrivenActuator` besides control_dt, for
        action_mode="driven": `particles` (pinned in `body`), `max_speed` (m/s) and
        `workspace` ((low, high) m). Only a task that allows that mode defines it."""
        raise ValueError(f"action_mode='driven' needs held particles: {type(self).__name__} "
                         f"names none")

    def scene(self, body: Body) -> Body:
        """The body the simulator steps, given the env's `body`: that body alone here; a task
        with objects of its own returns `Body.combine(body, ...)` with the body first."""
        return body

    def extra_layout(self) -> list[tuple[str, int]]:
        """(name, size) of each observation extra, in order: one entry per extra name here."""
        return [(name, 1) for name in self.extra_names]

    def initial_state(self, index: int, rng: np.random.Generator):
        """Start episode of env `index`: return its (N, 3) positions m and velocities m/s."""
        raise NotImplementedError

    def before_step(self, sim: Simulator) -> None:
        """Called before the physics substeps of an env step."""

    def extras(self, sim: Simulator) -> np.ndarray:
        """(B, E) the task's observation entries, E the sum of the extra_layout sizes."""
        return np.zeros((self.num_envs, 0))

    def extra_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Low and high bounds of the extra entries, each (E,)."""
        return np.zeros(0), np.zeros(0)

    def render_guides(self, index: int) -> dict:
        """Keyword arguments of `Renderer.render` that show env `index`'s goal (none here)."""
        return {}

    def outcome(self, sim: Simulator, action: np.ndarray):
        """(terms, terminated, success) after a step; `action` is the (B, A) action in [-1, 1].

        terms: dict of reward terms, each (B,); terminated, success: (B,) bool, `success`
        being whether the episode counts as a success if it ends now (by termination or by
        the time limit). One method, because rewards and ends are judged from the same state.
        """
        raise NotImplementedError


def random_rotation(rng: np.random.Generator, max_angle: float) -> np.ndarray:
    """(3, 3) rotation by a uniform angle in [0, max_angle] rad about a random horizontal axis."""
    heading = rng.uniform(0.0, 2 * np.pi)
    axis = np.array([np.cos(heading), 0.0, np.sin(heading)])
    angle = rng.uniform(0.0, max_angle)
    cross = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + np.sin(angle) * cross + (1 - np.cos(angle)) * cross @ cross


def check_interval(name: str, value, low: float, high: float) -> tuple[float, float]:
    """`value` as a (lo, hi) pair of real numbers with low <= lo <= hi <= high, or a
    ValueError naming it (a string is not a pair: "12" is not (1, 2))."""
    pair = isinstance(value, (tuple, list, np.ndarray)) and len(value) == 2
    try:
        lo, hi = (real_number(name, v) for v in value) if pair else (None, None)
    except ValueError:
        pair = False
    if not pair:
        raise ValueError(f"{name} must be a (low, high) pair of real numbers, got {value!r}")
    if not (low <= lo <= hi <= high):
        raise ValueError(f"{name} must satisfy {low:g} <= low <= high <= {high:g}, got {value!r}")
    return lo + 0.0, hi + 0.0


def check_choice(name: str, value, choices, extra: str = "") -> str:
    """`value` if it is one of the strings `choices`, else a ValueError listing them."""
    if not isinstance(value, str) or value not in choices:
        listed = ", ".join(map(repr, choices)) + (f" {extra}" if extra else "")
        raise ValueError(f"{name} must be one of {listed}, got {value!r}")
    return value
