"""Stage: dihedral-angle elements: the twist of rods and the bending of cloth.

An element holds four points, p1 = x[e0], p2 = (x[e1] + x[e2]) / 2, p3 = (x[e3] + x[e4]) / 2,
p4 = x[e5] (a point may be one particle, listed twice), and resists its fold phi about the
axis p2-p3: pi less the (signed) angle between the half-planes (p2, p3, p1) and (p2, p3,
p4), zero
when the element is flat with p1 and p4 on opposite sides of the axis (a hinge of two
triangles, as at rest):

    F = p1 - p2, G = p2 - p3, H = p3 - p4, A = F x G, B = H x G,
    phi = atan2((B x A) . G / |G|, A . B),   E = K phi^2,

with the gradient of Blondel & Karplus (1996) (for the point p4 mirrored through p3):
dphi/dp1 = -|G| A / |A|^2, dphi/dp4 = -|G| B / |B|^2, and the two axis points' terms, which
make the forces sum to zero.

A rod's twist (Body.rope): each segment e carries ghost particles off its midpoint, the tip
of its material frame's director g+ and its opposite g- (Umetani et al. 2014,
"Position-based elastic rods": msenv's particles have no orientation of their own, which
Bergou et al. 2008's per-edge twist angle would need). The element (g+_{e-1}, midpoint of
e - 1, midpoint of e, g-_e) folds by the twist between the two material frames about the
line between the midpoints: exactly Bergou's parallel-transported twist m for a straight
rod (and zero for frames transported without twist at any bend); so does (g-_{e-1}, ...,
g+_e). With K = G J / (2 (|e0_{e-1}| + |e0_e|)) for each, every ghost's turn is resisted and
the pair gives G J / 2 tau^2 over the Voronoi length.

Cloth bending (Body.cloth): the element (opposite corner, edge end, edge end, opposite
corner) of two triangles sharing an interior grid line, its fold the discrete shell's
dihedral angle (Bridson et al. 2003; Grinspun et al. 2003), K from the plate's bending
stiffness (Body.cloth).

As for bending: Rayleigh damping beta (PhysicsParams.stiffness_damping) adds -2 K beta
(grad phi . v) grad phi, and the implicit solve takes the Gauss-Newton stiffness
2 K grad phi grad phi^T (rank one, positive semi-definite). A body without elements never
compiles this stage (by the type of the stiffness array: stages/optional.py).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, uint64

from msenv.physics.kernels.layout import (INNER_DISTINCT, JIT, SPILL_MIN_BODIES,
                                          STIFFNESS_DAMPING, row, spill_arrays)
from msenv.physics.kernels.stages.optional import only_with_elements


@njit(inline="always", **JIT)
def _point(x, r, s, n1, n2, b):
    """The mean of the particles at rows r and s of x (3-tuples) for body b."""
    return (0.5 * (x[r + b] + x[s + b]), 0.5 * (x[r + n1 + b] + x[s + n1 + b]),
            0.5 * (x[r + n2 + b] + x[s + n2 + b]))


@njit(inline="always", **JIT)
def _cross(u, w):
    return (u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0])


@njit(inline="always", **JIT)
def _dot(u, w):
    return u[0] * w[0] + u[1] * w[1] + u[2] * w[2]


# Cephes' atan (atan.c, S. L. Moshier): a rational function of t^2 on [0, 0.66], after
# reducing t in (0.66, 1] to (t - 1) / (t + 1) about pi / 4 (Cephes' correction for the
# rounding of pi / 4 left out: it moved about 3 % of results by 1 ulp, the largest error
# against numpy's staying 2 ulp).
_ATAN_P = (-8.750608600031904122785e-01, -1.615753718733365076637e+01,
           -7.500855792314704667340e+01, -1.228866684490136173410e+02,
           -6.485021904942025371773e+01)
_ATAN_Q = (2.485846490142306297962e+01, 1.650270098316988542046e+02,
           4.328810604912902668951e+02, 4.853903996359136964868e+02,
           1.945506571482613964425e+02)
_PI_2 = 1.57079632679489661923
_PI_4 = 0.78539816339744830962


@njit(inline="always", **JIT)
def atan2(y, x):
    """arctan2(y, x) within 2 ulp of numpy's, without branches: libm's atan2 is a scalar
    call, made once per lane in each vectorized pass over a chunk's bodies (this numba's
    llvmlite has no SVML, whose vector atan2 LLVM would call instead). The same signs of zero
    and pi as libm's; NaN (or an inf) in, NaN out."""
    ax = abs(x)
    ay = abs(y)
    big = max(ax, ay)
    t = min(ax, ay) / (big if big > 0.0 else 1.0)  # in [0, 1]; 0 for (0, 0)
    reduced = t > 0.66
    u = (t - 1.0) / (t + 1.0) if reduced else t
    z = u * u
    p = (((_ATAN_P[0] * z + _ATAN_P[1]) * z + _ATAN_P[2]) * z + _ATAN_P[3]) * z + _ATAN_P[4]
    q = (((((z + _ATAN_Q[0]) * z + _ATAN_Q[1]) * z + _ATAN_Q[2]) * z + _ATAN_Q[3]) * z
         + _ATAN_Q[4])
    a = u * (z * p / q) + u  # atan(u)
    a = (_PI_4 + a) if reduced else a  # atan(min / max) in [0, pi / 4]
    a = (_PI_2 - a) if ay > ax else a  # atan(|y| / |x|)
    a = (2.0 * _PI_2 - a) if math.copysign(1.0, x) < 0.0 else a  # x < 0 or x = -0
    a += (x - x) + (y - y)  # +0, or NaN where either is (max and min would drop it)
    return math.copysign(a, y)


