"""A scene's first step, compiled on two cores: a helper process compiles part of it.

The first step of a scene (bodies in contact) compiles the contact stage (add_contact and its
two walks, which the kernel calls at their addresses: kernels/addresses.py) and the
integrator's kernel, pieces whose code does not depend on each other's. numba compiles in one
thread, under one lock, so on a machine of two or more cores a second process is the only way
to compile two at once. `contact_addresses` starts a helper that compiles the kernel into
numba's disk cache while this process compiles the contact stage (about as long, on this
project's 2-core machine); the Simulator then loads the kernel from the cache.

When face_walk came from the cache (in under WARM_SECONDS) the rest is most likely there
too: the helper is stopped, and this process loads or compiles the rest itself. If the
helper fails or cannot start, this process compiles whatever the cache does not hold, as it
would without one.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from msenv.physics.kernels.addresses import address_of

_HELPER = "from msenv.physics.precompile import main; main()"
WARM_SECONDS = 1.0
"""face_walk ready in less time came from numba's cache: the helper is not needed"""
HELPER_TIMEOUT = 600.0
"""seconds to wait for the helper before going on without it"""


def start(simulator) -> subprocess.Popen | None:
    """A helper process compiling the kernel of `simulator` (None on one core, or if it
    cannot be started)."""
    if (os.cpu_count() or 1) < 2:
        return None
    try:
        with tempfile.NamedTemporaryFile("wb", suffix=".pkl", delete=False) as handle:
            pickle.dump((simulator.body, simulator.params, simulator.num_envs), handle)
        root = str(Path(__file__).resolve().parents[2])  # the folder holding this msenv
        path = os.environ.get("PYTHONPATH")
        env = dict(os.environ, PYTHONPATH=root if not path else root + os.pathsep + path)
        return subprocess.Popen([sys.executable, "-c", _HELPER, handle.name],
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, env=env)
    except (OSError, pickle.PicklingError):
        return None


def stop(helper: subprocess.Popen | None) -> None:
    """End `helper` now."""
    if helper is not None:
        helper.kill()
        helper.wait()


def finish(helper: subprocess.Popen | None) -> None:
    """Wait for `helper` to have compiled the kernel (or stop it after HELPER_TIMEOUT)."""
    if helper is None:
        return
    try:
        helper.wait(timeout=HELPER_TIMEOUT)
    except subprocess.TimeoutExpired:
        stop(helper)


def contact_addresses(signatures: dict, simulator=None) -> list[int]:
    """The addresses of add_contact, face_walk and edge_walk (contact.contact_signatures'
    dispatchers and types) compiled or loaded from numba's cache, in the order of the
    kernels' `function` array; with a helper compiling `simulator`'s kernel meanwhile when
    `simulator` is given. Returns once the helper is done (the kernel then loads from the
    cache) or stopped."""
    helper = start(simulator) if simulator is not None else None
    began = time.perf_counter()
    face = address_of(*signatures["face_walk"])
    if helper is not None and time.perf_counter() - began < WARM_SECONDS:
        stop(helper)  # face_walk came from the cache: so does the rest
        helper = None
    edge = address_of(*signatures["edge_walk"])
    add = address_of(*signatures["add_contact"])
    finish(helper)
    return [add, face, edge]


def main() -> None:
    """The helper: the Simulator from the pickle named in argv; compile its kernel (before
    the contact stage it calls, which this process never compiles: addresses.DEFERRED)."""
    path = sys.argv[1]
    with open(path, "rb") as handle:
        body, params, num_envs = pickle.load(handle)
    os.unlink(path)
    from msenv.physics.kernels import addresses
    from msenv.physics.simulator import Simulator

    addresses.DEFERRED = True
    Simulator(body, params, num_envs)._compile_kernel()
