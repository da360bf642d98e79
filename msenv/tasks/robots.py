"""Voxel robots: a cell mask and the mask of its muscle (actuated) cells, by preset name.

Each mask is (X, Y, Z) with axis 1 up (y) and x forward; `Body.from_voxels(mask,
actuated=actuated)` makes the body, one muscle per actuated cell.
"""

from __future__ import annotations

import numpy as np


def _walker():
    """3 x 2 x 1: a torso of three cells on a hind leg (x = 0) and a fore leg (x = 2)."""
    mask = np.zeros((3, 2, 1), dtype=bool)
    mask[:, 1, 0] = True
    mask[[0, 2], 0, 0] = True
    return mask, mask.copy()


def _jumper():
    """2 x 2 x 1: a block of four muscles."""
    mask = np.ones((2, 2, 1), dtype=bool)
    return mask, mask.copy()


ROBOTS = {
    "walker": _walker(),
    "jumper": _jumper(),
}
"""body= names of the robots: (mask, actuated), both (X, Y, Z) bool; every cell a muscle"""
for _mask, _actuated in ROBOTS.values():
    _mask.flags.writeable = _actuated.flags.writeable = False
