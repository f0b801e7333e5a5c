"""Compiled extreme-singular-value kernels (σ_min, σ_max) for small dense matrices.

Only the two extreme singular values are needed by the GII (3.6) and by the
culling bounds (5.6)/(5.11), so nothing else is computed.

* 2×2: closed form. σ_max = Q + R with Q = ½‖(a+d, c−b)‖, R = ½‖(a−d, c+b)‖, and
  σ_min = |det G| / σ_max (no cancellation in Q − R); for extreme magnitudes, of G / max|g_ij|.
* 3×3: the trigonometric closed form for the eigenvalues of GᵀG, with
  σ_min = |det G| / √(λ₁λ₂) so that σ_min keeps its relative accuracy.
* general m×n, min(m, n) ≤ 8: the smaller Gram matrix is reduced to tridiagonal
  form by Householder reflections, and its extreme eigenvalues are found by Laguerre
  iterations on the characteristic polynomial's three-term recurrence, started outside
  the Gershgorin bounds (monotone convergence for a real-rooted polynomial), with a
  Sturm-count bisection safeguard.

Accuracy: relative 1e-12 or better for σ_max; σ_min from a Gram matrix has an
absolute error of about n·ε·σ_max²/σ_min, i.e. relative 1e-9 at κ = 10⁴. This is
far below any grid effect on a GII, and culling and exhaustive search share this
kernel, so their equality is exact.

Non-finite input is not checked here; callers map it to σ_min = 0 (see
:mod:`isocull.engine.indices`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from isocull.robots.base import MAX_DIM  # noqa: E402  (the robot protocol's bound; re-exported here)

_OPTS = dict(cache=True, nogil=True, error_model="numpy")


@njit(**_OPTS)
def sv_2x2(a: float, b: float, c: float, d: float) -> tuple[float, float]:
    """Extreme singular values of [[a, b], [c, d]] (closed form)."""
    e = 0.5 * (a + d)
    h = 0.5 * (c - b)
    f = 0.5 * (a - d)
    g = 0.5 * (c + b)
    q = math.sqrt(e * e + h * h)
    r = math.sqrt(f * f + g * g)
    smax = q + r
    if smax == 0.0:
        return 0.0, 0.0
    smin = abs(a * d - b * c) / smax
    if smin > smax:
        smin = smax
    return smin, smax


@njit(**_OPTS)
def _tridiagonalize(A, k, diag, off):
    """Householder reduction of the symmetric k×k A (overwritten) to (diag, off).

    The full symmetric trailing block is updated; the Householder vector of step j
    is kept in column j below the diagonal, which later steps do not touch.
    """
    for j in range(k - 2):
        tail2 = 0.0  # what the reflection must annihilate: column j below the subdiagonal
        for i in range(j + 2, k):
            tail2 += A[i, j] * A[i, j]
        x0 = A[j + 1, j]
        # A is scaled to trace 1: a tail below 1e-100 moves no eigenvalue by more than 1e-100,
        # and reflecting it would divide by a subnormal vnorm2 (beta = inf, NaN everywhere)
        if tail2 <= 1e-200:
            off[j] = x0
            continue
        alpha2 = x0 * x0 + tail2
        alpha = -math.sqrt(alpha2) if x0 >= 0.0 else math.sqrt(alpha2)
        A[j + 1, j] = x0 - alpha
        vnorm2 = tail2 + (x0 - alpha) * (x0 - alpha)
        beta = 2.0 / vnorm2
        pv = 0.0
        for i in range(j + 1, k):
            s = 0.0
            for l in range(j + 1, k):
                s += A[i, l] * A[l, j]
            diag[i] = beta * s
            pv += diag[i] * A[i, j]
        c = 0.5 * beta * pv
        for i in range(j + 1, k):
            diag[i] -= c * A[i, j]
        for i in range(j + 1, k):
            for l in range(j + 1, k):
                A[i, l] -= A[i, j] * diag[l] + diag[i] * A[l, j]
        off[j] = alpha
    for i in range(k):
        diag[i] = A[i, i]
    off[k - 2] = A[k - 1, k - 2]


@njit(**_OPTS)
def _sturm_below(diag, off, k, x):
    """Number of eigenvalues of the tridiagonal (diag, off) below x."""
    count = 0
    d = 1.0
    for i in range(k):
        b2 = off[i - 1] * off[i - 1] if i > 0 else 0.0
        d = (diag[i] - x) - b2 / d
        if d == 0.0:
            d = -1e-300
        if d < 0.0:
            count += 1
    return count


@njit(**_OPTS, inline="always")
def recurrence_step(t, u, b2, p0, p1, d0, d1, e0, e1, q0, q1, f0, f1, g0, g1):
    """One step i of the three-term recurrence of p(x) = det(T − xI) for a symmetric tridiagonal T.

    (p, d, e) are p and its first two derivatives at x_l, (q, f, g) at x_h, each as the pair
    (step i − 2, step i − 1); t = dᵢ − x_l, u = dᵢ − x_h, b2 = the squared off-diagonal element.
    Returns the pairs shifted by one step.
    """
    return (p1, t * p1 - b2 * p0, d1, t * d1 - p1 - b2 * d0, e1, t * e1 - 2.0 * d1 - b2 * e0,
            q1, u * q1 - b2 * q0, f1, u * f1 - q1 - b2 * f0, g1, u * g1 - 2.0 * f1 - b2 * g0)


@njit(**_OPTS)
def _laguerre_both(diag, off, k, lo, hi):
    """Both extreme eigenvalues of the tridiagonal (diag, off) by Laguerre's method.

    p(λ) = det(T − λI), p' and p'' come from the three-term recurrence (no divisions).
    For a real-rooted polynomial, Laguerre started above the largest (below the smallest)
    root converges monotonically to it, cubically near a simple root, and in one step for
    a cluster (p ≈ (λ − c)ᵏ), so near-isotropic matrices are cheap. Rounding can put an
    iterate on or just past the root; the sign of Σ 1/(x − λᵢ) detects it and stops.
    The two chains are independent, so running them in one loop lets the CPU overlap
    their latency-bound recurrences. Returns (λ_min, λ_max, converged).
    """
    n = float(k)
    xl = lo
    xh = hi
    dl = False
    dh = False
    for _ in range(60):
        p0 = 1.0
        p1 = diag[0] - xl
        d0 = 0.0
        d1 = -1.0
        e0 = 0.0
        e1 = 0.0
        q0 = 1.0
        q1 = diag[0] - xh
        f0 = 0.0
        f1 = -1.0
        g0 = 0.0
        g1 = 0.0
        for i in range(1, k):
            b2 = off[i - 1] * off[i - 1]
            t = diag[i] - xl
            u = diag[i] - xh
            p0, p1, d0, d1, e0, e1, q0, q1, f0, f1, g0, g1 = recurrence_step(
                t, u, b2, p0, p1, d0, d1, e0, e1, q0, q1, f0, f1, g0, g1)
        if not dl:
            if p1 == 0.0:
                dl = True
            else:
                G = d1 / p1
                if not G < 0.0:
                    dl = True
                else:
                    H = G * G - e1 / p1
                    disc = (n - 1.0) * (n * H - G * G)
                    den = G - (math.sqrt(disc) if disc > 0.0 else 0.0)
                    xn = xl - n / den
                    if not xn > xl:
                        dl = True
                    else:
                        if xn - xl <= 1e-15 * abs(xn):
                            dl = True
                        xl = xn
        if not dh:
            if q1 == 0.0:
                dh = True
            else:
                G = f1 / q1
                if not G > 0.0:
                    dh = True
                else:
                    H = G * G - g1 / q1
                    disc = (n - 1.0) * (n * H - G * G)
                    den = G + (math.sqrt(disc) if disc > 0.0 else 0.0)
                    xn = xh - n / den
                    if not xn < xh:
                        dh = True
                    else:
                        if xh - xn <= 1e-15 * abs(xn):
                            dh = True
                        xh = xn
        if dl and dh:
            return xl, xh, True
    return xl, xh, False


@njit(**_OPTS)
def sv_general(G, m, n, A, diag, off) -> tuple[float, float]:
    """Extreme singular values of the leading m×n block of G.

    A is scratch of shape (≥k, ≥k) and diag/off scratch of length ≥k, k = min(m, n).
    """
    return sv_gram(G, m, n, A, diag, off)


@njit(**_OPTS, inline="always")
def _sv_general_call(sh, G, m, n, A, diag, off) -> tuple[float, float]:
    """:func:`sv_general` in the calling convention :func:`extreme_sv_of` uses (``sh`` unused: the engine's
    tasks call instead a copy compiled for their shape, :func:`isocull.engine.tasks.sv_task`)."""
    return sv_general(G, m, n, A, diag, off)


@njit(**_OPTS, inline="always")
def sv_gram(G, m, n, A, diag, off) -> tuple[float, float]:
    """:func:`sv_general`'s body, inlined where m and n are constants (a copy per shape, its loops unrolled)."""
    if m >= n:
        k = n
        for i in range(k):
            for j in range(i, k):
                s = 0.0
                for r in range(m):
                    s += G[r, i] * G[r, j]
                A[i, j] = s
                A[j, i] = s
    else:
        k = m
        for i in range(k):
            for j in range(i, k):
                s = 0.0
                for r in range(n):
                    s += G[i, r] * G[j, r]
                A[i, j] = s
                A[j, i] = s
    if k == 1:
        s = math.sqrt(A[0, 0])
        return s, s
    scale = 0.0
    for i in range(k):
        scale += A[i, i]
    if scale == 0.0:
        return 0.0, 0.0
    inv = 1.0 / scale
    for i in range(k):
        for j in range(k):
            A[i, j] *= inv
    # the compiled callees take k as a typed value: one compiled copy of each serves every shape (LLVM
    # inlines them into a shape's copy of this body with k constant)
    ki = np.int64(k)
    _tridiagonalize(A, ki, diag, off)
    lo = 1.0
    hi = 0.0
    for i in range(k):
        r = 0.0
        if i > 0:
            r += abs(off[i - 1])
        if i < k - 1:
            r += abs(off[i])
        hi = max(hi, diag[i] + r)
        lo = min(lo, diag[i] - r)
    hi = min(hi, 1.0) * (1.0 + 1e-12) + 1e-300  # trace(A) = 1 bounds λ_max too
    # the lower iterate starts at the Gershgorin bound, not at 0: started far below a cluster of
    # eigenvalues, the first step loses the cluster's spread to cancellation and overshoots
    # λ_min (relative 1e-8 for one singular value split from five by 1e-10…1e-5)
    lo = max(lo, 0.0) * (1.0 - 1e-12)
    lmin, lmax, conv = _laguerre_both(diag, off, ki, lo, hi)
    if not conv:
        # safeguard (not expected): bisection on the Sturm count
        a = 0.0
        b = hi
        for _ in range(100):
            c = 0.5 * (a + b)
            if _sturm_below(diag, off, ki, c) >= k:
                b = c
            else:
                a = c
        lmax = b
    if not conv:
        a = 0.0
        b = lmax
        for _ in range(100):
            c = 0.5 * (a + b)
            if _sturm_below(diag, off, ki, c) >= 1:
                b = c
            else:
                a = c
        lmin = a
    if lmin < 0.0:
        lmin = 0.0
    return math.sqrt(lmin * scale), math.sqrt(lmax * scale)


