"""The engine bound to one problem: :class:`Engine`, the compiled loops driven from Python.

:class:`Engine` (``Engine(problem)``) holds the problem's :class:`~isocull.engine.inputs.EngineInputs`
and its robot kernel, and runs the tasks of :mod:`isocull.engine.tasks` on threads
(:mod:`isocull.engine.threads`), each loop split into tasks that write disjoint slices and whose
records are combined in a fixed order, so results do not depend on the thread count or on timing:

* :meth:`Engine.ws_search` / :meth:`Engine.ws_range` — one design, all poses (5.4)/(5.16), in blocks,
  optionally stopping after a block once the design is proven no better than the incumbent (§5.5's
  truncated workspace search);
* :meth:`Engine.design_sweep` — all live designs of a range at one or two poses (5.6)/(5.11) and
  (5.18), culling (5.7)/(5.19) and choosing the next candidate (5.8)/(5.20);
* :meth:`Engine.init_alive` — the feasible designs (5.3);
* :meth:`Engine.exhaustive` — every design at every pose, the global search of Table 5.7.

The decisions (the GII value, ties, extremes, the truncation test) are :mod:`isocull.model.rules`.
"""

from __future__ import annotations

import math

import numpy as np

from isocull._numba import compat
from isocull._numba.shape import Shape
from isocull.engine import plan
from isocull.engine.inputs import EngineInputs, inputs_of, shape_of
from isocull.engine.pair import certificates_on, decode
from isocull.engine.tasks import sv_task
from isocull.engine.threads import ranges, run_tasks, threads
from isocull.model.expressions import STACK
from isocull.model.rules import WS_START, early_value, merge_extremes, worse

__all__ = ["Engine", "kernel_ref"]

# A workspace search proceeds in rounds of 1, 2, 4, … blocks (at most this many): one block
# first, as a candidate worse than the incumbent usually shows it in the first block (§5.5),
# then larger rounds so that a complete search of millions of poses costs a few dozen rounds.
_ROUND_BLOCKS = 64
_MIN_PIECE = 256  # poses: below this a block is not split between threads

_REFS: dict[tuple[object, Shape], tuple] = {}


def kernel_ref(kernel, shape: Shape) -> tuple:
    """A robot kernel and the shape's general SVD path as the tasks of that shape take them (``kref``,
    :func:`isocull._numba.compat.kernel_ref`), looked up once per process."""
    key = (kernel, shape)
    r = _REFS.get(key)
    if r is None:
        from numba import typeof

        r = _REFS[key] = compat.kernel_ref(kernel, sv_task, typeof(shape), plan.takes_general_svd(shape))
    return r


