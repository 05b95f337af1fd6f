"""Controller classes by the name a spec gives: registered, offered by an installed package, or imported.

A spec's ``controllers[i].kind`` is one of

- a registered name (``asinh``: :data:`~robotctl.control.CONTROLLERS`, the built-ins and whatever
  a Python session registered), or a name an installed package offers through the
  ``robotctl.controllers`` entry-point group (``[project.entry-points."robotctl.controllers"]``
  ``saturated_pd = "mypkg.laws:SaturatedPD"``); a registered name wins over an entry point's;
- ``my_laws.py:SaturatedPD``: class ``SaturatedPD`` of a Python file, relative to the spec's
  folder (or absolute);
- ``mypkg.laws:SaturatedPD``: class ``SaturatedPD`` of an importable module.

The class must subclass :class:`~robotctl.control.Controller`. Every failure is one line
(:class:`~robotctl.errors.SpecError`, or :class:`~robotctl.errors.UnknownNameError` listing the
known names) naming the file or module and the exception.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import sys
from collections.abc import Mapping
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from robotctl.control.base import CONTROLLERS, Controller
from robotctl.control.context import ON_REQUEST
from robotctl.errors import SpecError, UnknownNameError, first_line

if TYPE_CHECKING:
    from importlib.metadata import EntryPoint

ENTRY_POINT_GROUP = "robotctl.controllers"
"""The entry-point group through which installed packages offer controllers."""

_FILES: dict[Path, ModuleType] = {}
"""Python files imported as controller modules, by resolved path (each file is imported once per process)."""


def is_file_kind(kind: str) -> bool:
    """Whether ``kind`` names a class in a Python file (``path/to/file.py:Class``)."""
    source, sep, _ = kind.rpartition(":")
    return bool(sep) and source.endswith(".py")


def absolute_kind(kind: str, base_dir: Path | None) -> str:
    """``kind`` with a file path made absolute against ``base_dir`` (the spec's folder); other kinds unchanged.

    The absolute form names the same class from any folder and any process (tuning's workers).
    """
    if not is_file_kind(kind):
        return kind
    source, _, name = kind.rpartition(":")
    path = Path(source).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    return f"{path.resolve()}:{name}"


def controller_entry_points() -> dict[str, EntryPoint]:
    """The ``robotctl.controllers`` entry points of the installed packages, by name."""
    from importlib.metadata import entry_points  # 10-15 ms: only when a name is not registered

    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def controller_class(kind: str, *, base_dir: Path | None = None) -> type[Controller]:
    """The controller class ``kind`` names (see the module docstring); ``base_dir``: the spec's folder."""
    source, sep, name = kind.rpartition(":")
    if not sep:
        if kind in CONTROLLERS:
            return CONTROLLERS.get(kind)
        offered = controller_entry_points()
        if kind not in offered:
            raise UnknownNameError("controller", kind, [*CONTROLLERS.names(), *offered])
        return _checked(_load_entry_point(offered[kind]), f"entry point {kind!r} ({offered[kind].value})")
    if not source or not name:
        raise SpecError(f"controller {kind!r}: expected <file.py or module>:<class>, e.g. my_laws.py:SaturatedPD")
    if is_file_kind(kind):
        module = _import_file(Path(absolute_kind(kind, base_dir).rpartition(":")[0]), source)
    else:
        module = _import_module(source)
    cls = getattr(module, name, None)
    if cls is None:
        known = sorted(k for k, v in vars(module).items() if isinstance(v, type) and issubclass(v, Controller))
        raise SpecError(f"{source} has no {name!r}; its controller classes: {', '.join(known) or 'none'}")
    return _checked(cls, kind)


def _import_file(path: Path, written: str) -> ModuleType:
    """The module of a Python file, imported once (registered in ``sys.modules`` so that pickling finds it)."""
    if path in _FILES:
        return _FILES[path]
    if not path.is_file():
        raise SpecError(f"{written}: no such file ({path})")
    name = f"robotctl_user_{path.stem}_{hashlib.sha256(str(path).encode()).hexdigest()[:12]}"
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise SpecError(f"{written}: not a Python file ({path})")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException as exc:
        del sys.modules[name]
        if isinstance(exc, KeyboardInterrupt):
            raise
        raise SpecError(f"{written}: cannot import it: {type(exc).__name__}: {first_line(exc)}") from None
    _FILES[path] = module
    return module


def _import_module(name: str) -> ModuleType:
    try:
        return importlib.import_module(name)
    except Exception as exc:
        raise SpecError(f"{name}: cannot import it: {type(exc).__name__}: {first_line(exc)}") from None


def _load_entry_point(ep: EntryPoint) -> object:
    try:
        return ep.load()
    except Exception as exc:
        raise SpecError(f"entry point {ep.name!r} ({ep.value}): cannot import it: {type(exc).__name__}: "
                        f"{first_line(exc)}") from None  # fmt: skip


def _checked(cls: object, what: str) -> type[Controller]:
    """``cls`` if it is a usable controller class; else a one-line SpecError saying why not."""
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise SpecError(f"{what}: expected a subclass of robotctl.control.Controller, got {cls!r}")
    if inspect.isabstract(cls):
        missing = ", ".join(sorted(cls.__abstractmethods__))
        raise SpecError(f"{what}: {cls.__name__} does not implement {missing} (robotctl.control.Controller)")
    unknown = sorted(set(cls.needs) - set(ON_REQUEST))
    if unknown:
        raise SpecError(f"{what}: needs {', '.join(unknown)}: unknown; a controller may need {', '.join(ON_REQUEST)}")
    stray = sorted(set(cls.scalar_gains) - set(cls.gain_names))
    if stray:
        raise SpecError(f"{what}: scalar_gains {', '.join(stray)} are not among its gain_names")
    return cls


def build_controller(
    kind: str,
    gains: Mapping[str, np.ndarray],
    *,
    gravity_compensation: bool | None = None,
    base_dir: Path | None = None,
) -> Controller:
    """Instantiate the controller ``kind``: a registered name, an entry point's, or ``file.py:Class`` /
    ``module:Class`` (see the module docstring; a file relative to ``base_dir``)."""
    cls = controller_class(kind, base_dir=base_dir)
    return cls(gains, gravity_compensation=gravity_compensation)
