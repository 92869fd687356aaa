# resolved training config (from pkg:train/ppo.yaml); reproduce with: washout-gym train --config <this file>
algo: ppo
seed: 0
total_timesteps: 200000
n_envs: 64
env:
  config: pkg:env/spms.yaml
  overrides: {}
policy:
  net_arch:
    pi:
    - 128
    - 128
    vf:
    - 128
    - 128
  activation: tanh
  log_std_init: -1.0
hyperparameters:
  learning_rate: 0.0003
  gamma: 0.98
  batch_size: 512
  n_steps: 64
  n_epochs: 5
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
normalize_reward: true
evaluation:
  split: validation
  every_steps: 50000
  max_scenarios: 0
checkpoint_every_steps: 50000
output: runs/experiment/ppo_s0
