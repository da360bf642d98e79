"""msenv: Gymnasium environments for control and RL on mass-spring deformable bodies.

Importing msenv registers its environment ids with Gymnasium.
"""

from gymnasium.envs.registration import register

__version__ = "0.1.0"

# One flat list of versioned ids (Gymnasium's convention). 250 steps of 20 ms: 5 s.
register(
    id="msenv/SoftLanding-v0",
    entry_point="msenv.envs:make_soft_landing",
    vector_entry_point="msenv.envs:make_soft_landing_vector",
    max_episode_steps=250,
)
register(
    id="msenv/HoldHeight-v0",
    entry_point="msenv.envs:make_hold_height",
    vector_entry_point="msenv.envs:make_hold_height_vector",
    max_episode_steps=250,
)
