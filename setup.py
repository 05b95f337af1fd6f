"""Build hook: a wheel carries the repository's ``mjcf/``, ``configs/`` and ``examples/`` as package data.

The built-in robots, the experiments and the starter study (``robotctl init``) live at the top of
the repository (the layout the design names); a wheel copies them into ``robotctl/data/``, where
:mod:`robotctl.resources` finds them with ``importlib.resources``. An editable install reads them
where they are.
"""

import shutil
from pathlib import Path

from setuptools import setup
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


setup(cmdclass={"build_py": BuildWithData})
