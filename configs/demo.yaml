# The README's main job: a small PPO agent on HoldHeight-v0, a few minutes on 2 CPU cores.
env:
  id: msenv/HoldHeight-v0
  num_envs: 32
algo: PPO
total_timesteps: 800000   # a margin over the 600,000 that seed 0 needs for 100 % success
seed: 0
normalize: {observation: true, reward: true}
eval: {episodes: 32, seed: 10000, freq: 100000, periodic_episodes: 16}
policy: {net_arch: [64, 64], activation: tanh}
hyperparameters:
  n_steps: 128
  batch_size: 512
  n_epochs: 10
  learning_rate: 0.0003
  gamma: 0.99
