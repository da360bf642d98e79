"""Stage: Witkin's damped springs, with Rayleigh's stiffness-proportional damping.

    d = x_i - x_j, l = |d|, u = d / l,
    f_i += -(k_t (l - L) + (kd + beta k_t) (v_i - v_j).u) u,   f_j -= the same

for a spring of type t and rest length L. This module runs the passive springs (one rest
length per spring, shared by every body); `muscles` runs the actuated ones (a rest length per
body) through the same law. The implicit solve's operator covers both.
"""

from __future__ import annotations

import numpy as np
from numba import njit, uint64

from msenv.physics.kernels.layout import (DAMPING, INNER, INNER_DISTINCT, JIT, S_STRETCH,
                                          STIFFNESS_DAMPING, row)


@njit(inline="always", **JIT)
def spring_law(dx, dy, dz, dvx, dvy, dvz, k, length0, inv_length0, kd, beta):
    """The force on particle i of a spring (i, j) with d = x_i - x_j and relative velocity
    dv = v_i - v_j, as (fx, fy, fz, stretch), stretch being length / rest length (scalars
    only: an inlined function that takes arrays costs reference counting per call)."""
    length = np.sqrt(dx * dx + dy * dy + dz * dz)
    inv_length = 1.0 / length
    ux = dx * inv_length
    uy = dy * inv_length
    uz = dz * inv_length
    closing = dvx * ux + dvy * uy + dvz * uz
    magnitude = k * (length - length0) + (kd + beta * k) * closing
    return -magnitude * ux, -magnitude * uy, -magnitude * uz, length * inv_length0


@njit(inline="always", **JIT)
def spring_jacobian(dx, dy, dz, k, length0):
    """A spring's direction u and transverse stiffness k (1 - L / l), for the implicit solve.
    The transverse stiffness is clamped at 0 so that the system stays positive definite in
    compression (Choi & Ko 2002)."""
    length = np.sqrt(dx * dx + dy * dy + dz * dz)
    return dx / length, dy / length, dz / length, max(k * (1.0 - length0 / length), 0.0)


@njit(inline="always", **JIT)
def spring_rows(springs, s, nb, b0):
    """Row offsets of spring s's particles' x, y and z components: (ix, iy, iz, jx, jy, jz)."""
    ix = row(3 * springs[s, 0], nb, b0)
    jx = row(3 * springs[s, 1], nb, b0)
    return ix, ix + uint64(nb), ix + uint64(2 * nb), jx, jx + uint64(nb), jx + uint64(2 * nb)


@njit(inline="always", **JIT)
def add_pair(a, rows, b, wx, wy, wz):
    """a's spring ends (rows = spring_rows) of body b: += w on the first, -= w on the second."""
    ix, iy, iz, jx, jy, jz = rows
    a[ix + b] += wx
    a[iy + b] += wy
    a[iz + b] += wz
    a[jx + b] -= wx
    a[jy + b] -= wy
    a[jz + b] -= wz


@njit(inline="always", **JIT)  # called every substep: see integrators
def apply_springs(x, v, f, stretch_row, scratch, springs, types, first, last, k, rest,
                  inv_rest, per_body_rest, kd, beta, nb, b0, b1):
    """f += the force of springs first..last on bodies b0..b1 and the S_STRETCH row of scratch
    takes their largest stretch. The rest length of spring s is rest[s - first] when
    per_body_rest is 0, else rest[row(s - first) + b] (the muscles' per-body lengths)."""
    m = uint64(b1 - b0)
    for s in range(first, last):
        ix, iy, iz, jx, jy, jz = spring_rows(springs, s, nb, b0)
        kt = row(types[s], nb, b0)
        rr = row(s - first, nb, b0) if per_body_rest else uint64(s - first)
        for b in range(m):
            lr = rr + b if per_body_rest else rr
            fx, fy, fz, ratio = spring_law(
                x[ix + b] - x[jx + b], x[iy + b] - x[jy + b], x[iz + b] - x[jz + b],
                v[ix + b] - v[jx + b], v[iy + b] - v[jy + b], v[iz + b] - v[jz + b],
                k[kt + b], rest[lr], inv_rest[lr], kd, beta)
            add_pair(f, (ix, iy, iz, jx, jy, jz), b, fx, fy, fz)
            # + 0.0: an unconditional store, see layout.py
            scratch[stretch_row + b] = max(scratch[stretch_row + b], ratio) + 0.0


