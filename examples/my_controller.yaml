# A controller from outside the package (examples/my_controller.py, named by file and class relative to
# this spec) beside the first paper's PD, on the first paper's set-point q_d = (pi/4, pi/4, pi/4) rad.
#   robotctl run examples/my_controller.yaml       robotctl check examples/my_controller.yaml
#   robotctl tune examples/my_controller.yaml      (the saturated PD's kp, kv and s, in [0.1 x, 10 x] of these)
#   robotctl sweep examples/my_controller.yaml     (payloads of 0 to 0.4 kg the compensation does not know)
name: my_controller
description: a saturated PD from examples/my_controller.py beside the first paper's PD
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
  - kind: my_controller.py:SaturatedPD
    label: saturated_pd
    gains:
      kp: [40.107, 50.0383, 5.093]   # Nm/rad: Table 2's PD near the set-point
      kv: [22.46, 31.5, 2.87]        # Nm s/rad
      s: [30.0, 60.0, 2.5]           # Nm: the spring's torque at most (elbow: 4 Nm limit less ~1.1 Nm of gravity)
metrics:
  error_times: [0.6, 0.8, 2.6]
tune:
  controller: saturated_pd
sweep:
  vary:
    robot.payload.mass: {values: [0.0, 0.2, 0.4]}
