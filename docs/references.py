"""The reference pages, generated from the program itself when the site is built (an MkDocs hook).

A page holds a line ``<!-- reference: NAME -->``; :func:`on_page_markdown` replaces it with
:data:`RENDERERS` ``[NAME]()``:

- ``cli``: every command of the Typer app that ``pyproject.toml``'s ``[project.scripts]`` names,
  walked as the click command tree Typer builds (``typer.main.get_command``): usage, help text and
  each parameter's help record, the very strings ``robotctl COMMAND --help`` prints;
- ``spec``: every section model reachable from :class:`robotctl.Spec`, one table each: key, type,
  default and the field's ``description``;
- ``api``: the public names (``__all__``) of the ``robotctl`` package and of its subpackages, as
  mkdocstrings ``:::`` directives on the modules that define them, found at build time.

Nothing lists a command, a model or a module path by hand, so renames in the code need no edit
here. The functions take no MkDocs objects and return Markdown, so tests can call them.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
import tomllib
import types
import typing
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
"""The repository: ``pyproject.toml`` and the ``robotctl`` package."""

MARKER = re.compile(r"^<!-- reference: (?P<name>[a-z]+) -->$", re.MULTILINE)
"""The line a page holds where a generated reference goes."""

ROLE = re.compile(r":(?:func|class|mod|meth|attr|data|exc|obj):`(~?)([^`]+)`")
"""A Sphinx cross-reference role in a docstring (``:func:`x```), shown as code (``~``: the last name)."""

RENDERED_ROLE = re.compile(r":(?:func|class|mod|meth|attr|data|exc|obj):<code>(~?)([^<]+)</code>")
"""The same role as mkdocstrings renders it from a docstring."""


def on_page_markdown(markdown: str, **_: Any) -> str:
    """MkDocs event: every reference marker of a page replaced by its generated Markdown."""

    def render(match: re.Match[str]) -> str:
        name = match["name"]
        if name not in RENDERERS:
            from mkdocs.exceptions import PluginError

            raise PluginError(f"<!-- reference: {name} -->: no such reference; known: {', '.join(RENDERERS)}")
        return RENDERERS[name]()

    return MARKER.sub(render, markdown)


def on_page_content(html: str, **_: Any) -> str:
    """MkDocs event: the Sphinx roles of the docstrings mkdocstrings rendered, shown as plain code."""
    return RENDERED_ROLE.sub(lambda m: f"<code>{_role_target(m)}</code>", html)


def _role_target(match: re.Match[str]) -> str:
    """What a role shows: its target, or with ``~`` the target's last name."""
    return match[2].rsplit(".", 1)[-1] if match[1] else match[2]


def plain(text: str) -> str:
    """Docstring prose as Markdown: roles as code, ``<`` and ``>`` outside code escaped, ``|`` escaped."""
    text = ROLE.sub(lambda m: f"`{_role_target(m)}`", text)
    parts = re.split(r"(`+[^`]*`+)", text)  # code spans stay as they are
    parts = [p if p.startswith("`") else p.replace("<", "&lt;").replace(">", "&gt;") for p in parts]
    return "".join(parts).replace("|", "\\|")


def cell(text: str) -> str:
    """:func:`plain` on one line, for a table cell."""
    return plain(" ".join(text.split()))


def code(text: str) -> str:
    """``text`` as an inline code span, whatever backticks it holds."""
    return f"`` {text} ``" if "`" in text else f"`{text}`"


# --- the command line -------------------------------------------------------------------------------


def cli_app() -> Any:
    """The Typer app of the ``robotctl`` script, as ``pyproject.toml``'s ``[project.scripts]`` names it."""
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    module, _, attribute = scripts["robotctl"].partition(":")
    return getattr(importlib.import_module(module), attribute)


def cli_reference() -> str:
    """Markdown for every command of the app: usage, help and a table of its arguments and options."""
    import typer

    root = typer.main.get_command(cli_app())
    context = root.context_class(root, info_name="robotctl", **root.context_settings)
    return "\n".join(_command_section(root, context, level=2))


