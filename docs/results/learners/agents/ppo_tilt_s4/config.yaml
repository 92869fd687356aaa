# resolved training config (from pkg:train/tuned_ppo_tilt.yaml); reproduce with: washout-gym train --config <this file>
algo: ppo
seed: 4
total_timesteps: 890944
n_envs: 64
env:
  config: pkg:env/spms_tuned.yaml
  overrides:
    decision_interval: 0.5
    motion_command:
      mode: residual
      parameters: false
    reward:
      mode: shadow_log_ratio
      epsilon: 0.01
    scenarios:
      sampling: family
policy:
  net_arch:
    pi:
    - 64
    - 64
    vf:
    - 128
    - 128
  activation: tanh
  log_std_init: -2.0
hyperparameters:
  learning_rate: 0.0003
  gamma: 0.9
  batch_size: 256
  n_steps: 32
  n_epochs: 10
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
normalize_reward: true
evaluation:
  split: validation
  every_steps: 100000
  max_scenarios: 0
  score: headline
checkpoint_every_steps: 100000
output: runs/learners/ppo_tilt_s4
