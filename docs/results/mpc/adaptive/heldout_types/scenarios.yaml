# pkg:scenarios.yaml with the recordings of one evaluation (washout-gym evaluate --recordings); paths relative to this file
name: default
description: synthetic test signals, JSBSim manoeuvres (787-8, B747, MD-11, c172p, c182, A-4 for training;
  f16, A320, T-6A held out) and an example recording
library_seed: 19770701
synthetic_dt_s: 0.01
recordings:
  min_duration_s: 20.0
  files:
  - {path: 'pkg:recordings/example.csv', name: recording-example, split: heldout}
  - {path: 'pkg:recordings/heldout_types/unseen-a320-go_around.csv', split: heldout, name: unseen-a320-go_around,
    family: unseen_a320}
  - {path: 'pkg:recordings/heldout_types/unseen-a320-landing.csv', split: heldout, name: unseen-a320-landing,
    family: unseen_a320}
  - {path: 'pkg:recordings/heldout_types/unseen-a320-turbulence.csv', split: heldout, name: unseen-a320-turbulence,
    family: unseen_a320}
  - {path: 'pkg:recordings/heldout_types/unseen-a320-turn.csv', split: heldout, name: unseen-a320-turn,
    family: unseen_a320}
  - {path: 'pkg:recordings/heldout_types/unseen-t6-go_around.csv', split: heldout, name: unseen-t6-go_around,
    family: unseen_t6}
  - {path: 'pkg:recordings/heldout_types/unseen-t6-takeoff.csv', split: heldout, name: unseen-t6-takeoff,
    family: unseen_t6}
  - {path: 'pkg:recordings/heldout_types/unseen-t6-turbulence.csv', split: heldout, name: unseen-t6-turbulence,
    family: unseen_t6}
  - {path: 'pkg:recordings/heldout_types/unseen-t6-turn.csv', split: heldout, name: unseen-t6-turn, family: unseen_t6}
