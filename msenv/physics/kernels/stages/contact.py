"""Stage: contact between the components of a scene (bodies that collide with each other).

A particle of one component that comes within `margin` of another component's outer faces
(split into triangles), or has entered its volume through one by up to `band`, is pushed out
along that triangle's normal n by a penalty spring-damper that only pushes, with Coulomb
friction like the floor's:

    h = (p - x_0) . n  the particle's height over the triangle (x_0, x_1, x_2), for p
        projecting inside it and -band < h < margin;  depth = margin - h;
    N = max(0, kc depth - cc v_n),  v_n = (v_p - v_q) . n,  v_q = sum_i w_i v_i;
    F = N n - mu N v_t / sqrt(|v_t|^2 + eps^2),  v_t = v_p - v_q - v_n n;
    f_p += F,  f_i -= w_i F  (w: the projection's barycentric weights).

The push begins `margin` outside the face (5 % of the shortest cell edge), so that a particle
meeting a face at the tested speeds (up to 10 m/s) never gets inside: a resting body floats
that far above the one it rests on, less its weight over the stiffness. The total force is
zero (momentum is conserved) and the normal force acts along the line from the contact point
to the particle (no torque); friction's couple, between the particle and its projection, is
cancelled by forces along n on the vertices that sum to zero. Behind a voxel body's outer face
lies its own cell, so with `band` (half the shortest cell edge) below the cell size a particle
within the band is inside that body. Every env holds the same scene: a candidate (a particle
against a triangle of another component) is evaluated branch-free across the envs of a chunk,
after a broad phase that skips what is apart in every env of the chunk: pairs of components by
their boxes (widened to what their faces and edges can reach, see _widen), then, through each
component's bounding-box trees (over its triangles, edges and particles; built once from the
rest shape, refitted every substep while another component is near), groups of particles
against groups of triangles, and each particle against the prism of points a triangle can push
(its box), so that the work grows with the particles in contact, not with the product of the
bodies' sizes.

A sheet's cells (a cloth's `sheet_faces`, split the same way) have no volume behind them:
they push the particles of other components' volumes from either side, within `margin` of
the sheet, each over its own quad only (they tile the sheet: a point over a grid line or a
particle has one cell, not two or six). A particle is pushed to the side its body's centre
(its component's bounding box's) is on, not the side it is on: a coarse cloth wrapping a
cube cannot bend at the cube's corners, and its cells, tilting up round the cube, come to
pass over its bottom corners, which the side they were on would then push on through. That
is right for convex bodies; a concave body with a sheet through its hollow may be pushed to
the wrong side. A body's corner right under a sheet's particle, where the cloth is tented
over it, changes cells as the particle moves, and with them the push's direction: a light
cloth draped so jitters at a few cm/s at large steps (leaving the cells out near the
sheet's particles stopped that, but let corners landing there sink through). Only volumes'
particles meet a sheet: a rope's or another cloth's have no faces for the sheet's particles
to meet, and with cells reaching past their edges, as a volume's faces do, two cloths
stacked grid on grid pushed each particle by the six cells round the one beneath it, six
times the stiffness and damping, and went partly through; they pass through each other. A
sheet's edges do not meet other edges (see Simulator).

Edges of the outer faces push each other apart too, along the line between their closest
points, when they come within `margin` (a cube resting crosswise on another's edges has no
particle over a face), with friction, where the closest points are inside both edges
(parallel edges are left to the faces); friction's couple between the two closest points is
cancelled as the faces' is. Not handled: particles deeper than `band`, and
self-contact of one component (a cloth's too).
"""

from __future__ import annotations

import numpy as np
from numba import njit, typeof, types, uint64
from numba.extending import overload

from msenv.physics.kernels.addresses import call_at

from msenv.physics.kernels.layout import (CONTACT_BAND, CONTACT_C, CONTACT_K, CONTACT_MARGIN,
                                          CONTACT_MU, FRICTION_V, INNER, INNER_DISTINCT, JIT,
                                          add_spill, row)


SHEET = 2
"""added to a sheet's triangles' kind (the 4th column of the triangles; 0 or 1 for the first
or second half of a quad): two-sided, nothing behind"""

TOLERANCE = 0.01
"""how far (in barycentric weight, a fraction of the triangle's size) a face reaches past its
edges: a corner resting on a corner, as in an aligned stack, stays over a face as it moves by
rounding; well below margin / cell edge (0.05), so that a face never pushes a particle that
rests on the next face sideways"""


# The contact buffer: NUM_ARRAYS flat (rows, P) arrays (one buffer that contact_arrays cuts
# up), each with its own row streams, so that every vectorized loop over envs stores to arrays
# LLVM knows to be distinct (stores to many rows of one array need run-time overlap checks,
# too many to vectorize at all).
LOW_X, LOW_Y, LOW_Z, HIGH_X, HIGH_Y, HIGH_Z = range(6)
"""boxes: rows 0..K components, K..K + T triangles (their prisms), then E edges, then the
M tree nodes"""
FRAMES = 6
"""then 4 arrays of T rows, the triangles' frames (triangle_frame), indexed by these:"""
NORMAL_X, NORMAL_Y, NORMAL_Z, INVERSE_AREA = range(4)
SPILL = 10
"""then 12 arrays of (P,): one candidate's forces on its four particles, before they are
added (_face_forces keeps its face_projection in the first six until the law replaces it
with the forces; nothing adds them before that). add_contact hands each helper only the
group it uses (boxes, frames or spill): every array of a tuple argument is a dozen scalars
at each call and in each callee's entry."""
NUM_ARRAYS = SPILL + 12


LEAF = 8
"""most triangles (or edges) in a leaf of a component's bounding-box tree"""

ENV_BY_ENV = 8
"""below this many envs in a chunk, the box helpers (_bounds, _edge_boxes, _refit) loop env
by env, their running minima and maxima in registers: a vector loop's set-up costs a single
env more than its one iteration"""


def buffer_rows(components: int, triangles: int, edges: int, nodes: int) -> list[int]:
    """Rows of each of the contact buffer's NUM_ARRAYS arrays (each row P long): boxes of the
    components, triangles, edges and tree nodes, then the triangles' frames, then spills."""
    return [components + triangles + edges + nodes] * 6 + [triangles] * 4 + [1] * 12


