"""Topology of a mass-spring body: particles, typed springs, hexahedral cells and outer faces."""

from __future__ import annotations

import enum
import itertools
from dataclasses import dataclass, field

import numpy as np

from msenv.physics.params import PhysicsParams, check_integer, check_range

__all__ = ["SpringType", "Body", "Rod", "POSITION_LIMIT", "CELL_SIZE_RANGE", "MAX_RESOLUTION"]

POSITION_LIMIT = 1e9
"""largest |coordinate| in m of a rest position (and of an assigned state, see Simulator): far
from overflow in every product the kernel forms"""
CELL_SIZE_RANGE = (1e-4, 1e4)
"""allowed edge length of a voxel cell in m: a tenth of a millimetre to ten kilometres"""
MAX_RESOLUTION = 64
"""largest cube resolution: 64^3 cells, 274,625 particles"""
MAX_ATTACHED = 4096
"""most cubes of Body.attached_cubes"""
MAX_SEGMENTS = 100_000
"""most segments of a rope"""
MAX_CLOTH_CELLS = 1024
"""most cells of a cloth along each side"""
RADIUS_RANGE = (1e-6, 1e2)
"""allowed radius of a rope in m"""
MODULUS_RANGE = (1.0, 1e13)
"""allowed Young's and shear modulus in Pa: from a gel to past diamond (1.2e12)"""
DENSITY_RANGE = (1e-3, 1e5)
"""allowed density of a rope in kg/m^3 (osmium: 22,590)"""
STRETCH_STIFFNESS_RANGE = (1e-9, 1e13)
"""allowed stretch stiffness E A of a rope in N"""
ROD_STIFFNESS_RANGE = (1e-12, 1e9)
"""allowed bending (E I) and twisting (G J) stiffness of a rope in N m^2"""
MAX_HINGE_STIFFNESS = 1e13
"""largest bending constant of a rod hinge in N m (E I over twice the shortest segment)"""
MASS_SCALE_RANGE = (1e-3, 1e3)
"""allowed relative particle mass"""


class SpringType(enum.IntEnum):
    """The seed's three spring types, each with its own spring constant."""

    REGULAR = 0
    """an edge of a cell"""
    FACE = 1
    """a diagonal of a cell face"""
    DIAGONAL = 2
    """a body diagonal through the inside of a cell"""


# Corner c of a unit cell sits at offset (c & 1, (c >> 1) & 1, (c >> 2) & 1).
_CORNER_OFFSETS = np.array([[(c >> a) & 1 for a in range(3)] for c in range(8)], dtype=np.int64)

# Corner pairs of a cell, by how many coordinates differ: 1 -> edge, 2 -> face diagonal, 3 -> body
# diagonal; that gives 12 + 12 + 4 springs per cell.
_CELL_SPRINGS = np.array(
    [(a, b) for a, b in itertools.combinations(range(8), 2)], dtype=np.int64
)
_CELL_SPRING_TYPES = np.array(
    [int((_CORNER_OFFSETS[a] != _CORNER_OFFSETS[b]).sum()) - 1 for a, b in _CELL_SPRINGS],
    dtype=np.int64,
)

# The six tetrahedra around the 0-7 diagonal of a cell, one per order of walking the three axes;
# their signed volumes, times the parity of the walk, add up to the cell's volume.
_CELL_TETS = []
_CELL_TET_SIGNS = []
for _perm in itertools.permutations(range(3)):
    _c1 = 1 << _perm[0]
    _c2 = _c1 | (1 << _perm[1])
    _CELL_TETS.append((0, _c1, _c2, 7))
    _inversions = sum(1 for a, b in itertools.combinations(_perm, 2) if a > b)
    _CELL_TET_SIGNS.append(1.0 if _inversions % 2 == 0 else -1.0)
CELL_TETS = np.array(_CELL_TETS, dtype=np.int64)
"""(6, 4) corner indices of the tetrahedra that tile a hexahedral cell"""
CELL_TET_SIGNS = np.array(_CELL_TET_SIGNS)
"""(6,) orientation sign of each tetrahedron in CELL_TETS"""

# The four corners of each face of a cell, walked around the face: (axis, side) -> corners.
_FACE_DIRECTIONS = [(axis, side) for axis in range(3) for side in (0, 1)]


def _cell_face_corners(axis: int, side: int) -> list[int]:
    """Corner indices of the cell face normal to `axis` at `side`, in order around the face."""
    u, w = [a for a in range(3) if a != axis]
    walk = [(0, 0), (1, 0), (1, 1), (0, 1)]
    return [(side << axis) | (du << u) | (dw << w) for du, dw in walk]


