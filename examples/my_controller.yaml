# A starter study: your own control law (my_controller.py, beside this file) against the first paper's PD, on
# the first paper's arm and set-point q_d = (pi/4, pi/4, pi/4) rad. Every key is in the spec reference
# (docs/reference/spec.md); a mistake is reported with its field, every mistake at once. Try, from this folder:
#   robotctl check my_controller.yaml    the stability conditions the gains meet on this arm, nothing simulated
#   robotctl run my_controller.yaml      both controllers, one table, a run folder under experiments/
#   robotctl tune my_controller.yaml     the saturated PD's kp, kv and s by PSO (in [0.1 x, 10 x] of these)
#   robotctl sweep my_controller.yaml    payloads of 0 to 0.4 kg that the gravity compensation does not know
name: my_controller                  # names the run folders: experiments/my_controller/<stamp>/
description: a saturated PD from my_controller.py beside the first paper's PD
seed: 0                              # every random choice of the run flows from it
robot:
  model: reyes_3dof                  # a built-in arm (robotctl list), or the path of an MJCF file
sim:
  physics_dt: 0.0005                 # s, MuJoCo's step
  control_dt: 0.0025                 # s, the controller's period: a whole number of physics steps
task:
  kind: setpoint                     # or random_setpoints, trajectory, ik_waypoints (docs/guide/tasks.md)
  q0: 0                              # rad; one number is every joint's
  q_d: pi/4                          # numbers may be written as arithmetic on pi
  duration: 5.0                      # s
controllers:
  - kind: pd                         # a built-in law: tau = Kp q~ - Kv qdot + g(q)
    gains: {kp: [40.107, 50.0383, 5.093], kv: [22.46, 31.5, 2.87]}   # the first paper's Table 2, per joint
  - kind: my_controller.py:SaturatedPD   # a class in a file, relative to this spec
    label: saturated_pd              # its name in tables and plots
    gains:
      kp: [40.107, 50.0383, 5.093]   # Nm/rad: Table 2's PD near the set-point
      kv: [22.46, 31.5, 2.87]        # Nm s/rad
      s: [30.0, 60.0, 2.5]           # Nm: the spring's torque at most (elbow: 4 Nm limit less ~1.1 Nm of gravity)
metrics:
  error_times: [0.6, 0.8, 2.6]       # s: ||q~|| at these times as extra columns
tune:
  controller: saturated_pd           # which controller robotctl tune searches
sweep:
  vary:
    robot.payload.mass: {values: [0.0, 0.2, 0.4]}   # kg at the end effector, one sample per value
