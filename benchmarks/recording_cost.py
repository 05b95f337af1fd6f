"""Cost of the rerun recording on the largest paper run, measured in one process.

Runs configs/random_setpoints.yaml (three controllers, 100 s at 400 Hz: 40 001 samples each) through
``robotctl.run`` with figures and report off, once without the recording and once with it, and
prints the size of run.rrd and the ratio wall(with rerun) / wall(without). Budget: <= 30 MB and
<= 1.25. The two variants alternate over ``--repeats`` rounds after a warm-up run (imports, caches);
the medians are compared. The figures' own cost is printed for information.

    python benchmarks/recording_cost.py [--repeats 3] [--spec configs/random_setpoints.yaml]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from robotctl.recording import RECORDING_FILE
from robotctl.runner import run
from robotctl.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
BUDGET_MB = 30.0
BUDGET_RATIO = 1.25


def timed(spec_path: str, *, rerun: bool, figures: bool = False, out: Path) -> float:
    spec = load_spec(spec_path)
    spec.outputs.rerun = rerun
    spec.outputs.figures = figures
    spec.outputs.report = False
    start = time.perf_counter()
    run(spec, out=out)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", default=str(ROOT / "configs" / "random_setpoints.yaml"))
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        short = load_spec(ROOT / "configs" / "compare_setpoint.yaml")  # warm-up: imports, model, caches
        short.task.duration = 0.5
        run(short, out=tmp_path / "warmup")

        without, with_rerun = [], []
        for i in range(args.repeats):
            without.append(timed(args.spec, rerun=False, out=tmp_path / f"plain{i}"))
            with_rerun.append(timed(args.spec, rerun=True, out=tmp_path / f"rerun{i}"))
        size_mb = (tmp_path / "rerun0" / RECORDING_FILE).stat().st_size / 1e6
        figures = timed(args.spec, rerun=False, figures=True, out=tmp_path / "figures")

    plain, recorded = statistics.median(without), statistics.median(with_rerun)
    ratio = recorded / plain
    print(f"spec: {Path(args.spec).name}, {args.repeats} rounds, medians")
    print(f"wall without rerun:  {plain:.2f} s")
    print(f"wall with rerun:     {recorded:.2f} s")
    print(f"run.rrd size:        {size_mb:.1f} MB (budget {BUDGET_MB:g} MB)")
    print(f"ratio with/without:  {ratio:.3f} (budget {BUDGET_RATIO:g})")
    print(f"figures (for information): +{figures - plain:.2f} s")
    if size_mb > BUDGET_MB or ratio > BUDGET_RATIO:
        raise SystemExit("over budget")


if __name__ == "__main__":
    main()
