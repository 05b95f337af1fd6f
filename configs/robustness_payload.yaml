# Robustness study: PD, asinh and atanh with Table 2's gains on the first paper's fixed
# set-point, carrying a payload of 0 to 0.5 kg at the end-effector that the gravity compensation does
# not know about (it keeps the nominal arm's g(q)), under 20 random draws of the joints' viscous and
# dry friction (each joint's factor uniform in [0.5, 1.5]) per payload: 21 x 20 = 420 samples, 1260 runs.
# The elbow's 4 Nm hold about 0.58 kg at full reach, so the heaviest payloads leave little torque to steer.
#   robotctl sweep configs/robustness_payload.yaml
name: robustness_payload
description: PD vs asinh vs atanh with an unknown payload at the end-effector and random joint friction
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
sweep:
  count: 20
  batch: 53   # 420 samples in 8 units (7 x 53 + 49): an even split over 2 or 4 workers (64 gives 7, one core idle at the end)
  vary:
    robot.payload.mass: {linspace: [0.0, 0.5, 21]}
    robot.scale.damping: {uniform: [[0.5, 0.5, 0.5], [1.5, 1.5, 1.5]]}
    robot.scale.frictionloss: {uniform: [[0.5, 0.5, 0.5], [1.5, 1.5, 1.5]]}