def _command_section(command: Any, context: Any, *, level: int) -> Iterator[str]:
    """The section of one command (or group, then its commands, one heading level down)."""
    path = context.command_path
    yield f"{'#' * level} `{path}`\n"
    yield f"```\n{command.get_usage(context).strip()}\n```\n"
    if command.help:
        yield plain(inspect.cleandoc(command.help).split("\f")[0]) + "\n"
    records = [r for r in (p.get_help_record(context) for p in command.get_params(context)) if r is not None]
    if records:  # hidden parameters have no record
        yield "| argument or option | what it does |\n|---|---|"
        yield from (f"| {code(declaration)} | {cell(text)} |" for declaration, text in records)
        yield ""
    for name in getattr(command, "list_commands", lambda _: [])(context):
        sub = command.get_command(context, name)
        if sub is not None and not sub.hidden:
            sub_context = command.context_class(sub, info_name=name, parent=context, **sub.context_settings)
            yield from _command_section(sub, sub_context, level=level + 1)


# --- the spec ---------------------------------------------------------------------------------------

WORDS = {bool: "true / false", int: "whole number", float: "number", str: "text", Path: "path", Any: "any"}
"""YAML words for the scalar types of spec fields."""


def spec_reference() -> str:
    """Markdown: one section per spec section model, reached from :class:`robotctl.Spec` field by field."""
    from robotctl import Spec

    titles = {model: _title(path, model) for path, model in spec_sections(Spec)}
    out: list[str] = []
    for model, (heading, anchor, _) in titles.items():
        out.append(f"## {heading} {{#{anchor}}}\n")
        if model.__doc__ and model.__doc__ is not getattr(model.__mro__[1], "__doc__", None):
            out.append(plain(inspect.cleandoc(model.__doc__)) + "\n")
        out.append("| key | type | default | what it is |\n|---|---|---|---|")
        for name, field in spec_fields(model):
            bounds = _bounds(field.metadata)
            out.append(
                f"| `{name}` | {_type_text(field.annotation, titles)}{(' ' + bounds) if bounds else ''} "
                f"| {_default_text(field)} | {cell(field.description or '')} |"
            )
        out.append("")
    return "\n".join(out)


def spec_fields(model: Any) -> Iterator[tuple[str, Any]]:
    """The keys a spec section accepts, with their pydantic fields (excluded fields are no keys)."""
    for name, field in model.model_fields.items():
        if field.exclude is not True:
            yield name, field


def spec_sections(root: Any, path: str = "spec", seen: set[Any] | None = None) -> Iterator[tuple[str, Any]]:
    """``(path, model)`` for ``root`` and every section model inside its fields, depth first, each once.

    The path is how a spec names the section: ``robot.payload``, ``controllers[]`` (an item of a
    list), ``sweep.vary.<key>`` (a value of a mapping). The root's path is ``spec``.
    """
    seen = set() if seen is None else seen
    if root in seen:
        return
    seen.add(root)
    yield path, root
    for name, field in spec_fields(root):
        prefix = name if path == "spec" else f"{path}.{name}"
        for suffix, inner in _models_in(field.annotation):
            yield from spec_sections(inner, prefix + suffix, seen)


def _models_in(annotation: Any, suffix: str = "") -> Iterator[tuple[str, Any]]:
    """The pydantic models inside a type, with how a path reaches them (``[]`` list item, ``.<key>`` value)."""
    from pydantic import BaseModel

    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        yield suffix, annotation
        return
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is typing.Annotated:
        yield from _models_in(args[0], suffix)
    elif origin in (list, tuple):
        for arg in args:
            yield from _models_in(arg, suffix + "[]")
    elif origin is dict:
        yield from _models_in(args[1], suffix + ".<key>")
    else:
        for arg in args:
            yield from _models_in(arg, suffix)


def _title(path: str, model: Any) -> tuple[str, str, str]:
    """A section's heading, its anchor, and the short label links to it show.

    A model picked by its ``kind`` (the task kinds) is named by the kind: ``task`` (kind: ``setpoint``).
    """
    kind = model.model_fields.get("kind")
    tag = kind.default if kind is not None and isinstance(kind.default, str) and path != "controllers[]" else None
    anchor = "spec-" + re.sub(r"[^a-z0-9]+", "-", f"{path} {tag or ''}".lower()).strip("-")
    if path == "spec":
        return "the top level", "spec-top", "top level"
    if tag:
        return f"`{path}` (kind: `{tag}`)", anchor, tag
    return f"`{path}`", anchor, path


