"""Stage: muscles, the actuated springs of actuated voxel cells (EvoGym's voxel actuation,
DiffTaichi's L0 (1 + a act)).

An actuated spring follows the spring law of `springs` with its body's own current rest
length L0 (1 + strength * a), a being the mean actuation of the actuated cells it belongs to
(set between steps by Simulator.set_actuation, held over the substeps). With no actuated
springs this stage costs nothing.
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


@njit(**JIT)
def set_actuation(new, actuation, weights, rest0, strength, nb, out_rest, out_inv_rest):
    """Check `new` (B, A) actuations against [-1, 1] (False, changing nothing, if one is out
    of it or NaN), store them in `actuation` (A, B), and set the actuated springs' rest
    lengths L0 (1 + strength * sum_a weights[s, a] actuation[a, b]) and their inverses in flat
    (A_s, nb) rows; True.

    weights: (A_s, A), each row the mean over the spring's actuated cells; rest0: (A_s,) m.
    Each body's numbers depend on its own actuation only, summed in actuator order.
    """
    num_actuators, num_bodies = actuation.shape
    for b in range(num_bodies):
        for a in range(num_actuators):
            if not abs(new[b, a]) <= 1.0:
                return False
    for b in range(num_bodies):
        for a in range(num_actuators):
            actuation[a, b] = new[b, a]
    m = uint64(num_bodies)
    for s in range(weights.shape[0]):
        base = row(s, nb, 0)
        for b in range(m):
            out_rest[base + b] = 0.0
        for a in range(num_actuators):
            weight = weights[s, a]
            if weight != 0.0:
                for b in range(m):
                    out_rest[base + b] += weight * actuation[a, b]
        length0 = rest0[s]
        for b in range(m):
            length = length0 * (1.0 + strength * out_rest[base + b])
            out_rest[base + b] = length
            out_inv_rest[base + b] = 1.0 / length
    return True