@njit(inline="always", **JIT)
def dihedral_gradient(p1, p2, p3, p4):
    """The fold phi of four points (3-tuples) and its gradient with respect to each:
    (phi, d1, d2, d3, d4), each d a 3-tuple."""
    f = (p1[0] - p2[0], p1[1] - p2[1], p1[2] - p2[2])
    g = (p2[0] - p3[0], p2[1] - p3[1], p2[2] - p3[2])
    h = (p3[0] - p4[0], p3[1] - p4[1], p3[2] - p4[2])
    a = _cross(f, g)
    e = _cross(h, g)
    length = np.sqrt(_dot(g, g))
    angle = atan2(_dot(_cross(e, a), g) / length, _dot(a, e))
    sa = length / _dot(a, a)
    se = length / _dot(e, e)
    fa = _dot(f, g) / (length * length) * sa  # (F . G) / (|A|^2 |G|)
    he = _dot(h, g) / (length * length) * se
    d1 = (-sa * a[0], -sa * a[1], -sa * a[2])
    d4 = (-se * e[0], -se * e[1], -se * e[2])
    d2 = ((sa + fa) * a[0] - he * e[0], (sa + fa) * a[1] - he * e[1],
          (sa + fa) * a[2] - he * e[2])
    d3 = ((se + he) * e[0] - fa * a[0], (se + he) * e[1] - fa * a[1],
          (se + he) * e[2] - fa * a[2])
    return angle, d1, d2, d3, d4


@njit(inline="always", **JIT)
def _rows(elements, d, nb, b0):
    """Row offsets of element d's six particles."""
    return (row(3 * elements[d, 0], nb, b0), row(3 * elements[d, 1], nb, b0),
            row(3 * elements[d, 2], nb, b0), row(3 * elements[d, 3], nb, b0),
            row(3 * elements[d, 4], nb, b0), row(3 * elements[d, 5], nb, b0))


@njit(inline="always", **JIT)
def _points(x, r, n1, n2, b):
    """The element's four points from its particles' rows r (six offsets), for body b."""
    return ((x[r[0] + b], x[r[0] + n1 + b], x[r[0] + n2 + b]), _point(x, r[1], r[2], n1, n2, b),
            _point(x, r[3], r[4], n1, n2, b), (x[r[5] + b], x[r[5] + n1 + b], x[r[5] + n2 + b]))


@njit(inline="always", **JIT)
def _rate(d1, d2, d3, d4, q):
    """grad phi . the rates q of the four points (4 3-tuples)."""
    return _dot(d1, q[0]) + _dot(d2, q[1]) + _dot(d3, q[2]) + _dot(d4, q[3])


@njit(inline="always", **JIT)
def _element_force(x, v, r, n1, n2, b, k, beta):
    """Element r's force -2 K (phi + beta dphi/dt) grad phi on body b: (s, d1, d2, d3, d4),
    the force on point i being s d_i."""
    p1, p2, p3, p4 = _points(x, r, n1, n2, b)
    angle, d1, d2, d3, d4 = dihedral_gradient(p1, p2, p3, p4)
    rate = _rate(d1, d2, d3, d4, _points(v, r, n1, n2, b))
    return -2.0 * k * (angle + beta * rate), d1, d2, d3, d4


@njit(inline="always", **JIT)
def _element_product(x, p, r, n1, n2, b, hb, k, beta, sign):
    """Element r's sign (h^2 + h beta) 2 K (grad phi . p) grad phi on body b (substep hb),
    as _element_force gives its force."""
    p1, p2, p3, p4 = _points(x, r, n1, n2, b)
    angle, d1, d2, d3, d4 = dihedral_gradient(p1, p2, p3, p4)
    along = _rate(d1, d2, d3, d4, _points(p, r, n1, n2, b))
    return sign * (hb * hb + hb * beta) * 2.0 * k * along, d1, d2, d3, d4


@njit(inline="always", **JIT)
def _add_element(f, r, n1, n2, b, force):
    """f += force (s, d1, d2, d3, d4), s d_i on the element's point i (an axis point's half to
    each of its particles)."""
    s, d1, d2, d3, d4 = force
    for c in range(3):
        o = uint64(0) if c == 0 else (n1 if c == 1 else n2)
        f[r[0] + o + b] += s * d1[c]
        f[r[1] + o + b] += 0.5 * s * d2[c]
        f[r[2] + o + b] += 0.5 * s * d2[c]
        f[r[3] + o + b] += 0.5 * s * d3[c]
        f[r[4] + o + b] += 0.5 * s * d3[c]
        f[r[5] + o + b] += s * d4[c]


