"""RobotTask: what the muscle-driven tasks share (Walker, Jumper, Carrier, Pusher).

A voxel robot with muscle cells (the env's `body`) stands on the floor, its min corner at the
origin, x forward; a task may add passive bodies (`objects`) that collide with it. Each
episode starts at rest in the rest shape, every particle of the robot moved along the floor by
up to `start_noise`; its observation extras end with the muscles' current actuation.
"""

from __future__ import annotations

import numpy as np

from msenv.physics import Body
from msenv.physics.params import check_range
from msenv.tasks.base import Task

ROBOT_STIFFNESS = 200.0
"""N/m of every spring of the robot tasks: soft enough that a muscle's pull is a few times the
body's weight (at the env's 2,000 N/m a jump rose 20 m), stiff enough to sag 5 % of a cell"""

CONTACT_MARGIN = 0.05
"""contact between bodies pushes from this fraction of the scene's shortest cell edge outside
a face (msenv/physics/kernels/stages/contact.py): where one body rests on another"""


class RobotTask(Task):
    """Base class of the tasks of a muscle-driven voxel robot (see the module docstring)."""

    action_modes = ("muscle",)
    default_action_mode = "muscle"
    env_defaults = {"k_regular": ROBOT_STIFFNESS, "k_face": ROBOT_STIFFNESS,
                    "k_diagonal": ROBOT_STIFFNESS}
    own_extras: tuple[tuple[str, int], ...] = ()
    """(name, size) of the task's observation entries before the actuation"""

    def _set_start_noise(self, start_noise: float) -> None:
        self.start_noise = check_range("start_noise", start_noise, 0.0, 0.25, True, True)

    def objects(self, robot: Body) -> list[Body]:
        """The passive bodies of the scene placed for `robot` (none here)."""
        return []

    def scene(self, body):
        objects = self.objects(body)
        if not objects:
            return body
        try:
            return Body.combine(body, *objects)
        except ValueError:
            raise ValueError(f"body: the robot would start inside the {type(self).__name__} "
                             f"box; {self.placement_hint}") from None

    placement_hint = "place it apart"
    """how to move the objects off the robot (said by the error of an overlap)"""

    def bind(self, body, num_envs, control_dt, action_mode):
        super().bind(body, num_envs, control_dt, action_mode)
        self.robot_particles = np.flatnonzero(body.components == 0)
        self.alone = body.num_components == 1
        self.num_actuators = body.num_actuators
        self.extra_names = tuple(name for name, _ in self.own_extras) + ("actuation",)
        self._start = np.asarray(body.positions, dtype=np.float64)
        self._start.flags.writeable = False
        self._at_rest = np.zeros_like(self._start)
        self._at_rest.flags.writeable = False

    def extra_layout(self):
        return list(self.own_extras) + [("actuation", self.num_actuators)]

    def own_extra_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of the task's own entries (before the actuation)."""
        size = sum(size for _, size in self.own_extras)
        return np.full(size, -1000.0), np.full(size, 1000.0)

    def extra_bounds(self):
        low, high = self.own_extra_bounds()
        ones = np.ones(self.num_actuators)
        return np.concatenate([low, -ones]), np.concatenate([high, ones])

    def own_extras_of(self, sim) -> np.ndarray:
        """(B, E) the task's own entries (before the actuation)."""
        return np.zeros((self.num_envs, 0))

    def extras(self, sim):
        if not self.own_extras:  # the actuation alone (a step is mostly such small calls)
            return sim.actuation
        return np.concatenate([self.own_extras_of(sim), sim.actuation], axis=1)

    def start_positions(self, rng: np.random.Generator) -> np.ndarray:
        """(N, 3) m: the rest shape, the robot's particles moved along the floor (x, z) by up to
        start_noise each; heights stay, so that nothing starts in the floor or in a box."""
        if self.start_noise == 0.0:
            return self._start
        positions = self._start.copy()
        noise = rng.uniform(-self.start_noise, self.start_noise, (self.robot_particles.size, 2))
        positions[self.robot_particles[:, None], [0, 2]] += noise
        return positions

    def robot_centroid(self, sim) -> np.ndarray:
        """(B, 3) m mean position of the robot's particles."""
        return sim.centroid() if self.alone else sim.centroid(self.robot_particles)

    def robot_centroid_at(self, positions: np.ndarray) -> np.ndarray:
        """(3,) m mean position of the robot's particles in (N, 3) `positions`."""
        return positions[self.robot_particles].mean(axis=0)


class BoxTask(RobotTask):
    """A robot task with a passive soft box (a cube of `box_size`, the robot's particle mass
    and springs) in the scene: the box's position and velocity relative to the robot's
    centroid are observed (box_position, box_velocity: 3 each, before the actuation)."""

    own_extras = (("box_position", 3), ("box_velocity", 3))

    def _set_box_size(self, box_size: float) -> None:
        self.box_size = check_range("box_size", box_size, 0.1, 10.0, True, True)

    def box_origin(self, robot: Body) -> np.ndarray:
        """(3,) m the box's min corner for `robot`."""
        raise NotImplementedError

    def objects(self, robot):
        return [Body.cube(size=self.box_size, origin=self.box_origin(robot))]

    def bind(self, body, num_envs, control_dt, action_mode):
        super().bind(body, num_envs, control_dt, action_mode)
        self.box_particles = np.flatnonzero(body.components == 1)
        self._never = np.zeros(num_envs, dtype=bool)
        self._never.flags.writeable = False

    def box_centroid(self, sim) -> np.ndarray:
        """(B, 3) m mean position of the box's particles."""
        return sim.centroid(self.box_particles)

    def own_extras_of(self, sim):
        extras = np.empty((self.num_envs, 6))
        extras[:, :3] = self.box_centroid(sim) - self.robot_centroid(sim)
        extras[:, 3:] = (sim.centroid_velocity(self.box_particles)
                         - sim.centroid_velocity(self.robot_particles))
        return extras


def control_cost(action: np.ndarray, weight: float, dt: float) -> np.ndarray:
    """(B,) -weight * mean(action^2) * dt of (B, A) actions."""
    return np.einsum("ij,ij->i", action, action) * (-weight * dt / action.shape[1])
