# The policy search of configs/tune/policy.yaml, but centred on the static Pareto front's point
# at limit weight 2 (front/w2.json: `washout-gym tune --front 2 5 20`, which on the training
# split has less error than the tuned vector with a fifth of its limit use) instead of the
# tuned vector; the budget is that point's own limit use (+10 %).
env:
  config: env/spms_tuned.yaml
  overrides: {decision_interval: 0.5, max_episode_steps: 60, reference: front/w2.json}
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
output: runs/policy/w2_s0
