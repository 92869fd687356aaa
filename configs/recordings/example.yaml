# The shipped example recording (configs/recordings/example.csv, the held-out family
# `recordings` of scenarios.yaml): a 787-8 coordinated turn, 45 s decimated to 10 Hz, flown
# with a seed that no library family uses, so that it is neither a copy of a training flight
# nor of another held-out one. Made by `make recordings` (python -m
# washout_gym.train.scenarios.fly_recordings recordings/example.yaml).
library: ../scenarios.yaml
dt_s: 0.1
digits: 7
output: .
heldout_types_only: false       # the 787-8 is a training type; this flight is held out
angular_accel: true
flights:
  - {name: recording-example, family: recordings, aircraft: transport, manoeuvre: turn,
     seed: 7, file: example.csv,
     params: {duration_s: 45, condition: cruise, entry_s: [2, 6], bank_deg: [15, 30],
              roll_rate_deg_s: 5.0, hold_s: [8, 20]}}
