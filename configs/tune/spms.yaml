# Static tuning of the FSAA washout on the emulated SPMS (washout-gym tune): CMA-ES over the
# 15 exposed parameters (normalised, a = 0 is the reference set) in the static env variant on
# the training scenarios (never validation/held-out). Objective: the evaluation's headline,
# the macro mean over families of log(perceived-error RMS / the reference's) (objective:
# return would be the mean episode return). `tune --bank family|channel-band` tunes one
# vector per context with the same settings (budget per vector).
env:
  config: env/spms_static.yaml
  # each scenario's first 30 s (300 decisions): 3x cheaper than whole scenarios
  overrides: {max_episode_steps: 300}
objective: headline
seed: 0
budget: 320           # objective evaluations (candidate vectors)
population: 16        # candidates per generation (scored in one batch)
sigma0: 0.3           # initial CMA-ES step size [action units]
output: runs/tune/spms
# The limit-use penalty weight of the headline objective (envs/limits.py; log-ratio per unit of
# limit use L, the reward's own limit-hit term): 0, the error alone, as the tuned anchor always was.
limit_weight: 0.0
# The static Pareto front (`tune --front`, make experiment): the vector tuned again at each of
# these limit weights, started from the tuned vector (the front's point at weight 0), 160
# evaluations each (7 x 160 = 1120 candidates on the training split, about 6 min of one core).
front:
  weights: [1, 2, 3, 5, 10, 30, 100]
  budget: 160
  sigma0: 0.15
