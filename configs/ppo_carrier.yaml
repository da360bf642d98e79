# PPO on Carrier-v0: five muscles walk the soft voxel robot forward with a box on its back.
env:
  id: msenv/Carrier-v0
  num_envs: 64
algo: PPO
total_timesteps: 3000000   # its evaluations were still rising at the end (README)
seed: 0
normalize: {observation: true, reward: true}
eval: {episodes: 100, seed: 10000, freq: 250000, periodic_episodes: 32}
policy: {net_arch: [128, 128], activation: tanh, log_std_init: -0.5}
hyperparameters:
  n_steps: 64           # x 64 envs = 4096 steps per update
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
