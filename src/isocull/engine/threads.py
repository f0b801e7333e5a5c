"""The engine's threads: compiled tasks (which release the GIL) run on a pool, results in task order.

The loops are driven from Python: each task is one call of a compiled function that releases the GIL
(nogil), run on a pool of threads. Numba's parallel loops (prange) were the first design; their
compile passes cost time superlinear in the size of the loop body (the parfor passes deep-copy and
copy-propagate its IR, and LLVM re-optimizes every linked helper once per loop and once more for the
gufunc): 2.5 minutes for the first run on a machine. Tasks are a few milliseconds each, so the
dispatch (≈ 10 µs) does not show.
"""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

import numba

__all__ = ["ranges", "run_tasks", "threads"]

_POOL: ThreadPoolExecutor | None = None
_POOL_LOCK = threading.Lock()


def threads() -> int:
    """How many threads the engine uses: Numba's thread count (``numba.set_num_threads``, NUMBA_NUM_THREADS)."""
    return max(1, numba.get_num_threads())


def run_tasks(fn, arglist: list[tuple]) -> list:
    """[fn(*args) for args in arglist], on up to :func:`threads` threads (results in order)."""
    k = min(threads(), len(arglist))
    if k <= 1:
        return [fn(*a) for a in arglist]
    global _POOL
    with _POOL_LOCK:
        if _POOL is None or _POOL._max_workers < k - 1:
            _POOL = ThreadPoolExecutor(max_workers=max(k - 1, numba.config.NUMBA_NUM_THREADS - 1),
                                       thread_name_prefix="isocull")
        pool = _POOL
    out: list = [None] * len(arglist)
    it = iter(range(len(arglist)))
    lock = threading.Lock()

    def worker():
        while True:
            with lock:
                i = next(it, None)
            if i is None:
                return
            out[i] = fn(*arglist[i])

    futures = [pool.submit(worker) for _ in range(k - 1)]
    worker()
    for f in futures:
        f.result()
    return out


def ranges(start: int, end: int, nchunk: int) -> list[tuple[int, int]]:
    """[start, end) cut into at most ``nchunk`` consecutive ranges of near-equal length."""
    per = (end - start + nchunk - 1) // nchunk
    return [(start + c * per, min(end, start + (c + 1) * per)) for c in range(nchunk) if start + c * per < end]
