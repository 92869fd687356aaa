# RecurrentPPO (sb3-contrib, an LSTM policy) on the tuned-centred env with residual motion
# commands (issue 18, item 4): as tuned_ppo.yaml (15 washout parameters around the tuned
# vector plus a residual tilt, every 0.5 s, the log-ratio reward against the tuned vector's
# own error), the policy and value networks behind their own LSTMs so that the agent can carry
# what it has seen of the flight beyond the cue features' windows. Budget: about 10 minutes
# of one core.
algo: recurrent_ppo
seed: 0
total_timesteps: 600000
n_envs: 64
env:
  config: env/spms_tuned.yaml
  overrides:
    decision_interval: 0.5
    motion_command: {mode: residual}
    reward: {mode: shadow_log_ratio, epsilon: 0.01}
    scenarios: {sampling: family}
policy:
  net_arch: {pi: [64], vf: [64]}
  activation: tanh
  log_std_init: -2.0          # initial action std ~0.14 around the tuned vector (a = 0)
  lstm_hidden_size: 64
  enable_critic_lstm: true
hyperparameters:
  learning_rate: 3.0e-4
  n_steps: 32                 # per member: 32 x 64 = 2048 steps per rollout
  batch_size: 512
  n_epochs: 5
  gamma: 0.9                  # ~5 s effective horizon at 0.5 s decisions
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
normalize_reward: true        # VecNormalize on the reward only
evaluation:
  split: validation
  every_steps: 50000
  max_scenarios: 0
  score: headline
checkpoint_every_steps: 50000
output: runs/learners/recurrent_ppo_s0
