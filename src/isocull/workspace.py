"""Discrete workspaces W: box grids and uniformly sampled orientation sets (Appendix B).

A workspace is an ``(M, k)`` array of poses whose columns are the robot's pose
coordinates. It is the product, in the order given, of

* box axes: ``min/max/step`` ranges, explicit values, or one fixed value;
* optionally one solid-angle set of (tip, sweep) pairs sampled uniformly as in (B.2),
  whose size is (B.4); a roll axis is just another box axis.

M is small next to the design count (≲10⁷), so poses are materialized.

Symmetry reduction: an axis marked ``half`` keeps only its values ≥ its centre, for
a robot and workspace that are mirror-symmetric about that axis (§5.3 uses x ≥ 0).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from isocull.designspace import grid_values
from isocull.errors import StudyError

__all__ = [
    "Workspace",
    "choose_tip_samples",
    "rotational_sample_target",
    "solid_angle_count",
    "solid_angle_samples",
]


def solid_angle_count(tip_max: float, N: int) -> int:
    """K_r of (B.4): 1 + Σₙ floor(2πN/θ̄₁ · sin(nθ̄₁/N)), n = 1…N.

    Evaluated in IEEE double exactly as printed; this reproduces the thesis's
    K_r = 6, 18, 34, 58 for N = 1…4 at θ̄₁ = 45° (the text prints "8" for N = 2; the
    formula gives 18) and K_r = 168 for N = 7 at 30°.
    """
    if N < 0:
        raise StudyError("workspace.solid_angle.N", N, "must be ≥ 0")
    if not (0 < tip_max <= math.pi):
        raise StudyError("workspace.solid_angle.tip_max_deg", math.degrees(tip_max), "must be in (0, 180]")
    return 1 + sum(math.floor(2 * math.pi * N / tip_max * math.sin(n * tip_max / N)) for n in range(1, N + 1))


def solid_angle_samples(tip_max: float, N: int) -> NDArray[np.float64]:
    """(tip θ₁, sweep θ₂) pairs, shape (K_r, 2), uniform over the cone of half-angle θ̄₁.

    θ₁ = n·Δθ₁ with Δθ₁ = θ̄₁/N, n = 0…N; ring n carries floor(2π/Δθ₂,ₙ) sweeps equally
    spaced, Δθ₂,ₙ = Δθ₁ / sin(nΔθ₁) (B.2). n = 0 is the single axis-aligned sample.
    """
    K = solid_angle_count(tip_max, N)
    out = np.zeros((K, 2))
    row = 1
    for n in range(1, N + 1):
        count = math.floor(2 * math.pi * N / tip_max * math.sin(n * tip_max / N))
        tip = n * tip_max / N
        out[row : row + count, 0] = tip
        out[row : row + count, 1] = 2 * math.pi * np.arange(count) / max(count, 1)
        row += count
    return out


def rotational_sample_target(translational_counts: Sequence[int], d_r: int) -> float:
    """k_r of (B.3): (k_i k_j k_k)^(d_r/d_t), equal geometric means for position and angle."""
    d_t = len(translational_counts)
    if d_t == 0:
        raise StudyError("workspace", list(translational_counts), "needs translational axes for (B.3)")
    return float(np.prod(translational_counts, dtype=float) ** (d_r / d_t))


def choose_tip_samples(k_r: float, tip_max: float, N_max: int = 200) -> int:
    """The N whose K_r (B.4) is closest to k_r (B.3); ties go to the larger N."""
    best, best_err = 1, math.inf
    for N in range(1, N_max + 1):
        err = abs(solid_angle_count(tip_max, N) - k_r)
        if err <= best_err:
            best, best_err = N, err
    return best


@dataclass(frozen=True)
class Workspace:
    """A discrete set of poses.

    Attributes:
        names: the pose coordinate names (columns of ``points``).
        points: shape (M, k), float64, C-contiguous.
    """

    names: tuple[str, ...]
    points: NDArray[np.float64]

    def __post_init__(self) -> None:
        if self.points.ndim != 2 or self.points.shape[1] != len(self.names):
            raise StudyError("workspace", self.points.shape, f"expected (M, {len(self.names)}) poses")
        if self.points.shape[0] == 0:
            raise StudyError("workspace", 0, "the workspace is empty")
        if not np.all(np.isfinite(self.points)):
            raise StudyError("workspace", "non-finite", "pose coordinates must be finite")

    @property
    def size(self) -> int:
        return int(self.points.shape[0])

    @classmethod
    def grid(
        cls,
        names: Sequence[str],
        axes: dict[str, NDArray[np.float64]],
        solid_angle: tuple[str, str, NDArray[np.float64]] | None = None,
    ) -> "Workspace":
        """Product of per-coordinate value arrays, in ``names`` order; last varies fastest.

        Args:
            names: every pose coordinate of the robot, in its order.
            axes: coordinate → values, for every coordinate not in the solid angle.
            solid_angle: (tip name, sweep name, (K, 2) samples) replacing those two axes.
        """
        factors: list[tuple[list[int], NDArray[np.float64]]] = []
        placed: set[str] = set()
        for n in names:
            if n in placed:
                continue
            if solid_angle is not None and n in solid_angle[:2]:
                cols = [names.index(solid_angle[0]), names.index(solid_angle[1])]
                factors.append((cols, solid_angle[2]))
                placed.update(solid_angle[:2])
                continue
            if n not in axes:
                raise StudyError(f"workspace.axes.{n}", None, "every pose coordinate needs values or a fixed value")
            factors.append(([names.index(n)], np.asarray(axes[n], dtype=np.float64).reshape(-1, 1)))
            placed.add(n)
        M = int(np.prod([f[1].shape[0] for f in factors]))
        if M > 5 * 10**7:
            raise StudyError("workspace", M, "more than 5·10⁷ poses")
        pts = np.empty((M, len(names)))
        rep = M
        tile = 1
        for cols, vals in factors:
            rep //= vals.shape[0]
            block = np.repeat(vals, rep, axis=0)
            pts[:, cols] = np.tile(block, (tile, 1))
            tile *= vals.shape[0]
        return cls(tuple(names), np.ascontiguousarray(pts))

    @staticmethod
    def axis_values(field: str, spec: dict) -> NDArray[np.float64]:
        """Values of one box axis from ``{value}``, ``{values}`` or ``{min, max, step[, half]}``."""
        if "value" in spec:
            v = float(spec["value"])
            if not math.isfinite(v):
                raise StudyError(f"{field}.value", v, "must be finite")
            return np.array([v])
        if "values" in spec:
            v = np.asarray(spec["values"], dtype=np.float64)
            if v.ndim != 1 or v.size == 0 or not np.all(np.isfinite(v)):
                raise StudyError(f"{field}.values", spec["values"], "expected a non-empty list of finite numbers")
            vals = v
        else:
            vals = grid_values(field, float(spec["min"]), float(spec["max"]), float(spec["step"]))
        if spec.get("half"):
            centre = 0.5 * (vals.min() + vals.max())
            vals = vals[vals >= centre - 1e-12 * max(1.0, abs(centre))]
        return vals
