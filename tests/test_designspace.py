"""Lazy design-space indexing, ties, derived values, constraints and expression safety."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from isocull.model.designspace import Axis, DesignSpace, grid_values
from isocull.errors import ExpressionError, StudyError
from isocull.model.expressions import STACK, evaluate, names_read
from isocull.engine.pair import advance, decode_a, decode_next, digits_of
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
    from isocull.model import expressions as ex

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
    from isocull.engine.pair import advance, digits_of

    sz = np.array(sizes, dtype=np.int64)
    n = int(np.prod(sz)) if sizes else 1
    d0 = data.draw(st.integers(0, n - 1))
    dig = np.empty(len(sizes), dtype=np.int64)
    digits_of.py_func(d0, sz, dig)
    for d in range(d0, min(n, d0 + 60)):
        if d > d0:
            advance.py_func(sz, dig)
        assert tuple(dig) == (tuple(int(x) for x in np.unravel_index(d, sizes)) if sizes else ())


_DERIVED_CHOICES = ["a", "2*c", "a*b", "c + d", "sqrt(abs(b)) - a", "e / 3", "cos(d) * f + pi", "b"]
_CONSTRAINTS = ["a + b < 3.5", "d > -1", "c * a <= 2"]


def _sweep_decodes(n, alive, tail, tab, tsl, slots, sizes, offs, vals, template, sj_slot, sj_fixed, conv, code, consts):
    """Mismatches between kernels.decode_next over a sweep (dead designs skipped) and decode_a, design by design."""
    p = np.empty(template.shape[0])
    q = np.empty(template.shape[0])
    sjv = np.empty(sj_slot.shape[0])
    sjq = np.empty(sj_slot.shape[0])
    stk = np.empty(STACK)
    dig = np.empty(sizes.shape[0], dtype=np.int64)
    digits_of(0, sizes, dig)
    low = -1
    bad = 0
    for d in range(n):
        if d > 0:
            k = advance(sizes, dig)
            if k < low:
                low = k
        if not alive[d]:
            continue
        ok1 = decode_next(dig, low, tail, tab, tsl, slots, offs, vals, template, sj_slot, sj_fixed, conv, code, consts, p,
                          sjv, stk)
        low = sizes.shape[0]
        ok2 = decode_a(d, slots, sizes, offs, vals, template, sj_slot, sj_fixed, conv, code, consts, q, sjq, stk)
        for i in range(p.shape[0]):
            if not (p[i] == q[i] or (p[i] != p[i] and q[i] != q[i])):
                bad += 1
        for j in range(sjv.shape[0]):
            if not (sjv[j] == sjq[j] or (sjv[j] != sjv[j] and sjq[j] != sjq[j])):
                bad += 1
        if ok1 != ok2:
            bad += 1
    return bad


_SWEEP_DECODES = []  # compiled on first use (not cached: it inlines the engine's decoding)


@given(st.integers(1, 4), st.lists(st.sampled_from(_DERIVED_CHOICES), min_size=0, max_size=3),
       st.lists(st.sampled_from(_CONSTRAINTS), max_size=2), st.integers(0, 2**32 - 1))
def test_incremental_decode_equals_the_whole_decode(nax, derived_src, constraints, seed):
    """The sweep's decoding (kernels.decode_next: only the last axis's value, the derived values that
    read it and the constraints when only the last digit changed) gives every design the p, actuator
    scales and feasibility of the whole decode, with designs skipped as dead ones are, derived chains
    on the last axis, scale factors read from a derived slot and from the last axis, and a forward
    reference (no split)."""
    from numba import njit

    if not _SWEEP_DECODES:
        _SWEEP_DECODES.append(njit(error_model="numpy")(_sweep_decodes))  # as the engine: 1/0 = inf
    rng = np.random.default_rng(seed)
    names = ["a", "b", "c", "d"][:nax]
    axes = [Axis.of(n, np.round(rng.uniform(-1, 2, int(rng.integers(1, 4))), 2)) for n in names]
    free = [n for n in ("a", "b", "c", "d", "e") if n not in names]
    derived = dict(zip(free, derived_src))
    params = ["a", "b", "c", "d", "e", "f"]
    fixed = {n: 1.5 for n in params if n not in names and n not in derived}
    try:
        ds = DesignSpace.build(axes, params, fixed, derived, constraints)
    except (StudyError, ExpressionError):
        return  # e.g. a derived value reading a parameter that has none
    slots, sizes, offs, vals = ds.kernel_arrays()
    sj_slot = np.array([ds.slots["e"], -1, ds.slots[names[-1]]], dtype=np.int64)
    sj_fixed = np.array([1.0, 2.0, 1.0])
    alive = rng.random(ds.size) < 0.6
    tail = ds.code[ds.tail_pc:].copy() if ds.tail_pc >= 0 else ds.code[:0].copy()
    for conv in (0, 1):
        assert _SWEEP_DECODES[0](ds.size, alive, tail, np.ascontiguousarray(ds.tail_table), ds.tail_table_slots, slots,
                                 sizes, offs, vals, ds.template, sj_slot, sj_fixed, conv, ds.code, ds.consts) == 0
    forward = any(k in derived and free.index(k) >= free.index(t) for t, src in derived.items() for k in names_read(src)
                  if k in free)
    assert (ds.tail_pc == -1) == forward


def test_tail_split_keeps_the_order_and_refuses_forward_references():
    from isocull.model.designspace import tail_split

    d = (("l4", "L*l6"), ("eta2", "eta1"), ("l8", "L*l1"), ("x", "2*eta2"))
    assert tail_split(d, "eta1") == ([("l4", "L*l6"), ("l8", "L*l1")], [("eta2", "eta1"), ("x", "2*eta2")])
    assert tail_split((("a", "b"), ("b", "eta")), "eta") is None  # a reads b before it is assigned
    assert tail_split((("a", "a + 1"),), "eta") is None
    assert tail_split((), "eta") == ([], [])


def test_values_of_the_last_axis_alone_are_tabulated_once():
    """DesignSpace.tail_table: the tail's assignments reading only the last axis, fixed values and constants
    (a tie, a function of it, a chain of those) are its columns, row i at the last axis's i-th value, equal
    to the whole decode's; one reading another axis stays in the program (which runs after the table)."""
    axes = [Axis.of("a", [0.5, 1.0]), Axis.of("c", [0.1, 0.7, 1.3])]
    params = ["a", "b", "c", "d", "e", "f"]
    derived = {"b": "c", "d": "cos(b) * f + pi", "e": "a * d"}
    ds = DesignSpace.build(axes, params, {"f": 2.0}, derived, ["e < 100"])
    assert [n for n, i in ds.slots.items() if i in ds.tail_table_slots] == ["b", "d"]
    for d in range(ds.size):
        vals, _ok = ds.decode(d)
        row = ds.tail_table[ds.unravel(d)[-1]]
        assert list(row) == [vals["b"], vals["d"]]
    # the program after the table: e (it reads a) and the constraint
    tail = ds.code[ds.tail_pc:]
    assert tail[-1] == 0 and len(tail) > 1 and ds.tail_pc > 0
    plain = DesignSpace.build(axes, params, {"f": 2.0, "b": 0.0, "d": 0.0}, {"e": "a * c"})
    assert plain.tail_table.shape == (3, 0) and plain.tail_table_slots.shape == (0,)
