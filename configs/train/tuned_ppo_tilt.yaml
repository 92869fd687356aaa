# tuned_ppo.yaml with the residual tilt as the whole action (issue 18, item 4): the 15 washout
# parameters stay at the tuned vector (motion_command.parameters: false), the agent only adds
# a residual tilt (roll, pitch), where a static vector cannot act. tuned_ppo.yaml: the action is
# the 15 washout parameters around the tuned vector (env/spms_tuned.yaml: a = 0 is
# docs/results/agents/tuned.json) plus a residual tilt (roll, pitch; docs/physics.md §8.8:
# +-10 deg at a = +-1, rate-limited to the canal thresholds) added to the washout's command
# before the SPMS emulation, the limiter and the stroke guard. Reward: the log-ratio of the
# perceived error to the tuned vector's own (the shadow drive = the env's reference = tuned),
# so a return of 0 is "as good as tuned"; the limit terms as env/spms.yaml. Decisions every
# 0.5 s (as the policy search and ppo_context.yaml); episodes drawn family-first; best.zip
# selected on the validation headline. Budget: about 10 minutes of one core.
algo: ppo
seed: 0
total_timesteps: 890944      # seed 0 reached 0.89 M steps in its 10-minute cap; seeds 1-4 ran as many
n_envs: 64
env:
  config: env/spms_tuned.yaml
  overrides:
    decision_interval: 0.5
    motion_command: {mode: residual, parameters: false}
    reward: {mode: shadow_log_ratio, epsilon: 0.01}
    scenarios: {sampling: family}
policy:
  net_arch: {pi: [64, 64], vf: [128, 128]}
  activation: tanh
  log_std_init: -2.0          # initial action std ~0.14 around the tuned vector (a = 0)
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
output: runs/learners/ppo_tilt_s0
