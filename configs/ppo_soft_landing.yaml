# PPO on SoftLanding-v0: the three spring constants soften the landing of a dropped cube.
env:
  id: msenv/SoftLanding-v0
  num_envs: 32
algo: PPO
total_timesteps: 3000000   # the evaluation return still rises at half of it
seed: 0
normalize: {observation: true, reward: true}
eval: {episodes: 100, seed: 10000, freq: 250000, periodic_episodes: 32}
policy: {net_arch: [64, 64], activation: tanh, log_std_init: -1.5}   # std 0.22: flickering springs pump energy
hyperparameters:
  n_steps: 128          # x 32 envs = 4096 steps per update
  batch_size: 512
  n_epochs: 10
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
