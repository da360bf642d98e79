"""Stage: bending of rods (a Body.rope with a bending stiffness), by discrete curvature.

Discrete elastic rods (Bergou et al. 2008), isotropic and straight at rest. At the hinge
(i, j, k) of a rod, between its edges a = x_j - x_i and b = x_k - x_j, the curvature binormal
and the bending energy are

    kb = 2 a x b / d,  d = |a| |b| + a . b,   |kb| = 2 tan(phi / 2),  phi the turning angle;
    E = K |kb|^2,  K = EI / (|a0| + |b0|)  (a0, b0 the rest edges),

which is EI / 2 kappa^2 integrated over the hinge's Voronoi length (|a0| + |b0|) / 2, kappa
being kb over that length. The current lengths in d (Bergou uses the rest lengths there)
make E a function of the angle alone, so stretching a rod does not load its bending.

The force is -dE/dx = -2 K D^T J^T kb, J = dkb/d(a, b) (3 x 6, applied analytically by
`curvature_rate` and `curvature_transpose`), D taking the particles to the edges. Rayleigh
damping beta (PhysicsParams.stiffness_damping, as for the springs) adds -2 K beta D^T J^T J D v,
the force of the dissipation K beta |d kb / dt|^2: it damps the fast bending modes in
proportion to their stiffness, which explicit Euler needs (dt < beta). The implicit solve
takes the Gauss-Newton stiffness 2 K D^T J^T J D (positive semi-definite, so CG applies;
exact for a straight rod, where kb = 0).

Stable time step (semi-implicit Euler, no damping): the fastest bending mode of a rod of
particle mass m and segment length l is w = 4 sqrt(EI / (m l^3)) (neighbouring particles
moving in opposite directions), so dt < 2 / w = 0.5 sqrt(m l^3 / EI); RK4's limit is 1.41
times that, explicit Euler needs beta > dt / 2, implicit Euler has no such limit.

A body without rod hinges never compiles this stage (`bending_stage`, `bending_operator`
choose by the type of the stiffness array: stages/optional.py).
"""

from __future__ import annotations

import numpy as np
from numba import njit, uint64

from msenv.physics.kernels.layout import (INNER_DISTINCT, JIT, SPILL_MIN_BODIES,
                                          STIFFNESS_DAMPING, add_spill, row,
                                          spill_arrays)
from msenv.physics.kernels.stages.optional import only_with_elements


