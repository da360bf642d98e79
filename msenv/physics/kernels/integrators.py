"""The four time integrators, each a loop over the force stages, and the chunked entry points
that take all substeps of a step for a batch of bodies in one call.

Every integrator gets its forces from the same stages (stages/): the fused explicit substep
calls their laws inside one particle pass, RK4's four evaluations and the implicit solve call
`forces`, and the implicit solve adds the Jacobian terms the stages give. A new force is one
stage module and one line in `forces` (and in `_explicit_substep`'s passes, for the fused
path), not a change to each integrator. Contact enters the implicit solve explicitly (its
force at the substep's start, no Jacobian): its stiffness is the floor's, well inside the
explicit limit at the default time step. Rod bending and twist enter it with their
Gauss-Newton stiffness (stages/bending.py, stages/dihedral.py): a finely divided rod's
bending modes are fast (w ~ 1 / l^2), and an explicit bending force would bring back the
step limit the implicit scheme is for.

A loop over particles whose inner loop writes several rows of one array (x, y, z of f, say)
reads the particle numbers from an array, `particles` (0..N-1), instead of counting them. LLVM
guards each vectorized inner loop with a check that the rows it writes do not overlap the rows
it reads; where the row offsets are affine in the particle number, it hoists that check out of
the particle loop, where it spans all rows of the array, always fails, and the loop runs
scalar. A loaded offset keeps the check per particle.
"""

from __future__ import annotations

from numba import njit, prange, uint64

from msenv.physics.kernels.health import freeze_failing, health_sums, restore_frozen
from msenv.physics.kernels.layout import (C_NORMAL, C_PEAK, CG_ITER, CG_TOL, DAMPING, DISTINCT,
                                          DRAG, DT, FLOOR_C, FLOOR_K, GRAVITY, JIT, MAX_SPEED,
                                          MAX_STRETCH, MUSCLE_STRENGTH, NUM_CONTACT,
                                          S_ALPHA, S_BB, S_BETA,
                                          S_CONVERGED, S_FASTEST, S_HEALTH, S_NORMAL, S_PAP,
                                          S_RR, S_RR_NEW, S_STEP, S_STRETCH, STIFFNESS_DAMPING,
                                          W_ADIR, W_DIR, W_DV, W_FLOOR, W_FORCE, W_RES, W_V0,
                                          W_VACC, W_VBACK, W_X0, W_XACC, W_XBACK, row)
from msenv.physics.kernels.layout import INNER, INNER_DISTINCT
from msenv.physics.kernels.stages.base import add_base, base_force
from msenv.physics.kernels.stages.bending import bending_operator, bending_stage
from msenv.physics.kernels.stages.contact import contact_stage
from msenv.physics.kernels.stages.dihedral import dihedral_operator, dihedral_stage
from msenv.physics.kernels.stages.floor import (add_floor, apply_floor, contact_rows,
                                                floor_jacobian, floor_normal,
                                                floor_operator_diagonal, floor_parameters)
from msenv.physics.kernels.stages.muscles import add_muscles, muscle_rest_lengths
from msenv.physics.kernels.stages.springs import add_springs, spring_jacobians, spring_operator
from msenv.physics.kernels.stages.strain_limit import strain_stage


@njit(**INNER)
def forces(state, bodies, topology, prm, nb, b0, b1, buffers, record):
    """work[W_FORCE] = the total force on bodies b0..b1 at `state`, stage by stage (the one
    list of stages); `record` (1.0 or 0.0) times the floor force goes into the contact record."""
    work, scratch, contact = buffers[0], buffers[2], buffers[3]
    f = work[W_FORCE]
    add_base(state, bodies, prm, nb, b0, b1, topology[5], f)
    add_springs(state, bodies, topology, prm, nb, b0, b1, f, scratch)
    add_muscles(state, bodies, topology, prm, nb, b0, b1, f, scratch)
    bending_stage(state, topology[14], topology[15], prm, nb, b0, b1, f, scratch)
    dihedral_stage(state, topology[16], topology[17], prm, nb, b0, b1, f, scratch)
    contact_stage(state, topology, prm, nb, b0, b1, f, buffers[6], buffers[7])
    add_floor(state, topology, prm, nb, b0, b1, f, contact, record)


