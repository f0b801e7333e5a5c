"""Compiled extreme-singular-value kernels (σ_min, σ_max) for small dense matrices.

Only the two extreme singular values are needed by the GII (3.6) and by the
culling bounds (5.6)/(5.11), so nothing else is computed.

* 2×2: closed form. σ_max = Q + R with Q = ½‖(a+d, c−b)‖, R = ½‖(a−d, c+b)‖, and
  σ_min = |det G| / σ_max (no cancellation in Q − R).
* 3×3: the trigonometric closed form for the eigenvalues of GᵀG, with
  σ_min = |det G| / √(λ₁λ₂) so that σ_min keeps its relative accuracy.
* general m×n, min(m, n) ≤ 8: the smaller Gram matrix is reduced to tridiagonal
  form by Householder reflections, and its extreme eigenvalues are found by Newton
  iterations on the LDLᵀ pivot recurrence started outside the Gershgorin bounds
  (monotone convergence for a real-rooted characteristic polynomial), with a
  Sturm-count bisection safeguard.

Accuracy: relative 1e-12 or better for σ_max; σ_min from a Gram matrix has an
absolute error of about n·ε·σ_max²/σ_min, i.e. relative 1e-9 at κ = 10⁴. This is
far below any grid effect on a GII, and culling and exhaustive search share this
kernel, so their equality is exact.

Non-finite input is not checked here; callers map it to σ_min = 0 (see
:mod:`isocull.indices`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

MAX_DIM = 8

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
        alpha2 = 0.0
        for i in range(j + 1, k):
            alpha2 += A[i, j] * A[i, j]
        x0 = A[j + 1, j]
        if alpha2 == x0 * x0:
            off[j] = x0
            continue
        alpha = -math.sqrt(alpha2) if x0 >= 0.0 else math.sqrt(alpha2)
        A[j + 1, j] = x0 - alpha
        vnorm2 = alpha2 - x0 * x0 + (x0 - alpha) * (x0 - alpha)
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


@njit(**_OPTS)
def _newton_extreme(diag, off, k, x, upper):
    """Extreme eigenvalue by monotone Newton on log|det(T - xI)| from outside."""
    for _ in range(200):
        d = 1.0
        dd = 0.0
        g = 0.0
        for i in range(k):
            b2 = off[i - 1] * off[i - 1] if i > 0 else 0.0
            if i == 0:
                dn = diag[0] - x
                ddn = -1.0
            else:
                dn = (diag[i] - x) - b2 / d
                ddn = -1.0 + b2 * dd / (d * d)
            if dn == 0.0:
                return x
            d = dn
            dd = ddn
            g += dd / d
        if g == 0.0:
            return x
        step = 1.0 / g
        xn = x - step
        if upper:
            if not xn < x:
                return x
        else:
            if not xn > x:
                return x
        if abs(step) <= 4e-16 * max(abs(xn), 1e-300):
            return xn
        x = xn
    return x


@njit(**_OPTS)
def sv_general(G, m, n, A, diag, off) -> tuple[float, float]:
    """Extreme singular values of the leading m×n block of G.

    A is scratch of shape (≥k, ≥k) and diag/off scratch of length ≥k, k = min(m, n).
    """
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
    _tridiagonalize(A, k, diag, off)
    lo = 0.0
    hi = 0.0
    for i in range(k):
        r = 0.0
        if i > 0:
            r += abs(off[i - 1])
        if i < k - 1:
            r += abs(off[i])
        hi = max(hi, diag[i] + r)
    hi = hi * (1.0 + 1e-12) + 1e-300
    lmax = _newton_extreme(diag, off, k, hi, True)
    if _sturm_below(diag, off, k, lmax * (1.0 - 1e-9)) < k - 1:
        # safeguard: bisection on the Sturm count (should not happen)
        a = 0.0
        b = hi
        for _ in range(100):
            c = 0.5 * (a + b)
            if _sturm_below(diag, off, k, c) >= k:
                b = c
            else:
                a = c
        lmax = b
    lmin = _newton_extreme(diag, off, k, lo, False)
    if lmin < 0.0:
        lmin = 0.0
    return math.sqrt(lmin * scale), math.sqrt(lmax * scale)


@njit(**_OPTS)
def sv_3x3(G, A, diag, off) -> tuple[float, float]:
    """Extreme singular values of a 3×3 matrix (trigonometric closed form).

    Near a repeated eigenvalue of GᵀG (|r| → 1) acos loses half the digits, so those
    matrices — the near-isotropic designs the GII favours — take the general path.
    """
    a00 = G[0, 0] * G[0, 0] + G[1, 0] * G[1, 0] + G[2, 0] * G[2, 0]
    a11 = G[0, 1] * G[0, 1] + G[1, 1] * G[1, 1] + G[2, 1] * G[2, 1]
    a22 = G[0, 2] * G[0, 2] + G[1, 2] * G[1, 2] + G[2, 2] * G[2, 2]
    a01 = G[0, 0] * G[0, 1] + G[1, 0] * G[1, 1] + G[2, 0] * G[2, 1]
    a02 = G[0, 0] * G[0, 2] + G[1, 0] * G[1, 2] + G[2, 0] * G[2, 2]
    a12 = G[0, 1] * G[0, 2] + G[1, 1] * G[1, 2] + G[2, 1] * G[2, 2]
    det = (
        G[0, 0] * (G[1, 1] * G[2, 2] - G[1, 2] * G[2, 1])
        - G[0, 1] * (G[1, 0] * G[2, 2] - G[1, 2] * G[2, 0])
        + G[0, 2] * (G[1, 0] * G[2, 1] - G[1, 1] * G[2, 0])
    )
    q = (a00 + a11 + a22) / 3.0
    if q == 0.0:
        return 0.0, 0.0
    b00 = a00 - q
    b11 = a11 - q
    b22 = a22 - q
    p2 = (b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12)) / 6.0
    if p2 <= 1e-30 * q * q:
        s = math.sqrt(q)
        return s, s
    p = math.sqrt(p2)
    detb = (
        b00 * (b11 * b22 - a12 * a12)
        - a01 * (a01 * b22 - a12 * a02)
        + a02 * (a01 * a12 - b11 * a02)
    )
    r = detb / (2.0 * p2 * p)
    if abs(r) > 1.0 - 1e-5:
        return sv_general(G, 3, 3, A, diag, off)
    phi = math.acos(r) / 3.0
    l1 = q + 2.0 * p * math.cos(phi)
    l3 = q + 2.0 * p * math.cos(phi + 2.0943951023931957)
    l2 = 3.0 * q - l1 - l3
    smax = math.sqrt(l1)
    if l2 <= 0.0:
        return 0.0, smax
    smin = abs(det) / math.sqrt(l1 * l2)
    s2 = math.sqrt(l2)
    if smin > s2:
        smin = s2
    return smin, smax


@njit(**_OPTS)
def extreme_sv(G, m, n, A, diag, off) -> tuple[float, float]:
    """Dispatch to the 2×2, 3×3 or general kernel for the leading m×n block of G.

    Matrices with entries far from 1 in magnitude are rescaled first (rare), so that
    squares and cubes in the closed forms neither underflow nor overflow.
    """
    mx = 0.0
    for i in range(m):
        for j in range(n):
            a = abs(G[i, j])
            if a > mx:
                mx = a
    if mx == 0.0:
        return 0.0, 0.0
    if mx < 1e-60 or mx > 1e60:
        H = np.empty((m, n))
        for i in range(m):
            for j in range(n):
                H[i, j] = G[i, j] / mx
        s0, s1 = _extreme_sv(H, m, n, A, diag, off)
        return s0 * mx, s1 * mx
    return _extreme_sv(G, m, n, A, diag, off)


@njit(**_OPTS)
def _extreme_sv(G, m, n, A, diag, off) -> tuple[float, float]:
    if m == 2 and n == 2:
        return sv_2x2(G[0, 0], G[0, 1], G[1, 0], G[1, 1])
    if m == 3 and n == 3:
        return sv_3x3(G, A, diag, off)
    if m == 1 or n == 1:
        s = 0.0
        for i in range(m):
            for j in range(n):
                s += G[i, j] * G[i, j]
        s = math.sqrt(s)
        return s, s
    return sv_general(G, m, n, A, diag, off)


@njit(cache=True, parallel=True, error_model="numpy")
def batch_extreme_sv(Gs, out_min, out_max):
    """σ_min, σ_max of each (m, n) matrix of Gs (B, m, n), in parallel."""

    B, m, n = Gs.shape
    nchunk = max(1, min(B, 256))
    per = (B + nchunk - 1) // nchunk
    for c in prange(nchunk):
        A = np.empty((MAX_DIM, MAX_DIM))
        diag = np.empty(MAX_DIM)
        off = np.empty(MAX_DIM)
        for b in range(c * per, min(B, (c + 1) * per)):
            G = Gs[b]
            ok = True
            for i in range(m):
                for j in range(n):
                    if not np.isfinite(G[i, j]):
                        ok = False
            if ok:
                s0, s1 = extreme_sv(G, m, n, A, diag, off)
            else:
                s0, s1 = 0.0, math.inf
            out_min[b] = s0
            out_max[b] = s1
