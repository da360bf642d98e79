"""The batched Simulator: B copies of one body, stepped together by one compiled call."""

from __future__ import annotations

import heapq
import itertools

import numba
import numpy as np

from msenv.physics import kernels, precompile
from msenv.physics.body import POSITION_LIMIT, Body, cell_volumes
from msenv.physics.kernels.layout import W_FORCE
from msenv.physics.kernels.stages.contact import NUM_FUNCTIONS, SHEET, contact_signatures
from msenv.physics.kernels.stages.contact import buffer_rows as contact_buffer_rows
from msenv.physics.kernels.stages.contact import scene_trees as contact_trees
from msenv.physics.kernels.stages.muscles import rest_lengths_now, set_actuation
from msenv.physics.kernels.stages.strain_limit import STRAIN_LIMITED
from msenv.physics.params import RANGES, PhysicsParams, check_integer, check_range

__all__ = ["Simulator", "MAX_BODIES", "MAX_SUBSTEPS", "STATE_LIMIT"]

MAX_BODIES = 10_000_000
"""largest batch B of one Simulator"""
MAX_SUBSTEPS = 1_000_000
"""most substeps of one `step` call: one call cannot be interrupted, so it is kept to seconds"""
STATE_LIMIT = POSITION_LIMIT
"""largest |coordinate| of an assigned position (m) or velocity (m/s)"""

# Bodies per compiled chunk: long inner loops amortize each spring loop's setup (its run-time
# overlap checks between rows of one array), yet a small body's chunk stays in the core's L2
# over all substeps: 256 cubes of 8 particles measured best at B = 4096 on two threads. Larger
# bodies overflow L2 at any useful chunk, and there the loops' length wins: a chunk of at
# least _CHUNK_MIN bodies, unless a state array of _CHUNK_MIN of them would exceed
# _CHUNK_L3_FLOATS (1 MiB: with the chunk's other arrays, on both cores, more than the shared
# L3 serves well), or the bodies collide: the contact stage tests a pair of parts once for a
# chunk, and evaluates it in every env of the chunk where it touches in one, so a longer chunk
# of envs that have drifted apart evaluates more pairs that touch in few of them. Those get
# _CHUNK_LARGE_MIN. (The measurements behind each size are in the git log and README.)
_CHUNK_FLOATS = 6144
_CHUNK_MIN = 128
_CHUNK_L3_FLOATS = 1 << 17
_CHUNK_LARGE_MIN = 64
# Below this many bodies one thread is faster than waking the pool.
_PARALLEL_MIN_BODIES = 256


