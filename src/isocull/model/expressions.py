"""Safe arithmetic expressions for derived parameters and constraints.

A study may write ``l2 = "max(abs(sqrt(x_max**2 + y**2) - l1), abs(y - l1)) + K"``
(eq. 5.23) or a constraint ``"l1 + l2 <= 10"``. Expressions are parsed with
:mod:`ast` and only numbers, parameter names, + − * / ** %, comparisons, ``and``,
``or``, ``not`` and the functions below are accepted; anything else is an
:class:`~isocull.errors.ExpressionError` naming the field. Accepted expressions
are compiled to a small postfix program (:func:`compile_program`) that the design
decoder interprets inside the compiled kernels (:func:`run_program`). Programs are
data, not code: a new study with new expressions reuses the engine already compiled
for its robot, instead of paying Numba's compilation again. A design is decoded once
per sweep, and the interpretation costs a few ns per operation; the commonest derived
parameters (a copy of another, or one of + − × ÷ of two) are one fused operation each.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Mapping, Sequence

import numpy as np
from numba import njit

from isocull.errors import ExpressionError

__all__ = ["CONSTANTS", "FUNCTIONS", "STACK", "compile_program", "evaluate", "run_program", "translate"]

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


def names_read(source: str) -> set[str]:
    """Every name an expression reads (function names included); empty if it does not parse (reported elsewhere)."""
    try:
        tree = ast.parse(str(source).strip(), mode="eval")
    except SyntaxError:
        return set()
    return {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}


def evaluate(source: str, values: Mapping[str, float], field: str = "expression", *, boolean: bool = False):
    """Evaluate an expression in plain Python (reference for the compiled path)."""
    names = sorted(values)
    code = translate(source, {n: i for i, n in enumerate(names)}, field, boolean=boolean)
    p = [float(values[n]) for n in names]
    return eval(code, {"math": math, "__builtins__": {"abs": abs, "min": min, "max": max, "float": float}}, {"p": p})


# -- postfix programs ------------------------------------------------------------
STACK = 64
_END, _CONST, _LOAD, _STORE = 0, 1, 2, 3
_ARITH = {ast.Add: 4, ast.Sub: 5, ast.Mult: 6, ast.Div: 7, ast.Pow: 8, ast.Mod: 9}
_NEG = 10
_CMP = {ast.Lt: 11, ast.LtE: 12, ast.Gt: 13, ast.GtE: 14, ast.Eq: 15, ast.NotEq: 16}
_AND, _OR, _NOT, _CHECK = 17, 18, 19, 20
_F1 = {"abs": 30, "sqrt": 31, "sin": 32, "cos": 33, "tan": 34, "asin": 35, "acos": 36, "atan": 37,
       "exp": 38, "log": 39, "floor": 40, "ceil": 41, "radians": 42, "degrees": 43}
_F2 = {"atan2": 50, "hypot": 51, "min": 52, "max": 53}
# fused forms of the commonest derived parameters (no stack): p[d] = p[a] (COPY a d) and
# p[d] = p[a] ∘ p[b] for ∘ in + − × ÷ (BIN ∘ a b d); one dispatch instead of three or four
_COPY, _BIN = 21, 22
_BIN_OPS = (4, 5, 6, 7)


def _parse(src: str, slots: Mapping[str, int], field: str, boolean: bool) -> ast.AST:
    """The expression's tree, after :func:`translate` has validated it (with clear errors) and the
    functions' argument counts have been checked."""
    translate(src, slots, field, boolean=boolean)
    tree = ast.parse(src.strip(), mode="eval").body
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            name = node.func.id  # type: ignore[attr-defined]
            if name in _F1 and len(node.args) != 1:
                raise ExpressionError(field, src, f"{name}() takes exactly one argument")
            if name in ("atan2", "hypot") and len(node.args) != 2:
                raise ExpressionError(field, src, f"{name}() takes exactly two arguments")
    return tree


