"""What a tuning leaves on disk: the tuned spec, the history, the convergence plot and the summary.

The run folder (``experiments/<name>-tune-<method>/<stamp>/`` or ``--out``) holds:

- ``tuned.yaml``: the input spec with the best gains, named ``<name>-tuned``, its file paths made
  absolute so that it runs from anywhere; everything else is kept as given, the ``tune:`` section
  included (so tuning it again searches the same way); its first comment lines say how it was
  tuned and, when the best gains still saturate or did not run to the end, warn so
  (:attr:`~robotctl.tune.TuneResult.warnings`, also in ``summary.json``);
- ``history.csv``, one row per iteration (0 = the initial population): ``iteration``, ``phase``;
  ``best`` (penalised fitness of the best candidate so far), ``mean`` and ``worst`` (of the
  iteration's population, finite values only); ``rollouts`` (so far), ``elapsed_s`` (wall time, s);
  the best gains ``<gain>.<joint>``; ``best_objective`` (the best candidate's objective, unpenalised,
  in the objective's units: deg^2 for ``l2``), ``best_l2_deg`` (its L2 index, deg),
  ``best_feasible`` (it clips no torque and did not diverge), ``feasible_fraction`` (the share of the
  iteration's candidates that are feasible, 0-1);
- ``convergence.png`` (:func:`robotctl.plots.convergence_figure`) and ``summary.json``.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from robotctl.results import EXPERIMENTS_DIR, new_folder, write_atomic, write_json
from robotctl.spec import Spec, spec_from_dict
from robotctl.tune.objectives import READINGS
from robotctl.tune.result import TuneResult

FILES = ("tuned.yaml", "history.csv", "convergence.png", "summary.json")


def tuned_spec_of(spec: Spec, label: str, gains: dict[str, list[float]], *, method: str, objective: str) -> Spec:
    """``spec`` with controller ``label``'s gains replaced, named ``<name>-tuned``, paths absolute."""
    data = spec.portable()
    data["name"] = f"{spec.name}-tuned"
    note = f"gains of {label} tuned by {method} (objective {objective})"
    data["description"] = f"{spec.description}; {note}" if spec.description else note
    index = [c.name for c in spec.controllers].index(label)
    data["controllers"][index]["gains"] = {g: list(v) for g, v in gains.items()}
    return spec_from_dict(data)


def tune_dir(spec: Spec, method: str, out: str | Path | None = None, *, force: bool = False) -> Path:
    """``out`` (refused if it holds files, unless ``force``), or ``experiments/<name>-tune-<method>/<stamp>/``."""
    return new_folder(EXPERIMENTS_DIR / f"{spec.name}-tune-{method}", out, force=force)


def write_tune_dir(result: TuneResult, out: str | Path | None = None, *, force: bool = False) -> Path:
    """Write tuned.yaml, history.csv, convergence.png and summary.json (each atomically); returns the folder."""
    from robotctl.plots import convergence_figure, save_png

    run_dir = tune_dir(result.spec, result.method, out, force=force)
    s = result.summary
    header = (
        f"# Tuned by robotctl tune --method {result.method} (objective {s['objective']}, seed "
        f"{s['seed']}) from {s['spec_file'] or '<spec>'}\n"
        f"# controller {result.controller}: fitness {result.start['fitness']:.6g} -> {result.best['fitness']:.6g}, "
        f"L2 {result.start['l2_deg']:.4g} -> {result.best['l2_deg']:.4g} deg\n"
    )
    header += "".join(f"# warning: {w}\n" for w in result.warnings)
    body = yaml.safe_dump(result.tuned_spec.model_dump(mode="json"), sort_keys=False)
    write_atomic(run_dir / "tuned.yaml", lambda p: p.write_text(header + body))
    write_atomic(run_dir / "history.csv", lambda p: result.history.to_csv(p, index=False))
    title = f"{result.spec.name}: {result.method} on {result.controller}, objective {s['objective']}"
    figure = convergence_figure(result.history, reading=READINGS[s["objective"]], title=title)
    save_png(figure, run_dir / "convergence.png")
    result.summary = {**s, "warnings": result.warnings, "run_dir": str(run_dir), "files": list(FILES)}
    write_json(run_dir / "summary.json", result.summary)
    return run_dir


SCORES_INFINITE_WHEN_MISSING = ("fitness",)
"""The score fields JSON holds as null for an infinity (a diverged candidate's fitness); the others are NaN."""


def read_tune_dir(run_dir: Path, spec: Spec, *, joint_names: tuple[str, ...]) -> TuneResult | None:
    """The finished tuning written to ``run_dir`` by :func:`write_tune_dir` for ``spec`` (its tuned spec, history
    and summary, the numbers as they were written), or None when the folder holds no finished tuning (none
    written yet, or one cut short by Ctrl-C): what a resumed study takes instead of running it again.

    ``joint_names`` are the tuned arm's. The optimiser's own records are not kept on disk (``records`` is empty).
    """
    import json
    import math

    import pandas as pd

    try:
        summary = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
        history = pd.read_csv(run_dir / "history.csv")
        tuned = yaml.safe_load((run_dir / "tuned.yaml").read_text(encoding="utf-8"))
    except (OSError, ValueError, yaml.YAMLError):
        return None
    if not isinstance(summary, dict) or summary.get("interrupted", True) or not isinstance(tuned, dict):
        return None

    def candidate(c: dict) -> dict:
        nan = {k: (math.inf if k in SCORES_INFINITE_WHEN_MISSING else math.nan) for k in c if c[k] is None}
        return {**c, **nan}

    return TuneResult(
        spec=spec,
        tuned_spec=spec_from_dict(tuned),
        controller=summary["controller"],
        method=summary["method"],
        joint_names=joint_names,
        start=candidate(summary["start"]),
        best=candidate(summary["best"]),
        history=history,
        records=[],
        summary=summary,
        run_dir=run_dir,
    )
