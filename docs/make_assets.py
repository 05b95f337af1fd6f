"""Make the figures the README and the documentation show, with robotctl itself.

    python docs/make_assets.py

Runs ``configs/compare_setpoint.yaml`` (PD, asinh and atanh on the first paper's fixed set-point)
into a temporary folder and copies its ``compare_errors.png`` to
``docs/assets/compare_setpoint_errors.png``. The run is deterministic, so the figure changes only
when the program's numbers or its plotting change.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ASSETS = ROOT / "docs" / "assets"

FIGURES = {"compare_setpoint_errors.png": ("configs/compare_setpoint.yaml", "compare_errors.png")}
"""Asset file -> (the spec that makes it, the figure of its run folder)."""


def make_assets(assets: Path = ASSETS) -> list[Path]:
    """Run each spec of :data:`FIGURES` and copy its figure into ``assets``; the files written."""
    import robotctl

    assets.mkdir(parents=True, exist_ok=True)
    written = []
    for name, (spec, figure) in FIGURES.items():
        with tempfile.TemporaryDirectory() as folder:
            out = Path(folder) / "run"
            robotctl.run(ROOT / spec, out=out)
            written.append(Path(shutil.copyfile(out / figure, assets / name)))
    return written


if __name__ == "__main__":
    for path in make_assets():
        print(path.relative_to(ROOT))
