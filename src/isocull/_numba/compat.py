"""Numba's internals in one switchable place: each private name isocull uses, and its public fallback.

The engine is fastest with things Numba offers only through private names. All of them are imported by
the one ``try`` below (from :mod:`isocull._numba.pipeline`, :mod:`isocull._numba.intrinsics` and
:mod:`isocull._numba.cache`); if that fails (another Numba), or ``ISOCULL_PLAIN_NUMBA=1`` is set, every
one falls back to Numba's public API, with the same results (``tests/test_plain_numba.py``):

=========================  ==========================================  =======================================
what                       with Numba's internals (default)            public fallback (plain mode)
=========================  ==========================================  =======================================
the tasks' pipeline        :class:`~isocull._numba.pipeline.EnginePipeline`:  Numba's default nopython pipeline
                           the shape bound as constants, copy
                           propagation, linear-time inlining
robot kernel, general SVD  function values rebuilt from addresses     first-class function values passed as
                           (:func:`~isocull._numba.intrinsics.kernel_at`)  arguments (converted per call)
pose prefetch              ``llvm.prefetch`` intrinsic                none
on-disk cache              stamped with every engine source file      ``cache=True``: keyed on each
                           (:mod:`isocull._numba.cache`)                   function's own file
compile plan               child processes compile what the cache     this process compiles, in turn
                           lacks (read through the cache's internals)
=========================  ==========================================  =======================================

Plain mode is slower (docs/benchmarks.md gives the figures) and, with ``cache=True`` keyed on each file
alone, an edit to a module the engine inlines from another file needs the cache folder cleared. Nothing
else in isocull imports ``numba.core``, ``llvmlite`` or a private Numba name.
"""

from __future__ import annotations

import contextlib
import os
import warnings

from numba import njit, types

from isocull._numba.shape import KERNEL_SIGNATURE, KERNEL_TYPE, sv_signature

__all__ = ["PLAIN", "WHY", "compiling", "is_compiled", "kernel_at", "kernel_ref", "kernel_ref_type", "load_cached", "parallel_compile",
           "prefetch_row", "stamp", "stamp_engine_module", "stamp_kernel", "stamp_module", "svd_at", "task"]


def _plain_requested() -> bool:
    return os.environ.get("ISOCULL_PLAIN_NUMBA", "").strip() not in ("", "0")


#: Whether the public fallbacks are in use, and why.
PLAIN = _plain_requested()
WHY = "ISOCULL_PLAIN_NUMBA is set" if PLAIN else ""
if not PLAIN:
    try:  # every private name, at once
        from isocull._numba import cache as _cache
        from isocull._numba import intrinsics as _intrinsics
        from isocull._numba.pipeline import EnginePipeline as _EnginePipeline
    except Exception as exc:  # noqa: BLE001 - any failure means: this Numba is not the one tested
        PLAIN = True
        WHY = f"this Numba lacks an internal isocull uses ({type(exc).__name__}: {exc})"
        warnings.warn(f"isocull: {WHY}; using Numba's public API only (slower, same results)", RuntimeWarning,
                      stacklevel=2)

_TASK_OPTIONS = dict(cache=True, error_model="numpy", nogil=True)


def task(fn):
    """Compile ``fn`` as an engine task (lazily, per signature): nogil, cached, the engine's pipeline."""
    if PLAIN:
        return njit(**_TASK_OPTIONS)(fn)
    return njit(**_TASK_OPTIONS, pipeline_class=_EnginePipeline)(fn)


@contextlib.contextmanager
def compiling():
    """Around a task's compilation: plain mode's first-class function arguments are an experimental Numba
    feature, and Numba says so once per compile; the warning is expected there and silenced."""
    if not PLAIN:
        yield
        return
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="First-class function type feature is experimental")
        yield


def parallel_compile() -> bool:
    """Whether missing tasks may be compiled in child processes (the plan reads the disk cache's internals)."""
    return not PLAIN


def is_compiled(fn) -> bool:
    """Whether a dispatcher holds a compiled (or loaded) overload."""
    return bool(fn.signatures)


def stamp(dispatcher, sources) -> None:
    """Key a dispatcher's disk cache on ``sources`` too (plain mode: its own file only)."""
    if not PLAIN:
        _cache.enable(dispatcher, sources)


def stamp_module(namespace: dict, sources) -> None:
    """:func:`stamp` every caching dispatcher of a module."""
    if not PLAIN:
        _cache.stamp_module(namespace, sources)


def stamp_engine_module(namespace: dict) -> None:
    """:func:`stamp_module` with every source file the engine's compiled code depends on."""
    if not PLAIN:
        _cache.stamp_module(namespace, _cache.engine_sources())


def stamp_kernel(kernel) -> None:
    """Key a robot kernel's cache on its own file and every engine and robot source."""
    if not PLAIN:
        _cache.stamp_kernel(kernel)


def load_cached(fn, sig) -> bool:
    """Whether fn for sig is compiled or in the disk cache (and then loaded); plain mode: unknown, False."""
    return False if PLAIN else _cache.load_cached(fn, sig)


def kernel_ref_type(shape_type):
    """The type of a task's ``kref`` argument, the robot kernel and the shape's general SVD path."""
    if PLAIN:
        with compiling():  # a tuple of function types: Numba's experimental-feature warning, expected here
            return types.Tuple((KERNEL_TYPE, types.FunctionType(sv_signature(shape_type))))
    return _intrinsics.KERNEL_REF


def kernel_ref(kernel, svd, shape_type, takes_svd: bool) -> tuple:
    """A task's ``kref`` for a compiled robot kernel and the general SVD path ``svd`` of a shape.

    Default: the two functions' addresses (zeros for a shape that never calls the SVD path); plain: the
    dispatchers themselves, which Numba converts to function values on every call (≈ 0.2 ms)."""
    if PLAIN:
        return (kernel, svd)
    sv = _intrinsics.addresses(svd, sv_signature(shape_type)) if takes_svd else (0, 0, 0)
    return (*_intrinsics.addresses(kernel, KERNEL_SIGNATURE), *sv)


if PLAIN:
    @njit(inline="always")
    def kernel_at(ref):
        """The robot kernel of a ``kref`` (plain mode: its first entry)."""
        return ref[0]

    @njit(inline="always")
    def svd_at(ref, sh):
        """The general SVD path of a ``kref`` (plain mode: its second entry)."""
        return ref[1]

    @njit(inline="always")
    def prefetch_row(arr, i):
        """No prefetch hint in plain mode."""
        return None
else:
    kernel_at = _intrinsics.kernel_at
    svd_at = _intrinsics.svd_at
    prefetch_row = _intrinsics.prefetch_row
