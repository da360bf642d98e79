"""Tasks: initial state, observation extras, reward terms and episode ends, one module each."""

from msenv.tasks.base import Task
from msenv.tasks.carrier import Carrier
from msenv.tasks.cloth_fold import ClothFold
from msenv.tasks.hold_height import HoldHeight
from msenv.tasks.jumper import Jumper
from msenv.tasks.pusher import Pusher
from msenv.tasks.robot import BoxTask, RobotTask
from msenv.tasks.rope_reach import RopeReach
from msenv.tasks.soft_landing import SoftLanding
from msenv.tasks.walker import Walker

__all__ = ["Task", "RobotTask", "BoxTask", "SoftLanding", "HoldHeight", "Walker", "Jumper",
           "Carrier", "Pusher", "RopeReach", "ClothFold"]
