"""Stage: muscles, the actuated springs of actuated voxel cells (EvoGym's voxel actuation,
DiffTaichi's L0 (1 + a act)).

An actuated spring follows the spring law of `springs` with its body's own current rest
length L0 (1 + strength * a), a being the mean actuation of the actuated cells it belongs to
(set between steps by Simulator.set_actuation, held over the substeps; the kernel sets the
rest lengths from it at the start of each call). With no actuated springs this stage costs
nothing.
"""

from __future__ import annotations

from numba import njit, uint64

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
def muscle_rest_lengths(actuation, weights, rest0, strength, nb, b0, b1, out_rest,
                        out_inv_rest):
    """The actuated springs' rest lengths L0 (1 + strength * sum_a weights[s, a]
    actuation[a, b]) and their inverses for bodies b0..b1, in flat (A_s, nb) rows.

    weights: (A_s, A), each row the mean over the spring's actuated cells; rest0: (A_s,) m;
    actuation: (A, B). Each body's numbers depend on its own actuation only, summed in
    actuator order. Every call of the kernel sets them for its chunk, before the substeps,
    so that each chunk's thread writes the rows it is about to read."""
    num_actuators = actuation.shape[0]
    m = uint64(b1 - b0)
    o = uint64(b0)
    for s in range(weights.shape[0]):
        base = row(s, nb, b0)
        for b in range(m):
            out_rest[base + b] = 0.0
        for a in range(num_actuators):
            weight = weights[s, a]
            if weight != 0.0:
                for b in range(m):
                    out_rest[base + b] += weight * actuation[a, o + b]
        length0 = rest0[s]
        for b in range(m):
            length = length0 * (1.0 + strength * out_rest[base + b])
            out_rest[base + b] = length
            out_inv_rest[base + b] = 1.0 / length


@njit(**JIT)
def set_actuation(new, actuation):
    """Check `new` (B, A) actuations against [-1, 1] (False, changing nothing, if one is out
    of it or NaN) and store them in `actuation` (A, B); True. The kernel's next call sets
    the rest lengths from them (muscle_rest_lengths)."""
    num_actuators, num_bodies = actuation.shape
    for b in range(num_bodies):
        for a in range(num_actuators):
            if not abs(new[b, a]) <= 1.0:
                return False
    for b in range(num_bodies):
        for a in range(num_actuators):
            actuation[a, b] = new[b, a]
    return True


@njit(**JIT)
def rest_lengths_now(actuation, weights, rest0, strength, nb, out_rest, out_inv_rest):
    """muscle_rest_lengths for every body, from Python (the rest lengths after a reset, a
    parameter change, or for a query between set_actuation and the next step)."""
    muscle_rest_lengths(actuation, weights, rest0, strength, nb, 0, actuation.shape[1],
                        out_rest, out_inv_rest)
