"""Parsing of ``robotctl ik``'s ``--method``, ``--fix`` and ``--option`` values; errors name the flag."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

from robotctl.errors import SpecError
from robotctl.notation import parse_number

if TYPE_CHECKING:
    from robotctl.end_effector import EndEffectorChoice


def parse_methods(text: str) -> list[str]:
    """``--method "ga,pso,gso"`` -> the list; an unknown name is an error that lists the known ones."""
    from robotctl.cli.app import parse_names
    from robotctl.ik import METHODS

    return parse_names(text, option="--method", kind="IK method", known=METHODS)


def parse_fix(items: Sequence[str]) -> dict[str, float]:
    """``--fix joint5=1.57 ...`` -> ``{"joint5": 1.57}``; values may use ``pi``."""
    return _key_values(items, "--fix", "joint=value, e.g. joint5=1.57", parse_number, value_required=True)


def fixed_joints(items: Sequence[str], default: Mapping[str, float]) -> dict[str, float] | None:
    """The held joints of ``--fix`` values: merged onto the robot's ``default`` (its ``ik_held_joints``);
    ``--fix none`` clears it.

    None (no ``--fix``): the solver's default.
    """
    if not items:
        return None
    base: dict[str, float] = dict(default)
    rest = []
    for item in items:
        if item.strip().lower() == "none":
            base = {}
        else:
            rest.append(item)
    base.update(parse_fix(rest))
    return base


def parse_options(items: Sequence[str]) -> dict[str, Any]:
    """``--option key=value ...`` -> a mapping; integers stay ints, other values are numbers (``pi`` allowed)."""
    return _key_values(items, "--option", "key=value, e.g. iterations=100", _option_value, value_required=False)


def _option_value(value: str) -> int | float:
    text = value.strip()
    return int(text) if text.lstrip("-").isdigit() else parse_number(text)


def _key_values(
    items: Sequence[str], flag: str, expected: str, parse: Callable[[str], Any], *, value_required: bool
) -> dict[str, Any]:
    """``key=value`` items of ``flag`` -> {key: parse(value)}; a malformed item is one line naming the flag."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or (value_required and not value.strip()):
            raise SpecError(f"{flag} {item!r}: expected {expected}")
        try:
            out[key.strip()] = parse(value)
        except ValueError as exc:
            raise SpecError(f"{flag} {item!r}: {exc}") from None
    return out


def parse_near(text: str) -> str | list[float]:
    """``--near``: a keyframe name or ``none`` (as it is), or ``q1,q2,...`` (rad, ``pi`` allowed) as the angles;
    resolved against the robot by :func:`robotctl.ik.near.preferred_pose`."""
    text = text.strip()
    if "," in text or text[:1].isdigit() or text[:1] in "-+.(" or text.startswith("pi"):
        try:
            return [parse_number(v) for v in text.split(",")]
        except ValueError as exc:
            raise SpecError(f"--near {text!r}: {exc}") from None
    return text


def end_effector_choice(
    site: str | None, body: str | None, offset: tuple[float, float, float] | None
) -> EndEffectorChoice | None:
    """``--site``, ``--body`` and ``--offset`` as the end effector to load (None: the default rule)."""
    from robotctl.end_effector import EndEffectorChoice

    if site is not None and body is not None:
        raise SpecError("--site, --body: give one of them (a site, or a body with an optional --offset)")
    if offset is not None and body is None:
        raise SpecError("--offset: for a --body end effector (a site is a point already)")
    if site is None and body is None:
        return None
    return EndEffectorChoice(site=site, body=body, offset=offset or (0.0, 0.0, 0.0))


def parse_orientation(text: str) -> list[float]:
    """``--orientation w,x,y,z`` (a quaternion) or ``roll,pitch,yaw`` (rad): the numbers (``pi`` allowed)."""
    parts = [p for p in text.replace(",", " ").split() if p]
    try:
        values = [parse_number(p) for p in parts]
    except ValueError as exc:
        raise SpecError(f"--orientation {text!r}: {exc}") from None
    if len(values) not in (3, 4):
        raise SpecError(f"--orientation {text!r}: expected w,x,y,z (a quaternion) or roll,pitch,yaw (rad)")
    return values