def bounding_trees(centers: np.ndarray, start: np.ndarray):
    """Each component's bounding-box tree over its items (triangles or edges), built once
    from their rest centres and refitted by the kernel every substep (the items move, the
    tree's shape does not): split at the median along the centres' longest extent down to
    LEAF items.

    centers: (I, 3); start: (K + 1,) component c's items are start[c]..start[c + 1]. Returns
    (order, nodes, node_start): the items' order that makes every node's items contiguous,
    nodes (M, 3) int64 = (first item, last item + 1, the node after its subtree), in depth-
    first order so that a node's children follow it; component c's are node_start[c]..
    node_start[c + 1]."""
    order = np.arange(len(centers))
    nodes: list[list[int]] = []
    node_start = [0]

    def split(first: int, last: int) -> None:
        me = len(nodes)
        nodes.append([first, last, 0])
        if last - first > LEAF:
            items = order[first:last]
            points = centers[items]
            axis = int(np.argmax(points.max(axis=0) - points.min(axis=0)))
            order[first:last] = items[np.argsort(points[:, axis], kind="stable")]
            middle = (first + last) // 2
            split(first, middle)
            split(middle, last)
        nodes[me][2] = len(nodes)

    for c in range(len(start) - 1):
        if start[c + 1] > start[c]:
            split(int(start[c]), int(start[c + 1]))
        node_start.append(len(nodes))
    return (order, np.array(nodes, dtype=np.int64).reshape(-1, 3),
            np.array(node_start, dtype=np.int64))


def scene_trees(rest, triangles, triangle_start, edges, edge_start, members, member_start):
    """The bounding-box trees of every component's triangles, edges and particles (members),
    from the rest positions: (orders, nodes, node_start), orders being the three item orders
    that the trees need (bounding_trees), nodes all trees' nodes in one (M, 3) array (their
    skip pointers global), node_start (3, K + 1) the triangle, edge and particle trees'
    starts, component by component."""
    orders, parts, starts, offset = [], [], [], 0
    for centers, start in ((rest[triangles[:, :3]].mean(axis=1), triangle_start),
                           (rest[edges].mean(axis=1), edge_start), (rest[members], member_start)):
        order, nodes, node_start = bounding_trees(centers, start)
        nodes[:, 2] += offset
        orders.append(order)
        parts.append(nodes)
        starts.append(node_start + offset)
        offset += len(nodes)
    return orders, np.concatenate(parts), np.array(starts, dtype=np.int64)


@njit(**INNER_DISTINCT)
def _bounds(x, members, first, last, nb, b0, m, boxes, box):
    """Box `box` = (min, max) over particles members[first:last] (env by env below
    ENV_BY_ENV envs)."""
    r = row(box, nb, b0)
    if m < ENV_BY_ENV:
        for b in range(m):
            for axis in range(3):
                low, high = boxes[LOW_X + axis], boxes[HIGH_X + axis]
                lowest = highest = x[row(3 * members[first] + axis, nb, b0) + b]
                for k in range(first + 1, last):
                    value = x[row(3 * members[k] + axis, nb, b0) + b]
                    # as the vector loop below, in its order (+ 0.0 stores a -0.0 as 0.0)
                    lowest = min(lowest, value) + 0.0
                    highest = max(highest, value) + 0.0
                low[r + b], high[r + b] = lowest, highest
        return
    for axis in range(3):
        low, high = boxes[LOW_X + axis], boxes[HIGH_X + axis]
        start = row(3 * members[first] + axis, nb, b0)
        for b in range(m):
            low[r + b] = x[start + b]
            high[r + b] = x[start + b]
        for k in range(first + 1, last):
            s = row(3 * members[k] + axis, nb, b0)
            for b in range(m):
                low[r + b] = min(low[r + b], x[s + b]) + 0.0  # see layout.py
                high[r + b] = max(high[r + b], x[s + b]) + 0.0


@njit(inline="always", **JIT)
def _envs_inside(boxes, r, px, py, pz, m, x):
    """In how many of the chunk's m envs the point (rows px, py, pz of x) lies inside the box
    at row r."""
    lx, ly, lz = boxes[LOW_X], boxes[LOW_Y], boxes[LOW_Z]
    hx, hy, hz = boxes[HIGH_X], boxes[HIGH_Y], boxes[HIGH_Z]
    count = 0
    for b in range(m):
        inside = ((x[px + b] >= lx[r + b]) & (x[px + b] <= hx[r + b])
                  & (x[py + b] >= ly[r + b]) & (x[py + b] <= hy[r + b])
                  & (x[pz + b] >= lz[r + b]) & (x[pz + b] <= hz[r + b]))
        count += 1 if inside else 0
    return count


@njit(**INNER_DISTINCT)
def _inside_boxes(boxes, first, count, px, py, pz, nb, b0, m, x):
    """Bit i (i < count <= LEAF) set if the point (rows px, py, pz of x) lies inside box
    first + i in some env. One call for a leaf's boxes, not one each: a call passes some
    seventy scalars (the six box arrays'), as many as a single env's whole test."""
    mask = 0
    for i in range(count):
        if _envs_inside(boxes, row(first + i, nb, b0), px, py, pz, m, x) > 0:
            mask |= 1 << i
    return mask


@njit(**INNER_DISTINCT)
def _members_inside(boxes, box, members, first, count, nb, b0, m, x):
    """Bit k (k < count <= LEAF) set if particle members[first + k] lies inside box `box` in
    some env: a particle leaf's members against one box in one call, not one call each."""
    mask = 0
    r = row(box, nb, b0)
    for k in range(count):
        px = row(3 * members[first + k], nb, b0)
        if _envs_inside(boxes, r, px, px + uint64(nb), px + uint64(2 * nb), m, x) > 0:
            mask |= 1 << k
    return mask


@njit(**INNER_DISTINCT)
def _near_boxes(boxes, first, second, count, nb, b0, m, margin):
    """Bit i (i < count <= LEAF) set if the boxes `first` and second + i come within margin
    of each other in some env; with count 1, 0 means the two boxes are apart in every env."""
    mask = 0
    r = row(first, nb, b0)
    lx, ly, lz = boxes[LOW_X], boxes[LOW_Y], boxes[LOW_Z]
    hx, hy, hz = boxes[HIGH_X], boxes[HIGH_Y], boxes[HIGH_Z]
    for i in range(count):
        s = row(second + i, nb, b0)
        touching = 0
        for b in range(m):
            overlap = ((lx[r + b] <= hx[s + b] + margin) & (lx[s + b] <= hx[r + b] + margin)
                       & (ly[r + b] <= hy[s + b] + margin) & (ly[s + b] <= hy[r + b] + margin)
                       & (lz[r + b] <= hz[s + b] + margin) & (lz[s + b] <= hz[r + b] + margin))
            touching += 1 if overlap else 0
        if touching > 0:
            mask |= 1 << i
    return mask


