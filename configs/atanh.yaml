# First paper (Reyes-Cortes & Al-Hadithi 2020), section 6.4: the atanh regulator (eq. 16b) with
# Table 2's gains, from q(0) = 0 to the fixed set-point q_d = (pi/4, pi/4, pi/4) rad, 5 s.
name: atanh
description: atanh regulator with gravity compensation, fixed set-point, Table 2 gains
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
  - kind: atanh
    gains:
      kp: [40.0262, 67.5914, 3.7289]   # Nm
      kv: [25.612, 29.84, 3.62]       # Nm
metrics:
  error_times: [0.6, 0.8, 2.6]         # the paper quotes ||q~|| at these times
