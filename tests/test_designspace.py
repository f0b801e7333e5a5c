"""Lazy design-space indexing, ties, derived values, constraints and expression safety."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from isocull.designspace import Axis, DesignSpace, grid_values
from isocull.errors import ExpressionError, StudyError
from isocull.expressions import evaluate
from isocull.robots import margin_forearm


def _space(**kw):
    axes = [Axis.range("l1", 1, 2, 0.5), Axis.of("l2", [3.0, 4.0]), Axis.of("Q", [0.5, 1.0, 2.0])]
    return DesignSpace.build(axes, ["l1", "l2", "l5", "Q", "K"], {"K": 0.4}, **kw)


def test_decode_is_mixed_radix_last_axis_fastest():
    """Design d decodes like itertools.product over the axes (the tie order)."""
    ds = _space(derived={"l5": "l2"})
    assert ds.size == 3 * 2 * 3
    for d, (a, b, c) in enumerate(itertools.product([1.0, 1.5, 2.0], [3.0, 4.0], [0.5, 1.0, 2.0])):
        vals, ok = ds.decode(d)
        assert ok and (vals["l1"], vals["l2"], vals["Q"], vals["l5"]) == (a, b, c, b)
        assert ds.index_of({"l1": a, "l2": b, "Q": c}) == d


def test_derived_5_23_and_constraints():
    """A derived (5.23) forearm and a constraint evaluate as in Python."""
    ds = _space(derived={"l5": "max(abs(sqrt(5**2 + 2**2) - l1), abs(2 - l1)) + K"}, constraints=["l1 + l5 <= 6"])
    for d in range(ds.size):
        vals, ok = ds.decode(d)
        assert vals["l5"] == pytest.approx(margin_forearm(vals["l1"], 5, 2, 0.4))
        assert ok == (vals["l1"] + vals["l5"] <= 6)


@given(st.floats(0.0, 10.0), st.floats(0.1, 10.0))
def test_program_equals_python(a, b):
    """The compiled postfix program computes what Python computes."""
    exprs = ["a * b - a / b", "hypot(a, b) + atan2(a, b)", "min(a, b, 3) ** 2", "floor(a) % 3 + ceil(b)", "-a + cos(b) * exp(-b)"]
    for e in exprs:
        ds = DesignSpace.build([Axis.of("a", [a])], ["a", "b", "c"], {"b": b}, derived={"c": e})
        vals, _ = ds.decode(0)
        ref = evaluate(e, {"a": a, "b": b})
        assert vals["c"] == pytest.approx(ref, rel=1e-12, abs=1e-12)


def test_expression_errors_name_the_field():
    """Unknown names, functions and non-arithmetic syntax are rejected with the field."""
    for bad, msg in [("l1 + zz", "unknown name 'zz'"), ("__import__('os')", "unknown function"), ("l1.real", "Attribute"),
                     ("l1 if l2 else 0", "IfExp"), ("[l1]", "List")]:
        with pytest.raises(ExpressionError, match="design.derived.l5") as ei:
            _space(derived={"l5": bad})
        assert msg in str(ei.value)
    with pytest.raises(ExpressionError, match="comparison"):
        _space(constraints=["l1 + l2"])


def test_grid_values_are_exact_decimals_and_validated():
    """0.1 steps land on 0.1·k; step ≤ 0, min > max and NaN are named errors."""
    v = grid_values("x", 2.0, 8.0, 0.1)
    assert len(v) == 61 and v[13] == 3.3 and v[-1] == 8.0
    assert len(grid_values("x", 1.0, 20.0, 0.01)) == 1901
    for args, field in [((0, 1, 0), "x.step"), ((0, 1, -1), "x.step"), ((2, 1, 0.1), "x.min"), ((math.nan, 1, 0.1), "x.min")]:
        with pytest.raises(StudyError, match=field):
            grid_values("x", *args)


def test_unknown_and_missing_parameters():
    """Axes must name parameters, every parameter needs a value."""
    with pytest.raises(StudyError, match="design.axes.zz"):
        DesignSpace.build([Axis.of("zz", [1.0])], ["l1"], {})
    with pytest.raises(StudyError, match="without a value"):
        DesignSpace.build([Axis.of("l1", [1.0])], ["l1", "l2"], {})
    with pytest.raises(StudyError, match="values"):
        Axis.of("l1", [])
    big = [Axis.of(f"p{i}", np.arange(1000.0)) for i in range(3)]
    ds = DesignSpace.build(big, [f"p{i}" for i in range(3)], {})
    assert ds.size == 10**9  # never materialized
    assert ds.decode(10**9 - 1)[0] == {"p0": 999.0, "p1": 999.0, "p2": 999.0}


_SPECIAL = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, -0.0, 1e-310, 1e308]))


@given(_SPECIAL, _SPECIAL)
def test_fused_program_forms_equal_the_stack_forms(a, b):
    """A copy and a ± × ÷ of two parameters run as one fused operation, bit for bit what the stack form gives."""
    from isocull import expressions as ex

    slots = {"a": 0, "b": 1, "c": 2}
    for src, op in (("a + b", 4), ("a - b", 5), ("a * b", 6), ("a / b", 7), ("b", None)):
        code, consts = ex.compile_program([("c", src)], [], slots)
        assert code[0] == (ex._BIN if op else ex._COPY)  # fused
        stack = [ex._LOAD, 0, ex._LOAD, 1, op, ex._STORE, 2, ex._END] if op else [ex._LOAD, 1, ex._STORE, 2, ex._END]
        fused, plain = np.array([a, b, 0.0]), np.array([a, b, 0.0])
        ex.run_program(code, consts, fused, np.empty(ex.STACK))
        ex.run_program(np.array(stack, dtype=np.int64), consts, plain, np.empty(ex.STACK))
        assert fused.tobytes() == plain.tobytes(), src
    code, _ = ex.compile_program([("c", "2 * a"), ("a", "sqrt(b)")], ["a < c"], slots)
    assert code[0] == ex._CONST  # other forms keep the stack program


@given(st.lists(st.integers(1, 7), min_size=0, max_size=5), st.data())
def test_odometer_digits_equal_division(sizes, data):
    """Counting a range of designs' digits (the sweep's and feasibility loop's decoding) gives their mixed-radix digits."""
    from isocull.kernels import advance, digits_of

    sz = np.array(sizes, dtype=np.int64)
    n = int(np.prod(sz)) if sizes else 1
    d0 = data.draw(st.integers(0, n - 1))
    dig = np.empty(len(sizes), dtype=np.int64)
    digits_of.py_func(d0, sz, dig)
    for d in range(d0, min(n, d0 + 60)):
        if d > d0:
            advance.py_func(sz, dig)
        assert tuple(dig) == (tuple(int(x) for x in np.unravel_index(d, sizes)) if sizes else ())