@njit(**INNER_DISTINCT)
def _widen(boxes, box, nb, b0, m, reach):
    """Box `box` (a component's particles') widened by `reach` (margin, with _prism_boxes'
    slack) and twice TOLERANCE times its largest extent (a triangle's corners reach
    TOLERANCE (2 q_i - q_j - q_k) past it): all that its faces' prisms can push outwards and
    its edges can touch, unless a face is turned so far (a body crushed inside out) that the
    band behind it leaves the box: padding by the band as well made piles of bodies much
    slower in contact (the git log has the figure). A pair culled in a single run but evaluated in
    a batch, because another env of its chunk touches, would step that env unlike its single
    run."""
    r = row(box, nb, b0)
    lx, ly, lz = boxes[LOW_X], boxes[LOW_Y], boxes[LOW_Z]
    hx, hy, hz = boxes[HIGH_X], boxes[HIGH_Y], boxes[HIGH_Z]
    for b in range(m):
        pad = reach + 2.0 * TOLERANCE * max(hx[r + b] - lx[r + b], hy[r + b] - ly[r + b],
                                            hz[r + b] - lz[r + b])
        lx[r + b] -= pad
        ly[r + b] -= pad
        lz[r + b] -= pad
        hx[r + b] += pad
        hy[r + b] += pad
        hz[r + b] += pad


@njit(inline="always", **JIT)
def _row_min(dst, src, m):
    """dst[b] = min(dst[b], src[b]) for b < m, dst and src two rows of one array, sliced: so
    sliced, LLVM can check that they do not overlap and vectorize the loop (indexed by row
    offsets it cannot, and ran it scalar). + 0.0: an unconditional store, see layout.py."""
    for b in range(m):
        dst[b] = min(dst[b], src[b]) + 0.0


@njit(inline="always", **JIT)
def _row_max(dst, src, m):
    """dst[b] = max(dst[b], src[b]), as _row_min."""
    for b in range(m):
        dst[b] = max(dst[b], src[b]) + 0.0


@njit(inline="always", **JIT)
def _row_copy(dst, src, m):
    """dst[b] = src[b], as _row_min."""
    for b in range(m):
        dst[b] = src[b]


@njit(**INNER_DISTINCT)
def _refit(nodes, first_node, last_node, node_box, item_box, boxes, nb, b0, m):
    """The boxes of a component's tree nodes, children before parents: each the union of its
    sources, a leaf's items (rows item_box + nodes[i, 0] .. item_box + nodes[i, 1] - 1) or an
    inner node's two children (rows node_box + i + 1 and node_box + nodes[i + 1, 2]; the rows
    between hold the first's subtree). The union is written once, here, for both kinds of
    node: a call of its own per node passed the six box arrays (some forty scalars), more
    than a single env's union costs. Below ENV_BY_ENV envs one loop over the six arrays, env
    by env."""
    lx, ly, lz = boxes[LOW_X], boxes[LOW_Y], boxes[LOW_Z]
    hx, hy, hz = boxes[HIGH_X], boxes[HIGH_Y], boxes[HIGH_Z]
    for i in range(last_node - 1, first_node - 1, -1):
        r = row(node_box + i, nb, b0)
        leaf = nodes[i, 2] == i + 1
        count = nodes[i, 1] - nodes[i, 0] if leaf else 2
        for j in range(count):
            if leaf:
                s = row(item_box + nodes[i, 0] + j, nb, b0)
            elif j == 0:
                s = row(node_box + i + 1, nb, b0)
            else:
                s = row(node_box + nodes[i + 1, 2], nb, b0)
            if m < ENV_BY_ENV:
                for b in range(m):
                    if j == 0:
                        lx[r + b], ly[r + b], lz[r + b] = lx[s + b], ly[s + b], lz[s + b]
                        hx[r + b], hy[r + b], hz[r + b] = hx[s + b], hy[s + b], hz[s + b]
                    else:
                        lx[r + b] = min(lx[r + b], lx[s + b])
                        ly[r + b] = min(ly[r + b], ly[s + b])
                        lz[r + b] = min(lz[r + b], lz[s + b])
                        hx[r + b] = max(hx[r + b], hx[s + b])
                        hy[r + b] = max(hy[r + b], hy[s + b])
                        hz[r + b] = max(hz[r + b], hz[s + b])
                continue
            for axis in range(6):  # a box's six arrays (LOW_X..HIGH_Z), one loop each
                a = boxes[axis]
                if j == 0:
                    _row_copy(a[r:r + m], a[s:s + m], m)
                elif axis < 3:
                    _row_min(a[r:r + m], a[s:s + m], m)
                else:
                    _row_max(a[r:r + m], a[s:s + m], m)


@njit(inline="always", **JIT)
def triangle_frame(q0, q1, q2):
    """A triangle's unit normal (right-handed q0, q1, q2) and the inverse of twice its area."""
    e1 = (q1[0] - q0[0], q1[1] - q0[1], q1[2] - q0[2])
    e2 = (q2[0] - q0[0], q2[1] - q0[1], q2[2] - q0[2])
    nx = e1[1] * e2[2] - e1[2] * e2[1]
    ny = e1[2] * e2[0] - e1[0] * e2[2]
    nz = e1[0] * e2[1] - e1[1] * e2[0]
    inv = 1.0 / np.sqrt(nx * nx + ny * ny + nz * nz)
    return nx * inv, ny * inv, nz * inv, inv


@njit(inline="always", **JIT)
def _prism_span(c0, c1, c2, normal, margin, band, slack):
    """(low, high) along one axis of _prism_boxes' box: corners c_i, normal component."""
    w0 = c0 + TOLERANCE * (2.0 * c0 - c1 - c2)
    w1 = c1 + TOLERANCE * (2.0 * c1 - c0 - c2)
    w2 = c2 + TOLERANCE * (2.0 * c2 - c0 - c1)
    outside, inside = margin * normal, -band * normal
    return (min(w0, w1, w2) + min(outside, inside) - slack,
            max(w0, w1, w2) + max(outside, inside) + slack)