@njit(**INNER_DISTINCT)
def _explicit_substep(state, bodies, topology, prm, b0, b1, buffers, explicit_euler):
    """One semi-implicit (or explicit) Euler substep of bodies b0..b1, in two passes.

    The stages' forces, fused: the spring and muscle passes, then one pass per particle that
    adds the floor force, updates v and x, accumulates the health sums and leaves the base
    force of the next substep in f (which must hold it on entry). Friction is skipped for a
    particle that touches the floor in none of these bodies: it is exactly zero there.
    """
    x, v, ext = state
    mass, inv_mass = bodies[0], bodies[1]
    free, particles = topology[4], topology[5]
    work, spr, scratch, contact, unstable = buffers[:5]
    nb = unstable.shape[0]
    f = work[W_FORCE]
    m = uint64(b1 - b0)
    g = prm[GRAVITY]
    drag = prm[DRAG]
    kf, cf, mu, eps2 = floor_parameters(prm)
    h = row(S_STEP, nb, b0)
    health = row(S_HEALTH, nb, b0)
    fastest = row(S_FASTEST, nb, b0)
    normal_row = row(S_NORMAL, nb, b0)
    rows = contact_rows(nb, b0)
    add_springs(state, bodies, topology, prm, nb, b0, b1, f, scratch)
    add_muscles(state, bodies, topology, prm, nb, b0, b1, f, scratch)
    bending_stage(state, topology[14], topology[15], prm, nb, b0, b1, f, scratch)
    dihedral_stage(state, topology[16], topology[17], prm, nb, b0, b1, f, scratch)
    contact_stage(state, topology, prm, nb, b0, b1, f, buffers[6], buffers[7])
    for b in range(m):
        scratch[health + b] = 0.0
        scratch[fastest + b] = 0.0
    for i in particles:
        rx = row(3 * i, nb, b0)
        ry = rx + uint64(nb)
        rz = ry + uint64(nb)
        rm = row(i, nb, b0)
        free_i = free[i]
        # The floor stage's law, where the floor pushes a free particle in any of the bodies.
        touching = 0  # an integer count: a float sum would keep the loop scalar
        for b in range(m):
            normal = free_i * floor_normal(x[ry + b], v[ry + b], kf, cf)
            scratch[normal_row + b] = normal
            touching += 1 if normal > 0.0 else 0
        if touching > 0:
            for b in range(m):
                apply_floor(f, contact, rx, ry, rz, rows, b, scratch[normal_row + b], v[rx + b],
                            v[rz + b], mu, eps2, 1.0)
        for b in range(m):
            step = scratch[h + b]
            scale = step * inv_mass[rm + b]  # 0 for a pinned particle: it keeps its velocity
            weight = mass[rm + b] * g
            px = x[rx + b]
            py = x[ry + b]
            pz = x[rz + b]
            qx = v[rx + b]
            qy = v[ry + b]
            qz = v[rz + b]
            if explicit_euler:
                px += step * qx
                py += step * qy
                pz += step * qz
                qx += scale * f[rx + b]
                qy += scale * f[ry + b]
                qz += scale * f[rz + b]
            else:
                qx += scale * f[rx + b]
                qy += scale * f[ry + b]
                qz += scale * f[rz + b]
                px += step * qx
                py += step * qy
                pz += step * qz
            x[rx + b] = px
            x[ry + b] = py
            x[rz + b] = pz
            v[rx + b] = qx
            v[ry + b] = qy
            v[rz + b] = qz
            # The health sums in health_sums' order: particle by particle, x + v.
            total = scratch[health + b] + (px + qx)
            total += py + qy
            scratch[health + b] = total + (pz + qz)
            scratch[fastest + b] = max(scratch[fastest + b], free_i * abs(qx),
                                       free_i * abs(qy), free_i * abs(qz))
            f[rx + b] = base_force(ext[rx + b], qx, drag, 0.0)
            f[ry + b] = base_force(ext[ry + b], qy, drag, weight)
            f[rz + b] = base_force(ext[rz + b], qz, drag, 0.0)


