"""YAML as plain data: the one reader of every YAML robotctl reads (specs, ``--vary`` values, target files).

A spec is plain data: mappings, lists, text, numbers, booleans and null. :func:`parse` reads YAML
with PyYAML's safe loader and refuses, each as one line naming where (the file, and the line and
column or the path of keys):

- values that are not plain data: dates and timestamps (``2024-01-01``), binary (``!!binary``),
  sets (``!!set``), ordered maps and pairs (``!!omap``, ``!!pairs``); quote a date to have text;
- an alias that refers to its own anchor (``&a [*a]``: a value that contains itself), which has
  no end;
- a document whose aliases expand to more than :data:`MAX_NODES` values (a few lines of aliases
  can stand for billions of values).

Aliases that do not recurse stay allowed (``gains: &g {...}`` then ``gains: *g``).

A flat document (:func:`read_flat`: ``key: "text"``, ``key: number`` and ``key: {name: number, ...}`` lines and
comments, as a model's defaults file is) is read without PyYAML, which a process then never imports (15 ms);
anything else, and every error, is PyYAML's.
"""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path
from typing import Any

from robotctl.errors import SpecError

MAX_NODES = 1_000_000
"""Values (mappings, lists and scalars, aliases counted each time they are used) a YAML document may hold."""

NOT_PLAIN = {
    "tag:yaml.org,2002:timestamp": "a date or time",
    "tag:yaml.org,2002:binary": "binary data",
    "tag:yaml.org,2002:set": "a set",
    "tag:yaml.org,2002:omap": "an ordered map",
    "tag:yaml.org,2002:pairs": "a list of pairs",
}
"""The tags PyYAML's safe loader would turn into something other than plain data, and how a message names them."""


class YamlError(SpecError):
    """YAML that is not plain data, or not YAML: ``where`` it was read from, ``at`` (a line and column, or a path of
    keys; empty when unknown) and ``problem``."""

    def __init__(self, where: str, at: str, problem: str) -> None:
        self.where, self.at, self.problem = where, at, problem
        super().__init__(f"{where}: {at + ': ' if at else ''}{problem}")


@cache
def _pyyaml() -> tuple[Any, Any, type[Exception]]:
    """PyYAML (imported on first use), its safe loader that refuses the tags of :data:`NOT_PLAIN` where they are
    met, and the error that loader raises for them."""
    import yaml

    class NotPlain(yaml.YAMLError):
        def __init__(self, node: yaml.Node, what: str) -> None:
            self.node, self.what = node, what

    class PlainLoader(yaml.SafeLoader):
        pass

    def refuse(loader: PlainLoader, node: yaml.Node) -> None:
        raise NotPlain(node, NOT_PLAIN[node.tag])

    for tag in NOT_PLAIN:
        PlainLoader.add_constructor(tag, refuse)
    return yaml, PlainLoader, NotPlain


def _line(mark: Any) -> str:
    return f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""


def parse(text: str, *, where: str) -> Any:
    """The plain data of the YAML ``text`` (see the module docstring); a :class:`YamlError` naming ``where`` else."""
    data = read_flat(text)
    if data is not None:
        check(data, where=where)
        return data
    yaml, loader, not_plain = _pyyaml()
    try:
        data = yaml.load(text, Loader=loader)  # noqa: S506 - a safe loader that refuses more
    except not_plain as exc:
        start, end = exc.node.start_mark, exc.node.end_mark
        shown = " ".join(text[start.index : end.index].split()) if start and end else exc.what
        shown = shown if len(shown) <= 40 else shown[:37] + "..."
        raise YamlError(
            where, _line(exc.node.start_mark), f"{exc.what} ({shown}) is not plain data; quote it to have text"
        ) from None
    except yaml.YAMLError as exc:
        at = _line(getattr(exc, "problem_mark", None))
        problem = getattr(exc, "problem", None) or exc
        raise YamlError(where, "", f"not valid YAML{' at ' + at if at else ''}: {problem}") from None
    except RecursionError:
        raise YamlError(where, "", "nested too deeply to read") from None
    try:
        check(data, where=where)
    except RecursionError:
        raise YamlError(where, "", "nested too deeply to read") from None
    return data


