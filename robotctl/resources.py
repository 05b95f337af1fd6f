"""Where the built-in robots, experiments and the starter study live, and the first two by name.

In a source checkout (an editable install) they are the repository's top-level ``mjcf/``,
``configs/`` and ``examples/``; a wheel carries copies as package data in ``robotctl/data/``
(``setup.py``'s build step), found through ``importlib.resources``.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from robotctl.errors import SpecError


def _built_in(name: str) -> Path:
    packaged = files("robotctl") / "data" / name
    if packaged.is_dir():
        return Path(str(packaged))
    return Path(__file__).resolve().parent.parent / name  # a source checkout


MJCF_DIR = _built_in("mjcf")
"""Folder of the built-in models, one Menagerie-style folder each."""

MODEL_DEFAULTS_FILE = "robotctl.yaml"
"""The file beside a model's MJCF that holds robotctl's defaults for it (:func:`robotctl.robot.model_defaults`);
a folder of :data:`MJCF_DIR` that has one is a built-in robot."""

CONFIGS_DIR = _built_in("configs")
"""The built-in experiment specs and target files."""

EXAMPLES_DIR = _built_in("examples")
"""The starter study ``robotctl init`` writes: a spec and the controller file beside it."""

STARTER_FILES = ("my_controller.yaml", "my_controller.py")
"""The starter study's files, in :data:`EXAMPLES_DIR`: the spec first."""


def built_in_robots() -> tuple[str, ...]:
    """The built-in robots' names: the folders of :data:`MJCF_DIR` with a :data:`MODEL_DEFAULTS_FILE`, sorted."""
    return tuple(sorted(p.parent.name for p in MJCF_DIR.glob(f"*/{MODEL_DEFAULTS_FILE}")))


def built_in_experiments() -> dict[str, Path]:
    """The built-in experiments by name: every spec in :data:`CONFIGS_DIR` (a YAML file with controllers)."""
    return {p.stem: p for p in sorted(CONFIGS_DIR.glob("*.yaml")) if "\ncontrollers:" in p.read_text(encoding="utf-8")}


def spec_path(spec: str | Path) -> Path:
    """``spec`` as a file: an existing path, or the name of a built-in experiment (``compare_setpoint``)."""
    path = Path(spec)
    if path.is_file() or path.suffix.lower() in (".yaml", ".yml") or path.parent != Path("."):
        return path  # a path (a missing file is reported when it is read)
    known = built_in_experiments()
    if str(spec) in known:
        return known[str(spec)]
    raise SpecError(f"{spec}: no such spec file, nor a built-in experiment; built-in: {', '.join(known)}")
