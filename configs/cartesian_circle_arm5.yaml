# Task space on the second paper's 5-DOF arm (amiri_5dof): the end effector draws a circle of 10 cm radius at a
# peak speed of 0.1 m/s (trapezoidal speed profile, 0.5 m/s^2: one lap of 6.4832 s, then 0.5 s at rest), its
# orientation free (five joints cannot hold a position and an orientation in general). The circle is horizontal
# at the shoulder's height (z = 0.30 m, the top of the column) and centred 0.30 m in front of the base axis, so it
# stays between 0.20 and 0.40 m from the axis, inside the 0.52 m reach with the elbow up. The conversion starts
# from an elbow-up pose, q0 = (0, 0.8, -1.2, -0.5, 1.57) rad, not from `home`, which is the arm stretched out to
# the edge of its reach (from there the shoulder ends at its lower limit); every sample is then reached without a
# collision and every joint stays at least 0.57 rad inside its limits. The wrist roll, joint 5, does not move the
# tip: IK holds it at 1.57 rad (the paper's eq. 25). Three laws on the same path:
# - pd (through IK): gravity-compensated PD on the joint reference of the conversion; it trails the path;
# - computed_torque (through IK): per unit inertia, Kp = 10000 1/s^2, Kv = 200 1/s (critically damped at
#   100 rad/s; Kp dt^2 = 0.0625 and Kv dt = 0.5, inside the sampled-data limits 4 and 2). The gains are that stiff
#   because the arm's viscous friction (0.72 to 1.88 Nm s/rad) is large against its link inertias and the bias
#   forces b(q, qdot) leave it out: at 1600 and 80 the end effector is 5 mm off the circle;
# - osc: Kp = 10000 1/s^2 on the position, damping ratio 1, posture springs of 1 Nm/rad (0.1 on the light
#   wrist roll) toward the start pose in the null space (two joints more than the three position rows).
# Each needs at most 5 Nm (the shoulder) of its 15 Nm, and 1.15 of 2 Nm at the wrist pitch.
#   robotctl run configs/cartesian_circle_arm5.yaml
name: cartesian_circle_arm5
description: PD and computed torque through IK vs operational-space control on a 10 cm circle, amiri_5dof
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
  orientation: free
  timing: {profile: trapezoidal, speed: 0.1, accel: 0.5}                 # m/s, m/s^2
  hold: 0.5                                                              # s at rest after the lap
controllers:
  - kind: pd
    gains: {kp: [40, 40, 20, 10, 2], kv: [2, 2, 1, 0.5, 0.1]}            # Nm/rad, Nm s/rad
  - kind: computed_torque
    gains: {kp: 10000, kv: 200}                                          # 1/s^2, 1/s
  - kind: osc
    gains: {kp: 10000, ko: 10000, zeta: 1.0, kn: [1, 1, 1, 1, 0.1]}      # 1/s^2, 1/s^2, 1, Nm/rad
