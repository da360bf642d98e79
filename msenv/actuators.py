"""Actuators: how a normalized action in [-1, 1] drives the simulator, one small class per mode.

An actuator knows its action size and applies a (B, A) action to a `Simulator` before the
physics substeps of an env step. A task names the modes it allows (`Task.action_modes`) and
its default; the env builds the actuator of the chosen mode and only routes actions to it.

    ACTUATORS["stiffness"]   StiffnessActuator(stiffness_range): the three spring constants
    ACTUATORS["force"]       ForceActuator(max_force, per="particle" | "body"): external forces
    ACTUATORS["muscle"]      MuscleActuator(): one muscle per actuated cell (sim.set_actuation)
    ACTUATORS["driven"]      DrivenActuator(particles, max_speed, control_dt, workspace): the
                             velocities of pinned (held) particles, a gripper's
"""

from __future__ import annotations

import numpy as np

from msenv.physics import Body, Simulator
from msenv.physics.params import check_range

__all__ = ["Actuator", "StiffnessActuator", "ForceActuator", "MuscleActuator",
           "DrivenActuator", "ACTUATORS", "FORCE_MODES", "MAX_SPEED_LIMIT"]

FORCE_MODES = ("particle", "body")
"""what a force action drives: every particle on its own (3N) or the whole body (3)"""
MAX_SPEED_LIMIT = 1e3
"""largest max_speed of driven particles in m/s"""


class Actuator:
    """Base class: turns (B, A) actions in [-1, 1] into something the simulator holds."""

    mode = ""
    """the `action_mode` name of this actuator"""

    def action_size(self, body: Body) -> int:
        """A, the number of action entries for `body`."""
        raise NotImplementedError

    def check(self, body: Body) -> None:
        """Raise ValueError, naming the argument, if this actuator cannot drive `body`."""

    def apply(self, sim: Simulator, actions: np.ndarray):
        """Apply (B, A) float64 actions, already clipped to [-1, 1]; return the external forces
        for `sim.step` (an array broadcastable to (B, N, 3), in N) or None for none."""
        raise NotImplementedError


class StiffnessActuator(Actuator):
    """Three actions set the REGULAR, FACE and DIAGONAL spring constants of each body, mapped
    log-linearly from [-1, 1] onto `stiffness_range` (low, high) N/m, 0 < low < high."""

    mode = "stiffness"

    def __init__(self, stiffness_range):
        low, high = (float(k) for k in stiffness_range)
        if not 0.0 < low < high:
            raise ValueError(f"stiffness_range must have 0 < low < high, got {stiffness_range!r}")
        self.stiffness_range = (low, high)
        self._log_range = (np.log(low), np.log(high))

    def action_size(self, body):
        return 3

    def apply(self, sim, actions):
        sim.set_stiffness(*self.stiffness_from_action(actions).T)
        return None

    def stiffness_from_action(self, actions: np.ndarray) -> np.ndarray:
        """(B, 3) spring constants in N/m of (B, 3) actions in [-1, 1]."""
        low, high = self._log_range
        return np.exp(low + (np.asarray(actions) + 1.0) * 0.5 * (high - low))

    def action_from_stiffness(self, stiffness) -> np.ndarray:
        """The inverse of stiffness_from_action (not clipped)."""
        low, high = self._log_range
        # A spring constant of 0 (allowed) maps far below -1, not to -inf.
        logs = np.log(np.maximum(stiffness, np.finfo(np.float64).tiny))
        return 2.0 * (logs - low) / (high - low) - 1.0


class ForceActuator(Actuator):
    """External forces, `max_force` N per particle and axis for an action of 1: per="particle"
    takes 3N actions (particle by particle, x y z), per="body" 3 applied alike to every
    particle. Held constant over the substeps of one env step."""

    mode = "force"

    def __init__(self, max_force: float, per: str = "particle"):
        if per not in FORCE_MODES:
            raise ValueError(f"force_mode must be one of {', '.join(map(repr, FORCE_MODES))}, "
                             f"got {per!r}")
        if not max_force > 0.0:
            raise ValueError(f"max_force must be > 0, got {max_force!r}")
        self.max_force = float(max_force)
        self.per = per

    def action_size(self, body):
        return 3 if self.per == "body" else 3 * body.num_particles

    def apply(self, sim, actions):
        if self.per == "body":
            return (self.max_force * actions)[:, None, :]  # (B, 1, 3): every particle
        return (self.max_force * actions).reshape(sim.num_envs, -1, 3)


