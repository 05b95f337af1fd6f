"""Start-up cost of the command line against the libraries it cannot do without, as whole processes.

``robotctl --help`` (and ``python -c "import robotctl"``) against ``python -c "import mujoco,
numpy, typer"``: the floor of any robotctl command. Each is run ``--repeats`` times as a fresh
process, interleaved (machine noise hits all alike); medians and fastest runs are printed, and
the ratios.

    python benchmarks/startup.py [--repeats 21]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path


def commands() -> dict[str, list[str]]:
    script = Path(sys.executable).with_name("robotctl")  # the installed console script
    cli = [str(script)] if script.is_file() else [sys.executable, "-m", "robotctl"]
    return {
        "baseline": [sys.executable, "-c", "import mujoco, numpy, typer"],
        "robotctl --help": [*cli, "--help"],
        "import robotctl": [sys.executable, "-c", "import robotctl"],
        "import robotctl.control": [sys.executable, "-c", "import robotctl.control"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=21)
    args = parser.parse_args()
    cmds = commands()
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
        print(f"  {name:24s} {med * 1e3:6.0f} ms / {fast * 1e3:4.0f} ms{ratio}")


if __name__ == "__main__":
    main()
