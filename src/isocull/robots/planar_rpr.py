"""3-DOF planar RPR serial arm (Fig 4.9, A.75).

A rotary base joint q1, a prismatic upper arm q2 (its extension, the wrist's distance from
the base) and a rotary wrist q3 carrying a distal link of length l1 to the end point.
Parameters: l1. Pose: (x, y, theta). The Jacobian maps (q̇1, q̇2, q̇3) to (ẋ, ẏ, θ̇):

    J = [[−y, cos q1, −(y − y_w)], [x, sin q1, x − x_w], [1, 0, 1]]   (A.75)

with (x_w, y_w) the wrist. (A.75) is garbled in the text; this is its reading with the
joint positions q0 (base), q1 (wrist) and q2 (end point), and the prismatic column along
the upper arm's direction. The prismatic joint has no travel limit here, so every pose is
reachable; a wrist at the base is singular (q1 undefined) and gives NaN entries.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numba import njit
from numpy.typing import NDArray

from isocull.robots.base import MatrixSpec, RobotBase

__all__ = ["PlanarRPR"]


@njit(cache=True, error_model="numpy")
def _jacobian(p, x, out):
    l1 = p[0]
    th = x[2]
    wx = x[0] - l1 * math.cos(th)
    wy = x[1] - l1 * math.sin(th)
    d = math.sqrt(wx * wx + wy * wy)
    if d == 0.0:
        c1 = math.nan
        s1 = math.nan
    else:
        c1 = wx / d
        s1 = wy / d
    out[0, 0] = -x[1]
    out[0, 1] = c1
    out[0, 2] = -(x[1] - wy)
    out[1, 0] = x[0]
    out[1, 1] = s1
    out[1, 2] = x[0] - wx
    out[2, 0] = 1.0
    out[2, 1] = 0.0
    out[2, 2] = 1.0
    return 0.0


@dataclass(frozen=True)
class PlanarRPR(RobotBase):
    """Planar RPR arm (Fig 4.9): prismatic upper arm, distal link l1."""

    l1: float = 2.0

    name: ClassVar[str] = "planar-rpr"
    pose: ClassVar[tuple[str, ...]] = ("x", "y", "theta")
    matrices: ClassVar[dict[str, MatrixSpec]] = {
        "jacobian": MatrixSpec(3, 3, _jacobian, "(ẋ, ẏ, θ̇) = J (q̇1, q̇2, q̇3) (A.75); (τ1, f2, τ3) = Jᵀ f (4.44)", "serial"),
    }

    @classmethod
    def lines(cls, values: Mapping[str, float], pose: Mapping[str, float]) -> list[NDArray[np.float64]]:
        """The arm of Fig 4.9 at (x, y, theta): one chain base → wrist → end point (every pose is reachable)."""
        x = pose
        w = (x["x"] - values["l1"] * math.cos(x["theta"]), x["y"] - values["l1"] * math.sin(x["theta"]))
        return [np.array([(0.0, 0.0), w, (x["x"], x["y"])])]
