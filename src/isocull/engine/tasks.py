"""The engine's compiled tasks: the loops over (design, pose) pairs, one call of a compiled function each.

Three loops use the per-pair math (:mod:`isocull.engine.pair`), with no Python work per pair and no
(N, m, n) arrays:

* :func:`ws_piece` — positions [a, b) of one design's workspace search (5.4)/(5.16), in the
  workspace's search order, skipping poses a certificate shows cannot move the extremes;
* :func:`sweep_chunk` — designs [d0, d1) at one or two poses (5.6)/(5.11) and (5.18), culling
  (5.7)/(5.19) and the best surviving bound (5.8)/(5.20);
* :func:`exhaustive_chunk` — every design of a range at every pose, the global search of Table 5.7;

and :func:`alive_chunk` marks the feasible designs (5.3). The workspace search and the exhaustive search
share one loop over poses (:func:`ws_scan`), so every pair of both is evaluated by the same code.

A task's first argument is the problem's :class:`~isocull._numba.shape.Shape` (its type the constant:
each task is compiled per shape and holds only that shape's code — the 2 × 2 closed form, or the 6 × 6
certificates; a diagonal normalization, or a full task matrix T(x)); ``kref`` is the robot kernel and
the general SVD path as the tasks take them (:func:`isocull._numba.compat.kernel_ref`: by address,
so one compiled engine serves every robot of a shape, and editing a kernel never leaves stale machine
code inside the engine). The tasks release the GIL and write disjoint slices; the driver
(:mod:`isocull.engine.driver`) runs them on threads and combines their records in a fixed order.

:func:`ws_scan` and :func:`sweep_chunk` are each one function of about 90 lines on purpose: they are the
hot loops, and every pair's work must stay inside one compiled loop body (a call per pair would cost
the argument reference counts the pipeline removes).
"""

from __future__ import annotations

import math

import numpy as np

from isocull._numba import compat
from isocull._numba.compat import kernel_at, prefetch_row, svd_at
from isocull.engine.pair import (advance, certificates_on, certify_cull, certify_pose, chunk_arrays, decode_a,
                                 decode_next, digits_of, down32, index_values, scaled_matrix, scratch, tail_program,
                                 up32)
from isocull.engine.svd import extreme_sv_of, sv_gram
from isocull.model.expressions import STACK
from isocull.model.rules import INDEX_GII, WS_START, design_value, ratio_bound, worse

__all__ = ["alive_chunk", "exhaustive_chunk", "sv_task", "sweep_chunk", "ws_piece", "ws_scan"]


@compat.task
def sv_task(sh, G, m, n, A, diag, off):
    """:func:`isocull.engine.svd.sv_general` of the leading sh.m × sh.n block of G, compiled per shape (m and n
    are the shape's constants, its loops unrolled; the arguments m, n are the calling convention of
    :func:`isocull.engine.svd.extreme_sv_of`). The tasks call it through a pointer (:func:`isocull._numba.compat.svd_at`); the same
    operations as the generic copy, so the same values."""
    return sv_gram(G, sh.m, sh.n, A, diag, off)


#: How many poses ahead the workspace search prefetches (a pair takes 0.2–1 µs, a miss ≈ 0.1 µs).
_PREFETCH = 4


