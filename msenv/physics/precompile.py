"""A simulator's first step, compiled on two cores: a helper process compiles part of it.

numba compiles in one thread, under one lock, so on a machine of two or more cores a second
process is the only way to compile two things at once. Building a Simulator whose kernel
(the integrator's, for its argument types) numba's disk cache does not hold starts a helper
(`begin`) that compiles the kernel into that cache while this process compiles what comes
before the first step (an env's observation, reset and actuation kernels); the first step
then loads the kernel from the cache (`take`, `finish`).

A scene (bodies in contact) also compiles the contact stage (add_contact and its two walks,
which the kernel calls at their addresses: kernels/addresses.py), code that does not depend
on the kernel's: its helper compiles edge_walk first, then the kernel, while the first step
here compiles face_walk, loads edge_walk from the cache, compiles add_contact and then loads
the kernel, about as much on each core of this project's 2-core machine.

A simulator stepped right after it was built (its helper begun less than LEAD before, still
importing msenv) gains nothing by waiting: its first step stops that helper and compiles the
kernel itself, or, for a scene, starts a helper for the kernel alone, as it does for a scene
that began none (the integrator changed since, or unpickled). When face_walk came from the
cache (in under WARM_SECONDS) the rest is most likely there too: the helper is stopped, and
this process loads or compiles the rest itself. If the helper fails or cannot start, this
process compiles whatever the cache does not hold, as it would without one (a failed helper
is reported with a RuntimeWarning). One helper at most is begun per kernel function in a
process (the first Simulator built for it), so that building many costs no more.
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
LEAD = 1.5
"""seconds a helper must have been at work before the first step to be worth waiting for
(about its import of msenv; for a scene, its edge_walk then comes before this process's
face_walk is done)"""
_BEGUN: dict = {}
"""kernel argument types -> the helper begun for them when a Simulator was built, until one of
those types takes it at its first step"""
_ASKED: set = set()
"""the kernel functions whose first Simulator in this process has been through `begin`"""
_IN_HELPER = False
"""True in a helper, which begins no helper of its own"""


def _cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def start(simulator, edge: bool = False) -> subprocess.Popen | None:
    """A helper process compiling the kernel of `simulator`, after its edge_walk if `edge`
    (None on one core, in a frozen application, or if it cannot be started)."""
    if _cores() < 2 or getattr(sys, "frozen", False):
        return None
    path = None
    try:
        with tempfile.NamedTemporaryFile("wb", suffix=".pkl", delete=False) as handle:
            path = handle.name
            pickle.dump((simulator.body, simulator.params, simulator.num_envs), handle)
        root = str(Path(__file__).resolve().parents[2])  # the folder holding this msenv
        share = "edge" if edge else "kernel"
        helper = subprocess.Popen(
            [sys.executable, "-c", _HELPER, root, path, share], stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            creationflags=getattr(subprocess, "CREATE_NO_WINDOW", 0))
    except Exception:  # no helper is no error: this process compiles everything itself
        _remove(path)
        return None
    helper.pickle_path = path
    helper.begun = time.perf_counter()
    return helper


def begin(simulator) -> None:
    """Start a helper for the kernel of `simulator` (just built) if it is the first Simulator
    of its kernel function in this process and neither this process nor numba's cache has
    that kernel (none in a helper): its first step takes it (`take`)."""
    if _IN_HELPER or simulator._advance in _ASKED:
        return
    _ASKED.add(simulator._advance)
    signature = simulator._kernel_signature()
    if signature in simulator._advance.overloads or _cached(simulator._advance, signature):
        return
    helper = start(simulator, edge=simulator._is_scene)
    if helper is not None:
        _BEGUN[signature] = helper


def _cached(dispatcher, signature: tuple) -> bool:
    """Whether numba's disk cache holds `dispatcher` compiled for `signature` (the key numba's
    Cache.load_overload looks up, read without loading the code); False where that cannot be
    told."""
    try:
        cache = dispatcher._cache
        key = cache._index_key(signature, dispatcher.targetctx.codegen())
        return key in cache._cache_file._load_index()
    except Exception:  # numba's internals moved, or no cache: assume it is not there
        return False


def take(simulator) -> subprocess.Popen | None:
    """The helper for the kernel of `simulator` at its first step: the one begun when a
    Simulator of its types was built, if it began at least LEAD ago; else, for a scene whose
    kernel this process lacks, a new one for the kernel alone; else None."""
    if not _BEGUN and not (simulator._is_scene and not simulator._advance.overloads):
        return None  # the common case, told without the argument types
    signature = simulator._kernel_signature()
    helper = _BEGUN.pop(signature, None)
    if helper is not None and time.perf_counter() - helper.begun < LEAD:
        stop(helper)  # still importing: this process compiles sooner than it would
        helper = None
    if (helper is None and simulator._is_scene and signature not in simulator._advance.overloads
            and not _cached(simulator._advance, signature)):
        helper = start(simulator)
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
                      f"kernel itself", RuntimeWarning, stacklevel=2)


def contact_addresses(signatures: dict, helper: subprocess.Popen | None = None) -> list[int]:
    """The addresses of add_contact, face_walk and edge_walk (contact.contact_signatures'
    dispatchers and types) compiled or loaded from numba's cache, in the order of the
    kernels' `function` array, with `helper` (`take`) compiling edge_walk and the kernel
    meanwhile. Returns once the helper is done (the kernel then loads from the cache) or
    stopped."""
    try:
        began = time.perf_counter()
        face = address_of(*signatures["face_walk"])
        if helper is not None and time.perf_counter() - began < WARM_SECONDS:
            stop(helper)  # face_walk came from the cache: so does the rest
            helper = None
        edge = address_of(*signatures["edge_walk"])  # from the helper's cache once it is there
        add = address_of(*signatures["add_contact"])
    except BaseException:
        stop(helper)
        raise
    finish(helper)
    return [add, face, edge]


def main() -> None:
    """The helper: the Simulator from the pickle named in argv; for a scene, compile its
    edge_walk if argv[3] is "edge"; then its kernel (a scene's before the rest of the contact
    stage it calls, which the other process compiles for the types given to
    addresses.DEFERRED)."""
    global _IN_HELPER
    _IN_HELPER = True
    path, share = sys.argv[2], sys.argv[3]
    with open(path, "rb") as handle:
        body, params, num_envs = pickle.load(handle)
    _remove(path)
    from msenv.physics.kernels import addresses
    from msenv.physics.simulator import Simulator

    simulator = Simulator(body, params, num_envs)
    if simulator._is_scene:
        signatures = simulator._contact_signatures()
        if share == "edge":
            address_of(*signatures["edge_walk"])
        addresses.DEFERRED.update((dispatcher.py_func.__name__, tuple(types))
                                  for dispatcher, types in signatures.values())
    simulator._compile_kernel()
