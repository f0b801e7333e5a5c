"""The certificates' factorizations (isocull._svd.shifted_pd / shifted_pd_both) against eigenvalues.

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

from isocull._svd import MAX_DIM, shifted_pd, shifted_pd_both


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
    from isocull._svd import rayleigh_lower

    A, lam = _gram(np.random.default_rng(seed), k, cond)
    b = rayleigh_lower(A, k)
    assert b <= lam[-1] * (1 + 1e-12)
    jm = int(np.argmax(np.diag(A)[:k]))
    v = A[:k, jm]
    assert b >= max(A[jm, jm], v @ A[:k, :k] @ v / (v @ v)) * (1 - 1e-12)
