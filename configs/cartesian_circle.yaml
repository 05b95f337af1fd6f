# Task space on the 6-DOF test arm (mjcf/servo_arm_6dof, its position servos converted to torque motors): the
# end effector draws a circle of 10 cm radius at a peak speed of 0.1 m/s (trapezoidal speed profile, 0.5 m/s^2:
# one lap of 6.4832 s, then 0.5 s at rest), its orientation free. The circle is horizontal, 0.30 m above the
# floor and centred 0.45 m in front of the base axis, so it stays between 0.35 and 0.55 m from the axis, inside
# the 0.63 m reach with the elbow bent and the wrist well above the base plate: converted sample by sample from
# the `home` keyframe, every sample is reached without a collision and every joint stays at least 0.5 rad inside
# its limits (the elbow is the closest, at -2.10 of -2.6 rad). Three laws on the same path:
# - pd (through IK): the first paper's regulator with gravity compensation on the joint reference of the
#   conversion; it sees only the position error, so it trails the path;
# - computed_torque (through IK): per unit inertia, Kp = 1600 1/s^2, Kv = 80 1/s (each joint critically damped
#   at 40 rad/s; Kp dt^2 = 0.01 and Kv dt = 0.2, far inside the sampled-data limits 4 and 2), with the
#   conversion's qdot_ref and qddot_ref;
# - osc: operational-space control on the task-space context, Kp = 1600 1/s^2 on the position (the orientation
#   is free: ko is unused), damping ratio 1, and a posture spring of 10 Nm/rad per joint toward the start pose
#   in the null space (three joints more than the three position rows).
# Each needs at most 14 Nm (the shoulder, holding the arm up) of its 80 Nm.
#   robotctl run configs/cartesian_circle.yaml      (or: robotctl run cartesian_circle)
name: cartesian_circle
description: PD and computed torque through IK vs operational-space control on a 10 cm circle, servo_arm_6dof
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
    circle: {centre: [0.45, 0.0, 0.30], radius: 0.10, normal: [0, 0, 1]}   # m, world frame
  orientation: free
  timing: {profile: trapezoidal, speed: 0.1, accel: 0.5}                  # m/s, m/s^2
  hold: 0.5                                                               # s at rest after the lap
controllers:
  - kind: pd
    gains: {kp: [200, 300, 150, 20, 20, 20], kv: [20, 30, 15, 1, 1, 1]}   # Nm/rad, Nm s/rad
  - kind: computed_torque
    gains: {kp: 1600, kv: 80}                                             # 1/s^2, 1/s
  - kind: osc
    gains: {kp: 1600, ko: 1600, zeta: 1.0, kn: 10}                        # 1/s^2, 1/s^2, 1, Nm/rad
