# Static tuning: one action sets the washout for the whole scenario (one step per episode),
# for comparing static and adaptive tuning; the CMA-ES tuner optimises this variant.
name: spms-static
description: "Static tuning on the emulated SPMS, one action per scenario (one step per episode)"
sim:
  dt: 0.01                 # physics step [s]
  base: spms
  limit_method: exact      # exact (all legs) | seed (longest and shortest leg)
  stroke_guard: true
  servo_bandwidth: 50.0    # velocity-loop bandwidth [rad/s]
  pilot_head_m: [0.0, 0.0, -1.0]   # pilot's head above the moving-frame origin [m, body axes]
  threads: 0               # threads for large batches (0: $WASHOUT_GYM_THREADS, else all cores)
  translational_scheme: exact   # exact (fixed frame, head point; docs/physics.md §4.7) | seed
reference: washout/reference_spms.yaml
decision_interval: 0.1     # agent step [s]; the action is held in between
static: true               # one action sets the parameters for the whole scenario
scenarios:
  config: scenarios.yaml
  split: train             # train | validation | heldout | all
  names: []                # explicit scenario names (overrides split when non-empty)
# Exposed washout parameters and their ranges (docs/physics.md §4): a = 0 is the reference value,
# a = -1 / +1 the low / high end; log: true maps on a log scale (frequencies).
action:
  gain_x: {low: 0.1, high: 1.0}
  gain_y: {low: 0.1, high: 1.0}
  gain_z: {low: 0.1, high: 1.0}
  omega_x: {low: 0.1, high: 5.0, log: true}
  omega_y: {low: 0.1, high: 5.0, log: true}
  omega_z: {low: 0.1, high: 5.0, log: true}
  gain_roll: {low: 0.1, high: 1.0}
  gain_pitch: {low: 0.1, high: 1.0}
  gain_yaw: {low: 0.1, high: 1.0}
  omega_roll: {low: 0.1, high: 5.0, log: true}
  omega_pitch: {low: 0.1, high: 5.0, log: true}
  omega_yaw: {low: 0.1, high: 5.0, log: true}
  gain_tilt: {low: 0.0, high: 1.0}
  omega_tilt: {low: 0.1, high: 5.0, log: true}
  tilt_rate_max: {low: 0.00872664626, high: 0.10471975512}   # 0.5 .. 6 deg/s [rad/s]
reward:
  perceived_error: 1.0     # weight of the mean squared threshold-normalised perceived error
  channel_weights: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]   # fx, fy, fz, p, q, r
  envelope_hit: 0.1        # per fraction of sim steps with an envelope/acceleration clip
  guard_activation: 1.0    # per fraction of sim steps with a stroke-guard scale-back
  stroke_violation: 20.0   # per sim step with a leg out of stroke (guard off only)
  action_change: 0.01      # per mean squared change of the action between decisions
terminate_on: [stroke_violation]   # stroke_violation | guard_activation
max_episode_steps: 0       # internal horizon cap in agent steps (0: the scenario's end)
