# resolved training config (from pkg:train/tuned_td3.yaml); reproduce with: washout-gym train --config <this file>
algo: td3
seed: 0
total_timesteps: 300000
n_envs: 16
env:
  config: pkg:env/spms_tuned.yaml
  overrides:
    decision_interval: 0.5
    motion_command:
      mode: residual
    reward:
      mode: shadow_log_ratio
      epsilon: 0.01
    scenarios:
      sampling: family
policy:
  net_arch:
    pi:
    - 128
    - 128
    qf:
    - 128
    - 128
  activation: relu
hyperparameters:
  learning_rate: 0.001
  gamma: 0.9
  batch_size: 256
  buffer_size: 300000
  learning_starts: 5000
  train_freq: 1
  gradient_steps: 4
  action_noise_sigma: 0.1
normalize_reward: true
evaluation:
  split: validation
  every_steps: 30000
  max_scenarios: 0
  score: headline
checkpoint_every_steps: 30000
output: runs/learners/td3_s0
