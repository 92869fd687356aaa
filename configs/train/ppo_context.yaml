# Context tuning with PPO (docs/physics.md §8.4): every 0.5 s the agent weighs a bank of
# static vectors, each tuned offline for one context (dominant channel x frequency band of the
# training scenarios; configs/washout/bank_channel_band.json from `washout-gym tune --config
# tune/bank.yaml --bank channel-band`; a = 0 is its 'all' vector), seeing the causal
# multi-timescale cue features; rewarded by the log-ratio of its perceived error to the
# reference drive's over the same interval (every interval counts by its relative change, as
# the headline does); episodes drawn family-first; best.zip selected on the validation headline.
algo: ppo
seed: 0
total_timesteps: 1000000
n_envs: 64
env:
  config: env/spms.yaml
  overrides:
    action_bank: {file: ../washout/bank_channel_band.json, temperature: 8.0, default: all}
    decision_interval: 0.5
    reward: {mode: shadow_log_ratio, epsilon: 0.01}
    scenarios: {sampling: family}
policy:
  net_arch: {pi: [128, 128], vf: [128, 128]}
  activation: tanh
  log_std_init: -1.0
hyperparameters:
  learning_rate: 3.0e-4
  n_steps: 32                 # per member: 32 x 64 = 2048 steps per rollout
  batch_size: 256
  n_epochs: 10
  gamma: 0.9                  # ~5 s effective horizon at 0.5 s decisions
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
normalize_reward: true        # VecNormalize on the reward only
evaluation:
  split: validation
  every_steps: 100000
  max_scenarios: 0
  score: headline
checkpoint_every_steps: 100000
output: runs/train/ppo_context
