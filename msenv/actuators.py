"""Actuators: how a normalized action in [-1, 1] drives the simulator, one small class per mode.

An actuator knows its action size and applies a (B, A) action to a `Simulator` before the
physics substeps of an env step. A task names the modes it allows (`Task.action_modes`) and
its default; the env builds the actuator of the chosen mode and only routes actions to it.

    ACTUATORS["stiffness"]   StiffnessActuator(stiffness_range): the three spring constants
    ACTUATORS["force"]       ForceActuator(max_force, per="particle" | "body"): external forces
    ACTUATORS["muscle"]      MuscleActuator(): one muscle per actuated cell (sim.set_actuation)
"""

from __future__ import annotations

import numpy as np

from msenv.physics import Body, Simulator

__all__ = ["Actuator", "StiffnessActuator", "ForceActuator", "MuscleActuator", "ACTUATORS",
           "FORCE_MODES"]

FORCE_MODES = ("particle", "body")
"""what a force action drives: every particle on its own (3N) or the whole body (3)"""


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


ACTUATORS = {cls.mode: cls for cls in (StiffnessActuator, ForceActuator, MuscleActuator)}
"""action_mode name -> actuator class"""
