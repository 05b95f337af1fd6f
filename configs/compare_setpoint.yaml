# First paper, sections 6.2-6.5: PD, asinh and atanh (eq. 16a-c) with Table 2's gains on the same
# fixed set-point q_d = (pi/4, pi/4, pi/4) rad from q(0) = 0, 5 s; compared by the L2 index (eq. 19).
name: compare_setpoint
description: PD vs asinh vs atanh on the fixed set-point, Table 2 gains
seed: 0
robot:
  model: reyes_3dof
sim:
  physics_dt: 0.0005
  control_dt: 0.0025
task:
  kind: setpoint
  q0: 0
  q_d: pi/4
  duration: 5.0
controllers:
  - kind: pd
    gains: {kp: [40.107, 50.0383, 5.093], kv: [22.46, 31.5, 2.87]}
  - kind: asinh
    gains: {kp: [37.6027, 62.8375, 5.4352], kv: [13.2, 11.5, 2.64]}
  - kind: atanh
    gains: {kp: [40.0262, 67.5914, 3.7289], kv: [25.612, 29.84, 3.62]}
metrics:
  error_times: [0.6, 0.8, 2.6]
