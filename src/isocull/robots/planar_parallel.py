"""3-DOF planar parallel manipulator (Fig 4.2, A.65–A.66): three prismatic legs (3-RPR).

Parameters: l1, l2, l3 (platform joint radii), l4 (base joint radius), theta0 (platform
offset angle, in degrees as the thesis gives it). Joints are 120° apart on base and platform. Leg i runs from base
joint B_i = l4 (cos φ_i, sin φ_i) to platform joint P + R(θ) o_i with
o_i = l_i (cos(φ_i + θ0), sin(φ_i + θ0)), φ_i = 90°, 210°, 330°: joint 1 sits on the j axis,
so mirroring the robot about that axis swaps legs 2 and 3 and negates θ0 (the symmetry
§4.3 shows for α = ±30°). Pose: (x, y, theta) of the platform centre.

Leg lengths (A.65): q_i = ‖P − B_i + R o_i‖. The inverse Jacobian (A.66), q̇ = J (ẋ, ẏ, θ̇):

    row i = [e_iᵀ, (R o_i) × e_i],  e_i = (P − B_i + R o_i)/q_i

((A.66) writes the last entry with the opposite sign, which changes no singular value).
f = Jᵀ τ (4.26); normalize with the parallel convention (4.7). Legs have no travel limit,
so every pose is reachable; a zero-length leg is singular (NaN entries).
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

__all__ = ["PlanarParallel"]

@njit(cache=True, error_model="numpy")
def _jacobian(p, x, out):
    l4 = p[3]
    th0 = math.radians(p[4])
    c = math.cos(x[2])
    s = math.sin(x[2])
    for i in range(3):
        phi = math.pi / 2 + i * (2.0 * math.pi / 3.0)
        li = p[i]
        ox = li * math.cos(phi + th0)
        oy = li * math.sin(phi + th0)
        rx = c * ox - s * oy
        ry = s * ox + c * oy
        lx = x[0] - l4 * math.cos(phi) + rx
        ly = x[1] - l4 * math.sin(phi) + ry
        q = math.sqrt(lx * lx + ly * ly)
        ex = lx / q
        ey = ly / q
        out[i, 0] = ex
        out[i, 1] = ey
        out[i, 2] = rx * ey - ry * ex
    return 0.0


@dataclass(frozen=True)
class PlanarParallel(RobotBase):
    """3-RPR planar parallel manipulator (Fig 4.2); lengths in cm, θ0 in degrees, pose θ in radians."""

    l1: float = 5.0
    l2: float = 5.0
    l3: float = 5.0
    l4: float = 20.0
    theta0: float = 90.0

    name: ClassVar[str] = "planar-parallel"
    pose: ClassVar[tuple[str, ...]] = ("x", "y", "theta")
    matrices: ClassVar[dict[str, MatrixSpec]] = {
        "jacobian": MatrixSpec(3, 3, _jacobian, "q̇ = J (ẋ, ẏ, θ̇) (A.66); f = Jᵀ τ (4.26)", "parallel"),
    }

    @classmethod
    def lines(cls, values: Mapping[str, float], pose: Mapping[str, float]) -> list[NDArray[np.float64]]:
        """The 3-RPR of Fig 4.2 at (x, y, theta): legs B_i → P + R(θ) o_i (A.65), then the closed platform."""
        v, x = values, pose
        c, s, th0 = math.cos(x["theta"]), math.sin(x["theta"]), math.radians(v["theta0"])
        legs, plat = [], []
        for i in range(3):
            phi = math.pi / 2 + i * 2 * math.pi / 3
            ox, oy = v[f"l{i + 1}"] * math.cos(phi + th0), v[f"l{i + 1}"] * math.sin(phi + th0)
            plat.append((x["x"] + c * ox - s * oy, x["y"] + s * ox + c * oy))
            legs.append(np.array([(v["l4"] * math.cos(phi), v["l4"] * math.sin(phi)), plat[-1]]))
        return [*legs, np.array([*plat, plat[0]])]
