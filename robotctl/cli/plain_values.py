"""Option values read without pydantic where they are plainly of their type; everything else is typer's.

typer (0.29) coerces the value of every option and argument but a flag through a pydantic
``TypeAdapter`` that it builds when the command parses, whatever the annotation (``str`` included),
so a command would import pydantic (60-90 ms, the largest part of ``robotctl ik``'s start-up)
before it parses, without a need: robotctl's options are plain text, whole numbers, numbers, three
numbers, repeated text, a choice of an enum, or a path. :func:`reader` gives each such parameter a
reader (from the command function's own annotation and its ``typer.Option``/``typer.Argument``
settings) that returns, for a value it reads plainly, exactly the value typer would (``12``,
``-0.5e-3``, text, a path that does not exist or is what it should be), and :data:`UNREAD` for
anything else: a malformed number, one out of range, an odd spelling (``1_0``, ``0x10``, `` 3``), a
path typer must refuse. :func:`plain_class` hands those to typer, so every value and every error
message stays typer's own; a test compares the two on every command's options.
"""

from __future__ import annotations

import os
import re
import stat
from collections.abc import Callable
from enum import Enum
from inspect import unwrap
from pathlib import Path
from types import NoneType, UnionType
from typing import Annotated, Any, Union, get_args, get_origin, get_type_hints

UNREAD: Any = object()
"""What a reader returns for a value it does not read plainly (typer coerces it, or words its error)."""

INTEGER = re.compile(r"[+-]?[0-9]{1,18}")
"""A whole number's text that ``int`` and typer read alike."""

NUMBER = re.compile(r"[+-]?(?:[0-9]{1,20}(?:\.[0-9]{0,20})?|\.[0-9]{1,20})(?:[eE][+-]?[0-9]{1,3})?")
"""A number's text that ``float`` and typer read alike (both round correctly); ``inf``, ``nan`` and the rest are
typer's."""

PLAIN_SETTINGS = {
    "parser": None,
    "clamp": False,
    "case_sensitive": True,
    "formats": None,
    "count": False,
    "resolve_path": False,
    "allow_dash": False,
    "path_type": None,
    "mode": None,
    "prompt": False,
}
"""``typer.Option``/``typer.Argument`` settings a plain reader leaves as typer's defaults; a parameter that sets one
otherwise is read by typer."""

Reader = Callable[[Any, Any], Any]
"""``read(value, ctx) -> the coerced value or UNREAD``."""


def reader(annotation: Any, *, multiple: bool) -> Reader | None:
    """The plain reader of a parameter annotated ``annotation`` (``Annotated[X, typer.Option(...)]``, ``X`` optional),
    or None when its type or settings are not plain (typer then reads it). ``multiple``: a repeatable option."""
    base, info = _unwrapped(annotation)
    if any(getattr(info, name, default) != default for name, default in PLAIN_SETTINGS.items()):
        return None
    if get_origin(base) is list and multiple:
        (item,) = get_args(base)
        one = _single(item, info)
        return None if one is None else _each(one, list)
    if get_origin(base) is tuple and not multiple:
        ones = [_single(item, info) for item in get_args(base)]
        return None if any(o is None for o in ones) else _tuple(ones)
    return None if multiple else _single(base, info)


def _unwrapped(annotation: Any) -> tuple[Any, Any]:
    """``Annotated[X | None, info]`` -> ``(X, info)`` (info None without one)."""
    info = None
    if get_origin(annotation) is Annotated:
        annotation, *extras = get_args(annotation)
        info = next((e for e in extras if hasattr(e, "param_decls")), None)
    if get_origin(annotation) in (Union, UnionType):
        kept = [a for a in get_args(annotation) if a is not NoneType]
        annotation = kept[0] if len(kept) == 1 else annotation
    return annotation, info


def _single(base: Any, info: Any) -> Reader | None:
    if base is str:
        return _text
    if base is int or base is float:
        low, high = getattr(info, "min", None), getattr(info, "max", None)
        return _number(base, low, high)
    if isinstance(base, type) and issubclass(base, Enum):
        return _choice(base)
    if base is Path:
        return _path(info)
    return None


def _text(value: Any, ctx: Any) -> Any:
    return value if isinstance(value, str) else UNREAD


def _number(kind: type, low: float | None, high: float | None) -> Reader:
    pattern = INTEGER if kind is int else NUMBER

    def read(value: Any, ctx: Any) -> Any:
        if type(value) is kind:
            number = value
        elif isinstance(value, str) and pattern.fullmatch(value):
            number = kind(value)
        else:
            return UNREAD
        if (low is not None and number < low) or (high is not None and number > high):
            return UNREAD
        return number

    return read


