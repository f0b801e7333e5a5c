"""Condition indices against hand-computed values and numpy's SVD."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from isocull.engine import indices
from isocull.errors import ShapeError


@pytest.mark.parametrize("shape", [(2, 2), (3, 3), (4, 4), (5, 5), (6, 6), (7, 7), (7, 6), (6, 7), (3, 2), (2, 5)])
def test_extreme_singular_values_match_numpy(shape):
    """σ_min/σ_max of the compiled kernel equal numpy's SVD for 2×2 … 7×7 and rectangular."""
    rng = np.random.default_rng(sum(shape))
    G = rng.standard_normal((2000,) + shape)
    smin, smax = indices.extreme_singular_values(G)
    ref = np.linalg.svd(G, compute_uv=False)
    np.testing.assert_allclose(smax, ref[:, 0], rtol=1e-12)
    kappa = ref[:, 0] / ref[:, -1]
    # Gram-matrix path: relative error of σ_min ≲ n ε κ²  (documented in _svd)
    assert np.all(np.abs(smin / ref[:, -1] - 1) <= 1e-12 + 20 * 2.2e-16 * kappa**2)


def test_near_isotropic_and_scaled_matrices():
    """Clustered singular values (near-isotropic designs, the interesting ones) are exact."""
    rng = np.random.default_rng(1)
    for n in (2, 3, 4, 6, 7):
        G = 2.5 * np.eye(n) + 1e-7 * rng.standard_normal((50, n, n))
        smin, smax = indices.extreme_singular_values(G)
        ref = np.linalg.svd(G, compute_uv=False)
        np.testing.assert_allclose(smin, ref[:, -1], rtol=1e-9)
        np.testing.assert_allclose(smax, ref[:, 0], rtol=1e-12)
        # exact multiples of the identity
        s0, s1 = indices.extreme_singular_values(3.0 * np.eye(n))
        assert s0 == pytest.approx(3.0, rel=1e-14) and s1 == pytest.approx(3.0, rel=1e-14)


@given(arrays(np.float64, (3, 3), elements=st.floats(-1e3, 1e3)))
@example(np.array([[0.0, 0.0, 1.0], [1.97658904e-159, 0.0, 1.0], [0.0, 0.0, 1.0]]))  # tiny tail: beta was inf
def test_3x3_property(G):
    """The 3×3 closed form agrees with numpy on arbitrary (also singular) matrices."""
    smin, smax = indices.extreme_singular_values(G)
    ref = np.linalg.svd(G, compute_uv=False)
    assert smax == pytest.approx(ref[0], rel=1e-9, abs=1e-9)
    assert smin == pytest.approx(ref[-1], rel=1e-6, abs=1e-6 * max(ref[0], 1.0))


def test_hand_computed_values():
    """κ, 1/κ, manipulability, isotropy, Hayward's product, GCI and GII on diagonal matrices."""
    G = np.diag([3.0, 1.0])
    assert indices.condition_number(G) == pytest.approx(3.0)
    assert indices.inverse_condition(G) == pytest.approx(1 / 3)
    assert indices.manipulability(G) == pytest.approx(3.0)
    # Δ = det(GGᵀ)^(1/2) / (tr(GGᵀ)/2) = 3 / 5
    assert indices.isotropy(G) == pytest.approx(0.6)
    assert indices.hayward_product(G) == pytest.approx(3.0)
    W = np.stack([np.diag([1.0, 2.0]), np.diag([3.0, 4.0])])
    assert indices.gii(W) == pytest.approx(1 / 4)  # min σ_min = 1, max σ_max = 4
    assert indices.gci(W) == pytest.approx(0.5 * (0.5 + 0.75))
    # DCI of an isotropic matrix is 0; of diag(1, 3): nearest σI = 2I, d = (1, 0, -1)
    assert indices.dci(2.0 * np.eye(3)) == pytest.approx(0.0)
    assert indices.dci(np.diag([1.0, 3.0])) == pytest.approx(0.5 * (1 + 0 + 1))


def test_singular_and_nonfinite_documented_values():
    """Singular: κ = inf, 1/κ = 0, GII = 0. NaN/inf entries are singular too."""
    S = np.array([[1.0, 2.0], [2.0, 4.0]])
    assert indices.condition_number(S) == np.inf
    assert indices.inverse_condition(S) == 0.0
    assert indices.gii(np.stack([np.eye(2), S])) == 0.0
    N = np.array([[np.nan, 0.0], [0.0, 1.0]])
    smin, smax = indices.extreme_singular_values(N)
    assert smin == 0.0 and smax == np.inf
    assert indices.gii(np.stack([np.eye(2), N])) == 0.0
    assert indices.condition_number(np.zeros((2, 2))) == np.inf
    assert indices.manipulability(np.ones((3, 2))) == 0.0  # m > n


def test_bad_shapes_are_named():
    """A vector or a too-large matrix is rejected with the field name."""
    with pytest.raises(ShapeError, match="G"):
        indices.condition_number(np.ones(3))
    with pytest.raises(ShapeError, match="G"):
        indices.gii(np.ones((2, 2)))
    with pytest.raises(ShapeError, match="min"):
        indices.condition_number(np.ones((9, 9)))
