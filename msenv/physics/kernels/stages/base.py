"""Stage: gravity, viscous drag and the external (action) forces, per particle."""

from __future__ import annotations

from numba import njit, uint64

from msenv.physics.kernels.layout import DRAG, GRAVITY, INNER_DISTINCT, JIT, row


@njit(inline="always", **JIT)
def base_force(external, velocity, drag, weight):
    """One component's base force: external - drag v - weight (weight = m g on y, else 0)."""
    return external - drag * velocity - weight


@njit(**INNER_DISTINCT)
def add_base(state, bodies, prm, nb, b0, b1, particles, f):
    """f = the base force of every particle of bodies b0..b1 (f is overwritten)."""
    x, v, ext = state
    mass = bodies[0]
    m = uint64(b1 - b0)
    g = prm[GRAVITY]
    drag = prm[DRAG]
    for i in particles:
        rx = row(3 * i, nb, b0)
        ry = rx + uint64(nb)
        rz = ry + uint64(nb)
        rm = row(i, nb, b0)
        for b in range(m):
            f[rx + b] = base_force(ext[rx + b], v[rx + b], drag, 0.0)
            f[ry + b] = base_force(ext[ry + b], v[ry + b], drag, mass[rm + b] * g)
            f[rz + b] = base_force(ext[rz + b], v[rz + b], drag, 0.0)
