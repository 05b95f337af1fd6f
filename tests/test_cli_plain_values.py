"""Every command's option values as robotctl reads them (robotctl.cli.plain_values) against typer's own reading.

The same command function is registered on a bare ``typer.Typer`` (typer's coercion of every value, robotctl's
names in the help) and
compared with robotctl's command on the same arguments: the parsed values (to their type and their repr:
``-0.0``, a ``Path``, an enum member) or the error message, for well-formed values, odd spellings and bad
ones of every option's type.
"""

from __future__ import annotations

import random
import typing
from pathlib import Path
from typing import Any

import pytest
import typer
from typer.core import TyperCommand
from typer.main import get_command

from robotctl.cli import app
from robotctl.cli.app import PlainMetavars
from robotctl.cli.plain_values import NUMBER, UNREAD, reader

INTEGERS = ["5", "0", "-3", "+3", "007", " 3", "3 ", "1_0", "3.0", "1e3", "abc", "", "0x10", "1", "2", "65535"]
INTEGERS += ["65536", "70000", "-1", "99999999999999999999", "123456789012345678", "١"]
NUMBERS = ["1e-9", "0.5", ".5", "1.", "-0", "-0.0", "+2", "1e400", "-1e-400", "inf", "nan", "1_0.5", "abc", ""]
NUMBERS += [" 1", "1e", "1.5e+3", "0.1000000000000000055511151231257827", "123456789012345678901", "1E-07", "١"]
TEXTS = ["x", "", "a b", "é", "gso,pso", "joint5=1.57", "--", "\udcff"]
CHOICES = ["local", "ray", "LOCAL", "slurm", ""]


def random_numbers(n: int, seed: int = 0) -> list[str]:
    """``n`` decimal texts of every shape :data:`NUMBER` reads (digits, point, exponent), seeded."""
    rng = random.Random(seed)
    out = []
    for _ in range(n):
        whole = "".join(rng.choice("0123456789") for _ in range(rng.randint(0, 19)))
        frac = "".join(rng.choice("0123456789") for _ in range(rng.randint(0, 19)))
        text = rng.choice(["", "-", "+"]) + whole + ("." + frac if frac or not whole else "")
        if rng.random() < 0.5:
            text += rng.choice("eE") + rng.choice(["", "-", "+"]) + str(rng.randint(0, 330))
        out.append(text)
    return out


class TyperReads(PlainMetavars, TyperCommand):
    """robotctl's command class without its plain reading: typer reads every value (the help's names alike)."""


def _commands() -> dict[str, tuple[Any, Any]]:
    """name -> (robotctl's command, the same function on a bare typer app, read by typer)."""
    group = get_command(app)
    out = {}
    for info in app.registered_commands:
        name = info.name or info.callback.__name__
        bare = typer.Typer()
        bare.command(name, cls=TyperReads)(info.callback)
        out[name] = (group.commands[name], get_command(bare))
    return out


COMMANDS = _commands()
POSITIONAL = {"sweep": ["asinh"], "run": ["nosuch.yaml"], "check": ["nosuch.yaml"], "view": ["x.rrd"],
              "init": ["nosuch-folder"]}  # fmt: skip
"""The required argument of the commands that take one (a path that does not exist)."""


def parsed(command: Any, args: list[str]) -> str:
    """The command's parsed values (their repr, sorted by name) or its error message."""
    try:
        ctx = command.make_context(command.name, list(args))
    except typer.Exit as exc:  # pragma: no cover - no option here exits
        return f"exit {exc.exit_code}"
    except Exception as exc:  # noqa: BLE001 - typer's usage errors (and only those) are expected
        return f"{type(exc).__name__}: {exc.format_message() if hasattr(exc, 'format_message') else exc}"
    return repr(sorted(ctx.params.items()))


def values_for(annotation: Any, tmp_path: Path) -> tuple[Any, list[str]]:
    """(the list or tuple type or None, the values to try) of a parameter annotated ``annotation``, by its type."""
    base = typing.get_args(annotation)[0]
    kind = next(a for a in (typing.get_args(base) or (base,)) if a is not type(None))
    origin = typing.get_origin(kind)
    item = typing.get_args(kind)[0] if origin in (list, tuple) else kind
    afile, adir = tmp_path / "a.yaml", tmp_path / "adir"
    afile.write_text("x: 1\n")
    adir.mkdir(exist_ok=True)
    singles = {
        int: INTEGERS,
        float: NUMBERS + random_numbers(40),
        str: TEXTS,
        Path: ["nosuch.yaml", str(afile), str(adir), "", "."],
    }.get(item, CHOICES)
    return origin, singles


def cases(command: Any, hints: dict[str, Any], tmp_path: Path) -> list[list[str]]:
    """Argument lists that try every option and argument of ``command`` but the flags, one at a time."""
    positional = POSITIONAL.get(command.name, [])
    out = [positional]  # every default
    for param in command.params:
        if getattr(param, "is_flag", False):
            continue
        origin, singles = values_for(hints[param.name], tmp_path)
        if param.param_type_name == "argument":
            out += [[v] for v in singles]
            continue
        flag = param.opts[0]
        if origin is tuple:
            out += [positional + [flag, v, "0.5", "-1"] for v in singles] + [positional + [flag, "1", "2", "3"]]
        elif origin is list:
            out += [positional + [flag, v] for v in singles] + [positional + [flag, singles[0], flag, singles[1]]]
        else:
            out += [positional + [flag, v] for v in singles]
    return out


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_every_option_value_is_read_as_typer_reads_it(name: str, tmp_path: Path) -> None:
    ours, bare = COMMANDS[name]
    hints = typing.get_type_hints(ours.callback.__wrapped__, include_extras=True)
    outcomes = {}
    for args in cases(ours, hints, tmp_path):
        outcomes[tuple(args)] = parsed(ours, args)
        assert outcomes[tuple(args)] == parsed(bare, args), args
    assert all(type(p).__name__.startswith("Plain") for p in ours.params)  # every value had a plain reader
    if name in ("ik", "tune", "sweep", "view"):  # values read and values refused both compared
        assert any(o.startswith("[") for o in outcomes.values()) and any(o.startswith("Bad") for o in outcomes.values())


def test_the_plain_readers_hand_odd_values_to_typer() -> None:
    """What the readers do not read (typer's to read or refuse) and what they do, on their own."""
    floats = reader(typing.Annotated[float, typer.Option("--x")], multiple=False)
    assert floats is not None
    assert floats("1e-9", None) == 1e-9 and floats("-0", None) == 0.0 and str(floats("-0", None)) == "-0.0"
    assert all(floats(v, None) is UNREAD for v in ("inf", "nan", " 1", "1_0", "0x1", "abc", ""))
    ranged = reader(typing.Annotated[int | None, typer.Option("--n", min=1, max=3)], multiple=False)
    assert ranged is not None
    assert ranged("2", None) == 2 and ranged("0", None) is UNREAD and ranged("4", None) is UNREAD
    assert reader(typing.Annotated[int, typer.Option("--n", clamp=True, min=1)], multiple=False) is None
    assert reader(typing.Annotated[Path, typer.Option("--p", resolve_path=True)], multiple=False) is None
    assert NUMBER.fullmatch("1.5e+300") and not NUMBER.fullmatch("1.5e+3000")
