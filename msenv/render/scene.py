"""A scene of bodies that collide, grown one body at a time: the viewer's physics, without a window.

Each new body is dropped from above the scene: centred (give or take a little jitter) over the
scene's centroid, DROP_HEIGHT cube edges above the highest point of the bodies under its
footprint (or above the floor), and at rest. The bodies are one `Body.combine` scene, so the
new body falls onto the ones there and stacks. Adding a body rebuilds the `Simulator` with the
new scene, keeping every other body's current positions and velocities and the parameters.
"""

from __future__ import annotations

import numpy as np

from msenv.physics import Body, PhysicsParams, Simulator
from msenv.physics.params import check_range

__all__ = ["Scene", "DROP_HEIGHT", "JITTER", "FOOTPRINT_MARGIN", "LAYOUTS", "MAX_ATTACHED"]

DROP_HEIGHT = 0.5
"""gap in cube edges between a new body's lowest point and the highest point of the bodies
under its footprint (the floor if none): it lands at sqrt(2 g DROP_HEIGHT) = 3.1 m/s for 1 m
cubes, whatever the scene's height (from 1 m up, cubes dropped off-centre onto a cube bounce
and tip off it)"""
JITTER = 0.1
"""largest horizontal offset, in cube edges per axis, of a new body's centre from the scene's
centroid, so that stacks are not perfectly aligned: any two cubes of a stack are at most 0.2
edges apart, and the centre of mass of the cubes above any cube stays well over it (within 0.5
edges), so a stack stands"""
FOOTPRINT_MARGIN = 0.25
"""how far, in cube edges, past a new body's own footprint the bodies count as under it"""
LAYOUTS = ("row", "tower", "slab")
"""the layouts of Body.attached_cubes"""
MAX_ATTACHED = 64
"""most attached cubes the viewer creates in one body"""
_REST_GAP = 1.0
"""gap in cube edges between the rest shapes laid side by side in the scene's Body"""


SCENE_PARAMS = PhysicsParams(friction_velocity=0.05)
"""the scene's physics when none is given: PhysicsParams' defaults but friction regularized
below 5 cm/s (not 1 cm/s). Below friction_velocity eps, friction is a damper of coefficient
mu N / eps, which an explicit step of dt keeps stable only while mu N dt / (m eps) < 2: at the
default 1 ms and 1 kg, only up to N = 40 N with eps = 1 cm/s, which the corners under a stack
of cubes exceed, and chatter (tests/render/test_viewer.py); with 5 cm/s, up to 200 N."""


