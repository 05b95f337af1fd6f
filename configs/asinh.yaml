# First paper (Reyes-Cortes & Al-Hadithi 2020), section 6.3: the asinh regulator (eq. 16c) with
# Table 2's gains, from q(0) = 0 to the fixed set-point q_d = (pi/4, pi/4, pi/4) rad, 5 s.
name: asinh
description: asinh regulator with gravity compensation, fixed set-point, Table 2 gains
seed: 0
robot:
  model: reyes_3dof
sim:
  physics_dt: 0.0005   # s
  control_dt: 0.0025   # s, the paper's sampling period
task:
  kind: setpoint
  q0: 0
  q_d: pi/4
  duration: 5.0
controllers:
  - kind: asinh
    gains:
      kp: [37.6027, 62.8375, 5.4352]   # Nm
      kv: [13.2, 11.5, 2.64]           # Nm
metrics:
  error_times: [0.6, 0.8, 2.6]         # the paper quotes ||q~|| at these times
