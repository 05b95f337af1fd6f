# First paper, section 6.5: 20 random set-points q_di = (pi/4) * U(0, 1), a new one every 5 s for
# 100 s, with Table 2's gains; reported as the average over set-points of the final error norm and
# of the L2 index.
name: random_setpoints
description: PD vs asinh vs atanh on 20 random set-points of 5 s, Table 2 gains
seed: 0
robot:
  model: reyes_3dof
sim:
  physics_dt: 0.0005
  control_dt: 0.0025
task:
  kind: random_setpoints
  q0: 0
  count: 20
  hold: 5.0
  low: 0
  high: pi/4
controllers:
  - kind: pd
    gains: {kp: [40.107, 50.0383, 5.093], kv: [22.46, 31.5, 2.87]}
  - kind: asinh
    gains: {kp: [37.6027, 62.8375, 5.4352], kv: [13.2, 11.5, 2.64]}
  - kind: atanh
    gains: {kp: [40.0262, 67.5914, 3.7289], kv: [25.612, 29.84, 3.62]}
