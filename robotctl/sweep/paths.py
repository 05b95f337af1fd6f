"""Field paths of a spec, as a sweep names them: ``robot.payload.mass``, ``controllers.asinh.gains.kp``.

A path is dot-separated keys of the spec's YAML mapping. Under ``controllers`` the next part names
a controller by its label, by its index (``controllers.0`` or ``controllers[0]``), or ``*`` for
every controller that has the rest of the path (``controllers.*.gains.kp``: every controller with a
gain ``kp``). :func:`locations` turns a path into the concrete key lists of one spec's mapping;
:func:`get` and :func:`put` read and write there, creating missing sections (a spec without
``robot.payload`` gets one).
"""

from __future__ import annotations

import re
from typing import Any

from robotctl.errors import SpecError


class PathError(SpecError):
    """``path`` does not name a field of the spec (``problem`` says why); the caller names the file and section."""

    def __init__(self, path: str, problem: str) -> None:
        self.path, self.problem = path, problem
        super().__init__(f"{path}: {problem}")


Location = tuple[str | int, ...]
"""Keys (and list indices) from the top of a spec's mapping to one field."""

_INDEX = re.compile(r"^(\w+)\[(\d+)\]$")


def split(path: str) -> list[str]:
    """``path`` as its parts; ``controllers[1]`` is ``controllers``, ``1``."""
    parts: list[str] = []
    for part in path.split("."):
        match = _INDEX.match(part)
        parts += [match.group(1), match.group(2)] if match else [part]
    if not path or any(not p for p in parts):
        raise PathError(path, "not a field path (dot-separated keys, e.g. robot.payload.mass)")
    return parts


def locations(path: str, data: dict[str, Any]) -> list[Location]:
    """Where ``path`` points in the spec mapping ``data`` (several for ``controllers.*``).

    :class:`PathError` (without the file: the caller names it) for a controller that does not
    exist, or a ``*`` that matches none.
    """
    parts = split(path)
    if parts[0] != "controllers":
        return [tuple(parts)]
    if len(parts) < 3:
        raise PathError(path, "name a field of a controller, e.g. controllers.<label>.gains.kp")
    controllers = data.get("controllers") or []
    labels = [c.get("label") or c.get("kind") for c in controllers]
    who, rest = parts[1], parts[2:]
    if who == "*":
        found = [("controllers", i, *rest) for i, c in enumerate(controllers) if _has(c, rest)]
        if not found:
            raise PathError(path, f"no controller has {'.'.join(rest)}")
        return found
    if who.isdigit() and int(who) < len(controllers):
        return [("controllers", int(who), *rest)]
    if who in labels:
        return [("controllers", labels.index(who), *rest)]
    raise PathError(path, f"no controller {who!r}; the spec's: {', '.join(map(str, labels))}")


def _has(section: Any, rest: list[str]) -> bool:
    for key in rest[:-1]:
        section = section.get(key) if isinstance(section, dict) else None
    return isinstance(section, dict) and rest[-1] in section


def get(data: dict[str, Any], location: Location) -> Any:
    """The value at ``location`` of ``data``, None where a section or the field is missing."""
    node: Any = data
    for key in location:
        if isinstance(node, dict):
            node = node.get(key)
        elif isinstance(node, list) and isinstance(key, int) and key < len(node):
            node = node[key]
        else:
            return None
    return node


def put(data: dict[str, Any], location: Location, value: Any) -> None:
    """Set the field at ``location`` of ``data`` to ``value``, creating the sections on the way."""
    node: Any = data
    for key in location[:-1]:
        if isinstance(node, list):
            node = node[key]
            continue
        if not isinstance(node.get(key), dict | list):
            node[key] = {}
        node = node[key]
    node[location[-1]] = value