@njit(inline="always", **JIT)  # called every substep: see integrators
def add_springs(state, bodies, topology, prm, nb, b0, b1, f, scratch):
    """f += every passive spring's force on bodies b0..b1; the S_STRETCH row of scratch takes
    the largest stretch."""
    x, v, ext = state
    springs, types, rest = topology[0], topology[1], topology[2]
    apply_springs(x, v, f, row(S_STRETCH, nb, b0), scratch, springs, types, 0, rest.shape[0],
                  bodies[2], rest, topology[3], 0, prm[DAMPING], prm[STIFFNESS_DAMPING], nb, b0,
                  b1)


@njit(**INNER_DISTINCT)
def spring_jacobians(state, bodies, topology, nb, b0, b1, spr):
    """Every spring's (passive and actuated) Jacobian terms for bodies b0..b1 in spr (flat
    (4, S, P): u_x, u_y, u_z and the transverse stiffness), for the implicit solve."""
    x = state[0]
    k, muscle_rest = bodies[2], bodies[3]
    springs, types, rest = topology[0], topology[1], topology[2]
    m = uint64(b1 - b0)
    num_springs = springs.shape[0]
    first = rest.shape[0]  # the actuated springs follow the passive ones
    stride = uint64(num_springs) * uint64(nb)
    for s in range(num_springs):
        ix, iy, iz, jx, jy, jz = spring_rows(springs, s, nb, b0)
        kt = row(types[s], nb, b0)
        sx = row(s, nb, b0)
        muscle = s >= first
        rr = row(s - first, nb, b0) if muscle else uint64(s)
        for b in range(m):
            length0 = muscle_rest[rr + b] if muscle else rest[rr]
            ux, uy, uz, transverse = spring_jacobian(
                x[ix + b] - x[jx + b], x[iy + b] - x[jy + b], x[iz + b] - x[jz + b],
                k[kt + b], length0)
            spr[sx + b] = ux
            spr[sx + stride + b] = uy
            spr[sx + 2 * stride + b] = uz
            spr[sx + 3 * stride + b] = transverse


@njit(**INNER)
def spring_operator(p, out, k, springs, types, spr, kd, beta, h, nb, b0, b1, sign):
    """out += sign * (h^2 K + h D) p for every spring's stiffness K and damping D (positive
    forms, from the Jacobian terms in spr); each spring's damping is kd + beta k."""
    m = uint64(b1 - b0)
    o = uint64(b0)
    num_springs = springs.shape[0]
    for s in range(num_springs):
        ix, iy, iz, jx, jy, jz = spring_rows(springs, s, nb, b0)
        kt = row(types[s], nb, b0)
        sx = row(s, nb, b0)
        sy = row(num_springs + s, nb, b0)
        sz = row(2 * num_springs + s, nb, b0)
        st = row(3 * num_springs + s, nb, b0)
        for b in range(m):
            hb = h[o + b]
            ux = spr[sx + b]
            uy = spr[sy + b]
            uz = spr[sz + b]
            transverse = spr[st + b]
            dx = p[ix + b] - p[jx + b]
            dy = p[iy + b] - p[jy + b]
            dz = p[iz + b] - p[jz + b]
            along = dx * ux + dy * uy + dz * uz
            damping = kd + beta * k[kt + b]
            axial = sign * (hb * hb * (k[kt + b] - transverse) + hb * damping) * along
            lateral = sign * hb * hb * transverse
            wx = lateral * dx + axial * ux
            wy = lateral * dy + axial * uy
            wz = lateral * dz + axial * uz
            add_pair(out, (ix, iy, iz, jx, jy, jz), b, wx, wy, wz)
