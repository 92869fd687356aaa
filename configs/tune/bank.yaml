# The action bank of the context agents (washout-gym tune --config tune/bank.yaml --bank
# channel-band; shipped as configs/washout/bank_channel_band.json): one vector tuned on every
# training scenario ('all', from rest, as tune/spms.yaml), then one per context (dominant
# channel x band of a training scenario), each scored *switched in* from 'all' after 3 s and
# after 10 s (the mean of both): an online agent can tell the context only after some of the
# flight, and the cab's tilt, position and velocity at the switch are what the new vector must
# wash out (a vector tuned from rest drove the cab into the stroke guard after a switch).
env:
  config: env/spms_static.yaml
  overrides: {max_episode_steps: 300}   # each scenario's first 30 s
objective: headline
seed: 0
budget: 320           # objective evaluations per vector
population: 16
sigma0: 0.3
switch_in_s: [3.0, 10.0]
output: runs/tune/bank
