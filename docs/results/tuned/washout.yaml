# CMA-ES static tuning (pkg:tune/spms.yaml), training score -0.460432
name: tuned-static
description: CMA-ES static tuning (pkg:tune/spms.yaml), training score
  -0.460432
translational:
  x:
    gain: 0.9333614356457796
    omega: 1.2919998258513083
    zeta: 0.7
    kp: 0.1
  y:
    gain: 0.2331497037977156
    omega: 3.978656479010357
    zeta: 0.7
    kp: 0.1
  z:
    gain: 0.12815333584975092
    omega: 3.7920717035289373
    zeta: 0.7
    kp: 0.1
rotational:
  roll:
    gain: 0.18250864418597296
    omega: 0.7371108402873418
    kp: 0.1
  pitch:
    gain: 0.10860984532430662
    omega: 0.3402731989506652
    kp: 0.1
  yaw:
    gain: 0.43817861807985875
    omega: 0.12839246714222902
    kp: 0.1
tilt:
  gain: 0.8861148712636682
  omega: 3.0647112475265317
  zeta: 1.0
  rate_limit_deg_s: 5.751562329112062