class MuscleActuator(Actuator):
    """One action per muscle (actuated cell, `body.num_actuators` A of them), held over the
    env step through `sim.set_actuation`: an actuated cell's springs rest at
    L0 (1 + muscle_strength a), so -1 contracts it and +1 extends it."""

    mode = "muscle"

    def check(self, body):
        if body.num_actuators == 0:
            raise ValueError("body must have actuated cells for action_mode='muscle' (a robot "
                             "preset, or a voxel mask with actuated=...); this one has none")

    def action_size(self, body):
        return body.num_actuators

    def apply(self, sim, actions):
        sim.set_actuation(actions)
        return None


class DrivenActuator(Actuator):
    """Driven particles (grippers): 3 actions per held particle, x y z, particle by particle
    in the order of `particles`, its velocity max_speed * a m/s over the coming env step.

    The held particles must be pinned in the body: a pinned particle ignores every force and
    integrates x += v dt, so setting its velocity (`sim.v`) before the substeps moves it by
    exactly v * control_dt over the step, whatever the integrator, and it pulls on its
    springs as it goes. The workspace keeps them in reach: each velocity component is clipped
    so that the step ends inside the box `workspace` = (low (3,), high (3,)) m, so a held
    particle stops at a wall (and never runs off to infinity) rather than being pushed back.
    Its start must lie inside the box (the task's initial state).
    """

    mode = "driven"

    def __init__(self, particles, max_speed: float, control_dt: float, workspace):
        self.particles = np.asarray(particles, dtype=np.int64).reshape(-1)
        self.max_speed = check_range("max_speed", max_speed, 0.0, MAX_SPEED_LIMIT, False, True)
        self.control_dt = check_range("control_dt", control_dt, 0.0, np.inf, False)
        try:
            low, high = np.asarray(workspace, dtype=np.float64)
        except (TypeError, ValueError):
            low = high = np.zeros(0)
        if low.shape != (3,) or not (np.isfinite(low).all() and np.isfinite(high).all()
                                     and (low < high).all()):
            raise ValueError(f"workspace must be a (low, high) pair of finite 3-vectors with "
                             f"low < high on every axis, got {workspace!r}")
        self.workspace = (low, high)

    def check(self, body):
        n = body.num_particles
        if self.particles.size == 0:
            raise ValueError("particles must name at least one held particle for "
                             "action_mode='driven'")
        if not ((0 <= self.particles) & (self.particles < n)).all():
            raise ValueError(f"particles must be indices in [0, {n - 1}], got "
                             f"{self.particles.tolist()}")
        if np.unique(self.particles).size != self.particles.size:
            raise ValueError(f"particles must be distinct, got {self.particles.tolist()}")
        if not body.pinned[self.particles].all():
            raise ValueError("particles must be pinned in the body (Body.with_pinned) for "
                             "action_mode='driven': a free particle's velocity is the forces' "
                             "to set")

    def action_size(self, body):
        return 3 * self.particles.size

    def velocities(self, sim: Simulator, actions: np.ndarray) -> np.ndarray:
        """(B, H, 3) velocities in m/s of the held particles for (B, 3H) actions in [-1, 1]:
        max_speed * a, each component clipped so that the step ends inside the workspace."""
        held = sim.x[:, self.particles]  # (B, H, 3)
        low, high = self.workspace
        wanted = self.max_speed * actions.reshape(sim.num_envs, -1, 3)
        # A held particle at a wall may only move back in: the bounds then straddle 0.
        return np.minimum(np.maximum(wanted, (low - held) / self.control_dt),
                          (high - held) / self.control_dt)

    def apply(self, sim, actions):
        sim.set_velocities(self.particles, self.velocities(sim, actions))
        return None


ACTUATORS = {cls.mode: cls for cls in (StiffnessActuator, ForceActuator, MuscleActuator,
                                       DrivenActuator)}
"""action_mode name -> actuator class"""
