# Causal MPC (docs/physics.md §9.7): the present cue held over the horizon (validation sweep
# of docs/results/mpc/README.md).
description: causal MPC, the present cue held
prediction: hold
