"""Compiled-code helpers built on Numba's internals: a prefetch hint and robot kernels reached by address.

Imported only by :mod:`isocull._numba.compat`, which falls back to public equivalents when this module
cannot be imported (another Numba) or ``ISOCULL_PLAIN_NUMBA=1``. Private names used here: the
first-class function value's layout (``c_addr``, ``py_addr``, ``jit_addr``) and the helpers that find
those addresses (``numba.experimental.function_type._get_wrapper_address`` / ``_get_jit_address``),
``numba.core.cgutils``, and llvmlite's IR for the ``llvm.prefetch`` intrinsic (typed pointers).
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.experimental.function_type import _get_jit_address, _get_wrapper_address
from numba.extending import intrinsic

from isocull._numba.shape import KERNEL_TYPE, ShapeType, sv_signature

__all__ = ["KERNEL_REF", "addresses", "kernel_at", "prefetch_row", "svd_at"]

#: The compiled functions a task calls through pointers, as it receives them: the (C wrapper, Python
#: object, compiled function) addresses of the robot kernel's :data:`~isocull._numba.shape.KERNEL_SIGNATURE` overload and of
#: the general SVD path compiled for the task's shape (zeros for shapes that never take it), from which
#: :func:`kernel_at` and :func:`svd_at` rebuild the first-class function values.
KERNEL_REF = types.UniTuple(types.intp, 6)


@intrinsic
def prefetch_row(typingctx, arr, i):
    """Hint that row i of a 2-D float64 array is read soon (``llvm.prefetch`` of its first and
    last element: a pose row of 12 values spans two cache lines; C-contiguous arrays only, no hint
    for other layouts). A prefetch never faults and does not change any value.

    The workspace search visits poses in search order (:attr:`Workspace.order`: boundary
    first, coarse to fine), which jumps across a pose array of hundreds of MB (Table 5.5:
    5.7 M poses, 545 MB); each pose was a cache miss, ≈ 100 ns of a ≈ 400 ns certified pair.
    Prefetching a few poses ahead hides it. No effect on results.
    """
    if not (isinstance(arr, types.Array) and arr.ndim == 2):
        return None

    def codegen(context, builder, signature, args):
        aty = signature.args[0]
        if aty.layout != "C":  # a strided view: no hint (the poses are C-contiguous in every study)
            return context.get_dummy_value()
        ary = context.make_array(aty)(context, builder, args[0])
        i8p = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32]),
                                            "llvm.prefetch.p0i8")
        last = builder.sub(cgutils.unpack_tuple(builder, ary.shape, 2)[1], context.get_constant(types.intp, 1))
        for col in (context.get_constant(types.intp, 0), last):
            ptr = cgutils.get_item_pointer(context, builder, aty, ary, [args[1], col], wraparound=False,
                                           boundscheck=False)
            # read, keep in all cache levels (locality 3), data cache (1)
            builder.call(fn, [builder.bitcast(ptr, i8p), ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)])
        return context.get_dummy_value()

    return types.void(arr, i), codegen


def _function_value(context, builder, fnty, ref, first):
    """The first-class function value of type fnty from the addresses ref[first:first + 3]."""
    vp = context.get_value_type(types.voidptr)
    f = cgutils.create_struct_proxy(fnty)(context, builder)
    c_addr, py_addr, jit_addr = (builder.extract_value(ref, first + i) for i in range(3))
    f.c_addr = builder.inttoptr(c_addr, vp)
    f.py_addr = builder.inttoptr(py_addr, vp)
    f.jit_addr = builder.inttoptr(jit_addr, vp)
    return f._getvalue()


@intrinsic
def kernel_at(typingctx, ref):
    """The robot kernel (a :data:`KERNEL_TYPE` function value) from its addresses (:func:`addresses`).

    A task called with the kernel itself converts it to a function pointer on every call: Numba's
    unboxing of a first-class function calls back into Python twice (the compiled wrapper's and the
    function's address, each unpickling the signature), 49 µs per call, under the GIL; a sweep is 64
    tasks, a workspace search dozens. The addresses are what that unboxing finds, taken once per
    robot kernel; the value built here is the one it builds.
    """
    if ref != KERNEL_REF:
        return None

    def codegen(context, builder, signature, args):
        return _function_value(context, builder, KERNEL_TYPE, args[0], 0)

    return KERNEL_TYPE(ref), codegen


@intrinsic
def svd_at(typingctx, ref, sh):
    """The general SVD path compiled for the task's shape, as a function value, from its addresses.

    The tasks reach it through a pointer, as they reach the robot kernel: a task then compiles without it
    (no waiting for another process to compile it first, and no re-optimizing its code inside every task's
    module), and it is called only for the designs and poses the certificates leave, where one indirect
    call is noise (≈ 2 ns of ≈ 500).
    """
    if ref != KERNEL_REF or not isinstance(sh, ShapeType):
        return None
    fnty = types.FunctionType(sv_signature(sh))

    def codegen(context, builder, signature, args):
        return _function_value(context, builder, fnty, args[0], 3)

    return fnty(ref, sh), codegen


def addresses(fn, sig) -> tuple[int, int, int]:
    """(C wrapper, dispatcher object, compiled function) addresses of fn's overload for sig (compiled or loaded
    if needed): those Numba's own conversion of fn to a first-class function looks up
    (``numba.experimental.function_type``); valid while fn lives, in this process."""
    # by its argument types first: given the whole signature, Numba would compile (and cache) it anew under
    # that key, though an overload for these arguments is in the cache already
    fn.compile(sig.args)
    return _get_wrapper_address(fn, sig), id(fn), _get_jit_address(fn, sig)

