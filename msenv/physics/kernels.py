"""The compiled hot loop: all substeps of a step, for a batch of bodies, in one call.

Layout: every per-particle array is (N, 3, B) — particle, component, body — passed flat, so
the innermost loop of every pass runs over bodies, which share one topology. Those loops read
contiguous memory, have no float reductions (LLVM may not reorder a float sum; counts are
integers) and index with unsigned offsets (no wraparound checks), so LLVM vectorizes them; a
body computes exactly the same numbers whatever batch it is in.
No fast-math and numpy's error model: IEEE arithmetic bit for bit, and a division by zero
gives inf/NaN (caught by the health check) instead of a branch in the loop.

Row r of a flat (R, B) array for bodies b0.. starts at offset r * B + b0; `_row` computes it.

A loop over particles whose inner loop writes several rows of one array (x, y, z of f, say)
reads the particle numbers from an array, `particles` (0..N-1), instead of counting them. LLVM
guards each vectorized inner loop with a check that the rows it writes do not overlap the rows
it reads; where the row offsets are affine in the particle number, it hoists that check out of
the particle loop, where it spans all rows of the array, always fails, and the loop runs scalar
(a semi-implicit substep at B = 1024 took 1.3x as long so). A loaded offset keeps the check per
particle.
"""

from __future__ import annotations

import contextlib
import sys

import numpy as np
from numba import njit, prange, uint64
from numba.core import event
from numba.core.compiler import CompilerBase, DefaultPassBuilder

# Kernel codes of the integrators, in the order of params.INTEGRATORS.
EULER, SEMI_IMPLICIT, RK4, IMPLICIT = 0, 1, 2, 3

# Slots of the scalar parameter vector `prm`.
(GRAVITY, DRAG, DAMPING, FLOOR_K, FLOOR_C, FRICTION, FRICTION_V, MAX_STRETCH, DT, CG_TOL, CG_ITER,
 MAX_SPEED, STIFFNESS_DAMPING) = range(13)
NUM_PRM = 13

# Slots of the work array (W, N * 3 * B).
W_FORCE, W_X0, W_V0, W_XACC, W_VACC, W_XBACK, W_VBACK, W_RES, W_DIR, W_ADIR, W_DV, W_FLOOR = range(12)
NUM_WORK = 12

# Rows of the per-body scratch array (K * B).
(S_STEP, S_INV_MASS, S_STRETCH, S_HEALTH, S_FASTEST, S_RR, S_RR_NEW, S_BB, S_PAP, S_ALPHA, S_BETA,
 S_CONVERGED, S_NORMAL) = range(13)
NUM_SCRATCH = 13

# Rows of the per-body contact record (5 * B).
C_FX, C_FY, C_FZ, C_NORMAL, C_PEAK = range(5)
NUM_CONTACT = 5

_JIT = dict(cache=True, error_model="numpy")

COMPILE_NOTICE = "msenv: compiling the physics kernels (once per machine, about 10 s) ..."


class _Announce(event.Listener):
    """Prints COMPILE_NOTICE when numba starts compiling (not when it loads its disk cache)."""

    announced = False

    def on_start(self, event_):
        if not _Announce.announced:
            _Announce.announced = True
            print(COMPILE_NOTICE, file=sys.stderr, flush=True)

    def on_end(self, event_):
        pass


@contextlib.contextmanager
def compile_notice():
    """Within this block, the first compilation in this process prints one line to stderr."""
    if _Announce.announced:
        yield
        return
    with event.install_listener("numba:compile", _Announce()):
        yield


class _DistinctArrays(CompilerBase):
    """numba's nopython pipeline with its `noalias` flag (the one it sets for the bodies of
    parallel loops): LLVM may take the array arguments to be distinct memory, so the
    vectorized loops need no run-time overlap checks between different arrays.

    Only for functions whose callers pass a different buffer for every array argument (no two
    views of one array), and whose threads write disjoint bodies: advance_chunk and
    _explicit_substep, called from advance_parallel / advance_serial with the Simulator's own
    buffers, and _relative_rows and centroid, whose output is the caller's (B, ...) array (the
    Simulator checks its shape, which no view of its storage has). At B = 1024: a
    semi-implicit substep 1.2x faster, relative_state 1.1x, bit for bit the same numbers.
    """

    def define_pipelines(self):
        self.state.flags.noalias = True
        return [DefaultPassBuilder.define_nopython_pipeline(self.state)]