@njit(inline="always", **JIT)
def hinge_geometry(a, b):
    """The lengths of the edges a and b (3-tuples), their cross product c = a x b and
    d = |a| |b| + a . b."""
    la = np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    lb = np.sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2])
    c = (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    d = la * lb + a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    return la, lb, c, d


@njit(inline="always", **JIT)
def curvature_rate(a, b, pa, pb, la, lb, c, d):
    """J (pa, pb): the change of kb = 2 c / d along the edge changes pa, pb (3-tuples)."""
    cx = pa[1] * b[2] - pa[2] * b[1] + a[1] * pb[2] - a[2] * pb[1]
    cy = pa[2] * b[0] - pa[0] * b[2] + a[2] * pb[0] - a[0] * pb[2]
    cz = pa[0] * b[1] - pa[1] * b[0] + a[0] * pb[1] - a[1] * pb[0]
    dd = ((a[0] * pa[0] + a[1] * pa[1] + a[2] * pa[2]) * (lb / la)
          + (b[0] * pb[0] + b[1] * pb[1] + b[2] * pb[2]) * (la / lb)
          + pa[0] * b[0] + pa[1] * b[1] + pa[2] * b[2]
          + a[0] * pb[0] + a[1] * pb[1] + a[2] * pb[2])
    inv = 1.0 / d
    scale = dd * inv
    return (2.0 * inv * (cx - c[0] * scale), 2.0 * inv * (cy - c[1] * scale),
            2.0 * inv * (cz - c[2] * scale))


@njit(inline="always", **JIT)
def curvature_transpose(a, b, w, la, lb, c, d):
    """J^T w: the gradients of kb . w with respect to the edges a and b (6 numbers)."""
    inv = 1.0 / d
    cw = 2.0 * (c[0] * w[0] + c[1] * w[1] + c[2] * w[2]) * inv * inv
    ra = lb / la
    rb = la / lb
    gax = 2.0 * inv * (b[1] * w[2] - b[2] * w[1]) - cw * (ra * a[0] + b[0])
    gay = 2.0 * inv * (b[2] * w[0] - b[0] * w[2]) - cw * (ra * a[1] + b[1])
    gaz = 2.0 * inv * (b[0] * w[1] - b[1] * w[0]) - cw * (ra * a[2] + b[2])
    gbx = 2.0 * inv * (w[1] * a[2] - w[2] * a[1]) - cw * (rb * b[0] + a[0])
    gby = 2.0 * inv * (w[2] * a[0] - w[0] * a[2]) - cw * (rb * b[1] + a[1])
    gbz = 2.0 * inv * (w[0] * a[1] - w[1] * a[0]) - cw * (rb * b[2] + a[2])
    return gax, gay, gaz, gbx, gby, gbz


@njit(inline="always", **JIT)
def bending_law(a, b, va, vb, stiffness, beta):
    """The hinge's forces on its particles i, j, k (9 numbers) for edges a, b and their
    rates va, vb (3-tuples): -2 K D^T J^T (kb + beta J (va, vb))."""
    la, lb, c, d = hinge_geometry(a, b)
    inv = 2.0 / d
    rate = curvature_rate(a, b, va, vb, la, lb, c, d)
    w = (inv * c[0] + beta * rate[0], inv * c[1] + beta * rate[1], inv * c[2] + beta * rate[2])
    gax, gay, gaz, gbx, gby, gbz = curvature_transpose(a, b, w, la, lb, c, d)
    s = 2.0 * stiffness
    return (s * gax, s * gay, s * gaz, s * (gbx - gax), s * (gby - gay), s * (gbz - gaz),
            -s * gbx, -s * gby, -s * gbz)


@njit(inline="always", **JIT)
def _edges(x, ri, rj, rk, n1, n2, b):
    """The hinge's edges x_j - x_i and x_k - x_j of body b (rows ri, rj, rk of x)."""
    a = (x[rj + b] - x[ri + b], x[rj + n1 + b] - x[ri + n1 + b], x[rj + n2 + b] - x[ri + n2 + b])
    e = (x[rk + b] - x[rj + b], x[rk + n1 + b] - x[rj + n1 + b], x[rk + n2 + b] - x[rj + n2 + b])
    return a, e


@njit(inline="always", **JIT)
def _hinge_force(x, v, ri, rj, rk, n1, n2, b, k, beta):
    """The hinge's bending force on its particles (bending_law) for body b."""
    a, e = _edges(x, ri, rj, rk, n1, n2, b)
    va, ve = _edges(v, ri, rj, rk, n1, n2, b)
    return bending_law(a, e, va, ve, k, beta)


@njit(inline="always", **JIT)
def _hinge_product(x, p, ri, rj, rk, n1, n2, b, hb, k, beta, sign):
    """The hinge's sign (h^2 + h beta) 2 K D^T J^T J D p for body b (substep hb), J at x."""
    a, e = _edges(x, ri, rj, rk, n1, n2, b)
    pa, pe = _edges(p, ri, rj, rk, n1, n2, b)
    la, lb, c, d = hinge_geometry(a, e)
    w = curvature_rate(a, e, pa, pe, la, lb, c, d)
    gax, gay, gaz, gbx, gby, gbz = curvature_transpose(a, e, w, la, lb, c, d)
    s = sign * (hb * hb + hb * beta) * 2.0 * k
    return (-s * gax, -s * gay, -s * gaz, s * (gax - gbx), s * (gay - gby), s * (gaz - gbz),
            s * gbx, s * gby, s * gbz)


@njit(inline="always", **JIT)
def _add_hinge(f, ri, rj, rk, n1, n2, b, g):
    """f += the nine hinge forces g on particles i, j, k of body b."""
    f[ri + b] += g[0]
    f[ri + n1 + b] += g[1]
    f[ri + n2 + b] += g[2]
    f[rj + b] += g[3]
    f[rj + n1 + b] += g[4]
    f[rj + n2 + b] += g[5]
    f[rk + b] += g[6]
    f[rk + n1 + b] += g[7]
    f[rk + n2 + b] += g[8]


@njit(inline="always", **JIT)
def _spill(spill, b, g):
    """The nine hinge forces g of body b into the spill arrays (written out: a tuple index
    that varies would not vectorize)."""
    spill[0][b], spill[1][b], spill[2][b] = g[0], g[1], g[2]
    spill[3][b], spill[4][b], spill[5][b] = g[3], g[4], g[5]
    spill[6][b], spill[7][b], spill[8][b] = g[6], g[7], g[8]


@njit(**INNER_DISTINCT)
def _spill_forces(x, v, spill, ri, rj, rk, k, beta, nb, m):
    """_hinge_force in every env of the chunk, spilled."""
    n1, n2 = uint64(nb), uint64(2 * nb)
    for b in range(m):
        _spill(spill, b, _hinge_force(x, v, ri, rj, rk, n1, n2, b, k, beta))


@njit(**INNER_DISTINCT)
def _spill_products(x, p, h, spill, ri, rj, rk, k, beta, sign, nb, b0, m):
    """_hinge_product in every env of the chunk, spilled."""
    n1, n2, o = uint64(nb), uint64(2 * nb), uint64(b0)
    for b in range(m):
        _spill(spill, b, _hinge_product(x, p, ri, rj, rk, n1, n2, b, h[o + b], k, beta, sign))


@njit(**INNER_DISTINCT)
def add_bending(state, hinges, stiffness, prm, nb, b0, b1, f, scratch):
    """f += every rod hinge's bending force (with its Rayleigh damping) on bodies b0..b1.
    hinges: (H, 3) particles (i, j, k); stiffness: (H,) K in N m; scratch: the flat scratch
    array, whose spill rows it uses from SPILL_MIN_BODIES bodies on."""
    x, v = state[0], state[1]
    m = uint64(b1 - b0)
    n1, n2 = uint64(nb), uint64(2 * nb)
    beta = prm[STIFFNESS_DAMPING]
    spill = spill_arrays(scratch, nb, b0)
    for h in range(hinges.shape[0]):
        ri = row(3 * hinges[h, 0], nb, b0)
        rj = row(3 * hinges[h, 1], nb, b0)
        rk = row(3 * hinges[h, 2], nb, b0)
        if m < SPILL_MIN_BODIES:
            for b in range(m):
                _add_hinge(f, ri, rj, rk, n1, n2, b,
                           _hinge_force(x, v, ri, rj, rk, n1, n2, b, stiffness[h], beta))
        else:
            _spill_forces(x, v, spill, ri, rj, rk, stiffness[h], beta, nb, m)
            add_spill(f, spill, (ri, rj, rk), nb, m)


@njit(**INNER_DISTINCT)
def add_bending_operator(x, p, out, hinges, stiffness, h, beta, sign, nb, b0, b1, scratch):
    """out += sign (h^2 + h beta) 2 K D^T J^T J D p for every rod hinge: the Gauss-Newton
    bending stiffness (and its Rayleigh damping) of the implicit solve, J taken at x."""
    m = uint64(b1 - b0)
    o = uint64(b0)
    n1, n2 = uint64(nb), uint64(2 * nb)
    spill = spill_arrays(scratch, nb, b0)
    for hinge in range(hinges.shape[0]):
        ri = row(3 * hinges[hinge, 0], nb, b0)
        rj = row(3 * hinges[hinge, 1], nb, b0)
        rk = row(3 * hinges[hinge, 2], nb, b0)
        k = stiffness[hinge]
        if m < SPILL_MIN_BODIES:
            for b in range(m):
                _add_hinge(out, ri, rj, rk, n1, n2, b, _hinge_product(
                    x, p, ri, rj, rk, n1, n2, b, h[o + b], k, beta, sign))
        else:
            _spill_products(x, p, h, spill, ri, rj, rk, k, beta, sign, nb, b0, m)
            add_spill(out, spill, (ri, rj, rk), nb, m)


bending_stage = only_with_elements(
    add_bending, 2, "add_bending for a body with rod hinges (its stiffness, argument 2, (H,)), "
    "nothing otherwise.")
bending_operator = only_with_elements(
    add_bending_operator, 4, "add_bending_operator for a body with rod hinges, nothing "
    "otherwise.")