@njit(**INNER_DISTINCT)
def _prism_boxes(x, triangles, first, last, boxes, base, frames, nb, b0, m, margin, band):
    """For each triangle t in first..last: its frame (row t of the frames) = triangle_frame,
    and box base + t the bounding box of the points that face_projection can find in contact
    with it: the prism over the triangle widened by TOLERANCE (corners q_i + TOLERANCE
    (2 q_i - q_j - q_k)), from `band` inside (`margin` behind a sheet's) to `margin` outside
    along its normal. Tight, unlike the corners' box padded all round: a side face's prism
    leaves out the particles resting on the top face. (One call for a component's triangles,
    not one each: in a single env, a call costs more than the box.)"""
    n1, n2 = uint64(nb), uint64(2 * nb)
    fx, fy, fz, fa = frames[NORMAL_X], frames[NORMAL_Y], frames[NORMAL_Z], frames[INVERSE_AREA]
    lx, ly, lz = boxes[LOW_X], boxes[LOW_Y], boxes[LOW_Z]
    hx, hy, hz = boxes[HIGH_X], boxes[HIGH_Y], boxes[HIGH_Z]
    slack = 1e-3 * margin  # rounding: the box must hold every point the exact test accepts
    for t in range(first, last):
        reach = margin if triangles[t, 3] >= SHEET else band  # behind the face
        r0 = row(3 * triangles[t, 0], nb, b0)
        r1 = row(3 * triangles[t, 1], nb, b0)
        r2 = row(3 * triangles[t, 2], nb, b0)
        fr, r = row(t, nb, b0), row(base + t, nb, b0)
        for b in range(m):
            q0 = (x[r0 + b], x[r0 + n1 + b], x[r0 + n2 + b])
            q1 = (x[r1 + b], x[r1 + n1 + b], x[r1 + n2 + b])
            q2 = (x[r2 + b], x[r2 + n1 + b], x[r2 + n2 + b])
            nx, ny, nz, inv = triangle_frame(q0, q1, q2)
            fx[fr + b], fy[fr + b], fz[fr + b], fa[fr + b] = nx, ny, nz, inv
            lx[r + b], hx[r + b] = _prism_span(q0[0], q1[0], q2[0], nx, margin, reach, slack)
            ly[r + b], hy[r + b] = _prism_span(q0[1], q1[1], q2[1], ny, margin, reach, slack)
            lz[r + b], hz[r + b] = _prism_span(q0[2], q1[2], q2[2], nz, margin, reach, slack)


@njit(**INNER_DISTINCT)
def _edge_boxes(x, edges, first, last, boxes, edge_box, nb, b0, m):
    """Box edge_box + e = the bounding box of edge e's two ends, for e in first..last (one
    call for a component's edges, as _prism_boxes; env by env below ENV_BY_ENV envs)."""
    if m < ENV_BY_ENV:
        for b in range(m):
            for e in range(first, last):
                r = row(edge_box + e, nb, b0)
                for axis in range(3):
                    p0 = x[row(3 * edges[e, 0] + axis, nb, b0) + b]
                    p1 = x[row(3 * edges[e, 1] + axis, nb, b0) + b]
                    boxes[LOW_X + axis][r + b] = min(p0, p1)
                    boxes[HIGH_X + axis][r + b] = max(p0, p1)
        return
    for axis in range(3):
        low, high = boxes[LOW_X + axis], boxes[HIGH_X + axis]
        for e in range(first, last):
            r = row(edge_box + e, nb, b0)
            s0, s1 = row(3 * edges[e, 0] + axis, nb, b0), row(3 * edges[e, 1] + axis, nb, b0)
            for b in range(m):
                low[r + b] = min(x[s0 + b], x[s1 + b])
                high[r + b] = max(x[s0 + b], x[s1 + b])


@njit(inline="always", **JIT)
def face_projection(p, q0, q1, q2, frame, margin, band, kind, centre):
    """The particle's height over the triangle, the barycentric weights of its projection,
    the side it is pushed to (-1: behind a sheet's triangle, else 1), and whether it is in
    contact: over the triangle, its height on that side within margin outside to band inside
    (a sheet's: to margin inside, over its own quad), to the side the particle's body's centre
    (`centre`: its bounding box's) is on. (face_walk gives a sheet volumes' particles only.)"""
    nx, ny, nz, inv = frame  # triangle_frame's, computed once per substep
    e1 = (q1[0] - q0[0], q1[1] - q0[1], q1[2] - q0[2])
    e2 = (q2[0] - q0[0], q2[1] - q0[1], q2[2] - q0[2])
    rx, ry, rz = p[0] - q0[0], p[1] - q0[1], p[2] - q0[2]
    height = rx * nx + ry * ny + rz * nz
    # Barycentric weights of the projection p - height n in the triangle's plane.
    sx, sy, sz = rx - height * nx, ry - height * ny, rz - height * nz
    w2 = ((e1[1] * sz - e1[2] * sy) * nx + (e1[2] * sx - e1[0] * sz) * ny
          + (e1[0] * sy - e1[1] * sx) * nz) * inv
    w1 = ((sy * e2[2] - sz * e2[1]) * nx + (sz * e2[0] - sx * e2[2]) * ny
          + (sx * e2[1] - sy * e2[0]) * nz) * inv
    w0 = 1.0 - w1 - w2
    # The outer edges count to the triangle, and a little past them (TOLERANCE); the quad's
    # diagonal (w1 = 0 in the first triangle, w2 = 0 in the second) to the first only, and
    # exactly, so that no point of the quad counts twice or falls between its triangles.
    first = (kind & 1) == 0
    sheet = kind >= SHEET
    on_face = ((w0 >= -TOLERANCE) & (w1 >= (0.0 if first else -TOLERANCE))
               & ((w2 >= -TOLERANCE) if first else (w2 > 0.0)))
    # A sheet's cells tile it: each holds its quad's (s, t) in [0, 1) x [0, 1) exactly (its
    # first triangle s >= t: w0 > 0, w1 >= 0, w2 >= 0; its second t > s: w0 > 0, w1 >= 0,
    # w2 > 0), so that a point over a grid line or a particle has one cell, not two or six.
    on_cell = (w0 > 0.0) & (w1 >= 0.0) & ((w2 >= 0.0) if first else (w2 > 0.0))
    toward = (centre[0] - p[0]) * nx + (centre[1] - p[1]) * ny + (centre[2] - p[2]) * nz
    side = -1.0 if sheet & (toward < 0.0) else 1.0
    reach = margin if sheet else band  # how far past the face it still pushes
    within = ((on_cell if sheet else on_face)
              & (side * height < margin) & (side * height > -reach))
    return height, w0, w1, w2, side, within


