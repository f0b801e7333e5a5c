"""Appendix B sampling counts and workspace grids."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from isocull.errors import StudyError
from isocull.model.workspace import (
    Workspace,
    choose_tip_samples,
    rotational_sample_target,
    solid_angle_count,
    solid_angle_samples,
)


def test_b4_counts_at_45_degrees():
    """(B.4) at θ̄₁ = 45°: K_r = 6, 18, 34, 58 for N = 1…4 (the text prints 8 for N = 2)."""
    assert [solid_angle_count(math.radians(45), N) for N in (1, 2, 3, 4)] == [6, 18, 34, 58]


def test_b3_b4_stewart_sampling():
    """§7: k_r = (17·11·11)^(2/3) ≈ 162 is rounded to K_r = 168 with N = 7 at 30°."""
    k_r = rotational_sample_target([17, 11, 11], 2)
    assert k_r == pytest.approx(161.74, abs=0.01)
    assert choose_tip_samples(k_r, math.radians(30)) == 7
    assert solid_angle_count(math.radians(30), 7) == 168
    assert rotational_sample_target([17, 11, 11], 1) == pytest.approx(12.7, abs=0.1)  # ≈ 13 roll samples


def test_samples_are_uniform_on_the_cone():
    """Samples lie inside the cone, rings are equally spaced in tip, and neighbours are ~Δθ₁ apart."""
    tip = math.radians(30)
    S = solid_angle_samples(tip, 7)
    assert S.shape == (168, 2)
    assert S[:, 0].max() == pytest.approx(tip) and S[0, 0] == 0.0
    assert len(np.unique(np.round(S[:, 0], 12))) == 8
    # unit vectors of the samples; nearest-neighbour distance ≈ Δθ₁ everywhere (uniformity)
    v = np.stack([np.sin(S[:, 0]) * np.cos(S[:, 1]), np.sin(S[:, 0]) * np.sin(S[:, 1]), np.cos(S[:, 0])], 1)
    d = np.arccos(np.clip(v @ v.T, -1, 1)) + np.eye(len(v)) * 10
    nn = d.min(1)
    assert nn.max() / nn.min() < 1.6
    assert np.median(nn) == pytest.approx(tip / 7, rel=0.15)


def test_grid_order_and_fixed_axes():
    """The box grid is a product in pose order, last coordinate fastest; fixed values broadcast."""
    W = Workspace.grid(["x", "y", "t"], {"x": np.array([0.0, 1.0]), "y": np.array([5.0]), "t": np.array([-1.0, 0.0, 1.0])})
    assert W.size == 6
    np.testing.assert_array_equal(W.points[:3, 0], 0.0)
    np.testing.assert_array_equal(W.points[:3, 2], [-1.0, 0.0, 1.0])
    np.testing.assert_array_equal(W.points[:, 1], 5.0)


def test_symmetry_reduction_and_errors():
    """``half`` keeps the values ≥ the centre; bad specs name the field."""
    v = Workspace.axis_values("workspace.axes.x", {"min": -5, "max": 5, "step": 1, "half": True})
    np.testing.assert_array_equal(v, np.arange(0, 6.0))
    with pytest.raises(StudyError, match="workspace.axes.x.step"):
        Workspace.axis_values("workspace.axes.x", {"min": 0, "max": 1, "step": 0})
    with pytest.raises(StudyError, match="workspace.axes.x.min"):
        Workspace.axis_values("workspace.axes.x", {"min": 2, "max": 1, "step": 0.5})


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 300), st.integers(0, 2**31 - 1), st.integers(1, 6))
def test_search_order_is_farthest_first_then_coarse_to_fine(M, seed, levels):
    """Workspace.order: a permutation sorted by −‖z‖² (rounded), ties by coarse-to-fine rank, i.e.
    np.lexsort((rank, −key)), the definition; few distinct distances make many ties."""
    from isocull.model.workspace import coarse_to_fine

    rng = np.random.default_rng(seed)
    pts = rng.integers(0, levels + 1, size=(M, 2)).astype(float)
    ws = Workspace(("x", "y"), np.ascontiguousarray(pts))
    key = np.zeros(M)
    for j in range(2):
        col = pts[:, j]
        lo, hi = col.min(), col.max()
        if hi > lo:
            z = (col - 0.5 * (lo + hi)) / (0.5 * (hi - lo))
            key += z * z
    c2f = coarse_to_fine(M)
    rank = np.empty(M, dtype=np.int64)
    rank[c2f] = np.arange(M)
    assert np.array_equal(ws.order, np.lexsort((rank, -np.round(key, 9))))
    assert ws.order.dtype == np.int64 and ws.order.flags.c_contiguous
