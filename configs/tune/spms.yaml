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