@njit(inline="always", **JIT)
def contact_law(q0, q1, q2, vp, v0, v1, v2, frame, kc, cc, mu, eps2, margin, projection):
    """The contact forces between a particle (velocity vp) and a triangle q0, q1, q2 (vertex
    velocities v0, v1, v2; `frame` its triangle_frame), all tuples of scalars, given the
    particle's face_projection on it: the particle's force F and the three vertices' (12
    numbers, summing to zero), all zero unless the particle is inside within the band (a
    sheet's: pushed to the side face_projection gives)."""
    e1 = (q1[0] - q0[0], q1[1] - q0[1], q1[2] - q0[2])
    e2 = (q2[0] - q0[0], q2[1] - q0[1], q2[2] - q0[2])
    nx, ny, nz, inv = frame
    height, w0, w1, w2, side, within = projection
    depth = margin - side * height  # the push begins `margin` outside the face
    ux = vp[0] - (w0 * v0[0] + w1 * v1[0] + w2 * v2[0])
    uy = vp[1] - (w0 * v0[1] + w1 * v1[1] + w2 * v2[1])
    uz = vp[2] - (w0 * v0[2] + w1 * v1[2] + w2 * v2[2])
    vn = ux * nx + uy * ny + uz * nz
    push = kc * depth - cc * side * vn
    normal = push if within & (push > 0.0) else 0.0  # along side * n
    tx, ty, tz = ux - vn * nx, uy - vn * ny, uz - vn * nz
    slip = mu * normal / np.sqrt(tx * tx + ty * ty + tz * tz + eps2)
    # Friction acts on the particle at p and back on the face at its projection q, height
    # n apart: a couple height n x F_t. Forces lambda_i n on the vertices, lambda being the
    # change of the barycentric weights over delta = height F_t (they sum to 0), give the
    # opposite couple, so that angular momentum is kept too.
    dx, dy, dz = -height * slip * tx, -height * slip * ty, -height * slip * tz
    l1 = ((dy * e2[2] - dz * e2[1]) * nx + (dz * e2[0] - dx * e2[2]) * ny
          + (dx * e2[1] - dy * e2[0]) * nz) * inv
    l2 = ((e1[1] * dz - e1[2] * dy) * nx + (e1[2] * dx - e1[0] * dz) * ny
          + (e1[0] * dy - e1[1] * dx) * nz) * inv
    l0 = -l1 - l2
    along = side * normal
    fx, fy, fz = along * nx - slip * tx, along * ny - slip * ty, along * nz - slip * tz
    return _only(normal > 0.0, (fx, fy, fz, l0 * nx - w0 * fx, l0 * ny - w0 * fy,
                                l0 * nz - w0 * fz, l1 * nx - w1 * fx, l1 * ny - w1 * fy,
                                l1 * nz - w1 * fz, l2 * nx - w2 * fx, l2 * ny - w2 * fy,
                                l2 * nz - w2 * fz))


@njit(inline="always", **JIT)
def _only(touching, f):
    """The 12 forces f where `touching`, else exact zeros: a pair evaluated in an env where it
    does not touch (because it does in another env of the chunk) must add nothing, not
    0 * inf = NaN from a triangle crushed flat there, so that a batch steps each env as a
    run of its own would."""
    return (f[0] if touching else 0.0, f[1] if touching else 0.0, f[2] if touching else 0.0,
            f[3] if touching else 0.0, f[4] if touching else 0.0, f[5] if touching else 0.0,
            f[6] if touching else 0.0, f[7] if touching else 0.0, f[8] if touching else 0.0,
            f[9] if touching else 0.0, f[10] if touching else 0.0, f[11] if touching else 0.0)


@njit(inline="always", **JIT)
def edge_closest(p0, p1, q0, q1, margin):
    """The closest points of edges p0-p1 and q0-q1 (3-tuples): (s, t, c, distance, close,
    a, b, e, denominator, crossing), c being the vector from the second's closest point to the
    first's, `close` whether they are within margin with both points inside their edges."""
    d1 = (p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2])
    d2 = (q1[0] - q0[0], q1[1] - q0[1], q1[2] - q0[2])
    r = (p0[0] - q0[0], p0[1] - q0[1], p0[2] - q0[2])
    a = d1[0] * d1[0] + d1[1] * d1[1] + d1[2] * d1[2]
    e = d2[0] * d2[0] + d2[1] * d2[1] + d2[2] * d2[2]
    b = d1[0] * d2[0] + d1[1] * d2[1] + d1[2] * d2[2]
    c = d1[0] * r[0] + d1[1] * r[1] + d1[2] * r[2]
    g = d2[0] * r[0] + d2[1] * r[1] + d2[2] * r[2]
    denominator = a * e - b * b
    # Parallel edges meet end to face or not at all, and their closest points are ill-defined:
    # left to the faces.
    crossing = denominator > 1e-4 * a * e  # apart by more than about half a degree
    s = (b * g - c * e) / denominator if crossing else 0.0
    t = (a * g - b * c) / denominator if crossing else 0.0
    interior = crossing & (s > 0.0) & (s < 1.0) & (t > 0.0) & (t < 1.0)
    cx = r[0] + s * d1[0] - t * d2[0]
    cy = r[1] + s * d1[1] - t * d2[1]
    cz = r[2] + s * d1[2] - t * d2[2]
    distance = np.sqrt(cx * cx + cy * cy + cz * cz)
    close = interior & (distance < margin)
    return s, t, (cx, cy, cz), distance, close, a, b, e, denominator, crossing, d1, d2


@njit(inline="always", **JIT)
def edge_law(p0, p1, q0, q1, u0, u1, w0, w1, kc, cc, mu, eps2, margin):
    """The push between two edges p0-p1 and q0-q1 (end velocities u0, u1 and w0, w1; all
    3-tuples) that come within `margin` of each other: along the line between their closest
    points, with friction. The forces on the four ends (12 numbers: p0, p1, q0, q1), which
    keep momentum and angular momentum."""
    s, t, cv, distance, close, a, b, e, denominator, crossing, d1, d2 = edge_closest(
        p0, p1, q0, q1, margin)
    inv = 1.0 / distance if distance > 0.0 else 0.0
    nx, ny, nz = cv[0] * inv, cv[1] * inv, cv[2] * inv
    ux = u0[0] + s * (u1[0] - u0[0]) - w0[0] - t * (w1[0] - w0[0])
    uy = u0[1] + s * (u1[1] - u0[1]) - w0[1] - t * (w1[1] - w0[1])
    uz = u0[2] + s * (u1[2] - u0[2]) - w0[2] - t * (w1[2] - w0[2])
    vn = ux * nx + uy * ny + uz * nz
    push = kc * (margin - distance) - cc * vn
    normal = push if close & (push > 0.0) else 0.0
    tx, ty, tz = ux - vn * nx, uy - vn * ny, uz - vn * nz
    slip = mu * normal / np.sqrt(tx * tx + ty * ty + tz * tz + eps2)
    fx, fy, fz = normal * nx - slip * tx, normal * ny - slip * ty, normal * nz - slip * tz
    # Friction acts at two points `distance` apart along n: a couple distance n x F_t, which
    # pairs of opposite forces along n on each edge's ends (lam, kap) cancel: lam d1 + kap d2
    # = distance F_t, solved in the edges' plane.
    f1 = -slip * (tx * d1[0] + ty * d1[1] + tz * d1[2]) * distance
    f2 = -slip * (tx * d2[0] + ty * d2[1] + tz * d2[2]) * distance
    lam = (e * f1 - b * f2) / denominator if crossing else 0.0
    kap = (a * f2 - b * f1) / denominator if crossing else 0.0
    return _only(normal > 0.0, ((1.0 - s) * fx - lam * nx, (1.0 - s) * fy - lam * ny,
                                (1.0 - s) * fz - lam * nz, s * fx + lam * nx, s * fy + lam * ny,
                                s * fz + lam * nz, (t - 1.0) * fx - kap * nx,
                                (t - 1.0) * fy - kap * ny, (t - 1.0) * fz - kap * nz,
                                -t * fx + kap * nx, -t * fy + kap * ny, -t * fz + kap * nz))