@njit(**_OPTS)
def sv_3x3(g00, g01, g02, g10, g11, g12, g20, g21, g22) -> tuple[float, float, bool]:
    """Extreme singular values of a 3×3 matrix by the trigonometric closed form.

    Returns (σ_min, σ_max, ok). ok is False near a repeated eigenvalue of GᵀG (|r| → 1,
    where acos loses half the digits: the near-isotropic designs the GII favours) and
    for magnitudes that could under/overflow; callers then take the general path.
    σ_min = |det G| / √(λ₁λ₂), accurate also when G is near singular.
    """
    a00 = g00 * g00 + g10 * g10 + g20 * g20
    a11 = g01 * g01 + g11 * g11 + g21 * g21
    a22 = g02 * g02 + g12 * g12 + g22 * g22
    a01 = g00 * g01 + g10 * g11 + g20 * g21
    a02 = g00 * g02 + g10 * g12 + g20 * g22
    a12 = g01 * g02 + g11 * g12 + g21 * g22
    q = (a00 + a11 + a22) / 3.0
    if not (q > 1e-60 and q < 1e60):
        return 0.0, 0.0, False
    det = g00 * (g11 * g22 - g12 * g21) - g01 * (g10 * g22 - g12 * g20) + g02 * (g10 * g21 - g11 * g20)
    b00 = a00 - q
    b11 = a11 - q
    b22 = a22 - q
    p2 = (b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12)) / 6.0
    if p2 <= 1e-30 * q * q:
        s = math.sqrt(q)
        return s, s, True
    p = math.sqrt(p2)
    detb = b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02) + a02 * (a01 * a12 - b11 * a02)
    r = detb / (2.0 * p2 * p)
    if abs(r) > 1.0 - 1e-5:
        return 0.0, 0.0, False
    c = math.cos(math.acos(r) / 3.0)  # φ ∈ [0, π/3]
    sn = math.sqrt(max(0.0, 1.0 - c * c))
    l1 = q + 2.0 * p * c
    l3 = q - p * (c + 1.7320508075688772 * sn)  # 2p cos(φ + 2π/3)
    l2 = 3.0 * q - l1 - l3
    smax = math.sqrt(l1)
    if l2 <= 0.0:
        return 0.0, smax, True
    # σ_min = |det G| / √(λ₁λ₂) keeps relative accuracy when G is near singular
    smin = abs(det) / math.sqrt(l1 * l2)
    s2 = math.sqrt(l2)
    if smin > s2:
        smin = s2
    return smin, smax, True


