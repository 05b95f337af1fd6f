"""Analysis of gains and runs: whether they can work before a run, whether they did after it.

- :mod:`~robotctl.analysis.check`: ``check(spec)``, every condition and bound of a spec (``robotctl check``);
- :mod:`~robotctl.analysis.conditions`: the conditions (eq. 15, first-tick torque and budget, sampling limits,
  PI-D Routh-Hurwitz), each with the numbers on both sides;
- :mod:`~robotctl.analysis.bounds`: the L2 index no arm can beat with given gains (the massless limit);
- :mod:`~robotctl.analysis.arm`: what the conditions read of an arm over a task (inertia, friction, gravity);
- :mod:`~robotctl.analysis.design`: gains designed from the model (``gains: auto``);
- :mod:`~robotctl.analysis.lyapunov`: V along a run, from MuJoCo's mass matrix;
- :mod:`~robotctl.analysis.verdicts`: settled, not_settled, oscillating, saturated, diverged, interrupted.

Importing this package loads nothing; each module imports what it needs.
"""
