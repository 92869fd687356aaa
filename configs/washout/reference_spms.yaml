# Reference washout parameter set for the SPMS emulation: the deterministic reference drive.
# The seed gives no numbers. This set (docs/physics.md §4) is sized so that a 0.1 g surge step
# peaks near 1.35 ft of travel (rule of thumb omega^2 >= K * A_max / p_l against seed Table 2),
# in the range of published classical-washout sets (e.g. Reid & Nahon 1985). It is the
# baseline every learner is compared with: never weaken it to flatter a learner.
name: reference-spms
description: Reference classical-washout set for the emulated SPMS (docs/physics.md §4)
translational:
  # gain K [-]: half-scale cues, the usual compromise between cue strength and travel.
  # omega [rad/s]: 2nd-order high-pass break; 1.0 keeps a 0.1 g step inside +-3.75 ft surge.
  # zeta [-]: 0.7, near-critical damping, no overshoot of the washout.
  # kp [1/s]: drift compensation (position feedback), slow enough not to be felt.
  x: {gain: 0.5, omega: 1.0, zeta: 0.7, kp: 0.1}
  y: {gain: 0.5, omega: 1.0, zeta: 0.7, kp: 0.1}
  # heave break a little higher: the heave travel above neutral is the shortest (asymmetric).
  z: {gain: 0.5, omega: 1.2, zeta: 0.7, kp: 0.1}
rotational:
  # first-order high-pass on body rate; omega = 0.5 rad/s passes the onset of a rotation
  # while keeping the angle inside +-0.34 rad; kp [1/s] is feedback on the washed-out angle.
  roll: {gain: 0.5, omega: 0.5, kp: 0.1}
  pitch: {gain: 0.5, omega: 0.5, kp: 0.1}
  yaw: {gain: 0.5, omega: 0.5, kp: 0.1}
tilt:
  # residual tilt (tilt coordination) on surge/sway: low-pass, critically damped, tilted at a
  # rate below the canal threshold (3 deg/s) so the tilt itself is not felt as a rotation.
  gain: 0.5
  omega: 1.0
  zeta: 1.0
  rate_limit_deg_s: 3.0
