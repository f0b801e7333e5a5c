"""The compiled engine: one fused (design, pose) → (σ_min, σ_max) evaluation and the loops over it.

The unit of work is a pair: decode the design integer into its parameter vector,
evaluate the robot's matrix kernel at the pose, scale it (:mod:`isocull.model.scaling`)
and take the extreme singular values (:mod:`isocull.engine.svd`). Three loops use it, with no
Python work per pair and no (N, m, n) arrays:

* :meth:`Kernels.ws_search` / :meth:`Kernels.ws_range` — one design, all poses (5.4)/(5.16),
  in blocks, optionally stopping after a block once the design is proven no better than the
  incumbent (§5.5's truncated workspace search);
* :meth:`Kernels.design_sweep` — all live designs of a range at one or two poses (5.6)/(5.11)
  and (5.18), culling (5.7)/(5.19) and choosing the next candidate (5.8)/(5.20);
* :meth:`Kernels.exhaustive` — every design at every pose, the global search of Table 5.7.

Each loop is split into tasks (a range of designs or of poses), and each task is one call of
an ordinary module-level compiled function that releases the GIL (:func:`_ws_piece`,
:func:`_sweep_chunk`, :func:`_exhaustive_chunk`, :func:`_alive_chunk`), run on a pool of
threads (:func:`_run_tasks`; as many as ``numba.get_num_threads()``). Tasks write disjoint
slices and their records are combined in a fixed order, so results do not depend on the
thread count or on timing. The workspace search and the exhaustive search share one compiled
loop over poses (:func:`_ws_scan`), so every pair of both is evaluated by the same code. The
task functions are compiled once per machine and design-matrix shape (Numba's on-disk cache,
stamped with the engine's sources: :mod:`isocull._numba.cache`) with a pipeline that removes the
reference counting of inlined helpers and makes the shape a compile-time constant
(:mod:`isocull._numba.pipeline`: a task's first argument is a :class:`~isocull._numba.pipeline.Shape`), so a
task holds only its shape's code — the 2 × 2 closed form, or the 6 × 6 certificates, not both;
a diagonal normalization, or a full task matrix T(x), not both (``Shape.general``) — and every loop
over the matrix has constant bounds; tasks not yet on disk are compiled side by side in child
processes (:func:`precompile`). The robot's matrix kernel reaches them as a first-class function
(a pointer of type :data:`KERNEL_SIGNATURE`, rebuilt in the task from its addresses:
:func:`kernel_at`), not as code compiled into them, so one compiled engine serves every
robot of a shape — a new robot of a shape already compiled costs only the compilation of its own
kernel — and editing a kernel can
never leave stale machine code inside the engine (Numba recompiles the kernel from its own
file; the engine calls whatever the pointer holds).

Why not Numba's parallel loops (``prange``), the first design: its parfor passes deep-copy
and copy-propagate the loop body's IR at a cost superlinear in its size, and LLVM re-optimizes
every linked helper once per loop and again for the generated gufunc — 150–170 s for the
first run on a machine, against 6–9 s now for the first study of a matrix shape, 2 × 2 to 6 × 6 (17–27 s
before the shape was a constant), at the same speed per pair or better (benchmarks.md).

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

import atexit
import functools
import itertools
import math
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import numba
from llvmlite import ir
from numba import njit, typeof, types
from numba.core import cgutils
from numba.core.caching import FunctionCache
from numba.extending import intrinsic

from isocull._numba import cache as _cache

from isocull.engine import svd as _svd
from isocull._numba.pipeline import EnginePipeline, Shape, ShapeType
from isocull.engine.svd import (CERT_MARGIN, MAX_DIM, extreme_sv_of, gram_diag_into, gram_into, gram_offdiag_into, rayleigh_lower,
                          shifted_pd, shifted_pd_both)
from isocull.model.expressions import STACK, run_program
from isocull.model.orientation import rotation_into

__all__ = ["INDEX_GII", "INDEX_INERTIA", "INDEX_INVCOND", "KERNEL_SIGNATURE", "Kernels", "WS_START", "build_kernels",
           "tasks_needed"]

INDEX_GII = 0
INDEX_INVCOND = 1
INDEX_INERTIA = 2

# iparams layout
I_CONV, I_M, I_N, I_INDEX, I_AUG, I_ROTCOL, I_SCALED, I_DIAG, I_FRAME, I_CERT, I_TAIL = range(11)
FRAME_BASE, FRAME_PLANAR, FRAME_SPATIAL = 0, 1, 2

_F32_INF = np.float32(np.inf)

#: The extremes (lo, i_lo, far, hi, i_hi) before any pose: the start of every workspace search.
WS_START = (math.inf, -1, 0.0, -math.inf, -1)

#: The type of every robot matrix kernel: kernel(p, x, out) -> distance (see isocull.robots.base).
KERNEL_SIGNATURE = types.float64(types.float64[::1], types.float64[::1], types.float64[:, ::1])
_KERNEL = types.FunctionType(KERNEL_SIGNATURE)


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


# The per-pair helpers take the arrays of ctx, not ctx: reading an array out of a tuple
# costs an atomic reference-count update, which inside the hot loops made the two
# threads fight over the same cache lines (measured: 2× slower, 1.2× scaling). The loops
# unpack ctx once per chunk; the helpers are inlined into them.
@njit(cache=True, error_model="numpy", inline="always")
def decode_a(d, slots, sizes, offs, vals, template, sj_slot, sj_fixed, conv, code, consts, p, sjv, stk):
    for i in range(template.shape[0]):
        p[i] = template[i]
    r = d
    for k in range(slots.shape[0] - 1, -1, -1):
        i = r % sizes[k]
        r //= sizes[k]
        p[slots[k]] = vals[offs[k] + i]
    return _derive(sj_slot, sj_fixed, conv, code, consts, p, sjv, stk)


@njit(cache=True, error_model="numpy", inline="always")
def _derive(sj_slot, sj_fixed, conv, code, consts, p, sjv, stk):
    """The derived parameters and constraints (the design's program) and the actuator scales: feasibility."""
    ok = run_program(code, consts, p, stk)
    for j in range(sj_slot.shape[0]):
        s = p[sj_slot[j]] if sj_slot[j] >= 0 else sj_fixed[j]
        sjv[j] = s if conv == 0 else 1.0 / s
    return ok


# Loops over consecutive designs count their grid digits like an odometer: design d + 1's digits
# are d's plus one in the last place, with carries; :func:`decode_a`'s integer divisions (one per
# axis, ≈ 40 cycles each) were most of a sweep pair's decoding. The parameters are the same.
@njit(cache=True, error_model="numpy", inline="always")
def digits_of(d, sizes, dig):
    """dig = the grid digits of design d (the last axis varies fastest)."""
    r = d
    for k in range(sizes.shape[0] - 1, -1, -1):
        dig[k] = r % sizes[k]
        r //= sizes[k]


@njit(cache=True, error_model="numpy", inline="always")
def advance(sizes, dig):
    """dig += 1: the digits of the next design; returns the first digit that changed (−1: all wrapped)."""
    k = sizes.shape[0] - 1
    while k >= 0:
        dig[k] += 1
        if dig[k] < sizes[k]:
            return k
        dig[k] = 0
        k -= 1
    return k


@njit(cache=True, error_model="numpy", inline="always")
def decode_digits(dig, slots, offs, vals, template, sj_slot, sj_fixed, conv, code, consts, p, sjv, stk):
    """:func:`decode_a` from the design's digits (:func:`digits_of`, :func:`advance`): the same p, sjv, feasibility."""
    for i in range(template.shape[0]):
        p[i] = template[i]
    for k in range(slots.shape[0]):
        p[slots[k]] = vals[offs[k] + dig[k]]
    return _derive(sj_slot, sj_fixed, conv, code, consts, p, sjv, stk)

@njit(cache=True, error_model="numpy", inline="always")
def decode_next(dig, low, tail, tab, tslots, slots, offs, vals, template, sj_slot, sj_fixed, conv, code, consts, p, sjv,
                stk):
    """:func:`decode_digits`, or only its last axis's part when that is all that changed.

    ``low`` is the first digit changed since p, sjv were last decoded (−1 before the first);
    ``tail`` the program from the derived values that read the last axis on, with every
    constraint (:attr:`isocull.model.designspace.DesignSpace.tail_pc`; an empty array: no split), and
    ``tab``, ``tslots`` the values of it that depend on the last axis alone, one row per value of
    that axis (:attr:`~isocull.model.designspace.DesignSpace.tail_table`; ``tail`` is then the rest of it).
    When only the last digit changed, the other parameters in p are this design's already (p is
    read only by a robot kernel), so the last axis's value, its row of the table and ``tail`` give
    the same p, sjv and feasibility as the whole decode, in a third of the time (Table 5.5: 58 →
    17 ns; with its tie η₂ = η₁ in the table, a certified sweep spends 8 ns less per design).
    """
    last = slots.shape[0] - 1
    if tail.shape[0] == 0 or low < last:
        return decode_digits(dig, slots, offs, vals, template, sj_slot, sj_fixed, conv, code, consts, p, sjv, stk)
    i = dig[last]
    p[slots[last]] = vals[offs[last] + i]
    for j in range(tslots.shape[0]):
        p[tslots[j]] = tab[i, j]
    ok = True
    if tail.shape[0] > 1:  # more than the end: assignments not in the table, or constraints
        ok = run_program(tail, consts, p, stk)
    for j in range(sj_slot.shape[0]):
        if sj_slot[j] >= 0:  # the fixed ones are as the whole decode left them
            s = p[sj_slot[j]]
            sjv[j] = s if conv == 0 else 1.0 / s
    return ok


@njit(cache=True, error_model="numpy", inline="always")
def tail_program(code, ip):
    """The tail of the design's program (:func:`decode_next`), thread-local; empty if it has none."""
    t = ip[I_TAIL]
    if t < 0:
        return code[:0].copy()
    return code[t:].copy()


@njit(cache=True, error_model="numpy")
def decode(d, ctx, p, sjv, stk):
    slots, sizes, offs, vals, template, poses, sj_slot, sj_fixed, T, st, ip, fp, code, consts, _order, _tab, _tsl = ctx
    return decode_a(d, slots, sizes, offs, vals, template, sj_slot, sj_fixed, ip[I_CONV], code, consts, p, sjv, stk)

@njit(cache=True, error_model="numpy", inline="always")
def _frame_task_matrix(ip, fp, st, x, Tx):
    """T(x) for task specifications in the end-effector frame (§4.2 after (4.12), §7.2).

    S_T(x) = S_R(x) S'_R S'_T: S_R(x) turns the end-effector frame into the base frame; planar,
    the rotation of (4.8) by the pose's angle θ (written, with S'_R's α, as (4.8) at α − θ);
    spatial, Diag(C, C) (or C for a 3-axis task) with C the platform orientation of (B.1).
    T is S_T^{-T} = S_R diag(1/s) (parallel), S_T (mass, velocity) or S_Tᵀ (serial).
    """
    conv = ip[I_CONV]
    k = Tx.shape[0]
    for i in range(k):
        for j in range(k):
            Tx[i, j] = 0.0
    if ip[I_FRAME] == FRAME_PLANAR:
        a = fp[0] - x[ip[I_ROTCOL]]
        c = math.cos(a)
        s = math.sin(a)
        for i in range(k):
            Tx[i, i] = 1.0
        Tx[0, 0] = c
        Tx[0, 1] = s
        Tx[1, 0] = -s
        Tx[1, 1] = c
    else:
        rc = ip[I_ROTCOL]
        C = np.empty((3, 3))
        rotation_into(x[rc], x[rc + 1], x[rc + 2], C)
        for b in range(0, k, 3):
            for i in range(3):
                for j in range(3):
                    Tx[b + i, b + j] = C[i, j]
    for i in range(k):
        for j in range(k):
            Tx[i, j] *= st[j] if conv != 0 else 1.0 / st[j]
    if conv == 2:  # serial: T = S_Tᵀ
        for i in range(k):
            for j in range(i + 1, k):
                t = Tx[i, j]
                Tx[i, j] = Tx[j, i]
                Tx[j, i] = t


@njit(cache=True, error_model="numpy", inline="always")
def _scale_diagonal(G, Gs, T, sjv, conv, m, n):
    """Gs = rows and columns of G scaled by diagonal T and sjv; False if an entry is not finite.

    One finiteness test of the sum (NaN and inf propagate), entry by entry only if it fails. The
    sum is taken row by row (m short chains of additions instead of one of m·n: 6 × 6, 36 dependent
    additions were ≈ 40 ns of latency); the order cannot change the answer (an overflow to inf
    only sends the test to the entry-by-entry check).
    """
    tot = 0.0
    for i in range(m):
        r = T[i, i] if conv == 2 else sjv[i]
        rs = 0.0
        for j in range(n):
            g = G[i, j] * r * (sjv[j] if conv == 2 else T[j, j])
            Gs[i, j] = g
            rs += g
        tot += rs
    if not np.isfinite(tot):
        for i in range(m):
            for j in range(n):
                if not np.isfinite(Gs[i, j]):
                    return False
    return True


@njit(cache=True, error_model="numpy", inline="always")
def scaled_matrix(mk, m, n, general, p, sjv, x, ip, fp, T, st, G, Gs, Tx):
    """(code, distance, Ĝ): the m × n design matrix at x, normalized (scaling module).

    code 0: reachable with finite entries; 1: unreachable (distance > 0, or NaN); 2: a
    non-finite entry. Ĝ is G or Gs, valid for code 0. m, n and ``general`` are the task's
    constants (:class:`~isocull._numba.pipeline.Shape`): without ``general`` a scaled study's T is
    diagonal in the base frame (:func:`shape_of`), and only that path is compiled.
    """
    dist = mk(p, x, G)
    if dist != 0.0:
        return 1, dist, G
    H = G
    if ip[I_SCALED] != 0:
        conv = ip[I_CONV]
        H = Gs
        if general:
            pass
        else:  # T diagonal (the usual case: no S'_R)
            ok = _scale_diagonal(G, Gs, T, sjv, conv, m, n)
            return (0 if ok else 2), 0.0, H
        TT = T
        if ip[I_FRAME] != FRAME_BASE:
            _frame_task_matrix(ip, fp, st, x, Tx)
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
    for i in range(m):
        for j in range(n):
            if not np.isfinite(H[i, j]):
                return 2, 0.0, H
    return 0, 0.0, H


@njit(cache=True, error_model="numpy", inline="always")
def index_values(ip, code, dist, smin, smax):
    """(v0, v1, code) of a pair from its matrix code and (exact) extreme singular values.

    GII: (σ_min, σ_max); an unreachable pose gives (0, −distance): singular, no σ_max
    information, and ranked by distance; a non-finite one (0, 0). Local index: (s, 0).
    """
    kind = ip[I_INDEX]
    if code == 1:
        if kind == INDEX_GII:
            return 0.0, -dist, 1
        if ip[I_AUG] != 0:
            if dist != dist or dist < 0.0:
                dist = math.inf
            return 1.0 / (1.0 + dist) - 1.0, 0.0, 1
        return 0.0, 0.0, 1
    if code == 2:
        return 0.0, 0.0, 2
    if kind == INDEX_GII:
        return smin, smax, 0
    if kind == INDEX_INVCOND:
        return (smin / smax if smax > 0.0 else 0.0), 0.0, 0
    return 1.0 / (1.0 + smax), 0.0, 0


@njit(cache=True, error_model="numpy", inline="always")
def certify_pose(H, m, n, lo, hi, A, W, D1, D2):
    """True if pose's σ_min ≥ lo and σ_max ≤ hi are certain (workspace search, §5.5's extremes).

    A − (lo² + ε)I and (hi² − ε)I − A positive definite (two interleaved LDLᵀ factorizations,
    :func:`isocull.engine.svd.shifted_pd_both`), A the Gram matrix of Ĝ; a pose that passes cannot
    move the running extremes (the exact path would find σ_min ≥ lo and σ_max ≤ hi, strict
    comparisons), so it needs no singular values.
    """
    if not (hi > 0.0 and hi < math.inf and lo < math.inf):
        return False
    # both sides always: with lo = 0 a pose must still show σ_min > 0 (A − mg·I positive definite), or a
    # singular pose of smaller index could tie x̲ and be skipped (the exact path breaks ties by index)
    k, tr = gram_into(H, m, n, A)
    mg = CERT_MARGIN * tr
    shi = hi * hi * (1.0 - 1e-12) - mg
    return shifted_pd_both(A, k, lo * lo * (1.0 + 1e-12) + mg, shi, W, D1, D2)


@njit(cache=True, error_model="numpy", inline="always")
def certify_cull(H, m, n, u, l, s_hat, A, W, D):
    """(culled, l'): is the design's bound at this pose certainly below ŝ (design sweep, 5.7)?

    First the column norms of Ĝ (the Gram matrix's diagonal: σ_min ≤ min_j ‖ĝ_j‖ and
    σ_max ≥ max_j ‖ĝ_j‖), for a sixth of the Gram matrix's products (Table 5.5's first sweep,
    13.7 M designs: 44.5 % culled by them, 52.9 % by the LDLᵀ test, 2.6 % left to the exact
    path). Then l' = max(l, a σ_max lower bound from a Rayleigh quotient) is what the exact
    path's σ_max cannot fall below; the design is culled if u/l' < ŝ, or if the pivots of an LDLᵀ factorization show λ_min(A) < (ŝ l')², with margins
    covering the float32 bounds' outward rounding (2⁻²³) and the exact path's own rounding, so a
    certified cull is one the exact path would make too.
    """
    k, dlo, dhi, tr = gram_diag_into(H, m, n, A)
    mg = CERT_MARGIN * tr
    # σ_min² ≤ min diag(A) and σ_max² ≥ max diag(A), and the exact path's λ are within mg of the true
    # ones; only where the exact path's float32 bounds would not saturate (1e-20 < σ_max < 1e30), so
    # that this test culls no design the exact path keeps (mg also keeps it to ŝ > 1e-5)
    if dhi < 1e60 and dhi > 1e-40 and (dlo + mg) * (1.0 + 1e-6) < s_hat * s_hat * (dhi - mg):
        return True, l
    gram_offdiag_into(H, m, n, A, k)
    l2 = l
    lam = rayleigh_lower(A, k) * (1.0 - 1e-9) - mg
    if lam > 0.0:
        lc = down32(math.sqrt(lam))
        if lc > l2:
            l2 = lc
    if ratio_bound(u, l2) < s_hat:
        return True, l2
    thr = s_hat * np.float64(l2) * (1.0 - 1e-6)
    t = thr * thr - mg
    if t > 0.0 and not shifted_pd(A, k, t, False, W, D):
        return True, l2
    return False, l2


@njit(cache=True, error_model="numpy", inline="always")
def _certificates(ip):
    """Certificates apply to the GII with a general (≥ 4 × 4) matrix; closed forms are cheaper below.

    (The loops test ``m >= 4 and n >= 4`` on the task's constants before calling a certificate, so
    that below 4 × 4 the certificates' code is compiled out.)"""
    return ip[I_CERT] != 0 and ip[I_INDEX] == INDEX_GII and min(ip[I_M], ip[I_N]) >= 4


@njit(cache=True, error_model="numpy")
def _chunk_arrays(ctx):
    """ctx's arrays for one chunk of a loop, and the scaling convention.

    code and consts are copied (thread-local): run_program is a call, a call's array
    arguments get reference counts, and counts on shared arrays make the threads contend.
    """
    slots, sizes, offs, vals, _tp, _ps, sj_slot, sj_fixed, T, st, ip, fp, code, consts, _order, tab, tsl = ctx
    return (slots, sizes, offs, vals, sj_slot, sj_fixed, T, st, ip, fp, code.copy(), consts.copy(), ip[I_CONV], tab,
            tsl)

@njit(cache=True, error_model="numpy")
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
        np.empty((MAX_DIM, MAX_DIM)),
    )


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