@njit(**_OPTS)
def _scaled_general(G, m, n, A, diag, off) -> tuple[float, float]:
    """General path after dividing by the largest |entry| (safe for any magnitude)."""
    return _scaled_with(G, m, n, _max_abs(G, m, n), A, diag, off, _sv_general_call, None, np.empty((m, n)))


@njit(**_OPTS)
def extreme_sv(G, m, n, A, diag, off, S) -> tuple[float, float]:
    """σ_min, σ_max of the leading m×n block of G (finite entries assumed): :func:`extreme_sv_of`, compiled once."""
    return extreme_sv_of(G, m, n, A, diag, off, _sv_general_call, None, S)


@njit(**_OPTS, inline="always")
def _max_abs(G, m, n):
    mx = 0.0
    for i in range(m):
        for j in range(n):
            a = abs(G[i, j])
            if a > mx:
                mx = a
    return mx


@njit(**_OPTS, inline="always")
def _scaled_with(G, m, n, mx, A, diag, off, general, sh, S) -> tuple[float, float]:
    """:func:`_scaled_general` (mx = max|g_ij|) with the caller's scratch S for G / mx: the same operations, no allocation."""
    if mx == 0.0:
        return 0.0, 0.0
    for i in range(m):
        for j in range(n):
            S[i, j] = G[i, j] / mx
    s0, s1 = general(sh, S, np.int64(m), np.int64(n), A, diag, off)
    return s0 * mx, s1 * mx


