# resolved tune config (from pkg:tune/spms.yaml)
env:
  config: pkg:env/spms_static.yaml
  overrides:
    max_episode_steps: 300
seed: 0
budget: 320
population: 16
sigma0: 0.3
output: runs/experiment/tuned
