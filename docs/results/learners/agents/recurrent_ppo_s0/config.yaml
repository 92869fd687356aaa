# resolved training config (from pkg:train/tuned_recurrent_ppo.yaml); reproduce with: washout-gym train --config <this file>
algo: recurrent_ppo
seed: 0
total_timesteps: 600000
n_envs: 64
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
    - 64
    vf:
    - 64
  activation: tanh
  log_std_init: -2.0
  lstm_hidden_size: 64
  enable_critic_lstm: true
hyperparameters:
  learning_rate: 0.0003
  gamma: 0.9
  batch_size: 512
  n_steps: 32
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
  score: headline
checkpoint_every_steps: 50000
output: runs/learners/recurrent_ppo_s0
