"""A Numba compiler pipeline for the engine's tasks: the default one plus copy propagation.

The engine's per-pair helpers are inlined at Numba IR level (``inline="always"``), and each
inlined call binds its array arguments to new variables; lowered as they stand, every such
binding is an atomic reference-count increment and decrement per pair (measured: 3× slower
per pair on the five-bar study, ≈ 25 atomic operations per pair). Numba's parallel pipeline
removes those copies (copy propagation and dead-code removal, :func:`numba.core.ir_utils.simplify`)
but also runs its parfor passes, whose cost grows superlinearly with the loop body (2.5 minutes
for the first compile). This pipeline runs the one simplification after type inference and
nothing else.
"""

from __future__ import annotations

from numba.core import ir_utils
from numba.core.compiler import CompilerBase, DefaultPassBuilder
from numba.core.compiler_machinery import FunctionPass, register_pass
from numba.core.typed_passes import NopythonTypeInference

__all__ = ["EnginePipeline"]


@register_pass(mutates_CFG=True, analysis_only=False)
class CopyPropagation(FunctionPass):
    """Copy propagation, dead-code removal and CFG simplification on the typed IR."""

    _name = "isocull_copy_propagation"

    def __init__(self):
        FunctionPass.__init__(self)

    def run_pass(self, state):
        ir_utils.simplify(state.func_ir, state.typemap, state.calltypes, state.metadata)
        return True


class EnginePipeline(CompilerBase):
    """Numba's nopython pipeline with :class:`CopyPropagation` after type inference."""

    def define_pipelines(self):
        pm = DefaultPassBuilder.define_nopython_pipeline(self.state)
        pm.add_pass_after(CopyPropagation, NopythonTypeInference)
        pm.finalize()
        return [pm]
