# SAC on HoldHeight-v0.
env:
  id: msenv/HoldHeight-v0
  num_envs: 16
algo: SAC
total_timesteps: 400000
seed: 0
normalize: {observation: true, reward: true}
eval: {episodes: 100, seed: 10000, freq: 50000, periodic_episodes: 32}
policy: {net_arch: [128, 128], activation: relu}
hyperparameters:
  learning_rate: 0.001
  buffer_size: 200000
  batch_size: 256
  learning_starts: 2000
  train_freq: 4         # x 16 envs = 64 steps between updates
  gradient_steps: 8
  gamma: 0.98
  tau: 0.02
