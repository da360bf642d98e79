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
msenv/Walker-v0:
  n_envs: 64
  n_timesteps: !!float 3e6
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 64
  batch_size: 1024
  n_epochs: 5
  learning_rate: !!float 3e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-0.5)"
msenv/Jumper-v0:
  n_envs: 64
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 64
  batch_size: 1024
  n_epochs: 5
  learning_rate: !!float 3e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-0.5)"
msenv/Carrier-v0:
  n_envs: 64
  n_timesteps: !!float 3e6
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 64
  batch_size: 1024
  n_epochs: 5
  learning_rate: !!float 3e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-0.5)"
msenv/Pusher-v0:
  n_envs: 64
  n_timesteps: !!float 3e6
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 64
  batch_size: 1024
  n_epochs: 5
  learning_rate: !!float 3e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-0.5)"
msenv/RopeReach-v0:
  n_envs: 32
  n_timesteps: !!float 5e5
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
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-0.5)"
msenv/ClothFold-v0:
  n_envs: 32
  n_timesteps: !!float 7e5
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
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-0.5)"
