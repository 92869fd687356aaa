# The policy search of configs/tune/policy.yaml (centred on the tuned vector), but scored on
# the training scenarios' WHOLE flights (max_episode_steps: 0) instead of their first 30 s:
# the 30-s policies kept their limit budget on 30-s windows and broke it on whole held-out
# flights (docs/results/policy/README.md). 20 generations (whole flights cost ~3x more).
env:
  config: env/spms_tuned.yaml
  overrides: {decision_interval: 0.5, max_episode_steps: 0}
headline_reference: washout/reference_spms.yaml
policy:
  features: [cue_features, pose, velocity]
  outputs: all
  std_floor: 0.05
search: {seed: 0, generations: 20, population: 24, sigma0: 0.05, diagonal: true}
objective:
  limit_weight: 0.0
  budget: {tolerance: 0.1, weight: 1.0}
validation: {scenarios: []}
output: runs/policy/whole_s0