@njit(**_OPTS, inline="always")
def extreme_sv_of(G, m, n, A, diag, off, general, sh, S) -> tuple[float, float]:
    """σ_min, σ_max of the leading m×n block of G (finite entries assumed).

    2×2 and 3×3 use closed forms (2×2 of G / max|g_ij| at extreme magnitudes); anything
    the 3×3 one cannot do to full accuracy (repeated singular values, extreme magnitudes)
    falls back to the general path. Inlined
    (the engine's tasks, whose m and n are constants, keep only their shape's branch);
    :func:`extreme_sv` is the same, compiled once for any shape. ``general(sh, G, m, n, A, diag, off)`` is
    the general path: :func:`sv_general` (:func:`_sv_general_call`, sh None) or, in the engine's tasks, a
    function value for its copy compiled for their shape (:func:`isocull._numba.compat.svd_at`); S is scratch
    (≥ m × n, not G) for the copy G / max|g_ij| at extreme magnitudes (:func:`_scaled_general`'s
    operations, so that nothing but ``general`` is called).
    """
    # the compiled paths take the shape as typed values, not as the caller's constants (which Numba would
    # type as literals and compile those paths again for each shape): one compiled copy serves all
    mi = np.int64(m)
    ni = np.int64(n)
    if m == 2 and n == 2:
        s0, s1 = sv_2x2(G[0, 0], G[0, 1], G[1, 0], G[1, 1])
        if s1 > 1e-150 and s1 < 1e150:
            return s0, s1
        # extreme magnitudes (the squares could under/overflow): the closed form of G / max|g_ij|
        mx = max(max(abs(G[0, 0]), abs(G[0, 1])), max(abs(G[1, 0]), abs(G[1, 1])))
        if mx == 0.0:
            return 0.0, 0.0
        s0, s1 = sv_2x2(G[0, 0] / mx, G[0, 1] / mx, G[1, 0] / mx, G[1, 1] / mx)
        return s0 * mx, s1 * mx
    if m == 3 and n == 3:
        s0, s1, ok = sv_3x3(G[0, 0], G[0, 1], G[0, 2], G[1, 0], G[1, 1], G[1, 2], G[2, 0], G[2, 1], G[2, 2])
        if ok:
            return s0, s1
        return _scaled_with(G, m, n, _max_abs(G, m, n), A, diag, off, general, sh, S)
    if m == 1 or n == 1:
        s = 0.0
        for i in range(m):
            for j in range(n):
                s += G[i, j] * G[i, j]
        s = math.sqrt(s)
        return s, s
    mx = _max_abs(G, m, n)
    if mx > 1e-60 and mx < 1e60:
        return general(sh, G, mi, ni, A, diag, off)
    return _scaled_with(G, m, n, mx, A, diag, off, general, sh, S)