#: The compiled functions a task calls through pointers, as it receives them: the (C wrapper, Python
#: object, compiled function) addresses of the robot kernel's :data:`KERNEL_SIGNATURE` overload and of
#: the general SVD path compiled for the task's shape (:func:`_sv_task` for :func:`sv_signature`; zeros for
#: shapes that never take it), from which :func:`kernel_at` and :func:`svd_at` rebuild the
#: first-class function values (:func:`kernel_ref`).
KERNEL_REF = types.UniTuple(types.intp, 6)


def sv_signature(shape_type):
    """The signature of :func:`_sv_task` for a task's ShapeType, which the tasks call it through."""
    return types.UniTuple(types.float64, 2)(shape_type, _F2, types.int64, types.int64, _F2, _F1, _F1)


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
    """The robot kernel (a :data:`_KERNEL` function value) from its addresses (:func:`kernel_ref`).

    A task called with the kernel itself converts it to a function pointer on every call: Numba's
    unboxing of a first-class function calls back into Python twice (the compiled wrapper's and the
    function's address, each unpickling the signature), 49 µs per call, under the GIL; a sweep is 64
    tasks, a workspace search dozens. The addresses are what that unboxing finds, taken once per
    robot kernel (:meth:`Kernels.ref`); the value built here is the one it builds.
    """
    if ref != KERNEL_REF:
        return None

    def codegen(context, builder, signature, args):
        return _function_value(context, builder, _KERNEL, args[0], 0)

    return _KERNEL(ref), codegen


