# Task space with the orientation held, on the 6-DOF test arm (mjcf/servo_arm_6dof, servos converted to torque
# motors): the end effector goes along a 31.6 cm line, from (0.45, -0.15, 0.25) to (0.45, 0.15, 0.35) m and
# back (two traversals at a peak speed of 0.1 m/s, trapezoidal profile at 0.5 m/s^2, each followed by 0.5 s at
# rest), keeping the orientation it has at `home`. Six joints for six task rows: the conversion has one solution
# near the last, and every sample is reached without a collision. The line crosses the space in front of the arm
# diagonally (the base turns, the shoulder and the elbow lift it 10 cm), every joint at least 0.9 rad inside its
# limits; each law needs at most 12.3 Nm (the shoulder) of its 80 Nm. Gains as in configs/cartesian_circle.yaml;
# osc has no null space here.
#   robotctl run configs/cartesian_line.yaml
name: cartesian_line
description: a line there and back with the orientation held, PD and computed torque through IK vs OSC, servo_arm_6dof
seed: 0
robot:
  model: ../mjcf/servo_arm_6dof/scene.xml
  actuators: torque
sim:
  physics_dt: 0.0005
  control_dt: 0.0025
task:
  kind: cartesian
  q0: home
  path:
    line: {start: [0.45, -0.15, 0.25], end: [0.45, 0.15, 0.35]}          # m, world frame
  orientation: held                                                      # the end effector's at q0
  timing: {profile: trapezoidal, speed: 0.1, accel: 0.5}                 # m/s, m/s^2
  repeat: 2                                                              # there and back
  hold: 0.5                                                              # s at rest after each traversal
controllers:
  - kind: pd
    gains: {kp: [200, 300, 150, 20, 20, 20], kv: [20, 30, 15, 1, 1, 1]}  # Nm/rad, Nm s/rad
  - kind: computed_torque
    gains: {kp: 1600, kv: 80}                                            # 1/s^2, 1/s
  - kind: osc
    gains: {kp: 1600, ko: 1600, zeta: 1.0, kn: 10}                       # 1/s^2, 1/s^2, 1, Nm/rad
