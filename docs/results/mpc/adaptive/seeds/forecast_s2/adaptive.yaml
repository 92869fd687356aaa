description: causal MPC with the learned cue forecast forecast_5x5_s2, an autoregressive
  model of the flight's own past and the present sample decaying, combined by their
  recent errors
decay_time_s: 3.0
prediction: adaptive
forecaster: forecaster.json
