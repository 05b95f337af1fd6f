# Robustness study: PD, asinh and atanh with Table 2's gains on the first paper's fixed
# set-point, when the measured positions carry Gaussian noise (after the encoders' quantisation; the
# velocity is still their backward difference, so the noise reaches the damping term amplified by
# sqrt(2) / 2.5 ms = 566 /s) and when every torque is applied one control period late. Six noise levels
# from none to 1e-3 rad (0.057 deg) x no delay or one tick x ten noise seeds: 120 samples, 360 runs of 5 s.
#   robotctl sweep configs/robustness_noise_delay.yaml
name: robustness_noise_delay
description: PD vs asinh vs atanh under encoder noise and a one-tick control delay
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
  - kind: asinh
    gains: {kp: [37.6027, 62.8375, 5.4352], kv: [13.2, 11.5, 2.64]}
  - kind: atanh
    gains: {kp: [40.0262, 67.5914, 3.7289], kv: [25.612, 29.84, 3.62]}
sweep:
  vary:
    sensors.noise_std: {values: [0.0, 0.00003, 0.0001, 0.0003, 0.0006, 0.001]}
    sim.delay_ticks: {values: [0, 1]}
    sensors.noise_seed: {values: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]}
