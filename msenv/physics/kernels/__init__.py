"""The compiled physics core: the storage layout (`layout`), one module per force (`stages/`),
the integrators that step a chunk of bodies through all substeps of a step
(`integrators`), the health check (`health`) and the compiled queries (`queries`).

numba caches each function with its own source file's time stamp only, not those of the
functions it inlines from other files: after a change to one of these files the caches of all
of them are dropped here (a stamp of every file's contents), so that no stale code runs.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from numba.core import config


def _drop_stale_caches() -> None:
    """Delete this package's numba cache files if any of its sources changed since they were
    written (numba would load them: it checks only each function's own file)."""
    root = Path(__file__).parent
    sources = sorted(root.rglob("*.py"))
    digest = hashlib.sha256(b"".join(p.read_bytes() for p in sources)).hexdigest()
    folders = sorted({p.parent for p in sources})
    if config.CACHE_DIR:  # NUMBA_CACHE_DIR: numba mirrors the source tree under it
        caches = [Path(config.CACHE_DIR).joinpath(*d.resolve().parts[1:]) for d in folders]
    else:
        caches = [d / "__pycache__" for d in folders]
    stamp = caches[0] / "kernels.stamp"
    try:
        if stamp.read_text() == digest:
            return
    except OSError:
        pass
    for cache in caches:
        for path in [*cache.glob("*.nbi"), *cache.glob("*.nbc")]:
            path.unlink(missing_ok=True)
    try:
        stamp.parent.mkdir(parents=True, exist_ok=True)
        stamp.write_text(digest)
    except OSError:  # a read-only install: its files never change anyway
        pass


def _lock_cache_saves() -> None:
    """Make numba's cache saves exclusive between processes (fcntl, where there is one).

    numba saves an overload by reading the function's index, taking the first free data
    file number and writing both, unlocked: two processes that compile new overloads of one
    function at once (the test run's workers, a scene's compile helper, msenv.physics.
    precompile) can both take the same number, and the index then names one overload's data
    for the other's key, which a later process loads as compiled code (numba issue 10128).
    Each save here holds an exclusive lock on one file in its cache folder."""
    try:
        import fcntl

        from numba.core.caching import IndexDataCacheFile
    except ImportError:
        return
    save = IndexDataCacheFile.save
    if getattr(save, "locked", False):
        return

    def locked_save(self, key, data):
        try:
            handle = open(Path(self._cache_path) / "msenv-save.lock", "a")
        except OSError:  # a folder numba can write but we cannot lock in: save as numba does
            return save(self, key, data)
        with handle:
            fcntl.flock(handle, fcntl.LOCK_EX)  # released when the file closes
            return save(self, key, data)

    locked_save.locked = True
    IndexDataCacheFile.save = locked_save


_drop_stale_caches()
_lock_cache_saves()

from msenv.physics.kernels.integrators import (  # noqa: E402
    SCHEMES, SINGLE, _explicit_substep, forces)
from msenv.physics.kernels.layout import *  # noqa: E402,F401,F403
from msenv.physics.kernels.layout import COMPILE_NOTICE, DistinctArrays, compile_notice  # noqa: E402
from msenv.physics.kernels.queries import (  # noqa: E402
    _relative_rows, centroid, relative_state, relative_state_parallel)

__all__ = ["SCHEMES", "SINGLE", "forces", "relative_state", "relative_state_parallel", "centroid",
           "compile_notice", "COMPILE_NOTICE", "DistinctArrays", "_explicit_substep",
           "_relative_rows"]
