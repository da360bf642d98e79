"""Stage: muscles, the actuated springs of actuated voxel cells (EvoGym's voxel actuation,
DiffTaichi's L0 (1 + a act)).

An actuated spring follows the spring law of `springs` with its body's own current rest
length L0 (1 + strength * a), a being the mean actuation of the actuated cells it belongs to
(set between steps by Simulator.set_actuation, held over the substeps). With no actuated
springs this stage costs nothing.
"""

from __future__ import annotations

from numba import njit, prange, uint64

from msenv.physics.kernels.layout import DAMPING, JIT, S_STRETCH, STIFFNESS_DAMPING, row
from msenv.physics.kernels.stages.springs import apply_springs


@njit(inline="always", **JIT)  # called every substep: see integrators
def add_muscles(state, bodies, topology, prm, nb, b0, b1, f, scratch):
    """f += every actuated spring's force on bodies b0..b1 at its body's current rest length;
    the S_STRETCH row of scratch takes the largest stretch."""
    x, v, ext = state
    springs, types, rest = topology[0], topology[1], topology[2]
    apply_springs(x, v, f, row(S_STRETCH, nb, b0), scratch, springs, types, rest.shape[0],
                  springs.shape[0], bodies[2], bodies[3], bodies[4], 1, prm[DAMPING],
                  prm[STIFFNESS_DAMPING], nb, b0, b1)


@njit(inline="always", **JIT)
def _store_actuation(new, actuation):
    """Check `new` (B, A) against [-1, 1] (False, changing nothing, if an entry is out of it
    or NaN), then store it in `actuation` (A, B); True."""
    num_actuators, num_bodies = actuation.shape
    for b in range(num_bodies):
        for a in range(num_actuators):
            if not abs(new[b, a]) <= 1.0:
                return False
    for b in range(num_bodies):
        for a in range(num_actuators):
            actuation[a, b] = new[b, a]
    return True


@njit(inline="always", **JIT)
def _muscle_rows(actuation, weights, rest0, strength, nb, b0, b1, out_rest, out_inv_rest):
    """The actuated springs' rest lengths and their inverses for bodies b0..b1 (see
    set_actuation)."""
    m = uint64(b1 - b0)
    num_actuators = actuation.shape[0]
    first = uint64(b0)
    for s in range(weights.shape[0]):
        base = row(s, nb, b0)
        for b in range(m):
            out_rest[base + b] = 0.0
        for a in range(num_actuators):
            weight = weights[s, a]
            if weight != 0.0:
                for b in range(m):
                    out_rest[base + b] += weight * actuation[a, first + b]
        length0 = rest0[s]
        for b in range(m):
            length = length0 * (1.0 + strength * out_rest[base + b])
            out_rest[base + b] = length
            out_inv_rest[base + b] = 1.0 / length


@njit(**JIT)
def set_actuation(new, actuation, weights, rest0, strength, nb, out_rest, out_inv_rest):
    """Check `new` (B, A) actuations against [-1, 1] (False, changing nothing, if one is out
    of it or NaN), store them in `actuation` (A, B), and set the actuated springs' rest
    lengths L0 (1 + strength * sum_a weights[s, a] actuation[a, b]) and their inverses in flat
    (A_s, nb) rows; True.

    weights: (A_s, A), each row the mean over the spring's actuated cells; rest0: (A_s,) m.
    Each body's numbers depend on its own actuation only, summed in actuator order.
    """
    if not _store_actuation(new, actuation):
        return False
    _muscle_rows(actuation, weights, rest0, strength, nb, 0, actuation.shape[1], out_rest,
                 out_inv_rest)
    return True


@njit(cache=True, parallel=True, error_model="numpy")
def set_actuation_parallel(new, actuation, weights, rest0, strength, nb, out_rest,
                           out_inv_rest, chunks):
    """set_actuation with the bodies' chunks (the kernel's, chunks[0]..chunks[-1]) spread
    over threads: a muscle task sets its actuation every step, and at B = 1024 this pass
    over every actuated spring of every body took a tenth of a step on one thread. Each
    body's numbers are those of set_actuation, bit for bit."""
    if not _store_actuation(new, actuation):
        return False
    for c in prange(chunks.shape[0] - 1):
        _muscle_rows(actuation, weights, rest0, strength, nb, chunks[c], chunks[c + 1],
                     out_rest, out_inv_rest)
    return True
