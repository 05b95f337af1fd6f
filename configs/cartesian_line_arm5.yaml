# Task space with the orientation held, on the second paper's 5-DOF arm (amiri_5dof): the end effector goes up a
# vertical 15 cm line, from (0.30, 0, 0.18) to (0.30, 0, 0.33) m, and back down (two traversals at a peak speed
# of 0.1 m/s, trapezoidal profile at 0.5 m/s^2, each followed by 0.5 s at rest), keeping the orientation it has
# at q0. Five joints cannot hold any orientation on any path; on a line in a vertical plane through the base axis
# they can: the base keeps its yaw, the three pitch joints hold the tool's pitch and place the tip, the wrist
# roll (held at 1.57 rad by IK) keeps the roll. Every sample is reached without a collision, every joint at
# least 0.23 rad inside its limits. A line farther out, or not through the base axis, is not: the conversion
# then marks the samples it cannot reach. osc's task has six rows on five joints: J M^-1 J^T loses a rank and
# its inverse is a pseudo-inverse. Gains as in configs/cartesian_circle_arm5.yaml; the wrist pitch, holding the
# tool's pitch, needs up to 1.83 of its 2 Nm.
#   robotctl run configs/cartesian_line_arm5.yaml
name: cartesian_line_arm5
description: a vertical line there and back with the orientation held, PD and computed torque through IK vs OSC, amiri_5dof
seed: 0
robot:
  model: amiri_5dof
sim:
  physics_dt: 0.0005
  control_dt: 0.0025
task:
  kind: cartesian
  q0: [0, 0.8, -1.2, -0.5, 1.57]                                         # rad: elbow up
  path:
    line: {start: [0.30, 0.0, 0.18], end: [0.30, 0.0, 0.33]}             # m, world frame
  orientation: held                                                      # the end effector's at q0
  timing: {profile: trapezoidal, speed: 0.1, accel: 0.5}                 # m/s, m/s^2
  repeat: 2                                                              # up and back down
  hold: 0.5                                                              # s at rest after each traversal
controllers:
  - kind: pd
    gains: {kp: [40, 40, 20, 10, 2], kv: [2, 2, 1, 0.5, 0.1]}            # Nm/rad, Nm s/rad
  - kind: computed_torque
    gains: {kp: 10000, kv: 200}                                          # 1/s^2, 1/s
  - kind: osc
    gains: {kp: 10000, ko: 10000, zeta: 1.0, kn: [1, 1, 1, 1, 0.1]}      # 1/s^2, 1/s^2, 1, Nm/rad