def cell_volumes(positions: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Signed volumes of hexahedral cells.

    positions: (..., N, 3) particle positions in m; cells: (C, 8) corner indices.
    Returns (..., C) volumes in m^3; negative when a cell is turned inside out.
    """
    corners = positions[..., cells, :]  # (..., C, 8, 3)
    tets = corners[..., CELL_TETS, :]  # (..., C, 6, 4, 3)
    edges = tets[..., 1:, :] - tets[..., :1, :]  # (..., C, 6, 3, 3)
    dets = np.linalg.det(edges)  # (..., C, 6)
    return (dets * CELL_TET_SIGNS).sum(axis=-1) / 6.0


@dataclass(frozen=True, eq=False)
class Body:
    """A mass-spring body: particle rest positions, springs with types, and its cells.

    Arguments:
        positions: (N, 3) rest positions of the particles in m (y is up).
        springs: (S, 2) particle indices joined by each spring.
        spring_types: (S,) a `SpringType` per spring.
        cells: (C, 8) corner particle indices of hexahedral cells (corner c at offset
            (c & 1, c >> 1 & 1, c >> 2 & 1) of the cell), used for volume ratios; may be empty.
        faces: (F, 4) particle indices of the outer quads, ordered so that their normal
            (p1 - p0) x (p2 - p1) points out of the body; used for rendering; may be empty.
        particle_masses: (N,) relative masses, default 1: particle i weighs
            mass * particle_masses[i] (the seed kept one mass for all particles).
        pinned: (N,) bool, default none: a pinned particle ignores forces (no floor force
            either) and moves only as its assigned velocity says; it still pulls on its
            springs. Assign `sim.x` / `sim.v` between steps to drive it (a gripper).
        cell_actuators: (C,) int, default -1 (none): the muscle (actuator) that drives each
            cell, numbered 0..A-1; several cells may share one.
        components: (N,) int, default 0: the component (a body of the scene, see `combine`)
            of each particle, numbered 0..K-1; springs join particles of one component, and
            components collide with each other through their outer faces.
        rod_hinges: (H, 3) int, default none: consecutive particles (i, j, k) of a rod, each a
            hinge that resists bending at j (kernels/stages/bending.py); straight at rest.
        rod_hinge_stiffness: (H,) the bending constant K of each hinge in N m, E I over the
            sum of its two rest edge lengths: its energy is K |kb|^2, |kb| = 2 tan(phi / 2)
            for a turning angle phi.
        dihedral_elements: (D, 6) int, default none: particles (e0, ..., e5) of elements that
            resist the fold of the points x[e0], (x[e1] + x[e2]) / 2, (x[e3] + x[e4]) / 2,
            x[e5] about the line through the middle two (kernels/stages/dihedral.py; a
            rope's twist, a cloth's bending); flat at rest, the outer two on opposite sides.
        dihedral_stiffness: (D,) the constant K of each element in N m (J per rad^2): its
            energy is K phi^2.
        rod: the `Rod` mechanics of a rope made by `rope` (None otherwise).
        surface_triangles: (T, 3) int, default none: the triangles of a thin sheet (a
            cloth), for rendering: drawn from both sides.
        sheet_faces: (Q, 4) int, default none: the quads of a thin sheet (a cloth's cells),
            which the particles of other components' volumes meet from either side
            (kernels/stages/contact.py); unlike `faces`, no volume lies behind them. A
            component has faces or sheet_faces, not both.
        strands: (E, 2) int, default none: consecutive particles along a rope's centre line
            (not its twist ghosts), for rendering only: drawn as a thick line.
        strain_limits: (S,) float, default inf (none): each spring's largest relative
            elongation, in (0, inf]: after every substep a spring longer than (1 + limit)
            times its rest length is shortened to that (Provot 1995, for cloth;
            kernels/stages/strain_limit.py). Passive springs only (a muscle's rest length
            moves).

    The rest length of every spring is the distance between its particles here.
    """

    positions: np.ndarray
    springs: np.ndarray
    spring_types: np.ndarray
    cells: np.ndarray = field(default_factory=lambda: np.zeros((0, 8), dtype=np.int64))
    faces: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), dtype=np.int64))
    particle_masses: np.ndarray | None = None
    pinned: np.ndarray | None = None
    cell_actuators: np.ndarray | None = None
    components: np.ndarray | None = None
    rod_hinges: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), dtype=np.int64))
    rod_hinge_stiffness: np.ndarray = field(default_factory=lambda: np.zeros(0))
    dihedral_elements: np.ndarray = field(
        default_factory=lambda: np.zeros((0, 6), dtype=np.int64))
    dihedral_stiffness: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rod: "Rod | None" = None
    surface_triangles: np.ndarray = field(
        default_factory=lambda: np.zeros((0, 3), dtype=np.int64))
    sheet_faces: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), dtype=np.int64))
    strands: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    strain_limits: np.ndarray | None = None
    rest_lengths: np.ndarray = field(init=False)
    rest_volumes: np.ndarray = field(init=False)

    def __post_init__(self):
        positions = np.array(self.positions, dtype=np.float64)
        if positions.ndim != 2 or positions.shape[1] != 3 or positions.shape[0] < 1:
            raise ValueError(f"positions must have shape (N, 3) with N >= 1, got {positions.shape}")
        if not (np.abs(positions) <= POSITION_LIMIT).all():  # also catches NaN
            raise ValueError(f"positions must be finite, each coordinate in "
                             f"[-{POSITION_LIMIT:g}, {POSITION_LIMIT:g}] m")
        n = positions.shape[0]
        springs = _index_array("springs", self.springs, 2, n)
        spring_types = np.array(self.spring_types, dtype=np.int64).reshape(-1)
        if spring_types.shape != (springs.shape[0],):
            raise ValueError(
                f"spring_types must have shape ({springs.shape[0]},) to match springs, "
                f"got {spring_types.shape}"
            )
        if spring_types.size and (spring_types.min() < 0 or spring_types.max() > 2):
            raise ValueError("spring_types must be SpringType values in [0, 2]")
        if np.any(springs[:, 0] == springs[:, 1]):
            raise ValueError("springs must join two different particles")
        rest_lengths = np.linalg.norm(positions[springs[:, 0]] - positions[springs[:, 1]], axis=1)
        if np.any(rest_lengths <= 0):
            raise ValueError("springs must join particles at different positions (rest length > 0)")
        cells = _index_array("cells", self.cells, 8, n)
        faces = _index_array("faces", self.faces, 4, n)
        surface_triangles = _index_array("surface_triangles", self.surface_triangles, 3, n)
        sheet_faces = _index_array("sheet_faces", self.sheet_faces, 4, n)
        strands = _index_array("strands", self.strands, 2, n)
        rest_volumes = cell_volumes(positions, cells)
        if np.any(rest_volumes <= 0):
            raise ValueError("cells must have positive rest volume (check the corner order)")
        particle_masses = _per_particle("particle_masses", self.particle_masses, n)
        if not ((particle_masses >= MASS_SCALE_RANGE[0])
                & (particle_masses <= MASS_SCALE_RANGE[1])).all():
            raise ValueError(f"particle_masses must be in [{MASS_SCALE_RANGE[0]:g}, "
                             f"{MASS_SCALE_RANGE[1]:g}] (relative to the mass)")
        pinned = np.zeros(n, dtype=bool) if self.pinned is None else np.array(self.pinned)
        if pinned.shape != (n,) or pinned.dtype != np.bool_:
            raise ValueError(f"pinned must be a ({n},) bool array, got {pinned.shape} of "
                             f"{pinned.dtype}")
        actuators = (np.full(len(cells), -1, dtype=np.int64) if self.cell_actuators is None
                     else np.array(self.cell_actuators))
        if actuators.shape != (len(cells),) or actuators.dtype.kind not in "iu":
            raise ValueError(f"cell_actuators must be a ({len(cells)},) int array, one per cell")
        used = np.unique(actuators[actuators >= 0])
        if actuators.min(initial=0) < -1 or not np.array_equal(used, np.arange(used.size)):
            raise ValueError("cell_actuators must number the actuators 0..A-1 (-1: no muscle)")
        components = (np.zeros(n, dtype=np.int64) if self.components is None
                      else np.array(self.components))
        if components.shape != (n,) or components.dtype.kind not in "iu":
            raise ValueError(f"components must be a ({n},) int array, one per particle")
        if not np.array_equal(np.unique(components), np.arange(components.max() + 1)):
            raise ValueError("components must number the components 0..K-1")
        if springs.size and np.any(components[springs[:, 0]] != components[springs[:, 1]]):
            raise ValueError("springs must join particles of one component")
        for name, quads in (("faces", faces), ("sheet_faces", sheet_faces)):
            if np.any(components[quads] != components[quads[:, :1]]):
                raise ValueError(f"{name} must join particles of one component")
        if np.intersect1d(components[faces[:, 0]], components[sheet_faces[:, 0]]).size:
            raise ValueError("a component has faces (a volume) or sheet_faces (a sheet), not "
                             "both: combine them as two components")
        hinges, hinge_stiffness = _rod_hinges(self.rod_hinges, self.rod_hinge_stiffness,
                                              positions, components)
        dihedrals, dihedral_stiffness = _dihedrals(self.dihedral_elements,
                                                   self.dihedral_stiffness, positions, components)
        if self.rod is not None and not isinstance(self.rod, Rod):
            raise ValueError(f"rod must be a msenv.physics.body.Rod or None, got "
                             f"{type(self.rod).__name__}")
        for name, value in [
            ("components", components.astype(np.int64)),
            ("particle_masses", particle_masses),
            ("pinned", pinned),
            ("cell_actuators", actuators.astype(np.int64)),
            ("positions", positions),
            ("springs", springs),
            ("spring_types", spring_types),
            ("cells", cells),
            ("faces", faces),
            ("surface_triangles", surface_triangles),
            ("sheet_faces", sheet_faces),
            ("strands", strands),
            ("rest_lengths", rest_lengths),
            ("rest_volumes", rest_volumes),
            ("strain_limits", _strain_limits(self.strain_limits, len(springs))),
            ("rod_hinges", hinges),
            ("rod_hinge_stiffness", hinge_stiffness),
            ("dihedral_elements", dihedrals),
            ("dihedral_stiffness", dihedral_stiffness),
        ]:
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        if self.num_actuators and np.isfinite(
                self.strain_limits[self.muscle_weights().any(axis=1)]).any():
            raise ValueError("strain_limits must be inf (none) for actuated springs: a "
                             "muscle's rest length changes with its actuation")

    @property
    def num_particles(self) -> int:
        """N, the number of particles."""
        return self.positions.shape[0]

    @property
    def num_springs(self) -> int:
        """S, the number of springs."""
        return self.springs.shape[0]

    @property
    def num_cells(self) -> int:
        """C, the number of hexahedral cells."""
        return self.cells.shape[0]

    @property
    def num_hinges(self) -> int:
        """H, the number of rod hinges (bending elements)."""
        return self.rod_hinges.shape[0]

    @property
    def num_dihedrals(self) -> int:
        """D, the number of dihedral elements (a rope's twist elements)."""
        return self.dihedral_elements.shape[0]

    @property
    def num_components(self) -> int:
        """K, the number of components (bodies of the scene)."""
        return int(self.components.max()) + 1

    @property
    def num_actuators(self) -> int:
        """A, the number of muscles (actuators)."""
        return int(self.cell_actuators.max(initial=-1)) + 1

    def count_springs(self, spring_type: SpringType) -> int:
        """Number of springs of one type."""
        return int(np.count_nonzero(self.spring_types == spring_type))

    def top_particles(self) -> np.ndarray:
        """Indices of the particles at the body's highest rest height (its top layer)."""
        heights = self.positions[:, 1]
        return np.flatnonzero(np.isclose(heights, heights.max()))

    def _with(self, **changes) -> "Body":
        fields = dict(positions=self.positions, springs=self.springs,
                      spring_types=self.spring_types, cells=self.cells, faces=self.faces,
                      particle_masses=self.particle_masses, pinned=self.pinned,
                      cell_actuators=self.cell_actuators, components=self.components,
                      rod_hinges=self.rod_hinges, rod_hinge_stiffness=self.rod_hinge_stiffness,
                      dihedral_elements=self.dihedral_elements,
                      dihedral_stiffness=self.dihedral_stiffness, rod=self.rod,
                      surface_triangles=self.surface_triangles, sheet_faces=self.sheet_faces,
                      strands=self.strands, strain_limits=self.strain_limits)
        return Body(**{**fields, **changes})

    def translated(self, offset) -> "Body":
        """The same body with every rest position moved by `offset` (3,) in m."""
        return self._with(positions=self.positions + _point("offset", offset))

    def with_pinned(self, indices) -> "Body":
        """A copy with the particles `indices` (an index array or an (N,) bool mask) pinned,
        besides those pinned already."""
        pinned = self.pinned.copy()
        pinned[_particle_indices("indices", indices, self.num_particles)] = True
        return self._with(pinned=pinned)

    def with_strain_limits(self, limits) -> "Body":
        """A copy whose springs stretch by at most `limits` (relative elongation, one for
        every spring or (S,), inf for none; see `strain_limits`)."""
        limits = np.asarray(limits, dtype=np.float64)
        return self._with(strain_limits=np.full(self.num_springs, limits) if limits.ndim == 0
                          else limits)

    def with_particle_masses(self, particle_masses) -> "Body":
        """A copy with (N,) relative particle masses."""
        return self._with(particle_masses=particle_masses)

    def muscle_weights(self) -> np.ndarray:
        """(S, A) weight of each actuator in each spring's rest length: a spring of several
        actuated cells takes the mean of their actuations (each cell counts once)."""
        weights = np.zeros((self.num_springs, self.num_actuators))
        if self.num_actuators == 0:  # no muscles: no index of every spring to build
            return weights
        index = {tuple(pair): s for s, pair in enumerate(np.sort(self.springs, axis=1))}
        for cell, actuator in zip(self.cells, self.cell_actuators):
            if actuator < 0:
                continue
            for a, b in _CELL_SPRINGS:
                s = index.get(tuple(sorted((cell[a], cell[b]))))
                if s is not None:
                    weights[s, actuator] += 1.0
        counts = weights.sum(axis=1, keepdims=True)
        return np.divide(weights, counts, out=np.zeros_like(weights), where=counts > 0)

    @classmethod
    def from_voxels(cls, mask, cell_size: float = 1.0, origin=(0.0, 0.0, 0.0),
                    actuated=None) -> "Body":
        """A body made of the filled cells of a voxel grid; neighbouring cells share particles.

        mask: (X, Y, Z) bool, True where a cell is filled (axis 1 is up);
        cell_size: edge length of a cell in m; origin: (3,) position of the grid's min corner in m;
        actuated: None, or (X, Y, Z) bool, True for the filled cells that are muscles: one
        actuator per actuated cell, numbered in the order of np.argwhere(mask).
        Every cell contributes its 12 edges (REGULAR), 12 face diagonals (FACE) and 4 body
        diagonals (DIAGONAL); a spring shared by two cells exists once.
        """
        mask = voxel_mask("mask", mask)
        if actuated is not None:
            actuated = np.asarray(actuated)
            if (actuated.shape != mask.shape or actuated.dtype.kind not in "biuf"
                    or not np.isin(actuated, (0, 1)).all()):
                raise ValueError(f"actuated must be a bool array of the mask's shape "
                                 f"{mask.shape}, got {actuated.shape} of {actuated.dtype}")
            actuated = actuated.astype(bool)
            if (actuated & ~mask).any():
                raise ValueError("actuated must mark only filled cells of the mask")
        cell_size = check_range("cell_size", cell_size, *CELL_SIZE_RANGE, True, True)
        origin = _point("origin", origin)

        cell_index = np.argwhere(mask)  # (C, 3) lattice coordinates of the filled cells
        corner_lattice = cell_index[:, None, :] + _CORNER_OFFSETS[None]  # (C, 8, 3)
        lattice_shape = np.array(mask.shape) + 1
        corner_keys = np.ravel_multi_index(corner_lattice.reshape(-1, 3).T, lattice_shape)
        used, particle_of_key = np.unique(corner_keys, return_inverse=True)
        cells = particle_of_key.reshape(-1, 8)
        positions = origin + cell_size * np.stack(np.unravel_index(used, lattice_shape), axis=1)

        pairs = cells[:, _CELL_SPRINGS].reshape(-1, 2)
        pairs = np.sort(pairs, axis=1)
        types = np.tile(_CELL_SPRING_TYPES, len(cells))
        pairs, first = np.unique(pairs, axis=0, return_index=True)
        types = types[first]
        order = np.lexsort((pairs[:, 1], pairs[:, 0], types))

        faces = []
        filled = np.pad(mask, 1)
        for axis, side in _FACE_DIRECTIONS:
            step = np.zeros(3, dtype=np.int64)
            step[axis] = 1 if side else -1
            neighbour = cell_index + 1 + step
            outer = ~filled[tuple(neighbour.T)]
            corners = _cell_face_corners(axis, side)
            quads = cells[outer][:, corners]
            # Orient each quad outward: its normal must point along `step`.
            p = positions[quads]
            normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 1])
            flip = normal @ step < 0
            quads[flip] = quads[flip][:, ::-1]
            faces.append(quads)
        actuators = None
        if actuated is not None:
            muscles = actuated[tuple(cell_index.T)]
            actuators = np.where(muscles, np.cumsum(muscles) - 1, -1)
        return cls(positions, pairs[order], types[order], cells, np.concatenate(faces),
                   cell_actuators=actuators)

    @classmethod
    def cube(cls, size: float = 1.0, resolution: int = 1, origin=(0.0, 0.0, 0.0)) -> "Body":
        """A cube of edge `size` m made of resolution^3 cells; `origin` is its min corner."""
        n = check_integer("resolution", resolution, high=MAX_RESOLUTION)
        size = check_range("size", size, CELL_SIZE_RANGE[0] * n, CELL_SIZE_RANGE[1], True, True)
        return cls.from_voxels(np.ones((n, n, n), dtype=bool), size / n, origin)

    @classmethod
    def combine(cls, *bodies: "Body") -> "Body":
        """One scene of several bodies, each a component (or several, if it is a scene
        already): they keep their particles, springs, cells, masses, pins and muscles, and
        collide with each other. Bodies that overlap (a particle, or a cell's centre or the
        midpoint of one of its faces or edges, strictly inside a cell of another: two equal
        cubes in one place, or half into each other) raise ValueError: place them apart first
        (`translated`). Not caught: a shallow overlap of turned bodies that holds none of
        those points (an edge of one cutting a little into a face of the other), and a body
        that starts across a sheet (a cloth's `sheet_faces`), which stays across it. Rod
        hinges and dihedral elements are kept; the scene's `rod` is None (each rope's Rod
        stays with its own Body)."""
        if not bodies or not all(isinstance(b, Body) for b in bodies):
            raise ValueError("combine takes one or more msenv.physics.Body")
        offsets = np.cumsum([0] + [b.num_particles for b in bodies])
        actuator_offsets = np.cumsum([0] + [b.num_actuators for b in bodies])
        component_offsets = np.cumsum([0] + [b.num_components for b in bodies])
        for i, first in enumerate(bodies):
            for second in bodies[i + 1:]:
                if _overlap(first, second) or _overlap(second, first):
                    raise ValueError("combine: the bodies overlap (a point of one lies inside a "
                                     "cell of another); move them apart with translated()")
        return cls(
            positions=np.concatenate([b.positions for b in bodies]),
            springs=np.concatenate([b.springs + o for b, o in zip(bodies, offsets)]),
            spring_types=np.concatenate([b.spring_types for b in bodies]),
            cells=np.concatenate([b.cells + o for b, o in zip(bodies, offsets)]),
            faces=np.concatenate([b.faces + o for b, o in zip(bodies, offsets)]),
            particle_masses=np.concatenate([b.particle_masses for b in bodies]),
            pinned=np.concatenate([b.pinned for b in bodies]),
            cell_actuators=np.concatenate([np.where(b.cell_actuators >= 0, b.cell_actuators + a, -1)
                                           for b, a in zip(bodies, actuator_offsets)]),
            components=np.concatenate([b.components + c for b, c in zip(bodies, component_offsets)]),
            rod_hinges=np.concatenate([b.rod_hinges + o for b, o in zip(bodies, offsets)]),
            rod_hinge_stiffness=np.concatenate([b.rod_hinge_stiffness for b in bodies]),
            dihedral_elements=np.concatenate([b.dihedral_elements + o
                                              for b, o in zip(bodies, offsets)]),
            dihedral_stiffness=np.concatenate([b.dihedral_stiffness for b in bodies]),
            surface_triangles=np.concatenate([b.surface_triangles + o
                                              for b, o in zip(bodies, offsets)]),
            sheet_faces=np.concatenate([b.sheet_faces + o for b, o in zip(bodies, offsets)]),
            strain_limits=np.concatenate([b.strain_limits for b in bodies]),
            strands=np.concatenate([b.strands + o for b, o in zip(bodies, offsets)]))

    @classmethod
    def attached_cubes(cls, count: int, size: float = 1.0, layout: str = "row",
                       origin=(0.0, 0.0, 0.0)) -> "Body":
        """`count` attached cubes of edge `size` m (the seed's wish: the user says how many):
        layout "row" along x, "tower" up y, or "slab", a near-square x-z slab filled row by
        row; `origin` is the min corner."""
        count = check_integer("count", count, high=MAX_ATTACHED)
        size = check_range("size", size, *CELL_SIZE_RANGE, True, True)
        if layout == "row":
            mask = np.ones((count, 1, 1), dtype=bool)
        elif layout == "tower":
            mask = np.ones((1, count, 1), dtype=bool)
        elif layout == "slab":
            side = int(np.ceil(np.sqrt(count)))
            mask = np.zeros((side, 1, -(-count // side)), dtype=bool)
            cells = np.argwhere(np.ones((side, -(-count // side)), dtype=bool))[:count]
            mask[cells[:, 0], 0, cells[:, 1]] = True
        else:
            raise ValueError(f"layout must be one of 'row', 'tower', 'slab', got {layout!r}")
        return cls.from_voxels(mask, size, origin)

    @classmethod
    def four_cubes(cls, size: float = 1.0, origin=(0.0, 0.0, 0.0)) -> "Body":
        """The seed's four attached cubes: a 2 x 1 x 2 slab of cubes of edge `size` m."""
        size = check_range("size", size, *CELL_SIZE_RANGE, True, True)
        return cls.from_voxels(np.ones((2, 1, 2), dtype=bool), size, origin)

    @classmethod
    def rope(cls, length: float = 1.0, segments: int = 50, origin=(0.0, 1.0, 0.0),
             direction=(1.0, 0.0, 0.0), *, radius: float | None = None,
             youngs_modulus: float | None = None, density: float | None = None,
             shear_modulus: float | None = None, stretch_stiffness: float | None = None,
             bending_stiffness: float | None = None,
             twisting_stiffness: float | None = None) -> "Body":
        """A rope, a hair or a rod of `length` m: segments + 1 particles in a straight line
        from `origin` along `direction`, joined by REGULAR springs (its stretch). No cells and
        no faces; its `strands` are the segments, drawn as a thick line. Pin an end with
        `with_pinned([0])`; clamp it with `with_pinned([0, 1])`.

        Its mechanics, for a solid round section of `radius` r (m), A = pi r^2,
        I = pi r^4 / 4, J = pi r^4 / 2: a Young's modulus E (`youngs_modulus`, Pa) gives the
        stretch stiffness E A (N) and the bending stiffness E I (N m^2), a shear modulus G
        (`shear_modulus`, Pa) the twisting stiffness G J (N m^2); or give them directly as
        `stretch_stiffness`, `bending_stiffness`, `twisting_stiffness` (then no radius is
        needed). A `density`
        (kg/m^3, with the radius) gives the particles the lumped masses of the rod: a
        segment's mass rho A l, half of it at each end particle. With a bending stiffness,
        every interior particle is a hinge (`rod_hinges`) resisting bending by discrete
        curvature (kernels/stages/bending.py); without one the rope is a chain. The springs
        take k_regular from PhysicsParams, as every body's do: `body.rod.params(...)` gives
        PhysicsParams with k_regular = E A / l and mass = rho A l (l = length / segments).

        With a twisting stiffness each segment e also gets a pair of ghost particles
        (`rod.ghosts[e]`, after the segments + 1 of `rod.centerline`) l / 2 off its midpoint
        on opposite sides, square to the rope (along direction x y, or x x for a vertical
        rope), held by REGULAR springs to the segment's ends and to each other: the tips of
        the segment's material frame's director (Umetani et al. 2014) and its opposite; the
        pair keeps the centre of mass on the axis (one ghost would let gravity twist a level
        rope). Each interior particle is then the axis of two twist elements
        (`dihedral_elements`: the first D / 2 from each first ghost to the next segment's
        second, then from each second to the next first, K = G J / (4 l) each,
        kernels/stages/dihedral.py): each ghost's turn about its segment is resisted, and the
        two together give G J / 2 tau^2 of twist over the Voronoi length. A segment's mass is then split: a
        quarter to each ghost and to each end, so that the rope's weight and translational
        inertia stay rho A l a segment; its twisting inertia is m l^2 / 8 against a solid
        section's m r^2 / 2 (twist waves run slower by l / (2 r); the static twist is
        exact).
        """
        length = check_range("length", length, *CELL_SIZE_RANGE, True, True)
        segments = check_integer("segments", segments, high=MAX_SEGMENTS)
        origin = _point("origin", origin)
        axis = _point("direction", direction)
        norm = np.linalg.norm(axis)
        if not norm > 0.0:
            raise ValueError("direction must be a non-zero vector, got (0, 0, 0)")
        if length / segments < CELL_SIZE_RANGE[0]:
            raise ValueError(f"length / segments must be at least {CELL_SIZE_RANGE[0]:g} m, got "
                             f"{length / segments:g}")
        rod = Rod.from_parameters(length, segments, radius, youngs_modulus, shear_modulus,
                                  density, stretch_stiffness, bending_stiffness,
                                  twisting_stiffness)
        unit = axis / norm
        positions = origin + np.linspace(0.0, length, segments + 1)[:, None] * unit
        springs = np.column_stack([np.arange(segments), np.arange(1, segments + 1)])
        masses = None
        if rod.density is not None:
            masses = np.ones(segments + 1)
            masses[[0, -1]] = 0.5
        hinges = np.zeros((0, 3), dtype=np.int64)
        if rod.bending_stiffness is not None:
            hinges = np.arange(segments - 1)[:, None] + np.arange(3)[None]
        hinge_stiffness = np.full(len(hinges), rod.hinge_stiffness or 0.0)
        elements = np.zeros((0, 6), dtype=np.int64)
        if rod.twisting_stiffness is not None:
            across = np.cross(unit, (0.0, 1.0, 0.0))
            if np.linalg.norm(across) < 0.1:  # a vertical rope
                across = np.cross(unit, (1.0, 0.0, 0.0))
            across /= np.linalg.norm(across)
            tip, opposite = rod.ghosts.T
            midpoints = 0.5 * (positions[:-1] + positions[1:])
            offset = 0.5 * rod.segment_length * across
            positions = np.concatenate([positions, midpoints + offset, midpoints - offset])
            first, second = np.arange(segments), np.arange(1, segments + 1)
            springs = np.concatenate([springs] + [np.column_stack([ghost, end])
                                                  for ghost in (tip, opposite)
                                                  for end in (first, second)]
                                     + [np.column_stack([tip, opposite])])
            masses = np.full(3 * segments + 1, 0.25)
            masses[1:segments] = 0.5
            inner = np.arange(1, segments)
            elements = np.concatenate([np.column_stack([before[inner - 1], inner - 1, inner,
                                                        inner, inner + 1, after[inner]])
                                       for before, after in ((tip, opposite), (opposite, tip))])
        return cls(positions, springs, np.full(len(springs), SpringType.REGULAR),
                   particle_masses=masses, strands=springs[:segments], rod_hinges=hinges,
                   rod_hinge_stiffness=hinge_stiffness, dihedral_elements=elements,
                   dihedral_stiffness=np.full(len(elements), rod.twist_stiffness or 0.0),
                   rod=rod)

    @classmethod
    def cloth(cls, width: float = 1.0, depth: float = 1.0, nx: int = 10, nz: int = 10,
              origin=(0.0, 0.0, 0.0), *, bending_stiffness: float | None = None,
              strain_limit: float | None = None) -> "Body":
        """A cloth of `width` (along x) by `depth` (along z) m, lying flat at the height of
        `origin` (its min corner): a grid of nx x nz cells, (nx + 1) (nz + 1) particles,
        particle (i, j) at origin + (i width / nx, 0, j depth / nz) numbered i (nz + 1) + j.

        Stretch springs (REGULAR, k_regular) along the grid lines and shear springs (FACE,
        k_face) along both diagonals of every cell (Provot 1995). For square cells of a
        large sheet they give the membrane a stretch modulus Y = k_s + k_s k_d / (k_s + k_d)
        in N/m (force per width over strain) and a Poisson ratio k_d / (k_s + k_d) (k_s =
        k_regular, k_d = k_face). Particles carry the lumped masses of a uniform sheet: 1
        inside, 1/2 on an edge, 1/4 at a corner, so that mass is the areal density times the
        cell area. No cells and no outer faces (the cloth is not a volume): its cells are
        `sheet_faces`, which the particles of other bodies' volumes in a scene meet from
        either side, as its particles meet their faces (ropes and other cloths pass through
        it); its `surface_triangles`, two per cell, are what the renderer draws.

        A `bending_stiffness` D (N m, a plate's E t^3 / 12 (1 - nu^2)) adds fold elements
        (`dihedral_elements`, kernels/stages/dihedral.py) across every interior grid line:
        the two triangles beside it, the cells split along one diagonal, and again along the
        other, each K = D hz / (4 hx) across a line along z and D hx / (4 hz) across one
        along x (hx, hz the cell edges). One triangulation alone would couple bending and
        twist (its energy (D / 2) ((k_xx + k_xz)^2 + (k_zz + k_xz)^2) per area has a free
        crease along its diagonals); the two together give a plate of Poisson ratio 0,
        (D / 2) (k_xx^2 + k_zz^2 + 2 k_xz^2) per area, exactly under uniform curvature, so
        that a strip bends as a rod of E I = D times its width.

        A `strain_limit` (in (0, 10], Provot's 0.1 say) limits every spring's elongation to
        that fraction of its rest length (`strain_limits`): a soft lattice or a large time
        step no longer stretches the cloth like rubber where the load concentrates (at held
        corners).
        """
        width = check_range("width", width, *CELL_SIZE_RANGE, True, True)
        depth = check_range("depth", depth, *CELL_SIZE_RANGE, True, True)
        nx = check_integer("nx", nx, high=MAX_CLOTH_CELLS)
        nz = check_integer("nz", nz, high=MAX_CLOTH_CELLS)
        origin = _point("origin", origin)
        hx, hz = width / nx, depth / nz
        if min(hx, hz) < CELL_SIZE_RANGE[0]:
            raise ValueError(f"width / nx and depth / nz must be at least "
                             f"{CELL_SIZE_RANGE[0]:g} m, got {hx:g} and {hz:g}")
        if bending_stiffness is not None:
            bending_stiffness = check_range("bending_stiffness", bending_stiffness,
                                            *ROD_STIFFNESS_RANGE, True, True)
        if strain_limit is not None:
            strain_limit = check_range("strain_limit", strain_limit, 0.0, 10.0, False, True)
        i, j = np.meshgrid(np.arange(nx + 1), np.arange(nz + 1), indexing="ij")
        positions = origin + np.stack([i * hx, np.zeros_like(i, dtype=float), j * hz],
                                      axis=-1).reshape(-1, 3)
        p = np.arange((nx + 1) * (nz + 1)).reshape(nx + 1, nz + 1)
        lines = np.concatenate([np.column_stack([p[:-1, :].ravel(), p[1:, :].ravel()]),
                                np.column_stack([p[:, :-1].ravel(), p[:, 1:].ravel()])])
        diagonals = np.concatenate([np.column_stack([p[:-1, :-1].ravel(), p[1:, 1:].ravel()]),
                                    np.column_stack([p[1:, :-1].ravel(), p[:-1, 1:].ravel()])])
        springs = np.concatenate([lines, diagonals])
        types = np.concatenate([np.full(len(lines), SpringType.REGULAR),
                                np.full(len(diagonals), SpringType.FACE)])
        weight_x = np.where((np.arange(nx + 1) == 0) | (np.arange(nx + 1) == nx), 0.5, 1.0)
        weight_z = np.where((np.arange(nz + 1) == 0) | (np.arange(nz + 1) == nz), 0.5, 1.0)
        masses = np.outer(weight_x, weight_z).ravel()
        elements = np.zeros((0, 6), dtype=np.int64)
        stiffness = np.zeros(0)
        if bending_stiffness is not None:
            # Across the line along z at x_i (1 <= i < nx), between z_j and z_j+1 (ends a, b):
            # the opposite corners of the cells before and after, split along (i, j)-(i + 1,
            # j + 1): (i - 1, j), (i + 1, j + 1); split along the other diagonal:
            # (i - 1, j + 1), (i + 1, j).
            a, b = p[1:-1, :-1].ravel(), p[1:-1, 1:].ravel()
            along_z = [np.column_stack([p[:-2, :-1].ravel(), a, a, b, b, p[2:, 1:].ravel()]),
                       np.column_stack([p[:-2, 1:].ravel(), a, a, b, b, p[2:, :-1].ravel()])]
            # Across the line along x at z_j (1 <= j < nz), between x_i and x_i+1: (i, j - 1),
            # (i + 1, j + 1); and (i + 1, j - 1), (i, j + 1).
            a, b = p[:-1, 1:-1].ravel(), p[1:, 1:-1].ravel()
            along_x = [np.column_stack([p[:-1, :-2].ravel(), a, a, b, b, p[1:, 2:].ravel()]),
                       np.column_stack([p[1:, :-2].ravel(), a, a, b, b, p[:-1, 2:].ravel()])]
            elements = np.concatenate(along_z + along_x)
            count_z, count_x = 2 * len(along_z[0]), 2 * len(along_x[0])
            stiffness = np.concatenate([np.full(count_z, bending_stiffness * hz / (4 * hx)),
                                        np.full(count_x, bending_stiffness * hx / (4 * hz))])
        # Each cell split along its (i, j)-(i + 1, j + 1) diagonal, both triangles wound alike.
        triangles = np.concatenate([
            np.column_stack([p[:-1, :-1].ravel(), p[1:, 1:].ravel(), p[1:, :-1].ravel()]),
            np.column_stack([p[:-1, :-1].ravel(), p[:-1, 1:].ravel(), p[1:, 1:].ravel()])])
        # The same cells as quads (i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1): contact splits
        # each along the same diagonal.
        quads = np.column_stack([p[:-1, :-1].ravel(), p[1:, :-1].ravel(), p[1:, 1:].ravel(),
                                 p[:-1, 1:].ravel()])
        return cls(positions, springs, types, particle_masses=masses,
                   dihedral_elements=elements, dihedral_stiffness=stiffness,
                   surface_triangles=triangles, sheet_faces=quads,
                   strain_limits=np.full(len(springs), strain_limit or np.inf))


@dataclass(frozen=True)
class Rod:
    """A rope's mechanics as `Body.rope` took them (SI units; None where not given).

    length: m; segments: the number of segments; radius: m; youngs_modulus, shear_modulus:
    Pa; density: kg/m^3; stretch_stiffness: E A in N; bending_stiffness: E I in N m^2;
    twisting_stiffness: G J in N m^2.
    """

    length: float
    segments: int
    radius: float | None = None
    youngs_modulus: float | None = None
    shear_modulus: float | None = None
    density: float | None = None
    stretch_stiffness: float | None = None
    bending_stiffness: float | None = None
    twisting_stiffness: float | None = None

    @classmethod
    def from_parameters(cls, length, segments, radius, youngs_modulus, shear_modulus, density,
                        stretch_stiffness, bending_stiffness, twisting_stiffness) -> "Rod":
        """The Rod of Body.rope's arguments, each checked (a ValueError names the culprit)."""
        if radius is None:
            for name, value in (("youngs_modulus", youngs_modulus),
                                ("shear_modulus", shear_modulus), ("density", density)):
                if value is not None:
                    raise ValueError(f"{name} needs a radius (the cross-section it acts on)")
        else:
            radius = check_range("radius", radius, *RADIUS_RANGE, True, True)
        if youngs_modulus is not None:
            youngs_modulus = check_range("youngs_modulus", youngs_modulus, *MODULUS_RANGE,
                                         True, True)
            for name, value in (("stretch_stiffness", stretch_stiffness),
                                ("bending_stiffness", bending_stiffness)):
                if value is not None:
                    raise ValueError(f"give youngs_modulus (with radius) or {name}, not both")
            area = np.pi * radius ** 2
            stretch_stiffness = _derived("stretch_stiffness", "E pi r^2",
                                         youngs_modulus * area, STRETCH_STIFFNESS_RANGE)
            bending_stiffness = _derived("bending_stiffness", "E pi r^4 / 4",
                                         youngs_modulus * area * radius ** 2 / 4,
                                         ROD_STIFFNESS_RANGE)
        else:
            if stretch_stiffness is not None:
                stretch_stiffness = check_range("stretch_stiffness", stretch_stiffness,
                                                *STRETCH_STIFFNESS_RANGE, True, True)
            if bending_stiffness is not None:
                bending_stiffness = check_range("bending_stiffness", bending_stiffness,
                                                *ROD_STIFFNESS_RANGE, True, True)
        if shear_modulus is not None:
            shear_modulus = check_range("shear_modulus", shear_modulus, *MODULUS_RANGE, True,
                                        True)
            if twisting_stiffness is not None:
                raise ValueError("give shear_modulus (with radius) or twisting_stiffness, not "
                                 "both")
            twisting_stiffness = _derived("twisting_stiffness", "G pi r^4 / 2",
                                          shear_modulus * np.pi * radius ** 4 / 2,
                                          ROD_STIFFNESS_RANGE)
        elif twisting_stiffness is not None:
            twisting_stiffness = check_range("twisting_stiffness", twisting_stiffness,
                                             *ROD_STIFFNESS_RANGE, True, True)
        if density is not None:
            density = check_range("density", density, *DENSITY_RANGE, True, True)
        return cls(length, segments, radius, youngs_modulus, shear_modulus, density,
                   stretch_stiffness, bending_stiffness, twisting_stiffness)

    @property
    def segment_length(self) -> float:
        """l = length / segments, in m."""
        return self.length / self.segments

    @property
    def spring_constant(self) -> float | None:
        """k_regular = E A / l of the stretch springs in N/m (None without E A)."""
        if self.stretch_stiffness is None:
            return None
        return self.stretch_stiffness / self.segment_length

    @property
    def segment_mass(self) -> float | None:
        """rho A l, the mass of one segment in kg (None without density): PhysicsParams'
        mass for the rope's relative particle masses (1 inside, 1/2 at the ends; with twist
        1/2, 1/4 at the ends, and 1/4 for each ghost)."""
        if self.density is None:
            return None
        return self.density * np.pi * self.radius ** 2 * self.segment_length

    @property
    def hinge_stiffness(self) -> float | None:
        """K = E I / (2 l) in N m, the bending constant of an interior hinge (None without
        E I)."""
        if self.bending_stiffness is None:
            return None
        return self.bending_stiffness / (2.0 * self.segment_length)

    @property
    def twist_stiffness(self) -> float | None:
        """K = G J / (4 l) in N m, the constant of each of an interior particle's two twist
        elements (None without G J)."""
        if self.twisting_stiffness is None:
            return None
        return self.twisting_stiffness / (4.0 * self.segment_length)

    @property
    def centerline(self) -> np.ndarray:
        """(segments + 1,) the rope's particles along its axis, from its origin."""
        return np.arange(self.segments + 1)

    @property
    def ghosts(self) -> np.ndarray:
        """(segments, 2) the ghost particles of each segment: the tip of its material frame's
        director and its opposite; (0, 2) without a twisting stiffness."""
        if self.twisting_stiffness is None:
            return np.zeros((0, 2), dtype=np.int64)
        n = self.segments
        return np.column_stack([np.arange(n + 1, 2 * n + 1), np.arange(2 * n + 1, 3 * n + 1)])

    def params(self, **changes) -> PhysicsParams:
        """PhysicsParams with k_regular = E A / l and mass = rho A l where this rod has them,
        then `changes` (any PhysicsParams field)."""
        values = {}
        if self.spring_constant is not None:
            values["k_regular"] = self.spring_constant
        if self.segment_mass is not None:
            values["mass"] = self.segment_mass
        return PhysicsParams(**{**values, **changes})


def _derived(name: str, formula: str, value: float, allowed: tuple[float, float]) -> float:
    """A stiffness derived from a modulus and a radius, or a ValueError naming it."""
    if not allowed[0] <= value <= allowed[1]:
        raise ValueError(f"{name} = {formula} = {value:g} must be in [{allowed[0]:g}, "
                         f"{allowed[1]:g}]: change youngs_modulus or radius")
    return float(value)


def _dihedrals(elements, stiffness, positions: np.ndarray, components: np.ndarray):
    """The (D, 6) dihedral elements and their (D,) constants, checked, or a ValueError."""
    elements = _index_array("dihedral_elements", elements, 6, positions.shape[0])
    array = np.asarray(stiffness)
    if array.dtype.kind not in "fiu" or array.reshape(-1).shape != (len(elements),):
        raise ValueError(f"dihedral_stiffness must be ({len(elements)},) real numbers, one per "
                         f"element, got {array.shape} of {array.dtype}")
    array = array.reshape(-1).astype(np.float64)
    if not ((array >= 0.0) & (array <= MAX_HINGE_STIFFNESS)).all():
        raise ValueError(f"dihedral_stiffness must be in [0, {MAX_HINGE_STIFFNESS:g}] N m")
    if len(elements):
        p1, p4 = positions[elements[:, 0]], positions[elements[:, 5]]
        p2 = 0.5 * (positions[elements[:, 1]] + positions[elements[:, 2]])
        p3 = 0.5 * (positions[elements[:, 3]] + positions[elements[:, 4]])
        g = p2 - p3
        a, b = np.cross(p1 - p2, g), np.cross(p3 - p4, g)
        scale = np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)
        if not (scale > 0).all():
            raise ValueError("dihedral_elements must span two planes at rest (no three of "
                             "their points in a line)")
        sine = np.einsum("dj,dj->d", np.cross(b, a), g) / np.linalg.norm(g, axis=1)
        if (np.abs(np.arctan2(sine, np.einsum("dj,dj->d", a, b))) > 1e-9).any():
            raise ValueError("dihedral_elements must be flat at rest, their outer points on "
                             "opposite sides of the axis (fold 0)")
        if (components[elements] != components[elements[:, :1]]).any():
            raise ValueError("dihedral_elements must join particles of one component")
    return elements, array


def _rod_hinges(hinges, stiffness, positions: np.ndarray, components: np.ndarray):
    """The (H, 3) rod hinges and their (H,) bending constants, checked, or a ValueError."""
    n = positions.shape[0]
    hinges = _index_array("rod_hinges", hinges, 3, n)
    array = np.asarray(stiffness)
    if array.dtype.kind not in "fiu" or array.reshape(-1).shape != (len(hinges),):
        raise ValueError(f"rod_hinge_stiffness must be ({len(hinges)},) real numbers, one per "
                         f"hinge, got {array.shape} of {array.dtype}")
    array = array.reshape(-1).astype(np.float64)
    if not ((array >= 0.0) & (array <= MAX_HINGE_STIFFNESS)).all():
        raise ValueError(f"rod_hinge_stiffness must be in [0, {MAX_HINGE_STIFFNESS:g}] N m")
    if len(hinges):
        a = positions[hinges[:, 1]] - positions[hinges[:, 0]]
        b = positions[hinges[:, 2]] - positions[hinges[:, 1]]
        la, lb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
        if not ((la > 0) & (lb > 0)).all():
            raise ValueError("rod_hinges must join particles at different positions")
        bent = np.linalg.norm(np.cross(a, b), axis=1) > 1e-9 * la * lb
        if (bent | (np.einsum("hj,hj->h", a, b) <= 0)).any():
            raise ValueError("rod_hinges must be straight at rest (the bending law has no rest "
                             "curvature)")
        if (components[hinges] != components[hinges[:, :1]]).any():
            raise ValueError("rod_hinges must join particles of one component")
    return hinges, array


def _samples(body: Body) -> np.ndarray:
    """(M, 3) points of `body` at rest that another body must not hold: its particles and, in
    each cell, the midpoints of its edges and faces and its centre (trilinearly, from its
    corners). Two equal cells shifted by less than an edge along each axis have one of these
    strictly inside the other (along each axis 0, 1/2 or 1 of the way across lies inside), so
    that a cube placed on another, or half into it, is caught, not only a corner inside."""
    if body.num_cells == 0:
        return body.positions
    steps = np.array([0.0, 0.5, 1.0])
    u, v, w = (a.ravel() for a in np.meshgrid(steps, steps, steps, indexing="ij"))
    bits = np.arange(8)
    # weights[k, c]: the trilinear weight of corner c (offset (c & 1, c >> 1 & 1, c >> 2 & 1))
    weights = (np.where(bits & 1, u[:, None], 1.0 - u[:, None])
               * np.where(bits >> 1 & 1, v[:, None], 1.0 - v[:, None])
               * np.where(bits >> 2 & 1, w[:, None], 1.0 - w[:, None]))
    # Centres first, then faces' and edges' midpoints, corners last: an overlap is found
    # sooner (_overlap stops at the first point inside).
    order = np.argsort(-((u == 0.5).astype(int) + (v == 0.5) + (w == 0.5)), kind="stable")
    points = np.einsum("kc,ncj->knj", weights[order], body.positions[body.cells])
    return np.concatenate([points.reshape(-1, 3), body.positions])


def _overlap(body: Body, other: Body) -> bool:
    """Whether a point of `body` (_samples) lies strictly inside a cell of `other` at rest: on
    the inner side of all six of its face planes (rest cells are convex hexahedra)."""
    if other.num_cells == 0:
        return False
    corners = other.positions[other.cells]  # (C, 8, 3)
    points = _samples(body)
    low, high = corners.min(axis=(0, 1)), corners.max(axis=(0, 1))
    points = points[((points > low) & (points < high)).all(axis=1)]  # the rest cannot be inside
    scale = np.linalg.norm(corners[:, 7] - corners[:, 0], axis=1)  # (C,) cell diagonals
    planes = []
    for axis, side in _FACE_DIRECTIONS:
        quad = corners[:, _cell_face_corners(axis, side)]  # (C, 4, 3)
        normal = np.cross(quad[:, 1] - quad[:, 0], quad[:, 2] - quad[:, 1])
        outward = np.sign(np.einsum("cj,cj->c", normal, quad.mean(axis=1) - corners.mean(axis=1)))
        normal *= (outward / np.linalg.norm(normal, axis=1))[:, None]
        planes.append((quad[:, 0], normal))
    step = max(1, 4_000_000 // len(corners))  # points per pass: a few million pairs at most
    for start in range(0, len(points), step):
        chunk = points[start:start + step]
        inside = np.ones((len(chunk), len(corners)), dtype=bool)
        for origin, normal in planes:
            height = np.einsum("pcj,cj->pc", chunk[:, None] - origin[None], normal)
            inside &= height < -1e-9 * scale[None]
        if inside.any():
            return True
    return False


def voxel_mask(name: str, mask) -> np.ndarray:
    """`mask` as a (X, Y, Z) bool array with at least one True cell, or a ValueError naming it."""
    array = np.asarray(mask)
    if array.ndim != 3 or array.dtype.kind not in "biuf":
        raise ValueError(f"{name} must be a 3-D (X, Y, Z) array of bools, got shape "
                         f"{array.shape} of {array.dtype}")
    if array.dtype.kind != "b" and not np.isin(array, (0, 1)).all():
        raise ValueError(f"{name} must hold only 0/1 or bools")
    array = array.astype(bool)
    if not array.any():
        raise ValueError(f"{name} must have at least one filled cell")
    if max(array.shape) > 4 * MAX_RESOLUTION:
        raise ValueError(f"{name} must have at most {4 * MAX_RESOLUTION} cells along each axis, "
                         f"got shape {array.shape}")
    return array


def _point(name: str, value) -> np.ndarray:
    """`value` as a finite (3,) point within POSITION_LIMIT, or a ValueError naming it."""
    try:
        point = np.array([float(check_range(name, c, -POSITION_LIMIT, POSITION_LIMIT, True, True))
                          for c in np.asarray(value, dtype=object).reshape(-1)])
    except ValueError as error:
        raise ValueError(f"{name} must be three real numbers within +-{POSITION_LIMIT:g} m: "
                         f"{error}") from None
    if point.shape != (3,):
        raise ValueError(f"{name} must be three real numbers (x, y, z), got {value!r}")
    return point


def _per_particle(name: str, value, n: int) -> np.ndarray:
    """`value` as an (N,) float array (ones when None), or a ValueError naming it."""
    if value is None:
        return np.ones(n)
    array = np.asarray(value)
    if array.shape != (n,) or array.dtype.kind not in "fiu":
        raise ValueError(f"{name} must be ({n},) real numbers, got {array.shape} of "
                         f"{array.dtype}")
    return array.astype(np.float64)


def _particle_indices(name: str, indices, n: int) -> np.ndarray:
    """Particle indices from an index array or an (N,) bool mask, or a ValueError naming it."""
    array = np.asarray(indices)
    if array.dtype == np.bool_:
        if array.shape != (n,):
            raise ValueError(f"{name} as a mask must have shape ({n},), got {array.shape}")
        return np.flatnonzero(array)
    array = array.reshape(-1)
    if array.size and (array.dtype.kind not in "iu" or array.min() < 0 or array.max() >= n):
        raise ValueError(f"{name} must be particle indices in [0, {n - 1}], got {indices!r}")
    return array.astype(np.int64)


def _strain_limits(value, num_springs: int) -> np.ndarray:
    """Body.strain_limits checked: (S,) floats in (0, inf], inf where value is None."""
    if value is None:
        return np.full(num_springs, np.inf)
    limits = np.array(value, dtype=np.float64)
    if limits.shape != (num_springs,):
        raise ValueError(f"strain_limits must have shape ({num_springs},), one per spring, got "
                         f"{limits.shape}")
    if not (limits > 0).all():  # NaN fails too
        raise ValueError("strain_limits must be relative elongations in (0, inf] (inf: no "
                         "limit)")
    return limits


def _index_array(name: str, value, width: int, num_particles: int) -> np.ndarray:
    """Validate an integer (M, width) array of particle indices."""
    array = np.array(value, dtype=np.int64)
    if array.size == 0:
        return np.zeros((0, width), dtype=np.int64)
    if array.ndim != 2 or array.shape[1] != width:
        raise ValueError(f"{name} must have shape (M, {width}), got {array.shape}")
    if array.min() < 0 or array.max() >= num_particles:
        raise ValueError(f"{name} must hold particle indices in [0, {num_particles - 1}]")
    return array
