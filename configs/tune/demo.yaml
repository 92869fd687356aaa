# The demo's static tuning (make demo): the same problem as tune/spms.yaml, a small budget.
env:
  config: env/spms_static.yaml
  overrides: {max_episode_steps: 200}   # each scenario's first 20 s: a quick demo
objective: headline   # the evaluation's headline (tune/spms.yaml)
seed: 0
budget: 96
population: 8
sigma0: 0.3
output: runs/demo/tuned
