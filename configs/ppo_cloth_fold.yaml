# PPO on ClothFold-v0: fold a cloth lying on the floor in half with its two held corners.
env:
  id: msenv/ClothFold-v0
  num_envs: 32
algo: PPO
total_timesteps: 700000    # a 1-seed trial (32 periodic episodes): -7.86 at 300k, -5.71 at 700k
seed: 0
normalize: {observation: true, reward: true}
eval: {episodes: 100, seed: 10000, freq: 50000, periodic_episodes: 32}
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