@njit(inline="always", **JIT)
def _point(a, r, nb, b):
    """(x, y, z) of the particle at row r of flat (N, 3, P) array a, body b."""
    return a[r + b], a[r + uint64(nb) + b], a[r + uint64(2 * nb) + b]


@njit(inline="always", **JIT)
def _frame(frames, fr, b):
    """Triangle frame (nx, ny, nz, 1 / (2 area)) at row fr, body b."""
    return (frames[NORMAL_X][fr + b], frames[NORMAL_Y][fr + b], frames[NORMAL_Z][fr + b],
            frames[INVERSE_AREA][fr + b])


@njit(inline="always", **JIT)
def _chunk_spill(buffer, b0):
    """The 12 spill arrays of the contact buffer from body b0 on: indexed from the chunk's
    first body, as layout.add_spill takes them (a signed index b0 + b would make LLVM gather
    and scatter, for numba's negative-index wraparound)."""
    s = buffer[SPILL:]
    return (s[0][b0:], s[1][b0:], s[2][b0:], s[3][b0:], s[4][b0:], s[5][b0:], s[6][b0:],
            s[7][b0:], s[8][b0:], s[9][b0:], s[10][b0:], s[11][b0:])


@njit(inline="always", **JIT)
def _spill(spill, b, forces):
    """One env's 12 contact forces into the spill arrays (written out: a tuple index that
    varies would not vectorize)."""
    spill[0][b], spill[1][b], spill[2][b] = forces[0], forces[1], forces[2]
    spill[3][b], spill[4][b], spill[5][b] = forces[3], forces[4], forces[5]
    spill[6][b], spill[7][b], spill[8][b] = forces[6], forces[7], forces[8]
    spill[9][b], spill[10][b], spill[11][b] = forces[9], forces[10], forces[11]


@njit(**INNER_DISTINCT)
def _edge_hits(x, rp0, rp1, rq0, rq1, nb, m, margin):
    """In how many envs the edges at rows rp0-rp1 and rq0-rq1 are in contact."""
    touching = 0
    for b in range(m):
        hit = edge_closest(_point(x, rp0, nb, b), _point(x, rp1, nb, b),
                           _point(x, rq0, nb, b), _point(x, rq1, nb, b), margin)[4]
        touching += 1 if hit else 0
    return touching


@njit(**INNER_DISTINCT)
def _edge_forces(x, v, spill, rp0, rp1, rq0, rq1, nb, b0, m, kc, cc, mu, eps2, margin):
    """edge_law's forces on the ends of edges rp0-rp1 and rq0-rq1, in every env, spilled."""
    for b in range(m):
        _spill(spill, b, edge_law(
            _point(x, rp0, nb, b), _point(x, rp1, nb, b), _point(x, rq0, nb, b),
            _point(x, rq1, nb, b), _point(v, rp0, nb, b), _point(v, rp1, nb, b),
            _point(v, rq0, nb, b), _point(v, rq1, nb, b), kc, cc, mu, eps2, margin))


@njit(**INNER_DISTINCT)
def _face_forces(x, v, frames, spill, boxes, p, r0, r1, r2, fr, nb, b0, m, kc, cc, mu, eps2,
                 margin, band, kind, own):
    """contact_law's forces on the particle at row p and the triangle's corners, spilled, in
    every env; in how many envs they touch. own: the box row of the particle's component,
    whose centre only a sheet's triangle uses; a face's loads it too, so that
    face_projection's code is compiled once, not once for each kind (a few seconds of the
    first step).

    First face_projection in every env, kept in the spill arrays, then the law only if it
    finds the particle within the band in some env: a candidate passes its prism's box if
    it does in one env of the chunk, and then mostly touches in none (in Carrier's and
    Pusher's batches, most candidates passed so touch in no env, and the law's square root
    and division there cost more than the walk's tests). A pair outside in every env adds
    nothing either way, so the forces are unchanged. (The projection is kept rather than
    computed again in the law, so that a scene's first step compiles its code once.)"""
    r = row(own, nb, b0)
    lx, ly, lz = boxes[LOW_X], boxes[LOW_Y], boxes[LOW_Z]
    hx, hy, hz = boxes[HIGH_X], boxes[HIGH_Y], boxes[HIGH_Z]
    within = 0
    for b in range(m):
        centre = (0.5 * (lx[r + b] + hx[r + b]), 0.5 * (ly[r + b] + hy[r + b]),
                  0.5 * (lz[r + b] + hz[r + b]))
        height, w0, w1, w2, side, inside = face_projection(
            _point(x, p, nb, b), _point(x, r0, nb, b), _point(x, r1, nb, b),
            _point(x, r2, nb, b), _frame(frames, fr, b), margin, band, kind, centre)
        spill[0][b], spill[1][b], spill[2][b], spill[3][b] = height, w0, w1, w2
        spill[4][b], spill[5][b] = side, 1.0 if inside else 0.0
        within += 1 if inside else 0
    if within == 0:
        return 0
    touching = 0
    for b in range(m):
        projection = (spill[0][b], spill[1][b], spill[2][b], spill[3][b], spill[4][b],
                      spill[5][b] != 0.0)
        forces = contact_law(
            _point(x, r0, nb, b), _point(x, r1, nb, b), _point(x, r2, nb, b),
            _point(v, p, nb, b), _point(v, r0, nb, b), _point(v, r1, nb, b),
            _point(v, r2, nb, b), _frame(frames, fr, b), kc, cc, mu, eps2, margin, projection)
        _spill(spill, b, forces)
        touching += 1 if forces[0] != 0.0 or forces[1] != 0.0 or forces[2] != 0.0 else 0
    return touching


