"""Build hook: a wheel carries the repository's ``mjcf/``, ``configs/`` and ``examples/`` as package data.

The built-in robots, the experiments and the starter study (``robotctl init``) live at the top of
the repository (the layout the design names); a wheel copies them into ``robotctl/data/``, where
:mod:`robotctl.resources` finds them with ``importlib.resources``. An editable install reads them
where they are.
"""

import shutil
import sys
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_py import build_py

BUILT_IN = ("mjcf", "configs", "examples")


class BuildWithData(build_py):
    """``build_py`` that also copies the built-in robots, experiments and the starter study into the package."""

    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return
        root = Path(__file__).resolve().parent
        for name in BUILT_IN:
            target = Path(self.build_lib) / "robotctl" / "data" / name
            shutil.copytree(root / name, target, dirs_exist_ok=True, ignore=shutil.ignore_patterns("__pycache__"))


# The engine's compiled tick (robotctl/sim/compiled.py). Optional: without a C compiler the install goes on and
# runs take the Python route (the same numbers). No fused multiply-adds: the numbers must be numpy's.
TICK = Extension(
    "robotctl.sim._tick",
    ["robotctl/sim/_tick.c"],
    extra_compile_args=[] if sys.platform == "win32" else ["-O2", "-ffp-contract=off"],
    optional=True,
)

setup(cmdclass={"build_py": BuildWithData}, ext_modules=[TICK])
