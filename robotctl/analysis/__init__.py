"""Analysis of gains and runs: what a controller will do before a run, what it did after it.

- :mod:`~robotctl.analysis.check`: ``check(spec)``, every prediction and condition of a spec (``robotctl check``);
- :mod:`~robotctl.analysis.prediction`: unstable / will not settle / can settle, from the pieces below;
- :mod:`~robotctl.analysis.loop`: the sampled loop the engine runs, linearised at a pose (``mjd_transitionFD``), its
  tick map and modes;
- :mod:`~robotctl.analysis.law`: a control law linearised through its own code, its memory realised;
- :mod:`~robotctl.analysis.friction`: where dry friction lets a joint rest, and how MuJoCo's soft friction creeps;
- :mod:`~robotctl.analysis.response`: the modelled run of a set-point segment (clipping, dry friction);
- :mod:`~robotctl.analysis.conditions`: the conditions with the numbers on both sides (prediction, information,
  continuous-arm explanations);
- :mod:`~robotctl.analysis.massless`: the massless L2 figure of each joint alone;
- :mod:`~robotctl.analysis.arm`: what the conditions read of an arm over a task (inertia, friction, gravity);
- :mod:`~robotctl.analysis.design`: gains designed from the model (``gains: auto``);
- :mod:`~robotctl.analysis.lyapunov`: V along a run, from MuJoCo's mass matrix;
- :mod:`~robotctl.analysis.verdicts`: the verdicts over a segment's final window.

Importing this package loads nothing; each module imports what it needs.
"""
