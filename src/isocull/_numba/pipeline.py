"""A Numba compiler pipeline for the engine's tasks: the default one plus copy propagation.

The engine's per-pair helpers are inlined at Numba IR level (``inline="always"``), and each
inlined call binds its array arguments to new variables; lowered as they stand, every such
binding is an atomic reference-count increment and decrement per pair (measured: 3× slower
per pair on the five-bar study, ≈ 25 atomic operations per pair). Numba's parallel pipeline
removes those copies (copy propagation and dead-code removal, :func:`numba.core.ir_utils.simplify`)
but also runs its parfor passes, whose cost grows superlinearly with the loop body (2.5 minutes
for the first compile). This pipeline runs the one simplification after type inference (once
Numba has stripped the SSA phi nodes: :class:`EnginePipeline`) and nothing else.

Two of Numba's IR passes cost the engine's first compile more than they need to, and this
pipeline runs versions of them with the same output and without their quadratic copying: the
copy propagation's data flow (:func:`copy_propagate`) and the copy of each inlined helper's IR
(:class:`InlineHelpers`). The compiled code is Numba's (``tests/test_pipeline.py`` compares the
LLVM IR; the design-sweep task's is the same too). Measured 2026-12-17 on the design-sweep task,
empty cache, 2-core VM: 18.1–19.1 s → 15.0 s with the first, 12.6–14.4 s with both (its
inlining pass 5.8 → 1.1 s, copy propagation 2.9 → 0.6 s).
"""

from __future__ import annotations

import contextlib
import copy

from numba.core import inline_closurecall, ir, ir_utils
from numba.core.compiler import CompilerBase, DefaultPassBuilder
from numba.core.compiler_machinery import FunctionPass, register_pass
from numba.core.typed_passes import NopythonTypeInference, PreLowerStripPhis
from numba.core.untyped_passes import InlineInlinables, IRProcessing

from isocull._numba.shape import ShapeType

__all__ = ["BindShape", "CopyPropagation", "EnginePipeline", "InlineHelpers"]


@register_pass(mutates_CFG=False, analysis_only=False)
class BindShape(FunctionPass):
    """``sh.m`` / ``sh.n`` / ``sh.general`` of a :class:`ShapeType` argument become constants, before the
    dead-branch pruning.

    Numba prunes a branch whose condition compares constants (:func:`numba.core.analysis.dead_branch_prune`,
    which follows assignments back to a constant); an argument's value is not one, even when its type
    determines it. With the shape read as constants at the top of a task, the pruning after the helpers
    are inlined removes every branch on the shape in them as well.
    """

    _name = "isocull_bind_shape"

    def __init__(self):
        FunctionPass.__init__(self)

    def run_pass(self, state):
        func_ir = state.func_ir
        changed = False
        for blk in func_ir.blocks.values():
            for st in blk.body:
                if not (isinstance(st, ir.Assign) and isinstance(st.value, ir.Expr) and st.value.op == "getattr"
                        and st.value.attr in ("m", "n", "general")):
                    continue
                d = ir_utils.guard(ir_utils.get_definition, func_ir, st.value.value)
                if isinstance(d, ir.Arg) and isinstance(state.args[d.index], ShapeType):
                    st.value = ir.Const(getattr(state.args[d.index], st.value.attr), st.value.loc)
                    func_ir._definitions[st.target.name] = [st.value]
                    changed = True
        return changed


@register_pass(mutates_CFG=True, analysis_only=False)
class CopyPropagation(FunctionPass):
    """Copy propagation, dead-code removal and CFG simplification on the typed IR."""

    _name = "isocull_copy_propagation"

    def __init__(self):
        FunctionPass.__init__(self)

    def run_pass(self, state):
        if any(isinstance(st, ir.Assign) and isinstance(st.value, ir.Expr) and st.value.op == "phi"
               for blk in state.func_ir.blocks.values() for st in blk.body):
            PreLowerStripPhis().run_pass(state)  # simplify is not phi-aware: see EnginePipeline
        simplify(state.func_ir, state.typemap, state.calltypes, state.metadata)
        return True


def copy_propagate(blocks, typemap):
    """The copies live into and out of each block: :func:`numba.core.ir_utils.copy_propagate`'s data flow.

    The same fixed-point iteration (in_b = ∩ out_p over the predecessors p, out_b = gen_b ∪ (in_b − kill_b))
    in the same block order, so the same result; the convergence test compares snapshots taken as set
    copies, where Numba's deep-copies the whole table every round. Its entries are pairs of variable names
    (immutable), so a set copy is a deep copy; the deep copies were 3 of the design-sweep task's 21 s.
    """
    cfg = ir_utils.compute_cfg_from_blocks(blocks)
    entry = cfg.entry_point()
    gen, _all, kill, in_copies, out_copies = ir_utils.init_copy_propagate_data(blocks, entry, typemap)
    preds = {label: [p for p, _ in cfg.predecessors(label)] for label in blocks if label != entry}

    def snapshot():
        return {k: set(v) for k, v in out_copies.items()}

    old, new = None, snapshot()
    while old != new:
        for label, ps in preds.items():
            cur = out_copies[ps[0]].copy()
            for q in ps:
                cur &= out_copies[q]
            in_copies[label] = cur
            out_copies[label] = gen[label] | (cur - kill[label])
        old, new = new, snapshot()
    return in_copies, out_copies


