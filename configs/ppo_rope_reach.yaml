# PPO on RopeReach-v0: drive the top end of a hanging rope so its free end reaches a target.
env:
  id: msenv/RopeReach-v0
  num_envs: 32
algo: PPO
total_timesteps: 500000    # a 1-seed trial of 1.5M, stopped at 500k, had passed the controller (-4.85 vs -6.46)
seed: 0
normalize: {observation: true, reward: true}
eval: {episodes: 100, seed: 10000, freq: 100000, periodic_episodes: 32}
policy: {net_arch: [128, 128], activation: tanh, log_std_init: -0.5}
hyperparameters:
  n_steps: 128          # x 32 envs = 4096 steps per update
  batch_size: 512
  n_epochs: 10
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