@intrinsic
def svd_at(typingctx, ref, sh):
    """The general SVD path compiled for the task's shape (:func:`_sv_task`), as a function value, from its
    addresses (:func:`kernel_ref`).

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


def _addresses(fn, sig) -> tuple[int, int, int]:
    """(C wrapper, dispatcher object, compiled function) addresses of fn's overload for sig (compiled or loaded
    if needed): those Numba's own conversion of fn to a first-class function looks up
    (``numba.experimental.function_type``); valid while fn lives, in this process."""
    from numba.experimental.function_type import _get_jit_address, _get_wrapper_address

    # by its argument types first: given the whole signature, Numba would compile (and cache) it anew under
    # that key, though an overload for these arguments is in the cache already
    fn.compile(sig.args)
    return _get_wrapper_address(fn, sig), id(fn), _get_jit_address(fn, sig)


def takes_general_svd(shape: Shape) -> bool:
    """Whether a task of this shape can call the general SVD path (:func:`isocull.engine.svd.extreme_sv_of`:
    not 2 × 2, which has its closed form everywhere, nor a single row or column)."""
    return not ((shape.m == 2 and shape.n == 2) or shape.m == 1 or shape.n == 1)


@functools.lru_cache(maxsize=None)
def _svd_ref(shape: Shape) -> tuple[int, ...]:
    return _addresses(_sv_task, sv_signature(typeof(shape))) if takes_general_svd(shape) else (0, 0, 0)


def kernel_ref(matrix_kernel, shape: Shape) -> tuple[int, ...]:
    """What the tasks of this shape take as ``kref`` (:data:`KERNEL_REF`) for a compiled robot kernel: its
    addresses, then those of the general SVD path compiled for the shape (:func:`_sv_task`; looked up once
    per process; zeros where the shape never takes it)."""
    return (*_addresses(matrix_kernel, KERNEL_SIGNATURE), *_svd_ref(shape))


@njit(cache=True, error_model="numpy", nogil=True, pipeline_class=EnginePipeline)
def _sv_task(sh, G, m, n, A, diag, off):
    """:func:`isocull.engine.svd.sv_general` of the leading sh.m × sh.n block of G, compiled per shape (m and n
    are the shape's constants, its loops unrolled; the arguments m, n are the calling convention of
    :func:`isocull.engine.svd.extreme_sv_of`). The tasks call it through a pointer (:func:`svd_at`); the same
    operations as the generic copy, so the same values."""
    return _svd.sv_gram(G, sh.m, sh.n, A, diag, off)


#: How many poses ahead the workspace search prefetches (a pair takes 0.2–1 µs, a miss ≈ 0.1 µs).
_PREFETCH = 4


@njit(cache=True, error_model="numpy", nogil=True, pipeline_class=EnginePipeline)
def _ws_scan(sh, mk, svd, poses, order, p, sjv, ip, fp, T, st, G, Gs, Tx, A, dg, of, W, xv, a, b, lo_b, hi_b, cert):
    """Positions [a, b) of one design (p, sjv): its extremes and counts; the loop of both searches.

    Position t is pose ``order[t]``, the workspace's search order (the exhaustive search's min/max do
    not depend on the order). Every array is the caller's, thread-local but for poses and order
    (read-only; their reference counts change once per call, not per pose).
    Returns (lo, i_lo, far, hi, i_hi, n_unreach, n_nonfinite): x̲ is the least (v0, far, pose)
    and x̃ the greatest (v1, −pose) over the range, starting from :data:`WS_START`, so the
    records of disjoint ranges combine exactly (:func:`_merge_extremes`). A pose certified
    against (lo_b, hi_b), the extremes before this search step, cannot move them and is skipped.
    """
    kind = ip[I_INDEX]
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
        code, dist, H = scaled_matrix(mk, m, n, general, p, sjv, xv, ip, fp, T, st, G, Gs, Tx)
        # (m ≥ 4 first: below it the branch and the certificate's code are compiled out, see _certificates)
        if m >= 4 and n >= 4 and code == 0 and cert and certify_pose(H, m, n, lo_b, hi_b, A, W, dg, of):
            continue  # certainly not a new extreme
        smin = 0.0
        smax = 0.0
        if code == 0:
            smin, smax = extreme_sv_of(H, m, n, A, dg, of, svd, sh, W)
        v0, v1, code = index_values(ip, code, dist, smin, smax)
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


@njit(cache=True, error_model="numpy", nogil=True, pipeline_class=EnginePipeline)
def _ws_piece(sh, kref, ctx, p0, sjv0, a, b, lo_b, hi_b, cert):
    """Search positions [a, b) of one design (p0, sjv0) in search order (one task; :func:`_ws_scan`)."""
    mk = kernel_at(kref)
    poses = ctx[5]
    ip, fp, T, st = ctx[10].copy(), ctx[11].copy(), ctx[8].copy(), ctx[9].copy()
    p = p0.copy()  # thread-local: reference counts on shared arrays make the threads contend
    sjv = sjv0.copy()
    G, Gs, Tx, A, dg, of, W = _scratch(ctx)
    xv = np.empty(poses.shape[1])
    return _ws_scan(sh, mk, svd_at(kref, sh), poses, ctx[14], p, sjv, ip, fp, T, st, G, Gs, Tx, A, dg, of, W, xv, a, b, lo_b, hi_b, cert)


def _merge_extremes(e, r):
    """Extremes e = (lo, i_lo, far, hi, i_hi) combined with a piece's record r (same order as :func:`_ws_piece`)."""
    lo, i_lo, far, hi, i_hi = e
    v0, x0, fk, v1, x1 = r[0], r[1], r[2], r[3], r[4]
    if v0 < lo or (v0 == lo and (fk < far or (fk == far and x0 < i_lo))):
        lo, i_lo, far = v0, x0, fk
    if v1 > hi or (v1 == hi and x1 < i_hi):
        hi, i_hi = v1, x1
    return lo, i_lo, far, hi, i_hi