@njit(inline="always", **JIT)
def _spill(spill, b, force):
    """The element's force (s, d1, d2, d3, d4) into the spill arrays at b (written out: a
    tuple index that varies would not vectorize)."""
    s, d1, d2, d3, d4 = force
    spill[0][b], spill[1][b], spill[2][b] = s * d1[0], s * d1[1], s * d1[2]
    spill[3][b], spill[4][b], spill[5][b] = s * d2[0], s * d2[1], s * d2[2]
    spill[6][b], spill[7][b], spill[8][b] = s * d3[0], s * d3[1], s * d3[2]
    spill[9][b], spill[10][b], spill[11][b] = s * d4[0], s * d4[1], s * d4[2]


@njit(**INNER_DISTINCT)
def _add_spill(f, spill, r, nb, m):
    """f += the spilled s grad phi on the element's particles at rows r (an axis point's half
    to each of its two, which may be one particle), a row at a time (layout.spill_arrays).
    0.5 s d is 0.5 (s d) exactly: the same numbers as _add_element's."""
    for c in range(3):
        o = uint64(c * nb)
        for b in range(m):
            f[r[0] + o + b] += spill[c][b]
        for b in range(m):
            f[r[1] + o + b] += 0.5 * spill[3 + c][b]
        for b in range(m):
            f[r[2] + o + b] += 0.5 * spill[3 + c][b]
        for b in range(m):
            f[r[3] + o + b] += 0.5 * spill[6 + c][b]
        for b in range(m):
            f[r[4] + o + b] += 0.5 * spill[6 + c][b]
        for b in range(m):
            f[r[5] + o + b] += spill[9 + c][b]


@njit(**INNER_DISTINCT)
def _spill_forces(x, v, spill, r, k, beta, nb, m):
    """_element_force of element r in every env of the chunk, spilled."""
    n1, n2 = uint64(nb), uint64(2 * nb)
    for b in range(m):
        _spill(spill, b, _element_force(x, v, r, n1, n2, b, k, beta))


@njit(**INNER_DISTINCT)
def _spill_products(x, p, h, spill, r, k, beta, sign, nb, b0, m):
    """_element_product of element r in every env of the chunk, spilled."""
    n1, n2, o = uint64(nb), uint64(2 * nb), uint64(b0)
    for b in range(m):
        _spill(spill, b, _element_product(x, p, r, n1, n2, b, h[o + b], k, beta, sign))


@njit(**INNER_DISTINCT)
def add_dihedrals(state, elements, stiffness, prm, nb, b0, b1, f, scratch):
    """f += every dihedral element's force -2 K (phi + beta dphi/dt) grad phi on bodies
    b0..b1. elements: (D, 6) particles; stiffness: (D,) K in N m (J per rad^2); scratch: the
    flat scratch array, whose spill rows it uses from SPILL_MIN_BODIES bodies on."""
    x, v = state[0], state[1]
    m = uint64(b1 - b0)
    n1, n2 = uint64(nb), uint64(2 * nb)
    beta = prm[STIFFNESS_DAMPING]
    spill = spill_arrays(scratch, nb, b0)
    for d in range(elements.shape[0]):
        r = _rows(elements, d, nb, b0)
        if m < SPILL_MIN_BODIES:
            for b in range(m):
                _add_element(f, r, n1, n2, b, _element_force(x, v, r, n1, n2, b,
                                                              stiffness[d], beta))
        else:
            _spill_forces(x, v, spill, r, stiffness[d], beta, nb, m)
            _add_spill(f, spill, r, nb, m)


@njit(**INNER_DISTINCT)
def add_dihedral_operator(x, p, out, elements, stiffness, h, beta, sign, nb, b0, b1, scratch):
    """out += sign (h^2 + h beta) 2 K (grad phi . p) grad phi for every element: its
    Gauss-Newton stiffness (and Rayleigh damping) in the implicit solve, grad phi at x."""
    m = uint64(b1 - b0)
    o = uint64(b0)
    n1, n2 = uint64(nb), uint64(2 * nb)
    spill = spill_arrays(scratch, nb, b0)
    for d in range(elements.shape[0]):
        r = _rows(elements, d, nb, b0)
        if m < SPILL_MIN_BODIES:
            for b in range(m):
                _add_element(out, r, n1, n2, b, _element_product(
                    x, p, r, n1, n2, b, h[o + b], stiffness[d], beta, sign))
        else:
            _spill_products(x, p, h, spill, r, stiffness[d], beta, sign, nb, b0, m)
            _add_spill(out, spill, r, nb, m)


dihedral_stage = only_with_elements(
    add_dihedrals, 2, "add_dihedrals for a body with dihedral elements (their stiffness, "
    "argument 2, (D,)), nothing otherwise.")
dihedral_operator = only_with_elements(
    add_dihedral_operator, 4, "add_dihedral_operator for a body with dihedral elements, "
    "nothing otherwise.")
