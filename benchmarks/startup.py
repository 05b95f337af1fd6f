"""Start-up cost of the command line against the libraries it cannot do without, as whole processes.

Every command against ``python -c "import mujoco, numpy, typer"``, the floor of any robotctl
command: ``robotctl --help`` and each command's ``--help`` (start-up and parsing, nothing run),
the commands that finish in a moment (``robotctl ik --target`` with ``-m auto`` and with the
default method, ``robotctl list``, ``robotctl check asinh``), and ``python -c "import robotctl"``
and ``import robotctl.control``. Each is run ``--repeats`` times as a fresh process, interleaved
(machine noise hits all alike); medians and fastest runs are printed, the ratios (median /
fastest), and the paired ratios: per round, the command's wall and CPU time (user + system, the
operating system's accounting of the finished process) over the baseline's of the same round, the
median of those; ``robotctl ik --target ... -m auto`` beside its target (``targets.py``). Every command
runs once first, not counted, with Python's bytecode cache written (as an installation has it; an
inherited ``PYTHONDONTWRITEBYTECODE`` would recompile every changed module in every run).

    python benchmarks/startup.py [--repeats 21] [--only ik,list]
"""

from __future__ import annotations

import argparse
import os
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


ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
"""The environment of every run: the caller's, with the bytecode cache written and read."""


def timed(cmd: list[str]) -> tuple[float, float]:
    """(wall s, CPU s: user + system) of one run of ``cmd`` as a fresh process, its output thrown away."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, env=ENV)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise subprocess.CalledProcessError(proc.returncode, cmd)
    return wall, usage.ru_utime + usage.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=21)
    parser.add_argument(
        "--only", default="", help="comma list of words; time the commands holding one (and the baseline)"
    )
    args = parser.parse_args()
    words = [w.strip() for w in args.only.split(",") if w.strip()]
    cmds = {k: v for k, v in commands().items() if k == "baseline" or not words or any(w in k for w in words)}
    for cmd in cmds.values():  # not counted: the bytecode cache written
        timed(cmd)
    times: dict[str, list[float]] = {k: [] for k in cmds}
    cpu: dict[str, list[float]] = {k: [] for k in cmds}
    for _ in range(args.repeats):
        for name, cmd in cmds.items():
            wall, used = timed(cmd)
            times[name].append(wall)
            cpu[name].append(used)
    base_med, base_min = statistics.median(times["baseline"]), min(times["baseline"])
    print(f"start-up, {args.repeats} fresh processes each (wall median / fastest; CPU median)")
    for name, t in times.items():
        med, fast, used = statistics.median(t), min(t), statistics.median(cpu[name])
        ratio = ""
        if name != "baseline":
            paired = statistics.median(a / b for a, b in zip(t, times["baseline"], strict=True))
            paired_cpu = statistics.median(a / b for a, b in zip(cpu[name], cpu["baseline"], strict=True))
            ratio = f"   ratio {med / base_med:.2f} / {fast / base_min:.2f}"
            ratio += f"; paired wall {paired:.2f}, CPU {paired_cpu:.2f}"
        print(f"  {name:30s} {med * 1e3:6.0f} ms / {fast * 1e3:4.0f} ms, CPU {used * 1e3:4.0f} ms{ratio}")
    auto = times.get("robotctl ik --target -m auto")
    if auto:
        print(against("ik_process", min(auto) / base_min, statistics.median(auto) / base_med))


if __name__ == "__main__":
    main()
