# TD3 on the tuned-centred env with residual motion commands (issue 18, item 4): as
# tuned_ppo.yaml (15 washout parameters around the tuned vector plus a residual tilt, every
# 0.5 s, the log-ratio reward against the tuned vector's own error, episodes family-first,
# best.zip on the validation headline). Budget: about 10 minutes of one core.
algo: td3
seed: 0
total_timesteps: 200000      # run 1 reached 199 k steps in its 10-minute cap (337 steps/s)
n_envs: 16
env:
  config: env/spms_tuned.yaml
  overrides:
    decision_interval: 0.5
    motion_command: {mode: residual}
    reward: {mode: shadow_log_ratio, epsilon: 0.01}
    scenarios: {sampling: family}
policy:
  net_arch: {pi: [128, 128], qf: [128, 128]}
  activation: relu
hyperparameters:
  learning_rate: 1.0e-3
  buffer_size: 300000
  learning_starts: 5000
  batch_size: 256
  gamma: 0.9                  # ~5 s effective horizon at 0.5 s decisions
  train_freq: 1
  gradient_steps: 4
  action_noise_sigma: 0.1     # exploration noise [action units], ~the PPO runs' initial std
normalize_reward: true
evaluation:
  split: validation
  every_steps: 30000
  max_scenarios: 0
  score: headline
checkpoint_every_steps: 30000
output: runs/learners/td3_s0
