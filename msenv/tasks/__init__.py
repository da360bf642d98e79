"""Tasks: initial state, observation extras, reward terms and episode ends, one module each."""

from msenv.tasks.base import Task
from msenv.tasks.hold_height import HoldHeight
from msenv.tasks.jumper import Jumper
from msenv.tasks.robot import RobotTask
from msenv.tasks.soft_landing import SoftLanding
from msenv.tasks.walker import Walker

__all__ = ["Task", "RobotTask", "SoftLanding", "HoldHeight", "Walker", "Jumper"]
