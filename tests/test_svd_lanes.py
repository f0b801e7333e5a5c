"""The SIMD-lane 6×6 kernel against numpy's SVD and the scalar kernel."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from isocull.engine.svd import batch_extreme_sv_scalar as batch_extreme_sv
from isocull.engine.svd_lanes import LANES, batch_extreme_sv6

EPS = np.finfo(float).eps
N = 6


def lanes(G):
    G = np.ascontiguousarray(G, dtype=np.float64)
    s0 = np.full(len(G), -1.0)
    s1 = np.full(len(G), -1.0)
    batch_extreme_sv6(G, s0, s1)
    return s0, s1


def scalar(G):
    G = np.ascontiguousarray(G, dtype=np.float64)
    s0 = np.empty(len(G))
    s1 = np.empty(len(G))
    batch_extreme_sv(G, s0, s1)
    return s0, s1


def assert_close(s0, s1, ref_min, ref_max, c=4.0):
    """σ_max to 1e-12 relative; σ_min as a Gram-matrix method allows: |σ² − σ_ref²| ≤ c·n·ε·σ_max².

    Compared in units of σ_max (no under/overflow of the squares); σ_max = 0 needs σ_min = 0.
    c = 4 holds for the random sets here (c ≈ 1 seen); adversarial spectra (near-isotropic with
    clusters) reach c ≈ 16 from rounding in forming and reducing the Gram matrix: they use 20.
    """
    np.testing.assert_allclose(s1, ref_max, rtol=1e-12, atol=0.0)
    assert np.all(s0 >= 0.0) and np.all(s0 <= s1)
    zero = ref_max == 0.0
    assert np.all(s0[zero] == 0.0)
    u = ref_max[~zero]
    err2 = np.abs((s0[~zero] / u) ** 2 - (ref_min[~zero] / u) ** 2)
    assert np.all(err2 <= c * N * EPS), np.max(err2) / (N * EPS)


def assert_numpy(G, s0, s1, c=4.0):
    ref = np.linalg.svd(G, compute_uv=False)
    assert_close(s0, s1, ref[:, -1], ref[:, 0], c)


def orthogonal(rng, k):
    q, r = np.linalg.qr(rng.standard_normal((k, N, N)))
    return q * np.sign(np.diagonal(r, axis1=1, axis2=2))[:, None, :]


def with_singular_values(rng, s):
    """U diag(s) Vᵀ with random orthogonal U, V; s of shape (k, 6)."""
    s = np.asarray(s, dtype=float)
    return orthogonal(rng, len(s)) @ (s[:, :, None] * orthogonal(rng, len(s)))


@pytest.mark.parametrize("B", [1, 7, 8, 9, 17, 2000])
def test_gaussian_matches_numpy_and_scalar(B):
    """Random Gaussians, B a multiple of the lane count or not; the median σ_min error is ~ε."""
    G = np.random.default_rng(B).standard_normal((B, N, N))
    s0, s1 = lanes(G)
    assert_numpy(G, s0, s1)
    ref = np.linalg.svd(G, compute_uv=False)
    if B >= 1000:
        assert np.median(np.abs(s0 / ref[:, -1] - 1)) <= 1e-14
    kappa = ref[:, 0] / ref[:, -1]
    assert np.all(np.abs(s0 / ref[:, -1] - 1) <= 1e-12 + 4 * N * EPS * kappa**2)
    r0, r1 = scalar(G)
    np.testing.assert_allclose(s1, r1, rtol=1e-13)
    assert_close(s0, s1, r0, r1)


def test_independent_of_lane_and_neighbours():
    """A matrix's result is bitwise the same in any lane, beside any other matrices (stopped lanes stay put)."""
    rng = np.random.default_rng(11)
    G = rng.standard_normal((3 * LANES, N, N))
    G[5] = with_singular_values(rng, [[3, 2, 1.5, 1, 0.5, 0.5]])[0]  # a slow lane: its group iterates longer
    G[7, 1, 1] = np.nan
    G[9] *= 1e200
    s0, s1 = lanes(G)
    for shift in range(1, LANES + 1):
        t0, t1 = lanes(np.roll(G, shift, axis=0))
        np.testing.assert_array_equal(np.roll(s0, shift), t0)
        np.testing.assert_array_equal(np.roll(s1, shift), t1)
    for b in range(len(G)):
        t0, t1 = lanes(G[b:b + 1])
        assert (t0[0], t1[0]) == (s0[b], s1[b])


