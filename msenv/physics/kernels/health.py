"""The health check: which bodies blew up in a substep, and putting frozen bodies back.

A body fails a substep when its state is not finite (the sum of x + v over its particles
propagates NaN and inf), a spring stretches past MAX_STRETCH times its rest length, or a free
particle outruns the time step (its largest velocity component past MAX_SPEED). It is then
flagged unstable, put back to its state at the start of the call and frozen (a zero step)
until the Simulator resets it.
"""

from __future__ import annotations

import numpy as np
from numba import njit, uint64

from msenv.physics.kernels.layout import (INNER, JIT, NUM_CONTACT, S_FASTEST, S_HEALTH, S_STEP,
                                          S_STRETCH, W_VBACK, W_XBACK, row)


@njit(inline="always", **JIT)
def failing(step, health, stretch, fastest, max_stretch, max_speed):
    """1 for a body still stepping (step > 0) whose substep failed the health check, else 0."""
    fine = (abs(health) < np.inf) & (stretch <= max_stretch) & (fastest <= max_speed)
    return 1 if (step > 0.0) & (not fine) else 0


@njit(**INNER)
def health_sums(state, topology, nb, b0, b1, scratch):
    """The S_HEALTH and S_FASTEST rows of bodies b0..b1 from their state (the fused explicit
    substep accumulates them itself, in this order: particle by particle, x + v per
    component)."""
    x, v, ext = state
    free, particles = topology[4], topology[5]
    m = uint64(b1 - b0)
    health = row(S_HEALTH, nb, b0)
    fastest = row(S_FASTEST, nb, b0)
    for b in range(m):
        scratch[health + b] = 0.0
        scratch[fastest + b] = 0.0
    for i in particles:
        rx = row(3 * i, nb, b0)
        free_i = free[i]
        for c in range(3):
            rc = rx + uint64(c * nb)
            for b in range(m):
                scratch[health + b] += x[rc + b] + v[rc + b]
                # + 0.0: an unconditional store, see layout.py
                scratch[fastest + b] = max(scratch[fastest + b], free_i * abs(v[rc + b])) + 0.0


@njit(inline="always", **JIT)  # every substep: a call costs more than it does
def freeze_failing(state, nb, b0, b1, work, scratch, unstable, max_stretch, max_speed):
    """Flag, put back and freeze the bodies of b0..b1 that failed this substep; the number of
    them. Counted first in a loop without branches (vectorized), handled only if any."""
    x, v, ext = state
    m = uint64(b1 - b0)
    o = uint64(b0)
    rows = x.shape[0] // nb
    h = row(S_STEP, nb, b0)
    health = row(S_HEALTH, nb, b0)
    stretch = row(S_STRETCH, nb, b0)
    fastest = row(S_FASTEST, nb, b0)
    count = 0
    for b in range(m):
        count += failing(scratch[h + b], scratch[health + b], scratch[stretch + b],
                         scratch[fastest + b], max_stretch, max_speed)
    if count == 0:
        return 0
    xback = work[W_XBACK]
    vback = work[W_VBACK]
    for b in range(m):
        if failing(scratch[h + b], scratch[health + b], scratch[stretch + b],
                   scratch[fastest + b], max_stretch, max_speed):
            unstable[o + b] = True
            scratch[h + b] = 0.0
            for r in range(rows):
                base = row(r, nb, b0)
                x[base + b] = xback[base + b]
                v[base + b] = vback[base + b]
    return count


@njit(**INNER)
def restore_frozen(state, nb, b0, b1, work, scratch, contact):
    """Put every frozen body of b0..b1 back to its state at the start of the call and clear
    its contact record. A frozen body took no step, but a state whose forces are not finite
    still gives 0 * inf = NaN in its update: nothing non-finite may leave the kernel."""
    x, v, ext = state
    m = uint64(b1 - b0)
    rows = x.shape[0] // nb
    h = row(S_STEP, nb, b0)
    frozen = 0
    for b in range(m):
        frozen += 1 if scratch[h + b] == 0.0 else 0
    if frozen == 0:
        return
    xback = work[W_XBACK]
    vback = work[W_VBACK]
    for b in range(m):
        if scratch[h + b] == 0.0:
            for r in range(rows):
                base = row(r, nb, b0)
                x[base + b] = xback[base + b]
                v[base + b] = vback[base + b]
            for r in range(NUM_CONTACT):
                contact[row(r, nb, b0) + b] = 0.0