aircraft:
  transport:
    model: 787-8
    class: transport
    engines: 2
    cruise: {altitude_ft: 10000, speed_kts: 250}
    low: {altitude_ft: 1500, speed_kts: 200}
    approach: {speed_kts: 145, flaps_norm: 1.0}
    takeoff: {vr_kts: 150, v1_kts: 145, start_kts: 60, flaps_norm: 0.5, rotate_pitch_deg: 12, rotate_rate_deg_s: 3}
    gains:
      roll: [2.0, 0.5]
      pitch: [3.0, 1.0]
      yaw: 3.0
      heading: [4.0, 2.0]
      altitude: [0.002, 0.02]
      speed: 0.05
  light:
    model: c172p
    class: light
    engines: 1
    cruise: {altitude_ft: 3000, speed_kts: 100}
    low: {altitude_ft: 1500, speed_kts: 90}
    approach: {speed_kts: 65, flaps_norm: 0.5}
    takeoff: {vr_kts: 55, v1_kts: 50, start_kts: 20, flaps_norm: 0.0, rotate_pitch_deg: 8, rotate_rate_deg_s: 3}
    gains:
      roll: [2.0, 0.5]
      pitch: [3.0, 1.0]
      yaw: 3.0
      heading: [3.0, 2.0]
      altitude: [0.002, 0.02]
      speed: 0.05
  fighter:
    model: f16
    class: fighter
    split: heldout
    engines: 1
    cruise: {altitude_ft: 10000, speed_kts: 350}
    low: {altitude_ft: 2000, speed_kts: 300}
    approach: {speed_kts: 160, flaps_norm: 1.0}
    takeoff: {vr_kts: 150, v1_kts: 140, start_kts: 60, flaps_norm: 0.0, rotate_pitch_deg: 12, rotate_rate_deg_s: 3}
    gains:
      roll: [2.0, 0.5]
      pitch: [3.0, 1.0]
      yaw: 10.0
      heading: [3.0, 2.0]
      altitude: [0.002, 0.02]
      speed: 0.05
  heavy:
    model: B747
    class: transport
    engines: 4
    cruise: {altitude_ft: 10000, speed_kts: 250}
    low: {altitude_ft: 1500, speed_kts: 200}
    approach: {speed_kts: 140, flaps_norm: 0.6}
    takeoff: {vr_kts: 160, v1_kts: 150, start_kts: 60, flaps_norm: 0.5, rotate_pitch_deg: 12, rotate_rate_deg_s: 3}
    gains:
      roll: [2.0, 0.5]
      pitch: [3.0, 1.0]
      yaw: 3.0
      heading: [4.0, 2.0]
      altitude: [0.002, 0.02]
      speed: 0.05
  trijet:
    model: MD11
    class: transport
    engines: 3
    cruise: {altitude_ft: 10000, speed_kts: 250}
    low: {altitude_ft: 1500, speed_kts: 200}
    approach: {speed_kts: 145, flaps_norm: 0.6}
    takeoff: {vr_kts: 160, v1_kts: 150, start_kts: 60, flaps_norm: 0.5, rotate_pitch_deg: 12, rotate_rate_deg_s: 3}
    gains:
      roll: [2.0, 0.5]
      pitch: [3.0, 1.0]
      yaw: 3.0
      heading: [4.0, 2.0]
      altitude: [0.002, 0.02]
      speed: 0.05
  light_high_wing:
    model: c182
    class: light
    engines: 1
    cruise: {altitude_ft: 3000, speed_kts: 110}
    low: {altitude_ft: 1500, speed_kts: 100}
    approach: {speed_kts: 70, flaps_norm: 0.5}
    takeoff: {vr_kts: 55, v1_kts: 50, start_kts: 20, flaps_norm: 0.0, rotate_pitch_deg: 8, rotate_rate_deg_s: 3}
    gains:
      roll: [2.0, 0.5]
      pitch: [3.0, 1.0]
      yaw: 3.0
      heading: [3.0, 2.0]
      altitude: [0.002, 0.02]
      speed: 0.05
  attack:
    model: A4
    class: fighter
    engines: 1
    cruise: {altitude_ft: 10000, speed_kts: 350}
    low: {altitude_ft: 2000, speed_kts: 300}
    approach: {speed_kts: 140, flaps_norm: 1.0}
    takeoff: {vr_kts: 130, v1_kts: 120, start_kts: 60, flaps_norm: 0.0, rotate_pitch_deg: 12, rotate_rate_deg_s: 3}
    gains:
      roll: [2.0, 0.5]
      pitch: [3.0, 1.0]
      yaw: 3.0
      heading: [3.0, 2.0]
      altitude: [0.002, 0.02]
      speed: 0.05
  narrowbody:
    model: A320
    class: transport
    split: heldout
    engines: 2
    cruise: {altitude_ft: 10000, speed_kts: 250}
    low: {altitude_ft: 1500, speed_kts: 200}
    approach: {speed_kts: 160, flaps_norm: 1.0}
    takeoff: {vr_kts: 145, v1_kts: 140, start_kts: 60, flaps_norm: 0.5, rotate_pitch_deg: 12, rotate_rate_deg_s: 3}
    gains:
      roll: [2.0, 0.5]
      pitch: [3.0, 1.0]
      yaw: 3.0
      heading: [4.0, 2.0]
      altitude: [0.002, 0.02]
      speed: 0.05
  trainer:
    model: t6texan2
    class: trainer
    split: heldout
    engines: 1
    cruise: {altitude_ft: 8000, speed_kts: 200}
    low: {altitude_ft: 1500, speed_kts: 160}
    approach: {speed_kts: 90, flaps_norm: 0.5}
    takeoff: {vr_kts: 85, v1_kts: 80, start_kts: 30, flaps_norm: 0.0, rotate_pitch_deg: 8, rotate_rate_deg_s: 3}
    gains:
      roll: [2.0, 0.5]
      pitch: [3.0, 1.0]
      yaw: 3.0
      heading: [3.0, 2.0]
      altitude: [0.002, 0.02]
      speed: 0.05