_DISTINCT = dict(_JIT, pipeline_class=_DistinctArrays)


@njit(**_JIT)
def _row(r, num_bodies, b0):
    """Offset of row r for body b0 in a flat (R, B) array."""
    return uint64(r) * uint64(num_bodies) + uint64(b0)


@njit(inline="always", **_JIT)  # inlined: a call per substep costs 20 % at B = 1
def _base_forces(x, v, ext, f, mass, prm, nb, b0, b1, particles):
    """f = ext - drag v - m g (y) for bodies b0..b1."""
    m = uint64(b1 - b0)
    o = uint64(b0)
    g = prm[GRAVITY]
    drag = prm[DRAG]
    for i in particles:
        rx = _row(3 * i, nb, b0)
        ry = _row(3 * i + 1, nb, b0)
        rz = _row(3 * i + 2, nb, b0)
        for b in range(m):
            f[rx + b] = ext[rx + b] - drag * v[rx + b]
            f[ry + b] = ext[ry + b] - drag * v[ry + b] - mass[o + b] * g
            f[rz + b] = ext[rz + b] - drag * v[rz + b]


@njit(inline="always", **_JIT)
def _spring_forces(x, v, f, k, springs, types, rest, inv_rest, prm, nb, b0, b1, scratch, spr,
                   store_jacobian):
    """f += every spring's force on bodies b0..b1; scratch's S_STRETCH row += the max stretch."""
    m = uint64(b1 - b0)
    kd = prm[DAMPING]
    beta = prm[STIFFNESS_DAMPING]
    num_springs = springs.shape[0]
    stretch = _row(S_STRETCH, nb, b0)

    # Witkin's damped springs: f_i = -(k (l - L) + (kd + beta k) (v_i - v_j).u) u, f_j = -f_i,
    # beta k being Rayleigh's stiffness-proportional damping.
    for s in range(num_springs):
        ix = _row(3 * springs[s, 0], nb, b0)
        iy = ix + uint64(nb)
        iz = iy + uint64(nb)
        jx = _row(3 * springs[s, 1], nb, b0)
        jy = jx + uint64(nb)
        jz = jy + uint64(nb)
        kt = _row(types[s], nb, b0)
        length0 = rest[s]
        inv_length0 = inv_rest[s]
        for b in range(m):
            dx = x[ix + b] - x[jx + b]
            dy = x[iy + b] - x[jy + b]
            dz = x[iz + b] - x[jz + b]
            length = np.sqrt(dx * dx + dy * dy + dz * dz)
            inv_length = 1.0 / length
            ux = dx * inv_length
            uy = dy * inv_length
            uz = dz * inv_length
            closing = ((v[ix + b] - v[jx + b]) * ux + (v[iy + b] - v[jy + b]) * uy
                       + (v[iz + b] - v[jz + b]) * uz)
            magnitude = k[kt + b] * (length - length0) + (kd + beta * k[kt + b]) * closing
            f[ix + b] -= magnitude * ux
            f[iy + b] -= magnitude * uy
            f[iz + b] -= magnitude * uz
            f[jx + b] += magnitude * ux
            f[jy + b] += magnitude * uy
            f[jz + b] += magnitude * uz
            scratch[stretch + b] = max(scratch[stretch + b], length * inv_length0)
        if store_jacobian:
            sx = _row(s, nb, b0)
            sy = _row(num_springs + s, nb, b0)
            sz = _row(2 * num_springs + s, nb, b0)
            st = _row(3 * num_springs + s, nb, b0)
            for b in range(m):
                dx = x[ix + b] - x[jx + b]
                dy = x[iy + b] - x[jy + b]
                dz = x[iz + b] - x[jz + b]
                length = np.sqrt(dx * dx + dy * dy + dz * dz)
                spr[sx + b] = dx / length
                spr[sy + b] = dy / length
                spr[sz + b] = dz / length
                # Transverse stiffness k (1 - L/l), clamped at 0 so that the system stays
                # positive definite in compression (Choi & Ko 2002).
                spr[st + b] = max(k[kt + b] * (1.0 - length0 / length), 0.0)


