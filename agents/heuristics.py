"""Controllers without learning, on the public API: the baselines that agents must beat."""

from __future__ import annotations

import functools
import itertools

import numpy as np

from agents.rollout import first_episodes

G = 9.81
"""the envs' gravity in m/s^2 (PhysicsParams' default, which no env argument changes)"""


@functools.lru_cache(maxsize=None)
def _layout_of(env_id: str, body: str = "cube") -> dict:
    """The public observation layout (name -> slice) of `env_id` with `body`."""
    import gymnasium as gym

    import msenv  # noqa: F401  (registers the ids)

    env = gym.make(env_id, body=body)
    layout = dict(env.unwrapped.observation_layout)
    env.close()
    return layout


def hold_height_pd(obs: np.ndarray, kp: float = 25.0, kd: float = 10.0,
                   lateral: float = 2.0, layout: dict | None = None) -> np.ndarray:
    """HoldHeight body-force actions (B, 3) from observations (B, D): a PD controller.

    The vertical force per particle is m (g + kp e - kd v_y), gravity compensation plus PD
    on the height error e and the centroid's vertical velocity: critically damped
    (kd = 2 sqrt(kp)) at 5 rad/s. Lateral velocity is damped. Actions are that force over
    the env's default max_force, 2 m g per particle. layout: the env's observation_layout
    (name -> slice); by default the cube's.
    """
    layout = _layout_of("msenv/HoldHeight-v0") if layout is None else layout
    error = obs[:, layout["height_error"]][:, 0]
    velocity = obs[:, layout["centroid_velocity"]]
    actions = np.empty((len(obs), 3))
    actions[:, 1] = 0.5 * (1.0 + (kp * error - kd * velocity[:, 1]) / G)
    actions[:, 0] = -0.5 * lateral * velocity[:, 0] / G
    actions[:, 2] = -0.5 * lateral * velocity[:, 2] / G
    return np.clip(actions, -1.0, 1.0)


def random_policy(action_size: int, seed: int = 0):
    """A uniform random policy over [-1, 1]^action_size (the floor of every table)."""
    rng = np.random.default_rng(seed)
    return lambda obs: rng.uniform(-1.0, 1.0, (len(obs), action_size))


class LandingSchedule:
    """SoftLanding stiffness actions (B, 3) from observations (B, D): soft at impact, firm after.

    All three spring constants are `soft` (N/m) in the air and while the body compresses
    (soft enough to cushion the payload, stiff enough not to collapse from 2 m); from the
    moment the centroid stops descending they rise geometrically to `firm`, stiff enough to
    hold the rest shape within SoftLanding's 3 %, over `ramp` seconds (slowly, so that the
    stiffening lifts the payload instead of launching it). The constants were chosen on
    drop seeds 0-15; the tests judge them on other drops. It keeps per-env state: a new
    episode is recognized by the body being high above the floor.
    """

    def __init__(self, soft: float = 30.0, firm: float = 150.0, ramp: float = 0.8,
                 stiffness_range=(10.0, 20000.0), control_dt: float = 0.02,
                 layout: dict | None = None):
        self.soft, self.firm, self.ramp = float(soft), float(firm), float(ramp)
        self.log_range = np.log(stiffness_range)
        self.control_dt = float(control_dt)
        self.layout = layout
        """the env's observation_layout (name -> slice); None: the cube's"""
        self.since = None

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        if self.since is None or len(self.since) != len(obs):
            self.since = np.full(len(obs), np.nan)   # s since the body stopped descending
        layout = _layout_of("msenv/SoftLanding-v0") if self.layout is None else self.layout
        lowest = obs[:, layout["lowest_height"]][:, 0]
        vy = obs[:, layout["centroid_velocity"]][:, 1]
        self.since[lowest > 0.2] = np.nan             # in the air: a (new) drop
        turned = np.isnan(self.since) & (lowest <= 0.005) & (vy >= 0.0)
        self.since[turned] = 0.0
        progress = np.clip(np.nan_to_num(self.since, nan=0.0) / self.ramp, 0.0, 1.0)
        stiffness = self.soft * (self.firm / self.soft) ** progress
        self.since += self.control_dt
        low, high = self.log_range
        action = np.clip(2.0 * (np.log(stiffness) - low) / (high - low) - 1.0, -1.0, 1.0)
        return np.repeat(action[:, None], 3, axis=1)


def episode_returns(policy, seeds, env_id="msenv/SoftLanding-v0", **kwargs):
    """First-episode returns (E,) and successes (E,) of `policy` on one env per seed, batched.

    policy: maps (E, D) observations to (E, A) actions.
    """
    returns, success, _ = first_episodes(policy, seeds, env_id, **kwargs)
    return returns, success


