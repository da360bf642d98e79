"""Tasks: initial state, observation extras, reward terms and episode ends, one module each."""

from msenv.tasks.base import Task
from msenv.tasks.hold_height import HoldHeight
from msenv.tasks.soft_landing import SoftLanding

__all__ = ["Task", "SoftLanding", "HoldHeight"]
