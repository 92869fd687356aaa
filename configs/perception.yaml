# Human vestibular perception models (docs/physics.md §6).
name: vestibular-reid-nahon
description: Semicircular canals and otoliths, with perception thresholds
canals:
  # w_hat / w = tau_a tau_L s^2 / ((1 + tau_a s)(1 + tau_L s)(1 + tau_S s))
  # Source: Reid & Nahon (1985), UTIAS Report 296; Telban & Cardullo (2005), NASA CR-2005-213747.
  source: Reid & Nahon 1985; Telban & Cardullo 2005
  tau_l_s: [6.1, 5.3, 10.2]        # roll, pitch, yaw
  tau_s_s: 0.1
  tau_a_s: 30.0                    # adaptation
  threshold_deg_s: [3.0, 3.6, 2.6] # roll, pitch, yaw
otoliths:
  # f_hat / f = K (1 + tau_a s) / ((1 + tau_L s)(1 + tau_S s))
  # Source: Young & Meiry (1968); parameters as used by Reid & Nahon (1985).
  source: Young & Meiry 1968; Reid & Nahon 1985
  gain: 0.4
  tau_a_s: 13.2
  tau_l_s: 5.33
  tau_s_s: 0.66
  threshold_m_s2: [0.17, 0.17, 0.28] # x, y, z
