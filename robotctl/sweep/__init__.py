"""Studies over many variations of one experiment: ``robotctl sweep``.

A spec's ``sweep:`` section (:class:`robotctl.spec.SweepSpec`) names spec fields and how they vary;
every sample (a combination of grid values, with random draws) runs every controller of the spec.

- :mod:`~robotctl.sweep.paths`: field paths of a spec (``robot.payload.mass``, ``controllers.asinh.gains.kp``);
- :mod:`~robotctl.sweep.plan`: the samples, their specs and the units of work, checked before anything runs;
- :mod:`~robotctl.sweep.execute`: one unit as one batch of the engine per controller, and its rows;
- :mod:`~robotctl.sweep.store`: the sweep folder on disk, unit by unit (resumable);
- :mod:`~robotctl.sweep.summary`, :mod:`~robotctl.sweep.figures`, :mod:`~robotctl.sweep.report`: what a person reads;
- :mod:`~robotctl.sweep.driver`: :func:`sweep`, all of it: the units run on the execution layer
  (:mod:`robotctl.execution`: worker processes, Ray).

The package itself is callable: ``robotctl.sweep(spec, ...)`` is :func:`robotctl.sweep.sweep`,
``robotctl sweep`` as one call.
"""

from __future__ import annotations

from typing import Any

from robotctl.callables import make_callable

__all__ = ["SweepResult", "plan_sweep", "sweep"]


def __getattr__(name: str) -> Any:
    if name in ("sweep", "SweepResult"):
        from robotctl.sweep import driver

        return getattr(driver, name)
    if name == "plan_sweep":
        from robotctl.sweep.plan import plan_sweep

        return plan_sweep
    raise AttributeError(f"module 'robotctl.sweep' has no attribute {name!r}")


make_callable(__name__, "robotctl.sweep.driver:sweep")  # robotctl.sweep(...) is the command's call
