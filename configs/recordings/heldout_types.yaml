# Flights of the held-out aircraft types (A320, T-6A) that are NOT in the scenario library:
# "recordings of aircraft it never saw", for the final check (evaluate them as recordings).
# Made by `make recordings` (= python -m washout_gym.train.scenarios.fly_recordings), which
# flies each flight in JSBSim with the library's profile of its aircraft, resamples it to
# dt_s, and writes one CSV per flight (docs/recordings.md, with a `# family:` header) into
# `output` (relative to this file). Seeds and parameters differ from every library flight of
# these types (their library families use seeds 0 and 1 and other ranges).
library: ../scenarios.yaml      # where the aircraft profiles are (keys below)
dt_s: 0.05                      # 20 Hz, a simulator data logger's rate
digits: 6                       # significant digits per value
output: heldout_types
flights:
  - {name: unseen-a320-turn, family: unseen_a320, aircraft: narrowbody, manoeuvre: turn,
     seed: 101, params: {duration_s: 50, condition: cruise, entry_s: [3, 5], bank_deg: [25, 30],
                         roll_rate_deg_s: 4.0, hold_s: [15, 20]}}
  - {name: unseen-a320-turbulence, family: unseen_a320, aircraft: narrowbody,
     manoeuvre: turbulence, seed: 102,
     params: {duration_s: 45, condition: cruise, w20_kts: [30, 40], severity: [4, 5]}}
  - {name: unseen-a320-go_around, family: unseen_a320, aircraft: narrowbody,
     manoeuvre: go_around, seed: 103,
     params: {duration_s: 40, start_agl_ft: 700, initiate_s: [8, 10], pitch_up_deg: [10, 14]}}
  - {name: unseen-a320-landing, family: unseen_a320, aircraft: narrowbody, manoeuvre: landing,
     seed: 104, params: {duration_s: 40, start_agl_ft: 300, flare_agl_ft: [60, 70],
                         flare_pitch_deg: [4, 6]}}
  - {name: unseen-t6-turn, family: unseen_t6, aircraft: trainer, manoeuvre: turn, seed: 101,
     params: {duration_s: 45, condition: low, entry_s: [2, 3], bank_deg: [45, 55],
              roll_rate_deg_s: 20.0, hold_s: [10, 15]}}
  - {name: unseen-t6-turbulence, family: unseen_t6, aircraft: trainer, manoeuvre: turbulence,
     seed: 102, params: {duration_s: 45, condition: low, w20_kts: [30, 40], severity: [4, 5]}}
  - {name: unseen-t6-go_around, family: unseen_t6, aircraft: trainer, manoeuvre: go_around,
     seed: 103, params: {duration_s: 35, start_agl_ft: 500, initiate_s: [5, 7],
                         pitch_up_deg: [12, 15]}}
  - {name: unseen-t6-takeoff, family: unseen_t6, aircraft: trainer, manoeuvre: takeoff,
     seed: 104, params: {duration_s: 40, headwind_kts: [10, 20], vr_offset_kts: [-8, -5]}}
