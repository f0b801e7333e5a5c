"""The design matrix's shape as a compile-time constant of the engine's tasks, and the kernel types.

Public Numba extension API only (:mod:`numba.extending`): a :class:`Shape` is passed to a task as its
first argument, and its Numba type, :class:`ShapeType`, carries m, n and the scaling kind, so a task is
compiled per shape. With Numba's internals available the engine's pipeline turns ``sh.m`` / ``sh.n`` into
constants before dead-branch pruning (:class:`isocull._numba.pipeline.BindShape`); without them
(``ISOCULL_PLAIN_NUMBA=1``) the attributes are still constants to LLVM (they are read off the type).
"""

from __future__ import annotations

from dataclasses import dataclass

from numba import types
from numba.extending import NativeValue, models, overload_attribute, register_model, typeof_impl, unbox

__all__ = ["KERNEL_SIGNATURE", "KERNEL_TYPE", "Shape", "ShapeType", "sv_signature"]

#: The type of every robot matrix kernel: kernel(p, x, out) -> distance (see :mod:`isocull.robots.base`).
KERNEL_SIGNATURE = types.float64(types.float64[::1], types.float64[::1], types.float64[:, ::1])
#: A robot kernel as a first-class function value.
KERNEL_TYPE = types.FunctionType(KERNEL_SIGNATURE)


# -- the matrix shape as a compile-time constant ------------------------------------------------
#
# The engine's tasks are compiled once per design-matrix shape (m × n): a task's first argument is a
# Shape, whose Numba type carries m and n, and :class:`BindShape` turns ``sh.m`` / ``sh.n`` into
# constants before Numba prunes dead branches. Every branch on the shape in the task and in the
# helpers inlined into it (``if m == 2 and n == 2``, ``if m >= n``, the certificates' ``m >= 4``) is
# then decided at compile time: a task holds only its shape's code paths (the other shapes' closed
# forms, transposes and certificates are neither typed nor lowered), and LLVM sees constant loop
# bounds everywhere (a 6 × 6 Gram matrix is unrolled as before, without a hand-written 6 × 6 copy).


@dataclass(frozen=True)
class Shape:
    """The shape (m rows, n columns) of a design matrix, passed to the engine's tasks (its type is the constant).

    ``general``: the normalization is a full task matrix T(x) (an end-effector frame or a rotated S'_R),
    not none or a diagonal one in the base frame; the tasks compile only the path their studies take
    (the general one is ≈ 2.4 s of a 6 × 6 first compile, and most studies never run it).
    """

    m: int
    n: int
    general: bool = False


class ShapeType(types.Type):
    """Numba type of a :class:`Shape`: the values themselves (a task compiled for it knows m, n and the scaling kind)."""

    def __init__(self, m: int, n: int, general: bool = False) -> None:
        self.m = int(m)
        self.n = int(n)
        self.general = bool(general)
        super().__init__(name=f"Shape({self.m}, {self.n}{', general' if self.general else ''})")


@typeof_impl.register(Shape)
def _typeof_shape(val, c):
    return ShapeType(val.m, val.n, val.general)


register_model(ShapeType)(models.OpaqueModel)


@unbox(ShapeType)
def _unbox_shape(typ, obj, c):
    return NativeValue(c.context.get_dummy_value())  # nothing at run time: the type is the value


def _shape_attribute(name):
    def typer(sh):
        v = getattr(sh, name)
        return lambda sh: v

    overload_attribute(ShapeType, name)(typer)


for _a in ("m", "n", "general"):  # sh.m, sh.n, sh.general outside the engine's pipeline (and in its own, before BindShape)
    _shape_attribute(_a)


def sv_signature(shape_type):
    """The signature of the general SVD path compiled for a task's ShapeType (:func:`isocull.engine.tasks.sv_task`),
    which the tasks call through a pointer: (σ_min, σ_max) of (sh, G, m, n, A, diag, off)."""
    f1, f2 = types.float64[::1], types.float64[:, ::1]
    return types.UniTuple(types.float64, 2)(shape_type, f2, types.int64, types.int64, f2, f1, f1)
