# Trajectory tracking on the first paper's arm: every joint follows a sinusoid
# q_i(t) = offset_i + A_i sin(2 pi f_i t - pi/2), i.e. offset_i - A_i cos(2 pi f_i t), which starts at rest at
# offset - A (where the arm starts), for 10 s (five periods of 0.5 Hz). Four laws on the same reference:
# the first paper's PD and asinh with Table 2's gains (regulators: they see only q~ and qdot), PD+ (Table 2's
# PD gains plus MuJoCo's feedforward M(q) qddot_ref + b(q, qdot)) and computed torque (per unit inertia:
# Kp = 400 1/s^2, Kv = 40 1/s, each joint's error critically damped at 20 rad/s). Following the reference
# exactly takes at most 5.6 / 9.4 / 1.4 Nm at the base / shoulder / elbow (MuJoCo's inverse dynamics along
# it, friction included), within the limits 60 / 100 / 4 Nm.
#   robotctl run configs/tracking_sine.yaml      (or: robotctl run tracking_sine)
name: tracking_sine
description: PD vs asinh vs PD+ vs computed torque tracking joint sinusoids on reyes_3dof
seed: 0
robot:
  model: reyes_3dof
sim:
  physics_dt: 0.0005
  control_dt: 0.0025
task:
  kind: trajectory
  sine:
    amplitude: [pi/4, pi/6, pi/6]   # rad
    frequency: 0.5                  # Hz
    phase: -pi/2                    # rad: start at rest at offset - amplitude
    offset: [0, pi/4, pi/4]         # rad
  duration: 10.0
controllers:
  - kind: pd
    gains: {kp: [40.107, 50.0383, 5.093], kv: [22.46, 31.5, 2.87]}
  - kind: asinh
    gains: {kp: [37.6027, 62.8375, 5.4352], kv: [13.2, 11.5, 2.64]}
  - kind: pd_plus
    gains: {kp: [40.107, 50.0383, 5.093], kv: [22.46, 31.5, 2.87]}
  - kind: computed_torque
    gains: {kp: 400, kv: 40}       # 1/s^2, 1/s
