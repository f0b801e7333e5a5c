"""Safe arithmetic expressions for derived parameters and constraints.

A study may write ``l2 = "max(abs(sqrt(x_max**2 + y**2) - l1), abs(y - l1)) + K"``
(eq. 5.23) or a constraint ``"l1 + l2 <= 10"``. Expressions are parsed with
:mod:`ast` and only numbers, parameter names, + − * / ** %, comparisons, ``and``,
``or``, ``not`` and the functions below are accepted; anything else is an
:class:`~isocull.errors.ExpressionError` naming the field. Accepted expressions
are translated to Python source over a parameter vector ``p`` and compiled by
Numba into the design decoder, so they cost nothing per evaluation beyond their
arithmetic.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Mapping

from isocull.errors import ExpressionError

__all__ = ["FUNCTIONS", "CONSTANTS", "translate", "evaluate"]

FUNCTIONS = {
    "abs": "abs",
    "sqrt": "math.sqrt",
    "sin": "math.sin",
    "cos": "math.cos",
    "tan": "math.tan",
    "asin": "math.asin",
    "acos": "math.acos",
    "atan": "math.atan",
    "atan2": "math.atan2",
    "exp": "math.exp",
    "log": "math.log",
    "floor": "math.floor",
    "ceil": "math.ceil",
    "hypot": "math.hypot",
    "radians": "math.radians",
    "degrees": "math.degrees",
    "min": "min",
    "max": "max",
}
CONSTANTS = {"pi": repr(math.pi), "e": repr(math.e)}

_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**", ast.Mod: "%"}
_CMPOPS = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!="}


def translate(source: str, slots: Mapping[str, int], field: str, *, boolean: bool = False) -> str:
    """Translate an expression into Python source that reads ``p[slot]`` for each name.

    Args:
        source: the user's expression.
        slots: parameter name → index in the parameter vector.
        field: dotted study path, for error messages.
        boolean: True for a constraint (must be a comparison or a logical combination).
    """
    if not isinstance(source, str) or not source.strip():
        raise ExpressionError(field, source, "expected a non-empty expression string")
    try:
        tree = ast.parse(source.strip(), mode="eval")
    except SyntaxError as exc:
        raise ExpressionError(field, source, f"syntax error: {exc.msg}") from None

    def bad(node: ast.AST, what: str) -> ExpressionError:
        return ExpressionError(field, source, f"{what} is not allowed in an expression")

    def tr(node: ast.AST) -> str:
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                raise bad(node, f"the constant {node.value!r}")
            if not math.isfinite(float(node.value)):
                raise ExpressionError(field, source, "constants must be finite")
            return repr(float(node.value))
        if isinstance(node, ast.Name):
            if node.id in slots:
                return f"p[{slots[node.id]}]"
            if node.id in CONSTANTS:
                return CONSTANTS[node.id]
            raise ExpressionError(
                field, source, f"unknown name {node.id!r}; known: " + ", ".join(sorted(slots)) + ", pi, e"
            )
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            return f"({tr(node.left)} {_BINOPS[type(node.op)]} {tr(node.right)})"
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            return f"({'-' if isinstance(node.op, ast.USub) else '+'}{tr(node.operand)})"
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not):
            return f"(not {tr(node.operand)})"
        if isinstance(node, ast.BoolOp):
            op = " and " if isinstance(node.op, ast.And) else " or "
            return "(" + op.join(tr(v) for v in node.values) + ")"
        if isinstance(node, ast.Compare) and all(type(o) in _CMPOPS for o in node.ops):
            parts = [tr(node.left)]
            for op, right in zip(node.ops, node.comparators):
                parts.append(_CMPOPS[type(op)])
                parts.append(tr(right))
            return "(" + " ".join(parts) + ")"
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and not node.keywords:
            name = node.func.id
            if name not in FUNCTIONS:
                raise ExpressionError(
                    field, source, f"unknown function {name!r}; allowed: " + ", ".join(sorted(FUNCTIONS))
                )
            if name in ("min", "max"):
                if len(node.args) < 2:
                    raise ExpressionError(field, source, f"{name}() needs at least two arguments")
                out = tr(node.args[0])
                for a in node.args[1:]:
                    out = f"{FUNCTIONS[name]}({out}, {tr(a)})"
                return out
            if name in ("floor", "ceil"):
                return f"float({FUNCTIONS[name]}({', '.join(tr(a) for a in node.args)}))"
            return f"{FUNCTIONS[name]}({', '.join(tr(a) for a in node.args)})"
        raise bad(node, type(node).__name__)

    body = tree.body
    is_bool = isinstance(body, (ast.Compare, ast.BoolOp)) or (
        isinstance(body, ast.UnaryOp) and isinstance(body.op, ast.Not)
    )
    if boolean and not is_bool:
        raise ExpressionError(field, source, "a constraint must be a comparison such as 'l1 + l2 <= 10'")
    if not boolean and is_bool:
        raise ExpressionError(field, source, "expected an arithmetic expression, not a comparison")
    return tr(body)


def evaluate(source: str, values: Mapping[str, float], field: str = "expression", *, boolean: bool = False):
    """Evaluate an expression in plain Python (reference for the compiled path)."""
    names = sorted(values)
    code = translate(source, {n: i for i, n in enumerate(names)}, field, boolean=boolean)
    p = [float(values[n]) for n in names]
    return eval(code, {"math": math, "__builtins__": {"abs": abs, "min": min, "max": max, "float": float}}, {"p": p})
