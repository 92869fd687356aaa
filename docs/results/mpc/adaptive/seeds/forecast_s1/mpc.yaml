description: causal MPC with the learned cue forecast forecast_5x5_s1 (washout-gym
  fit-forecast; chosen on validation)
prediction: learned
forecaster: forecaster.json