def best_constant_stiffness(seeds, levels=5, **kwargs):
    """Grid search over constant stiffness actions: the best (3,) action and its mean return."""
    grid = np.array(list(itertools.product(np.linspace(-1.0, 1.0, levels), repeat=3)))
    repeated = np.repeat(grid, len(seeds), axis=0)
    returns, _ = episode_returns(lambda obs: repeated, list(seeds) * len(grid), **kwargs)
    means = returns.reshape(len(grid), len(seeds)).mean(axis=1)
    best = int(np.argmax(means))
    return grid[best], float(means[best])


# ------------------------------------------------------------------ muscle-driven robots
class PeriodicGait:
    """Open-loop muscle actions (E, A): muscle i at amplitude * sin(2 pi f t + phase_i).

    t is the time since the first call (the env's 20 ms control step a call), the same for
    every env: it serves rollouts whose envs all start together (`agents.rollout`), and
    `reset()` starts it again. frequency: (E,) or scalar Hz; phases: (E, A) or (A,) rad.
    """

    def __init__(self, frequency, phases, amplitude: float = 1.0, control_dt: float = 0.02):
        self.frequency = np.asarray(frequency, dtype=float)
        self.phases = np.asarray(phases, dtype=float)
        self.amplitude = float(amplitude)
        self.control_dt = float(control_dt)
        self.steps = 0

    def reset(self) -> None:
        """Start again at t = 0."""
        self.steps = 0

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        t = self.steps * self.control_dt
        self.steps += 1
        frequency = np.broadcast_to(self.frequency, (len(obs),))[:, None]
        phases = np.broadcast_to(self.phases, (len(obs), self.phases.shape[-1]))
        return self.amplitude * np.sin(2 * np.pi * frequency * t + phases)


class JumpPulse:
    """Open-loop muscle actions (E, A): all A `muscles` at -1 (contracted) for `crouch` s,
    then at +1 (extended) for `extend` s, then at rest (0). Timed like `PeriodicGait`;
    crouch, extend: (E,) or scalars."""

    def __init__(self, crouch, extend, muscles: int = 4, control_dt: float = 0.02):
        self.muscles = int(muscles)
        self.crouch = np.asarray(crouch, dtype=float)
        self.extend = np.asarray(extend, dtype=float)
        self.control_dt = float(control_dt)
        self.steps = 0

    def reset(self) -> None:
        """Start again at t = 0."""
        self.steps = 0

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        t = (self.steps + 0.5) * self.control_dt  # the middle of the coming control step
        self.steps += 1
        crouch = np.broadcast_to(self.crouch, (len(obs),))
        extend = np.broadcast_to(self.extend, (len(obs),))
        level = np.where(t < crouch, -1.0, np.where(t < crouch + extend, 1.0, 0.0))
        return np.repeat(level[:, None], self.muscles, axis=1)


def muscles_at_rest(action_size: int):
    """Every muscle at rest (0): the robot doing nothing."""
    return lambda obs: np.zeros((len(obs), action_size))


GAITS = {
    "msenv/Walker-v0": dict(frequency=2.0004, phases=[0.8427, 3.7628, 2.4224, 4.6385, 5.9668]),
    "msenv/Jumper-v0": dict(frequency=1.576, phases=[3.2129, 3.7637, 3.2457, 3.1504]),
    "msenv/Carrier-v0": dict(frequency=2.8614, phases=[6.0525, 6.2079, 4.7902, 5.1572, 5.7915]),
    "msenv/Pusher-v0": dict(frequency=1.0159, phases=[2.4797, 5.4066, 5.0581, 0.6956, 0.4266]),
}
"""the best periodic gait of each task with its default robot, from
`python -m agents.gait_search ENV_ID` (training seeds 0-7); Pusher's from a longer search,
`python -m agents.gait_search msenv/Pusher-v0 --seed 1 --per-frequency 96 --rounds 10
--per-round 64` (the default search found a gait of 0.65 on the training seeds, this one 2.30)"""
JUMP_PULSE = dict(crouch=0.5, extend=0.76)
"""s of the best contract-then-extend pulse on Jumper-v0, from
`python -m agents.gait_search msenv/Jumper-v0` (training seeds 0-7)"""


def periodic_gait(env_id: str) -> PeriodicGait:
    """The searched open-loop gait of `env_id` (GAITS) for its default robot."""
    return PeriodicGait(**GAITS[env_id])


def jump_pulse() -> JumpPulse:
    """The searched contract-then-extend pulse of Jumper-v0 (JUMP_PULSE)."""
    return JumpPulse(**JUMP_PULSE)