def _chunk_bounds(num_bodies: int, chunk: int, threads: int) -> np.ndarray:
    """(C + 1,) int64 chunk boundaries for chunks of at most about `chunk` bodies; threaded,
    as many chunks for each thread, of nearly equal sizes, starting at multiples of 8. prange
    gives each thread an equal run of chunks, so with equal chunks and a short last one
    (9 of 112 bodies and one of 16 for 1,024 jumpers) one thread stepped a fifth more bodies
    than the other."""
    if threads == 1:  # one after the other: the last chunk's size does not matter
        return np.unique(np.append(np.arange(0, num_bodies, chunk), num_bodies)).astype(np.int64)
    per_thread = -(-num_bodies // threads)
    count = threads * -(-per_thread // chunk)
    bounds = np.rint(np.linspace(0.0, num_bodies, count + 1) / 8.0).astype(np.int64) * 8
    bounds[-1] = num_bodies
    return np.unique(np.minimum(bounds, num_bodies))


def _local_order(items: np.ndarray) -> np.ndarray:
    """A permutation of `items` ((S, k) particle numbers: springs or fold elements) that
    visits them in order of their highest particle, as far as it can while keeping each
    particle's items in their given order: the forces on a particle are then summed in the
    same order, bit for bit, while a pass over the items sweeps the particles once. A cloth
    lists its springs (and folds) family by family, each family sweeping the whole sheet:
    with a chunk's state beyond the core's L2, every sweep would stream it again from L3.

    Kahn's topological sort of the chains of each particle's items, the ready item with the
    lowest (highest particle, lowest particle, number) first."""
    count = len(items)
    successors: list[list[int]] = [[] for _ in range(count)]
    waiting = [0] * count
    last: dict[int, int] = {}
    for s in range(count):
        for q in set(items[s].tolist()):
            if q in last:
                successors[last[q]].append(s)
                waiting[s] += 1
            last[q] = s
    keys = [(int(hi), int(lo), s) for s, (hi, lo) in
            enumerate(zip(items.max(axis=1), items.min(axis=1)))]
    ready = [keys[s] for s in range(count) if waiting[s] == 0]
    heapq.heapify(ready)
    order = []
    while ready:
        s = heapq.heappop(ready)[2]
        order.append(s)
        for t in successors[s]:
            waiting[t] -= 1
            if waiting[t] == 0:
                heapq.heappush(ready, keys[t])
    return np.array(order, dtype=np.int64)


_PLACEMENT_STEP = 448
"""bytes between the page offsets of successive arrays of a Simulator: 7 cache lines, so that
64 arrays get 64 different offsets"""


def _placed(shape: tuple, fill, dtype, slot: int) -> np.ndarray:
    """np.full(shape, fill, dtype), its data starting slot * _PLACEMENT_STEP bytes (mod 4 KiB)
    past a 4 KiB boundary.

    The kernels stream the same rows of several arrays at once (a particle's x, v and f).
    Arrays this large come from mmap, page-aligned, so all of a Simulator's would start at one
    offset in a page, and a load from one array then waits on a recent store to another at the
    same low 12 address bits (4K aliasing): the first Simulator of a process stepped much
    slower than a later one whose arrays the heap happened to scatter."""
    dtype = np.dtype(dtype)
    count = int(np.prod(shape))
    raw = np.empty(count + 4096 // dtype.itemsize, dtype)
    start = (slot * _PLACEMENT_STEP - raw.ctypes.data) % 4096 // dtype.itemsize
    array = raw[start:start + count].reshape(shape)
    array.fill(fill)
    return array


def _padded(num_bodies: int) -> int:
    """Row length of the storage for `num_bodies` bodies: past 64, a multiple of 8 plus 8."""
    return num_bodies if num_bodies < 64 else -(-num_bodies // 8) * 8 + 8


class Simulator:
    """B bodies of one topology with per-body spring constants and mass, stepped at once.

    Arguments:
        body: the `Body` every copy is made of.
        params: `PhysicsParams`; the defaults when None.
        num_envs: B, the number of bodies, in [1, inf).

    State is `x`, `v`: (B, N, 3) positions in m and velocities in m/s (float64, assignable;
    they are views of the simulator's own storage). A body whose state turns non-finite, whose
    springs stretch past `params.max_stretch`, or whose particles move farther than
    `params.max_substep_travel` times the shortest rest length in one substep (the time step no
    longer resolves it) is flagged in `unstable` and put back to its state at the start of the
    step, frozen there until `reset`; the other bodies go on unharmed.
    """

    def __init__(self, body: Body, params: PhysicsParams | None = None, num_envs: int = 1):
        if not isinstance(body, Body):
            raise ValueError(f"body must be a msenv.physics.Body, got {type(body).__name__}")
        params = PhysicsParams() if params is None else params
        if not isinstance(params, PhysicsParams):
            raise ValueError(f"params must be a PhysicsParams, got {type(params).__name__}")
        self.body = body
        self.num_envs = check_integer("num_envs", num_envs, high=MAX_BODIES)
        self._allocate()
        self.stiffness_version = 0
        """counts the calls that set spring constants: a cache of anything derived from them
        is current while this is unchanged"""
        self._ext_is_zero = True
        self._last_substeps = 1
        self._set_params(params)
        self.set_mass(params.mass)
        self.set_stiffness(*params.stiffness)
        self.reset()
        precompile.begin(self)  # a helper compiles the kernel meanwhile, where none is cached

    def _allocate(self) -> None:
        """Storage, scratch buffers, chunks and the kernel's argument tuples for num_envs bodies."""
        body, b = self.body, self.num_envs
        n, s = body.num_particles, body.num_springs
        self._springs = np.ascontiguousarray(body.springs, dtype=np.int64)
        self._types = np.ascontiguousarray(body.spring_types, dtype=np.int64)
        self._rest = np.ascontiguousarray(body.rest_lengths)
        # The kernel takes the passive springs first, then the actuated ones (muscles), whose
        # rest lengths are per body: `_order` maps its spring numbers to the body's.
        weights = body.muscle_weights()
        actuated = weights.any(axis=1)
        passive = np.flatnonzero(~actuated)
        passive = passive[_local_order(self._springs[passive])]
        self._order = np.concatenate([passive, np.flatnonzero(actuated)])  # muscles last
        self._muscle_springs = np.flatnonzero(actuated)
        self._muscle_weights = np.ascontiguousarray(weights[actuated])  # (S_a, A)
        self._muscle_rest0 = np.ascontiguousarray(self._rest[actuated])
        passive_rest = self._rest[passive]
        self._free = (~body.pinned).astype(np.float64)
        self._particle_scale = body.particle_masses
        # Contact: the outer faces as outward triangles and the particles, component by
        # component (Body.faces keep (p1 - p0) x (p2 - p1) outward: both halves of a quad do),
        # then the sheets' quads, two-sided. Each quad's two triangles; the 4th column marks
        # the second half (+1) and a sheet's (+2) (see contact.py).
        faces = np.concatenate([body.faces, body.sheet_faces])
        kind = np.repeat([0, SHEET], [len(body.faces), len(body.sheet_faces)])
        first_half = np.column_stack([faces[:, [0, 1, 2]], kind])
        second_half = np.column_stack([faces[:, [0, 2, 3]], kind + 1])
        triangles = np.concatenate([first_half, second_half]).astype(np.int64)
        owner = body.components[triangles[:, 0]]
        order = np.argsort(owner, kind="stable")
        self._triangles = np.ascontiguousarray(triangles[order])
        count = body.num_components
        self._triangle_start = np.searchsorted(owner[order], np.arange(count + 1)).astype(np.int64)
        # The edges of the volumes only: a sheet's short grid edges, meeting a body's edges,
        # switched on and off at their ends and kept a cloth draped over a cube jittering.
        quad_edges = np.sort(body.faces[:, [0, 1, 1, 2, 2, 3, 3, 0]].reshape(-1, 2), axis=1)
        edges = np.unique(quad_edges, axis=0) if len(quad_edges) else np.zeros((0, 2), np.int64)
        edge_owner = body.components[edges[:, 0]]
        edge_order = np.argsort(edge_owner, kind="stable")
        self._edges = np.ascontiguousarray(edges[edge_order], dtype=np.int64)
        self._edge_start = np.searchsorted(edge_owner[edge_order],
                                           np.arange(count + 1)).astype(np.int64)
        # Each component's triangles and edges in the order of their bounding-box trees.
        members = np.argsort(body.components, kind="stable").astype(np.int64)
        self._member_start = np.searchsorted(body.components[members],
                                             np.arange(count + 1)).astype(np.int64)
        orders, self._nodes, self._node_start = contact_trees(
            body.positions, self._triangles, self._triangle_start, self._edges, self._edge_start,
            members, self._member_start)
        self._triangles = np.ascontiguousarray(self._triangles[orders[0]])
        self._edges = np.ascontiguousarray(self._edges[orders[1]])
        self._members = np.ascontiguousarray(members[orders[2]])
        edges = self._rest[body.spring_types == 0]
        shortest_edge = edges.min() if edges.size else self._rest.min(initial=1.0)
        self._contact_band = 0.5 * shortest_edge  # see kernels/stages/contact.py
        self._contact_margin = 0.05 * shortest_edge
        # Storage is (R, P) for P >= B bodies: rows padded so that successive rows do not lie
        # a multiple of 4 KiB apart (that maps the spring loop's two dozen row streams onto
        # the same L1 cache sets). The kernels take the storage flat with P as the row
        # stride; the (.., B) views below are the bodies.
        p = self._stride = _padded(b)
        slots = itertools.count()  # each array its own offset in a 4 KiB page (_placed)

        def storage(*rows, fill=0.0, dtype=np.float64):
            store = _placed(rows + (p,), fill, dtype, next(slots))
            return store, store[..., :b]

        def zeros(*shape):
            return _placed(shape, 0.0, np.float64, next(slots))

        self._store_x, self._x = storage(n, 3)
        self._store_v, self._v = storage(n, 3)
        self._store_ext, self._ext = storage(n, 3)
        self._store_mass, self._mass = storage(n, fill=1.0)  # (N, P): kg of each particle
        self._store_inv_mass, self._inv_mass = storage(n)  # 1/kg, 0 for a pinned particle
        self._store_k, self._k = storage(3)
        a_s = self._muscle_springs.size
        self._store_muscle_rest, self._muscle_rest = storage(a_s)  # (A_s, P) m
        self._store_muscle_inv_rest, self._muscle_inv_rest = storage(a_s)
        self._base_mass = np.ones((b, n))  # what set_mass set, before the relative masses
        self._actuation = np.zeros((body.num_actuators, b))  # (A, B): the kernel's order
        self._muscle_entry = None
        self._muscles_stale = False  # set_actuation or reset since the rest lengths were set
        self._flat_muscle_rest = self._store_muscle_rest.reshape(-1)
        self._flat_muscle_inv_rest = self._store_muscle_inv_rest.reshape(-1)
        self._store_contact, self._contact = storage(kernels.NUM_CONTACT)
        self._store_unstable, self._unstable = storage(fill=False, dtype=np.bool_)
        self._store_time, self._time = storage()
        # Users read the state through these read-only views and write it through the
        # validated setters (x, v, reset), so that nothing non-finite reaches the kernel.
        self._x_view = self._x.transpose(2, 0, 1)
        self._v_view = self._v.transpose(2, 0, 1)
        self._x_view.flags.writeable = self._v_view.flags.writeable = False
        self._work = zeros(kernels.NUM_WORK, n * 3 * p)
        self._spr = zeros(4 * s * p)
        self._scratch = zeros(kernels.NUM_SCRATCH * p)
        alone = count == 1  # one component: no contact stage (its buffer, below)
        fits = _CHUNK_MIN * 3 * n <= _CHUNK_L3_FLOATS
        least = _CHUNK_MIN if alone and fits else _CHUNK_LARGE_MIN
        chunk = max(least, min(512, _CHUNK_FLOATS // (3 * n)) // 8 * 8)
        self._parallel = parallel = b >= _PARALLEL_MIN_BODIES
        self._single = b == 1
        # Threaded, at least 8 chunks: numba's prange ran 2 chunks no faster than one thread,
        # and 8 smaller chunks beat 4 larger ones at B = 1024 (16 were no better).
        if parallel:
            chunk = min(chunk, max(8, -(-b // (8 * 8)) * 8))
        self._chunks = _chunk_bounds(b, chunk, numba.get_num_threads() if parallel else 1)
        self._bounds = [(int(c0), int(c1)) for c0, c1 in zip(self._chunks[:-1], self._chunks[1:])]
        self._relative_state = (kernels.relative_state_parallel if parallel
                                else kernels.relative_state)
        self._prm = np.zeros(kernels.NUM_PRM)
        # The kernel takes the (R, B) arrays flat; these reshapes are views, made once.
        self._entry = None
        self._flat_x, self._flat_v = self._store_x.reshape(-1), self._store_v.reshape(-1)
        self._all_particles = np.arange(n, dtype=np.int64)
        state = (self._flat_x, self._flat_v, self._store_ext.reshape(-1))
        # The muscles' rest lengths (3, 4) are set by the kernel from their actuation (5),
        # weights (6) and lengths at rest (7) at the start of each call.
        bodies = (self._store_mass.reshape(-1), self._store_inv_mass.reshape(-1),
                  self._store_k.reshape(-1), self._store_muscle_rest.reshape(-1),
                  self._store_muscle_inv_rest.reshape(-1), self._actuation,
                  self._muscle_weights, self._muscle_rest0)
        # A body with rod hinges gets their (H,) bending constants; one without, a 2-D empty
        # array, by whose type its kernels leave the bending stage out (stages/bending.py).
        # Copies (np.array), never the body's read-only arrays: numba types an array's
        # writeability, and a body unpickled or deep-copied has writeable ones, which would
        # compile the kernels again (and miss the cache a precompile helper filled).
        self._hinges = np.array(body.rod_hinges, dtype=np.int64)
        hinge_stiffness = (np.array(body.rod_hinge_stiffness, dtype=np.float64)
                           if body.num_hinges else np.zeros((0, 0)))
        folds = _local_order(body.dihedral_elements)
        self._dihedrals = np.array(body.dihedral_elements[folds], dtype=np.int64)
        dihedral_stiffness = (np.array(body.dihedral_stiffness[folds], dtype=np.float64)
                              if len(self._dihedrals) else np.zeros((0, 0)))
        # The strain-limited springs that can move (not both ends pinned) and their longest
        # lengths (stages/strain_limit.py), or a 2-D empty array for a body without, which
        # then never compiles the stage.
        limits = body.strain_limits
        movable = ~(body.pinned[self._springs[:, 0]] & body.pinned[self._springs[:, 1]])
        chosen = np.flatnonzero(np.isfinite(limits) & movable)
        limited = np.ascontiguousarray(self._springs[chosen])
        max_lengths = ((1.0 + limits[chosen]) * self._rest[chosen] if chosen.size
                       else np.zeros((0, 0)))
        topology = (np.ascontiguousarray(self._springs[self._order]),
                    np.ascontiguousarray(self._types[self._order]), passive_rest,
                    1.0 / passive_rest,
                    self._free, np.arange(n), self._triangles, self._triangle_start,
                    self._members, self._member_start, self._edges, self._edge_start,
                    self._nodes, self._node_start, self._hinges, hinge_stiffness,
                    self._dihedrals, dihedral_stiffness, limited, max_lengths)
        # A scene's contact buffer is flat; a single body gets a 2-D empty one, by whose type
        # its kernels leave the contact stage out (kernels/stages/contact.py: contact_stage).
        rows = contact_buffer_rows(count, len(self._triangles), len(self._edges),
                                   len(self._nodes))
        boxes = zeros(sum(rows) * p) if count > 1 else np.zeros((0, 0))
        # The addresses of the compiled contact stage, a scene's, set by its first step.
        self._contact_function = np.zeros(NUM_FUNCTIONS, dtype=np.uint64)
        buffers = (self._work, self._spr, self._scratch, self._store_contact.reshape(-1),
                   self._store_unstable, self._store_time, boxes, self._contact_function)
        self._kernel_args = (state, bodies, topology, self._prm, buffers)

    # ------------------------------------------------------------------- copies and pickles
    # The state lives in padded storage that the public arrays view; the default copy would
    # turn those views into arrays of their own, cut off from the storage the kernel steps,
    # and the compiled entry point cannot be pickled. A copy is rebuilt from what defines it.
    _STORED = ("_store_x", "_store_v", "_store_ext", "_store_mass", "_store_inv_mass",
               "_store_k", "_store_muscle_rest", "_store_muscle_inv_rest", "_base_mass",
               "_actuation", "_store_contact", "_store_unstable", "_store_time")

    def __getstate__(self) -> dict:
        state = {name: getattr(self, name) for name in self._STORED}
        state.update(body=self.body, num_envs=self.num_envs, params=self._params,
                     stiffness_version=self.stiffness_version, ext_is_zero=self._ext_is_zero,
                     last_substeps=self._last_substeps)
        return state

    def __setstate__(self, state: dict) -> None:
        self.body = state["body"]
        self.num_envs = state["num_envs"]
        self._allocate()
        for name in self._STORED:
            getattr(self, name)[...] = state[name]
        self.stiffness_version = state["stiffness_version"]
        self._ext_is_zero = state["ext_is_zero"]
        self._last_substeps = state["last_substeps"]
        self._set_params(state["params"])

    # ----------------------------------------------------------------------------- parameters
    @property
    def params(self) -> PhysicsParams:
        """The scalar parameters; per-body mass and stiffness live in `mass` and `stiffness`."""
        return self._params

    def update_params(self, **changes) -> None:
        """Change parameters (validated); a new mass or spring constant applies to every body."""
        params = self._params.replace(**changes)
        self._set_params(params)
        if "mass" in changes:
            self.set_mass(params.mass)
        stiffness = {name: getattr(params, name) for name in ("k_regular", "k_face", "k_diagonal")
                     if name in changes}
        if stiffness:
            self.set_stiffness(**stiffness)

    def _set_params(self, params: PhysicsParams) -> None:
        if params.integrator not in STRAIN_LIMITED and np.isfinite(self.body.strain_limits).any():
            raise ValueError(f"integrator must be one of {', '.join(map(repr, STRAIN_LIMITED))} "
                             f"for a body with strain_limits, got {params.integrator!r} "
                             f"(kernels/stages/strain_limit.py says why)")
        self._params = params
        chunk_function, threaded = kernels.SCHEMES[params.integrator]
        if self._parallel:
            advance = threaded
        elif self._single:
            advance = kernels.SINGLE[params.integrator]
        else:
            advance = chunk_function
        if getattr(self, "_advance", None) is not advance:
            self._advance, self._entry = advance, None
        prm = self._prm
        prm[kernels.GRAVITY] = params.gravity
        prm[kernels.DRAG] = params.drag
        prm[kernels.DAMPING] = params.damping
        prm[kernels.STIFFNESS_DAMPING] = params.stiffness_damping
        prm[kernels.FLOOR_K] = params.floor_stiffness
        prm[kernels.FLOOR_C] = params.floor_damping
        prm[kernels.FRICTION] = params.friction
        prm[kernels.FRICTION_V] = params.friction_velocity
        prm[kernels.MAX_STRETCH] = params.max_stretch
        prm[kernels.DT] = params.dt
        prm[kernels.CG_TOL] = params.cg_tolerance
        prm[kernels.CG_ITER] = params.cg_max_iterations
        # The shortest rest length any spring may take, a muscle's when fully contracted.
        shortest = min(np.min(self._rest, initial=np.inf),
                       np.min(self._muscle_rest0, initial=np.inf) * (1.0 - params.muscle_strength))
        prm[kernels.MAX_SPEED] = params.max_substep_travel * shortest / params.dt
        prm[kernels.CONTACT_K] = params.contact_stiffness
        prm[kernels.CONTACT_C] = params.contact_damping
        prm[kernels.CONTACT_MU] = params.contact_friction
        prm[kernels.CONTACT_BAND] = self._contact_band
        prm[kernels.CONTACT_MARGIN] = self._contact_margin
        prm[kernels.MUSCLE_STRENGTH] = params.muscle_strength
        self._muscles_stale = True  # muscle_strength may have changed

    def _per_body(self, name: str, value) -> np.ndarray:
        """`value` as a (B,) float array, every entry in PhysicsParams' range for `name`."""
        low, high, low_inclusive, high_inclusive = RANGES[name]
        array = real_array(name, value)
        if array.ndim == 0:
            check_range(name, array[()], low, high, low_inclusive, high_inclusive)
            return np.full(self.num_envs, float(array))
        if array.shape != (self.num_envs,):
            raise ValueError(f"{name} must be a scalar or have shape ({self.num_envs},), "
                             f"got {array.shape}")
        valid = ((array >= low) if low_inclusive else (array > low)) & (
            (array <= high) if high_inclusive else (array < high))  # NaN fails both
        if not valid.all():
            check_range(name, array[~valid][0], low, high, low_inclusive, high_inclusive)
        return array.astype(np.float64, copy=False)

    def set_stiffness(self, k_regular=None, k_face=None, k_diagonal=None) -> None:
        """Set spring constants in N/m by type; each a scalar or (B,); None keeps the current.

        Every value is checked before any is set: a call that raises changes nothing.
        """
        high = RANGES["k_regular"][1]
        if k_regular is not None and k_face is not None and k_diagonal is not None:
            # All three at once (every env step in stiffness mode): one check for all of them.
            stacked = None
            if all(isinstance(k, (float, int, np.ndarray)) and not isinstance(k, bool)
                   for k in (k_regular, k_face, k_diagonal)):
                try:
                    stacked = np.array((k_regular, k_face, k_diagonal))
                except ValueError:  # ragged shapes: the per-type path below names the culprit
                    pass
            if (stacked is not None and stacked.dtype.kind in "fiu"
                    and stacked.shape in ((3,), (3, self.num_envs))
                    and ((stacked >= 0.0) & (stacked <= high)).all()):
                self._k[:] = stacked.reshape(3, -1)
                self.stiffness_version += 1
                return
        checked = [(row, self._per_body(name, value)) for row, (name, value) in enumerate(
            [("k_regular", k_regular), ("k_face", k_face), ("k_diagonal", k_diagonal)])
            if value is not None]
        for row, values in checked:
            self._k[row] = values
        self.stiffness_version += 1

    def set_mass(self, mass) -> None:
        """Set particle masses in kg: a scalar, (B,) per body or (B, N) per particle; particle
        i of body b then weighs mass[b, i] * body.particle_masses[i]."""
        n = self.body.num_particles
        array = real_array("mass", mass)
        if array.ndim == 2:
            if array.shape != (self.num_envs, n):
                raise ValueError(f"mass must be a scalar or have shape ({self.num_envs},) or "
                                 f"({self.num_envs}, {n}), got {array.shape}")
            low, high, low_inclusive, high_inclusive = RANGES["mass"]
            for value in array.reshape(-1)[~((array >= low) & (array <= high)).reshape(-1)][:1]:
                check_range("mass", value, low, high, low_inclusive, high_inclusive)
            base = array.astype(np.float64)
        else:
            base = np.repeat(self._per_body("mass", mass)[:, None], n, axis=1)
        self._base_mass[...] = base
        effective = (base * self._particle_scale).T  # (N, B)
        self._mass[...] = effective
        self._inv_mass[...] = np.where(self._free[:, None] > 0.0, 1.0 / effective, 0.0)

    def set_actuation(self, actuation) -> None:
        """Set the muscles' actuation, (B, A) in [-1, 1], held until set again (or reset):
        each actuated spring then rests at L0 (1 + muscle_strength * a), a being the mean of
        its actuated cells' actuations. Out of range: a ValueError, and nothing changes."""
        shape = self._actuation.shape[::-1]
        if shape[1] == 0:
            raise ValueError("actuation needs a body with muscles (Body.from_voxels(..., "
                             "actuated=...)); this one has none")
        a = actuation if actuation.__class__ is np.ndarray else real_array("actuation", actuation)
        # The compiled call takes one array type only: C-ordered float64 (B, A).
        if a.shape != shape or a.dtype != np.float64 or not a.flags.c_contiguous:
            a = real_array("actuation", a)
            if a.shape != shape:
                raise ValueError(f"actuation must have shape {shape}, got {a.shape}")
            a = np.ascontiguousarray(a, dtype=np.float64)
        if self._muscle_entry is None:
            ok = compiled_call(set_actuation, a, self._actuation)
            overloads = set_actuation.overloads
            self._muscle_entry = (next(iter(overloads.values())).entry_point
                                  if len(overloads) == 1 else set_actuation)
        else:
            ok = self._muscle_entry(a, self._actuation)
        if not ok:
            raise ValueError("actuation must be in [-1, 1] (and finite)")
        self._muscles_stale = True  # until the kernel's next call, or a query, sets them

    def _update_muscles(self) -> None:
        """The actuated springs' rest lengths from the current actuation and strength, now:
        the kernel sets them at each call, a query between calls (after set_actuation, a
        reset or a new muscle_strength) needs them before."""
        self._muscles_stale = False
        if self._muscle_rest0.size == 0:
            return
        compiled_call(rest_lengths_now, self._actuation, self._muscle_weights,
                      self._muscle_rest0, self._prm[kernels.MUSCLE_STRENGTH], self._stride,
                      self._flat_muscle_rest, self._flat_muscle_inv_rest)

    @property
    def actuation(self) -> np.ndarray:
        """(B, A) the muscles' current actuation in [-1, 1] (a copy)."""
        return self._actuation.T.copy()

    def rest_lengths(self) -> np.ndarray:
        """(B, S) every spring's current rest length in m (the muscles' as actuated)."""
        if self._muscles_stale:
            self._update_muscles()
        rest = np.repeat(self._rest[None], self.num_envs, axis=0)
        rest[:, self._muscle_springs] = self._muscle_rest.T
        return rest

    @property
    def stiffness(self) -> np.ndarray:
        """(B, 3) spring constants in N/m, columns indexed by SpringType (a copy)."""
        return self._k.T.copy()

    @property
    def mass(self) -> np.ndarray:
        """(B,) mean particle mass of each body in kg (the set_mass value when every
        particle weighs the same)."""
        return self._mass.mean(axis=0)

    @property
    def particle_mass(self) -> np.ndarray:
        """(B, N) mass of every particle in kg (a copy)."""
        return self._mass.T.copy()

    # ---------------------------------------------------------------------------------- state
    @property
    def x(self) -> np.ndarray:
        """(B, N, 3) particle positions in m: a read-only view; assign `sim.x = ...` to set."""
        return self._x_view

    @x.setter
    def x(self, value) -> None:
        self._x[...] = self._state_array("x", value).transpose(1, 2, 0)

    @property
    def v(self) -> np.ndarray:
        """(B, N, 3) particle velocities in m/s: a read-only view; assign `sim.v = ...` to set."""
        return self._v_view

    @v.setter
    def v(self, value) -> None:
        self._v[...] = self._state_array("v", value).transpose(1, 2, 0)

    def set_velocities(self, particles, velocities) -> None:
        """Set the velocities in m/s of `particles` (an index array, as `centroid` takes) to
        (B, H, 3) or (H, 3) `velocities` (checked as `sim.v`'s), the others' left as they are:
        how an actuator drives held particles without copying and checking every velocity."""
        particles = self._indices(particles)
        array = self._state_array("velocities", velocities, n=particles.shape[0])
        try:
            self._v[particles] = array.transpose(1, 2, 0)
        except IndexError:  # out of range: the error that names it
            self._particle_indices(particles)
            raise

    @property
    def unstable(self) -> np.ndarray:
        """(B,) bool: bodies that blew up and are frozen until `reset` (a copy)."""
        return self._unstable.copy()

    @property
    def time(self) -> np.ndarray:
        """(B,) simulated seconds since each body's last reset (a copy)."""
        return self._time.copy()

    def _state_array(self, name: str, value, count: int | None = None,
                     n: int | None = None) -> np.ndarray:
        """`value` as a (count, n, 3) array of finite entries within STATE_LIMIT (count: B,
        n: N by default); an (n, 3) value is repeated for every body."""
        count = self.num_envs if count is None else count
        n = self.body.num_particles if n is None else n
        array = real_array(name, value)
        if array.shape == (n, 3):
            array = np.broadcast_to(array, (count, n, 3))
        if array.shape != (count, n, 3):
            raise ValueError(f"{name} must have shape ({count}, {n}, 3) or ({n}, 3), "
                             f"got {array.shape}")
        if not (np.abs(array) <= STATE_LIMIT).all():  # also false for NaN
            raise ValueError(f"{name} must be finite, each entry in [-{STATE_LIMIT:g}, "
                             f"{STATE_LIMIT:g}]")
        return array

    def reset(self, indices=None, positions=None, velocities=None) -> None:
        """Put bodies back to a state and clear their time, contact record and unstable flag.

        indices: which bodies (an index array, a (B,) bool mask, or None for all);
        positions, velocities: (K, N, 3) or (N, 3) for those K bodies, in m and m/s; by default
        the body's rest positions and zero velocity.
        """
        if indices is None:
            selected = np.arange(self.num_envs)
        else:
            selected = np.atleast_1d(np.asarray(indices))
            if selected.size == 0:  # [] is a float array
                selected = selected.astype(np.int64)
            if selected.dtype == bool:
                if selected.shape != (self.num_envs,):
                    raise ValueError(f"indices as a bool mask must have shape "
                                     f"({self.num_envs},), got {selected.shape}")
                selected = np.flatnonzero(selected)
            elif (selected.dtype.kind not in "iu" or selected.ndim != 1
                  or not ((selected >= 0) & (selected < self.num_envs)).all()):
                raise ValueError(f"indices must be body indices in [0, {self.num_envs - 1}] "
                                 f"or a ({self.num_envs},) bool mask, got {indices!r}")
        count = selected.size
        positions = self.body.positions if positions is None else positions
        velocities = np.zeros((count, self.body.num_particles, 3)) if velocities is None else velocities
        self._x[:, :, selected] = self._state_array("positions", positions, count).transpose(1, 2, 0)
        self._v[:, :, selected] = self._state_array("velocities", velocities, count).transpose(1, 2, 0)
        self._unstable[selected] = False
        self._time[selected] = 0.0
        self._contact[:, selected] = 0.0
        if self._actuation.shape[0]:
            self._actuation[:, selected] = 0.0
            self._muscles_stale = True

    # ------------------------------------------------------------------------------- stepping
    def step(self, substeps: int = 1, forces=None) -> None:
        """Advance every body by `substeps` time steps of `params.dt`, in one compiled call.

        forces: external forces in N, held constant over the substeps: (B, N, 3), (N, 3) for
        every body alike, or (B, 1, 3) for one force per body applied to each of its particles
        (any shape that broadcasts to (B, N, 3)); None for none.
        """
        if substeps.__class__ is not int or not 1 <= substeps <= MAX_SUBSTEPS:  # one check
            substeps = check_integer("substeps", substeps, high=MAX_SUBSTEPS)
        if forces is None:
            if not self._ext_is_zero:
                self._ext.fill(0.0)
                self._ext_is_zero = True
        else:
            self._ext[...] = self._force_array(forces)
            self._ext_is_zero = False
        self._call_kernel(substeps)
        self._muscles_stale = False  # the call set the rest lengths
        self._last_substeps = substeps

    def _force_array(self, forces) -> np.ndarray:
        """`forces` checked and arranged as (N or 1, 3, B or 1), broadcastable to the storage."""
        array = real_array("forces", forces)
        shape = (self.num_envs, self.body.num_particles, 3)
        if array.ndim == 2:
            if shape[0] == shape[1] > 1:
                raise ValueError(f"forces of shape {array.shape} are ambiguous with B = N = "
                                 f"{shape[0]}: pass (1, {shape[1]}, 3) for the same force on "
                                 f"every body or ({shape[0]}, 1, 3) for one force per body")
            array = array[None]
        if (array.ndim != 3 or array.shape[2] != 3 or array.shape[0] not in (1, shape[0])
                or array.shape[1] not in (1, shape[1])):
            raise ValueError(f"forces must have shape {shape}, ({shape[1]}, 3) or "
                             f"({shape[0]}, 1, 3), got {np.shape(forces)}")
        if not np.isfinite(array).all():
            raise ValueError("forces must be finite (no NaN or inf)")
        return array.transpose(1, 2, 0)

    def _calls(self, substeps: int) -> list[tuple]:
        """The kernel's calls for a step: one over all chunks when threaded, one without
        bounds for a batch of one body, else one per chunk (mostly just one)."""
        if self._single:
            return [(*self._kernel_args, substeps)]
        return ([(*self._kernel_args, substeps, self._chunks)] if self._parallel else
                [(*self._kernel_args, substeps, b0, b1) for b0, b1 in self._bounds])

    @property
    def _is_scene(self) -> bool:
        """Whether this simulator's kernel has the contact stage (a scene of bodies)."""
        return self._kernel_args[4][6].ndim == 1

    def _kernel_signature(self) -> tuple:
        """The argument types of this simulator's kernel."""
        return tuple(numba.typeof(a) for a in self._calls(1)[0])

    def _compile_kernel(self) -> tuple:
        """Compile (or load from numba's cache) this simulator's kernel without running it
        (for msenv.physics.precompile's helper); its argument types."""
        signature = self._kernel_signature()
        self._advance.compile(signature)
        return signature

    def _contact_signatures(self) -> dict:
        """The contact stage's functions and the argument types the kernel calls them with
        (contact.contact_signatures), for a scene."""
        state, _, topology, prm, buffers = self._kernel_args
        return contact_signatures(state, topology, prm, buffers[0][W_FORCE], buffers[6],
                                  self._contact_function)

    def _call_kernel(self, substeps: int) -> None:
        # The arrays and their types never change, so after the first call the compiled entry
        # point is called directly, without numba's per-call type dispatch (a noticeable
        # share of a step of one small body).
        calls = self._calls(substeps)
        if self._entry is None:
            if self._is_scene and self._contact_function[0] == 0:
                with kernels.compile_notice():  # a helper compiles the kernel meanwhile
                    self._contact_function[:] = precompile.contact_addresses(
                        self._contact_signatures(), precompile.take(self))
            elif not self._is_scene:
                helper = precompile.take(self)
                if helper is not None:
                    with kernels.compile_notice():  # the kernel, from the helper's cache
                        precompile.finish(helper)
            compiled_call(self._advance, *calls[0])
            # This simulator's own overload: another kind of body may have compiled the same
            # function for other types.
            compiled = getattr(self._advance, "overloads", {}).get(self._kernel_signature())
            self._entry = self._advance if compiled is None else compiled.entry_point
            calls = calls[1:]
        for args in calls:
            self._entry(*args)

    # -------------------------------------------------------------------------- named queries
    def relative_state(self, out: np.ndarray | None = None, limit: float = np.inf) -> np.ndarray:
        """(B, 6 + 6N) each body's state in its centroid frame, in one compiled pass.

        Row b: centroid (3, m), centroid velocity (3, m/s), then every particle's position
        relative to the centroid (3N, particle by particle) and velocity relative to the
        centroid velocity (3N). Entries are clipped to [-limit, limit]. out: a (B, >= 6 + 6N)
        float array to write into (its first 6 + 6N columns; float32 is rounded once, from
        float64), or None for a new float64 array.
        """
        width = 6 + 6 * self.body.num_particles
        if out is None:
            out = np.empty((self.num_envs, width))
        elif out.ndim != 2 or out.shape[0] != self.num_envs or out.shape[1] < width:
            raise ValueError(f"out must have shape ({self.num_envs}, >= {width}), got {out.shape}")
        compiled_call(self._relative_state, self._flat_x, self._flat_v, self._stride,
                      self._chunks, out, float(limit))
        return out

    def centroid(self, particles=None) -> np.ndarray:
        """(B, 3) mean position in m of all particles (the centre of mass) or of the index
        array `particles`."""
        return self._mean(self._flat_x, particles)

    def centroid_velocity(self, particles=None) -> np.ndarray:
        """(B, 3) mean velocity in m/s of all particles or of the index array `particles`."""
        return self._mean(self._flat_v, particles)

    def _mean(self, flat, particles) -> np.ndarray:
        """(B, 3) mean of the flat storage `flat` over `particles` (None: all), in one
        compiled pass (tasks ask a few times a step)."""
        particles = self._all_particles if particles is None else self._indices(particles)
        out = np.empty((3, self.num_envs))
        if not compiled_call(kernels.centroid, flat, self._stride, self._chunks, particles, out):
            # Negative indices (numpy's from the end) or an error naming what is wrong.
            compiled_call(kernels.centroid, flat, self._stride, self._chunks,
                          self._particle_indices(particles), out)
        return out.T

    def _indices(self, particles) -> np.ndarray:
        """`particles` as a (K,) int64 array: as it is if it is one (the tasks' and actuators'
        arrays, every step), else through _particle_indices; a fast path's out-of-range
        index is for the caller's compiled call or numpy to find."""
        if (isinstance(particles, np.ndarray) and particles.dtype == np.int64
                and particles.ndim == 1):
            return particles
        return self._particle_indices(particles)

    def _particle_indices(self, particles) -> np.ndarray:
        """(K,) int64 indices in [0, N) of `particles` as numpy indexes an (N,) array (ints,
        negative ones from the end, or an (N,) bool mask), at least one."""
        if np.size(particles) == 0:
            raise ValueError("particles must select at least one particle, got none")
        try:
            indices = np.arange(self.body.num_particles)[np.asarray(particles)]
        except IndexError as error:
            raise ValueError(f"particles must index the {self.body.num_particles} "
                             f"particles: {error}") from None
        if indices.ndim != 1 or indices.size == 0:
            raise ValueError(f"particles must select at least one particle as a 1-D index, "
                             f"got {np.shape(particles)}")
        return indices.astype(np.int64)

    def max_speed(self) -> np.ndarray:
        """(B,) speed of the fastest particle in m/s."""
        return np.sqrt((self._v * self._v).sum(axis=1).max(axis=0))

    def lowest_height(self) -> np.ndarray:
        """(B,) height of the lowest particle in m (negative while it is in the floor)."""
        return self._x[:, 1, :].min(axis=0)

    def momentum(self) -> np.ndarray:
        """(B, 3) total linear momentum in kg m/s."""
        return np.einsum("icb,ib->bc", self._v, self._mass)

    def spring_lengths(self) -> np.ndarray:
        """(B, S) current length of every spring in m."""
        delta = self._x[self._springs[:, 0]] - self._x[self._springs[:, 1]]  # (S, 3, B)
        return np.sqrt((delta * delta).sum(axis=1)).T

    def spring_strain(self) -> np.ndarray:
        """(B, S) strain of every spring: length / rest length - 1 (positive when stretched)."""
        return self.spring_lengths() / self.rest_lengths() - 1.0

    def volume_ratio(self) -> np.ndarray:
        """(B, C) volume of every cell over its rest volume; negative when a cell inverts."""
        return cell_volumes(self.x, self.body.cells) / self.body.rest_volumes

    def contact_force(self) -> np.ndarray:
        """(B, 3) floor force on each body in N, averaged over the substeps of the last step."""
        return self._contact[kernels.C_FX:kernels.C_FZ + 1].T / self._last_substeps

    def peak_contact_force(self) -> np.ndarray:
        """(B,) largest total normal floor force on each body in N over the last step's substeps."""
        return self._contact[kernels.C_PEAK].copy()

    def kinetic_energy(self) -> np.ndarray:
        """(B,) kinetic energy in J."""
        return 0.5 * np.einsum("icb,icb,ib->b", self._v, self._v, self._mass)

    def potential_energy(self) -> np.ndarray:
        """(B,) gravitational + spring + floor penalty + bending + twist potential energy in J
        (zero at y = 0)."""
        params = self._params
        gravitational = params.gravity * (self._mass * self._x[:, 1, :]).sum(axis=0)
        stretch = self.spring_lengths() - self.rest_lengths()  # (B, S)
        k_per_spring = self._k[self._types].T  # (B, S)
        elastic = 0.5 * (k_per_spring * stretch * stretch).sum(axis=1)
        depth = np.maximum(-self._x[:, 1, :], 0.0)
        floor = 0.5 * params.floor_stiffness * (depth * depth).sum(axis=0)
        return gravitational + elastic + floor + self.bending_energy() + self.dihedral_energy()

    def bending_energy(self) -> np.ndarray:
        """(B,) the rod hinges' bending energy in J: K |kb|^2 = 4 K (|a| |b| - a.b) /
        (|a| |b| + a.b) per hinge (kernels/stages/bending.py); 0 for a body without."""
        if not self.body.num_hinges:
            return np.zeros(self.num_envs)
        i, j, k = self._hinges.T
        a = self._x[j] - self._x[i]  # (H, 3, B)
        b = self._x[k] - self._x[j]
        lengths = np.sqrt((a * a).sum(axis=1) * (b * b).sum(axis=1))
        dot = (a * b).sum(axis=1)
        stiffness = self.body.rod_hinge_stiffness[:, None]
        return (4.0 * stiffness * (lengths - dot) / (lengths + dot)).sum(axis=0)

    def dihedral_angles(self) -> np.ndarray:
        """(B, D) the fold of every dihedral element in rad (kernels/stages/dihedral.py): a
        rod's twist between two consecutive segments' material frames, a cloth's bending
        angle across an interior grid line; in the body's order, not the kernel's."""
        e = self.body.dihedral_elements
        x = self._x
        p1, p4 = x[e[:, 0]], x[e[:, 5]]  # (D, 3, B)
        p2 = 0.5 * (x[e[:, 1]] + x[e[:, 2]])
        p3 = 0.5 * (x[e[:, 3]] + x[e[:, 4]])
        g = p2 - p3
        a = np.cross(p1 - p2, g, axis=1)
        b = np.cross(p3 - p4, g, axis=1)
        sine = (np.cross(b, a, axis=1) * g).sum(axis=1) / np.sqrt((g * g).sum(axis=1))
        return np.arctan2(sine, (a * b).sum(axis=1)).T

    def dihedral_energy(self) -> np.ndarray:
        """(B,) the dihedral elements' energy K phi^2 in J (a rod's twist, a cloth's
        bending); 0 without."""
        if not self.body.num_dihedrals:
            return np.zeros(self.num_envs)
        angles = self.dihedral_angles()
        return (self.body.dihedral_stiffness[None] * angles * angles).sum(axis=1)

    def energy(self) -> np.ndarray:
        """(B,) total mechanical energy in J: kinetic + gravitational + spring + floor +
        bending + twist."""
        return self.kinetic_energy() + self.potential_energy()


def compiled_call(dispatcher, *args):
    """dispatcher(*args); its first call in a process, which may compile, says so once."""
    if dispatcher.overloads:
        return dispatcher(*args)
    with kernels.compile_notice():
        return dispatcher(*args)


def real_array(name: str, value) -> np.ndarray:
    """`value` as a numpy array of real numbers (ints or floats), or a ValueError naming it:
    strings, bytes, bools, complex numbers and objects are not taken for numbers."""
    array = value if isinstance(value, np.ndarray) else np.asarray(value)
    if array.dtype.kind not in "fiu":
        raise ValueError(f"{name} must be real numbers, got an array of {array.dtype}")
    return array
