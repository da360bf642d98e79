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

The push begins `margin` outside the face (5 % of the shortest cell edge), so that a
particle meeting a face at the tested speeds (up to 10 m/s) never gets inside: a resting
body floats that far above the one it rests on, less its weight over the stiffness. The total
force is zero (momentum is conserved) and the normal force acts along the line
from the contact point to the particle (no torque); friction's couple, between the particle
and its projection, is cancelled by forces along n on the vertices that sum to zero. Behind a voxel body's outer face lies its
own cell, so with `band` (half the shortest cell edge) below the cell size a particle within
the band is inside that body. Every env holds the same scene: a candidate (a particle against
a triangle of another component) is evaluated branch-free across the envs of a chunk, after a
broad phase that skips component pairs, and then particles and triangles, whose bounding boxes
are apart in every env of the chunk.

Edges of the outer faces push each other apart too, along the line between their closest
points, when they come within `margin` (a cube resting crosswise on another's edges has no
particle over a face), with friction, where the closest points are inside both edges
(parallel edges are left to the faces); friction's couple between the two closest points is
cancelled as the faces' is. Not handled: particles deeper than `band`, and
self-contact of one component.
"""

from __future__ import annotations

import numpy as np
from numba import njit, types, uint64
from numba.extending import overload

from msenv.physics.kernels.layout import (CONTACT_BAND, CONTACT_C, CONTACT_K, CONTACT_MARGIN,
                                          CONTACT_MU, DISTINCT, FRICTION_V, JIT, row)


TOLERANCE = 0.01
"""how far (in barycentric weight, a fraction of the triangle's size) a face reaches past its
edges: a corner resting on a corner, as in an aligned stack, stays over a face as it moves by
rounding; well below margin / cell edge (0.05), so that a face never pushes a particle that
rests on the next face sideways"""


@njit(**JIT)
def _bounds(x, members, first, last, nb, b0, m, boxes, box):
    """boxes rows box..box + 5 = (min x, y, z, max x, y, z) over particles members[first:last]."""
    for axis in range(3):
        low = row(box + axis, nb, b0)
        high = row(box + 3 + axis, nb, b0)
        start = row(3 * members[first] + axis, nb, b0)
        for b in range(m):
            boxes[low + b] = x[start + b]
            boxes[high + b] = x[start + b]
        for k in range(first + 1, last):
            r = row(3 * members[k] + axis, nb, b0)
            for b in range(m):
                boxes[low + b] = min(boxes[low + b], x[r + b])
                boxes[high + b] = max(boxes[high + b], x[r + b])


@njit(**JIT)
def _inside_count(boxes, box, px, py, pz, nb, b0, m, x, margin):
    """In how many envs the point (rows px, py, pz of x) lies inside box `box` +- margin."""
    count = 0
    lx, ly, lz = row(box, nb, b0), row(box + 1, nb, b0), row(box + 2, nb, b0)
    hx, hy, hz = row(box + 3, nb, b0), row(box + 4, nb, b0), row(box + 5, nb, b0)
    for b in range(m):
        inside = ((x[px + b] >= boxes[lx + b] - margin) & (x[px + b] <= boxes[hx + b] + margin)
                  & (x[py + b] >= boxes[ly + b] - margin) & (x[py + b] <= boxes[hy + b] + margin)
                  & (x[pz + b] >= boxes[lz + b] - margin) & (x[pz + b] <= boxes[hz + b] + margin))
        count += 1 if inside else 0
    return count


@njit(**JIT)
def _boxes_apart(boxes, first, second, nb, b0, m, margin):
    """1 if the boxes `first` and `second` are apart (by more than margin) in every env."""
    touching = 0
    for b in range(m):
        overlap = True
        for axis in range(3):
            low1 = boxes[row(first + axis, nb, b0) + b]
            high1 = boxes[row(first + 3 + axis, nb, b0) + b]
            low2 = boxes[row(second + axis, nb, b0) + b]
            high2 = boxes[row(second + 3 + axis, nb, b0) + b]
            overlap = overlap & (low1 <= high2 + margin) & (low2 <= high1 + margin)
        touching += 1 if overlap else 0
    return touching == 0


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


@njit(**JIT)
def face_projection(p, q0, q1, q2, frame, margin, band, second):
    """The particle's height over the triangle, the barycentric weights of its projection,
    and whether it is in contact (over the triangle, within margin outside to band inside)."""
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
    first = second == 0
    on_face = ((w0 >= -TOLERANCE) & (w1 >= (0.0 if first else -TOLERANCE))
               & ((w2 >= -TOLERANCE) if first else (w2 > 0.0)))
    within = on_face & (height < margin) & (height > -band)
    return height, w0, w1, w2, within


@njit(inline="always", **JIT)
def contact_law(p, q0, q1, q2, vp, v0, v1, v2, frame, kc, cc, mu, eps2, margin, band, second):
    """The contact forces between a particle at p (velocity vp) and a triangle q0, q1, q2
    (vertex velocities v0, v1, v2; `frame` its triangle_frame), all tuples of scalars: the
    particle's force F and the
    three vertices' (12 numbers, summing to zero), all zero unless the particle is inside
    within the band."""
    e1 = (q1[0] - q0[0], q1[1] - q0[1], q1[2] - q0[2])
    e2 = (q2[0] - q0[0], q2[1] - q0[1], q2[2] - q0[2])
    nx, ny, nz, inv = frame
    height, w0, w1, w2, within = face_projection(p, q0, q1, q2, frame, margin, band, second)
    depth = margin - height  # the push begins `margin` outside the face
    ux = vp[0] - (w0 * v0[0] + w1 * v1[0] + w2 * v2[0])
    uy = vp[1] - (w0 * v0[1] + w1 * v1[1] + w2 * v2[1])
    uz = vp[2] - (w0 * v0[2] + w1 * v1[2] + w2 * v2[2])
    vn = ux * nx + uy * ny + uz * nz
    push = kc * depth - cc * vn
    normal = push if within & (push > 0.0) else 0.0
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
    fx, fy, fz = normal * nx - slip * tx, normal * ny - slip * ty, normal * nz - slip * tz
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


@njit(**JIT)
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
def _add_force(f, r, nb, b, fx, fy, fz):
    """f's particle at row r (x component) of body b += (fx, fy, fz)."""
    f[r + b] += fx
    f[r + uint64(nb) + b] += fy
    f[r + uint64(2 * nb) + b] += fz


@njit(inline="always", **JIT)
def _point(a, r, nb, b):
    """(x, y, z) of the particle at row r of flat (N, 3, P) array a, body b."""
    return a[r + b], a[r + uint64(nb) + b], a[r + uint64(2 * nb) + b]


@njit(**JIT)
def _add_edge_contacts(x, v, f, edges, first_a, last_a, first_c, last_c, boxes, edge_box, nb,
                       b0, m, kc, cc, mu, eps2, margin):
    """The edge pushes between edges first_a..last_a of one component and first_c..last_c of
    another, skipping pairs whose boxes (rows edge_box + 6 e) are apart in every env."""
    for e in range(first_a, last_a):
        for g in range(first_c, last_c):
            if _boxes_apart(boxes, edge_box + 6 * e, edge_box + 6 * g, nb, b0, m, margin):
                continue
            rp0, rp1 = row(3 * edges[e, 0], nb, b0), row(3 * edges[e, 1], nb, b0)
            rq0, rq1 = row(3 * edges[g, 0], nb, b0), row(3 * edges[g, 1], nb, b0)
            touching = 0  # in how many envs: the forces' pass only if in any
            for b in range(m):
                hit = edge_closest(_point(x, rp0, nb, b), _point(x, rp1, nb, b),
                                   _point(x, rq0, nb, b), _point(x, rq1, nb, b), margin)[4]
                touching += 1 if hit else 0
            if touching == 0:
                continue
            for b in range(m):
                f0x, f0y, f0z, f1x, f1y, f1z, g0x, g0y, g0z, g1x, g1y, g1z = edge_law(
                    _point(x, rp0, nb, b), _point(x, rp1, nb, b), _point(x, rq0, nb, b),
                    _point(x, rq1, nb, b), _point(v, rp0, nb, b), _point(v, rp1, nb, b),
                    _point(v, rq0, nb, b), _point(v, rq1, nb, b), kc, cc, mu, eps2, margin)
                _add_force(f, rp0, nb, b, f0x, f0y, f0z)
                _add_force(f, rp1, nb, b, f1x, f1y, f1z)
                _add_force(f, rq0, nb, b, g0x, g0y, g0z)
                _add_force(f, rq1, nb, b, g1x, g1y, g1z)


@njit(**DISTINCT)
def add_contact(state, topology, prm, nb, b0, b1, f, boxes):
    """f += the contact forces between the components of bodies b0..b1. boxes: flat
    (6 (K + T + E) + 4 T, P): bounding boxes of the K components, T triangles and E edges and
    the triangles' frames, recomputed here (a component's triangles and edges only while
    another component is near)."""
    x, v, ext = state
    triangles, triangle_start, members, member_start = (topology[6], topology[7], topology[8],
                                                        topology[9])
    num_components = member_start.shape[0] - 1
    if num_components < 2:
        return
    m = uint64(b1 - b0)
    kc, cc, mu = prm[CONTACT_K], prm[CONTACT_C], prm[CONTACT_MU]
    eps2 = prm[FRICTION_V] * prm[FRICTION_V]
    band = prm[CONTACT_BAND]
    margin = prm[CONTACT_MARGIN]
    # Bounding boxes: components first (6 rows each), then each triangle's, padded by band.
    for c in range(num_components):
        _bounds(x, members, member_start[c], member_start[c + 1], nb, b0, m, boxes, 6 * c)
    edges, edge_start = topology[10], topology[11]
    num_triangles = triangles.shape[0]
    base = 6 * num_components
    edge_box = base + 6 * num_triangles
    frames = edge_box + 6 * edges.shape[0]  # 4 rows a triangle: its normal and 1 / (2 area)
    n1, n2 = uint64(nb), uint64(2 * nb)
    for c in range(num_components):
        near = False  # another component's box meets this one's in some env of the chunk
        for a in range(num_components):
            near |= (a != c) and not _boxes_apart(boxes, 6 * a, 6 * c, nb, b0, m, margin)
        if not near:
            continue
        for t in range(triangle_start[c], triangle_start[c + 1]):
            _bounds(x, triangles[t], 0, 3, nb, b0, m, boxes, base + 6 * t)  # its corners
            r0 = row(3 * triangles[t, 0], nb, b0)
            r1 = row(3 * triangles[t, 1], nb, b0)
            r2 = row(3 * triangles[t, 2], nb, b0)
            fr = row(frames + 4 * t, nb, b0)
            for b in range(m):
                nx, ny, nz, inv = triangle_frame(
                    (x[r0 + b], x[r0 + n1 + b], x[r0 + n2 + b]),
                    (x[r1 + b], x[r1 + n1 + b], x[r1 + n2 + b]),
                    (x[r2 + b], x[r2 + n1 + b], x[r2 + n2 + b]))
                boxes[fr + b] = nx
                boxes[fr + n1 + b] = ny
                boxes[fr + n2 + b] = nz
                boxes[fr + 3 * n1 + b] = inv
        for e in range(edge_start[c], edge_start[c + 1]):
            _bounds(x, edges[e], 0, 2, nb, b0, m, boxes, edge_box + 6 * e)
    for a in range(num_components):
        for c in range(num_components):
            if a == c or _boxes_apart(boxes, 6 * a, 6 * c, nb, b0, m, margin):
                continue
            if a < c:  # each pair of components' edges once
                _add_edge_contacts(x, v, f, edges, edge_start[a], edge_start[a + 1],
                                   edge_start[c], edge_start[c + 1], boxes, edge_box, nb, b0, m,
                                   kc, cc, mu, eps2, margin)
            for k in range(member_start[a], member_start[a + 1]):
                i = members[k]
                px = row(3 * i, nb, b0)
                py, pz = px + uint64(nb), px + uint64(2 * nb)
                if _inside_count(boxes, 6 * c, px, py, pz, nb, b0, m, x, margin) == 0:
                    continue
                for t in range(triangle_start[c], triangle_start[c + 1]):
                    if _inside_count(boxes, base + 6 * t, px, py, pz, nb, b0, m, x,
                                     band + margin) == 0:
                        continue
                    second = triangles[t, 3]
                    r0 = row(3 * triangles[t, 0], nb, b0)
                    r1 = row(3 * triangles[t, 1], nb, b0)
                    r2 = row(3 * triangles[t, 2], nb, b0)
                    fr = row(frames + 4 * t, nb, b0)
                    touching = 0  # in how many envs: the forces' pass only if in any
                    for b in range(m):
                        hit = face_projection(
                            (x[px + b], x[py + b], x[pz + b]),
                            (x[r0 + b], x[r0 + n1 + b], x[r0 + n2 + b]),
                            (x[r1 + b], x[r1 + n1 + b], x[r1 + n2 + b]),
                            (x[r2 + b], x[r2 + n1 + b], x[r2 + n2 + b]),
                            (boxes[fr + b], boxes[fr + n1 + b], boxes[fr + n2 + b],
                             boxes[fr + 3 * n1 + b]), margin, band, second)[4]
                        touching += 1 if hit else 0
                    if touching == 0:
                        continue
                    for b in range(m):
                        fx, fy, fz, g0x, g0y, g0z, g1x, g1y, g1z, g2x, g2y, g2z = contact_law(
                            (x[px + b], x[py + b], x[pz + b]),
                            (x[r0 + b], x[r0 + n1 + b], x[r0 + n2 + b]),
                            (x[r1 + b], x[r1 + n1 + b], x[r1 + n2 + b]),
                            (x[r2 + b], x[r2 + n1 + b], x[r2 + n2 + b]),
                            (v[px + b], v[py + b], v[pz + b]),
                            (v[r0 + b], v[r0 + n1 + b], v[r0 + n2 + b]),
                            (v[r1 + b], v[r1 + n1 + b], v[r1 + n2 + b]),
                            (v[r2 + b], v[r2 + n1 + b], v[r2 + n2 + b]),
                            (boxes[fr + b], boxes[fr + n1 + b], boxes[fr + n2 + b],
                             boxes[fr + 3 * n1 + b]),
                            kc, cc, mu, eps2, margin, band, second)
                        f[px + b] += fx
                        f[py + b] += fy
                        f[pz + b] += fz
                        f[r0 + b] += g0x
                        f[r0 + n1 + b] += g0y
                        f[r0 + n2 + b] += g0z
                        f[r1 + b] += g1x
                        f[r1 + n1 + b] += g1y
                        f[r1 + n2 + b] += g1z
                        f[r2 + b] += g2x
                        f[r2 + n1 + b] += g2y
                        f[r2 + n2 + b] += g2z


def contact_stage(state, topology, prm, nb, b0, b1, f, boxes):
    """add_contact for a scene of several components, nothing for one body.

    Chosen when the caller compiles, by the type of `boxes`: the Simulator passes a flat
    (1-D) buffer for a scene and a 2-D empty one for a single body, whose kernels then never
    compile the contact stage (it is most of a cold first step's compile time)."""


@overload(contact_stage, jit_options=JIT)
def _contact(state, topology, prm, nb, b0, b1, f, boxes):
    if isinstance(boxes, types.Array) and boxes.ndim == 1:
        def scene(state, topology, prm, nb, b0, b1, f, boxes):
            add_contact(state, topology, prm, nb, b0, b1, f, boxes)
        return scene

    def single(state, topology, prm, nb, b0, b1, f, boxes):
        pass
    return single