@njit(**INNER)
def _rk4_substep(state, bodies, topology, prm, b0, b1, buffers):
    """One classical Runge-Kutta substep of bodies b0..b1 (four evaluations of `forces`),
    then its health sums."""
    x, v, ext = state
    inv_mass = bodies[1]
    work, scratch, unstable = buffers[0], buffers[2], buffers[4]
    nb = unstable.shape[0]
    rows = x.shape[0] // nb
    m = uint64(b1 - b0)
    h = row(S_STEP, nb, b0)
    f = work[W_FORCE]
    x0 = work[W_X0]
    v0 = work[W_V0]
    xacc = work[W_XACC]
    vacc = work[W_VACC]
    for r in range(rows):
        base = row(r, nb, b0)
        for b in range(m):
            x0[base + b] = x[base + b]
            v0[base + b] = v[base + b]
            xacc[base + b] = 0.0
            vacc[base + b] = 0.0
    for stage in range(4):
        forces(state, bodies, topology, prm, nb, b0, b1, buffers, 1.0 if stage == 0 else 0.0)
        weight = 1.0 if stage == 0 or stage == 3 else 2.0
        fraction = 0.5 if stage < 2 else 1.0
        for r in range(rows):
            base = row(r, nb, b0)
            rm = row(r // 3, nb, b0)
            for b in range(m):
                acceleration = inv_mass[rm + b] * f[base + b]
                xacc[base + b] += weight * v[base + b]
                vacc[base + b] += weight * acceleration
                x[base + b] = x0[base + b] + fraction * scratch[h + b] * v[base + b]
                v[base + b] = v0[base + b] + fraction * scratch[h + b] * acceleration
    for r in range(rows):
        base = row(r, nb, b0)
        for b in range(m):
            x[base + b] = x0[base + b] + scratch[h + b] / 6.0 * xacc[base + b]
            v[base + b] = v0[base + b] + scratch[h + b] / 6.0 * vacc[base + b]
    health_sums(state, topology, nb, b0, b1, scratch)


@njit(**INNER)
def _system_operator(p, out, x, bodies, topology, prm, h, nb, b0, b1, buffers):
    """out = S A p, A = M + h (drag + D + floor damping and friction) + h^2 (K + floor
    stiffness), K and D including the rods' bending (linearized at x), S zeroing the rows of
    pinned particles (their dv is 0: a filtered solve)."""
    mass, k = bodies[0], bodies[2]
    springs, types, particles = topology[0], topology[1], topology[5]
    work, spr = buffers[0], buffers[1]
    jacobian = work[W_FLOOR]
    m = uint64(b1 - b0)
    o = uint64(b0)
    drag = prm[DRAG]
    kf = prm[FLOOR_K]
    cf = prm[FLOOR_C]
    for i in particles:
        rx = row(3 * i, nb, b0)
        ry = rx + uint64(nb)
        rz = ry + uint64(nb)
        rm = row(i, nb, b0)
        for b in range(m):
            hb = h[o + b]
            diagonal = mass[rm + b] + hb * drag
            tangential, normal = floor_operator_diagonal(jacobian[rx + b], jacobian[ry + b], hb,
                                                         kf, cf)
            out[rx + b] = (diagonal + tangential) * p[rx + b]
            out[ry + b] = (diagonal + normal) * p[ry + b]
            out[rz + b] = (diagonal + hb * jacobian[rz + b]) * p[rz + b]
    spring_operator(p, out, k, springs, types, spr, prm[DAMPING], prm[STIFFNESS_DAMPING], h, nb,
                    b0, b1, 1.0)
    bending_operator(x, p, out, topology[14], topology[15], h, prm[STIFFNESS_DAMPING],
                     1.0, nb, b0, b1, buffers[2])
    dihedral_operator(x, p, out, topology[16], topology[17], h, prm[STIFFNESS_DAMPING],
                      1.0, nb, b0, b1, buffers[2])
    _filter(out, topology, nb, b0, b1)


@njit(**INNER)
def _filter(a, topology, nb, b0, b1):
    """Zero the rows of pinned particles in a flat (N, 3, P) array."""
    free, particles = topology[4], topology[5]
    m = uint64(b1 - b0)
    for i in particles:
        if free[i] == 0.0:
            for c in range(3):
                base = row(3 * i + c, nb, b0)
                for b in range(m):
                    a[base + b] = 0.0


@njit(**INNER)
def _dot(a, c, out, nb, b0, b1):
    """out[b] = sum over particles and components of a * c, for bodies b0..b1."""
    rows = a.shape[0] // nb
    m = uint64(b1 - b0)
    o = uint64(b0)
    for b in range(m):
        out[o + b] = 0.0
    for r in range(rows):
        base = row(r, nb, b0)
        for b in range(m):
            out[o + b] += a[base + b] * c[base + b]


CG_FLOOR = 1e-150
"""a squared residual (N^2 s^2) below which the solve stops however small the first was: a body
at rest decays its residual geometrically, step after step, and below about this the products
d . A d underflow to denormals and zeros, and alpha = rr / pap to 0 / 0 (a rope lying straight
on the floor was frozen as unstable after 1.1 s)"""


@njit(**INNER)
def _implicit_substep(state, bodies, topology, prm, b0, b1, buffers):
    """Linearized backward Euler (Baraff & Witkin 1998), solved by matrix-free CG per body.

    (M - h df/dv - h^2 df/dx) dv = h (f + h df/dx v);  v += dv;  x += h v, with the rows of
    pinned particles filtered out (dv = 0). The floor enters as stiffness kf and damping cf on
    y where it pushes, friction as the viscous coefficient mu N / sqrt(|v_t|^2 + eps^2) on x
    and z, taken at the substep's start.
    """
    x, v, ext = state
    k = bodies[2]
    springs, types = topology[0], topology[1]
    work, spr, scratch, unstable = buffers[0], buffers[1], buffers[2], buffers[4]
    nb = unstable.shape[0]
    rows = x.shape[0] // nb
    m = uint64(b1 - b0)
    o = uint64(b0)
    f = work[W_FORCE]
    res = work[W_RES]
    direction = work[W_DIR]
    a_direction = work[W_ADIR]
    dv = work[W_DV]
    jacobian = work[W_FLOOR]
    h = scratch[S_STEP * nb:(S_STEP + 1) * nb]
    rr = scratch[S_RR * nb:(S_RR + 1) * nb]
    rr_new = scratch[S_RR_NEW * nb:(S_RR_NEW + 1) * nb]
    bb = scratch[S_BB * nb:(S_BB + 1) * nb]
    pap = scratch[S_PAP * nb:(S_PAP + 1) * nb]
    alpha = scratch[S_ALPHA * nb:(S_ALPHA + 1) * nb]
    beta = scratch[S_BETA * nb:(S_BETA + 1) * nb]
    converged = scratch[S_CONVERGED * nb:(S_CONVERGED + 1) * nb]
    forces(state, bodies, topology, prm, nb, b0, b1, buffers, 1.0)
    spring_jacobians(state, bodies, topology, nb, b0, b1, spr)
    floor_jacobian(state, topology, prm, nb, b0, b1, jacobian)

    # Right-hand side h f - h^2 K v, with K the (positive) stiffness of springs and floor.
    for r in range(rows):
        base = row(r, nb, b0)
        for b in range(m):
            res[base + b] = h[o + b] * f[base + b]
    kf = prm[FLOOR_K]
    for i in range(rows // 3):
        ry = row(3 * i + 1, nb, b0)
        for b in range(m):
            res[ry + b] -= h[o + b] * h[o + b] * kf * jacobian[ry + b] * v[ry + b]
    # The spring, bending and dihedral operators with no damping apply h^2 K alone.
    spring_operator(v, res, k, springs, types, spr, 0.0, 0.0, h, nb, b0, b1, -1.0)
    bending_operator(x, v, res, topology[14], topology[15], h, 0.0, -1.0, nb, b0, b1,
                     scratch)
    dihedral_operator(x, v, res, topology[16], topology[17], h, 0.0, -1.0, nb, b0, b1,
                      scratch)
    _filter(res, topology, nb, b0, b1)

    for r in range(rows):
        base = row(r, nb, b0)
        for b in range(m):
            dv[base + b] = 0.0
            direction[base + b] = res[base + b]
    _dot(res, res, rr, nb, b0, b1)
    tol2 = prm[CG_TOL] * prm[CG_TOL]
    for b in range(m):
        bb[o + b] = rr[o + b]
    for _ in range(int(prm[CG_ITER])):
        remaining = 0
        for b in range(m):
            small = (rr[o + b] <= tol2 * bb[o + b]) | (rr[o + b] <= CG_FLOOR)
            converged[o + b] = 1.0 if small else 0.0
            remaining += 1 - int(converged[o + b])
        if remaining == 0:
            break
        _system_operator(direction, a_direction, x, bodies, topology, prm, h, nb, b0, b1,
                         buffers)
        _dot(direction, a_direction, pap, nb, b0, b1)
        for b in range(m):
            # A converged body takes no further step, so it ends where it would alone.
            alpha[o + b] = 0.0 if converged[o + b] > 0.0 else rr[o + b] / pap[o + b]
        for r in range(rows):
            base = row(r, nb, b0)
            for b in range(m):
                dv[base + b] += alpha[o + b] * direction[base + b]
                res[base + b] -= alpha[o + b] * a_direction[base + b]
        _dot(res, res, rr_new, nb, b0, b1)
        for b in range(m):
            beta[o + b] = 0.0 if converged[o + b] > 0.0 else rr_new[o + b] / rr[o + b]
            rr[o + b] = rr_new[o + b]
        for r in range(rows):
            base = row(r, nb, b0)
            for b in range(m):
                direction[base + b] = res[base + b] + beta[o + b] * direction[base + b]

    for r in range(rows):
        base = row(r, nb, b0)
        for b in range(m):
            v[base + b] += dv[base + b]
            x[base + b] += h[o + b] * v[base + b]
    health_sums(state, topology, nb, b0, b1, scratch)


@njit(**INNER)
def _begin_call(state, bodies, topology, prm, buffers, b0, b1):
    """Before the substeps: each body's step (0 when frozen), the muscles' rest lengths from
    their actuation, the contact record cleared, the state backed up, and the base force in
    work[W_FORCE] (where the explicit substep expects it)."""
    x, v, ext = state
    work, spr, scratch, contact, unstable, time = buffers[:6]
    nb = unstable.shape[0]
    rows = x.shape[0] // nb
    m = uint64(b1 - b0)
    o = uint64(b0)
    h = row(S_STEP, nb, b0)
    xback = work[W_XBACK]
    vback = work[W_VBACK]
    for b in range(m):
        scratch[h + b] = 0.0 if unstable[o + b] else prm[DT]
    muscle_rest_lengths(bodies[5], bodies[6], bodies[7], prm[MUSCLE_STRENGTH], nb, b0, b1,
                        bodies[3], bodies[4])
    for r in range(NUM_CONTACT):
        base = row(r, nb, b0)
        for b in range(m):
            contact[base + b] = 0.0
    for r in range(rows):
        base = row(r, nb, b0)
        for b in range(m):
            xback[base + b] = x[base + b]
            vback[base + b] = v[base + b]
    add_base(state, bodies, prm, nb, b0, b1, topology[5], work[W_FORCE])
    _clear_substep(scratch, contact, nb, b0, b1)


@njit(inline="always", **JIT)  # every substep: a call costs more than it does
def _clear_substep(scratch, contact, nb, b0, b1):
    """Zero the records a substep accumulates: the largest stretch and the normal force."""
    m = uint64(b1 - b0)
    stretch = row(S_STRETCH, nb, b0)
    normal = row(C_NORMAL, nb, b0)
    for b in range(m):
        scratch[stretch + b] = 0.0
        contact[normal + b] = 0.0


@njit(inline="always", **JIT)  # every substep: a call costs more than it does
def _end_substep(state, bodies, topology, prm, buffers, b0, b1):
    """After a substep (whose health sums are in scratch): the peak normal force, the
    failing bodies flagged and frozen, the records cleared for the next substep."""
    work, spr, scratch, contact, unstable, time = buffers[:6]
    nb = unstable.shape[0]
    m = uint64(b1 - b0)
    normal = row(C_NORMAL, nb, b0)
    peak = row(C_PEAK, nb, b0)
    for b in range(m):
        # + 0.0: an unconditional store, see layout.py
        contact[peak + b] = max(contact[peak + b], contact[normal + b]) + 0.0
    if freeze_failing(state, nb, b0, b1, work, scratch, unstable, prm[MAX_STRETCH],
                      prm[MAX_SPEED]):
        # The frozen bodies' coming base force, from their restored state.
        add_base(state, bodies, prm, nb, b0, b1, topology[5], work[W_FORCE])
    _clear_substep(scratch, contact, nb, b0, b1)


@njit(**INNER)
def _end_call(state, prm, buffers, substeps, b0, b1):
    """After the substeps: frozen bodies put back, the others' time advanced."""
    work, spr, scratch, contact, unstable, time = buffers[:6]
    nb = unstable.shape[0]
    o = uint64(b0)
    restore_frozen(state, nb, b0, b1, work, scratch, contact)
    for b in range(uint64(b1 - b0)):
        if not unstable[o + b]:
            time[o + b] += substeps * prm[DT]


# One chunk function per integrator (and a threaded entry point for each): the first step
# compiles only the integrator in use. Each advances bodies b0..b1 by `substeps` substeps,
# flagging and freezing any that become unstable: such a body is put back to its state at the
# start of the call and no longer moves (nor does its time). Arguments: see `layout`.
@njit(**DISTINCT)
def chunk_euler(state, bodies, topology, prm, buffers, substeps, b0, b1):
    """Explicit Euler substeps of bodies b0..b1 (the seed's scheme)."""
    _begin_call(state, bodies, topology, prm, buffers, b0, b1)
    for _ in range(substeps):
        _explicit_substep(state, bodies, topology, prm, b0, b1, buffers, True)
        _end_substep(state, bodies, topology, prm, buffers, b0, b1)
    _end_call(state, prm, buffers, substeps, b0, b1)


@njit(**DISTINCT)
def chunk_semi_implicit(state, bodies, topology, prm, buffers, substeps, b0, b1):
    """Semi-implicit (symplectic) Euler substeps of bodies b0..b1."""
    _begin_call(state, bodies, topology, prm, buffers, b0, b1)
    for _ in range(substeps):
        _explicit_substep(state, bodies, topology, prm, b0, b1, buffers, False)
        strain_stage(state, bodies, topology[18], topology[19], prm, buffers, b0, b1)
        _end_substep(state, bodies, topology, prm, buffers, b0, b1)
    _end_call(state, prm, buffers, substeps, b0, b1)


@njit(**DISTINCT)
def chunk_rk4(state, bodies, topology, prm, buffers, substeps, b0, b1):
    """Classical Runge-Kutta substeps of bodies b0..b1."""
    _begin_call(state, bodies, topology, prm, buffers, b0, b1)
    for _ in range(substeps):
        _rk4_substep(state, bodies, topology, prm, b0, b1, buffers)
        _end_substep(state, bodies, topology, prm, buffers, b0, b1)
    _end_call(state, prm, buffers, substeps, b0, b1)


@njit(**DISTINCT)
def chunk_implicit(state, bodies, topology, prm, buffers, substeps, b0, b1):
    """Linearized backward Euler substeps of bodies b0..b1."""
    _begin_call(state, bodies, topology, prm, buffers, b0, b1)
    for _ in range(substeps):
        _implicit_substep(state, bodies, topology, prm, b0, b1, buffers)
        strain_stage(state, bodies, topology[18], topology[19], prm, buffers, b0, b1)
        _end_substep(state, bodies, topology, prm, buffers, b0, b1)
    _end_call(state, prm, buffers, substeps, b0, b1)


_PARALLEL = dict(cache=True, parallel=True, error_model="numpy", _nrt=False)
# numba hands a parallel loop's tuple arguments to its threads one level deep: the buffers
# are unpacked before the loop and packed again inside it, as the contact buffer is a tuple.


@njit(**_PARALLEL)
def parallel_euler(state, bodies, topology, prm, buffers, substeps, chunks):
    """chunk_euler over the body ranges chunks[c]..chunks[c + 1], spread over threads."""
    work, spr, scratch, contact, unstable, time, boxes, function = buffers
    for c in prange(chunks.shape[0] - 1):
        chunk_euler(
            state, bodies, topology, prm,
            (work, spr, scratch, contact, unstable, time, boxes, function), substeps,
            chunks[c], chunks[c + 1])


@njit(**_PARALLEL)
def parallel_semi_implicit(state, bodies, topology, prm, buffers, substeps, chunks):
    """chunk_semi_implicit over the body ranges chunks[c]..chunks[c + 1], spread over threads."""
    work, spr, scratch, contact, unstable, time, boxes, function = buffers
    for c in prange(chunks.shape[0] - 1):
        chunk_semi_implicit(
            state, bodies, topology, prm,
            (work, spr, scratch, contact, unstable, time, boxes, function), substeps,
            chunks[c], chunks[c + 1])


@njit(**_PARALLEL)
def parallel_rk4(state, bodies, topology, prm, buffers, substeps, chunks):
    """chunk_rk4 over the body ranges chunks[c]..chunks[c + 1], spread over threads."""
    work, spr, scratch, contact, unstable, time, boxes, function = buffers
    for c in prange(chunks.shape[0] - 1):
        chunk_rk4(
            state, bodies, topology, prm,
            (work, spr, scratch, contact, unstable, time, boxes, function), substeps,
            chunks[c], chunks[c + 1])


@njit(**_PARALLEL)
def parallel_implicit(state, bodies, topology, prm, buffers, substeps, chunks):
    """chunk_implicit over the body ranges chunks[c]..chunks[c + 1], spread over threads."""
    work, spr, scratch, contact, unstable, time, boxes, function = buffers
    for c in prange(chunks.shape[0] - 1):
        chunk_implicit(
            state, bodies, topology, prm,
            (work, spr, scratch, contact, unstable, time, boxes, function), substeps,
            chunks[c], chunks[c + 1])


# A batch of one body (a single env, each env of Gymnasium's SyncVectorEnv) steps through
# these: the chunk function called with its bounds as constants, which numba passes on as
# literal types to every function it calls directly, so that each of their per-body loops is
# one iteration long at compile time. LLVM then emits straight-line code instead of a vector
# loop with its trip-count checks around one element; the arithmetic, and so every result,
# is the same. The stages chosen through @overload (bending, dihedral, strain limit, contact)
# are typed without the literals and keep their general loops.
@njit(**DISTINCT)
def single_euler(state, bodies, topology, prm, buffers, substeps):
    """chunk_euler of body 0 alone (a batch of one)."""
    chunk_euler(state, bodies, topology, prm, buffers, substeps, 0, 1)


@njit(**DISTINCT)
def single_semi_implicit(state, bodies, topology, prm, buffers, substeps):
    """chunk_semi_implicit of body 0 alone (a batch of one)."""
    chunk_semi_implicit(state, bodies, topology, prm, buffers, substeps, 0, 1)


@njit(**DISTINCT)
def single_rk4(state, bodies, topology, prm, buffers, substeps):
    """chunk_rk4 of body 0 alone (a batch of one)."""
    chunk_rk4(state, bodies, topology, prm, buffers, substeps, 0, 1)


@njit(**DISTINCT)
def single_implicit(state, bodies, topology, prm, buffers, substeps):
    """chunk_implicit of body 0 alone (a batch of one)."""
    chunk_implicit(state, bodies, topology, prm, buffers, substeps, 0, 1)


SINGLE = {
    "euler": single_euler,
    "semi-implicit": single_semi_implicit,
    "rk4": single_rk4,
    "implicit": single_implicit,
}
"""integrator name -> the entry point of a batch of one body"""


SCHEMES = {
    "euler": (chunk_euler, parallel_euler),
    "semi-implicit": (chunk_semi_implicit, parallel_semi_implicit),
    "rk4": (chunk_rk4, parallel_rk4),
    "implicit": (chunk_implicit, parallel_implicit),
}
"""integrator name -> (chunk function, threaded entry point)"""
