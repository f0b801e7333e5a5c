"""The engine's compiler pipeline (isocull._numba.pipeline): its faster passes give Numba's own results."""

from __future__ import annotations

import re

import numpy as np
from numba import njit
from numba.core import ir, ir_utils
from numba.core.compiler import Compiler, CompilerBase, DefaultPassBuilder
from numba.core.compiler_machinery import FunctionPass, register_pass
from numba.core.typed_passes import PreLowerStripPhis

from isocull._numba import pipeline as _pipeline
from isocull._numba.pipeline import EnginePipeline
from isocull.engine.certify import gram_diag_into


@njit(inline="always")
def _helper(a, i, s):
    t = 0.0
    for j in range(a.shape[1]):
        if a[i, j] > s:
            t += a[i, j]
        else:
            t -= s
    return t


@njit(inline="always")
def _outer(a, s):
    tot = 0.0
    for i in range(a.shape[0]):
        tot += _helper(a, i, s) if i % 2 == 0 else -_helper(a, i, 2.0 * s)
    return tot


def _task(a, b, s):
    x = _outer(a, s)
    y = b
    z = y
    if x > 0.0:
        z = a
    return x + _outer(z, -s) + _helper(y, 0, s)


_SEEN: list[bool] = []


@register_pass(mutates_CFG=False, analysis_only=True)
class _CompareCopyPropagation(FunctionPass):
    _name = "isocull_test_compare_copy_propagation"

    def __init__(self):
        FunctionPass.__init__(self)

    def run_pass(self, state):
        ours = _pipeline.copy_propagate(state.func_ir.blocks, state.typemap)
        numbas = ir_utils.copy_propagate(state.func_ir.blocks, state.typemap)
        _SEEN.append(ours == numbas and any(ours[1].values()))
        return False


@register_pass(mutates_CFG=True, analysis_only=False)
class _NumbaSimplify(FunctionPass):
    _name = "isocull_test_numba_simplify"

    def __init__(self):
        FunctionPass.__init__(self)

    def run_pass(self, state):
        ir_utils.simplify(state.func_ir, state.typemap, state.calltypes, state.metadata)
        return True


class _Reference(CompilerBase):
    """Numba's default pipeline with its own simplify where EnginePipeline runs its own (after the phis are stripped)."""

    def define_pipelines(self):
        pm = DefaultPassBuilder.define_nopython_pipeline(self.state)
        pm.add_pass_after(_CompareCopyPropagation, PreLowerStripPhis)
        pm.add_pass_after(_NumbaSimplify, _CompareCopyPropagation)
        pm.finalize()
        return [pm]


def _llvm(pipeline) -> str:
    fn = njit(pipeline_class=pipeline)(_task)
    a = np.arange(12.0).reshape(3, 4)
    fn(a, a.copy(), 1.5)
    text = "\n".join(fn.inspect_llvm().values())
    for pat, rep in ((r"\$\d+", "$"), (r"_\d+(?=\W)", "_"), (r"B\d+v\d+", "Bv"), (r"\bB\d+", "B"),
                     (r"%\.\d+", "%."),
                     (r"_v\d+_", "_v_"), (r"\s*;.*", ""),
                     (r"\[\d+ x i8\]", "[n x i8]")):  # counters (names, labels, values), comments
        text = re.sub(pat, rep, text)
    return text


def test_copy_propagate_matches_numba():
    _SEEN.clear()
    njit(pipeline_class=_Reference)(_task)(np.ones((2, 3)), np.ones((2, 3)), 0.5)
    assert _SEEN and all(_SEEN)


def test_engine_pipeline_gives_numbas_code():
    ours = _llvm(EnginePipeline)
    assert ours == _llvm(_Reference)
    assert ours != _llvm(Compiler)  # the comparison sees what the simplification changes


def test_block_copier_is_restored_and_falls_back():
    from numba.core import inline_closurecall
    import copy

    assert inline_closurecall.copy is copy
    with _pipeline._shared_scope_copies():
        assert isinstance(inline_closurecall.copy, _pipeline._BlockCopier)
        assert inline_closurecall.copy.copy is copy.copy  # everything else is the copy module
    assert inline_closurecall.copy is copy
    inline_closurecall.copy = object()  # another Numba layout: left alone
    try:
        sentinel = inline_closurecall.copy
        with _pipeline._shared_scope_copies():
            assert inline_closurecall.copy is sentinel
    finally:
        inline_closurecall.copy = copy


def _constant_sizes(a, out):
    k, _lo, _hi, tot = gram_diag_into(a, 4, 4, out)  # constant sizes: the branches fold and their blocks merge
    return tot