class _Assembler:
    """A postfix program being built: its code, its constants and the stack depth (now, deepest)."""

    def __init__(self, slots: Mapping[str, int]):
        self.slots = slots
        self.code: list[int] = []
        self.consts: list[float] = []
        self.depth = 0
        self.deepest = 0

    def push(self, n: int = 1) -> None:
        self.depth += n
        self.deepest = max(self.deepest, self.depth)

    def constant(self, value: float) -> None:
        self.code.extend((_CONST, len(self.consts)))
        self.consts.append(value)
        self.push()

    def slot(self, node: ast.AST) -> int | None:
        """The parameter slot ``node`` reads, if it is a bare parameter name."""
        return self.slots[node.id] if isinstance(node, ast.Name) and node.id in self.slots else None

    def emit(self, node: ast.AST) -> None:
        """The stack code of an expression tree (one value left on the stack)."""
        code = self.code
        if isinstance(node, ast.Constant):
            self.constant(float(node.value))
        elif isinstance(node, ast.Name):
            if node.id in self.slots:
                code.extend((_LOAD, self.slots[node.id]))
                self.push()
            else:
                self.constant(float(eval(CONSTANTS[node.id])))
        elif isinstance(node, ast.BinOp):
            self.emit(node.left)
            self.emit(node.right)
            code.append(_ARITH[type(node.op)])
            self.push(-1)
        elif isinstance(node, ast.UnaryOp):
            self.emit(node.operand)
            if isinstance(node.op, ast.USub):
                code.append(_NEG)
            elif isinstance(node.op, ast.Not):
                code.append(_NOT)
        elif isinstance(node, ast.BoolOp):
            self.emit(node.values[0])
            for v in node.values[1:]:
                self.emit(v)
                code.append(_AND if isinstance(node.op, ast.And) else _OR)
                self.push(-1)
        elif isinstance(node, ast.Compare):
            self._compare(node)
        elif isinstance(node, ast.Call):
            self._call(node)
        else:  # pragma: no cover - translate() has already rejected it
            raise AssertionError(type(node).__name__)

    def _compare(self, node: ast.Compare) -> None:
        """``a < b <= c`` as ``(a < b) and (b <= c)``."""
        left = node.left
        for i, (op, right) in enumerate(zip(node.ops, node.comparators)):
            self.emit(left)
            self.emit(right)
            self.code.append(_CMP[type(op)])
            self.push(-1)
            if i:
                self.code.append(_AND)
                self.push(-1)
            left = right

    def _call(self, node: ast.Call) -> None:
        """A function of one argument, or one of two and more folded left (``min(a, b, c)``)."""
        name = node.func.id  # type: ignore[attr-defined]
        self.emit(node.args[0])
        if name in _F1:
            self.code.append(_F1[name])
            return
        for a in node.args[1:]:
            self.emit(a)
            self.code.append(_F2[name])
            self.push(-1)

    def assign(self, name: str, tree: ast.AST) -> None:
        """p[slot of name] = tree: fused (COPY, BIN) where it is a copy or one of + − × ÷ of two slots."""
        slots, code = self.slots, self.code
        if self.slot(tree) is not None:
            code.extend((_COPY, self.slot(tree), slots[name]))
        elif (isinstance(tree, ast.BinOp) and _ARITH[type(tree.op)] in _BIN_OPS
              and self.slot(tree.left) is not None and self.slot(tree.right) is not None):
            code.extend((_BIN, _ARITH[type(tree.op)], self.slot(tree.left), self.slot(tree.right), slots[name]))
        else:
            self.emit(tree)
            code.extend((_STORE, slots[name]))
            self.push(-1)

    def program(self, derived: Sequence[tuple[str, str]], constraints: Sequence[str], marks: list[int] | None) -> None:
        """One program: the derived assignments in order, then the constraint checks, then END."""
        for name, src in derived:
            if marks is not None:
                marks.append(len(self.code))
            self.assign(name, _parse(src, self.slots, f"design.derived.{name}", False))
        if marks is not None:
            marks.append(len(self.code))
        for i, src in enumerate(constraints):
            self.emit(_parse(src, self.slots, f"design.constraints[{i}]", True))
            self.code.append(_CHECK)
            self.push(-1)
        self.code.append(_END)


def compile_program(
    derived: Sequence[tuple[str, str]], constraints: Sequence[str], slots: Mapping[str, int],
    pcs: list[int] | None = None, more: Sequence[tuple[Sequence[tuple[str, str]], Sequence[str]]] = (),
) -> tuple[np.ndarray, np.ndarray]:
    """Compile derived assignments (in order) and constraints to (code int64[:], consts float64[:]).

    The program stores each derived value into its slot, then clears the feasibility
    flag if a constraint is false (NaN compares false, so a NaN makes a design infeasible).
    ``pcs``, if given, receives the code offset where each derived assignment starts and then
    where the constraints start: the program from such an offset on is a program too (the
    constants are indexed in the one ``consts`` array). Each (derived, constraints) of ``more``
    is compiled after the program's end as a program of its own, sharing ``consts``; ``pcs``
    then also receives where each begins.
    """
    asm = _Assembler(slots)
    asm.program(derived, constraints, pcs)
    for d2, c2 in more:
        if pcs is not None:
            pcs.append(len(asm.code))
        asm.program(d2, c2, None)
    if asm.deepest > STACK:
        raise ExpressionError("design", asm.deepest, f"expressions nest too deeply (stack {asm.deepest} > {STACK})")
    return np.array(asm.code, dtype=np.int64), np.array(asm.consts if asm.consts else [0.0], dtype=np.float64)


