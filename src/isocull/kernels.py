"""The compiled engine: one fused (design, pose) → (σ_min, σ_max) evaluation and the loops over it.

The unit of work is a pair: decode the design integer into its parameter vector,
evaluate the robot's matrix kernel at the pose, scale it (:mod:`isocull.scaling`)
and take the extreme singular values (:mod:`isocull._svd`). Three compiled loops use
it, with no Python work per pair and no (N, m, n) arrays:

* :func:`ws_search` — one design, all poses (5.4)/(5.16), in parallel blocks, optionally
  stopping after a block once the design is proven no better than the incumbent
  (§5.5's truncated workspace search);
* :func:`design_sweep` — all live designs of a range at one or two poses (5.6)/(5.11)
  and (5.18), culling (5.7)/(5.19) and choosing the next candidate (5.8)/(5.20);
* :func:`exhaustive` — every design at every pose, the global search of Table 5.7.

Rules, applied identically by all three (so culling equals exhaustive search):

* unreachable pose: σ_min = σ_max = 0 for the GII (singular, and no σ_max information);
  for a local index s = 0, or s' = 1/(1 + distance) − 1 (5.28) when augmented (5.29);
* non-finite matrix entry (NaN/inf from a model): singular, σ_min = σ_max = 0, s = 0;
  counted separately from unreachable poses;
* GII of a design = min σ_min / max σ_max over the workspace, 0 when min σ_min = 0;
* ties: the smallest design index wins; within a workspace the smallest pose index.

Culling state is float32, rounded outward (σ_min upper bounds up, σ_max lower bounds
down), so a bound ratio is never below the true one: culling stays exact.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from isocull._svd import MAX_DIM, extreme_sv
from isocull.expressions import STACK, run_program

__all__ = ["Kernels", "build_kernels", "INDEX_GII", "INDEX_INVCOND", "INDEX_INERTIA"]

INDEX_GII = 0
INDEX_INVCOND = 1
INDEX_INERTIA = 2

# iparams layout
I_CONV, I_M, I_N, I_INDEX, I_AUG, I_ROTCOL, I_SCALED = range(7)

_F32_INF = np.float32(np.inf)


@njit(cache=True, inline="always")
def up32(v):
    f = np.float32(v)
    if np.float64(f) < v:
        f = np.nextafter(f, _F32_INF)
    return f


@njit(cache=True, inline="always")
def down32(v):
    f = np.float32(v)
    if np.float64(f) > v:
        f = np.nextafter(f, -_F32_INF)
    return f


@njit(cache=True, inline="always")
def ratio_bound(u, l):
    """Upper bound of a GII from a σ_min upper bound u and a σ_max lower bound l."""
    if u <= 0.0:
        return 0.0
    if l <= 0.0:
        return math.inf
    return np.float64(u) / np.float64(l)


@njit(cache=True, inline="always")
def worse(value, d, s_hat, inc):
    """True if a design with (bound) value ``value`` and index d cannot beat the incumbent."""
    return value < s_hat or (value == s_hat and d > inc)


class Kernels:
    """The compiled functions for one (matrix kernel, derived/constraint code) pair."""

    def __init__(self, decode, pair, ws_search, design_sweep, init_alive, exhaustive):
        self.decode = decode
        self.pair = pair
        self.ws_search = ws_search
        self.design_sweep = design_sweep
        self.init_alive = init_alive
        self.exhaustive = exhaustive


_CACHE: dict[int, Kernels] = {}


def build_kernels(matrix_kernel) -> Kernels:
    """Compile (lazily, on first call) the engine loops around one robot matrix kernel.

    Everything else about a study (grids, scaling, expressions, index) is run-time data
    in ``ctx``, so each robot matrix is compiled once per process.
    """
    key = id(matrix_kernel)
    if key in _CACHE:
        return _CACHE[key]
    mk = matrix_kernel

    # The per-pair helpers take the arrays of ctx, not ctx: reading an array out of a tuple
    # costs an atomic reference-count update, which inside the hot loops made the two
    # threads fight over the same cache lines (measured: 2× slower, 1.2× scaling). The loops
    # unpack ctx once per chunk; the helpers are inlined into them.
    @njit(error_model="numpy", inline="always")
    def decode_a(d, slots, sizes, offs, vals, template, sj_slot, sj_fixed, conv, code, consts, p, sjv, stk):
        for i in range(template.shape[0]):
            p[i] = template[i]
        r = d
        for k in range(slots.shape[0] - 1, -1, -1):
            i = r % sizes[k]
            r //= sizes[k]
            p[slots[k]] = vals[offs[k] + i]
        ok = run_program(code, consts, p, stk)
        for j in range(sj_slot.shape[0]):
            s = p[sj_slot[j]] if sj_slot[j] >= 0 else sj_fixed[j]
            sjv[j] = s if conv == 0 else 1.0 / s
        return ok

    @njit(error_model="numpy")
    def decode(d, ctx, p, sjv, stk):
        slots, sizes, offs, vals, template, poses, sj_slot, sj_fixed, T, st, ip, fp, code, consts = ctx
        return decode_a(d, slots, sizes, offs, vals, template, sj_slot, sj_fixed, ip[I_CONV], code, consts, p, sjv, stk)

    @njit(error_model="numpy", inline="always")
    def pair_a(p, sjv, x, ip, fp, T, st, G, Gs, Tx, A, dg, of):
        """(v0, v1, code): (σ_min, σ_max) for the GII, (s, 0) for a local index; code 0/1/2."""
        m = ip[I_M]
        n = ip[I_N]
        kind = ip[I_INDEX]
        dist = mk(p, x, G)
        if dist != 0.0:
            if kind == INDEX_GII:
                # v1 = −distance ≤ 0: no σ_max information, but ranks unreachable poses
                return 0.0, -dist, 1
            if ip[I_AUG] != 0:
                if dist != dist or dist < 0.0:
                    dist = math.inf
                return 1.0 / (1.0 + dist) - 1.0, 0.0, 1
            return 0.0, 0.0, 1
        H = G
        if ip[I_SCALED] != 0:
            conv = ip[I_CONV]
            TT = T
            rc = ip[I_ROTCOL]
            k = T.shape[0]
            if rc >= 0:
                # task specs in the end-effector frame: S'_R of (4.8) at α − θ(x)
                a = fp[0] - x[rc]
                c = math.cos(a)
                s = math.sin(a)
                for i in range(k):
                    for j in range(k):
                        Tx[i, j] = 0.0
                for i in range(k):
                    Tx[i, i] = 1.0
                Tx[0, 0] = c
                Tx[0, 1] = s
                Tx[1, 0] = -s
                Tx[1, 1] = c
                for i in range(k):
                    for j in range(k):
                        Tx[i, j] *= st[j] if conv != 0 else 1.0 / st[j]
                if conv == 2:  # serial: T = S_Tᵀ
                    for i in range(k):
                        for j in range(i + 1, k):
                            t = Tx[i, j]
                            Tx[i, j] = Tx[j, i]
                            Tx[j, i] = t
                TT = Tx
            if conv == 2:
                for i in range(m):
                    for j in range(n):
                        acc = 0.0
                        for l in range(m):
                            acc += TT[i, l] * G[l, j]
                        Gs[i, j] = acc * sjv[j]
            else:
                for i in range(m):
                    for j in range(n):
                        acc = 0.0
                        for l in range(n):
                            acc += G[i, l] * TT[l, j]
                        Gs[i, j] = acc * sjv[i]
            H = Gs
        for i in range(m):
            for j in range(n):
                if not np.isfinite(H[i, j]):
                    return 0.0, 0.0, 2
        smin, smax = extreme_sv(H, m, n, A, dg, of)
        if kind == INDEX_GII:
            return smin, smax, 0
        if kind == INDEX_INVCOND:
            return (smin / smax if smax > 0.0 else 0.0), 0.0, 0
        return 1.0 / (1.0 + smax), 0.0, 0

    @njit(error_model="numpy")
    def pair(p, sjv, x, ctx, G, Gs, Tx, A, dg, of):
        return pair_a(p, sjv, x, ctx[10], ctx[11], ctx[8], ctx[9], G, Gs, Tx, A, dg, of)

    @njit(error_model="numpy")
    def _chunk_arrays(ctx):
        """ctx's arrays for one chunk of a loop, and the scaling convention.

        code and consts are copied (thread-local): run_program is a call, a call's array
        arguments get reference counts, and counts on shared arrays make the threads contend.
        """
        slots, sizes, offs, vals, _tp, _ps, sj_slot, sj_fixed, T, st, ip, fp, code, consts = ctx
        return slots, sizes, offs, vals, sj_slot, sj_fixed, T, st, ip, fp, code.copy(), consts.copy(), ip[I_CONV]

    @njit(error_model="numpy")
    def _scratch(ctx):
        T = ctx[8]
        k = max(T.shape[0], 1)
        return (
            np.empty((MAX_DIM, MAX_DIM)),
            np.empty((MAX_DIM, MAX_DIM)),
            np.empty((k, k)),
            np.empty((MAX_DIM, MAX_DIM)),
            np.empty(MAX_DIM),
            np.empty(MAX_DIM),
        )

    @njit(parallel=True, error_model="numpy")
    def ws_search(d, ctx, s_hat, inc, early, block):
        """Workspace search of design d: (lo, i_lo, hi, i_hi, evals, n_unreach, n_nonfinite, complete)."""
        poses = ctx[5]
        template = ctx[4]
        kind = ctx[10][I_INDEX]
        M = poses.shape[0]
        p0 = np.empty(template.shape[0])
        sjv0 = np.empty(max(ctx[6].shape[0], 1))
        decode(d, ctx, p0, sjv0, np.empty(STACK))
        lo = math.inf
        i_lo = -1
        far = 0.0
        hi = -math.inf
        i_hi = -1
        evals = 0
        nu = 0
        nn = 0
        nchunk = 16
        v0 = np.empty(block)
        v1 = np.empty(block)
        cd = np.empty(block, dtype=np.int8)
        start = 0
        complete = True
        while start < M:
            end = min(M, start + block)
            cnt = end - start
            per = (cnt + nchunk - 1) // nchunk
            for c in prange(nchunk):
                G, Gs, Tx, A, dg, of = _scratch(ctx)
                ip, fp, T, st = ctx[10], ctx[11], ctx[8], ctx[9]
                xv = np.empty(poses.shape[1])
                for t in range(c * per, min(cnt, (c + 1) * per)):
                    for q in range(xv.shape[0]):
                        xv[q] = poses[start + t, q]
                    a, b, code = pair_a(p0, sjv0, xv, ip, fp, T, st, G, Gs, Tx, A, dg, of)
                    v0[t] = a
                    v1[t] = b
                    cd[t] = code
            for t in range(cnt):
                if v0[t] < lo:
                    lo = v0[t]
                    i_lo = start + t
                    far = v1[t] if cd[t] == 1 else 0.0
                elif kind == INDEX_GII and v0[t] == lo and cd[t] == 1 and v1[t] < far:
                    # among singular poses prefer the farthest unreachable one: it culls
                    # every design that cannot reach it either (any argmin is valid in 5.4)
                    far = v1[t]
                    i_lo = start + t
                if kind == INDEX_GII and v1[t] > hi:
                    hi = v1[t]
                    i_hi = start + t
                if cd[t] == 1:
                    nu += 1
                elif cd[t] == 2:
                    nn += 1
            evals += cnt
            start = end
            if early and start < M:
                val = lo
                if kind == INDEX_GII:
                    val = ratio_bound(lo, hi) if hi > 0.0 else (0.0 if lo <= 0.0 else math.inf)
                if worse(val, d, s_hat, inc):
                    complete = False
                    break
        return lo, i_lo, hi, i_hi, evals, nu, nn, complete

    @njit(parallel=True, error_model="numpy")
    def design_sweep(start, end, ctx, ub, lb, alive, xa, xb, s_hat, inc):
        """Update bounds of live designs in [start, end) at poses xa, xb (xb < 0: none), cull.

        Returns (present, culled, evals, best_bound, best_index, n_unreach, n_nonfinite).
        """
        poses = ctx[5]
        template = ctx[4]
        kind = ctx[10][I_INDEX]
        total = end - start
        nchunk = 64 if total > 4096 else 1
        per = (total + nchunk - 1) // nchunk
        r_present = np.zeros(nchunk, dtype=np.int64)
        r_culled = np.zeros(nchunk, dtype=np.int64)
        r_evals = np.zeros(nchunk, dtype=np.int64)
        r_nu = np.zeros(nchunk, dtype=np.int64)
        r_nn = np.zeros(nchunk, dtype=np.int64)
        r_best = np.full(nchunk, -math.inf)
        r_bidx = np.full(nchunk, -1, dtype=np.int64)
        for c in prange(nchunk):
            G, Gs, Tx, A, dg, of = _scratch(ctx)
            p = np.empty(template.shape[0])
            sjv = np.empty(max(ctx[6].shape[0], 1))
            stk = np.empty(STACK)
            slots, sizes, offs, vals, sj_slot, sj_fixed, T, st, ip, fp, code_, consts, conv = _chunk_arrays(ctx)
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
            for d in range(start + c * per, min(end, start + (c + 1) * per)):
                if alive[d] == 0:
                    continue
                present += 1
                if d == inc:
                    continue
                decode_a(d, slots, sizes, offs, vals, template, sj_slot, sj_fixed, conv, code_, consts, p, sjv, stk)
                u = ub[d]
                l = lb[d] if kind == INDEX_GII else np.float32(0.0)
                dead = False
                for w in range(2):
                    if w == 1 and (xb < 0 or xb == xa):
                        break
                    a, b, code = pair_a(p, sjv, xva if w == 0 else xvb, ip, fp, T, st, G, Gs, Tx, A, dg, of)
                    evals += 1
                    if code == 1:
                        nu += 1
                    elif code == 2:
                        nn += 1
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
                ub[d] = u
                if kind == INDEX_GII:
                    lb[d] = l
                if dead:
                    alive[d] = 0
                    culled += 1
                    continue
                if bound > best or (bound == best and d < bidx):
                    best = bound
                    bidx = d
            r_present[c] = present
            r_culled[c] = culled
            r_evals[c] = evals
            r_nu[c] = nu
            r_nn[c] = nn
            r_best[c] = best
            r_bidx[c] = bidx
        best = -math.inf
        bidx = -1
        for c in range(nchunk):
            if r_bidx[c] >= 0 and (r_best[c] > best or (r_best[c] == best and r_bidx[c] < bidx)):
                best = r_best[c]
                bidx = r_bidx[c]
        return (
            r_present.sum(),
            r_culled.sum(),
            r_evals.sum(),
            best,
            bidx,
            r_nu.sum(),
            r_nn.sum(),
        )

    @njit(parallel=True, error_model="numpy")
    def init_alive(start, end, ctx, alive):
        """Mark feasible designs (constraints hold) in [start, end): (count, first feasible index)."""
        template = ctx[4]
        total = end - start
        nchunk = 64 if total > 4096 else 1
        per = (total + nchunk - 1) // nchunk
        r_cnt = np.zeros(nchunk, dtype=np.int64)
        r_first = np.full(nchunk, -1, dtype=np.int64)
        for c in prange(nchunk):
            p = np.empty(template.shape[0])
            sjv = np.empty(max(ctx[6].shape[0], 1))
            stk = np.empty(STACK)
            cnt = 0
            first = -1
            slots, sizes, offs, vals, sj_slot, sj_fixed, T, st, ip, fp, code_, consts, conv = _chunk_arrays(ctx)
            for d in range(start + c * per, min(end, start + (c + 1) * per)):
                ok = decode_a(d, slots, sizes, offs, vals, template, sj_slot, sj_fixed, conv, code_, consts, p, sjv, stk)
                alive[d] = 1 if ok else 0
                if ok:
                    cnt += 1
                    if first < 0:
                        first = d
            r_cnt[c] = cnt
            r_first[c] = first
        first = -1
        for c in range(nchunk):
            if r_first[c] >= 0:
                first = r_first[c]
                break
        return r_cnt.sum(), first

    @njit(parallel=True, error_model="numpy")
    def exhaustive(start, end, ctx, values):
        """Exact index of every design in [start, end) into values (NaN if infeasible).

        Returns (evals, n_unreach, n_nonfinite, feasible count).
        """
        poses = ctx[5]
        template = ctx[4]
        kind = ctx[10][I_INDEX]
        M = poses.shape[0]
        total = end - start
        nchunk = 64 if total > 64 else 1
        per = (total + nchunk - 1) // nchunk
        r_evals = np.zeros(nchunk, dtype=np.int64)
        r_nu = np.zeros(nchunk, dtype=np.int64)
        r_nn = np.zeros(nchunk, dtype=np.int64)
        r_ok = np.zeros(nchunk, dtype=np.int64)
        for c in prange(nchunk):
            G, Gs, Tx, A, dg, of = _scratch(ctx)
            p = np.empty(template.shape[0])
            sjv = np.empty(max(ctx[6].shape[0], 1))
            stk = np.empty(STACK)
            slots, sizes, offs, vals, sj_slot, sj_fixed, T, st, ip, fp, code_, consts, conv = _chunk_arrays(ctx)
            xv = np.empty(poses.shape[1])
            for d in range(start + c * per, min(end, start + (c + 1) * per)):
                if not decode_a(d, slots, sizes, offs, vals, template, sj_slot, sj_fixed, conv, code_, consts, p, sjv, stk):
                    values[d - start] = np.nan
                    continue
                r_ok[c] += 1
                lo = math.inf
                hi = -math.inf
                for xi in range(M):
                    for q in range(xv.shape[0]):
                        xv[q] = poses[xi, q]
                    a, b, code = pair_a(p, sjv, xv, ip, fp, T, st, G, Gs, Tx, A, dg, of)
                    if code == 1:
                        r_nu[c] += 1
                    elif code == 2:
                        r_nn[c] += 1
                    if a < lo:
                        lo = a
                    if b > hi:
                        hi = b
                r_evals[c] += M
                if kind == INDEX_GII:
                    values[d - start] = (lo / hi) if (lo > 0.0 and hi > 0.0) else 0.0
                else:
                    values[d - start] = lo
        return r_evals.sum(), r_nu.sum(), r_nn.sum(), r_ok.sum()

    k = Kernels(decode, pair, ws_search, design_sweep, init_alive, exhaustive)
    _CACHE[key] = k
    return k