class Scene:
    """Bodies dropped one by one into one colliding scene, stepped by one `Simulator`.

    Arguments:
        params: `PhysicsParams` of every body; SCENE_PARAMS when None.
        seed: seed of the generator that jitters where new bodies appear.
        cube_size: edge of a created cube in m; heights and offsets are measured in it.

    `bodies` holds each body at the place it appeared. `body` is the `Body.combine` scene the
    simulator steps: each body's rest shape (its springs' rest lengths, its cells' rest volumes)
    moved along x, apart from the others. Where the rest shapes lie does not matter to the
    simulation, which starts from the bodies' current state; but bodies that have fallen onto the
    places where others appeared would overlap there, which `Body.combine` refuses.
    """

    def __init__(self, params: PhysicsParams | None = None, seed: int = 0,
                 cube_size: float = 1.0):
        self.params = SCENE_PARAMS if params is None else params
        self.cube_size = float(cube_size)
        self._rng = np.random.default_rng(seed)
        self.bodies: list[Body] = []
        self.body: Body | None = None
        self.sim: Simulator | None = None

    @property
    def num_particles(self) -> int:
        """Particles in the scene, over all bodies."""
        return 0 if self.body is None else self.body.num_particles

    @property
    def positions(self) -> np.ndarray:
        """(N, 3) current positions in m of every particle ((0, 3) for an empty scene)."""
        return np.zeros((0, 3)) if self.sim is None else self.sim.x[0]

    def component(self, index: int) -> np.ndarray:
        """Indices of the particles of body `index` (in the order added) in the scene."""
        return np.flatnonzero(self.body.components == index)

    def drop_offset(self, body: Body, clearance: float = 0.0) -> np.ndarray:
        """(3,) translation in m that puts `body` where it is dropped from: centred over the
        scene's centroid within JITTER, DROP_HEIGHT (plus `clearance` m) above what lies under
        its footprint."""
        size = self.cube_size
        low, high = body.positions.min(axis=0), body.positions.max(axis=0)
        x = self.positions
        centre = x[:, [0, 2]].mean(axis=0) if len(x) else np.zeros(2)
        centre = centre + self._rng.uniform(-JITTER, JITTER, size=2) * size
        offset = np.zeros(3)
        offset[[0, 2]] = centre - 0.5 * (low + high)[[0, 2]]
        ground = 0.0
        if len(x):
            # A cell lies within the box of its eight corners, and so do its outer faces; a
            # spring within the box of its two ends (all of a cloth or a rope, which have no
            # cells): every cell, spring or particle whose box reaches under the footprint (and
            # its margin) counts.
            cells, ends = x[self.body.cells], x[self.body.springs]  # (C, 8, 3), (S, 2, 3)
            cell_low = np.concatenate([cells.min(axis=1), ends.min(axis=1), x])  # (C + S + N, 3)
            cell_high = np.concatenate([cells.max(axis=1), ends.max(axis=1), x])
            margin = FOOTPRINT_MARGIN * size
            foot_low = low[[0, 2]] + offset[[0, 2]] - margin
            foot_high = high[[0, 2]] + offset[[0, 2]] + margin
            under = ((cell_low[:, [0, 2]] <= foot_high)
                     & (cell_high[:, [0, 2]] >= foot_low)).all(axis=1)
            if under.any():
                ground = max(ground, cell_high[under, 1].max())
        offset[1] = ground + DROP_HEIGHT * size + clearance - low[1]
        return offset

    def add(self, body: Body, clearance: float = 0.0) -> Body:
        """Drop `body` into the scene (see `drop_offset`), at rest; returns it at that place.

        clearance: m of room to leave under the body besides DROP_HEIGHT, for a held body
        that will hang down (a cloth from an edge, a hair from an end), in [0, 1e4].

        The simulator is rebuilt with the new scene: the other bodies keep their current
        positions and velocities, and the parameters stay.
        """
        clearance = check_range("clearance", clearance, 0.0, 1e4, True, True)
        body = body.translated(self.drop_offset(body, clearance))
        if self.body is None:
            x, v = np.zeros((0, 3)), np.zeros((0, 3))
            scene = Body.combine(body)
        else:
            x, v = self.sim.x[0], self.sim.v[0]
            rest_end = self.body.positions[:, 0].max() + _REST_GAP * self.cube_size
            rest = body.translated((rest_end - body.positions[:, 0].min(), 0.0, 0.0))
            scene = Body.combine(self.body, rest)
        sim = Simulator(scene, self.params)
        sim.reset(positions=np.concatenate([x, body.positions]),
                  velocities=np.concatenate([v, np.zeros_like(body.positions)]))
        self.bodies.append(body)
        self.body, self.sim = scene, sim
        return body

    def clear(self) -> None:
        """Remove every body."""
        self.bodies, self.body, self.sim = [], None, None

    def step(self, substeps: int = 1) -> None:
        """Advance the physics by `substeps` time steps (nothing happens in an empty scene)."""
        if self.sim is not None:
            self.sim.step(substeps)

    def set_param(self, field: str, value: float) -> None:
        """Change one PhysicsParams field for the scene and the bodies added later."""
        self.params = self.params.replace(**{field: value})
        if self.sim is not None:
            self.sim.update_params(**{field: value})
