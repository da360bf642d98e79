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
would without one (a failed helper is reported with a RuntimeWarning).
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

from msenv.physics.kernels.addresses import address_of

# The helper imports this very msenv (its folder first on sys.path, ahead of the current
# directory that `python -c` puts there), so that it fills the cache this process reads.
_HELPER = ("import sys; sys.path.insert(0, sys.argv[1]); "
           "from msenv.physics.precompile import main; main()")
WARM_SECONDS = 1.0
"""face_walk ready in less time came from numba's cache: the helper is not needed"""
HELPER_TIMEOUT = 600.0
"""seconds to wait for the helper before going on without it"""


def _cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def start(simulator) -> subprocess.Popen | None:
    """A helper process compiling the kernel of `simulator` (None on one core, in a frozen
    application, or if it cannot be started)."""
    if _cores() < 2 or getattr(sys, "frozen", False):
        return None
    path = None
    try:
        with tempfile.NamedTemporaryFile("wb", suffix=".pkl", delete=False) as handle:
            path = handle.name
            pickle.dump((simulator.body, simulator.params, simulator.num_envs), handle)
        root = str(Path(__file__).resolve().parents[2])  # the folder holding this msenv
        helper = subprocess.Popen(
            [sys.executable, "-c", _HELPER, root, path], stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            creationflags=getattr(subprocess, "CREATE_NO_WINDOW", 0))
    except Exception:  # no helper is no error: this process compiles everything itself
        _remove(path)
        return None
    helper.pickle_path = path
    return helper


def _remove(path: str | None) -> None:
    if path is not None:
        try:
            os.unlink(path)
        except OSError:
            pass


def stop(helper: subprocess.Popen | None) -> None:
    """End `helper` now."""
    if helper is not None:
        helper.kill()
        helper.wait()
        _remove(helper.pickle_path)


def finish(helper: subprocess.Popen | None) -> None:
    """Wait for `helper` to have compiled the kernel (or stop it after HELPER_TIMEOUT)."""
    if helper is None:
        return
    try:
        code = helper.wait(timeout=HELPER_TIMEOUT)
    except subprocess.TimeoutExpired:
        code = "a timeout"
    stop(helper)  # removes its pickle (and kills it, after a timeout)
    if code != 0:
        warnings.warn(f"msenv's compile helper ended with {code}: this process compiles the "
                      f"scene's kernel itself", RuntimeWarning, stacklevel=2)


def contact_addresses(signatures: dict, simulator=None) -> list[int]:
    """The addresses of add_contact, face_walk and edge_walk (contact.contact_signatures'
    dispatchers and types) compiled or loaded from numba's cache, in the order of the
    kernels' `function` array; with a helper compiling `simulator`'s kernel meanwhile when
    `simulator` is given. Returns once the helper is done (the kernel then loads from the
    cache) or stopped."""
    helper = start(simulator) if simulator is not None else None
    try:
        began = time.perf_counter()
        face = address_of(*signatures["face_walk"])
        if helper is not None and time.perf_counter() - began < WARM_SECONDS:
            stop(helper)  # face_walk came from the cache: so does the rest
            helper = None
        edge = address_of(*signatures["edge_walk"])
        add = address_of(*signatures["add_contact"])
    except BaseException:
        stop(helper)
        raise
    finish(helper)
    return [add, face, edge]


def main() -> None:
    """The helper: the Simulator from the pickle named in argv; compile its kernel before the
    contact stage it calls, which the other process compiles for the types given to
    addresses.DEFERRED."""
    path = sys.argv[2]
    with open(path, "rb") as handle:
        body, params, num_envs = pickle.load(handle)
    _remove(path)
    from msenv.physics.kernels import addresses
    from msenv.physics.simulator import Simulator

    simulator = Simulator(body, params, num_envs)
    addresses.DEFERRED.update((dispatcher.py_func.__name__, tuple(types)) for dispatcher, types
                              in simulator._contact_signatures().values())
    simulator._compile_kernel()