@njit(cache=True, error_model="numpy", inline="always")
def _basic(f, a, b):
    """a + b, a − b, a × b or a ÷ b for f = 4, 5, 6, 7 (the stack form's and the fused form's arithmetic)."""
    if f == 4:
        return a + b
    if f == 5:
        return a - b
    if f == 6:
        return a * b
    return a / b


@njit(cache=True, error_model="numpy")
def run_program(code, consts, p, stack):
    """Interpret a program over the parameter vector p; returns feasibility.

    One function on purpose, whatever its length: it is the compiled interpreter's dispatch loop
    (one ``while`` over the opcodes), run inside the engine's kernels for every decoded design, and
    splitting its branches into functions would put a call, or an inlining Numba may not do, in
    the hottest loop of the decoder."""
    ok = True
    sp = 0
    pc = 0
    while True:
        op = code[pc]
        pc += 1
        if op == 0:
            return ok
        if op == 22:  # _BIN: the same IEEE operation as the stack form
            p[code[pc + 3]] = _basic(code[pc], p[code[pc + 1]], p[code[pc + 2]])
            pc += 4
        elif op == 21:  # _COPY
            p[code[pc + 1]] = p[code[pc]]
            pc += 2
        elif op == 1:
            stack[sp] = consts[code[pc]]
            pc += 1
            sp += 1
        elif op == 2:
            stack[sp] = p[code[pc]]
            pc += 1
            sp += 1
        elif op == 3:
            sp -= 1
            p[code[pc]] = stack[sp]
            pc += 1
        elif op == 20:
            sp -= 1
            if not stack[sp] != 0.0:
                ok = False
        elif op == 10:
            stack[sp - 1] = -stack[sp - 1]
        elif op == 19:
            stack[sp - 1] = 1.0 if stack[sp - 1] == 0.0 else 0.0
        elif op >= 30 and op < 50:
            x = stack[sp - 1]
            if op == 30:
                r = abs(x)
            elif op == 31:
                r = math.sqrt(x) if x >= 0.0 else math.nan
            elif op == 32:
                r = math.sin(x)
            elif op == 33:
                r = math.cos(x)
            elif op == 34:
                r = math.tan(x)
            elif op == 35:
                r = math.asin(x) if abs(x) <= 1.0 else math.nan
            elif op == 36:
                r = math.acos(x) if abs(x) <= 1.0 else math.nan
            elif op == 37:
                r = math.atan(x)
            elif op == 38:
                r = math.exp(x)
            elif op == 39:
                r = math.log(x) if x > 0.0 else (math.nan if x < 0.0 or x != x else -math.inf)
            elif op == 40:
                r = math.floor(x) if x == x and abs(x) != math.inf else x
            elif op == 41:
                r = math.ceil(x) if x == x and abs(x) != math.inf else x
            elif op == 42:
                r = x * (math.pi / 180.0)
            else:
                r = x * (180.0 / math.pi)
            stack[sp - 1] = r
        else:
            sp -= 1
            b = stack[sp]
            a = stack[sp - 1]
            if op <= 7:
                r = _basic(op, a, b)
            elif op == 8:
                r = a**b
            elif op == 9:
                r = a % b if b != 0.0 else math.nan
            elif op == 11:
                r = 1.0 if a < b else 0.0
            elif op == 12:
                r = 1.0 if a <= b else 0.0
            elif op == 13:
                r = 1.0 if a > b else 0.0
            elif op == 14:
                r = 1.0 if a >= b else 0.0
            elif op == 15:
                r = 1.0 if a == b else 0.0
            elif op == 16:
                r = 1.0 if a != b else 0.0
            elif op == 17:
                r = 1.0 if (a != 0.0 and b != 0.0) else 0.0
            elif op == 18:
                r = 1.0 if (a != 0.0 or b != 0.0) else 0.0
            elif op == 50:
                r = math.atan2(a, b)
            elif op == 51:
                r = math.hypot(a, b)
            elif op == 52:
                r = a if a <= b else b
            else:
                r = a if a >= b else b
            stack[sp - 1] = r
