"""The kernels' storage layout: the parameter table, work and scratch rows, row offsets, and
the compile options shared by every kernel module.

Every per-particle array is (R, P) — R rows (particle x component, or particle), P >= B
bodies — passed flat, so that the innermost loop of every pass runs over bodies, which share
one topology. Row r of body b starts at r * P + b; `row` computes it, unsigned (no wraparound
checks, so LLVM vectorizes the loops). No fast-math, numpy's error model: IEEE arithmetic bit
for bit, and a division by zero gives inf/NaN (caught by the health check) instead of a branch.

The kernels take their arrays in four groups (tuples, which numba passes as their arrays):
    state    = (x, v, ext)                                    flat (N, 3, P): m, m/s, N
    bodies   = (mass, inv_mass, k, muscle_rest, muscle_inv_rest, actuation, weights, rest0)
               mass, inv_mass: flat (N, P) kg and 1/kg (0 for a pinned particle);
               k: flat (3, P) N/m by SpringType; muscle_rest, muscle_inv_rest: flat (A_s, P)
               the current rest length (m) of each actuated spring and its inverse, which
               each call sets for its chunk (_begin_call) from actuation: (A, B) in [-1, 1],
               weights: (A_s, A) and rest0: (A_s,) m (stages/muscles.py)
    topology = (springs, types, rest, inv_rest, free, particles, triangles, triangle_start,
                members, member_start, edges, edge_start, nodes, node_start, hinges,
                hinge_stiffness, dihedrals, dihedral_stiffness, limited, max_lengths)
               springs: (S, 2), the passive ones first, then the A_s actuated ones; types: (S,);
               rest, inv_rest: (S - A_s,) the passive springs' rest lengths; free: (N,) 1.0
               for a particle that forces move, 0.0 for a pinned one; particles: 0..N-1;
               triangles: (T, 4) the outer faces' triangles (3 particles, outward, and 1 for
               the second triangle of its quad), component by
               component, component c's from triangle_start[c] to triangle_start[c + 1];
               members: (N,) particles component by component, likewise by member_start;
               edges: (E, 2) the outer faces' edges, component by component (edge_start);
               nodes (M, 3), node_start (3, K + 1): each component's bounding-box trees over
               its triangles, edges and particles (contact.scene_trees), whose order those
               arrays follow;
               hinges: (H, 3) rod hinges, hinge_stiffness: (H,) N m, or a 2-D empty array
               for a body without (stages/bending.py); dihedrals: (D, 6) fold elements,
               dihedral_stiffness: (D,) N m, or a 2-D empty array (stages/dihedral.py)
               limited: (L, 2) the strain-limited springs' particles, max_lengths: (L,) m
               their longest lengths, or a 2-D empty array (stages/strain_limit.py)
    buffers  = (work, spr, scratch, contact, unstable, time, boxes, contact_function)
               work: (NUM_WORK, N * 3 * P); spr: flat (4, S, P) the implicit solve's spring
               Jacobian; scratch: flat (NUM_SCRATCH, P); contact: flat (NUM_CONTACT, P) the
               floor force record; unstable: (P,) bool; time: (P,) s; boxes: the contact
               stage's flat buffer (contact.buffer_rows), or a 2-D empty array for a single
               body, whose kernels then leave the contact stage out; contact_function:
               (contact.NUM_FUNCTIONS,) uint64, the addresses of the compiled contact stage
               and its walks (msenv.physics.precompile.contact_addresses)
and the parameter table `prm` (NUM_PRM,), indexed by the names below and nowhere else by
number.
"""

from __future__ import annotations

import contextlib
import sys

from numba import int64, njit, uint64
from numba.core import event
from numba.core.compiler import CompilerBase, DefaultPassBuilder

# The parameter table prm: the slot of each scalar (filled by Simulator._set_params).
(GRAVITY, DRAG, DAMPING, FLOOR_K, FLOOR_C, FRICTION, FRICTION_V, MAX_STRETCH, DT, CG_TOL, CG_ITER,
 MAX_SPEED, STIFFNESS_DAMPING, CONTACT_K, CONTACT_C, CONTACT_MU, CONTACT_BAND,
 CONTACT_MARGIN, MUSCLE_STRENGTH) = range(19)
NUM_PRM = 19

# Rows of the work array (W, N * 3 * P).
W_FORCE, W_X0, W_V0, W_XACC, W_VACC, W_XBACK, W_VBACK, W_RES, W_DIR, W_ADIR, W_DV, W_FLOOR = range(12)
NUM_WORK = 12

# Rows of the per-body scratch array (K * P).
(S_STEP, S_STRETCH, S_HEALTH, S_FASTEST, S_RR, S_RR_NEW, S_BB, S_PAP, S_ALPHA, S_BETA,
 S_CONVERGED, S_NORMAL) = range(12)
S_SPILL = 12
"""then SPILL_ROWS rows that a stage writes an element's forces to before it adds them
(spill_arrays)"""
SPILL_ROWS = 12
SPILL_MIN_BODIES = 8
"""chunks of fewer bodies add an element's forces in its own loop, as scalar code: for so
few, the spill's extra passes cost more than vectorizing gains"""
NUM_SCRATCH = S_SPILL + SPILL_ROWS

# Rows of the per-body contact record (5 * P).
C_FX, C_FY, C_FZ, C_NORMAL, C_PEAK = range(5)
NUM_CONTACT = 5

