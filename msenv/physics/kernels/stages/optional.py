"""Stages that a body compiles only if it has their elements."""

from __future__ import annotations

from numba import types
from numba.extending import overload

from msenv.physics.kernels.layout import INNER


def only_with_elements(kernel, chosen_by: int, doc: str):
    """A function that calls `kernel` with its arguments where argument number `chosen_by`
    is a 1-D array and does nothing otherwise, chosen when its caller compiles: the
    Simulator passes a stage's per-element array (stiffness, say) as (D,) for a body with
    elements and as a 2-D empty array for one without, whose kernels then never compile the
    stage. `doc`: the function's docstring."""

    def stage(*args):
        raise TypeError(f"{stage.__name__} is called from compiled kernels only")

    stage.__name__ = stage.__qualname__ = f"{kernel.py_func.__name__}_where_present"
    stage.__doc__ = doc

    @overload(stage, jit_options=INNER)
    def _choose(*args):
        chosen = args[chosen_by]
        if isinstance(chosen, types.Array) and chosen.ndim == 1:
            def present(*args):
                kernel(*args)
            return present

        def absent(*args):
            pass
        return absent
    return stage
