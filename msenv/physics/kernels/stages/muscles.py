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
