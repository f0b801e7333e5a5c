"""3-DOF planar RRR serial arm (Fig 4.5, A.74).

Parameters: l1, l2, l3 (link lengths; any may be 0) and ``elbow`` (±1, the IK branch of
the first two links). Pose: (x, y, theta), the end point and the end-effector angle.
The Jacobian maps joint rates to (ẋ, ẏ, θ̇), v = J q̇; (A.74) writes it with the joint
positions q0…q3:

    J = [[−(y − y_k)]_k, [(x − x_k)]_k, [1, 1, 1]],  k = 0, 1, 2 (joint k's position)

and τ = Jᵀ (f_i, f_j, τ_k) (4.37), normalized by the serial convention (4.25).
Unreachable poses: the wrist (x − l3 cos θ, y − l3 sin θ) lies outside the annulus
|l1 − l2| ≤ r ≤ l1 + l2; the returned distance is the wrist's distance to that annulus.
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
from isocull.robots.planar_elbow import ik_2r

__all__ = ["PlanarRRR", "ik_rrr"]


@njit(cache=True, error_model="numpy")
def ik_rrr(l1, l2, l3, x, y, th, elbow):
    """(dist, q1, q2, q3); dist > 0 if the pose is unreachable."""
    wx = x - l3 * math.cos(th)
    wy = y - l3 * math.sin(th)
    if l1 * l2 == 0.0:
        r = math.sqrt(wx * wx + wy * wy)
        d = abs(r - (l1 + l2))
        if d > 1e-12 * max(1.0, l1 + l2):
            return d, 0.0, 0.0, 0.0
        q1 = math.atan2(wy, wx)
        return 0.0, q1, 0.0, th - q1
    dist, q1, q2 = ik_2r(l1, l2, wx, wy, elbow)
    if dist > 0.0:
        return dist, 0.0, 0.0, 0.0
    return 0.0, q1, q2, th - q1 - q2


@njit(cache=True, error_model="numpy")
def _jacobian(p, x, out):
    l1, l2, l3 = p[0], p[1], p[2]
    dist, q1, q2, q3 = ik_rrr(l1, l2, l3, x[0], x[1], x[2], p[3])
    if dist > 0.0:
        return dist
    a1 = q1
    a2 = q1 + q2
    a3 = q1 + q2 + q3
    # joint positions q0 = 0, q1, q2 and the end point
    x1 = l1 * math.cos(a1)
    y1 = l1 * math.sin(a1)
    x2 = x1 + l2 * math.cos(a2)
    y2 = y1 + l2 * math.sin(a2)
    xe = x2 + l3 * math.cos(a3)
    ye = y2 + l3 * math.sin(a3)
    out[0, 0] = -ye
    out[0, 1] = -(ye - y1)
    out[0, 2] = -(ye - y2)
    out[1, 0] = xe
    out[1, 1] = xe - x1
    out[1, 2] = xe - x2
    out[2, 0] = 1.0
    out[2, 1] = 1.0
    out[2, 2] = 1.0
    return 0.0


@dataclass(frozen=True)
class PlanarRRR(RobotBase):
    """Planar RRR arm (Fig 4.5)."""

    l1: float = 6.0
    l2: float = 6.0
    l3: float = 2.0
    elbow: float = 1.0

    name: ClassVar[str] = "planar-rrr"
    pose: ClassVar[tuple[str, ...]] = ("x", "y", "theta")
    matrices: ClassVar[dict[str, MatrixSpec]] = {
        "jacobian": MatrixSpec(3, 3, _jacobian, "(ẋ, ẏ, θ̇) = J q̇ (A.74); τ = Jᵀ f (4.37)", "serial"),
    }

    @classmethod
    def lines(cls, values: Mapping[str, float], pose: Mapping[str, float]) -> list[NDArray[np.float64]]:
        """The arm of Fig 4.5 at (x, y, theta): one chain base → q1 → q2 → end point (ik_rrr); [] if unreachable."""
        v, x = values, pose
        d, q1, q2, _ = ik_rrr(v["l1"], v["l2"], v["l3"], x["x"], x["y"], x["theta"], v["elbow"])
        e = np.array([v["l1"] * math.cos(q1), v["l1"] * math.sin(q1)])
        w = e + v["l2"] * np.array([math.cos(q1 + q2), math.sin(q1 + q2)])
        return [] if d > 0 else [np.array([(0.0, 0.0), e, w, (x["x"], x["y"])])]
