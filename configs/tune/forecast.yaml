# The learned cue forecast of the causal MPC (washout-gym fit-forecast; docs/physics.md §9.8).
# Every candidate (lags x lag_steps x ridge) is fitted on the training split and the one with
# the smallest forecast error on the validation split is written.
description: learned cue forecast for the causal MPC, 3 s ahead in 30 knots
env: pkg:env/spms.yaml
lags: [5, 10, 20]           # past samples read, the present included
lag_steps: [2, 5, 10]       # sim steps between them (0.02 s, 0.05 s, 0.1 s)
knots: 30                   # knots ahead ...
knot_steps: 10              # ... every 0.1 s: 3 s, the MPC's horizon
ridge: [0.0001, 0.001, 0.01, 0.1]
stride_steps: 10            # one training sample every 0.1 s of each scenario
