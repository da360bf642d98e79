"""Compiled queries of the state: each body's state in its centroid frame, and centroids.

Both read the flat (N, 3, P) storage chunk by chunk, like the integrators, with unsigned
indices; relative_state_parallel spreads the chunks over threads as advance_parallel does, so
that each thread reads the bodies it has just stepped.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange, uint64

from msenv.physics.kernels.layout import COUNTED as JIT
from msenv.physics.kernels.layout import COUNTED_DISTINCT as DISTINCT
from msenv.physics.kernels.layout import row


@njit(**DISTINCT)
def _relative_rows(x, v, nb, b0, b1, out, limit):
    """Rows b0..b1 of relative_state (see there). Indices are unsigned, as in the kernel."""
    n = x.shape[0] // (3 * nb)
    width = uint64(6 + 6 * n)
    m = uint64(b1 - b0)
    o = uint64(b0)
    # The block's rows are padded off multiples of 4 KiB, which would map all of them onto
    # one L1 cache set.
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
            offset = row(3 * i + c, nb, b0)
            col = uint64(6 + 3 * i + c)
            col_v = col + uint64(3 * n)
            for b in range(m):
                block[col, b] = min(max(x[offset + b] - centre[c, b], -limit), limit)
                block[col_v, b] = min(max(v[offset + b] - velocity[c, b], -limit), limit)
    for b in range(m):
        for col in range(width):
            out[o + b, col] = block[col, b]


@njit(**JIT)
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


@njit(inline="always", **JIT)
def _centroid_rows(a, nb, b0, b1, out, first):
    """out[c, first + b - b0] for bodies b = b0..b1: see centroid."""
    n = a.shape[0] // (3 * nb)
    m = uint64(b1 - b0)
    scale = 1.0 / n
    for c in range(3):
        offset = row(c, nb, b0)
        for b in range(m):
            out[c, first + b] = a[offset + b]
        for i in range(1, n):
            offset = row(3 * i + c, nb, b0)
            for b in range(m):
                out[c, first + b] += a[offset + b]
        for b in range(m):
            out[c, first + b] *= scale


@njit(**DISTINCT)
def centroid(a, nb, chunks, particles, out):
    """out (3, B) = the mean over the listed `particles` ((K,) int64 indices, in order) of a
    flat (N, 3, nb) storage, for the bodies chunks[0]..chunks[-1]: summed particle by
    particle and scaled by 1/K, numpy's order for x[particles].sum(axis=0) / K (a task asks
    for a part of its scene a few times a step: numpy's fancy index and reduction cost
    several times this call). False, with out untouched, where an index is not in [0, N) or
    none is given."""
    n = a.shape[0] // (3 * nb)
    k = particles.shape[0]
    if k == 0:
        return False
    for j in range(k):
        if not 0 <= particles[j] < n:
            return False
    scale = 1.0 / k
    for ch in range(chunks.shape[0] - 1):
        b0 = chunks[ch]
        m = uint64(chunks[ch + 1] - b0)
        first = uint64(b0)
        for c in range(3):
            offset = row(3 * particles[0] + c, nb, b0)
            for b in range(m):
                out[c, first + b] = a[offset + b]
            for j in range(1, k):
                offset = row(3 * particles[j] + c, nb, b0)
                for b in range(m):
                    out[c, first + b] += a[offset + b]
            for b in range(m):
                out[c, first + b] *= scale
    return True