def read_yaml(path: str | Path, *, what: str = "spec") -> Any:
    """The plain data of a YAML file (:func:`parse`); a missing file, bad YAML or a value that is
    not plain data is a one-line SpecError."""
    path = Path(path)
    if not path.is_file():
        raise SpecError(f"{path}: no such {what} file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(f"{path}: cannot read the {what} file: {exc.__class__.__name__}: {exc}") from None
    return parse(text, where=str(path))


def check(data: Any, *, where: str) -> None:
    """:class:`YamlError` when ``data`` contains itself or expands to more than :data:`MAX_NODES` values."""
    sizes: dict[int, int] = {}  # id of a mapping or list -> the values it expands to (memoised: linear time)
    path: list[str] = []
    on_path: set[int] = set()

    def size(node: Any) -> int:
        if not isinstance(node, dict | list):
            return 1
        key = id(node)
        if key in on_path:
            raise YamlError(where, _path(path), "an alias refers to its own anchor (a value that contains itself)")
        if key in sizes:
            return sizes[key]
        on_path.add(key)
        total = 1
        items = node.items() if isinstance(node, dict) else enumerate(node)
        for k, child in items:
            path.append(f"[{k}]" if isinstance(node, list) else str(k))
            total += size(child)
            path.pop()
            if total > MAX_NODES:
                raise YamlError(where, _path(path), f"more than {MAX_NODES:,} values once its aliases are expanded")
        on_path.discard(key)
        sizes[key] = total
        return total

    size(data)


def _path(parts: list[str]) -> str:
    out = ""
    for part in parts:
        out += part if part.startswith("[") or not out else f".{part}"
    return out or "(top level)"


SIMPLE_KEY_CHARS = 100
"""Keys at most this long are written as plain keys by both of PyYAML's emitters (longer ones may not be)."""


def dump(data: Any) -> str:
    """Plain data as YAML, keys in their order: exactly ``yaml.safe_dump(data, sort_keys=False)``, faster.

    PyYAML's C emitter (libyaml) writes the same text as its Python one for numbers, booleans, null and
    text of printable ASCII (keys up to :data:`SIMPLE_KEY_CHARS` characters); for other text (accents,
    control characters, line breaks: double-quoted with escapes) the two fold lines differently, so
    such data is written by the Python emitter. The text (and the spec digest made of it) does not
    depend on which one wrote it, nor on whether libyaml is installed.
    """
    yaml = _pyyaml()[0]
    dumper = getattr(yaml, "CSafeDumper", None)
    if dumper is None or not _plain_ascii(data):
        dumper = yaml.SafeDumper
    return yaml.dump(data, Dumper=dumper, sort_keys=False)


def _plain_ascii(value: Any, *, key: bool = False) -> bool:
    """Whether every text in ``value`` is printable ASCII (and every mapping key short): what both emitters agree on."""
    if isinstance(value, str):
        return value.isascii() and value.isprintable() and (not key or len(value) <= SIMPLE_KEY_CHARS)
    if isinstance(value, dict):
        return all(_plain_ascii(k, key=True) and _plain_ascii(v) for k, v in value.items())
    if isinstance(value, list | tuple):
        return all(_plain_ascii(v) for v in value)
    return value is None or isinstance(value, bool | int | float)


_KEY = r"[A-Za-z_][A-Za-z0-9_]*"
_NUMBER = r"-?(?:0|[1-9][0-9]{0,17})(?:\.[0-9]{1,20})?"
_ENTRY = rf"{_KEY}: +{_NUMBER}"
FLAT_LINE = re.compile(
    rf'(?P<key>{_KEY}): +(?P<value>"[ !#-\[\]-~]*"|{_NUMBER}|\{{ *(?:{_ENTRY} *(?:, *{_ENTRY} *)*)?\}})(?: +#.*)?'
)
"""A line of a flat document: a key, a double-quoted text of printable ASCII without quotes or backslashes, a
plain decimal number or a flow mapping of names to them, then perhaps a comment."""

FLAT_ENTRY = re.compile(rf"(?P<key>{_KEY}): +(?P<value>{_NUMBER})")

NOT_FLAT_KEYS = frozenset(
    ("yes", "Yes", "YES", "no", "No", "NO", "true", "True", "TRUE", "false", "False", "FALSE")
    + ("on", "On", "ON", "off", "Off", "OFF", "null", "Null", "NULL")
)
"""Words YAML 1.1 (PyYAML) reads as booleans or null, not text: a key spelled so is PyYAML's to read."""

_NOT_FLAT_CHARACTER = re.compile("[^\t\n\x20-\x7e]")
"""A flat document is printable ASCII, tabs and newlines (no carriage return, none of YAML's other line breaks,
nothing PyYAML refuses)."""


def read_flat(text: str) -> dict[str, Any] | None:
    """The mapping of a flat document, exactly as PyYAML's safe loader reads it, or None if ``text`` is not one.

    Flat: lines of :data:`FLAT_LINE` (at least one, each key once and none of :data:`NOT_FLAT_KEYS`), blank lines
    and comment lines; a number is an int without a point, else a float (``1.57``, ``-0.5``).
    """
    if not text.isascii() or _NOT_FLAT_CHARACTER.search(text):
        return None
    out: dict[str, Any] = {}
    for line in text.split("\n"):
        stripped = line.strip(" ")
        if not stripped or stripped.startswith("#"):
            continue
        match = FLAT_LINE.fullmatch(line.rstrip(" "))
        if match is None or match["key"] in out or match["key"] in NOT_FLAT_KEYS:
            return None
        value = match["value"]
        if value.startswith('"'):
            out[match["key"]] = value[1:-1]
        elif value.startswith("{"):
            entries = [FLAT_ENTRY.fullmatch(e.strip(" ")) for e in value[1:-1].split(",") if e.strip(" ")]
            names = [e["key"] for e in entries if e is not None]
            if len(set(names)) != len(names) or any(n in NOT_FLAT_KEYS for n in names):
                return None
            out[match["key"]] = {e["key"]: _flat_number(e["value"]) for e in entries if e is not None}
        else:
            out[match["key"]] = _flat_number(value)
    return out or None


def _flat_number(text: str) -> int | float:
    return float(text) if "." in text else int(text)