def _type_text(annotation: Any, titles: dict[Any, tuple[str, str, str]]) -> str:
    """A field's type in YAML words: ``number``, ``list of number``, ``'as_is' | 'torque'``, a section link."""
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if annotation in titles:
        _, anchor, label = titles[annotation]
        return f"[`{label}`](#{anchor})"
    if origin is typing.Annotated:
        return _type_text(args[0], titles)
    if origin is typing.Literal:
        return " \\| ".join(f"`{a}`" for a in args)
    if origin in (typing.Union, types.UnionType):
        texts = [_type_text(a, titles) for a in args if a is not type(None)]
        return " or ".join(dict.fromkeys(texts)) + (" or `null`" if type(None) in args else "")
    if origin is list:
        return f"list of {_type_text(args[0], titles)}"
    if origin is tuple:
        return "[" + ", ".join(_type_text(a, titles) for a in args) + "]"
    if origin is dict:
        return f"mapping of {_type_text(args[0], titles)} to {_type_text(args[1], titles)}"
    return WORDS.get(annotation, getattr(annotation, "__name__", str(annotation)))


def _bounds(metadata: list[Any]) -> str:
    """A field's numeric and length constraints (``>= 0``, ``at least 1 item``) as a short text."""
    words = []
    for item in metadata:
        for attribute, sign in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
            if getattr(item, attribute, None) is not None:
                words.append(f"{sign} {getattr(item, attribute):g}")
        low, high = getattr(item, "min_length", None), getattr(item, "max_length", None)
        if low and low == high:
            words.append(f"exactly {low}")
        else:
            words += [f"at least {low}"] if low else []
            words += [f"at most {high}"] if high else []
        if getattr(item, "pattern", None):
            words.append(f"matching {code(item.pattern)}")
    return f"({', '.join(words)})" if words else ""


def _default_text(field: Any) -> str:
    """The default as YAML would write it, ``required``, or ``its defaults`` for a section."""
    from pydantic import BaseModel

    if field.is_required():
        return "required"
    value = field.get_default(call_default_factory=True)
    if isinstance(value, BaseModel):
        return "its defaults"
    if value is None:
        return "`null`"
    if isinstance(value, bool):
        return f"`{str(value).lower()}`"
    if value == "":
        return '`""`'
    return code(str(value))


# --- the Python API ---------------------------------------------------------------------------------

HIDDEN_PACKAGES = ("cli",)
"""Subpackages documented elsewhere: the command line has its own reference."""


def api_reference() -> str:
    """mkdocstrings directives: the ``robotctl`` package's public names, then each subpackage's.

    Only classes and functions are listed (their docstrings say what they do); an object exported
    by several packages is documented at the first.
    """
    import robotctl

    out = [_directive("robotctl", "robotctl", 2, members=False)]
    done: set[int] = set()
    out += _members(robotctl, done)
    for info in pkgutil.iter_modules(robotctl.__path__):
        if not info.ispkg or info.name in HIDDEN_PACKAGES or info.name.startswith("_"):
            continue
        package = importlib.import_module(f"robotctl.{info.name}")
        if not getattr(package, "__all__", None):
            continue
        out.append(_directive(package.__name__, package.__name__, 2, members=False))
        out += _members(package, done)
    return "\n".join(out)


def _members(package: types.ModuleType, done: set[int]) -> list[str]:
    """Directives for the classes and functions of ``package.__all__``, by the module that defines each."""
    out = []
    for name in sorted(getattr(package, "__all__", []), key=lambda n: (not isinstance(getattr(package, n), type), n)):
        obj = getattr(package, name)
        if isinstance(obj, types.ModuleType) and callable(obj):  # robotctl.tune, robotctl.sweep: the command's call
            obj = obj.function
        if not (inspect.isclass(obj) or inspect.isfunction(obj)) or id(obj) in done:
            continue
        done.add(id(obj))
        out.append(_directive(f"{obj.__module__}.{obj.__qualname__}", f"{package.__name__}.{name}", 3))
    return out


def _directive(identifier: str, heading: str, level: int, *, members: bool = True) -> str:
    """One mkdocstrings block: ``identifier`` rendered under the heading ``heading`` at ``level``."""
    label = heading if not members else heading.rsplit(".", 1)[-1]  # a package by its full name, a member by its own
    options = [f"heading: {heading!r}", f"toc_label: {label!r}", f"heading_level: {level}"]
    if not members:
        options.append("members: false")
    return f"::: {identifier}\n    options:\n" + "".join(f"      {o}\n" for o in options)


RENDERERS: dict[str, Callable[[], str]] = {"cli": cli_reference, "spec": spec_reference, "api": api_reference}
"""Reference name (in the page's marker) -> the function that writes it."""
