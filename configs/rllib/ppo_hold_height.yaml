# RLlib PPO on HoldHeight-v0: msenv-rllib ppo_hold_height. The batch and update of
# configs/ppo_hold_height.yaml (32 bodies, 4096 steps per update), over two env runners.
env:
  id: msenv/HoldHeight-v0
  num_envs: 16          # per env runner: one native vector env of 16 bodies
num_env_runners: 2
algo: PPO
total_timesteps: 2000000
seed: 0
eval: {episodes: 100, seed: 10000, freq: 250000, periodic_episodes: 32}
policy: {net_arch: [64, 64], activation: tanh}
hyperparameters:
  train_batch_size_per_learner: 4096
  minibatch_size: 512
  num_epochs: 10
  lr: 0.0003
  gamma: 0.99
  lambda_: 0.95
  clip_param: 0.2
  entropy_coeff: 0.0
  grad_clip: 0.5        # SB3 PPO's max_grad_norm