@compat.task
def ws_scan(sh, mk, svd, poses, order, p, sjv, fl, T, st, G, Gs, Tx, A, dg, of, W, xv, a, b, lo_b, hi_b, cert):
    """Positions [a, b) of one design (p, sjv): its extremes and counts; the loop of both searches.

    Position t is pose ``order[t]``, the workspace's search order (the exhaustive search's min/max do
    not depend on the order). Every array is the caller's, thread-local but for poses and order
    (read-only; their reference counts change once per call, not per pose).
    Returns (lo, i_lo, far, hi, i_hi, n_unreach, n_nonfinite): x̲ is the least (v0, far, pose)
    and x̃ the greatest (v1, −pose) over the range, starting from :data:`WS_START`, so the
    records of disjoint ranges combine exactly (:func:`isocull.model.rules.merge_extremes`). A pose certified
    against (lo_b, hi_b), the extremes before this search step, cannot move them and is skipped.
    """
    kind = fl.index
    m = sh.m
    n = sh.n
    general = sh.general
    lo, i_lo, far, hi, i_hi = WS_START
    nu = 0
    nn = 0
    for t in range(a, b):
        if t + _PREFETCH < b:
            prefetch_row(poses, order[t + _PREFETCH])
        xi = order[t]
        for q in range(xv.shape[0]):
            xv[q] = poses[xi, q]
        code, dist, H = scaled_matrix(mk, m, n, general, p, sjv, xv, fl, T, st, G, Gs, Tx)
        # (m ≥ 4 first: below it the branch and the certificate's code are compiled out, see certificates_on)
        if m >= 4 and n >= 4 and code == 0 and cert and certify_pose(H, m, n, lo_b, hi_b, A, W, dg, of):
            continue  # certainly not a new extreme
        smin = 0.0
        smax = 0.0
        if code == 0:
            smin, smax = extreme_sv_of(H, m, n, A, dg, of, svd, sh, W)
        v0, v1, code = index_values(fl, code, dist, smin, smax)
        # x̲: least v0; among singular poses (GII) the farthest unreachable one, which culls
        # every design that cannot reach it either (any argmin is valid in 5.4); then the
        # smallest pose index, whatever order the poses were visited in
        fk = v1 if (kind == INDEX_GII and code == 1) else 0.0
        if fk != fk:  # a NaN distance counts as infinitely far (as for s'' (5.28)): a total order
            fk = -math.inf
        if v0 < lo or (v0 == lo and (fk < far or (fk == far and xi < i_lo))):
            lo = v0
            i_lo = xi
            far = fk
        if kind == INDEX_GII and (v1 > hi or (v1 == hi and xi < i_hi)):
            hi = v1
            i_hi = xi
        if code == 1:
            nu += 1
        elif code == 2:
            nn += 1
    return lo, i_lo, far, hi, i_hi, nu, nn


@compat.task
def ws_piece(sh, kref, inp, p0, sjv0, a, b, lo_b, hi_b, cert):
    """Search positions [a, b) of one design (p0, sjv0) in search order (one task; :func:`ws_scan`)."""
    mk = kernel_at(kref)
    poses = inp.poses
    fl, T, st = inp.flags, inp.T.copy(), inp.task.copy()
    p = p0.copy()  # thread-local: reference counts on shared arrays make the threads contend
    sjv = sjv0.copy()
    G, Gs, Tx, A, dg, of, W = scratch(inp)
    xv = np.empty(poses.shape[1])
    return ws_scan(sh, mk, svd_at(kref, sh), poses, inp.order, p, sjv, fl, T, st, G, Gs, Tx, A, dg, of, W, xv, a, b,
                   lo_b, hi_b, cert)


@compat.task
def sweep_chunk(sh, kref, d0, d1, inp, ub, lb, alive, xa, xb, s_hat, inc, base):
    """The design sweep (5.6)/(5.7) of designs [d0, d1) (one task; see :meth:`isocull.engine.driver.Engine.design_sweep`).

    Returns (present, culled, evals, n_unreach, n_nonfinite, best_bound, best_index).

    One compiled function on purpose (≈ 95 lines): the loop over designs, the odometer decode, the two
    poses and the certificate are the sweep's hot path (≈ 200 ns per design on Table 5.5), and every piece
    is already an inlined helper of :mod:`isocull.engine.pair`; what remains is the loop's own state.
    """
    mk = kernel_at(kref)
    sv_gen = svd_at(kref, sh)
    poses = inp.poses
    template = inp.template
    kind = inp.flags.index
    G, Gs, Tx, A, dg, of, W = scratch(inp)
    p = np.empty(template.shape[0])
    sjv = np.empty(max(inp.sj_slot.shape[0], 1))
    stk = np.empty(STACK)
    slots, sizes, offs, vals, sj_slot, sj_fixed, T, st, fl, code_, consts, conv, tab, tsl = chunk_arrays(inp)
    cert = certificates_on(fl)
    m = sh.m
    n = sh.n
    general = sh.general
    xva = np.empty(poses.shape[1])
    xvb = np.empty(poses.shape[1])
    for q in range(xva.shape[0]):
        xva[q] = poses[xa, q]
        xvb[q] = poses[xb, q] if xb >= 0 else 0.0
    present = 0
    culled = 0
    evals = 0
    nu = 0
    nn = 0
    best = -math.inf
    bidx = -1
    dig = np.empty(sizes.shape[0], dtype=np.int64)
    digits_of(d0, sizes, dig)
    tail = tail_program(code_, fl)
    low = -1  # the first digit changed since the last decode (-1: none yet)
    nax = sizes.shape[0]
    for d in range(d0, d1):
        if d > d0:
            k = advance(sizes, dig)
            if k < low:
                low = k
        e = d - base
        if alive[e] == 0:
            continue
        present += 1
        if d == inc:
            continue
        decode_next(dig, low, tail, tab, tsl, slots, offs, vals, template, sj_slot, sj_fixed, conv, code_, consts, p, sjv,
                    stk)
        low = nax
        u = ub[e]
        l = lb[e] if kind == INDEX_GII else np.float32(0.0)
        dead = False
        for w in range(2):
            if w == 1 and (xb < 0 or xb == xa):
                break
            code, dist, H = scaled_matrix(mk, m, n, general, p, sjv, xva if w == 0 else xvb, fl, T, st, G, Gs,
                                          Tx)
            evals += 1
            if code == 1:
                nu += 1
            elif code == 2:
                nn += 1
            if m >= 4 and n >= 4 and code == 0 and cert and s_hat > 0.0 and s_hat < math.inf:
                cut, _l2 = certify_cull(H, m, n, u, l, s_hat, A, W, dg)
                if cut:
                    dead = True
                    break
            smin = 0.0
            smax = 0.0
            if code == 0:
                smin, smax = extreme_sv_of(H, m, n, A, dg, of, sv_gen, sh, W)
            a, b, code = index_values(fl, code, dist, smin, smax)
            ua = up32(a)
            if ua < u:
                u = ua
            if kind == INDEX_GII:
                lb_ = down32(b)
                if lb_ > l:
                    l = lb_
                bound = ratio_bound(u, l)
            else:
                bound = np.float64(u)
            if worse(bound, d, s_hat, inc):
                dead = True
                break
        ub[e] = u
        if kind == INDEX_GII:
            lb[e] = l
        if dead:
            alive[e] = 0
            culled += 1
            continue
        if bound > best or (bound == best and d < bidx):
            best = bound
            bidx = d
    return present, culled, evals, nu, nn, best, bidx


