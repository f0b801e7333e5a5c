"""Numba's internals, in one place, behind :mod:`isocull._numba.compat` (``ISOCULL_PLAIN_NUMBA=1``: public API only).

* :mod:`~isocull._numba.compat` — the switch: each private name's use and its public fallback;
* :mod:`~isocull._numba.shape` — the matrix shape as a type (public extension API) and the kernel signatures;
* :mod:`~isocull._numba.pipeline` — the engine's compiler pipeline (private passes);
* :mod:`~isocull._numba.intrinsics` — function pointers and a prefetch hint (private codegen);
* :mod:`~isocull._numba.cache` — the disk cache stamped with every source file the compiled code reads.

No other isocull module imports ``numba.core``, ``llvmlite`` or a private Numba name.
"""
