"""Gains by PSO / GA / GSO / CMA-ES under torque limits: batched rollouts -> fitness -> a tuned spec.

``tune(spec, method="pso")`` tunes one controller of a spec (its first, or ``controller=LABEL``)
on the spec's own robot, task, timing and sensors, and writes a run folder. The package itself is
callable: ``robotctl.tune(spec, ...)`` is ``robotctl tune`` as one call
(:func:`robotctl.tune.command.tune`: one tuning, or a study). Modules:

- :mod:`~robotctl.tune.problem`: the search space and box, rollouts -> penalised fitness, and the rollouts
  of a batch of candidates on the execution layer (:mod:`robotctl.execution`: ``local`` processes, ``ray``);
- :mod:`~robotctl.tune.objectives`: what is minimised (``l2``, ``paper``, ``abs_error``), by name;
- :mod:`~robotctl.tune.driver`: the checks, the optimiser run, Ctrl-C, the result;
- :mod:`~robotctl.tune.output`: the tuned spec and the run folder;
- :mod:`~robotctl.tune.study`: optimiser studies, several methods over repeated seeds at an equal
  rollout budget, and their statistics (``plan_study``, ``run_study``);
- :mod:`~robotctl.tune.command`: the command's rule, one tuning or a study, as one call.

Every rollout is bit-identical to ``robotctl run`` of the same gains; the same seed gives the same
result on either backend and any number of workers.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

from robotctl.callables import make_callable

_EXPORTS = {
    "DEFAULT_ITERATIONS": "driver",
    "DEFAULT_POPULATION": "driver",
    "DEFAULT_SPEC": "driver",
    "OBJECTIVES": "objectives",
    "PAPER_BOX": "problem",
    "Scores": "problem",
    "StudyPlan": "study",
    "StudyResult": "study",
    "TunePlan": "driver",
    "TuneProblem": "problem",
    "TuneResult": "result",
    "make_problem": "problem",
    "plan": "driver",
    "plan_study": "study",
    "run_study": "study",
    "tune": "driver",
    "tune_dir": "output",
    "tuned_spec_of": "output",
    "write_tune_dir": "output",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    """Names resolve on first use, so ``import robotctl.tune`` costs nothing until one is needed."""
    if name not in _EXPORTS:
        raise AttributeError(f"module 'robotctl.tune' has no attribute {name!r}")
    return getattr(import_module(f"robotctl.tune.{_EXPORTS[name]}"), name)


make_callable(__name__, "robotctl.tune.command:tune")  # robotctl.tune(...) is the command's call
