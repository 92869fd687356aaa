# Causal MPC (docs/physics.md §9.7): the cue decaying with a 0.5 s time constant (validation
# sweep of docs/results/mpc/README.md).
description: causal MPC, cue decaying with a 0.5 s time constant
prediction: decay
decay_time_s: 0.5