def test_empty_batch():
    s0 = np.full(3, 7.0)
    s1 = np.full(3, 7.0)
    batch_extreme_sv6(np.empty((0, N, N)), s0, s1)
    assert np.all(s0 == 7.0) and np.all(s1 == 7.0)


def test_writes_only_the_batch():
    G = np.random.default_rng(0).standard_normal((9, N, N))
    s0 = np.full(12, 7.0)
    s1 = np.full(12, 7.0)
    batch_extreme_sv6(G, s0, s1)
    assert np.all(s0[9:] == 7.0) and np.all(s1[9:] == 7.0) and np.all(s1[:9] < 7.0)


def test_wrong_shape_raises():
    with pytest.raises(ValueError):
        batch_extreme_sv6(np.zeros((2, 5, 5)), np.empty(2), np.empty(2))


@pytest.mark.parametrize("kappa", [1e2, 1e4, 1e6, 1e8, 1e12])
def test_ill_conditioned(kappa):
    """σ_min's absolute error is ≲ n·ε·σ_max²/σ_min; σ_max stays relative 1e-12."""
    rng = np.random.default_rng(int(np.log10(kappa)))
    s = np.sort(np.exp(rng.uniform(-np.log(kappa), 0.0, (200, N))), axis=1)[:, ::-1]
    s[:, 0] = 1.0
    s[:, -1] = 1.0 / kappa
    G = with_singular_values(rng, 3.0 * s)
    s0, s1 = lanes(G)
    assert_numpy(G, s0, s1)
    ref = np.linalg.svd(G, compute_uv=False)
    assert np.all(np.abs(s0 - ref[:, -1]) <= 1e-14 * ref[:, 0] + 4 * N * EPS * ref[:, 0] ** 2 / ref[:, -1])
    r0, r1 = scalar(G)
    assert_close(s0, s1, r0, r1)


@pytest.mark.parametrize("rank", range(N))
def test_exactly_singular(rank):
    """Rank 0 … 5: σ_min is within the Gram matrix's resolution √(n·ε)·σ_max of 0; rank 0 gives (0, 0)."""
    rng = np.random.default_rng(rank)
    B = 50
    G = rng.standard_normal((B, N, rank)) @ rng.standard_normal((B, rank, N))
    s0, s1 = lanes(G)
    if rank == 0:
        assert np.all(s0 == 0.0) and np.all(s1 == 0.0)
        return
    assert_numpy(G, s0, s1)
    assert np.all(s0 <= 2 * np.sqrt(N * EPS) * s1)
    # structurally singular: a zero column, a repeated row
    H = rng.standard_normal((B, N, N))
    H[:, :, rank] = 0.0
    H[:, rank, :] = H[:, (rank + 1) % N, :]
    assert_numpy(H, *lanes(H))


