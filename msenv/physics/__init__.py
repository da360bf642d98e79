"""Mass-spring physics: body topology, parameters and the batched, compiled Simulator.

This layer knows nothing of rewards, tasks or rendering.
"""

from msenv.physics.body import Body, SpringType
from msenv.physics.params import INTEGRATORS, PhysicsParams
from msenv.physics.simulator import Simulator

__all__ = ["Body", "SpringType", "PhysicsParams", "Simulator", "INTEGRATORS"]