@njit(cache=True, error_model="numpy", nogil=True, pipeline_class=EnginePipeline)
def _sweep_chunk(sh, kref, d0, d1, ctx, ub, lb, alive, xa, xb, s_hat, inc, base):
    """The design sweep (5.6)/(5.7) of designs [d0, d1) (one task; see :func:`_design_sweep`).

    Returns (present, culled, evals, n_unreach, n_nonfinite, best_bound, best_index).
    """
    mk = kernel_at(kref)
    sv_gen = svd_at(kref, sh)
    poses = ctx[5]
    template = ctx[4]
    kind = ctx[10][I_INDEX]
    G, Gs, Tx, A, dg, of, W = _scratch(ctx)
    p = np.empty(template.shape[0])
    sjv = np.empty(max(ctx[6].shape[0], 1))
    stk = np.empty(STACK)
    slots, sizes, offs, vals, sj_slot, sj_fixed, T, st, ip, fp, code_, consts, conv, tab, tsl = _chunk_arrays(ctx)
    cert = _certificates(ip)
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
    tail = tail_program(code_, ip)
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
            code, dist, H = scaled_matrix(mk, m, n, general, p, sjv, xva if w == 0 else xvb, ip, fp, T, st, G, Gs,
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
            a, b, code = index_values(ip, code, dist, smin, smax)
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


@njit(cache=True, error_model="numpy", nogil=True, pipeline_class=EnginePipeline)
def _alive_chunk(d0, d1, ctx, alive, base):
    """Feasibility (the constraints hold) of designs [d0, d1) into alive: (count, first feasible index)."""
    template = ctx[4]
    p = np.empty(template.shape[0])
    sjv = np.empty(max(ctx[6].shape[0], 1))
    stk = np.empty(STACK)
    cnt = 0
    first = -1
    slots, sizes, offs, vals, sj_slot, sj_fixed, T, st, ip, fp, code_, consts, conv, tab, tsl = _chunk_arrays(ctx)
    dig = np.empty(sizes.shape[0], dtype=np.int64)
    digits_of(d0, sizes, dig)
    tail = tail_program(code_, ip)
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


@njit(cache=True, error_model="numpy", nogil=True, pipeline_class=EnginePipeline)
def _exhaustive_chunk(sh, kref, d0, d1, start, ctx, values):
    """Exact index of designs [d0, d1) into values[d − start]: (evals, n_unreach, n_nonfinite, feasible).

    Each design's whole workspace through :func:`_ws_scan` without certificates, the workspace
    search's own loop: one code path evaluates every pair of both searches.
    """
    mk = kernel_at(kref)
    svd = svd_at(kref, sh)
    poses = ctx[5]
    template = ctx[4]
    kind = ctx[10][I_INDEX]
    M = poses.shape[0]
    G, Gs, Tx, A, dg, of, W = _scratch(ctx)
    p = np.empty(template.shape[0])
    sjv = np.empty(max(ctx[6].shape[0], 1))
    stk = np.empty(STACK)
    slots, sizes, offs, vals, sj_slot, sj_fixed, T, st, ip, fp, code_, consts, conv, tab, tsl = _chunk_arrays(ctx)
    xv = np.empty(poses.shape[1])
    evals = 0
    nu = 0
    nn = 0
    ok = 0
    # 0 and False as typed values: literal arguments would compile _ws_scan once more
    first = M - M
    no = M < 0
    for d in range(d0, d1):
        if not decode_a(d, slots, sizes, offs, vals, template, sj_slot, sj_fixed, conv, code_, consts, p, sjv, stk):
            values[d - start] = np.nan
            continue
        ok += 1
        lo, _il, _far, hi, _ih, u, f = _ws_scan(sh, mk, svd, poses, ctx[14], p, sjv, ip, fp, T, st, G, Gs, Tx, A, dg, of,
                                                W, xv, first, M, -math.inf, math.inf, no)
        nu += u
        nn += f
        evals += M
        if kind == INDEX_GII:
            values[d - start] = (lo / hi) if (lo > 0.0 and hi > 0.0) else 0.0
        else:
            values[d - start] = lo
    return evals, nu, nn, ok


# -- running the compiled tasks on threads ------------------------------------------------------
#
# The loops are driven from Python: each task is one call of a compiled function that releases
# the GIL (nogil), run on a pool of threads. Numba's parallel loops (prange) were the first
# design; their compile passes cost time superlinear in the size of the loop body (the
# parfor passes deep-copy and copy-propagate its IR, and LLVM re-optimizes every linked
# helper once per loop and once more for the gufunc): 2.5 minutes for the first run on a
# machine. Tasks are a few milliseconds each, so the dispatch (≈ 10 µs) does not show.

# (and two helpers compiled like tasks, so that the plan can give them to any worker: "svd_general", the
# general SVD path the tasks call through a pointer, and "decode", which a workspace search calls first)
_FUNCS = {"ws_piece": _ws_piece, "sweep_chunk": _sweep_chunk, "alive_chunk": _alive_chunk,
          "exhaustive_chunk": _exhaustive_chunk, "svd_general": _sv_task, "decode": decode}
_COMPILED: dict[tuple[str, object], object] = {}
# each task's signature for a ShapeType and a ctx type (the feasibility task does not read the matrix)
_ARGS = {
    "ws_piece": lambda st, ctx: (st, KERNEL_REF, ctx, types.float64[::1], types.float64[::1], types.int64, types.int64,
                                 types.float64, types.float64, types.boolean),
    "sweep_chunk": lambda st, ctx: (st, KERNEL_REF, types.int64, types.int64, ctx, types.float32[::1],
                                    types.float32[::1], types.uint8[::1], types.int64, types.int64, types.float64,
                                    types.int64, types.int64),
    "alive_chunk": lambda st, ctx: (types.int64, types.int64, ctx, types.uint8[::1], types.int64),
    "exhaustive_chunk": lambda st, ctx: (st, KERNEL_REF, types.int64, types.int64, types.int64, ctx, types.float64[::1]),
    "svd_general": lambda st, ctx: sv_signature(st).args,
    "decode": lambda st, ctx: (types.int64, ctx, types.float64[::1], types.float64[::1], types.float64[::1]),
}
_SHAPE_FREE = frozenset({"alive_chunk", "decode"})
_HELPERS = frozenset({"svd_general", "decode"})
_POOL: ThreadPoolExecutor | None = None
_POOL_LOCK = threading.Lock()


def shape_of(ctx: tuple) -> Shape:
    """The design matrix's shape of a problem's ctx (its iparams), and whether its T is general (not diagonal
    in the base frame: :class:`~isocull._numba.pipeline.Shape`)."""
    ip = ctx[10]
    general = ip[I_SCALED] != 0 and not (ip[I_DIAG] != 0 and ip[I_FRAME] == FRAME_BASE)
    return Shape(int(ip[I_M]), int(ip[I_N]), bool(general))


def _key(name: str, shape: Shape, ct) -> tuple:
    return (name, None if name in _SHAPE_FREE else shape, ct)


def _compiled(name: str, ctx: tuple):
    """The compiled task ``name`` for ctx's matrix shape and array types (loaded from the disk cache when it can be).

    A callable taking the task's arguments after the shape. The cache is stamped with the engine's source
    files (:func:`isocull._numba.cache.engine_sources`), so an edit to any module the tasks compile in (``_svd``,
    ``expressions``, …) recompiles them.
    """
    sh = shape_of(ctx)
    ct = typeof(ctx)
    key = _key(name, sh, ct)
    fn = _COMPILED.get(key)
    if fn is None:
        # the overload's own entry point, not the dispatcher: no typing of the arguments per call, and a
        # robot kernel passed in converts to the function-pointer type (a dispatcher would compile anew)
        entry = _FUNCS[name].compile(_ARGS[name](typeof(sh), ct))
        fn = entry if name in _SHAPE_FREE else functools.partial(entry, sh)
        _COMPILED[key] = fn
    return fn


def _cached(name: str, sig) -> bool:
    """True if task ``name`` for ``sig`` can be loaded from the disk cache (or is already compiled)."""
    fn = _FUNCS[name]
    if sig in fn.overloads:
        return True
    cache = getattr(fn, "_cache", None)
    # (the tasks' caches are stamped with the engine's sources, _cache._Cache; _svd's are Numba's own)
    if not isinstance(cache, FunctionCache):  # compiling in memory: nothing to share with other processes
        return True
    try:
        cres = cache.load_overload(sig, fn.targetctx)
    except Exception:  # an unreadable entry: Numba recompiles it
        return False
    if cres is None:
        return False
    # keep what was loaded, as Dispatcher.compile does on a cache hit (else _compiled loads it again)
    fn.targetctx.insert_user_function(cres.entry_point, cres.fndesc, [cres.library])
    fn.add_overload(cres)
    return True


#: The tasks a culling run uses, and with the exhaustive search (Table 5.7) every task.
CULLING_TASKS = ("alive_chunk", "sweep_chunk", "ws_piece")
ALL_TASKS = (*CULLING_TASKS, "exhaustive_chunk")


def tasks_needed(constrained: bool, exhaustive: bool = False) -> tuple[str, ...]:
    """The tasks a run uses: culling's, the feasibility task only for a design space with constraints
    (without them every design is feasible and none is decoded to find out: 1.5 s less to compile on a
    new machine), and with ``exhaustive`` the exhaustive search's."""
    t = CULLING_TASKS if constrained else tuple(n for n in CULLING_TASKS if n != "alive_chunk")
    return (*t, "exhaustive_chunk") if exhaustive else t
# seconds each task's first compilation takes here after the shared helpers (2 cores, 2026-12-18, the tasks
# compiled per shape and scaling kind; measured one after the other in one process, /tmp/s/ct.py), for
# sharing them out: shapes with the certificates (≥ 4 × 4; 6 × 6 measured) and those with closed forms
# (2 × 2 measured; the general SVD path 3 × 3's fallback). The exhaustive task is the workspace search's
# loop (_ws_scan) and a few lines, so the two go to one worker.
_COMPILE_S = {"sweep_chunk": 4.7, "ws_piece": 3.1, "exhaustive_chunk": 1.0, "alive_chunk": 1.5, "svd_general": 1.7,
              "decode": 0.5}
_COMPILE_S_SMALL = {"sweep_chunk": 3.1, "ws_piece": 1.9, "exhaustive_chunk": 0.9, "alive_chunk": 1.5,
                    "svd_general": 1.5, "decode": 0.5}
_TOGETHER = (("ws_piece", "exhaustive_chunk"),)
_CHILD_START_S = 1.0  # a child's interpreter start-up (imports), before its shared helpers
_SHARED_S = {"sv_2x2": 0.1, "sv_3x3": 0.5, "_scratch": 0.4}
#: What this process does between :func:`begin_compile` and its own compiling (building the problem: the
#: robot kernel and the program interpreter; the Stewart platform and a planar arm both ≈ 1.8 s).
_PARENT_START_S = 1.8


def _big(shape: Shape) -> bool:
    """Whether the shape's tasks hold the certificates (the compile-time estimates above differ)."""
    return shape.m >= 4 and shape.n >= 4


_F1 = types.float64[::1]
_F2 = types.float64[:, ::1]
_I1 = types.int64[::1]
#: typeof(:attr:`isocull.study.problem.Problem.ctx`), the same for every study (tests/test_cache.py): a task's
#: signature is known once the study's matrix shape is (its robot class says), so compiling can start
#: before the problem is built.
CTX_TYPE = types.Tuple((_I1, _I1, _I1, _F1, _F1, _F2, _I1, _F1, _F2, _F1, _I1, _F1, _I1, _F1, _I1, _F2, _I1))
_F8 = types.float64


def _shared(shape: Shape, ct) -> list[tuple[str, tuple]]:
    """The compiled helpers that the shape's tasks link (all but alive_chunk): the closed form its
    :func:`isocull.engine.svd.extreme_sv_of` keeps, and the scratch arrays. One child compiles them first, into
    the disk cache, and says so; this process waits for that before its own tasks that need them instead
    of compiling them a second time. (The general SVD path is not linked but called through pointers,
    :func:`svd_at`: it is a unit of the plan like a task, ``svd_general``, needed only to run.)"""
    m, n = shape.m, shape.n
    svd = {(2, 2): [("sv_2x2", (_F8,) * 4)], (3, 3): [("sv_3x3", (_F8,) * 9)]}.get((m, n), [])
    return [*svd, ("_scratch", (ct,))]


_NEEDS_SHARED = frozenset({"sweep_chunk", "ws_piece", "exhaustive_chunk"})
_CHILD_CODE = ("import pickle, sys\n"
               "from isocull.engine import kernels\n"
               "shared, tasks = pickle.loads(bytes.fromhex(sys.argv[1]))\n"
               "for name, sig in shared:\n"
               "    kernels._SHARED_FUNCS[name].compile(sig)\n"
               "print('shared', flush=True)\n"
               "for name, sig in tasks:\n"
               "    kernels._FUNCS[name].compile(sig)\n")


_SHARED_FUNCS = {"sv_2x2": _svd.sv_2x2, "sv_3x3": _svd.sv_3x3, "_scratch": _scratch}


def _plan(missing: list[str], max_children: int, child_start: float = _CHILD_START_S,
          parent_start: float = 0.0, costs: dict[str, float] = _COMPILE_S) -> list[list[str]]:
    """Tasks per worker: [this process's, child 1's, …], the assignment that finishes first.

    A child starts ``child_start`` seconds in (its start-up and the shared helpers), this process
    ``parent_start`` (what it does before its own compiling); tasks that share
    a compiled loop (:data:`_TOGETHER`) go to one worker. With a handful of units (a run has two to six)
    every assignment is tried and the first with the least makespan kept (greedy longest-first to the
    least-loaded worker misses it: 6.3 s against 6.1 s for culling's three tasks with a child starting
    0.7 s in); with more, greedy. Children without a task are left out.
    """
    units = [[n] for n in missing]
    for group in _TOGETHER:
        together = [u for u in units if u[0] in group]
        if len(together) > 1:
            units = [u for u in units if u[0] not in group] + [[n for n in group if [n] in together]]
    units.sort(key=lambda u: -sum(costs[t] for t in u))
    nchild = max(0, min(len(units) - 1, max_children))
    starts = [parent_start] + [child_start] * nchild
    cost = [sum(costs[t] for t in u) for u in units]

    def makespan(assign):
        loads = list(starts)
        for c, w in zip(cost, assign):
            loads[w] += c
        return max(loads)

    if len(starts) ** len(units) <= 4096:  # a handful of units: the best assignment (the first of equals)
        assign = min(itertools.product(range(len(starts)), repeat=len(units)), key=makespan)
    else:  # longest first to the least-loaded worker
        loads = list(starts)
        assign = []
        for c in cost:
            w = min(range(len(loads)), key=lambda i: loads[i])
            assign.append(w)
            loads[w] += c
    plan: list[list[str]] = [[] for _ in starts]
    for u, w in zip(units, assign):
        plan[w].extend(u)
    return [plan[0]] + [g for g in plan[1:] if g]


class _Compiling:
    """Child processes compiling tasks into the disk cache (:func:`begin_compile`), and this process's share."""

    def __init__(self, names: tuple[str, ...], shape: Shape, ct, early: bool = False) -> None:
        import os
        import pickle
        import subprocess
        import sys

        self.shape = shape
        self.ct = ct
        self.children: list = []
        self.watcher: threading.Thread | None = None
        self.shared_ready = threading.Event()  # set when the helper child has cached _SHARED, or is gone
        # the helpers compiled like tasks: the general SVD path (called through pointers) where the tasks may
        # call it, and the decoder where a workspace search runs
        units = list(names)
        if takes_general_svd(shape) and _NEEDS_SHARED.intersection(names):
            units.append("svd_general")
        if "ws_piece" in names:
            units.append("decode")
        sigs = {n: _ARGS[n](typeof(shape), ct) for n in units}
        missing = [n for n in units if _key(n, shape, ct) not in _COMPILED and not _cached(n, sigs[n])]
        try:
            cap = int(os.environ.get("ISOCULL_COMPILE_PROCESSES", "8"))
        except ValueError:
            cap = 0
        shared = _shared(shape, ct)
        child_start = _CHILD_START_S + sum(_SHARED_S[n] for n, _ in shared)
        big = _big(shape)
        plan = _plan(missing, max(0, min((os.cpu_count() or 1) - 1, cap)), child_start,
                     _PARENT_START_S if early else 0.0,
                     _COMPILE_S if big else _COMPILE_S_SMALL)
        # this process: tasks without the shared helpers first (while the helper child compiles them)
        self.mine = sorted(plan[0], key=lambda n: n in _NEEDS_SHARED)
        helper = None
        for g in plan[1:]:
            first = helper is None and any(n in _NEEDS_SHARED for n in self.mine)
            arg = pickle.dumps((shared if first else [], [(n, sigs[n]) for n in g])).hex()
            try:
                c = subprocess.Popen([sys.executable, "-c", _CHILD_CODE, arg], stdin=subprocess.DEVNULL,
                                     stdout=subprocess.PIPE if first else subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL, text=True)
            except OSError:
                break
            self.children.append(c)
            if first:
                helper = c
                self.watcher = threading.Thread(target=self._watch, args=(c,), daemon=True)
                self.watcher.start()
        if helper is None:
            self.shared_ready.set()

    def _watch(self, c) -> None:
        try:
            for line in c.stdout:
                if line.strip() == "shared":
                    break
        finally:
            self.shared_ready.set()  # also when the child failed: this process compiles them itself

    def finish(self, names: tuple[str, ...], ctx: tuple) -> None:
        """Compile this process's share, wait for the children, then load every task of ``names``."""
        try:
            for n in self.mine:
                if n in names or n in _HELPERS:
                    if n in _NEEDS_SHARED:
                        self.shared_ready.wait(120.0)
                    _compiled(n, ctx)
        finally:
            self.close()
        for n in names:
            _compiled(n, ctx)

    def close(self) -> None:
        for c in self.children:
            c.wait()
        if self.watcher is not None:
            self.watcher.join()  # the pipe is at its end: the child is gone
        for c in self.children:
            if c.stdout is not None:
                c.stdout.close()
        self.children = []
        self.watcher = None

    def abandon(self) -> None:
        """Stop children still running (this process exits without having used them: e.g. a study error)."""
        for c in self.children:
            if c.poll() is None:
                c.terminate()
        self.close()


_STARTED: _Compiling | None = None


@atexit.register
def _abandon_started() -> None:
    if _STARTED is not None:
        _STARTED.abandon()


def begin_compile(names: tuple[str, ...], shape: tuple[int, int] | tuple[int, int, bool]) -> None:
    """Start compiling the tasks ``names`` for an m × n design matrix that the disk cache lacks, in child
    processes, before the problem is built (the CLI calls this once it has read the study and its robot's
    matrix shape; a third entry True: a general task matrix, :class:`~isocull._numba.pipeline.Shape`):
    :func:`precompile` then does this process's share and waits (and compiles for itself if the problem's
    shape turns out to be another)."""
    global _STARTED
    if _STARTED is None:
        general = bool(shape[2]) if len(shape) > 2 else False
        _STARTED = _Compiling(names, Shape(int(shape[0]), int(shape[1]), general), CTX_TYPE, early=True)


def precompile(names: tuple[str, ...], ctx: tuple) -> None:
    """Compile the tasks ``names`` for ctx, those missing from the disk cache in parallel processes.

    Numba compiles one function at a time in a process (a global lock), and the first run on a
    machine compiles three or four tasks one after the other (≈ 35–45 s). When two or more are
    missing from the cache and there is more than one CPU, they are shared out (:func:`_plan`)
    between this process and child processes (``python -c``, same
    interpreter and environment, so the same stamped cache entries: :mod:`isocull._numba.cache`),
    which compile theirs into the cache; this process then loads those from it. The first child
    compiles the small helpers that all but one task link (:func:`_shared`) before its tasks, and this
    process waits for them rather than compiling them again; the general SVD path (:func:`_sv_task`,
    called through a pointer) and the decoder are units of the plan like the tasks. A child that fails, for any reason, costs only its
    time: the task is compiled here as before. ``ISOCULL_COMPILE_PROCESSES`` caps the children
    (0: none). Started early by :func:`begin_compile`, for the same tasks and ctx type, the
    children are those already running.
    """
    global _STARTED
    ct = typeof(ctx)
    shape = shape_of(ctx)
    started, _STARTED = _STARTED, None
    if started is not None and (started.ct != ct or started.shape != shape):
        started.close()  # compiled for another shape or ctx type: of no use here
        started = None
    (started or _Compiling(names, shape, ct)).finish(names, ctx)


def _threads() -> int:
    """How many threads the engine uses: Numba's thread count (``numba.set_num_threads``, NUMBA_NUM_THREADS)."""
    return max(1, numba.get_num_threads())


def _run_tasks(fn, arglist: list[tuple]) -> list:
    """[fn(*args) for args in arglist], on up to :func:`_threads` threads (results in order)."""
    k = min(_threads(), len(arglist))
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


def _ranges(start: int, end: int, nchunk: int) -> list[tuple[int, int]]:
    per = (end - start + nchunk - 1) // nchunk
    return [(start + c * per, min(end, start + (c + 1) * per)) for c in range(nchunk) if start + c * per < end]


def _early_value(kind, lo, hi):
    """The truncation test's value of a partial search: min σ_min / max σ_max so far (GII), else lo."""
    if kind != INDEX_GII:
        return lo
    if hi > 0.0:
        return ratio_bound.py_func(lo, hi)
    return 0.0 if lo <= 0.0 else math.inf


# A workspace search proceeds in rounds of 1, 2, 4, … blocks (at most this many): one block
# first, as a candidate worse than the incumbent usually shows it in the first block (§5.5),
# then larger rounds so that a complete search of millions of poses costs a few dozen rounds.
_ROUND_BLOCKS = 64
_MIN_PIECE = 256  # poses: below this a block is not split between threads


class Kernels:
    """The engine loops bound to one robot matrix kernel."""

    def __init__(self, matrix_kernel):
        self.matrix_kernel = matrix_kernel
        self._ref: dict[Shape, tuple[int, ...]] = {}

    def ref(self, ctx) -> tuple[int, ...]:
        """The kernel as the tasks of ctx's shape take it (:func:`kernel_ref`), looked up once per process."""
        sh = shape_of(ctx)
        r = self._ref.get(sh)
        if r is None:
            r = self._ref[sh] = kernel_ref(self.matrix_kernel, sh)
        return r

    def __getstate__(self):
        return {"matrix_kernel": self.matrix_kernel, "_ref": {}}  # addresses mean nothing in another process

    def ws_search(self, d, ctx, s_hat, inc, early, block):
        """The whole workspace of design d (5.4)/(5.16): (lo, i_lo, hi, i_hi, evals, n_unreach, n_nonfinite, complete)."""
        lo, i_lo, _far, hi, i_hi, ev, nu, nn, complete = self.ws_range(d, ctx, 0, ctx[5].shape[0], block, s_hat, inc, early)
        return lo, i_lo, hi, i_hi, ev, nu, nn, complete

    def ws_range(self, d, ctx, first, last, block, s_hat=-math.inf, inc=-1, early=False, extremes=WS_START):
        """Search positions [first, last) of design d, continuing from ``extremes`` = (lo, i_lo, far, hi, i_hi).

        Returns (lo, i_lo, far, hi, i_hi, evals, n_unreach, n_nonfinite, complete).

        Poses are visited in the workspace's search order (:attr:`Workspace.order`: the boundary
        first, coarse to fine), in blocks of ``block`` positions; with ``early`` the search stops
        after the first block that proves the design no better than the incumbent (ŝ, inc):
        §5.5's truncated search. The extremes are still broken by the smallest pose index, as a
        search in index order would; they are minima of total orders ((v0, far, pose) and
        (−v1, pose)), so searches of disjoint ranges combine exactly (:mod:`isocull.search.ray`
        splits a search by pose ranges). Blocks are evaluated in rounds (:data:`_ROUND_BLOCKS`)
        on threads; a round's blocks after the stopping one are computed but neither counted
        nor used, so results and evaluation counts do not depend on the thread count.
        """
        fn = _compiled("ws_piece", ctx)
        M = ctx[5].shape[0]
        ip = ctx[10]
        kind = int(ip[I_INDEX])
        cert = bool(_certificates.py_func(ip))
        p0 = np.empty(ctx[4].shape[0])
        sjv0 = np.empty(max(ctx[6].shape[0], 1))
        decode(d, ctx, p0, sjv0, np.empty(STACK))
        start, last = max(first, 0), min(last, M)
        block = max(1, int(block))
        ext = tuple(extremes)
        evals = nu = nn = 0
        rb = 1
        nthreads = _threads()
        mk = self.ref(ctx)
        while start < last:
            blocks = [(a, min(last, a + block)) for a in range(start, min(last, start + rb * block), block)]
            split = 1 if len(blocks) >= nthreads else nthreads  # one block: share it between the threads
            parts = [_ranges(a, b, max(1, min(split, (b - a) // _MIN_PIECE))) for a, b in blocks]
            recs = iter(_run_tasks(fn, [(mk, ctx, p0, sjv0, a2, b2, ext[0], ext[3], cert)
                                        for part in parts for a2, b2 in part]))
            stop = False
            for (a, b), part in zip(blocks, parts):
                for _ in part:  # the records come back in task order: block by block
                    r = next(recs)
                    ext = _merge_extremes(ext, r)
                    nu += r[5]
                    nn += r[6]
                evals += b - a
                start = b
                if early and start < last and worse.py_func(_early_value(kind, ext[0], ext[3]), d, s_hat, inc):
                    stop = True
                    break
            if stop:
                return (*ext, evals, nu, nn, False)
            rb = min(2 * rb, _ROUND_BLOCKS)
        return (*ext, evals, nu, nn, True)

    def design_sweep(self, start, end, ctx, ub, lb, alive, xa, xb, s_hat, inc, base=0):
        """Update the bounds of live designs in [start, end) at poses xa, xb (xb < 0: none), cull.

        The state arrays hold designs [base, base + len): design d is entry d − base (a shard).
        Returns (present, culled, evals, best_bound, best_index, n_unreach, n_nonfinite).
        """
        fn = _compiled("sweep_chunk", ctx)
        nchunk = 64 if end - start > 4096 else 1
        recs = _run_tasks(fn, [(self.ref(ctx), a, b, ctx, ub, lb, alive, xa, xb, s_hat, inc, base)
                               for a, b in _ranges(start, end, nchunk)])
        best, bidx = -math.inf, -1
        for r in recs:
            if r[6] >= 0 and (r[5] > best or (r[5] == best and r[6] < bidx)):
                best, bidx = r[5], r[6]
        return (sum(r[0] for r in recs), sum(r[1] for r in recs), sum(r[2] for r in recs), best, bidx,
                sum(r[3] for r in recs), sum(r[4] for r in recs))

    def init_alive(self, start, end, ctx, alive, base=0):
        """Mark feasible designs (constraints hold) in [start, end): (count, first feasible index)."""
        fn = _compiled("alive_chunk", ctx)
        nchunk = 64 if end - start > 4096 else 1
        recs = _run_tasks(fn, [(a, b, ctx, alive, base) for a, b in _ranges(start, end, nchunk)])
        first = next((r[1] for r in recs if r[1] >= 0), -1)
        return sum(r[0] for r in recs), first

    def exhaustive(self, start, end, ctx, values):
        """Exact index of every design in [start, end) into values (NaN if infeasible).

        Returns (evals, n_unreach, n_nonfinite, feasible count).
        """
        fn = _compiled("exhaustive_chunk", ctx)
        nchunk = 64 if end - start > 64 else 1
        recs = _run_tasks(fn, [(self.ref(ctx), a, b, start, ctx, values) for a, b in _ranges(start, end, nchunk)])
        return tuple(sum(r[i] for r in recs) for i in range(4))


def build_kernels(matrix_kernel) -> Kernels:
    """The engine for one robot matrix kernel; compiles (or loads) the kernel for :data:`KERNEL_SIGNATURE`."""
    matrix_kernel.compile(KERNEL_SIGNATURE.args)
    return Kernels(matrix_kernel)


def _stamp_callees() -> None:
    """Stamp this module's compiled helpers with the engine's sources (see :mod:`isocull._numba.cache`).

    Numba would otherwise key their cache on this file alone, and a helper that inlines code
    from ``_svd`` or ``expressions`` could be loaded stale after an edit there.
    """
    from numba.core.registry import CPUDispatcher

    for obj in list(globals().values()):
        # ``cache=True`` is not kept in targetoptions: a caching dispatcher is one with a FunctionCache
        if isinstance(obj, CPUDispatcher) and isinstance(getattr(obj, "_cache", None), FunctionCache):
            _cache.enable(obj, _cache.engine_sources())


_stamp_callees()
