"""How users write numbers in specs and on the command line: arithmetic on ``pi`` (``pi/4``, ``-0.5*pi``)."""

from __future__ import annotations

import ast
import math
import operator

_BINARY = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv}
_UNARY = {ast.UAdd: operator.pos, ast.USub: operator.neg}


def parse_number(text: str) -> float:
    """Evaluate a number written as arithmetic on ``pi`` (``"pi/4"``, ``"-0.5*pi"``, ``"1e-3"``).

    Only numbers, ``pi``, ``+ - * /`` and parentheses are allowed, and the value must be finite
    (``1e309`` or ``1e308 * 10`` overflow); anything else raises ValueError.
    """

    shown = repr(text if len(text) <= 40 else text[:37] + "...")

    def ev(node: ast.AST) -> float:
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
            return float(node.value)
        if isinstance(node, ast.Name) and node.id == "pi":
            return math.pi
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            return _BINARY[type(node.op)](ev(node.left), ev(node.right))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
            return _UNARY[type(node.op)](ev(node.operand))
        raise ValueError(f"{shown} is not a number (allowed: numbers, pi, + - * / and parentheses)")

    try:
        value = ev(ast.parse(text.strip(), mode="eval"))
    except (SyntaxError, ZeroDivisionError, RecursionError, MemoryError) as exc:
        raise ValueError(f"{shown} is not a number ({exc.__class__.__name__})") from None
    except OverflowError:
        value = math.inf
    if not math.isfinite(value):
        raise ValueError(f"{shown} is not a finite number (it overflows floating point)")
    return value
