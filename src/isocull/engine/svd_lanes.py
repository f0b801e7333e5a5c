"""σ_min, σ_max of a batch of 6×6 matrices, :data:`LANES` matrices at a time in SIMD lanes.

The algorithm is that of :func:`isocull.engine.svd.sv_general`, run on a group of :data:`LANES`
matrices at once: the Gram matrix GᵀG scaled to trace 1, Householder reduction to
tridiagonal form, and Laguerre iterations for its extreme eigenvalues on the characteristic
polynomial's three-term recurrence, started outside the spectrum (monotone convergence for a
real-rooted polynomial). Both iterates start at a Gershgorin bound, the lower one at
max(0, min dᵢ − rᵢ) where the scalar kernel starts at 0: from far away, the spread of a tight
cluster (a near-isotropic G whose smallest singular value is split from the others by
10⁻¹⁰ … 10⁻⁵) is lost to cancellation in the Laguerre step, which then overshoots λ_min by up
to that split; started close, the error stays at a few n·ε·λ_max.

A group lives in a workspace of rows of :data:`LANES` values (struct of arrays: row r, lane l
at ``r * LANES + l``). Each phase is one loop over the lanes whose body is straight-line code
on constant row offsets, which LLVM vectorizes across lanes (on AVX-512 CPUs it picks 256-bit
vectors: a group is two of them); decisions inside it are selects, not branches. A group takes
Laguerre steps until all its lanes have stopped (tested between lane loops), so it costs as
many steps as its slowest lane: about 5 for random matrices, 20–40 when an extreme singular
value is repeated (Laguerre converges linearly to a multiple root; the scalar kernel too). A
stopped lane keeps its value, so a matrix's result does not depend on its lane or neighbours.

Accuracy: as documented for the scalar kernel (:mod:`isocull.engine.svd`): relative 1e-12 or better
for σ_max; σ_min from the Gram matrix has an absolute error of about n·ε·σ_max²/σ_min, i.e.
|σ_min² − σ_min,exact²| ≲ n·ε·σ_max² (also for the near-isotropic case above).

Magnitudes: a matrix outside the safe range ‖G‖_F ∈ (1e-60, 1e60), where the unscaled Gram
matrix could under- or overflow, is divided by 2^e (e: the exponent of its largest |entry|;
exact) and its group evaluated again; its σ's are multiplied back, so results scale exactly
with powers of 2. Zero matrices and lanes not converged after :data:`MAX_STEPS` steps are
recomputed by the scalar :func:`isocull.engine.svd.extreme_sv`. A matrix with a NaN or inf entry
gives (0, inf), the rule of :func:`batch_extreme_sv`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numba import njit, prange

from isocull._numba import compat
from isocull.engine.svd import MAX_DIM, batch_extreme_sv_scalar, extreme_sv, recurrence_step

__all__ = ["LANES", "MAX_STEPS", "batch_extreme_sv", "batch_extreme_sv6"]

LANES = 8  #: matrices evaluated together
MAX_STEPS = 60  #: Laguerre steps before the scalar kernel takes over a lane
K = 6  # matrix size

# workspace rows (each LANES wide)
_R_G = 0  # 36: the input, row i*K + j holds G[i, j]
_R_A = _R_G + K * K  # 21: packed lower triangle of A (scaled GᵀG), A[i, m] (m ≤ i) in row _R_A + i(i+1)/2 + m
_R_P = _R_A + K * (K + 1) // 2  # 6: Householder p = βAv, then q
_R_D = _R_P + K  # 6: diagonal of the tridiagonal matrix
_R_B = _R_D + K  # 6: squared off-diagonal (5 used)
_R_O = _R_B + K  # 6: |off-diagonal| (5 used)
_R_X = _R_O + K  # 2: Laguerre iterates from below (→ λ_min) and from above (→ λ_max)
_R_F = _R_X + 2  # 2: 1.0 where the iterate from below / above has stopped
_R_S = _R_F + 2  # 1: the scale ‖G‖_F² = trace GᵀG
_R_OK = _R_S + 1  # 1: 1.0 where ‖G‖_F² is in the safe range
_R_E = _R_OK + 1  # 1: e where the lane's input was divided by 2^e (set by _rescale)
_ROWS = _R_E + 1

_TR_LO = 1e-120  # safe range of ‖G‖_F²
_TR_HI = 1e120
_STEP_TOL = 1e-17  # absolute Laguerre step that stops an iterate, in units of trace A = 1 (≪ n·ε)

# fastmath "contract": a*b + c may become one FMA (no other relaxation: NaN tests stay valid)
_OPTS = dict(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
_INLINE = dict(_OPTS, inline="always")  # Numba-level inlining: constant arguments fold in LLVM


@njit(**_OPTS)
def _load(flat, b0, nl, ws):
    """Transpose matrices b0 … b0+nl−1 of ``flat`` (Gs as one C-ordered vector) into lanes 0 … nl−1.

    Lanes nl … LANES−1 get the identity (converges at once; never stored).
    """
    for l in range(nl):
        src = (b0 + l) * K * K
        for e in range(K * K):
            ws[(_R_G + e) * LANES + l] = flat[src + e]
    for l in range(nl, LANES):
        for e in range(K * K):
            ws[(_R_G + e) * LANES + l] = 1.0 if e % (K + 1) == 0 else 0.0


@njit(**_INLINE)
def _gram_row(ws, l, i):
    """Row i of the lower triangle of GᵀG, lane l."""
    for j in range(i + 1):
        s = 0.0
        for r in range(K):
            s += ws[(_R_G + r * K + i) * LANES + l] * ws[(_R_G + r * K + j) * LANES + l]
        ws[(_R_A + i * (i + 1) // 2 + j) * LANES + l] = s


@njit(**_INLINE)
def _householder(ws, l, j):
    """Householder step j of A (annihilate column j below the subdiagonal), lane l.

    As :func:`isocull.engine.svd._tridiagonalize`, on the packed lower triangle; a tail below
    1e-200 is left alone (β = 0: a select, not a branch). Stores off[j]² and |off[j]|.
    """
    t2 = 0.0
    for i in range(j + 2, K):
        x = ws[(_R_A + i * (i + 1) // 2 + j) * LANES + l]
        t2 += x * x
    r0 = _R_A + (j + 1) * (j + 2) // 2 + j  # A[j+1, j]
    x0 = ws[r0 * LANES + l]
    alpha = math.sqrt(x0 * x0 + t2)
    alpha = -alpha if x0 >= 0.0 else alpha
    u0 = x0 - alpha
    skip = t2 <= 1e-200
    beta = 0.0 if skip else 2.0 / (t2 + u0 * u0)
    ws[r0 * LANES + l] = u0  # v = column j below the diagonal
    o = x0 if skip else alpha
    ws[(_R_B + j) * LANES + l] = o * o
    ws[(_R_O + j) * LANES + l] = abs(o)
    pv = 0.0
    for i in range(j + 1, K):  # p = βAv
        s = 0.0
        for m in range(j + 1, i + 1):
            s += ws[(_R_A + i * (i + 1) // 2 + m) * LANES + l] * ws[(_R_A + m * (m + 1) // 2 + j) * LANES + l]
        for m in range(i + 1, K):
            s += ws[(_R_A + m * (m + 1) // 2 + i) * LANES + l] * ws[(_R_A + m * (m + 1) // 2 + j) * LANES + l]
        s *= beta
        ws[(_R_P + i) * LANES + l] = s
        pv += s * ws[(_R_A + i * (i + 1) // 2 + j) * LANES + l]
    c = 0.5 * beta * pv
    for i in range(j + 1, K):  # q = p − (β pᵀv / 2) v
        ws[(_R_P + i) * LANES + l] -= c * ws[(_R_A + i * (i + 1) // 2 + j) * LANES + l]
    for i in range(j + 1, K):  # A −= v qᵀ + q vᵀ
        vi = ws[(_R_A + i * (i + 1) // 2 + j) * LANES + l]
        qi = ws[(_R_P + i) * LANES + l]
        for m in range(j + 1, i + 1):
            ws[(_R_A + i * (i + 1) // 2 + m) * LANES + l] -= (vi * ws[(_R_P + m) * LANES + l]
                                                              + qi * ws[(_R_A + m * (m + 1) // 2 + j) * LANES + l])


@njit(**_OPTS)
def _prepare(ws):
    """Per lane: the scaled Gram matrix, its tridiagonal form, the Laguerre starting points.

    A lane outside the safe range gets _R_OK = 0 and both iterates stopped.
    """
    for l in range(LANES):
        _gram_row(ws, l, 0)
        _gram_row(ws, l, 1)
        _gram_row(ws, l, 2)
        _gram_row(ws, l, 3)
        _gram_row(ws, l, 4)
        _gram_row(ws, l, 5)
        tr = 0.0
        for i in range(K):
            tr += ws[(_R_A + i * (i + 1) // 2 + i) * LANES + l]
        ok = (tr > _TR_LO) & (tr < _TR_HI)  # False for NaN
        inv = 1.0 / tr
        for e in range(K * (K + 1) // 2):
            ws[(_R_A + e) * LANES + l] *= inv
        _householder(ws, l, 0)
        _householder(ws, l, 1)
        _householder(ws, l, 2)
        _householder(ws, l, 3)
        for i in range(K):
            ws[(_R_D + i) * LANES + l] = ws[(_R_A + i * (i + 1) // 2 + i) * LANES + l]
        x = ws[(_R_A + (K - 1) * K // 2 + K - 2) * LANES + l]  # A[K−1, K−2]
        ws[(_R_B + K - 2) * LANES + l] = x * x
        ws[(_R_O + K - 2) * LANES + l] = abs(x)
        hi = 0.0  # Gershgorin bounds of the spectrum
        lo = 1.0
        for i in range(K):
            r = 0.0
            if i > 0:
                r += ws[(_R_O + i - 1) * LANES + l]
            if i < K - 1:
                r += ws[(_R_O + i) * LANES + l]
            v = ws[(_R_D + i) * LANES + l] + r
            hi = v if v > hi else hi
            v = ws[(_R_D + i) * LANES + l] - r
            lo = v if v < lo else lo
        hi = (hi if hi < 1.0 else 1.0) * (1.0 + 1e-12) + 1e-300  # trace A = 1 bounds λ_max too
        lo = (lo if lo > 0.0 else 0.0) * (1.0 - 1e-12)  # A is positive semidefinite
        ws[_R_X * LANES + l] = lo
        ws[(_R_X + 1) * LANES + l] = hi
        ws[_R_F * LANES + l] = 0.0 if ok else 1.0
        ws[(_R_F + 1) * LANES + l] = 0.0 if ok else 1.0
        ws[_R_S * LANES + l] = tr
        ws[_R_OK * LANES + l] = 1.0 if ok else 0.0


@njit(**_OPTS)
def _laguerre_step(ws):
    """One Laguerre step of both iterates of every lane; a stopped iterate keeps its value.

    As :func:`isocull.engine.svd._laguerre_both`: p, p′, p″ from the three-term recurrence. An
    iterate stops when Σ 1/(x − λᵢ) has the wrong sign, when the step would not move it
    towards the root (rounding has put it on or past the root), or after a step below
    1e-15·x + 1e-17 (cubic convergence: the error left is far below the last step).
    """
    n = float(K)
    for l in range(LANES):
        xl = ws[_R_X * LANES + l]
        xh = ws[(_R_X + 1) * LANES + l]
        d = ws[_R_D * LANES + l]
        p0 = 1.0
        p1 = d - xl
        d0 = 0.0
        d1 = -1.0
        e0 = 0.0
        e1 = 0.0
        q0 = 1.0
        q1 = d - xh
        f0 = 0.0
        f1 = -1.0
        g0 = 0.0
        g1 = 0.0
        for i in range(1, K):
            b2 = ws[(_R_B + i - 1) * LANES + l]
            d = ws[(_R_D + i) * LANES + l]
            t = d - xl
            u = d - xh
            p0, p1, d0, d1, e0, e1, q0, q1, f0, f1, g0, g1 = recurrence_step(
                t, u, b2, p0, p1, d0, d1, e0, e1, q0, q1, f0, f1, g0, g1)
        ip = 1.0 / p1  # from below: G = p′/p < 0
        G = d1 * ip
        H = G * G - e1 * ip
        disc = (n - 1.0) * (n * H - G * G)
        xn = xl - n / (G - math.sqrt(disc if disc > 0.0 else 0.0))
        stop = (ws[_R_F * LANES + l] != 0.0) | (p1 == 0.0) | (not G < 0.0) | (not xn > xl)
        done = stop | (xn - xl <= 1e-15 * xn + _STEP_TOL)
        ws[_R_X * LANES + l] = xl if stop else xn
        ws[_R_F * LANES + l] = 1.0 if done else 0.0
        iq = 1.0 / q1  # from above: G > 0
        G = f1 * iq
        H = G * G - g1 * iq
        disc = (n - 1.0) * (n * H - G * G)
        xn = xh - n / (G + math.sqrt(disc if disc > 0.0 else 0.0))
        stop = (ws[(_R_F + 1) * LANES + l] != 0.0) | (q1 == 0.0) | (not G > 0.0) | (not xn < xh)
        done = stop | (xh - xn <= 1e-15 * xn + _STEP_TOL)
        ws[(_R_X + 1) * LANES + l] = xh if stop else xn
        ws[(_R_F + 1) * LANES + l] = 1.0 if done else 0.0


@njit(**_OPTS)
def _rescale(ws, nl):
    """Divide lanes outside the safe range by 2^e, e the exponent of their largest |entry| (exact).

    Lanes with a NaN or inf entry, zero matrices and lanes past nl are left alone. Stores e
    (0 where not rescaled) in the _R_E row; True if a lane was rescaled (prepare again).
    """
    rescaled = False
    for l in range(LANES):
        e = 0
        if l < nl and ws[_R_OK * LANES + l] == 0.0:
            mx = 0.0
            finite = True
            for k in range(K * K):
                v = abs(ws[(_R_G + k) * LANES + l])
                if not v < math.inf:
                    finite = False
                elif v > mx:
                    mx = v
            if finite and mx > 0.0:
                e = math.frexp(mx)[1]
                for k in range(K * K):
                    ws[(_R_G + k) * LANES + l] = math.ldexp(ws[(_R_G + k) * LANES + l], -e)
                rescaled = True
        ws[_R_E * LANES + l] = e
    return rescaled


@njit(**_OPTS)
def _all_stopped(ws):
    """True when both iterates of every lane have stopped (a scalar test between lane loops)."""
    for l in range(2 * LANES):
        if ws[_R_F * LANES + l] == 0.0:
            return False
    return True


@njit(cache=True, parallel=True, error_model="numpy")
def batch_extreme_sv6(Gs, out_min, out_max):
    """σ_min, σ_max of each 6×6 matrix of Gs, :data:`LANES` at a time, groups in parallel.

    Parameters
    ----------
    Gs : float64 array (B, 6, 6), C-contiguous (another layout is copied); any B ≥ 0.
    out_min, out_max : float64 arrays of length ≥ B; entries [:B] are written.

    A matrix outside the safe range ‖G‖_F ∈ (1e-60, 1e60) is evaluated as 2^−e·G (e: the
    exponent of its largest |entry|); a NaN or inf entry gives (0, inf); a zero matrix, and
    a lane not converged after :data:`MAX_STEPS` Laguerre steps, go to the scalar
    :func:`isocull.engine.svd.extreme_sv`.
    """
    B = Gs.shape[0]
    if Gs.shape[1] != K or Gs.shape[2] != K:
        raise ValueError("batch_extreme_sv6 takes matrices of shape (B, 6, 6)")
    flat = np.ascontiguousarray(Gs).reshape(B * K * K)
    ngroups = (B + LANES - 1) // LANES
    nchunk = max(1, min(ngroups, 256))
    per = (ngroups + nchunk - 1) // nchunk
    for c in prange(nchunk):
        ws = np.empty(_ROWS * LANES)
        A = np.empty((MAX_DIM, MAX_DIM))
        S = np.empty((MAX_DIM, MAX_DIM))
        diag = np.empty(MAX_DIM)
        off = np.empty(MAX_DIM)
        for grp in range(c * per, min(ngroups, (c + 1) * per)):
            b0 = grp * LANES
            nl = min(LANES, B - b0)
            _load(flat, b0, nl, ws)
            _prepare(ws)
            scaled = False
            for l in range(nl):
                if ws[_R_OK * LANES + l] == 0.0:
                    scaled = True
            if scaled:
                scaled = _rescale(ws, nl)
                if scaled:
                    _prepare(ws)
            for _ in range(MAX_STEPS):
                _laguerre_step(ws)
                if _all_stopped(ws):
                    break
            for l in range(nl):
                if ws[_R_OK * LANES + l] != 0.0 and ws[_R_F * LANES + l] != 0.0 and ws[(_R_F + 1) * LANES + l] != 0.0:
                    lmax = ws[(_R_X + 1) * LANES + l]
                    lmin = min(max(ws[_R_X * LANES + l], 0.0), lmax)
                    tr = ws[_R_S * LANES + l]
                    s0 = math.sqrt(lmin * tr)
                    s1 = math.sqrt(lmax * tr)
                    if scaled:
                        e = int(ws[_R_E * LANES + l])
                        s0 = math.ldexp(s0, e)
                        s1 = math.ldexp(s1, e)
                    out_min[b0 + l] = s0
                    out_max[b0 + l] = s1
                else:  # NaN/inf, zero, not converged: batch_extreme_sv's rule, the scalar kernel
                    G = Gs[b0 + l]
                    finite = True
                    for i in range(K):
                        for j in range(K):
                            if not np.isfinite(G[i, j]):
                                finite = False
                    if finite:
                        s0, s1 = extreme_sv(G, K, K, A, diag, off, S)
                    else:
                        s0, s1 = 0.0, math.inf
                    out_min[b0 + l] = s0
                    out_max[b0 + l] = s1


# the scalar path compiles _svd's extreme_sv into this loop: stamp its cache with both files
compat.stamp(batch_extreme_sv6, [Path(__file__).resolve(), Path(__file__).resolve().with_name("svd.py")])


def batch_extreme_sv(Gs, out_min, out_max):
    """σ_min, σ_max of each (m, n) matrix of Gs (B, m, n), in parallel; NaN/inf → (0, inf).

    6 × 6 batches (the spatial robots' matrices) go to :func:`batch_extreme_sv6`, which evaluates eight
    matrices at once in SIMD lanes (same algorithm and accuracy); every other shape to
    :func:`isocull.engine.svd.batch_extreme_sv_scalar`. The culling engine evaluates one pair at a time
    with :func:`isocull.engine.svd.extreme_sv` and does not use either.
    """
    if Gs.ndim == 3 and Gs.shape[1:] == (6, 6) and Gs.dtype == np.float64 and Gs.flags.c_contiguous:
        return batch_extreme_sv6(Gs, out_min, out_max)
    return batch_extreme_sv_scalar(Gs, out_min, out_max)
