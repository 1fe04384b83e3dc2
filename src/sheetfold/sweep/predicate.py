"""A bisection's predicate: a Python-style expression over a case's results row (column
names, constants, comparisons, and/or/not, arithmetic), checked before it is evaluated."""

from __future__ import annotations

import ast
import math
from typing import Any

from .errors import SweepError

_ALLOWED = (ast.Expression, ast.BoolOp, ast.And, ast.Or, ast.UnaryOp, ast.Not, ast.USub,
            ast.UAdd, ast.Compare, ast.Eq, ast.NotEq, ast.Lt, ast.LtE, ast.Gt, ast.GtE, ast.In,
            ast.NotIn, ast.BinOp, ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow, ast.Name,
            ast.Load, ast.Constant, ast.Tuple, ast.List)


def check_predicate(text: str) -> ast.Expression:
    """Parse a predicate: comparisons, and/or/not, arithmetic, column names, constants."""
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError as e:
        raise SweepError("bisect.predicate", text, "a Python-style expression", str(e)) from None
    for node in ast.walk(tree):
        if not isinstance(node, _ALLOWED):
            raise SweepError("bisect.predicate", text,
                             "an expression of column names, constants, comparisons, "
                             "and/or/not and arithmetic", f"{type(node).__name__} not allowed")
    return tree


class Undefined(Exception):
    """The predicate needs a value the case does not have (failed case, no fold analysis)."""


def evaluate(text: str, row: dict[str, Any]) -> bool:
    """Evaluate a predicate on a results row; :class:`Undefined` if a needed value is missing."""
    tree = check_predicate(text)
    env = {}
    for n in ast.walk(tree):
        if isinstance(n, ast.Name):
            v = row.get(n.id)
            if v is None or (isinstance(v, float) and math.isnan(v)) or v == "":
                raise Undefined(n.id)
            env[n.id] = v
    code = compile(tree, "<predicate>", "eval")
    return bool(eval(code, {"__builtins__": {}}, env))  # noqa: S307 - checked AST above