@njit(inline="always", **_JIT)
def _floor_normal(y, vy, kf, cf):
    """Floor y = 0: the normal force N = max(0, kf * depth - cf * v_y) while y < 0, else 0."""
    inside = 1.0 if y < 0.0 else 0.0
    normal = inside * (-kf * y - cf * vy)
    pushing = 1.0 if normal > 0.0 else 0.0
    return normal * pushing


@njit(inline="always", **_JIT)
def _friction_slip(normal, vx, vz, mu, eps2):
    """Regularized Coulomb friction: the force is -slip * v_t on the tangential velocity
    v_t = (v_x, v_z), slip = mu N / sqrt(|v_t|^2 + eps^2)."""
    return mu * normal / np.sqrt(vx * vx + vz * vz + eps2)


@njit(**_JIT)
def _forces(x, v, ext, f, mass, k, springs, types, rest, inv_rest, prm, nb, b0, b1, scratch,
            contact, record, spr, floor_jac, store_jacobian, particles):
    """Total force f on bodies b0..b1 at state (x, v); optionally the implicit Jacobian terms.

    x, v, ext, f, floor_jac: flat (N, 3, B); k: flat (3, B); spr: flat (4, S, B);
    scratch: flat (NUM_SCRATCH, B); contact: flat (NUM_CONTACT, B); nb: B.
    """
    m = uint64(b1 - b0)
    kf = prm[FLOOR_K]
    cf = prm[FLOOR_C]
    mu = prm[FRICTION]
    eps2 = prm[FRICTION_V] * prm[FRICTION_V]

    # Gravity, viscous drag and external forces.
    _base_forces(x, v, ext, f, mass, prm, nb, b0, b1, particles)

    _spring_forces(x, v, f, k, springs, types, rest, inv_rest, prm, nb, b0, b1, scratch, spr,
                   store_jacobian)

    # Floor y = 0: normal force and regularized Coulomb friction (_floor_normal, _friction_slip).
    cfx = _row(C_FX, nb, b0)
    cfy = _row(C_FY, nb, b0)
    cfz = _row(C_FZ, nb, b0)
    cn = _row(C_NORMAL, nb, b0)
    for i in particles:
        rx = _row(3 * i, nb, b0)
        ry = rx + uint64(nb)
        rz = ry + uint64(nb)
        for b in range(m):
            normal = _floor_normal(x[ry + b], v[ry + b], kf, cf)
            vx = v[rx + b]
            vz = v[rz + b]
            slip = _friction_slip(normal, vx, vz, mu, eps2)
            f[rx + b] -= slip * vx
            f[ry + b] += normal
            f[rz + b] -= slip * vz
            if record:
                contact[cfx + b] -= slip * vx
                contact[cfy + b] += normal
                contact[cfz + b] -= slip * vz
                contact[cn + b] += normal
            if store_jacobian:
                # Per particle: friction's viscous coefficient on x and z (slip, held over
                # the substep), and on y whether the floor pushes (its stiffness kf and
                # damping cf then act on y).
                floor_jac[rx + b] = slip
                floor_jac[ry + b] = 1.0 if normal > 0.0 else 0.0
                floor_jac[rz + b] = slip