def simplify(func_ir, typemap, calltypes, metadata):
    """:func:`numba.core.ir_utils.simplify` (copy propagation, dead code, CFG) with :func:`copy_propagate`."""
    in_cps, _ = copy_propagate(func_ir.blocks, typemap)
    names = ir_utils.get_name_var_table(func_ir.blocks)
    saved = ir_utils.apply_copy_propagate(func_ir.blocks, in_cps, names, typemap, calltypes)
    metadata.setdefault("var_rename_map", {}).update(ir_utils.restore_copy_var_names(func_ir.blocks, saved, typemap))
    ir_utils.remove_dead(func_ir.blocks, func_ir.arg_names, func_ir, typemap)
    func_ir.blocks = ir_utils.simplify_CFG(func_ir.blocks)


class _BlockCopier:
    """Numba's ``copy`` module as :mod:`numba.core.inline_closurecall` sees it while :class:`InlineHelpers` runs.

    Inlining copies the helper's IR block by block (``copy.deepcopy(block)``, each with a fresh memo),
    and every block drags the whole variable scope of the helper into its copy: blocks × variables,
    quadratic in the helper's size. Here consecutive blocks of one scope share one copy of it (as the
    blocks of the original IR share the original); the copy is remade when the scope changes (another
    IR, or a variable added). And a block of the copy just made is not copied again: Numba's ``inline_ir``
    copies the helper's IR, then copies that copy as an "unmutated original" to return, which the inlining
    pass discards (``InlineInlinables._do_work``; the copier is active only while that pass runs). That
    second copy was half of the pass's copying: ≈ 0.3 s of a 6 × 6 design-sweep task's compile
    (2026-12-18, docs/benchmarks.md). Everything else is :mod:`copy` itself.
    """

    def __init__(self):
        self._last = None  # (scope, its variable count, its copy); holding the scope keeps its id unique

    def deepcopy(self, x, memo=None):
        if memo is None and isinstance(x, ir.Block) and isinstance(x.scope, ir.Scope):
            sc = x.scope
            if self._last is not None and sc is self._last[2]:
                return x  # the copy of a copy just made: the discarded "original" of inline_ir
            state = len(sc.localvars._con)  # a redefinition defines a new variable, so this changes too
            last = self._last
            if last is None or last[0] is not sc or last[1] != state:
                last = self._last = (sc, state, copy.deepcopy(sc))
            memo = {id(sc): last[2]}
        return copy.deepcopy(x, memo)

    def __getattr__(self, name):
        return getattr(copy, name)


@contextlib.contextmanager
def _shared_scope_copies():
    """Inlining with :class:`_BlockCopier` (Numba compiles under a global lock: no other compile sees it)."""
    if getattr(inline_closurecall, "copy", None) is not copy:  # another Numba layout: leave it alone
        yield
        return
    inline_closurecall.copy = _BlockCopier()
    try:
        yield
    finally:
        inline_closurecall.copy = copy


@register_pass(mutates_CFG=True, analysis_only=False)
class InlineHelpers(InlineInlinables):
    """Numba's ``inline="always"`` pass, copying each helper's IR in linear time (:class:`_BlockCopier`)."""

    _name = "isocull_inline_helpers"

    def run_pass(self, state):
        with _shared_scope_copies():
            return super().run_pass(state)


class EnginePipeline(CompilerBase):
    """Numba's nopython pipeline with :class:`BindShape`, :class:`InlineHelpers`, and :class:`CopyPropagation`
    after type inference.

    The simplification runs after Numba has turned the SSA form's phi nodes back into assignments
    (``PreLowerStripPhis``, the pass after type inference), as in Numba's parallel pipeline. Run on
    the SSA form it miscompiles: ``simplify_CFG`` merges blocks without updating the phis that name
    them, and the stripped phis then lose the assignment on the merged edge (found 2026-12-17: an
    accumulator that is reset per outer iteration, ``s = 0.0`` before an inner loop, kept its
    value from the previous iteration once constant sizes let the blocks merge;
    ``tests/test_pipeline.py``). :class:`CopyPropagation` strips phis itself if it ever sees any.
    """

    def define_pipelines(self):
        pm = DefaultPassBuilder.define_nopython_pipeline(self.state)
        for i, (cls, desc) in enumerate(pm.passes):
            if cls is InlineInlinables:
                pm.passes[i] = (InlineHelpers, desc)
        after = PreLowerStripPhis if any(cls is PreLowerStripPhis for cls, _ in pm.passes) else NopythonTypeInference
        pm.add_pass_after(CopyPropagation, after)
        pm.add_pass_after(BindShape, IRProcessing)
        pm.finalize()
        return [pm]
