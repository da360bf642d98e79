# PPO on HoldHeight-v0: forces on the whole body keep its centroid at a target height.
env:
  id: msenv/HoldHeight-v0
  num_envs: 32
algo: PPO
total_timesteps: 2000000   # 1M is too few for every seed: some converge late
seed: 0
normalize: {observation: true, reward: true}
eval: {episodes: 100, seed: 10000, freq: 250000, periodic_episodes: 32}
policy: {net_arch: [64, 64], activation: tanh}
hyperparameters:
  n_steps: 128          # x 32 envs = 4096 steps per update
  batch_size: 512
  n_epochs: 10
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