@compat.task
def alive_chunk(d0, d1, inp, alive, base):
    """Feasibility (the constraints hold) of designs [d0, d1) into alive: (count, first feasible index)."""
    template = inp.template
    p = np.empty(template.shape[0])
    sjv = np.empty(max(inp.sj_slot.shape[0], 1))
    stk = np.empty(STACK)
    cnt = 0
    first = -1
    slots, sizes, offs, vals, sj_slot, sj_fixed, T, st, fl, code_, consts, conv, tab, tsl = chunk_arrays(inp)
    dig = np.empty(sizes.shape[0], dtype=np.int64)
    digits_of(d0, sizes, dig)
    tail = tail_program(code_, fl)
    low = -1
    nax = sizes.shape[0]
    for d in range(d0, d1):
        if d > d0:
            low = advance(sizes, dig)  # decoded every design: what changed since the last one
        ok = decode_next(dig, low, tail, tab, tsl, slots, offs, vals, template, sj_slot, sj_fixed, conv, code_, consts, p,
                         sjv, stk)
        low = nax
        alive[d - base] = 1 if ok else 0
        if ok:
            cnt += 1
            if first < 0:
                first = d
    return cnt, first


@compat.task
def exhaustive_chunk(sh, kref, d0, d1, start, inp, values):
    """Exact index of designs [d0, d1) into values[d − start]: (evals, n_unreach, n_nonfinite, feasible).

    Each design's whole workspace through :func:`ws_scan` without certificates, the workspace
    search's own loop: one code path evaluates every pair of both searches.
    """
    mk = kernel_at(kref)
    svd = svd_at(kref, sh)
    poses = inp.poses
    template = inp.template
    kind = inp.flags.index
    M = poses.shape[0]
    G, Gs, Tx, A, dg, of, W = scratch(inp)
    p = np.empty(template.shape[0])
    sjv = np.empty(max(inp.sj_slot.shape[0], 1))
    stk = np.empty(STACK)
    slots, sizes, offs, vals, sj_slot, sj_fixed, T, st, fl, code_, consts, conv, tab, tsl = chunk_arrays(inp)
    xv = np.empty(poses.shape[1])
    evals = 0
    nu = 0
    nn = 0
    ok = 0
    # 0 and False as typed values: literal arguments would compile ws_scan once more
    first = M - M
    no = M < 0
    for d in range(d0, d1):
        if not decode_a(d, slots, sizes, offs, vals, template, sj_slot, sj_fixed, conv, code_, consts, p, sjv, stk):
            values[d - start] = np.nan
            continue
        ok += 1
        lo, _il, _far, hi, _ih, u, f = ws_scan(sh, mk, svd, poses, inp.order, p, sjv, fl, T, st, G, Gs, Tx, A, dg, of,
                                                W, xv, first, M, -math.inf, math.inf, no)
        nu += u
        nn += f
        evals += M
        values[d - start] = design_value(kind, lo, hi)
    return evals, nu, nn, ok


compat.stamp_engine_module(globals())
