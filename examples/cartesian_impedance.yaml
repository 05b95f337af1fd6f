# A task-space law from outside the package (examples/cartesian_impedance.py, named by file and class relative to
# this spec) beside the built-in operational-space control, on the second paper's 5-DOF arm drawing a circle of
# 10 cm radius at 0.1 m/s (the task of configs/cartesian_circle_arm5.yaml). The impedance law has no model of the
# arm's inertia: a spring of 2000 N/m pulls the end effector along the path, a damper of 40 N s/m steadies it.
#   robotctl run examples/cartesian_impedance.yaml       robotctl check examples/cartesian_impedance.yaml
#   robotctl tune examples/cartesian_impedance.yaml      (k, d and dn by PSO, the task-space position error)
#   robotctl sweep examples/cartesian_impedance.yaml     (payloads of 0 to 0.2 kg the compensation does not know)
name: cartesian_impedance
description: a Cartesian impedance law from examples/cartesian_impedance.py beside osc, on a 10 cm circle
seed: 0
robot:
  model: amiri_5dof
sim:
  physics_dt: 0.0005
  control_dt: 0.0025
task:
  kind: cartesian
  q0: [0, 0.8, -1.2, -0.5, 1.57]                                          # rad: elbow up
  path:
    circle: {centre: [0.30, 0.0, 0.30], radius: 0.10, normal: [0, 0, 1]}  # m, world frame
  timing: {profile: trapezoidal, speed: 0.1, accel: 0.5}                 # m/s, m/s^2
controllers:
  - kind: osc
    gains: {kp: 10000, ko: 10000, zeta: 1.0, kn: [1, 1, 1, 1, 0.1]}      # 1/s^2, 1/s^2, 1, Nm/rad
  - kind: cartesian_impedance.py:CartesianImpedance
    label: impedance
    gains:
      k: 2000                      # N/m
      d: 40                        # N s/m
      kr: 1                        # Nm/rad (the orientation is free here: unused)
      dr: 0.1                      # Nm s/rad
      dn: [0.05, 0.05, 0.05, 0.05, 0.01]   # Nm s/rad per joint: settles what the position does not see
tune:
  controller: impedance
  objective: position              # the end effector's RMS distance from its reference
  bounds: {k: [[200], [20000]], d: [[4], [400]]}
sweep:
  vary:
    robot.payload.mass: {values: [0.0, 0.1, 0.2]}