def _choice(enum: type[Enum]) -> Reader:
    def read(value: Any, ctx: Any) -> Any:
        if isinstance(value, enum):
            return value
        if not isinstance(value, str) or getattr(ctx, "token_normalize_func", None) is not None:
            return UNREAD
        return next((member for member in enum if str(member.value) == value), UNREAD)

    return read


def _path(info: Any) -> Reader:
    exists = getattr(info, "exists", False)
    file_okay, dir_okay = getattr(info, "file_okay", True), getattr(info, "dir_okay", True)
    readable, writable = getattr(info, "readable", True), getattr(info, "writable", False)

    def read(value: Any, ctx: Any) -> Any:
        if not isinstance(value, str | Path):
            return UNREAD
        path = Path(value)
        try:
            found = os.stat(path)
        except OSError:
            return UNREAD if exists else path
        except ValueError:  # a NUL in the path: typer's to word
            return UNREAD
        refused = (
            (not file_okay and stat.S_ISREG(found.st_mode))
            or (not dir_okay and stat.S_ISDIR(found.st_mode))
            or (readable and not os.access(path, os.R_OK))
            or (writable and not os.access(path, os.W_OK))
        )
        return UNREAD if refused else path

    return read


def _each(one: Reader, kind: type) -> Reader:
    def read(value: Any, ctx: Any) -> Any:
        if not isinstance(value, list | tuple):
            return UNREAD
        items = [one(v, ctx) for v in value]
        return UNREAD if any(i is UNREAD for i in items) else kind(items)

    return read


def _tuple(ones: list[Reader]) -> Reader:
    def read(value: Any, ctx: Any) -> Any:
        if not isinstance(value, list | tuple) or len(value) != len(ones):
            return UNREAD
        items = tuple(one(v, ctx) for one, v in zip(ones, value, strict=True))
        return UNREAD if any(i is UNREAD for i in items) else items

    return read


def plain_class(cls: type) -> type:
    """The subclass of the typer parameter class ``cls`` whose ``process_value`` reads a value with the reader the
    parameter holds (``param.plain``) when it can, else hands it to ``cls``'s (typer's coercion and its errors); a
    missing value of a required parameter is typer's too. (Made per class: a mixin base would change the layout
    of the parameter, whose class :func:`read_plainly` replaces.)"""
    if cls not in _PLAIN_CLASSES:

        def process_value(self: Any, ctx: Any, value: Any) -> Any:
            read = _absent(self) if value is None else self.plain(value, ctx)
            if read is UNREAD or (self.required and self.value_is_missing(read)):
                return cls.process_value(self, ctx, value)
            if self.callback is not None:
                read = self.callback(ctx, self, read)
            return read

        _PLAIN_CLASSES[cls] = type(f"Plain{cls.__name__}", (cls,), {"process_value": process_value})
    return _PLAIN_CLASSES[cls]


_PLAIN_CLASSES: dict[type, type] = {}


def _absent(param: Any) -> Any:
    """A parameter's value when nothing was given and it has no default, as typer has it: () if it takes several."""
    return () if (param.multiple or param.nargs == -1) else None


def read_plainly(param: Any, annotation: Any) -> None:
    """Give ``param`` (a typer option or argument) the plain reader of its ``annotation`` (None: not known) where it
    has one: a flag's is :func:`_flag` (typer's options ``--help``, ``--install-completion`` too); its class becomes
    :func:`plain_class`'s."""
    if type(param) in _PLAIN_CLASSES.values():
        return
    multiple = bool(getattr(param, "multiple", False))
    if getattr(param, "is_flag", False) and not getattr(param, "count", False) and not multiple:
        read: Reader | None = _flag
    else:
        read = None if annotation is None else reader(annotation, multiple=multiple)
    if read is None:
        return
    try:
        param.__class__ = plain_class(type(param))
    except TypeError:  # pragma: no cover - a parameter class whose layout a subclass changes (slots): typer's to read
        return
    param.plain = read


def _flag(value: Any, ctx: Any) -> Any:
    return value if isinstance(value, bool) else UNREAD


def read_command_plainly(command: Any, ctx: Any) -> None:
    """:func:`read_plainly` on every parameter of the typer ``command`` (those ``ctx`` adds too, ``--help``), by the
    annotations of the function it calls (typer wraps it with :func:`functools.update_wrapper`; none found: typer
    reads every value but the flags')."""
    function = unwrap(command.callback) if command.callback is not None else None
    try:
        hints = get_type_hints(function, include_extras=True) if function is not None else {}
    except (NameError, TypeError):  # pragma: no cover - annotations that do not resolve: typer's to read
        hints = {}
    for param in command.get_params(ctx):
        read_plainly(param, hints.get(param.name))