@njit(inline="always", **JIT)
def _laws(prm):
    """The contact law's constants: kc, cc, mu, eps^2, margin, band."""
    return (prm[CONTACT_K], prm[CONTACT_C], prm[CONTACT_MU], prm[FRICTION_V] * prm[FRICTION_V],
            prm[CONTACT_MARGIN], prm[CONTACT_BAND])


@njit(inline="always", **JIT)
def _box_rows(topology):
    """The first box rows of the triangles, the edges and the tree nodes (see LOW_X)."""
    base = topology[9].shape[0] - 1  # after the components'
    edge_box = base + topology[6].shape[0]
    return base, edge_box, edge_box + topology[10].shape[0]


@njit(**INNER)
def face_walk(state, topology, prm, nb, b0, b1, f, buffer, a, c):
    """The pushes between component a's particles and component c's triangles (their boxes
    and frames as add_contact left them): each leaf of a's particle tree walks c's triangle
    tree down to the leaves whose boxes meet its own in some env."""
    x, v = state[0], state[1]
    triangles, members, nodes, node_start = topology[6], topology[8], topology[12], topology[13]
    kc, cc, mu, eps2, margin, band = _laws(prm)
    base, _, node_box = _box_rows(topology)
    m = uint64(b1 - b0)
    boxes, frames = buffer[:FRAMES], buffer[FRAMES:SPILL]
    spill = _chunk_spill(buffer, b0)
    triangle_start = topology[7]
    # A component has outer faces or sheet faces, not both (Body checks): a sheet meets only
    # volumes' particles.
    volume = (triangle_start[a + 1] > triangle_start[a]
              and triangles[triangle_start[a], 3] < SHEET)
    if not volume and triangle_start[c + 1] > triangle_start[c] and (
            triangles[triangle_start[c], 3] >= SHEET):
        return
    for leaf in range(node_start[2, a], node_start[2, a + 1]):
        if nodes[leaf, 2] != leaf + 1:  # only the leaves' boxes are set
            continue
        i = node_start[0, c]
        while i < node_start[0, c + 1]:
            if _near_boxes(boxes, node_box + leaf, node_box + i, 1, nb, b0, m, 0.0) == 0:
                i = nodes[i, 2]  # past its subtree
                continue
            if nodes[i, 2] == i + 1:  # a leaf
                first, count = nodes[i, 0], nodes[i, 1] - nodes[i, 0]
                own = nodes[leaf, 0]
                near = _members_inside(boxes, node_box + i, members, own, nodes[leaf, 1] - own,
                                       nb, b0, m, x)
                for k in range(own, nodes[leaf, 1]):
                    if (near >> (k - own)) & 1 == 0:
                        continue
                    px = row(3 * members[k], nb, b0)
                    py, pz = px + uint64(nb), px + uint64(2 * nb)
                    inside = _inside_boxes(boxes, base + first, count, px, py, pz, nb, b0, m, x)
                    for t in range(first, first + count):
                        if (inside >> (t - first)) & 1 == 0:
                            continue
                        kind = triangles[t, 3]
                        r0 = row(3 * triangles[t, 0], nb, b0)
                        r1 = row(3 * triangles[t, 1], nb, b0)
                        r2 = row(3 * triangles[t, 2], nb, b0)
                        fr = row(t, nb, b0)
                        if _face_forces(x, v, frames, spill, boxes, px, r0, r1, r2, fr, nb, b0,
                                        m, kc, cc, mu, eps2, margin, band, kind,
                                        a) > 0:
                            add_spill(f, spill, (px, r0, r1, r2), nb, m)
            i += 1  # into its first child, or (a leaf) past it


@njit(**INNER)
def edge_walk(state, topology, prm, nb, b0, b1, f, buffer, a, c):
    """The pushes between component a's edges and component c's: each leaf of a's edge tree
    walks c's down to the leaves whose boxes come within margin of its own in some env."""
    x, v = state[0], state[1]
    edges, nodes, node_start = topology[10], topology[12], topology[13]
    kc, cc, mu, eps2, margin, _ = _laws(prm)
    _, edge_box, node_box = _box_rows(topology)
    m = uint64(b1 - b0)
    boxes, spill = buffer[:FRAMES], _chunk_spill(buffer, b0)
    for leaf in range(node_start[1, a], node_start[1, a + 1]):
        if nodes[leaf, 2] != leaf + 1:
            continue
        i = node_start[1, c]
        while i < node_start[1, c + 1]:
            if _near_boxes(boxes, node_box + leaf, node_box + i, 1, nb, b0, m, margin) == 0:
                i = nodes[i, 2]
                continue
            if nodes[i, 2] == i + 1:
                first, count = nodes[i, 0], nodes[i, 1] - nodes[i, 0]
                own, own_count = nodes[leaf, 0], nodes[leaf, 1] - nodes[leaf, 0]
                # the leaf's edges near node i's box, then each of those against its edges
                close = _near_boxes(boxes, node_box + i, edge_box + own, own_count, nb, b0, m,
                                    margin)
                for e in range(own, own + own_count):
                    if (close >> (e - own)) & 1 == 0:
                        continue
                    rp0, rp1 = row(3 * edges[e, 0], nb, b0), row(3 * edges[e, 1], nb, b0)
                    near = _near_boxes(boxes, edge_box + e, edge_box + first, count, nb, b0, m,
                                       margin)
                    for g in range(first, first + count):
                        if (near >> (g - first)) & 1 == 0:
                            continue
                        rq0, rq1 = row(3 * edges[g, 0], nb, b0), row(3 * edges[g, 1], nb, b0)
                        if _edge_hits(x, rp0, rp1, rq0, rq1, nb, m, margin) > 0:
                            _edge_forces(x, v, spill, rp0, rp1, rq0, rq1, nb, b0, m, kc, cc,
                                         mu, eps2, margin)
                            add_spill(f, spill, (rp0, rp1, rq0, rq1), nb, m)
            i += 1


_call_face_walk = call_at(face_walk)
_call_edge_walk = call_at(edge_walk)