class Engine:
    """The engine loops bound to one problem (its :class:`EngineInputs` and robot kernel).

    Args:
        problem: a :class:`~isocull.study.problem.Problem`.
        inputs: the inputs to use instead of the problem's own (e.g. other poses: :mod:`isocull.engine.evaluate`).
    """

    def __init__(self, problem, inputs: EngineInputs | None = None):
        self.problem = problem
        self.inputs = inputs_of(problem) if inputs is None else inputs
        self.shape = shape_of(self.inputs)
        self.kernel = problem.kernel
        self._ref: tuple | None = None

    @property
    def ref(self) -> tuple:
        """The robot kernel as the tasks take it (:func:`kernel_ref`)."""
        if self._ref is None:
            self._ref = kernel_ref(self.kernel, self.shape)
        return self._ref

    def __getstate__(self):
        return {**self.__dict__, "_ref": None}  # addresses mean nothing in another process

    def precompile(self, names: tuple[str, ...]) -> None:
        """Compile (or load) the tasks ``names`` for this problem's shape (:func:`isocull.engine.plan.precompile`)."""
        plan.precompile(names, self.inputs)

    def ws_search(self, d, s_hat, inc, early, block):
        """The whole workspace of design d (5.4)/(5.16): (lo, i_lo, hi, i_hi, evals, n_unreach, n_nonfinite, complete)."""
        lo, i_lo, _far, hi, i_hi, ev, nu, nn, complete = self.ws_range(d, 0, self.inputs.poses.shape[0], block, s_hat,
                                                                       inc, early)
        return lo, i_lo, hi, i_hi, ev, nu, nn, complete

    def ws_range(self, d, first, last, block, s_hat=-math.inf, inc=-1, early=False, extremes=WS_START):
        """Search positions [first, last) of design d, continuing from ``extremes`` = (lo, i_lo, far, hi, i_hi).

        Returns (lo, i_lo, far, hi, i_hi, evals, n_unreach, n_nonfinite, complete).

        Poses are visited in the workspace's search order (:attr:`Workspace.order`: the boundary
        first, coarse to fine), in blocks of ``block`` positions; with ``early`` the search stops
        after the first block that proves the design no better than the incumbent (ŝ, inc):
        §5.5's truncated search. The extremes are still broken by the smallest pose index, as a
        search in index order would; they are minima of total orders (:func:`~isocull.model.rules.merge_extremes`),
        so searches of disjoint ranges combine exactly (the Ray backend splits a search by pose ranges).
        Blocks are evaluated in rounds (:data:`_ROUND_BLOCKS`) on threads; a round's blocks after the
        stopping one are computed but neither counted nor used, so results and evaluation counts do not
        depend on the thread count.
        """
        inp = self.inputs
        fn = plan.compiled("ws_piece", inp)
        M = inp.poses.shape[0]
        kind = int(inp.flags.index)
        cert = bool(certificates_on.py_func(inp.flags))
        p0 = np.empty(inp.template.shape[0])
        sjv0 = np.empty(max(inp.sj_slot.shape[0], 1))
        decode(d, inp, p0, sjv0, np.empty(STACK))
        start, last = max(first, 0), min(last, M)
        block = max(1, int(block))
        ext = tuple(extremes)
        evals = nu = nn = 0
        rb = 1
        nthreads = threads()
        mk = self.ref
        while start < last:
            blocks = [(a, min(last, a + block)) for a in range(start, min(last, start + rb * block), block)]
            split = 1 if len(blocks) >= nthreads else nthreads  # one block: share it between the threads
            parts = [ranges(a, b, max(1, min(split, (b - a) // _MIN_PIECE))) for a, b in blocks]
            recs = iter(run_tasks(fn, [(mk, inp, p0, sjv0, a2, b2, ext[0], ext[3], cert)
                                       for part in parts for a2, b2 in part]))
            stop = False
            for (a, b), part in zip(blocks, parts):
                for _ in part:  # the records come back in task order: block by block
                    r = next(recs)
                    ext = merge_extremes(ext, r)
                    nu += r[5]
                    nn += r[6]
                evals += b - a
                start = b
                if early and start < last and worse.py_func(early_value(kind, ext[0], ext[3]), d, s_hat, inc):
                    stop = True
                    break
            if stop:
                return (*ext, evals, nu, nn, False)
            rb = min(2 * rb, _ROUND_BLOCKS)
        return (*ext, evals, nu, nn, True)

    def design_sweep(self, start, end, ub, lb, alive, xa, xb, s_hat, inc, base=0):
        """Update the bounds of live designs in [start, end) at poses xa, xb (xb < 0: none), cull.

        The state arrays hold designs [base, base + len): design d is entry d − base (a shard).
        Returns (present, culled, evals, best_bound, best_index, n_unreach, n_nonfinite).
        """
        inp = self.inputs
        fn = plan.compiled("sweep_chunk", inp)
        nchunk = 64 if end - start > 4096 else 1
        recs = run_tasks(fn, [(self.ref, a, b, inp, ub, lb, alive, xa, xb, s_hat, inc, base)
                              for a, b in ranges(start, end, nchunk)])
        best, bidx = -math.inf, -1
        for r in recs:
            if r[6] >= 0 and (r[5] > best or (r[5] == best and r[6] < bidx)):
                best, bidx = r[5], r[6]
        return (sum(r[0] for r in recs), sum(r[1] for r in recs), sum(r[2] for r in recs), best, bidx,
                sum(r[3] for r in recs), sum(r[4] for r in recs))

    def init_alive(self, start, end, alive, base=0):
        """Mark feasible designs (constraints hold) in [start, end): (count, first feasible index)."""
        inp = self.inputs
        fn = plan.compiled("alive_chunk", inp)
        nchunk = 64 if end - start > 4096 else 1
        recs = run_tasks(fn, [(a, b, inp, alive, base) for a, b in ranges(start, end, nchunk)])
        first = next((r[1] for r in recs if r[1] >= 0), -1)
        return sum(r[0] for r in recs), first

    def exhaustive(self, start, end, values):
        """Exact index of every design in [start, end) into values (NaN if infeasible).

        Returns (evals, n_unreach, n_nonfinite, feasible count).
        """
        inp = self.inputs
        fn = plan.compiled("exhaustive_chunk", inp)
        nchunk = 64 if end - start > 64 else 1
        recs = run_tasks(fn, [(self.ref, a, b, start, inp, values) for a, b in ranges(start, end, nchunk)])
        return tuple(sum(r[i] for r in recs) for i in range(4))
