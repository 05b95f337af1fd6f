"""``robotctl tune`` as one call: one tuning, or an optimiser study, by the command's rule and with its defaults.

:func:`tune` is what ``robotctl.tune(...)`` calls (the :mod:`robotctl.tune` package is callable):
its keywords are the command's options and take the command's defaults; several methods (a list,
or a comma list as ``--method pso,ga``) or ``repeats`` make a study
(:func:`~robotctl.tune.study.wants_study`), whose result is a
:class:`~robotctl.tune.study.StudyResult`; else one tuning, a :class:`~robotctl.tune.TuneResult`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from robotctl.build import load
from robotctl.errors import SpecError
from robotctl.spec import Spec
from robotctl.tune.driver import DEFAULT_SPEC
from robotctl.tune.driver import tune as tune_once
from robotctl.tune.result import TuneResult
from robotctl.tune.study import StudyResult, plan_study, run_study, wants_study


def method_names(method: str | Sequence[str] | None) -> list[str] | None:
    """``method`` as a list of names: a comma list (``"pso,ga"``) split, a sequence as it is, None as None."""
    if method is None:
        return None
    names = [m.strip() for m in method.split(",")] if isinstance(method, str) else [str(m) for m in method]
    return [m for m in names if m]


def tune(
    spec: Spec | str | Path | None = None,
    *,
    method: str | Sequence[str] | None = None,
    repeats: int | None = None,
    iterations: int | None = None,
    population: int | None = None,
    seed: int | None = None,
    workers: int | None = None,
    backend: str = "local",
    address: str | None = None,
    controller: str | None = None,
    out: str | Path | None = None,
    force: bool = False,
    resume: str | Path | None = None,
    write: bool = True,
    progress: Callable[..., None] | None = None,
    stop: Callable[[], bool] | None = None,
    handle_sigint: bool = True,
    on_interrupt: Callable[[], None] | None = None,
) -> TuneResult | StudyResult:
    """What ``robotctl tune [SPEC]`` does: tune one controller's gains and write the run folder, or (several
    methods, or ``repeats``) run an optimiser study and write the study folder.

    ``spec``: a Spec, a YAML path or a built-in experiment's name (None: ``configs/asinh.yaml``).
    Arguments left None come from the spec's ``tune:`` section, then the defaults (pso, 25
    candidates, 15 iterations, the spec's seed, 10 repeats in a study). ``resume``: a study folder
    of the same plan (:func:`~robotctl.tune.study.run_study`). ``progress`` is the one tuning's
    (:func:`robotctl.tune.driver.tune`) or the study's (:data:`~robotctl.tune.study.StudyProgress`).
    """
    loaded = load(DEFAULT_SPEC if spec is None else spec)
    methods = method_names(method)
    interrupts = dict(stop=stop, handle_sigint=handle_sigint, on_interrupt=on_interrupt)
    if wants_study(loaded, methods=methods, repeats=repeats):
        sp = plan_study(loaded, methods=methods, repeats=repeats, iterations=iterations, population=population,
                        seed=seed, backend=backend, controller=controller)  # fmt: skip
        return run_study(sp, workers=workers, address=address, out=out, force=force, resume=resume, write=write,
                         progress=progress, **interrupts)  # fmt: skip
    if resume is not None:
        raise SpecError("resume: only a study resumes (several methods or repeats); one tuning runs again")
    args: dict[str, Any] = dict(iterations=iterations, population=population, seed=seed, workers=workers,
                                backend=backend, address=address, controller=controller)  # fmt: skip
    return tune_once(loaded, method=None if methods is None else methods[0], out=out, force=force, write=write,
                     progress=progress, **args, **interrupts)  # fmt: skip