def test_simplification_after_the_phis_are_gone():
    """Copy propagation with Numba's simplify_CFG on SSA phis miscompiled this (each entry the running sum).

    ``isocull.engine.svd.gram_diag_into`` called with literal sizes, as the certificates call it for 6 × 6; the
    old pass placement gave the diagonal [c0, c0 + c1, c0 + c1 + c2, …] for column sums of squares c.
    """
    a = np.random.default_rng(3).standard_normal((4, 4))
    want = (a * a).sum(axis=0)
    for pipeline in (EnginePipeline, Compiler):
        out = np.zeros((4, 4))
        tot = njit(pipeline_class=pipeline)(_constant_sizes)(a, out)
        np.testing.assert_allclose(np.diag(out), want, rtol=1e-14)
        assert abs(tot - want.sum()) < 1e-12


def test_copy_propagation_sees_no_phi_nodes():
    seen = []

    class Probe(_pipeline.CopyPropagation):
        def run_pass(self, state):
            seen.append(sum(isinstance(st, ir.Assign) and isinstance(st.value, ir.Expr) and st.value.op == "phi"
                            for blk in state.func_ir.blocks.values() for st in blk.body))
            return super().run_pass(state)

    original = _pipeline.CopyPropagation
    _pipeline.CopyPropagation = register_pass(mutates_CFG=True, analysis_only=False)(Probe)
    try:
        njit(pipeline_class=EnginePipeline)(_constant_sizes)(np.ones((4, 4)), np.zeros((4, 4)))
    finally:
        _pipeline.CopyPropagation = original
    assert seen == [0]  # it ran once, after Numba turned the phis back into assignments


# -- the matrix shape as a compile-time constant (BindShape) ---------------------------------------

@njit(inline="always")
def _by_shape(m, n):
    if m == 2 and n == 2:
        return _marker_2x2(1.0)
    if m >= 4 and n >= 4:
        return _marker_big(1.0)
    return -1.0


@njit
def _marker_2x2(x):
    return x + 2.0


@njit
def _marker_big(x):
    return x + 4.0


def _shape_task(sh, x):
    m = sh.m
    n = sh.n
    return _by_shape(m, n) + x * m + n


def test_the_shape_is_a_constant_and_other_shapes_code_is_compiled_out():
    """In the engine's pipeline a task compiled for Shape(m, n) keeps only that shape's branches: the
    other shapes' callees are not even typed (so not compiled). Outside it, sh.m / sh.n are constants too."""
    from numba import typeof, types

    from isocull._numba.shape import Shape

    ours = njit(pipeline_class=EnginePipeline)(_shape_task)
    plain = njit(_shape_task)
    for m, n, want in ((2, 2, 3.0), (6, 6, 5.0), (3, 3, -1.0), (6, 5, 5.0)):
        sh = Shape(m, n)
        for f in (ours, plain):
            assert f(sh, 0.5) == want + 0.5 * m + n, (m, n)
        llvm = ours.inspect_llvm((typeof(sh), types.float64))
        assert ("_marker_2x2" in llvm) == ((m, n) == (2, 2)), (m, n)
        assert ("_marker_big" in llvm) == (m >= 4 and n >= 4), (m, n)


@njit
def _marker_general(x):
    return x + 8.0


@njit(inline="always")
def _by_kind(general, x):
    if general:
        return _marker_general(x)
    else:
        return x


def _kind_task(sh, x):
    general = sh.general
    return _by_kind(general, x)


def test_the_scaling_kind_is_a_constant_too():
    """Shape.general (a full task matrix T(x), not a diagonal one in the base frame) is bound like m and n: a
    task compiled without it holds no general-scaling code; the two kinds are two types (two compiled tasks)."""
    from numba import typeof, types

    from isocull._numba.shape import Shape

    ours = njit(pipeline_class=EnginePipeline)(_kind_task)
    for general in (False, True):
        sh = Shape(6, 6, general)
        assert ours(sh, 1.0) == (9.0 if general else 1.0)
        llvm = ours.inspect_llvm((typeof(sh), types.float64))
        assert ("_marker_general" in llvm) == general
    assert typeof(Shape(6, 6)) != typeof(Shape(6, 6, True)) and typeof(Shape(6, 6)) == typeof(Shape(6, 6, False))


def test_shape_of_a_problem_says_whether_its_scaling_is_general():
    """engine.shape_of: general for an end-effector frame or a rotated S'_R; not for none or a diagonal S_T."""
    from isocull.engine import inputs_of, shape_of
    from isocull.study import Problem, parse_study

    base = {"robot": "planar-rr", "matrix": "jacobian", "design": {"axes": {"l1": {"values": [1.0, 2.0]},
                                                                            "l2": {"values": [1.0]}}},
            "workspace": {"axes": {"x": {"values": [0.5]}, "y": {"values": [1.0]}}}}
    kinds = {}
    for name, scaling in (("none", {}), ("diagonal", {"task": [1.0, 2.0]}),
                          ("rotated", {"task": [1.0, 2.0], "task_rotation_deg": 30.0})):
        p = Problem.from_study(parse_study({**base, "scaling": scaling}))
        kinds[name] = shape_of(inputs_of(p)).general
        assert p.normalization.general == kinds[name]
    assert kinds == {"none": False, "diagonal": False, "rotated": True}
