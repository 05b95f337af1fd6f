# Second paper (Soleimani Amiri & Ramli 2021): the 5-DOF arm under per-joint PID (eq. 40) with the
# GSO column of Table 6. Table 6 has no joint 5 (the wrist is fixed at 1.57 rad in the paper): its
# gains here repeat joint 4's (an assumption). The set-point is a reachable pose within the joint
# limits (eq. 21-24); no gravity compensation, as in the paper.
name: pid_arm5
description: 5-DOF arm, per-joint PID with Table 6 GSO gains, one set-point
seed: 0
robot:
  model: amiri_5dof
sim:
  physics_dt: 0.0005
  control_dt: 0.0025
task:
  kind: setpoint
  q0: 0
  q_d: [0.6, 0.9, -0.7, 0.5, 1.57]
  duration: 5.0
controllers:
  - kind: pid
    gains:
      kp: [36.2147, 39.5278, 83.4758, 68.0942, 68.0942]      # Nm/rad
      ki: [295.5165, 242.1184, 175.8795, 183.7764, 183.7764] # Nm/(rad s)
      kd: [0.2556, 8.4769, 3.3379, 4.1200, 4.1200]           # Nm s/rad
    gravity_compensation: false
metrics:
  error_times: [0.5, 1.0]
