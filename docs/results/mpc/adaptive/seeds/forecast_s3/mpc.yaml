description: causal MPC with the learned cue forecast forecast_5x5_s3 (washout-gym
  fit-forecast; chosen on validation)
prediction: learned
forecaster: forecaster.json