def test_isotropic():
    """Orthogonal × scalar (σ_min = σ_max: the designs the GII favours), exact multiples of I, near-isotropic."""
    rng = np.random.default_rng(3)
    c = rng.uniform(0.1, 10.0, 40)
    G = c[:, None, None] * orthogonal(rng, 40)
    s0, s1 = lanes(G)
    np.testing.assert_allclose(s0, c, rtol=1e-13)
    np.testing.assert_allclose(s1, c, rtol=1e-13)
    s0, s1 = lanes(np.broadcast_to(3.0 * np.eye(N), (9, N, N)))
    np.testing.assert_allclose(s0, 3.0, rtol=1e-14)
    np.testing.assert_allclose(s1, 3.0, rtol=1e-14)
    G = 2.5 * np.eye(N) + 1e-7 * rng.standard_normal((50, N, N))
    s0, s1 = lanes(G)
    ref = np.linalg.svd(G, compute_uv=False)
    np.testing.assert_allclose(s0, ref[:, -1], rtol=1e-9)
    np.testing.assert_allclose(s1, ref[:, 0], rtol=1e-12)


@pytest.mark.parametrize("spectrum", [
    [3, 2, 1.5, 1, 0.5, 0.5],  # double σ_min
    [3, 3, 1.5, 1, 0.5, 0.2],  # double σ_max
    [3, 2, 1, 1, 1, 1],  # σ_min of multiplicity 4
    [2, 1, 1, 1, 1, 1],  # five equal
    [1, 1, 1, 1, 1, 0.1],
    [2, 2, 2, 1, 1, 1],
    [3, 2, 1.5, 1, 0.5, 0.5 + 1e-9],  # nearly double
])
def test_repeated_singular_values(spectrum):
    rng = np.random.default_rng(len(spectrum) + int(10 * spectrum[-1]))
    G = with_singular_values(rng, np.tile(spectrum, (20, 1)))
    s0, s1 = lanes(G)
    np.testing.assert_allclose(s1, max(spectrum), rtol=1e-13)
    np.testing.assert_allclose(s0, min(spectrum), rtol=1e-12)
    # one such matrix among Gaussians: the others in its group are unaffected
    H = rng.standard_normal((LANES, N, N))
    H[3] = G[0]
    assert_numpy(H, *lanes(H))


@pytest.mark.parametrize("split", [1e-4, 1e-6, 1e-7, 1e-8, 1e-10])
@pytest.mark.parametrize("where", ["below", "above"])
def test_near_isotropic_split(split, where):
    """One singular value split from five equal ones by 1e-10 … 1e-4, any magnitude: σ_min to a few n·ε.

    (Laguerre started at 0, as in the scalar kernel, overshoots λ_min here by up to the split.)
    """
    rng = np.random.default_rng(int(-np.log10(split)))
    one = 8.0 * (1 - split) if where == "below" else 8.0 * (1 + split)
    G = with_singular_values(rng, np.tile([one] + [8.0] * 5, (40, 1)))
    for scale in (1.0, 2.0**-600, 3e-170, 3e170):
        s0, s1 = lanes(scale * G)
        assert_numpy(G, s0 / scale, s1 / scale, c=20.0)
        np.testing.assert_allclose(s0 / scale, min(one, 8.0), rtol=1e-13)
        np.testing.assert_allclose(s1 / scale, max(one, 8.0), rtol=1e-13)


@pytest.mark.parametrize("scale", [1e-200, 1e-150, 1e-61, 1e-55, 1e55, 1e61, 1e150, 1e200])
def test_tiny_and_huge(scale):
    """Magnitudes outside the safe range go to the scalar kernel, mixed lanes included; results scale."""
    rng = np.random.default_rng(5)
    G = rng.standard_normal((13, N, N))
    base0, base1 = lanes(G)
    H = G.copy()
    H[::2] *= scale  # every other lane out of range (or in range, near its edges)
    s0, s1 = lanes(H)
    f = np.where(np.arange(13) % 2 == 0, scale, 1.0)
    assert_close(s0 / f, s1 / f, base0, base1)
    assert_numpy(H, s0, s1)
    r0, r1 = scalar(H)
    assert_close(s0, s1, r0, r1)


