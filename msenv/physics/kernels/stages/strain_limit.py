"""Stage: Provot's strain limiting (1995), which keeps a cloth from stretching past a limit.

A soft lattice (or any lattice at a time step too large for its stiffness) stretches far
more than cloth does where the load concentrates, at a held corner, say: Provot's "super-
elastic" effect. After every substep each limited spring (Body.strain_limits) longer than its
limit L_max = (1 + limit) L (L its rest length) is shortened to L_max, its two particles
moving in inverse proportion to their masses (a pinned particle, of infinite mass, stays),
and their velocities changing by their move over the substep's step h, so that velocity and
move agree (Provot's adjustment; the velocity update of Mueller et al. 2007's position-based
dynamics). They move along the spring's direction at the substep's start, n = d - h (v_i -
v_j) (both schemes move x by h v), not along d: an impulse along the line between the
positions it acts at keeps the angular momentum, which moves along d leaked (1 % in 0.5 s of
a spinning cloth held at its limit):

    d = x_i - x_j, l = |d| > L_max,  w = 1 / m,  W = w_i + w_j,
    t: |d + t n / |n|| = L_max, the root nearest 0 (t < 0),
    x_i += w_i t n / (|n| W),  x_j -= w_j t n / (|n| W),  v by the same over h.

The springs are taken one after the other (Gauss-Seidel), forward and then backward every
substep: a spring shortened can stretch its neighbour, which the backward pass and the next
substeps take in turn, so a loaded cloth settles a little past its limit (a strip under
three times its limit's load: its lines 0.6 % of their rest length past it). The
corrections are equal and opposite along the spring: momentum is kept, to rounding, and a
spring within its limit is left bit for bit as it was. Only elongation is limited (a cloth
buckles, it does not compress). A spring found far past its limit gets the velocity of its
correction, e / h: a limit is for a cloth that starts within it. The semi-implicit and
implicit schemes only (the Simulator refuses the others): they move x by the new v, which
the correction then sets to the move that stands; explicit Euler's and RK4's new v carries
the substep's last kick h a, which the move did not make, so that a particle held at its
limit under a load kept the velocity h a while it stood still. The base force of the next
substep (which the semi-implicit scheme keeps in work[W_FORCE]) is updated for the new
velocities' drag. The Simulator leaves out springs whose ends are both pinned (nothing can
move them). A body without limits never compiles this stage (stages/optional.py).
"""

from __future__ import annotations

import numpy as np
from numba import njit, uint64

from msenv.physics.kernels.layout import DRAG, INNER_DISTINCT, JIT, S_STEP, W_FORCE, row
from msenv.physics.kernels.stages.optional import only_with_elements
from msenv.physics.kernels.stages.springs import spring_rows

SWEEPS = 2
"""forward and backward through the springs, every substep"""
STRAIN_LIMITED = ("semi-implicit", "implicit")
"""the integrators that run this stage (see the module)"""


@njit(**INNER_DISTINCT)
def limit_strain(state, bodies, limited, max_lengths, prm, buffers, b0, b1):
    """Shorten every limited spring of bodies b0..b1 that is longer than its limit (see the
    module). limited: (L, 2) the springs' particles, not both pinned; max_lengths: (L,)
    L_max in m."""
    x, v = state[0], state[1]
    inv_mass = bodies[1]
    work, scratch, unstable = buffers[0], buffers[2], buffers[4]
    nb = unstable.shape[0]
    f = work[W_FORCE]
    m = uint64(b1 - b0)
    h = row(S_STEP, nb, b0)
    drag = prm[DRAG]
    count = limited.shape[0]
    for sweep in range(SWEEPS):
        for position in range(count):
            c = position if sweep % 2 == 0 else count - 1 - position
            _limit_spring(x, v, f, inv_mass, scratch, limited, c, max_lengths[c], h, drag,
                          nb, b0, m)


@njit(inline="always", **JIT)
def _limit_spring(x, v, f, inv_mass, scratch, limited, c, longest, h, drag, nb, b0, m):
    """limit_strain's correction of spring c in every body."""
    ix, iy, iz, jx, jy, jz = spring_rows(limited, c, nb, b0)
    mi = row(limited[c, 0], nb, b0)
    mj = row(limited[c, 1], nb, b0)
    for b in range(m):
        step = scratch[h + b]
        dx = x[ix + b] - x[jx + b]
        dy = x[iy + b] - x[jy + b]
        dz = x[iz + b] - x[jz + b]
        squared = dx * dx + dy * dy + dz * dz
        if squared > longest * longest and step > 0.0:  # step 0: frozen this call
            wi = inv_mass[mi + b]
            wj = inv_mass[mj + b]
            length = np.sqrt(squared)
            # Along the spring's direction at the substep's start (x - h v, as both
            # schemes move x by h v), so that the impulse has no moment about the
            # positions it acts at then, which keeps the angular momentum; the move t
            # along it that makes the length L_max: |d + t n| = L_max.
            ex = dx - step * (v[ix + b] - v[jx + b])
            ey = dy - step * (v[iy + b] - v[jy + b])
            ez = dz - step * (v[iz + b] - v[jz + b])
            start = np.sqrt(ex * ex + ey * ey + ez * ez)
            along = (dx * ex + dy * ey + dz * ez) / start
            room = along * along - (length * length - longest * longest)
            if not (room >= 0.0 and along > 0.0):
                # Turned too far in a substep (or of no length then): the spring's own
                # direction, along which the root is L_max - length.
                ex, ey, ez, start = dx, dy, dz, length
                along, room = length, longest * longest
            move = (np.sqrt(room) - along) / (start * (wi + wj))  # t / (|n| W) < 0
            rate = 1.0 / step
            for r, w, e in ((ix, wi, ex), (iy, wi, ey), (iz, wi, ez),
                            (jx, -wj, ex), (jy, -wj, ey), (jz, -wj, ez)):
                shift = w * move * e
                x[r + b] += shift
                v[r + b] += shift * rate
                f[r + b] -= drag * shift * rate


strain_stage = only_with_elements(
    limit_strain, 3, "limit_strain for a body with strain-limited springs (their lengths, "
    "argument 3, (L,)), nothing otherwise.")
