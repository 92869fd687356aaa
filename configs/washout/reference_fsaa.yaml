# Reference washout parameter set for the FSAA on its own (provisional) limits (docs/physics.md §4):
# the long lateral travel (+-40 ft) allows a high lateral gain and a low lateral break frequency.
name: reference-fsaa
description: Reference classical-washout set for the FSAA on its own limits (docs/physics.md §4)
translational:
  x: {gain: 0.5, omega: 0.8, zeta: 0.7, kp: 0.1}
  y: {gain: 0.8, omega: 0.3, zeta: 0.7, kp: 0.1}
  z: {gain: 0.5, omega: 0.8, zeta: 0.7, kp: 0.1}
rotational:
  roll: {gain: 0.5, omega: 0.5, kp: 0.1}
  pitch: {gain: 0.5, omega: 0.5, kp: 0.1}
  yaw: {gain: 0.5, omega: 0.5, kp: 0.1}
tilt:
  gain: 0.5
  omega: 1.0
  zeta: 1.0
  rate_limit_deg_s: 3.0