# ------------------------------------------------------------------ driven rope
class RopeReachController:
    """RopeReach actions (E, 3) from observations (E, D): carry the held end above the target
    and damp the swing, read through the env's named observation layout.

    The held end's velocity is kp (goal - held) + swing (free end - held end) horizontally, the
    goal being the target raised by the rope's current hanging length (the held end to free
    end distance, its stretch included). The second term moves the held end towards the side
    the free end swings out to, which damps a pendulum: for a pivot driven at velocity
    c L theta, theta'' = -(g / L) theta - c theta'. kp in 1/s, swing in 1/s; the action is that
    velocity over max_speed (m/s, RopeReach's default 1), clipped to [-1, 1].
    """

    def __init__(self, kp: float = 3.0, swing: float = 1.0, max_speed: float = 1.0,
                 layout: dict | None = None):
        self.kp, self.swing, self.max_speed = float(kp), float(swing), float(max_speed)
        self.layout = _layout_of("msenv/RopeReach-v0") if layout is None else layout

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        layout = self.layout
        positions = obs[:, layout["positions"]].reshape(len(obs), -1, 3)
        held, free = positions[:, 0], positions[:, -1]  # relative to the centroid: differences
        target_offset = obs[:, layout["target_offset"]]  # target - free end
        hanging = np.linalg.norm(held - free, axis=1)
        goal_offset = free + target_offset - held  # the target relative to the held end
        goal_offset[:, 1] += hanging
        velocity = self.kp * goal_offset
        velocity[:, [0, 2]] += self.swing * (free - held)[:, [0, 2]]
        return np.clip(velocity / self.max_speed, -1.0, 1.0)


# ------------------------------------------------------------------ driven cloth
class ClothFoldController:
    """ClothFold actions (E, 6) from observations (E, D): carry each held corner over the fold
    line to its mirror corner along a half ellipse, lifting first and lowering last.

    The mirror corners (held corner + `corner_offsets`) give the edge the fold brings the held
    edge onto, and the fold direction n (horizontal, across that edge, towards the cloth's
    centroid). A corner at signed distance u from the fold line (u = n . (corner - mirror) -
    half, half = side / 2) and height y is on the half ellipse u = half cos t, y = lift sin t
    at t = atan2(y / lift, u / half), t = 0 at the start and pi on the mirror corner; each
    step the controller aims at the ellipse's point t + pi control_dt / sweep (the pace that
    sweeps it in `sweep` s), in the vertical plane through the mirror corner along n, and
    stays on the mirror corner once there. The action is that velocity over max_speed,
    clipped: at the default sweep of 0.5 s the corners move at the speed limit near the top.
    sweep in s, lift in m, side in m (ClothFold's `side`). The defaults are the best of two
    4 x 4 grids on seeds 0-7 (lift 0.06-0.12 m by sweep 0.6-1.2 s, then 0.10-0.16 m by
    0.4-0.7 s: -4.27 there, every one of the second grid folding); a high lift (0.18 m) fails,
    as do some low, slow ones (0.06 m at 1.2 s, 0.08 m at 1.0-1.2 s). For another `side`, a
    lift of about 0.4 side suits (tested at 0.25 and 0.4 m).
    """

    def __init__(self, sweep: float = 0.5, lift: float = 0.12, side: float = 0.3,
                 max_speed: float = 0.5, control_dt: float = 0.02, layout: dict | None = None):
        self.sweep, self.lift, self.half = float(sweep), float(lift), 0.5 * float(side)
        self.max_speed, self.control_dt = float(max_speed), float(control_dt)
        self.layout = _layout_of("msenv/ClothFold-v0") if layout is None else layout

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        layout = self.layout
        centroid = obs[:, layout["centroid"]].astype(np.float64)
        positions = obs[:, layout["positions"]].reshape(len(obs), -1, 3).astype(np.float64)
        offsets = obs[:, layout["corner_offsets"]].reshape(len(obs), 2, 3).astype(np.float64)
        side = round(np.sqrt(positions.shape[1]))  # particles along an edge
        held = centroid[:, None] + positions[:, [-side, -1]]  # the last row's two ends
        mirrors = held + offsets
        edge = mirrors[:, 1] - mirrors[:, 0]
        normal = np.stack([edge[:, 2], np.zeros(len(obs)), -edge[:, 0]], axis=1)
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        inward = ((centroid - mirrors.mean(axis=1)) * normal).sum(axis=1)
        normal *= np.where(inward < 0.0, -1.0, 1.0)[:, None]
        relative = held - mirrors  # (E, 2, 3)
        u = (relative * normal[:, None]).sum(axis=2) - self.half
        t = np.arctan2(relative[..., 1] / self.lift, u / self.half)
        t = np.clip(np.where(t < 0.0, 0.0, t) + np.pi * self.control_dt / self.sweep, 0.0, np.pi)
        aim = (self.half * (1.0 + np.cos(t)))[..., None] * normal[:, None]
        aim[..., 1] = self.lift * np.sin(t)
        velocity = (aim - relative) / self.control_dt
        return np.clip(velocity.reshape(len(obs), 6) / self.max_speed, -1.0, 1.0)
