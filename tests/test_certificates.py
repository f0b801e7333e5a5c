"""The certificates' factorizations (isocull.engine.svd.shifted_pd / shifted_pd_both) against eigenvalues.

λ_min(A) > s ⇔ A − sI positive definite, λ_max(A) < s ⇔ sI − A positive definite. The LDLᵀ
pivot test must answer as the eigenvalues do wherever s is not within rounding of an
eigenvalue (the engine's margins keep it that far away), for every size the engine uses.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from isocull.engine.svd import MAX_DIM, extreme_sv

from isocull.engine.certify import shifted_pd, shifted_pd_both
from isocull.engine.pair import certify_cull, down32, up32
from isocull.model.rules import ratio_bound


@njit(cache=True)
def _pd(A, k, s, upper):
    W = np.zeros((MAX_DIM, MAX_DIM))
    D = np.zeros(MAX_DIM)
    return shifted_pd(A, k, s, upper, W, D)


@njit(cache=True)
def _pd_both(A, k, slo, shi):
    W = np.zeros((MAX_DIM, MAX_DIM))
    return shifted_pd_both(A, k, slo, shi, W, np.zeros(MAX_DIM), np.zeros(MAX_DIM))


def _gram(rng, k, cond):
    """A random k × k Gram matrix with condition number about cond², in MAX_DIM × MAX_DIM storage."""
    U, _ = np.linalg.qr(rng.standard_normal((k, k)))
    V, _ = np.linalg.qr(rng.standard_normal((k, k)))
    sv = np.geomspace(1.0, 1.0 / cond, k) * rng.uniform(0.1, 10.0)
    H = U @ np.diag(sv) @ V.T
    A = np.zeros((MAX_DIM, MAX_DIM))
    A[:k, :k] = H.T @ H
    return A, np.linalg.eigvalsh(H.T @ H)


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, MAX_DIM), st.floats(1.0, 1e4), st.floats(-0.5, 1.5))
def test_pivot_signs_answer_as_the_eigenvalues(seed, k, cond, where):
    rng = np.random.default_rng(seed)
    A, lam = _gram(rng, k, cond)
    lo, hi = lam[0], lam[-1]
    tol = 1e-9 * lam.sum()
    # a threshold between, below or above the spectrum's ends
    s = lo + where * (hi - lo)
    if abs(s - lo) > tol:
        assert _pd(A, k, s, False) == (lo > s)
    if abs(s - hi) > tol:
        assert _pd(A, k, s, True) == (hi < s)
    s2 = lo + rng.uniform(-0.5, 1.5) * (hi - lo)
    if abs(s - lo) > tol and abs(s2 - hi) > tol:
        assert _pd_both(A, k, s, s2) == (lo > s and hi < s2)


@pytest.mark.parametrize("k", range(1, MAX_DIM + 1))
def test_thresholds_just_inside_and_outside_the_spectrum(k):
    rng = np.random.default_rng(k)
    for _ in range(50):
        A, lam = _gram(rng, k, 30.0)
        lo, hi = lam[0], lam[-1]
        d = 1e-7 * lam.sum()
        assert _pd(A, k, lo - d, False) and not _pd(A, k, lo + d, False)
        assert _pd(A, k, hi + d, True) and not _pd(A, k, hi - d, True)
        assert _pd_both(A, k, lo - d, hi + d)
        assert not _pd_both(A, k, lo + d, hi + d) and not _pd_both(A, k, lo - d, hi - d)


def test_non_finite_and_degenerate_inputs_are_not_certified():
    A = np.zeros((MAX_DIM, MAX_DIM))
    assert not _pd(A, 6, 0.0, False)  # singular: λ_min = 0 is not > 0
    assert _pd(A, 6, 1.0, True)
    A[:6, :6] = np.eye(6)
    A[2, 3] = A[3, 2] = np.nan
    assert not _pd(A, 6, 0.5, False) and not _pd(A, 6, 2.0, True) and not _pd_both(A, 6, 0.5, 2.0)


@settings(max_examples=60, deadline=None)
@given(st.integers(1, MAX_DIM), st.sampled_from([1.0, 10.0, 1e4]), st.integers(0, 2**31))
def test_rayleigh_lower_bounds_lambda_max(k, cond, seed):
    """The σ_max certificate's bound: ≤ λ_max, and ≥ both the largest diagonal entry and the
    Rayleigh quotient of that column (the second moment ratio can only sharpen it)."""
    from isocull.engine.certify import rayleigh_lower

    A, lam = _gram(np.random.default_rng(seed), k, cond)
    b = rayleigh_lower(A, k)
    assert b <= lam[-1] * (1 + 1e-12)
    jm = int(np.argmax(np.diag(A)[:k]))
    v = A[:k, jm]
    assert b >= max(A[jm, jm], v @ A[:k, :k] @ v / (v @ v)) * (1 - 1e-12)


@njit  # not cached: it inlines the engine's certify_cull, and Numba keys a cache on this file alone
def _cull_and_exact(H, m, n, u, l, s_hat):
    """certify_cull's answer, and the exact path's bound at the same pose (as _sweep_chunk forms it)."""
    A = np.zeros((MAX_DIM, MAX_DIM))
    W = np.zeros((MAX_DIM, MAX_DIM))
    D = np.zeros(MAX_DIM)
    cut, _l2 = certify_cull(H, m, n, u, l, s_hat, A, W, D)
    smin, smax = extreme_sv(H, m, n, A, np.zeros(MAX_DIM), np.zeros(MAX_DIM), W)
    ue = up32(smin)
    le = down32(smax)
    return cut, ratio_bound(ue if ue < u else u, le if le > l else l)


@settings(max_examples=400, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(4, MAX_DIM), st.integers(4, MAX_DIM),
       st.sampled_from([1.0, 1e-15, 1e15, 1e-60, 1e60, 1e-140, 1e140]), st.floats(-0.3, 0.3), st.booleans())
def test_certified_culls_are_culls_of_the_exact_path(seed, m, n, scale, rel, stored):
    """A design culled by a certificate (column norms, Rayleigh/ratio or LDLᵀ) is one the exact
    path would cull at that pose too: its bound from the exact singular values is below ŝ,
    for thresholds within ±30 % of the true ratio, column scales spread over 12 decades and
    magnitudes beyond float32's range and the engine's guards (where the float32 bounds saturate
    and nothing may be culled that the exact path keeps)."""
    rng = np.random.default_rng(seed)
    H = np.zeros((MAX_DIM, MAX_DIM))
    H[:m, :n] = rng.standard_normal((m, n)) * np.geomspace(1.0, 10.0 ** rng.uniform(-6, 6), n) * scale
    sv = np.linalg.svd(H[:m, :n], compute_uv=False)
    ratio = sv[-1] / sv[0]
    s_hat = ratio * (1.0 + rel)
    u, l = np.float32(np.inf), np.float32(0.0)
    if stored:  # float32 bounds kept from earlier poses (inf / 0 beyond float32's range, as in the engine)
        u = up32(sv[-1] * rng.uniform(1.0, 3.0))
        l = down32(sv[0] * rng.uniform(0.2, 1.0))
    cut, exact_bound = _cull_and_exact(H, m, n, u, l, s_hat)
    if cut:
        assert exact_bound < s_hat
    if rel < -1e-3 and not stored:
        assert not cut  # the true ratio is above ŝ: nothing may cull it


def test_column_norms_cull_before_the_gram_matrix():
    """The pretest: σ_min ≤ min_j ‖ĝ_j‖ and σ_max ≥ max_j ‖ĝ_j‖ (the Gram matrix's diagonal)."""
    from isocull.engine.certify import gram_diag_into, gram_into

    rng = np.random.default_rng(5)
    H = np.zeros((MAX_DIM, MAX_DIM))
    H[:6, :6] = rng.standard_normal((6, 6))
    H[:6, 2] *= 1e-3  # one short column: σ_min / σ_max ≤ about 1e-3
    A = np.zeros((MAX_DIM, MAX_DIM))
    k, lo, hi, tr = gram_diag_into(H, 6, 6, A)
    cn = (H[:6, :6] ** 2).sum(0)
    assert k == 6 and lo == pytest.approx(cn.min()) and hi == pytest.approx(cn.max()) and tr == pytest.approx(cn.sum())
    assert np.allclose(np.diag(A)[:6], cn)
    A2 = np.zeros((MAX_DIM, MAX_DIM))
    gram_into(H, 6, 6, A2)
    assert np.allclose(A2[:6, :6], H[:6, :6].T @ H[:6, :6])
    H[:5, 4] = H[:5, 4] * 1e-3  # wide case (m < n): rows
    assert gram_diag_into(H, 5, 6, A)[0] == 5 and np.allclose(np.diag(A)[:5], (H[:5, :6] ** 2).sum(1))
    cut, exact_bound = _cull_and_exact(H, 6, 6, np.float32(np.inf), np.float32(0.0), 0.01)
    assert cut and exact_bound < 0.01


def test_a_singular_pose_is_not_certified_against_a_zero_minimum():
    """With the running σ_min at 0 (a singular pose seen), another exactly singular pose must reach the
    exact path: it ties x̲, and ties go to the smaller pose index. A regular one is still certified."""
    from isocull.engine.pair import certify_pose

    rng = np.random.default_rng(2)
    H = np.zeros((MAX_DIM, MAX_DIM))
    H[:6, :6] = np.linalg.qr(rng.standard_normal((6, 6)))[0] * 2.0  # σ = 2, 2, …
    A, W = np.zeros((MAX_DIM, MAX_DIM)), np.zeros((MAX_DIM, MAX_DIM))
    d1, d2 = np.zeros(MAX_DIM), np.zeros(MAX_DIM)
    assert certify_pose(H, 6, 6, 0.0, 10.0, A, W, d1, d2)
    H[:6, 3] = 0.0  # σ_min = 0 exactly
    assert not certify_pose(H, 6, 6, 0.0, 10.0, A, W, d1, d2)
