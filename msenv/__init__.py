"""msenv: Gymnasium environments for control and RL on mass-spring deformable bodies."""

__version__ = "0.1.0"