@pytest.mark.parametrize("k", [-900, -700, -250, -1, 1, 250, 700, 900])
def test_powers_of_two_scale_exactly(k):
    """σ(2^k·G) = 2^k·σ(G) bitwise, in range or rescaled (Gaussian and near-isotropic matrices)."""
    rng = np.random.default_rng(abs(k))
    G = np.concatenate([rng.standard_normal((11, N, N)),
                        with_singular_values(rng, 1 + 1e-7 * rng.standard_normal((6, N)))])
    s0, s1 = lanes(G)
    t0, t1 = lanes(np.ldexp(G, k))
    np.testing.assert_array_equal(t0, np.ldexp(s0, k))
    np.testing.assert_array_equal(t1, np.ldexp(s1, k))


def test_nonfinite_gives_zero_inf():
    rng = np.random.default_rng(6)
    G = rng.standard_normal((17, N, N))
    G[1, 2, 3] = np.nan
    G[4, 0, 0] = np.inf
    G[9, 5, 5] = -np.inf
    G[16, :, :] = np.nan
    G[12, 3, 1] = 1e308  # finite but overflowing the Gram matrix: not a non-finite matrix
    s0, s1 = lanes(G)
    bad = [1, 4, 9, 16]
    assert np.all(s0[bad] == 0.0) and np.all(s1[bad] == np.inf)
    good = np.setdiff1d(np.arange(17), bad)
    assert_numpy(G[good], s0[good], s1[good])
    r0, r1 = scalar(G)
    np.testing.assert_array_equal(s0[bad], r0[bad])
    np.testing.assert_array_equal(s1[bad], r1[bad])


@given(arrays(np.float64, st.tuples(st.integers(0, 20), st.just(N), st.just(N)),
              elements=st.floats(-1e3, 1e3) | st.sampled_from([0.0, 1.0, -1.0])))
def test_property_against_numpy(G):
    """Arbitrary matrices (many zeros and ±1: singular, repeated values) agree with numpy."""
    s0, s1 = lanes(G)
    if len(G):
        assert_numpy(G, s0, s1, c=20.0)


@given(st.lists(st.sampled_from([0.0, 1e-9, 1e-4, 0.5, 1.0, 2.0]) | st.floats(1e-6, 10.0), min_size=N, max_size=N),
       st.integers(0, 2**32 - 1), st.sampled_from([1e-100, 1e-30, 1.0, 1e30, 1e100]))
def test_property_spectra(spectrum, seed, scale):
    """Prescribed spectra (repeated, zero, ill-conditioned; any magnitude) × random orthogonal factors."""
    G = scale * with_singular_values(np.random.default_rng(seed), np.tile(spectrum, (11, 1)))
    s0, s1 = lanes(G)
    assert_numpy(G, s0, s1, c=20.0)


@given(arrays(np.float64, st.tuples(st.integers(1, 20), st.just(N), st.just(N)),
              elements=st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True)))
@example(np.diag([np.finfo(float).max] * 2 + [0.0] * 4)[None])  # σ_max = the largest float
def test_property_any_floats(G):
    """Any floats: NaN/inf matrices give (0, inf), the others what the scalar kernel gives."""
    s0, s1 = lanes(G)
    r0, r1 = scalar(G)
    bad = ~np.all(np.isfinite(G), axis=(1, 2))
    assert np.all(s0[bad] == 0.0) and np.all(s1[bad] == np.inf)
    # σ_max near or past the largest float: compare at G/8 (exact), where nothing overflows;
    # at G the lane kernel's result is exactly 8 times that (inf past the threshold)
    big = ~bad & (np.maximum(s1, r1) > np.finfo(float).max / 8)
    if np.any(big):
        q0, q1 = lanes(G[big] / 8)
        assert_close(q0, q1, *scalar(G[big] / 8), c=20.0)
        with np.errstate(over="ignore"):
            np.testing.assert_array_equal(s1[big], np.ldexp(q1, 3))
    ok = ~bad & ~big
    assert_close(s0[ok], s1[ok], r0[ok], r1[ok], c=20.0)