# _nrt=False: no reference counting. The kernels allocate nothing and take every array from
# their caller, which keeps it alive; with counting on, each grouped argument unpacked and each
# array handed to an inlined stage costs an atomic increment and decrement, a large part of a
# small body's substep. queries.py allocates, and keeps counting.
JIT = dict(cache=True, error_model="numpy", _nrt=False)
COUNTED = dict(cache=True, error_model="numpy")


class DistinctArrays(CompilerBase):
    """numba's nopython pipeline with its `noalias` flag (the one it sets for the bodies of
    parallel loops): LLVM may take the array arguments to be distinct memory, so the
    vectorized loops need no run-time overlap checks between different arrays.

    Only for functions whose callers pass a different buffer for every array argument (no two
    views of one array), and whose threads write disjoint bodies: the integrators' chunk and
    substep functions, called from advance_parallel / advance_serial with the Simulator's own
    buffers, and the queries' row functions, whose output is the caller's (B, ...) array (the
    Simulator checks its shape, which no view of its storage has). Bit for bit the same
    numbers, without the checks' cost in every vectorized loop.
    """

    def define_pipelines(self):
        self.state.flags.noalias = True
        return [DefaultPassBuilder.define_nopython_pipeline(self.state)]


DISTINCT = dict(JIT, pipeline_class=DistinctArrays)

# Kernels called only from other kernels (or at their address): without the wrappers that
# let Python call them, which unbox every array of their tuple arguments (state, topology,
# buffers: as much code as a small stage) and were compiled for each one at every cold start.
INNER = dict(JIT, no_cpython_wrapper=True, no_cfunc_wrapper=True)
INNER_DISTINCT = dict(DISTINCT, no_cpython_wrapper=True, no_cfunc_wrapper=True)
COUNTED_DISTINCT = dict(COUNTED, pipeline_class=DistinctArrays)


# Running maxima and minima kept in an array (a body's fastest particle, its largest stretch,
# a box's bounds) are written `a[i] = max(a[i], y) + 0.0`. Without the + 0.0, LLVM sees that
# the store keeps a[i] where y is smaller and vectorizes it as a masked store, which AMD's
# cores run many times slower than a plain one; + 0.0 only turns -0.0 into 0.0, which
# compares the same.

# A declared signature: called with constants (row(S_STEP, ...)) numba would otherwise compile
# one specialization per literal value.
@njit(uint64(int64, int64, int64), **JIT)
def row(r, num_bodies, b0):
    """Offset of row r for body b0 in a flat (R, P) array of row length num_bodies."""
    return uint64(r) * uint64(num_bodies) + uint64(b0)


@njit(inline="always", **JIT)
def spill_arrays(scratch, nb, b0):
    """The SPILL_ROWS rows of the scratch array (flat (NUM_SCRATCH, P)) from S_SPILL on, from
    body b0 on, as that many arrays. A stage whose element moves several particles computes
    its forces into them env by env, then adds them a row at a time: in one loop, an
    element's many rows of f would need more run-time overlap checks than LLVM makes, and
    that loop would not vectorize at all. (Indexed from the chunk's first body: a signed
    index b0 + b made LLVM gather and scatter, for numba's negative-index wraparound.)"""
    a = S_SPILL * nb + b0  # each array runs past the chunk: only its first b1 - b0 are used
    return (scratch[a:a + nb], scratch[a + nb:a + 2 * nb], scratch[a + 2 * nb:a + 3 * nb],
            scratch[a + 3 * nb:a + 4 * nb], scratch[a + 4 * nb:a + 5 * nb],
            scratch[a + 5 * nb:a + 6 * nb], scratch[a + 6 * nb:a + 7 * nb],
            scratch[a + 7 * nb:a + 8 * nb], scratch[a + 8 * nb:a + 9 * nb],
            scratch[a + 9 * nb:a + 10 * nb], scratch[a + 10 * nb:a + 11 * nb],
            scratch[a + 11 * nb:a + 12 * nb])


@njit(**INNER_DISTINCT)
def add_spill(f, spill, rows, nb, m):
    """f += the spilled forces of an element's particles, a row at a time (one row stream of
    f per loop, which vectorizes): spill[3 p + c][b] onto component c (x, y, z) of the
    particle whose x row, chunk start included, is rows[p], for the chunk's m bodies b (the
    spill indexed from the chunk's first body, as spill_arrays gives it)."""
    for k in range(3 * len(rows)):
        r = rows[k // 3] + uint64((k % 3) * nb)
        forces = spill[k]
        for b in range(m):
            f[r + b] += forces[b]


COMPILE_NOTICE = "msenv: compiling the physics kernels (once per machine, a few seconds) ..."


class _Announce(event.Listener):
    """Prints COMPILE_NOTICE when numba starts compiling (not when it loads its disk cache)."""

    announced = False

    def on_start(self, event_):
        if not _Announce.announced:
            _Announce.announced = True
            print(COMPILE_NOTICE, file=sys.stderr, flush=True)

    def on_end(self, event_):
        pass


@contextlib.contextmanager
def compile_notice():
    """Within this block, the first compilation in this process prints one line to stderr."""
    if _Announce.announced:
        yield
        return
    with event.install_listener("numba:compile", _Announce()):
        yield
