# The README's main job: a small PPO agent on HoldHeight-v0, a few minutes on 2 CPU cores.
env:
  id: msenv/HoldHeight-v0
  num_envs: 32
algo: PPO
total_timesteps: 800000   # seed 0 reaches 100 % success by 600,000 (2 ms x 10 substeps)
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
