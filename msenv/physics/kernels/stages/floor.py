"""Stage: the floor y = 0, a penalty spring-damper that only pushes, with regularized Coulomb
friction on the tangential velocity v_t = (v_x, v_z).

    N = max(0, -kf y - cf v_y) while y < 0, else 0;   f_y += N;
    f_t += -mu N v_t / sqrt(|v_t|^2 + eps^2)            (viscous below eps = friction_velocity)

A pinned particle takes no floor force (forces do not move it).
"""

from __future__ import annotations

import numpy as np
from numba import njit, uint64

from msenv.physics.kernels.layout import (C_FX, C_FY, C_FZ, C_NORMAL, FLOOR_C, FLOOR_K, FRICTION,
                                          FRICTION_V, INNER_DISTINCT, JIT, row)


@njit(inline="always", **JIT)
def floor_parameters(prm):
    """(kf, cf, mu, eps^2) from the parameter table."""
    return prm[FLOOR_K], prm[FLOOR_C], prm[FRICTION], prm[FRICTION_V] * prm[FRICTION_V]


@njit(inline="always", **JIT)
def contact_rows(nb, b0):
    """Offsets of the contact record's force rows (x, y, z) and normal-force row."""
    return row(C_FX, nb, b0), row(C_FY, nb, b0), row(C_FZ, nb, b0), row(C_NORMAL, nb, b0)


@njit(inline="always", **JIT)
def floor_normal(y, vy, kf, cf):
    """The normal force N = max(0, kf * depth - cf * v_y) while y < 0, else 0."""
    inside = 1.0 if y < 0.0 else 0.0
    normal = inside * (-kf * y - cf * vy)
    pushing = 1.0 if normal > 0.0 else 0.0
    return normal * pushing


@njit(inline="always", **JIT)
def friction_slip(normal, vx, vz, mu, eps2):
    """Friction's viscous coefficient: the force is -slip * v_t, slip = mu N / sqrt(|v_t|^2 +
    eps^2)."""
    return mu * normal / np.sqrt(vx * vx + vz * vz + eps2)


@njit(inline="always", **JIT)
def apply_floor(f, contact, rx, ry, rz, rows, b, normal, vx, vz, mu, eps2, record):
    """Add the floor force of normal force `normal` and tangential velocity (vx, vz) on a
    particle (rows rx, ry, rz of f; body b) to f, and `record` times it to the contact record
    (rows = contact_rows)."""
    slip = friction_slip(normal, vx, vz, mu, eps2)
    f[rx + b] -= slip * vx
    f[ry + b] += normal
    f[rz + b] -= slip * vz
    cfx, cfy, cfz, cn = rows
    contact[cfx + b] -= record * (slip * vx)
    contact[cfy + b] += record * normal
    contact[cfz + b] -= record * (slip * vz)
    contact[cn + b] += record * normal


@njit(**INNER_DISTINCT)
def add_floor(state, topology, prm, nb, b0, b1, f, contact, record):
    """f += the floor force on every free particle of bodies b0..b1, and `record` (1.0 or
    0.0) times it to the contact record."""
    x, v, ext = state
    free, particles = topology[4], topology[5]
    m = uint64(b1 - b0)
    kf, cf, mu, eps2 = floor_parameters(prm)
    rows = contact_rows(nb, b0)
    for i in particles:
        if free[i] == 0.0:
            continue
        rx = row(3 * i, nb, b0)
        ry = rx + uint64(nb)
        rz = ry + uint64(nb)
        for b in range(m):
            normal = floor_normal(x[ry + b], v[ry + b], kf, cf)
            apply_floor(f, contact, rx, ry, rz, rows, b, normal, v[rx + b], v[rz + b], mu, eps2,
                        record)


@njit(**INNER_DISTINCT)
def floor_jacobian(state, topology, prm, nb, b0, b1, jacobian):
    """The floor's linearization for the implicit solve, in `jacobian` (flat (N, 3, P)):
    friction's viscous coefficient on the x and z rows (held over the substep), and on the y
    row 1.0 where the floor pushes (its stiffness kf and damping cf then act on y); zero for
    pinned particles."""
    x, v, ext = state
    free, particles = topology[4], topology[5]
    m = uint64(b1 - b0)
    kf, cf, mu, eps2 = floor_parameters(prm)
    for i in particles:
        rx = row(3 * i, nb, b0)
        ry = rx + uint64(nb)
        rz = ry + uint64(nb)
        free_i = free[i]
        for b in range(m):
            normal = free_i * floor_normal(x[ry + b], v[ry + b], kf, cf)
            slip = friction_slip(normal, v[rx + b], v[rz + b], mu, eps2)
            jacobian[rx + b] = slip
            jacobian[ry + b] = 1.0 if normal > 0.0 else 0.0
            jacobian[rz + b] = slip


@njit(inline="always", **JIT)
def floor_operator_diagonal(jacobian_x, jacobian_y, h, kf, cf):
    """The floor's share of the implicit system's diagonal on x (and z) and on y:
    h * friction coefficient, and (h cf + h^2 kf) where the floor pushes."""
    return h * jacobian_x, (h * cf + h * h * kf) * jacobian_y
