"""Certificates: one side of a singular-value threshold decided without the singular values.

For the Gram matrix A = ĜᵀĜ (or ĜĜᵀ, the smaller one) of a design matrix, λ_max(A) ≥ vᵀAv / vᵀv for any
v (Rayleigh), so a σ_max lower bound costs one product, and λ_min(A) > s exactly when A − sI is positive
definite (an LDLᵀ factorization with positive pivots). The engine's workspace search skips poses that
cannot move its extremes and its design sweep culls designs whose bound is certainly below ŝ with these
tests (:func:`isocull.engine.pair.certify_pose`, :func:`~isocull.engine.pair.certify_cull`), with margins
(:data:`CERT_MARGIN`) that keep every certified decision one the exact path would make too.
"""

from __future__ import annotations

import math

from numba import njit

_OPTS = dict(cache=True, nogil=True, error_model="numpy")

# -- certificates: one side of a threshold without the singular values -------------------------
#
# For the Gram matrix A = ĜᵀĜ (or ĜĜᵀ, the smaller one) of a design matrix:
#   * λ_max(A) ≥ vᵀAv / vᵀv for any v (Rayleigh), so a σ_max lower bound costs one product;
#   * λ_min(A) > s exactly when A − sI is positive definite, and λ_max(A) < s when sI − A
#     is: the sign of the threshold test costs one small LDLᵀ factorization (the pivots'
#     signs, as Cholesky's, without its square roots).
# Callers keep a relative margin well above the rounding of these and of the exact path
# (CERT_MARGIN · trace A), so a certificate never contradicts what the exact values would say.

CERT_MARGIN = 1e-10


@njit(**_OPTS, inline="always")
def _gram_entry(G, m, n, i, j):
    """Entry (i, j) of the smaller Gram matrix of the leading m×n block of G: ĝ_iᵀĝ_j (columns if m ≥ n, else rows)."""
    s = 0.0
    if m >= n:
        for r in range(m):
            s += G[r, i] * G[r, j]
    else:
        for r in range(n):
            s += G[i, r] * G[j, r]
    return s


@njit(**_OPTS, inline="always")
def gram_diag_into(G, m, n, A):
    """The diagonal of the smaller Gram matrix of the leading m×n block of G into A: (k, min, max, trace).

    A's diagonal holds the squared column norms of Ĝ (m ≥ n; row norms if m < n), and
    σ_min ≤ min_j ‖ĝ_j‖, σ_max ≥ max_j ‖ĝ_j‖ (σ_k ≤ ‖Ĝe_j‖ ≤ σ_1 for unit e_j): bounds that cost
    k·max(m, n) products, a sixth of the whole Gram matrix for 6 × 6.
    """
    k = n if m >= n else m
    tr = 0.0
    lo = math.inf
    hi = 0.0
    for i in range(k):
        s = _gram_entry(G, m, n, i, i)
        A[i, i] = s
        tr += s
        if s < lo:
            lo = s
        if s > hi:
            hi = s
    return k, lo, hi, tr


@njit(**_OPTS, inline="always")
def gram_offdiag_into(G, m, n, A, k):
    """The off-diagonal entries of the Gram matrix of :func:`gram_diag_into` (the rest of A[:k, :k])."""
    for i in range(k):
        for j in range(i + 1, k):
            s = _gram_entry(G, m, n, i, j)
            A[i, j] = s
            A[j, i] = s


@njit(**_OPTS, inline="always")
def gram_into(G, m, n, A):
    """The smaller Gram matrix of the leading m×n block of G into A[:k, :k]; returns (k, trace)."""
    k, _lo, _hi, tr = gram_diag_into(G, m, n, A)
    gram_offdiag_into(G, m, n, A, k)
    return k, tr


@njit(**_OPTS, inline="always")
def rayleigh_lower(A, k):
    """A lower bound of λ_max(A) for A ⪰ 0: the largest of max diag(A) and two power-moment ratios.

    With e the unit vector of the largest diagonal entry, v = Ae and w = Av, the moments
    μ_t = eᵀAᵗe = Σ c_i λ_iᵗ (c_i ≥ 0) give μ₃/μ₂ = vᵀw / vᵀv (the Rayleigh quotient of v) and
    μ₄/μ₃ = wᵀw / vᵀw; each is an average of the λ_i with weights ≥ 0, hence ≤ λ_max, and
    μ₄/μ₃ ≥ μ₃/μ₂ (the moments are log-convex), at the cost of k more products (w is computed
    for the first one anyway).
    """
    jm = 0
    dm = A[0, 0]
    for j in range(1, k):
        if A[j, j] > dm:
            dm = A[j, j]
            jm = j
    vv = 0.0
    vav = 0.0
    ww = 0.0
    for i in range(k):
        ai = A[i, jm]
        vv += ai * ai
        s = 0.0
        for j in range(k):
            s += A[i, j] * A[j, jm]
        vav += ai * s
        ww += s * s
    rq = vav / vv if vv > 0.0 else 0.0
    if vav > 0.0:
        r4 = ww / vav
        if r4 > rq:
            rq = r4
    # the moments grow as λ⁴: beyond σ ≈ 1e38 they overflow, and inf/inf or inf/x is no bound
    return rq if (rq > dm and rq < math.inf) else dm


@njit(**_OPTS, inline="always")
def shifted_pd(A, k, s, upper, W, D):
    """True if A − sI (``upper`` False) or sI − A (``upper`` True) is positive definite.

    An LDLᵀ factorization without square roots (W[i, j] = L[i, j]·d_j below the diagonal,
    D[j] = 1/d_j): positive definite exactly when every pivot d_j > 0, as for Cholesky, at a
    third less latency per column (no square root on the dependency chain; 6 × 6: ≈ 45 ns).
    """
    sg = -1.0 if upper else 1.0
    for j in range(k):
        d = sg * (A[j, j] - s)
        for l in range(j):
            w = W[j, l]
            d -= w * w * D[l]
        if not d > 0.0:
            return False
        D[j] = 1.0 / d
        for i in range(j + 1, k):
            t = sg * A[i, j]
            for l in range(j):
                t -= W[i, l] * W[j, l] * D[l]
            W[i, j] = t
    return True


@njit(**_OPTS, inline="always")
def shifted_pd_both(A, k, slo, shi, W, D1, D2):
    """True if both A − slo·I and shi·I − A are positive definite: λ_min(A) > slo and λ_max(A) < shi.

    The two LDLᵀ factorizations of :func:`shifted_pd`, interleaved column by column (the first
    in W's lower triangle, the second transposed in its upper one), so that the two dependency
    chains overlap: about the cost of one (6 × 6: ≈ 40 ns against ≈ 185 ns for two Cholesky
    factorizations one after the other). Stops at the first non-positive pivot of either.
    """
    for j in range(k):
        d1 = A[j, j] - slo
        d2 = shi - A[j, j]
        for l in range(j):
            w1 = W[j, l]
            w2 = W[l, j]
            d1 -= w1 * w1 * D1[l]
            d2 -= w2 * w2 * D2[l]
        if not (d1 > 0.0 and d2 > 0.0):
            return False
        r1 = 1.0 / d1
        r2 = 1.0 / d2
        D1[j] = r1
        D2[j] = r2
        for i in range(j + 1, k):
            a = A[i, j]
            t1 = a
            t2 = -a
            for l in range(j):
                t1 -= W[i, l] * W[j, l] * D1[l]
                t2 -= W[l, i] * W[l, j] * D2[l]
            W[i, j] = t1
            W[j, i] = t2
    return True
