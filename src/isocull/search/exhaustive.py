"""The exhaustive search: every feasible design at every pose, the global optimum culling must equal.

The baseline of Table 5.7. It evaluates every pair with the same compiled loop as culling's workspace
search (:func:`isocull.engine.tasks.ws_scan`) and decides by the same rules (:mod:`isocull.model.rules`):
the largest value wins, ties to the smallest design index.
"""

from __future__ import annotations

import math
import time

import numpy as np

from isocull.engine import Engine
from isocull.result import Result, Status
from isocull.search.culling import Callback, Progress, index_label
from isocull.study import Problem

__all__ = ["exhaustive"]


def exhaustive(problem: Problem, *, chunk: int = 1 << 16, callback: Callback | None = None,
               values_out: np.ndarray | None = None) -> Result:
    """Global search: every feasible design at every pose (the baseline of Table 5.7).

    Args:
        problem: from :meth:`Problem.from_study`.
        chunk: designs per engine call (and per callback).
        callback: receives a :class:`Progress` (phase ``exhaustive``) per chunk; True stops the search.
        values_out: optional float64 array of length N receiving every design's value
            (NaN for infeasible designs), e.g. for plots like Fig 5.5.
    """
    p, k = problem, Engine(problem)
    N, M = p.design.size, p.workspace.size
    t0 = time.perf_counter()
    vals = np.empty(1)
    k.exhaustive(0, 1, vals)
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    best, bidx = -math.inf, -1
    evals = nu = nn = feas = 0
    buf = np.empty(min(chunk, N))
    for start in range(0, N, chunk):
        end = min(N, start + chunk)
        v = buf[: end - start]
        e, u, f, ok = k.exhaustive(start, end, v)
        evals += int(e)
        nu += int(u)
        nn += int(f)
        feas += int(ok)
        if values_out is not None:
            values_out[start:end] = v
        fin = np.where(np.isnan(v), -np.inf, v)
        if ok:
            j = int(np.argmax(fin))  # first maximum = smallest index among ties
            if fin[j] > best:
                best, bidx = float(fin[j]), start + j
        if callback is not None and callback(Progress("exhaustive", 0, end, N, best, feas)):
            break
    wall = time.perf_counter() - t0
    name = index_label(p)
    if bidx < 0:
        return Result(Status.INFEASIBLE, "no design satisfies the constraints", "exhaustive", name, -1, {}, math.nan,
                      None, None, None, None, N, 0, M, evals, 0, evals, nu, nn, wall_s=wall, compile_s=compile_s)
    lo, ilo, hi, ihi, *_ = k.ws_search(bidx, -math.inf, -1, False, 4096)
    msg = "global optimum of the discrete design space (exhaustive search)"
    if best <= 0:
        msg += "; every design is singular or unreachable somewhere in the workspace (value 0 or below)"
    return Result(
        Status.OPTIMAL, msg, "exhaustive", name, bidx, p.design_values(bidx), best,
        p.pose(int(ilo)), p.pose(int(ihi)) if p.is_gii else None,
        float(lo) if p.is_gii else None, float(hi) if p.is_gii else None,
        N, feas, M, evals, 0, evals, nu, nn, wall_s=wall, compile_s=compile_s, on_boundary=p.design.on_boundary(bidx),
    )