families:
  steps:
    source: synthetic
    generator: steps
    split: train
    description: a smoothed step on one axis (0.05-0.3 g or 3-15 deg/s)
    variants: [surge, sway, heave, roll, pitch, yaw]
    seeds:
      train: [0, 2]
      heldout: [1]
    params:
      duration_s: 30
      onset_s: [2, 8]
      rise_s: 0.25
      amplitude_g: [0.05, 0.3]
      amplitude_deg_s: [3, 15]
  pulses:
    source: synthetic
    generator: pulses
    split: train
    description: a smoothed pulse on one axis, 1-5 s wide
    variants: [surge, sway, heave, roll, pitch, yaw]
    seeds:
      train: [0, 2]
      validation: [1]
    params:
      duration_s: 30
      onset_s: [2, 8]
      rise_s: 0.25
      width_s: [1, 5]
      amplitude_g: [0.05, 0.3]
      amplitude_deg_s: [3, 20]
  sines_low:
    source: synthetic
    generator: sines
    split: train
    description: one faded sinusoid on one axis, 0.1-0.6 rad/s
    variants: [surge, sway, heave, roll, pitch, yaw]
    seeds:
      train: [0, 1, 2]
      validation: [3]
    params:
      duration_s: 60
      omega_rad_s: [0.1, 0.6]
      fade_s: 3.0
      amplitude_g: [0.03, 0.15]
      amplitude_deg_s: [0.5, 3]
  sines:
    source: synthetic
    generator: sines
    split: train
    description: one faded sinusoid on one axis, 0.6-3.5 rad/s
    variants: [surge, sway, heave, roll, pitch, yaw]
    seeds:
      train: [0, 1, 2]
      validation: [3]
    params:
      duration_s: 40
      omega_rad_s: [0.6, 3.5]
      fade_s: 2.0
      amplitude_g: [0.05, 0.2]
      amplitude_deg_s: [2, 8]
  sines_high:
    source: synthetic
    generator: sines
    split: train
    description: one faded sinusoid on one axis, 3.5-16 rad/s
    variants: [surge, sway, heave, roll, pitch, yaw]
    seeds:
      train: [0, 1, 2]
      validation: [3]
    params:
      duration_s: 30
      omega_rad_s: [3.5, 16.0]
      fade_s: 1.0
      amplitude_g: [0.05, 0.2]
      amplitude_deg_s: [3, 10]
  multisines:
    source: synthetic
    generator: multisine
    split: train
    description: sum of 5 sines per axis over 0.1-16 rad/s, on one axis or an axis group
    variants: [surge, sway, heave, roll, pitch, yaw, longitudinal, lateral]
    seeds:
      train: [0, 1, 2]
      validation: [3]
    params:
      duration_s: 60
      components: 5
      omega_rad_s: [0.1, 16.0]
      fade_s: 2.0
      rms_g: 0.08
      rms_deg_s: 3.0
      groups:
        surge: [surge]
        sway: [sway]
        heave: [heave]
        roll: [roll]
        pitch: [pitch]
        yaw: [yaw]
        longitudinal: [surge, heave, pitch]
        lateral: [sway, roll, yaw]
  multisine:
    source: synthetic
    generator: multisine
    split: heldout
    description: sum of 6 sines per axis on a longitudinal or lateral axis group
    variants: [longitudinal, lateral]
    seeds: [0, 1]
    params:
      duration_s: 60
      components: 6
      omega_rad_s: [0.1, 10.0]
      fade_s: 2.0
      rms_g: 0.08
      rms_deg_s: 4.0
      groups:
        longitudinal: [surge, heave, pitch]
        lateral: [sway, roll, yaw]
  dryden:
    source: synthetic
    generator: dryden
    split: train
    description: Dryden turbulence (MIL-HDBK-1797) at 300 m, quasi-static gust response
    variants: [light, moderate, severe]
    seeds:
      train: [0, 1, 4, 5]
      validation: [2]
      heldout: [3]
    params:
      duration_s: 40
      altitude_m: 300.0
      airspeed_m_s: 70.0
      wingspan_m: 60.0
      gust_sensitivity_1_s: [0.03, 0.15, 0.6]
      rate_gain: 1.0
      w20_m_s: {light: 7.7, moderate: 15.4, severe: 23.1}
  dryden_low:
    source: synthetic
    generator: dryden
    split: train
    description: Dryden turbulence at 100 m and 45 m/s, a light aircraft's gust response
    variants: [light, moderate, severe]
    seeds:
      train: [0, 1]
      validation: [2]
    params:
      duration_s: 40
      altitude_m: 100.0
      airspeed_m_s: 45.0
      wingspan_m: 11.0
      gust_sensitivity_1_s: [0.05, 0.25, 1.0]
      rate_gain: 1.0
      w20_m_s: {light: 7.7, moderate: 15.4, severe: 23.1}
  omct:
    source: synthetic
    generator: omct
    split: heldout
    description: OMCT-style sinusoids (ICAO 9625), 12 frequencies x 6 input channels
    channels: [surge, sway, heave, roll, pitch, yaw]
    k: [-5, -4, -3, -2, -1, 0, 1, 2, 3, 4, 5, 6]
    params: {cycles: 4, min_duration_s: 20, max_duration_s: 60, amplitude_m_s2: 1.0, rate_amplitude_deg_s: 5.0,
      attitude_amplitude_deg: 5.0}
  transport_takeoff:
    source: jsbsim
    aircraft: transport
    split: train
    description: 787-8 takeoff roll from 60 kt, rotation at Vr, initial climb
    seeds:
      train: [0, 1]
      heldout: [2]
    manoeuvres:
      takeoff:
        duration_s: 40
        headwind_kts: [0, 15]
        vr_offset_kts: [-5, 5]
  transport_engine_failure:
    source: jsbsim
    aircraft: transport
    split: heldout
    description: 787-8 takeoff with the left engine cut after V1, heading held with rudder
    seeds: [0, 1]
    manoeuvres:
      engine_failure:
        duration_s: 40
        headwind_kts: [0, 15]
        fail_offset_kts: [0, 8]
        reaction_s: [0.5, 2.0]
  transport_turn:
    source: jsbsim
    aircraft: transport
    split: train
    description: 787-8 coordinated turn entry, hold and exit at 10000 ft
    seeds:
      train: [0, 1]
      validation: [2]
      heldout: [3]
    manoeuvres:
      turn:
        duration_s: 45
        condition: cruise
        entry_s: [2, 6]
        bank_deg: [15, 30]
        roll_rate_deg_s: 5.0
        hold_s: [8, 20]
  transport_go_around:
    source: jsbsim
    aircraft: transport
    split: train
    description: 787-8 go-around from a 3 deg approach at 1000 ft
    seeds:
      train: [0, 1]
      heldout: [2]
    manoeuvres:
      go_around:
        duration_s: 40
        start_agl_ft: 1000
        initiate_s: [3, 8]
        pitch_up_deg: [8, 12]
  transport_landing:
    source: jsbsim
    aircraft: transport
    split: train
    description: 787-8 final approach, flare, touchdown and roll-out
    seeds:
      train: [0, 1]
      validation: [2]
      heldout: [3]
    manoeuvres:
      landing:
        duration_s: 40
        start_agl_ft: 250
        flare_agl_ft: [80, 100]
        flare_pitch_deg: [3, 5]
  transport_turbulence:
    source: jsbsim
    aircraft: transport
    split: train
    description: 787-8 at 1500 ft in JSBSim MIL-spec turbulence, attitude and altitude held
    seeds:
      train: [0, 1]
      heldout: [2]
    manoeuvres:
      turbulence:
        duration_s: 40
        condition: low
        w20_kts: [15, 35]
        severity: [3, 5]
  light_aircraft:
    source: jsbsim
    aircraft: light
    split: train
    description: c172p turn, go-around, landing and turbulence
    seeds:
      train: [0]
      heldout: [1]
    manoeuvres:
      turn:
        duration_s: 40
        condition: cruise
        entry_s: [2, 5]
        bank_deg: [20, 30]
        roll_rate_deg_s: 6.0
        hold_s: [8, 15]
      go_around:
        duration_s: 35
        start_agl_ft: 500
        initiate_s: [3, 6]
        pitch_up_deg: [8, 12]
      landing:
        duration_s: 35
        start_agl_ft: 100
        flare_agl_ft: [20, 30]
        flare_pitch_deg: [3, 5]
      turbulence:
        duration_s: 40
        condition: low
        w20_kts: [15, 30]
        severity: [3, 4]
  fighter:
    source: jsbsim
    aircraft: fighter
    split: heldout
    description: f16 turn, go-around and turbulence (a held-out type; the A-4 trains the class)
    seeds: [0]
    manoeuvres:
      turn:
        duration_s: 40
        condition: cruise
        entry_s: [2, 4]
        bank_deg: [40, 60]
        roll_rate_deg_s: 15.0
        hold_s: [10, 15]
      go_around:
        duration_s: 30
        start_agl_ft: 1000
        initiate_s: [3, 6]
        pitch_up_deg: [8, 12]
      turbulence:
        duration_s: 40
        condition: low
        w20_kts: [15, 25]
        severity: [3, 4]
  heavy_b747:
    source: jsbsim
    aircraft: heavy
    split: train
    description: B747 takeoff, turn, go-around and turbulence
    seeds:
      train: [0, 1]
      validation: [2]
    manoeuvres:
      takeoff:
        duration_s: 40
        headwind_kts: [0, 15]
        vr_offset_kts: [-5, 5]
      turn:
        duration_s: 45
        condition: cruise
        entry_s: [2, 6]
        bank_deg: [15, 30]
        roll_rate_deg_s: 5.0
        hold_s: [8, 20]
      go_around:
        duration_s: 40
        start_agl_ft: 1000
        initiate_s: [3, 8]
        pitch_up_deg: [8, 12]
      turbulence:
        duration_s: 40
        condition: low
        w20_kts: [10, 40]
        severity: [2, 5]
  trijet_md11:
    source: jsbsim
    aircraft: trijet
    split: train
    description: MD-11 takeoff, turn, go-around and turbulence
    seeds:
      train: [0, 1]
      validation: [2]
    manoeuvres:
      takeoff:
        duration_s: 40
        headwind_kts: [0, 15]
        vr_offset_kts: [-5, 5]
      turn:
        duration_s: 45
        condition: cruise
        entry_s: [2, 6]
        bank_deg: [15, 30]
        roll_rate_deg_s: 5.0
        hold_s: [8, 20]
      go_around:
        duration_s: 40
        start_agl_ft: 1000
        initiate_s: [3, 8]
        pitch_up_deg: [8, 12]
      turbulence:
        duration_s: 40
        condition: low
        w20_kts: [10, 40]
        severity: [2, 5]
  light_c182:
    source: jsbsim
    aircraft: light_high_wing
    split: train
    description: c182 turn and turbulence
    seeds:
      train: [0, 1]
      validation: [2]
    manoeuvres:
      turn:
        duration_s: 40
        condition: cruise
        entry_s: [2, 5]
        bank_deg: [20, 35]
        roll_rate_deg_s: 8.0
        hold_s: [8, 15]
      turbulence:
        duration_s: 40
        condition: low
        w20_kts: [10, 35]
        severity: [2, 5]
  attack_a4:
    source: jsbsim
    aircraft: attack
    split: train
    description: A-4 takeoff, turn, go-around and turbulence
    seeds:
      train: [0, 1]
      validation: [2]
    manoeuvres:
      takeoff:
        duration_s: 35
        headwind_kts: [0, 15]
        vr_offset_kts: [-5, 5]
      turn:
        duration_s: 40
        condition: cruise
        entry_s: [2, 4]
        bank_deg: [40, 60]
        roll_rate_deg_s: 15.0
        hold_s: [10, 15]
      go_around:
        duration_s: 30
        start_agl_ft: 1000
        initiate_s: [3, 6]
        pitch_up_deg: [8, 12]
      turbulence:
        duration_s: 40
        condition: low
        w20_kts: [10, 35]
        severity: [2, 5]
  narrowbody_a320:
    source: jsbsim
    aircraft: narrowbody
    split: heldout
    description: A320 takeoff, turn, go-around, landing and turbulence (a held-out type)
    seeds: [0, 1]
    manoeuvres:
      takeoff:
        duration_s: 40
        headwind_kts: [0, 15]
        vr_offset_kts: [-5, 5]
      turn:
        duration_s: 45
        condition: cruise
        entry_s: [2, 6]
        bank_deg: [15, 30]
        roll_rate_deg_s: 5.0
        hold_s: [8, 20]
      go_around:
        duration_s: 40
        start_agl_ft: 1000
        initiate_s: [3, 8]
        pitch_up_deg: [8, 12]
      landing:
        duration_s: 40
        start_agl_ft: 250
        flare_agl_ft: [80, 100]
        flare_pitch_deg: [3, 5]
      turbulence:
        duration_s: 40
        condition: low
        w20_kts: [15, 35]
        severity: [3, 5]
  trainer_t6:
    source: jsbsim
    aircraft: trainer
    split: heldout
    description: T-6A takeoff, turn, go-around and turbulence (a held-out type and class)
    seeds: [0, 1]
    manoeuvres:
      takeoff:
        duration_s: 35
        headwind_kts: [0, 15]
        vr_offset_kts: [-5, 5]
      turn:
        duration_s: 40
        condition: cruise
        entry_s: [2, 5]
        bank_deg: [30, 45]
        roll_rate_deg_s: 10.0
        hold_s: [8, 15]
      go_around:
        duration_s: 35
        start_agl_ft: 800
        initiate_s: [3, 6]
        pitch_up_deg: [8, 12]
      turbulence:
        duration_s: 40
        condition: low
        w20_kts: [15, 30]
        severity: [3, 4]
