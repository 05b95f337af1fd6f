"""A seeded random sample of mutmut's mutants, stratified by package, and the score of the sample.

A full ``mutmut run`` of the four packages is over 11,000 mutants, a day or more on two cores; a random
sample of a few hundred measures the score to a few per cent (docs/development.md)::

    mutmut run "robotctl.sweep.plan.x_plan_sweep__mutmut_1"     # generates every mutant, runs one
    mutmut run --max-children 2 $(python -m tests.mutation_sample names 600)
    python -m tests.mutation_sample score 600                   # killed / tested per package, the survivors

Run from the checkout's root, after mutmut generated ``mutants/``.
"""

from __future__ import annotations

import argparse
import glob
import json
import math
import random
from collections import Counter, defaultdict
from pathlib import Path

MUTANTS = Path("mutants")
SEED = 2026
KILLED = {1, -11, -24}
"""mutmut's exit codes of a killed mutant: a test failed, the tests crashed (SIGSEGV) or ran out of time (SIGXCPU)."""
SURVIVED = {0, 33}
"""Every test passed, or no test calls the mutated function."""


def results() -> dict[str, int | None]:
    """Every mutant's name and its exit code (None: not run yet), from mutmut's ``.meta`` files: file by file in the
    order of their paths as text, each file's mutants in the order of their names."""
    out: dict[str, int | None] = {}
    for meta in sorted(glob.glob(str(MUTANTS / "robotctl" / "**" / "*.meta"), recursive=True)):
        codes = json.loads(Path(meta).read_text()).get("exit_code_by_key", {})
        out.update({name: codes[name] for name in sorted(codes)})
    return out


def sample(count: int) -> list[str]:
    """``count`` mutant names drawn with :data:`SEED`, each package's share its share of all mutants."""
    names = list(results())
    by_package: dict[str, list[str]] = defaultdict(list)
    for name in names:
        by_package[name.split(".")[1]].append(name)
    rng = random.Random(SEED)
    return [n for _, ns in sorted(by_package.items()) for n in rng.sample(ns, round(count * len(ns) / len(names)))]


def score(count: int) -> None:
    """Print killed / tested per package of the sample, a 95 % Wilson interval of the whole, and the survivors."""
    codes = results()
    per: dict[str, Counter] = defaultdict(Counter)
    survivors = []
    for name in sample(count):
        code = codes[name]
        kind = "killed" if code in KILLED else "survived" if code in SURVIVED else "not run"
        per[name.split(".")[1]][kind] += 1
        if kind == "survived":
            survivors.append(name)
    killed = tested = 0
    for package, c in sorted(per.items()):
        k, t = c["killed"], c["killed"] + c["survived"]
        killed, tested = killed + k, tested + t
        print(f"{package:10s} {k:4d} / {t:4d} killed ({100 * k / max(t, 1):.1f} %), {c['not run']} not run")
    p, z = killed / max(tested, 1), 1.96
    centre = (p + z * z / (2 * tested)) / (1 + z * z / tested)
    half = z * math.sqrt(p * (1 - p) / tested + z * z / (4 * tested * tested)) / (1 + z * z / tested)
    print(f"all        {killed:4d} / {tested:4d} killed ({100 * p:.1f} %, 95 % interval {100 * (centre - half):.1f}"
          f"-{100 * (centre + half):.1f} %)")  # fmt: skip
    print("survivors:", *survivors, sep="\n  ")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=("names", "score"))
    parser.add_argument("count", type=int, help="mutants in the sample")
    args = parser.parse_args()
    if args.what == "names":
        print(*sample(args.count), sep="\n")
    else:
        score(args.count)


if __name__ == "__main__":
    main()
