# Closed-loop policy search (washout-gym tune --policy; train/tuning/policy_search.py, issue 18):
# CMA-ES over a linear policy a = clip(W z + b, -1, 1) acting every 0.5 s around the tuned
# static vector (env/spms_tuned.yaml: a = 0 is docs/results/agents/tuned.json), z the
# standardised cue features and the cab's pose and velocity. Warm start W = b = 0 (= tuned).
# Objective: the tuner's training headline (first 30 s of the training scenarios) plus the
# limit-use budget; selection on the validation split after every generation.
env:
  config: env/spms_tuned.yaml
  # 0.5 s decisions (as good as 0.1 s in the prototype, 2.7x cheaper); 60 decisions = 30 s,
  # the tuner's window (tune/spms.yaml: 300 decisions of 0.1 s)
  overrides: {decision_interval: 0.5, max_episode_steps: 60}
# the drive the headline's log-ratio is against (the evaluation's reference drive)
headline_reference: washout/reference_spms.yaml
policy:
  features: [cue_features, pose, velocity]   # 30 + 6 + 6 observation entries
  outputs: all                               # every action entry (the 15 parameters)
  std_floor: 0.05                            # floor of the features' std (obs units)
search:
  seed: 0
  generations: 40
  population: 24
  # initial step, coordinates scaled by 1/sqrt(F + 1). 0.05: random policies at 0.15 raise
  # the guarded steps/min 2.6-3.6x over the tuned vector's (0.05: 1.1-2.0x, 0.02: 1.0-1.4x;
  # 6 random policies each, every 4th training scenario), deep in the budget's penalty
  sigma0: 0.05
  diagonal: true           # sep-CMA-ES (diagonal covariance)
objective:
  # the shared limit-use penalty (envs/limits.py, docs/physics.md §8.5) [log-ratio per unit L]
  limit_weight: 0.0
  # the budget: envelope hits and guarded sim steps per minute (macro means over families)
  # at most (1 + tolerance) x the tuned vector's on the same split; each relative excess
  # costs weight x excess in log-ratio (1: 10 % more use than allowed costs 0.1)
  budget: {tolerance: 0.1, weight: 1.0}
validation:
  scenarios: []            # empty: the validation split
output: runs/policy/s0
