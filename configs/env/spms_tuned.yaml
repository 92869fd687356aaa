# The default environment (env/spms.yaml) with its action map centred on the tuned static
# vector (issue 18, item 2): a = 0 is docs/results/agents/tuned.json (a static agent file as
# `washout-gym tune` writes best.json; its reference set gives the parameters it does not
# expose), and so is the shadow drive of the shadow_* reward modes (reward.shadow_params
# absent: the reference). Each range is centred on the tuned value (span), wide enough that
# no tuned value sits at a bound (the fixed ranges of env/spms.yaml pin gain_tilt, omega_x,
# omega_yaw and gain_y of the tuned vector near an end). The reference path is relative to
# this file: a clone of the repository (docs/ is not package data); elsewhere override it
# with `reference: PATH` to your tuner's best.json.
name: spms-tuned
description: FSAA washout on the emulated SPMS, the action map centred on the tuned vector
sim:
  dt: 0.01                 # physics step [s]
  base: spms
  limit_method: exact      # exact (all legs) | seed (longest and shortest leg)
  stroke_guard: true
  servo_bandwidth: 50.0    # velocity-loop bandwidth [rad/s]
  pilot_head_m: [0.0, 0.0, -1.0]   # pilot's head above the moving-frame origin [m, body axes]
  threads: 0               # threads for large batches (0: $WASHOUT_GYM_THREADS, else all cores)
  translational_scheme: exact   # exact (fixed frame, head point; docs/physics.md §4.7) | seed
reference: ../../docs/results/agents/tuned.json
decision_interval: 0.1     # agent step [s]; the action is held in between
static: false              # true: one action sets the parameters for the whole scenario
scenarios:
  config: scenarios.yaml
  split: train             # train | validation | heldout | all
  names: []                # explicit scenario names (overrides split when non-empty)
# Exposed washout parameters, each centred on the tuned value (a = 0): gains +- 0.5, break
# frequencies x/÷ 4 (log scale), the tilt rate limit +- 0.05 rad/s (2.9 deg/s); cut to the
# admissible ranges (envs/config/washout.py PARAM_BOUNDS).
action:
  gain_x: {span: 0.5}
  gain_y: {span: 0.5}
  gain_z: {span: 0.5}
  omega_x: {span: 4.0, log: true}
  omega_y: {span: 4.0, log: true}
  omega_z: {span: 4.0, log: true}
  gain_roll: {span: 0.5}
  gain_pitch: {span: 0.5}
  gain_yaw: {span: 0.5}
  omega_roll: {span: 4.0, log: true}
  omega_pitch: {span: 4.0, log: true}
  omega_yaw: {span: 4.0, log: true}
  gain_tilt: {span: 0.5}
  omega_tilt: {span: 4.0, log: true}
  tilt_rate_max: {span: 0.05}        # [rad/s]
reward:
  perceived_error: 1.0     # weight of the mean squared threshold-normalised perceived error
  channel_weights: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]   # fx, fy, fz, p, q, r
  envelope_hit: 0.1        # per fraction of sim steps with an envelope/acceleration clip
  guard_activation: 1.0    # per fraction of sim steps with a stroke-guard scale-back
  stroke_violation: 20.0   # per sim step with a leg out of stroke (guard off only)
  action_change: 0.01      # per mean squared change of the action between decisions
terminate_on: [stroke_violation]   # stroke_violation | guard_activation
max_episode_steps: 0       # internal horizon cap in agent steps (0: the scenario's end)