@njit(**_DISTINCT)
def _explicit_substep(x, v, ext, f, mass, k, springs, types, rest, inv_rest, prm, nb, b0, b1,
                      scratch, contact, spr, explicit_euler, particles):
    """One semi-implicit (or explicit) Euler substep of bodies b0..b1, in two passes.

    The same arithmetic as _forces followed by the update and the health sums, fused: the
    spring pass, then one pass per particle that adds the floor force, updates v and x,
    accumulates the health sums and leaves f = ext - drag v - m g for the next substep (f
    must hold that on entry). Friction is skipped for a particle that touches the floor in
    none of these bodies: it is exactly zero there.
    """
    m = uint64(b1 - b0)
    o = uint64(b0)
    g = prm[GRAVITY]
    drag = prm[DRAG]
    kf = prm[FLOOR_K]
    cf = prm[FLOOR_C]
    mu = prm[FRICTION]
    eps2 = prm[FRICTION_V] * prm[FRICTION_V]
    h = _row(S_STEP, nb, b0)
    inv_mass = _row(S_INV_MASS, nb, b0)
    health = _row(S_HEALTH, nb, b0)
    fastest = _row(S_FASTEST, nb, b0)
    normal_row = _row(S_NORMAL, nb, b0)
    cfx = _row(C_FX, nb, b0)
    cfy = _row(C_FY, nb, b0)
    cfz = _row(C_FZ, nb, b0)
    cn = _row(C_NORMAL, nb, b0)
    _spring_forces(x, v, f, k, springs, types, rest, inv_rest, prm, nb, b0, b1, scratch, spr,
                   False)
    for b in range(m):
        scratch[health + b] = 0.0
        scratch[fastest + b] = 0.0
    for i in particles:
        rx = _row(3 * i, nb, b0)
        ry = rx + uint64(nb)
        rz = ry + uint64(nb)
        # Floor y = 0, as in _forces: the normal force first, then friction where it pushes.
        touching = 0  # an integer count: a float sum would keep the loop scalar
        for b in range(m):
            normal = _floor_normal(x[ry + b], v[ry + b], kf, cf)
            scratch[normal_row + b] = normal
            touching += 1 if normal > 0.0 else 0
        if touching > 0:
            for b in range(m):
                normal = scratch[normal_row + b]
                vx = v[rx + b]
                vz = v[rz + b]
                slip = _friction_slip(normal, vx, vz, mu, eps2)
                f[rx + b] -= slip * vx
                f[ry + b] += normal
                f[rz + b] -= slip * vz
                contact[cfx + b] -= slip * vx
                contact[cfy + b] += normal
                contact[cfz + b] -= slip * vz
                contact[cn + b] += normal
        for b in range(m):
            step = scratch[h + b]
            scale = step * scratch[inv_mass + b]
            weight = mass[o + b] * g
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
            # The health sums in advance_chunk's order: component by component, x + v.
            total = scratch[health + b] + (px + qx)
            total += py + qy
            scratch[health + b] = total + (pz + qz)
            scratch[fastest + b] = max(scratch[fastest + b], abs(qx), abs(qy), abs(qz))
            f[rx + b] = ext[rx + b] - drag * qx
            f[ry + b] = ext[ry + b] - drag * qy - weight
            f[rz + b] = ext[rz + b] - drag * qz


@njit(**_JIT)
def _spring_operator(p, out, k, springs, types, spr, kd, beta, h, nb, b0, b1, sign):
    """out += sign * (h^2 K + h D) p for the springs' stiffness K and damping D (positive forms).

    Each spring's damping is kd + beta k.
    """
    m = uint64(b1 - b0)
    o = uint64(b0)
    num_springs = springs.shape[0]
    for s in range(num_springs):
        ix = _row(3 * springs[s, 0], nb, b0)
        iy = ix + uint64(nb)
        iz = iy + uint64(nb)
        jx = _row(3 * springs[s, 1], nb, b0)
        jy = jx + uint64(nb)
        jz = jy + uint64(nb)
        kt = _row(types[s], nb, b0)
        sx = _row(s, nb, b0)
        sy = _row(num_springs + s, nb, b0)
        sz = _row(2 * num_springs + s, nb, b0)
        st = _row(3 * num_springs + s, nb, b0)
        for b in range(m):
            hb = h[o + b]
            ux = spr[sx + b]
            uy = spr[sy + b]
            uz = spr[sz + b]
            transverse = spr[st + b]
            dx = p[ix + b] - p[jx + b]
            dy = p[iy + b] - p[jy + b]
            dz = p[iz + b] - p[jz + b]
            along = dx * ux + dy * uy + dz * uz
            damping = kd + beta * k[kt + b]
            axial = sign * (hb * hb * (k[kt + b] - transverse) + hb * damping) * along
            lateral = sign * hb * hb * transverse
            wx = lateral * dx + axial * ux
            wy = lateral * dy + axial * uy
            wz = lateral * dz + axial * uz
            out[ix + b] += wx
            out[iy + b] += wy
            out[iz + b] += wz
            out[jx + b] -= wx
            out[jy + b] -= wy
            out[jz + b] -= wz


