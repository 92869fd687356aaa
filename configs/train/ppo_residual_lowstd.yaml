# ppo_residual.yaml with less exploration and smaller steps (probe of docs/results/README.md
# 'next 1'): PPO acting residually around the tuned static set: the env's
# `reference` is the tuner's washout.yaml (washout-gym tune, or tune --export-washout), so
# a = 0 is the tuned vector. Otherwise as ppo.yaml (15 parameters online every 0.1 s).
algo: ppo
seed: 0
total_timesteps: 600000
n_envs: 64
env:
  config: env/spms.yaml
  # the reference (a = 0) is the tuned set: `washout-gym experiment` passes its tuner's
  # washout.yaml; to train this config on its own, set overrides: {reference: PATH} (a path
  # relative to this file) in a copy of it
  reference_from_tuning: true
  overrides: {}
policy:
  net_arch: {pi: [128, 128], vf: [128, 128]}
  activation: tanh
  log_std_init: -2.5          # initial action std ~0.08 around the tuned set (a = 0)
hyperparameters:
  learning_rate: 1.0e-4
  n_steps: 64                 # per member: 64 x 64 = 4096 steps per rollout
  batch_size: 512
  n_epochs: 5
  gamma: 0.98                 # ~5 s effective horizon at 0.1 s decisions
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
normalize_reward: true        # VecNormalize on the reward only
evaluation:
  split: validation
  every_steps: 25000
  max_scenarios: 0
checkpoint_every_steps: 50000
output: runs/experiment/ppo_residual_lowstd_s0
