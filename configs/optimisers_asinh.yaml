# Optimiser study: PSO, GA, GSO and CMA-ES tune the asinh regulator of
# configs/asinh.yaml (first paper: fixed set-point q_d = (pi/4, pi/4, pi/4) rad, 5 s, Table 2's gains as
# the start, the paper's PSO box, objective l2, saturating candidates penalised), 10 seeds each, at an
# equal rollout budget: the paper's 25 candidates x 15 iterations, <= 400 rollouts per run (GA and GSO
# keep their 2 elites without rolling them out again and get the largest budget that fits: 393 and 386).
#
#   robotctl tune configs/optimisers_asinh.yaml      (or: robotctl tune optimisers_asinh)
#
# writes experiments/optimisers_asinh-study/<stamp>/: runs.csv, stats.csv, pairwise.csv, convergence.png,
# summary.json and every run's folder under runs/.
name: optimisers_asinh
description: pso / ga / gso / cmaes tuning the asinh gains, 10 seeds each, equal rollout budget
seed: 0
robot:
  model: reyes_3dof
sim:
  physics_dt: 0.0005   # s
  control_dt: 0.0025   # s, the paper's sampling period
task:
  kind: setpoint
  q0: 0
  q_d: pi/4
  duration: 5.0
controllers:
  - kind: asinh
    gains:
      kp: [37.6027, 62.8375, 5.4352]   # Nm, Table 2: the start of every run
      kv: [13.2, 11.5, 2.64]           # Nm
metrics:
  error_times: [0.6, 0.8, 2.6]
tune:
  method: [pso, ga, gso, cmaes]
  repeats: 10          # seeds derived from seed 0 (numpy SeedSequence), the same for every method
  population: 25       # the first paper's particles
  iterations: 15       # the first paper's iterations: <= 25 x 16 = 400 rollouts per run
  objective: l2