@njit(**_JIT)
def _system_operator(p, out, mass, k, springs, types, spr, floor_jac, prm, h, nb, b0, b1,
                     particles):
    """out = A p with A = M + h (drag + D + floor damping and friction) + h^2 (K + floor
    stiffness); floor_jac holds friction's coefficient on x and z, the floor's push on y."""
    m = uint64(b1 - b0)
    o = uint64(b0)
    drag = prm[DRAG]
    kf = prm[FLOOR_K]
    cf = prm[FLOOR_C]
    for i in particles:
        rx = _row(3 * i, nb, b0)
        ry = rx + uint64(nb)
        rz = ry + uint64(nb)
        for b in range(m):
            hb = h[o + b]
            diagonal = mass[o + b] + hb * drag
            out[rx + b] = (diagonal + hb * floor_jac[rx + b]) * p[rx + b]
            out[ry + b] = (diagonal + (hb * cf + hb * hb * kf) * floor_jac[ry + b]) * p[ry + b]
            out[rz + b] = (diagonal + hb * floor_jac[rz + b]) * p[rz + b]
    _spring_operator(p, out, k, springs, types, spr, prm[DAMPING], prm[STIFFNESS_DAMPING], h, nb,
                     b0, b1, 1.0)


@njit(**_JIT)
def _dot(a, c, out, nb, b0, b1):
    """out[b] = sum over particles and components of a * c, for bodies b0..b1."""
    rows = a.shape[0] // nb
    m = uint64(b1 - b0)
    o = uint64(b0)
    for b in range(m):
        out[o + b] = 0.0
    for r in range(rows):
        base = _row(r, nb, b0)
        for b in range(m):
            out[o + b] += a[base + b] * c[base + b]


@njit(**_JIT)
def _implicit_substep(x, v, ext, mass, k, springs, types, rest, inv_rest, prm, nb, b0, b1, work,
                      spr, scratch, contact, particles):
    """Linearized backward Euler (Baraff & Witkin 1998), solved by matrix-free CG per body.

    (M - h df/dv - h^2 df/dx) dv = h (f + h df/dx v);  v += dv;  x += h v.
    The floor enters as stiffness kf and damping cf on y where it pushes, friction as the
    viscous coefficient mu N / sqrt(|v_t|^2 + eps^2) on x and z, taken at the substep's start.
    """
    rows = x.shape[0] // nb
    m = uint64(b1 - b0)
    o = uint64(b0)
    f = work[W_FORCE]
    res = work[W_RES]
    direction = work[W_DIR]
    a_direction = work[W_ADIR]
    dv = work[W_DV]
    floor_jac = work[W_FLOOR]
    h = scratch[S_STEP * nb:(S_STEP + 1) * nb]
    rr = scratch[S_RR * nb:(S_RR + 1) * nb]
    rr_new = scratch[S_RR_NEW * nb:(S_RR_NEW + 1) * nb]
    bb = scratch[S_BB * nb:(S_BB + 1) * nb]
    pap = scratch[S_PAP * nb:(S_PAP + 1) * nb]
    alpha = scratch[S_ALPHA * nb:(S_ALPHA + 1) * nb]
    beta = scratch[S_BETA * nb:(S_BETA + 1) * nb]
    converged = scratch[S_CONVERGED * nb:(S_CONVERGED + 1) * nb]
    _forces(x, v, ext, f, mass, k, springs, types, rest, inv_rest, prm, nb, b0, b1, scratch,
            contact, True, spr, floor_jac, True, particles)

    # Right-hand side h f - h^2 K v, with K the (positive) stiffness of springs and floor.
    for r in range(rows):
        base = _row(r, nb, b0)
        for b in range(m):
            res[base + b] = h[o + b] * f[base + b]
    n = rows // 3
    kf = prm[FLOOR_K]
    for i in range(n):
        ry = _row(3 * i + 1, nb, b0)
        for b in range(m):
            res[ry + b] -= h[o + b] * h[o + b] * kf * floor_jac[ry + b] * v[ry + b]
    # The spring operator with kd = 0 applies h^2 K alone.
    _spring_operator(v, res, k, springs, types, spr, 0.0, 0.0, h, nb, b0, b1, -1.0)

    for r in range(rows):
        base = _row(r, nb, b0)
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
            converged[o + b] = 1.0 if rr[o + b] <= tol2 * bb[o + b] else 0.0
            remaining += 1 - int(converged[o + b])
        if remaining == 0:
            break
        _system_operator(direction, a_direction, mass, k, springs, types, spr, floor_jac, prm,
                         h, nb, b0, b1, particles)
        _dot(direction, a_direction, pap, nb, b0, b1)
        for b in range(m):
            # A converged body takes no further step, so it ends where it would alone.
            alpha[o + b] = 0.0 if converged[o + b] > 0.0 else rr[o + b] / pap[o + b]
        for r in range(rows):
            base = _row(r, nb, b0)
            for b in range(m):
                dv[base + b] += alpha[o + b] * direction[base + b]
                res[base + b] -= alpha[o + b] * a_direction[base + b]
        _dot(res, res, rr_new, nb, b0, b1)
        for b in range(m):
            beta[o + b] = 0.0 if converged[o + b] > 0.0 else rr_new[o + b] / rr[o + b]
            rr[o + b] = rr_new[o + b]
        for r in range(rows):
            base = _row(r, nb, b0)
            for b in range(m):
                direction[base + b] = res[base + b] + beta[o + b] * direction[base + b]

    for r in range(rows):
        base = _row(r, nb, b0)
        for b in range(m):
            v[base + b] += dv[base + b]
            x[base + b] += h[o + b] * v[base + b]


