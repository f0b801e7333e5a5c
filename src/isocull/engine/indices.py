"""Condition indices of design matrices (thesis §2.1 and §3).

All functions take a design matrix ``G`` of shape ``(..., m, n)`` (square or
rectangular, e.g. 7×6 for redundant actuation) and broadcast over the leading axes.
Global indices (:func:`gii`, :func:`gci`) take ``(..., M, m, n)``: ``M`` workspace
samples per design.

Documented values for degenerate input:

* a singular matrix has σ_min = 0, so κ = inf, 1/κ = 0, and any GII containing it is 0;
* a matrix with a NaN or inf entry is treated as singular (σ_min = 0, σ_max = inf),
  the same rule the culling engine applies (:mod:`isocull.engine`);
* the all-zero matrix has σ_min = σ_max = 0, κ = inf and 1/κ = 0.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from isocull.engine.svd import MAX_DIM
from isocull.engine.svd_lanes import batch_extreme_sv
from isocull.errors import ShapeError

__all__ = [
    "condition_number",
    "dci",
    "extreme_singular_values",
    "gci",
    "gii",
    "hayward_product",
    "inverse_condition",
    "isotropy",
    "manipulability",
]


def _as_matrices(G: ArrayLike, name: str = "G", min_ndim: int = 2) -> NDArray[np.float64]:
    a = np.asarray(G, dtype=np.float64)
    if a.ndim < min_ndim:
        raise ShapeError(name, a.shape, f"at least {min_ndim} dimensions (..., m, n)")
    if min(a.shape[-2:]) < 1 or min(a.shape[-2:]) > MAX_DIM:
        raise ShapeError(name, a.shape, f"matrices with 1 ≤ min(m, n) ≤ {MAX_DIM}")
    return a


def extreme_singular_values(G: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Smallest and largest singular values σ_min, σ_max of each matrix.

    Uses the compiled kernel of the culling engine (closed forms for 2×2 and 3×3).

    Args:
        G: design matrices, shape (..., m, n).

    Returns:
        (σ_min, σ_max), each of shape (...). Non-finite matrices give (0, inf).
    """
    a = _as_matrices(G)
    lead = a.shape[:-2]
    flat = np.ascontiguousarray(a.reshape((-1,) + a.shape[-2:]))
    smin = np.empty(flat.shape[0])
    smax = np.empty(flat.shape[0])
    if flat.shape[0]:
        batch_extreme_sv(flat, smin, smax)
    return smin.reshape(lead), smax.reshape(lead)


def condition_number(G: ArrayLike) -> NDArray[np.float64]:
    """Condition number κ = σ_max / σ_min, eqs. (2.2) and (3.4); inf when singular."""
    smin, smax = extreme_singular_values(G)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = smax / smin
    return np.where(smin > 0, k, np.inf)


def inverse_condition(G: ArrayLike) -> NDArray[np.float64]:
    """Local isotropy 1/κ = σ_min / σ_max ∈ [0, 1], the s(p, x) of §5.2; 0 when singular."""
    smin, smax = extreme_singular_values(G)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = smin / smax
    return np.where((smax > 0) & np.isfinite(smax), r, 0.0)


def manipulability(G: ArrayLike) -> NDArray[np.float64]:
    """Yoshikawa manipulability M = √det(G Gᵀ), eq. (2.1).

    Equals the product of the singular values when m ≤ n, and 0 when m > n
    (G Gᵀ is then rank deficient).
    """
    a = _as_matrices(G)
    m, n = a.shape[-2:]
    if m > n:
        return np.zeros(a.shape[:-2])
    d = np.linalg.det(a @ np.swapaxes(a, -1, -2))
    return np.sqrt(np.clip(d, 0.0, None))


def isotropy(G: ArrayLike) -> NDArray[np.float64]:
    """Kim–Khosla isotropy Δ, eq. (2.3): geometric over arithmetic mean of λ(G Gᵀ).

    Δ = det(G Gᵀ)^(1/m) / (tr(G Gᵀ)/m) ∈ [0, 1], the scale-free form of (2.3); for
    m = 2 it is exactly M / mean(λ). 0 when singular, 1 when isotropic.
    """
    a = _as_matrices(G)
    m = a.shape[-2]
    A = a @ np.swapaxes(a, -1, -2)
    d = np.clip(np.linalg.det(A), 0.0, None)
    tr = np.trace(A, axis1=-2, axis2=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = d ** (1.0 / m) / (tr / m)
    return np.where(tr > 0, r, 0.0)


def hayward_product(G: ArrayLike) -> NDArray[np.float64]:
    """Product of the extreme singular values m = σ_min σ_max, eq. (3.5)."""
    smin, smax = extreme_singular_values(G)
    return np.where(smin > 0, smin * smax, 0.0)


def dci(D: ArrayLike, W: ArrayLike | None = None) -> NDArray[np.float64]:
    """Ma–Angeles dynamic condition index μ = ½ dᵀ W d, eq. (2.4).

    d holds the upper-triangular entries of σI − D, where σI = (tr D / n) I is the
    isotropic matrix nearest to D in the Frobenius norm. 0 for an isotropic D.

    Args:
        D: square (mass) matrices, shape (..., n, n).
        W: diagonal weights, shape (n(n+1)/2,); identity when omitted.
    """
    a = _as_matrices(D, "D")
    n = a.shape[-1]
    if a.shape[-2] != n:
        raise ShapeError("D", a.shape, "square matrices (..., n, n)")
    sigma = np.trace(a, axis1=-2, axis2=-1) / n
    diff = sigma[..., None, None] * np.eye(n) - a
    iu = np.triu_indices(n)
    d = diff[..., iu[0], iu[1]]
    w = np.ones(len(iu[0])) if W is None else np.asarray(W, dtype=np.float64)
    if w.shape != (len(iu[0]),):
        raise ShapeError("W", w.shape, f"({len(iu[0])},) diagonal weights")
    return 0.5 * np.sum(d * w * d, axis=-1)


def gci(G: ArrayLike, weights: ArrayLike | None = None) -> NDArray[np.float64]:
    """Global condition index, eq. (2.7): the workspace mean of 1/κ.

    Args:
        G: shape (..., M, m, n), M workspace samples.
        weights: optional volume weights, shape (M,), for a non-uniform grid.

    Returns:
        shape (...). An average: it tolerates small bad regions, unlike :func:`gii`.
    """
    a = _as_matrices(G, min_ndim=3)
    r = inverse_condition(a)
    if weights is None:
        return r.mean(axis=-1)
    w = np.asarray(weights, dtype=np.float64)
    return (r * w).sum(axis=-1) / w.sum()


def gii(G: ArrayLike) -> NDArray[np.float64]:
    """Global Isotropy Index, eqs. (3.6) and (3.8).

    GII = min_x σ_min(G(x)) / max_x σ_max(G(x)) over the M workspace samples, the
    radius ratio of the circles inscribed in and enclosing all ellipses (Fig 3.4).
    1 for a design that is isotropic and identical everywhere; 0 if it is singular
    (or non-finite) anywhere.

    Args:
        G: shape (..., M, m, n).

    Returns:
        shape (...).
    """
    a = _as_matrices(G, min_ndim=3)
    smin, smax = extreme_singular_values(a)
    lo = smin.min(axis=-1)
    hi = smax.max(axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = lo / hi
    return np.where((lo > 0) & np.isfinite(hi), r, 0.0)
