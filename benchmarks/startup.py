"""Start-up cost of the command line against the libraries it cannot do without, as whole processes.

Every command against ``python -c "import mujoco, numpy, typer"``, the floor of any robotctl
command: ``robotctl --help`` and each command's ``--help`` (start-up and parsing, nothing run),
the commands that finish in a moment (``robotctl ik --target`` with ``-m auto`` and with the
default method, ``robotctl list``, ``robotctl check asinh``), and ``python -c "import robotctl"``
and ``import robotctl.control``. Each is run ``--repeats`` times as a fresh process, interleaved
(machine noise hits all alike); medians and fastest runs are printed, and the ratios (median /
fastest); ``robotctl ik --target ... -m auto`` beside its target (``targets.py``).

    python benchmarks/startup.py [--repeats 21] [--only ik,list]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

from targets import against

COMMANDS = ("check", "ik", "init", "list", "run", "sweep", "tune", "view")
"""robotctl's commands, each timed with ``--help``."""

TARGET = ["--target", "0.15", "0.10", "0.30"]
"""The IK target of the ``ik`` figures (m, amiri_5dof's world frame)."""


def commands() -> dict[str, list[str]]:
    script = Path(sys.executable).with_name("robotctl")  # the installed console script
    cli = [str(script)] if script.is_file() else [sys.executable, "-m", "robotctl"]
    return {
        "baseline": [sys.executable, "-c", "import mujoco, numpy, typer"],
        "robotctl --help": [*cli, "--help"],
        **{f"robotctl {c} --help": [*cli, c, "--help"] for c in COMMANDS},
        "robotctl ik --target -m auto": [*cli, "ik", *TARGET, "-m", "auto"],
        "robotctl ik --target": [*cli, "ik", *TARGET],
        "robotctl list": [*cli, "list"],
        "robotctl check asinh": [*cli, "check", "asinh"],
        "import robotctl": [sys.executable, "-c", "import robotctl"],
        "import robotctl.control": [sys.executable, "-c", "import robotctl.control"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=21)
    parser.add_argument(
        "--only", default="", help="comma list of words; time the commands holding one (and the baseline)"
    )
    args = parser.parse_args()
    words = [w.strip() for w in args.only.split(",") if w.strip()]
    cmds = {k: v for k, v in commands().items() if k == "baseline" or not words or any(w in k for w in words)}
    times: dict[str, list[float]] = {k: [] for k in cmds}
    for _ in range(args.repeats):
        for name, cmd in cmds.items():
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
            times[name].append(time.perf_counter() - t0)
    base_med, base_min = statistics.median(times["baseline"]), min(times["baseline"])
    print(f"start-up, {args.repeats} fresh processes each (median / fastest)")
    for name, t in times.items():
        med, fast = statistics.median(t), min(t)
        ratio = "" if name == "baseline" else f"   ratio {med / base_med:.2f} / {fast / base_min:.2f}"
        print(f"  {name:30s} {med * 1e3:6.0f} ms / {fast * 1e3:4.0f} ms{ratio}")
    auto = times.get("robotctl ik --target -m auto")
    if auto:
        print(against("ik_process", min(auto) / base_min, statistics.median(auto) / base_med))


if __name__ == "__main__":
    main()