@njit(inline="always", **_JIT)
def _failing(step, health, stretch, fastest, max_stretch, max_speed):
    """1 for a body still stepping (step > 0) whose substep failed the health check, else 0:
    a non-finite health sum, a stretch past max_stretch or a speed past max_speed."""
    fine = (abs(health) < np.inf) & (stretch <= max_stretch) & (fastest <= max_speed)
    return 1 if (step > 0.0) & (not fine) else 0


@njit(**_DISTINCT)
def advance_chunk(x, v, ext, mass, k, springs, types, rest, inv_rest, prm, integrator, substeps,
                  b0, b1, work, spr, scratch, contact, unstable, time):
    """Advance bodies b0..b1 by `substeps` substeps; flag and freeze any that become unstable.

    x, v, ext: flat (N, 3, B) positions m, velocities m/s, external forces N; mass: (B,) kg;
    k: flat (3, B) spring constants N/m by SpringType; springs: (S, 2); types, rest,
    inv_rest: (S,); prm: (NUM_PRM,) scalars; work: (NUM_WORK, N * 3 * B); spr: flat (4, S, B);
    scratch: flat (NUM_SCRATCH, B); contact: flat (NUM_CONTACT, B) floor force record;
    unstable: (B,) bool, set here; time: (B,) s, advanced here. An unstable body is put back to
    its state at the start of the call and no longer moves (nor does its time).
    """
    nb = mass.shape[0]
    rows = x.shape[0] // nb
    m = uint64(b1 - b0)
    o = uint64(b0)
    dt = prm[DT]
    f = work[W_FORCE]
    x0 = work[W_X0]
    v0 = work[W_V0]
    xacc = work[W_XACC]
    vacc = work[W_VACC]
    xback = work[W_XBACK]
    vback = work[W_VBACK]
    floor_jac = work[W_FLOOR]
    h = _row(S_STEP, nb, b0)
    inv_mass = _row(S_INV_MASS, nb, b0)
    stretch = _row(S_STRETCH, nb, b0)
    health = _row(S_HEALTH, nb, b0)
    fastest = _row(S_FASTEST, nb, b0)
    normal = _row(C_NORMAL, nb, b0)
    peak = _row(C_PEAK, nb, b0)
    max_stretch = prm[MAX_STRETCH]
    max_speed = prm[MAX_SPEED]

    for b in range(m):
        scratch[h + b] = 0.0 if unstable[o + b] else dt
        scratch[inv_mass + b] = 1.0 / mass[o + b]
    for row in range(NUM_CONTACT):
        base = _row(row, nb, b0)
        for b in range(m):
            contact[base + b] = 0.0
    for r in range(rows):
        base = _row(r, nb, b0)
        for b in range(m):
            xback[base + b] = x[base + b]
            vback[base + b] = v[base + b]

    # The explicit substep keeps f at the base force of the coming substep (see there).
    explicit = integrator == SEMI_IMPLICIT or integrator == EULER
    particles = np.arange(rows // 3)  # see the module's docstring
    if explicit:
        _base_forces(x, v, ext, f, mass, prm, nb, b0, b1, particles)

    for _ in range(substeps):
        for b in range(m):
            scratch[stretch + b] = 0.0
            contact[normal + b] = 0.0

        if explicit:
            _explicit_substep(x, v, ext, f, mass, k, springs, types, rest, inv_rest, prm, nb,
                              b0, b1, scratch, contact, spr, integrator == EULER, particles)
        elif integrator == RK4:
            for r in range(rows):
                base = _row(r, nb, b0)
                for b in range(m):
                    x0[base + b] = x[base + b]
                    v0[base + b] = v[base + b]
                    xacc[base + b] = 0.0
                    vacc[base + b] = 0.0
            for stage in range(4):
                _forces(x, v, ext, f, mass, k, springs, types, rest, inv_rest, prm, nb, b0, b1,
                        scratch, contact, stage == 0, spr, floor_jac, False, particles)
                weight = 1.0 if stage == 0 or stage == 3 else 2.0
                fraction = 0.5 if stage < 2 else 1.0
                for r in range(rows):
                    base = _row(r, nb, b0)
                    for b in range(m):
                        acceleration = scratch[inv_mass + b] * f[base + b]
                        xacc[base + b] += weight * v[base + b]
                        vacc[base + b] += weight * acceleration
                        x[base + b] = x0[base + b] + fraction * scratch[h + b] * v[base + b]
                        v[base + b] = v0[base + b] + fraction * scratch[h + b] * acceleration
            for r in range(rows):
                base = _row(r, nb, b0)
                for b in range(m):
                    x[base + b] = x0[base + b] + scratch[h + b] / 6.0 * xacc[base + b]
                    v[base + b] = v0[base + b] + scratch[h + b] / 6.0 * vacc[base + b]
        else:
            _implicit_substep(x, v, ext, mass, k, springs, types, rest, inv_rest, prm, nb, b0, b1,
                              work, spr, scratch, contact, particles)

        # Health: a non-finite state (the sum propagates NaN and inf), an extreme stretch, or
        # a particle outrunning the time step (max |v_c| past MAX_SPEED). The explicit
        # substep has accumulated the sums already.
        for b in range(m):
            contact[peak + b] = max(contact[peak + b], contact[normal + b])
        if not explicit:
            for b in range(m):
                scratch[health + b] = 0.0
                scratch[fastest + b] = 0.0
            for r in range(rows):
                base = _row(r, nb, b0)
                for b in range(m):
                    scratch[health + b] += x[base + b] + v[base + b]
                    scratch[fastest + b] = max(scratch[fastest + b], abs(v[base + b]))
        # Counted first in a loop without branches (vectorized), handled only if any.
        failing = 0
        for b in range(m):
            failing += _failing(scratch[h + b], scratch[health + b], scratch[stretch + b],
                                scratch[fastest + b], max_stretch, max_speed)
        if failing == 0:
            continue
        for b in range(m):
            if _failing(scratch[h + b], scratch[health + b], scratch[stretch + b],
                        scratch[fastest + b], max_stretch, max_speed):
                unstable[o + b] = True
                scratch[h + b] = 0.0
                for r in range(rows):
                    base = _row(r, nb, b0)
                    x[base + b] = xback[base + b]
                    v[base + b] = vback[base + b]
                if explicit:  # its coming base force, from the restored state
                    _base_forces(x, v, ext, f, mass, prm, nb, o + b, o + b + 1, particles)
    # A frozen body (unstable before or during this call) took no step, but a state whose
    # forces are not finite still gives 0 * inf = NaN in its update: put it back, and
    # clear its contact record, so that nothing non-finite leaves the kernel.
    frozen = 0
    for b in range(m):
        frozen += 1 if scratch[h + b] == 0.0 else 0
    if frozen > 0:
        for b in range(m):
            if scratch[h + b] == 0.0:
                for r in range(rows):
                    base = _row(r, nb, b0)
                    x[base + b] = xback[base + b]
                    v[base + b] = vback[base + b]
                for row in range(NUM_CONTACT):
                    contact[_row(row, nb, b0) + b] = 0.0
    for b in range(m):
        if not unstable[o + b]:
            time[o + b] += substeps * dt


@njit(cache=True, parallel=True, error_model="numpy")
def advance_parallel(x, v, ext, mass, k, springs, types, rest, inv_rest, prm, integrator,
                     substeps, chunks, work, spr, scratch, contact, unstable, time):
    """advance_chunk over the body ranges chunks[c]..chunks[c + 1], spread over threads."""
    for c in prange(chunks.shape[0] - 1):
        advance_chunk(x, v, ext, mass, k, springs, types, rest, inv_rest, prm, integrator,
                      substeps, chunks[c], chunks[c + 1], work, spr, scratch, contact, unstable,
                      time)


@njit(**_JIT)
def advance_serial(x, v, ext, mass, k, springs, types, rest, inv_rest, prm, integrator,
                   substeps, chunks, work, spr, scratch, contact, unstable, time):
    """advance_chunk over the body ranges chunks[c]..chunks[c + 1], in this thread."""
    for c in range(chunks.shape[0] - 1):
        advance_chunk(x, v, ext, mass, k, springs, types, rest, inv_rest, prm, integrator,
                      substeps, chunks[c], chunks[c + 1], work, spr, scratch, contact, unstable,
                      time)


@njit(**_DISTINCT)
def _relative_rows(x, v, nb, b0, b1, out, limit):
    """Rows b0..b1 of relative_state (see there). Indices are unsigned, as in the kernel."""
    n = x.shape[0] // (3 * nb)
    width = uint64(6 + 6 * n)
    m = uint64(b1 - b0)
    o = uint64(b0)
    # The block's rows are padded off multiples of 4 KiB, which would map all of them onto
    # one L1 cache set (the copy out was 2.5x slower).
    block = np.empty((width, m + uint64(16)), dtype=out.dtype)
    centre = np.empty((3, m + uint64(16)))
    velocity = np.empty((3, m + uint64(16)))
    _centroid_rows(x, nb, b0, b1, centre, uint64(0))
    _centroid_rows(v, nb, b0, b1, velocity, uint64(0))
    for c in range(3):
        for b in range(m):
            block[c, b] = min(max(centre[c, b], -limit), limit)
            block[3 + c, b] = min(max(velocity[c, b], -limit), limit)
    for i in range(n):
        for c in range(3):
            row = _row(3 * i + c, nb, b0)
            col = uint64(6 + 3 * i + c)
            col_v = col + uint64(3 * n)
            for b in range(m):
                block[col, b] = min(max(x[row + b] - centre[c, b], -limit), limit)
                block[col_v, b] = min(max(v[row + b] - velocity[c, b], -limit), limit)
    for b in range(m):
        for col in range(width):
            out[o + b, col] = block[col, b]


@njit(**_JIT)
def relative_state(x, v, nb, chunks, out, limit):
    """Each body's state in its centroid frame, written row by row into `out` (B, >= 6 + 6N).

    Row b: centroid (3), centroid velocity (3), positions relative to the centroid (3N,
    particle-major) and velocities relative to the centroid velocity (3N), every entry
    clipped to [-limit, limit] and stored in out's dtype. x, v: flat (N, 3, nb) storage of
    the bodies chunks[0]..chunks[-1]. The centroid is summed particle by particle and scaled
    by 1/N, as numpy's reduction does.

    A transpose, chunk by chunk: the entries are computed along B into a (6 + 6N, chunk)
    block (long loops with contiguous reads, vectorized), then copied out row by row.
    """
    for c in range(chunks.shape[0] - 1):
        _relative_rows(x, v, nb, chunks[c], chunks[c + 1], out, limit)


@njit(cache=True, parallel=True, error_model="numpy")
def relative_state_parallel(x, v, nb, chunks, out, limit):
    """relative_state with the chunks spread over threads: each thread reads the bodies it
    has just stepped (advance_parallel splits the same chunks the same way)."""
    for c in prange(chunks.shape[0] - 1):
        _relative_rows(x, v, nb, chunks[c], chunks[c + 1], out, limit)


@njit(inline="always", **_JIT)
def _centroid_rows(a, nb, b0, b1, out, first):
    """out[c, first + b - b0] for bodies b = b0..b1: see centroid."""
    n = a.shape[0] // (3 * nb)
    m = uint64(b1 - b0)
    scale = 1.0 / n
    for c in range(3):
        row = _row(c, nb, b0)
        for b in range(m):
            out[c, first + b] = a[row + b]
        for i in range(1, n):
            row = _row(3 * i + c, nb, b0)
            for b in range(m):
                out[c, first + b] += a[row + b]
        for b in range(m):
            out[c, first + b] *= scale


@njit(**_DISTINCT)
def centroid(a, nb, chunks, out):
    """out (3, B) = the mean over particles of a flat (N, 3, nb) storage, for the bodies
    chunks[0]..chunks[-1], summed particle by particle and scaled by 1/N (numpy's order)."""
    for c in range(chunks.shape[0] - 1):
        _centroid_rows(a, nb, chunks[c], chunks[c + 1], out, uint64(chunks[c]))
