"""The engine's per-pair math: decode a design, normalize its matrix at a pose, index values, certificates.

The unit of work is a pair: decode the design integer into its parameter vector (mixed radix over the
axes, then the design program), evaluate the robot's matrix kernel at the pose, normalize it
(:mod:`isocull.model.scaling`) and take the extreme singular values (:mod:`isocull.engine.svd`), or
decide a threshold test by a certificate without them. Every function here is inlined into the
compiled tasks (:mod:`isocull.engine.tasks`), whose shape constants (m, n, general) prune their
branches.

Rules (the same for culling and the exhaustive search, so culling equals exhaustive search):

* unreachable pose: σ_min = σ_max = 0 for the GII (singular, and no σ_max information);
  for a local index s = 0, or s' = 1/(1 + distance) − 1 (5.28) when augmented (5.29);
* non-finite matrix entry (NaN/inf from a model): singular, σ_min = σ_max = 0, s = 0;
  counted separately from unreachable poses;
* the rest of the search rules (GII of a design, ties, bounds) are :mod:`isocull.model.rules`.

Culling state is float32, rounded outward (σ_min upper bounds up, σ_max lower bounds
down: :func:`up32`, :func:`down32`), so a bound ratio is never below the true one: culling stays exact.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from isocull._numba import compat
from isocull.engine.certify import (CERT_MARGIN, gram_diag_into, gram_into, gram_offdiag_into, rayleigh_lower, shifted_pd,
                                    shifted_pd_both)
from isocull.engine.svd import MAX_DIM
from isocull.model.expressions import run_program
from isocull.model.orientation import rotation_into
from isocull.model.rules import INDEX_GII, INDEX_INVCOND, ratio_bound
from isocull.model.scaling import FRAME_BASE, FRAME_PLANAR

__all__ = ["advance", "certificates_on", "certify_cull", "certify_pose", "chunk_arrays", "decode", "decode_a",
           "decode_digits", "decode_next", "digits_of", "down32", "index_values", "scaled_matrix", "scratch",
           "tail_program", "up32"]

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


# The per-pair helpers take the arrays of the inputs, not the inputs: reading an array out of a
# tuple costs an atomic reference-count update, which inside the hot loops made the two
# threads fight over the same cache lines (measured: 2× slower, 1.2× scaling). The loops
# unpack the inputs once per chunk; the helpers are inlined into them. The scalars (Flags)
# are passed by value: no reference counts.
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
def tail_program(code, fl):
    """The tail of the design's program (:func:`decode_next`), thread-local; empty if it has none."""
    t = fl.tail
    if t < 0:
        return code[:0].copy()
    return code[t:].copy()


@njit(cache=True, error_model="numpy")
def decode(d, inp, p, sjv, stk):
    """p, sjv of design d (its parameter vector and actuator scales); True if it is feasible."""
    slots, sizes, offs, vals, template, sj_slot, sj_fixed, fl, code, consts = (
        inp.slots, inp.sizes, inp.offs, inp.vals, inp.template, inp.sj_slot, inp.sj_fixed, inp.flags, inp.code,
        inp.consts)
    return decode_a(d, slots, sizes, offs, vals, template, sj_slot, sj_fixed, fl.conv, code, consts, p, sjv, stk)


@njit(cache=True, error_model="numpy", inline="always")
def _frame_task_matrix(fl, st, x, Tx):
    """T(x) for task specifications in the end-effector frame (§4.2 after (4.12), §7.2).

    S_T(x) = S_R(x) S'_R S'_T: S_R(x) turns the end-effector frame into the base frame; planar,
    the rotation of (4.8) by the pose's angle θ (written, with S'_R's α, as (4.8) at α − θ);
    spatial, Diag(C, C) (or C for a 3-axis task) with C the platform orientation of (B.1).
    T is S_T^{-T} = S_R diag(1/s) (parallel), S_T (mass, velocity) or S_Tᵀ (serial).
    """
    conv = fl.conv
    k = Tx.shape[0]
    for i in range(k):
        for j in range(k):
            Tx[i, j] = 0.0
    if fl.frame == FRAME_PLANAR:
        a = fl.alpha - x[fl.rot_col]
        c = math.cos(a)
        s = math.sin(a)
        for i in range(k):
            Tx[i, i] = 1.0
        Tx[0, 0] = c
        Tx[0, 1] = s
        Tx[1, 0] = -s
        Tx[1, 1] = c
    else:
        rc = fl.rot_col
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
def scaled_matrix(mk, m, n, general, p, sjv, x, fl, T, st, G, Gs, Tx):
    """(code, distance, Ĝ): the m × n design matrix at x, normalized (scaling module).

    code 0: reachable with finite entries; 1: unreachable (distance > 0, or NaN); 2: a
    non-finite entry. Ĝ is G or Gs, valid for code 0. m, n and ``general`` are the task's
    constants (:class:`~isocull._numba.pipeline.Shape`): without ``general`` a scaled study's T is
    diagonal in the base frame (:func:`isocull.engine.inputs.shape_of`), and only that path is compiled.
    """
    dist = mk(p, x, G)
    if dist != 0.0:
        return 1, dist, G
    H = G
    if fl.scaled != 0:
        conv = fl.conv
        H = Gs
        if not general:  # T diagonal in the base frame (the usual case: no S'_R)
            ok = _scale_diagonal(G, Gs, T, sjv, conv, m, n)
            return (0 if ok else 2), 0.0, H
        TT = T
        if fl.frame != FRAME_BASE:
            _frame_task_matrix(fl, st, x, Tx)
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
def index_values(fl, code, dist, smin, smax):
    """(v0, v1, code) of a pair from its matrix code and (exact) extreme singular values.

    GII: (σ_min, σ_max); an unreachable pose gives (0, −distance): singular, no σ_max
    information, and ranked by distance; a non-finite one (0, 0). Local index: (s, 0).
    """
    kind = fl.index
    if code == 1:
        if kind == INDEX_GII:
            return 0.0, -dist, 1
        if fl.augmented != 0:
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
def certificates_on(fl):
    """Certificates apply to the GII with a general (≥ 4 × 4) matrix; closed forms are cheaper below.

    (The loops test ``m >= 4 and n >= 4`` on the task's constants before calling a certificate, so
    that below 4 × 4 the certificates' code is compiled out.)"""
    return fl.certificates != 0 and fl.index == INDEX_GII and min(fl.m, fl.n) >= 4


@njit(cache=True, error_model="numpy")
def chunk_arrays(inp):
    """The inputs' arrays for one chunk of a loop, and the scaling convention.

    code and consts are copied (thread-local): run_program is a call, a call's array
    arguments get reference counts, and counts on shared arrays make the threads contend.
    """
    fl = inp.flags
    return (inp.slots, inp.sizes, inp.offs, inp.vals, inp.sj_slot, inp.sj_fixed, inp.T, inp.task, fl, inp.code.copy(),
            inp.consts.copy(), fl.conv, inp.tail_table, inp.tail_slots)


@njit(cache=True, error_model="numpy")
def scratch(inp):
    """Per-task scratch: G, Gs (MAX_DIM²), Tx (k × k), A (MAX_DIM²), two MAX_DIM vectors, W (MAX_DIM²)."""
    T = inp.T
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


compat.stamp_engine_module(globals())
