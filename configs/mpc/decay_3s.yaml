# Causal model-predictive cueing (agents/mpc.py, docs/physics.md §9.7) with the aircraft cue
# predicted to decay toward upright 1 g with a 3 s time constant, instead of the default 1 s.
# Chosen on the validation split (docs/results/mpc/README.md: 7 validation scenarios, first
# 30 s each: decay 0.5 s, 1 s, 3 s and hold); every other setting is the default.
description: causal MPC, cue decaying with a 3 s time constant (chosen on validation)
prediction: decay
decay_time_s: 3.0