@njit(cache=True, parallel=True, error_model="numpy")
def batch_extreme_sv_scalar(Gs, out_min, out_max):
    """σ_min, σ_max of each (m, n) matrix of Gs (B, m, n), one matrix at a time, in parallel; NaN/inf → (0, inf)."""
    B, m, n = Gs.shape
    nchunk = max(1, min(B, 256))
    per = (B + nchunk - 1) // nchunk
    for c in prange(nchunk):
        A = np.empty((MAX_DIM, MAX_DIM))
        S = np.empty((MAX_DIM, MAX_DIM))
        diag = np.empty(MAX_DIM)
        off = np.empty(MAX_DIM)
        lo = c * per
        hi = min(B, (c + 1) * per)
        if m == 2 and n == 2:
            for b in range(lo, hi):
                a0 = Gs[b, 0, 0]
                a1 = Gs[b, 0, 1]
                a2 = Gs[b, 1, 0]
                a3 = Gs[b, 1, 1]
                if np.isfinite(a0 + a1 + a2 + a3):
                    s0, s1 = sv_2x2(a0, a1, a2, a3)
                    if not (s1 > 1e-150 and s1 < 1e150):
                        s0, s1 = _scaled_general(Gs[b], m, n, A, diag, off)
                else:
                    s0, s1 = _nonfinite(Gs[b], 2, 2, A, diag, off)
                out_min[b] = s0
                out_max[b] = s1
        elif m == 3 and n == 3:
            for b in range(lo, hi):
                g00 = Gs[b, 0, 0]
                g01 = Gs[b, 0, 1]
                g02 = Gs[b, 0, 2]
                g10 = Gs[b, 1, 0]
                g11 = Gs[b, 1, 1]
                g12 = Gs[b, 1, 2]
                g20 = Gs[b, 2, 0]
                g21 = Gs[b, 2, 1]
                g22 = Gs[b, 2, 2]
                if np.isfinite(g00 + g01 + g02 + g10 + g11 + g12 + g20 + g21 + g22):
                    s0, s1, ok = sv_3x3(g00, g01, g02, g10, g11, g12, g20, g21, g22)
                    if not ok:
                        s0, s1 = _scaled_general(Gs[b], m, n, A, diag, off)
                else:
                    s0, s1 = _nonfinite(Gs[b], 3, 3, A, diag, off)
                out_min[b] = s0
                out_max[b] = s1
        else:
            for b in range(lo, hi):
                G = Gs[b]
                t = 0.0
                for i in range(m):
                    for j in range(n):
                        t += G[i, j]
                if np.isfinite(t):
                    s0, s1 = extreme_sv(G, m, n, A, diag, off, S)
                else:
                    s0, s1 = _nonfinite(G, m, n, A, diag, off)
                out_min[b] = s0
                out_max[b] = s1


@njit(**_OPTS)
def _nonfinite(G, m, n, A, diag, off) -> tuple[float, float]:
    """A sum that is not finite: NaN/inf entries give (0, inf); else the sum merely overflowed."""
    for i in range(m):
        for j in range(n):
            if not np.isfinite(G[i, j]):
                return 0.0, math.inf
    return _scaled_general(G, m, n, A, diag, off)
