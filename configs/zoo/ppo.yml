# rl-baselines3-zoo hyperparameters for msenv (the values of configs/ppo_*.yaml):
#   python -m rl_zoo3.train --algo ppo --env msenv/HoldHeight-v0 --gym-packages msenv \
#       --conf-file configs/zoo/ppo.yml
msenv/HoldHeight-v0:
  n_envs: 32
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 128
  batch_size: 512
  n_epochs: 10
  learning_rate: !!float 3e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64])"
msenv/SoftLanding-v0:
  n_envs: 32
  n_timesteps: !!float 3e6
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 128
  batch_size: 512
  n_epochs: 10
  learning_rate: !!float 3e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.5)"
