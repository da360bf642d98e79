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
register(
    id="msenv/Walker-v0",
    entry_point="msenv.envs:make_walker",
    vector_entry_point="msenv.envs:make_walker_vector",
    max_episode_steps=250,
)
register(
    id="msenv/Jumper-v0",
    entry_point="msenv.envs:make_jumper",
    vector_entry_point="msenv.envs:make_jumper_vector",
    max_episode_steps=150,  # 3 s: a crouch, a jump and its landing, or a few in a row
)
register(
    id="msenv/Carrier-v0",
    entry_point="msenv.envs:make_carrier",
    vector_entry_point="msenv.envs:make_carrier_vector",
    max_episode_steps=250,
)
register(
    id="msenv/Pusher-v0",
    entry_point="msenv.envs:make_pusher",
    vector_entry_point="msenv.envs:make_pusher_vector",
    max_episode_steps=250,
)
register(
    id="msenv/RopeReach-v0",
    entry_point="msenv.envs:make_rope_reach",
    vector_entry_point="msenv.envs:make_rope_reach_vector",
    max_episode_steps=250,
)
register(
    id="msenv/ClothFold-v0",
    entry_point="msenv.envs:make_cloth_fold",
    vector_entry_point="msenv.envs:make_cloth_fold_vector",
    max_episode_steps=100,  # 2 s: a fold takes about one
)