@njit(**INNER_DISTINCT)
def add_contact(state, topology, prm, nb, b0, b1, f, buffer, function):
    """f += the contact forces between the components of bodies b0..b1. buffer: the contact
    buffer (NUM_ARRAYS flat arrays, see above): bounding boxes of the K components, T
    triangles, E edges and the trees' nodes, the triangles' frames, all recomputed here (a
    component's triangles, edges and trees only while another component is near), and the
    spill arrays. function: the addresses of (add_contact,) face_walk and edge_walk, which it
    calls for each pair of components that are near."""
    x = state[0]
    triangles, triangle_start, members, member_start = (topology[6], topology[7], topology[8],
                                                        topology[9])
    edges, edge_start = topology[10], topology[11]
    nodes, node_start = topology[12], topology[13]
    num_components = member_start.shape[0] - 1
    if num_components < 2:
        return
    m = uint64(b1 - b0)
    margin, band = prm[CONTACT_MARGIN], prm[CONTACT_BAND]
    boxes, frames = buffer[:FRAMES], buffer[FRAMES:SPILL]
    base, edge_box, node_box = _box_rows(topology)
    for c in range(num_components):
        _bounds(x, members, member_start[c], member_start[c + 1], nb, b0, m, boxes, c)
        _widen(boxes, c, nb, b0, m, margin + 1e-3 * margin)
    for c in range(num_components):
        near = False  # another component's box meets this one's in some env of the chunk
        for a in range(num_components):
            near |= (a != c) and _near_boxes(boxes, a, c, 1, nb, b0, m, 0.0) != 0
        if not near:
            continue
        _prism_boxes(x, triangles, triangle_start[c], triangle_start[c + 1], boxes, base,
                     frames, nb, b0, m, margin, band)
        _edge_boxes(x, edges, edge_start[c], edge_start[c + 1], boxes, edge_box, nb, b0, m)
        _refit(nodes, node_start[0, c], node_start[0, c + 1], node_box, base, boxes, nb, b0, m)
        _refit(nodes, node_start[1, c], node_start[1, c + 1], node_box, edge_box, boxes, nb,
               b0, m)
        for i in range(node_start[2, c], node_start[2, c + 1]):
            if nodes[i, 2] == i + 1:  # only the leaves' boxes are used
                _bounds(x, members, nodes[i, 0], nodes[i, 1], nb, b0, m, boxes, node_box + i)
    # Each leaf of one component's particle (and edge) tree against the other's triangle (and
    # edge) tree: the walks cost a leaf, not a particle, each.
    for a in range(num_components):
        for c in range(num_components):
            if a == c or _near_boxes(boxes, a, c, 1, nb, b0, m, 0.0) == 0:
                continue
            if a < c:  # each pair of components' edges once
                _call_edge_walk(function[2], (state, topology, prm, nb, b0, b1, f, buffer, a, c))
            _call_face_walk(function[1], (state, topology, prm, nb, b0, b1, f, buffer, a, c))


def contact_stage(state, topology, prm, nb, b0, b1, f, boxes, function):
    """add_contact for a scene of several components, nothing for one body.

    Chosen when the caller compiles, by the type of `boxes`: the Simulator passes the flat
    contact buffer (1-D) for a scene and a 2-D empty array for a single body, whose kernels then never
    compile the contact stage. A scene's kernels call add_contact through its address,
    function[0] (msenv.physics.precompile.contact_addresses), and it calls its walks likewise,
    instead of linking their code into theirs (kernels/addresses.py): contact is most of a
    scene's code."""


@overload(contact_stage, jit_options=INNER_DISTINCT)
def _contact(state, topology, prm, nb, b0, b1, f, boxes, function):
    if isinstance(boxes, types.Array) and boxes.ndim == 1:
        def scene(state, topology, prm, nb, b0, b1, f, boxes, function):
            _call_add_contact(function[0], (state, topology, prm, nb, b0, b1, f,
                                            contact_arrays(boxes, topology, nb), function))
        return scene

    def single(state, topology, prm, nb, b0, b1, f, boxes, function):
        pass
    return single


_call_add_contact = call_at(add_contact)

NUM_FUNCTIONS = 3
"""the contact stage's addresses (msenv.physics.precompile.contact_addresses): add_contact,
face_walk, edge_walk"""


@njit(inline="always", **JIT)
def contact_arrays(flat, topology, nb):
    """The contact buffer's NUM_ARRAYS arrays (buffer_rows), views of the flat one that the
    Simulator keeps (a tuple of them, in every kernel's arguments, would be some 150 scalars
    at each call). add_contact takes them as arguments, which DistinctArrays marks distinct."""
    a = (topology[9].shape[0] - 1 + topology[6].shape[0] + topology[10].shape[0]
         + topology[12].shape[0]) * nb  # boxes: components, triangles, edges, tree nodes
    t = 6 * a + topology[6].shape[0] * nb  # the end of the first frame array
    u = t - topology[6].shape[0] * nb  # its start
    w = t + 3 * (t - u)  # the end of the frames
    return (flat[:a], flat[a:2 * a], flat[2 * a:3 * a], flat[3 * a:4 * a], flat[4 * a:5 * a],
            flat[5 * a:u], flat[u:t], flat[t:2 * t - u], flat[2 * t - u:3 * t - 2 * u],
            flat[3 * t - 2 * u:w], flat[w:w + nb], flat[w + nb:w + 2 * nb],
            flat[w + 2 * nb:w + 3 * nb], flat[w + 3 * nb:w + 4 * nb], flat[w + 4 * nb:w + 5 * nb],
            flat[w + 5 * nb:w + 6 * nb], flat[w + 6 * nb:w + 7 * nb], flat[w + 7 * nb:w + 8 * nb],
            flat[w + 8 * nb:w + 9 * nb], flat[w + 9 * nb:w + 10 * nb],
            flat[w + 10 * nb:w + 11 * nb], flat[w + 11 * nb:w + 12 * nb])


def contact_signatures(state, topology, prm, f, boxes, function) -> dict:
    """name -> (dispatcher, argument types) of face_walk, edge_walk and add_contact, in the
    order they must compile (add_contact's call of each walk compiles only for the types it
    was compiled for), for these arguments' types as the kernels pass them (nb, b0 and b1 as
    int64, the flat contact buffer `boxes` split by contact_arrays; function: the
    (NUM_FUNCTIONS,) uint64 array that will hold the addresses)."""
    common = (typeof(state), typeof(topology), typeof(prm), types.int64, types.int64,
              types.int64, typeof(f), types.UniTuple(typeof(boxes), NUM_ARRAYS))
    return {"face_walk": (face_walk, (*common, types.int64, types.int64)),
            "edge_walk": (edge_walk, (*common, types.int64, types.int64)),
            "add_contact": (add_contact, (*common, typeof(function)))}

