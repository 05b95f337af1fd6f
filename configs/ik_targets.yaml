# Second paper (Soleimani Amiri & Ramli 2021), section 5: the end-effector visits the nine target points of
# Table 5 (configs/table5_targets.yaml, world frame, m). Each point is solved by GSO IK (eq. 17, set 3 of
# Table 3: population 40, GA 300 generations then PSO 300 iterations, crossover 0.7, mutation 0.3) with the
# wrist joint 5 held at 1.57 rad (eq. 25), then tracked by per-joint PID (eq. 40) with the GSO column of
# Table 6 (the gains of configs/pid_arm5.yaml; joint 5 repeats joint 4's, an assumption), each held 3 s.
# The metrics add the per-joint mean absolute error (Table 7's measure, rad) and the end-effector's distance
# from each target at the end of its hold. The paper's own joint angles for Table 5 are not used: they do not
# match its coordinates (mjcf/amiri_5dof/README.md).
name: ik_targets
description: 5-DOF arm visits the nine Table 5 points, GSO IK, PID with Table 6 GSO gains
seed: 0
robot:
  model: amiri_5dof
sim:
  physics_dt: 0.0005
  control_dt: 0.0025
task:
  kind: ik_waypoints
  q0: [0, 0, 0, 0, 1.57]
  targets: table5_targets.yaml
  hold: 3.0
  transition: 0.0            # s; 0 = step to each IK solution, as in the paper's Figure 8
  ik:
    method: gso
    tol: 1.0e-9
    fix: {joint5: 1.57}
controllers:
  - kind: pid
    label: pid_gso
    gains:
      kp: [36.2147, 39.5278, 83.4758, 68.0942, 68.0942]      # Nm/rad
      ki: [295.5165, 242.1184, 175.8795, 183.7764, 183.7764] # Nm/(rad s)
      kd: [0.2556, 8.4769, 3.3379, 4.1200, 4.1200]           # Nm s/rad
    gravity_compensation: false
  # Not from the paper: a PD with gravity compensation that holds this model, for comparison with Table 6's
  # PID (whose joint-1 PI loop is unstable on the arm's real yaw inertia; see docs/results.md).
  - kind: pd
    label: pd_gravity
    gains:
      kp: [150, 200, 80, 30, 5]      # Nm/rad
      kv: [8, 10, 4, 1.5, 0.3]       # Nm s/rad
    gravity_compensation: true
