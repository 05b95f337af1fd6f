"""The speed targets the benchmarks report against (docs/speed.md has them with the measured figures).

Each is an upper bound on a ratio against a baseline run side by side (or on a time, in ms);
:func:`against` prints a measured figure beside its target. Imported by the scripts in this
folder (``python benchmarks/<name>.py`` puts the folder on the import path).
"""

from __future__ import annotations

TARGETS: dict[str, tuple[float, str]] = {
    "engine": (1.10, "Engine.run, 5 s asinh, B = 1 / replay (one mj_step per physics step)"),
    "run_long": (1.15, "whole robotctl.run, 40 s set-point, outputs off / the same replay"),
    "run_pd": (1.10, "whole robotctl.run, PD / the loop a user would write"),
    "sweep": (1.10, "sweep throughput / bare mujoco.batch rollouts"),
    "tune": (1.10, "tune rollout phase, 2 workers / bare batch"),
    "ik_process": (1.20, 'robotctl ik --target ... / python -c "import mujoco, numpy, typer"'),
    "gso_median_ms": (7.0, "gso IK median, paper budget, ms"),
    "auto_orientation_p99_ms": (3.0, "auto IK, orientation targets, p99 ms (and 100 % of 30,000 reached)"),
}
"""name -> (the largest figure that meets it, what it measures)."""


def against(name: str, fastest: float, median: float | None = None, *, label: str = "fastest") -> str:
    """``target <= X (what): fastest F[, median M]: verdict``: ``met`` when both are within the bound, ``met by
    the fastest only`` when the median is not (a shared computer's noise), else ``not met``. A figure that is not
    a fastest run (a median time, a percentile) is given alone, with its ``label``."""
    bound, what = TARGETS[name]
    shown = f"{label} {fastest:.3f}" + ("" if median is None else f", median {median:.3f}")
    verdict = "not met"
    if fastest <= bound:
        verdict = "met" if median is None or median <= bound else "met by the fastest only"
    return f"   target <= {bound:g} ({what}): {shown}: {verdict}"
