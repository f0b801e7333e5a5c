"""2-DOF planar five-bar linkage with a placed square workspace (Fig 5.6, A.42–A.52).

Parameters: l1 (half the distance between the two actuators, at (±l1, 0)), l2, l3 (right
arm: proximal and distal links, actuator q3 at (+l1, 0)), l4, l5 (left arm: distal and
proximal, actuator q2 at (−l1, 0)), the workspace placement r, w, gamma, eta and the
posture signs ``left``, ``right`` (±1: the branch of each arm's elbow).

Workspace placement (Fig 5.6 is missing; our reading): a square of side w whose centre lies
at distance r from the midpoint of the actuators in direction γ, rotated by η about its
centre. A pose (u, v) ∈ [−½, ½]² is the end point c + R(η) (u w, v w), c = r (cos γ, sin γ),
so one pose grid serves every placement; r < 0 puts the square below the actuator line.

The kernel returns the inverse Jacobian of (A.42), (q̇2, q̇3) = J (ẋ3, ẏ3), the derivative of
each actuator angle φ = atan2(p − b) + σ acos((a² − c² + d²)/(2ad)) (proximal a, distal c,
d = |p − b|, σ the branch); with σ = (+1, −1) this is (A.46)–(A.52).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from numba import njit

from isocull.robots.base import MatrixSpec, RobotBase

__all__ = ["FiveBar", "five_bar_point"]


@njit(cache=True, error_model="numpy")
def five_bar_point(p, x):
    """End point (x3, y3) of pose (u, v) under the placement r, w, γ, η of p."""
    r, w, g, e = p[5], p[6], p[7], p[8]
    cx = r * math.cos(g)
    cy = r * math.sin(g)
    u = x[0] * w
    v = x[1] * w
    ce = math.cos(e)
    se = math.sin(e)
    return cx + ce * u - se * v, cy + se * u + ce * v


@njit(cache=True, error_model="numpy")
def _arm_row(bx, a, c, px, py, sigma, out, row):
    """Fill out[row] with ∂φ/∂(x, y) of one arm; return the distance outside its annulus (0 inside)."""
    dx = px - bx
    dy = py
    d2 = dx * dx + dy * dy
    d = math.sqrt(d2)
    if d > a + c:
        return d - (a + c)
    if d < abs(a - c):
        return abs(a - c) - d
    num = a * a - c * c + d2
    root = 4.0 * a * a * d2 - num * num  # (2ad)² (1 − u²)
    if root < 0.0:
        root = 0.0
    # ∂atan2/∂p = (−dy, dx)/d²; ∂acos(u)/∂p = −(d² − a² + c²)/(d² √root) · (dx, dy)
    k = -sigma * (d2 - a * a + c * c) / (d2 * math.sqrt(root)) if root > 0.0 else math.inf
    out[row, 0] = -dy / d2 + k * dx
    out[row, 1] = dx / d2 + k * dy
    return 0.0


@njit(cache=True, error_model="numpy")
def _jacobian(p, x, out):
    l1, l2, l3, l4, l5 = p[0], p[1], p[2], p[3], p[4]
    px, py = five_bar_point(p, x)
    dl = _arm_row(-l1, l5, l4, px, py, p[9], out, 0)
    dr = _arm_row(l1, l2, l3, px, py, p[10], out, 1)
    return max(dl, dr)


@dataclass(frozen=True)
class FiveBar(RobotBase):
    """Five-bar linkage (Fig 5.6); lengths in cm, angles in radians."""

    l1: float = 1.5
    l2: float = 7.5
    l3: float = 9.5
    l4: float = 9.5
    l5: float = 7.5
    r: float = 10.0
    w: float = 10.0
    gamma: float = math.pi / 2
    eta: float = 0.0
    left: float = 1.0
    right: float = -1.0

    name: ClassVar[str] = "five-bar"
    parameters: ClassVar[tuple[str, ...]] = ("l1", "l2", "l3", "l4", "l5", "r", "w", "gamma", "eta", "left", "right")
    defaults: ClassVar[dict[str, float]] = {"l1": 1.5, "l2": 7.5, "l3": 9.5, "l4": 9.5, "l5": 7.5, "r": 10.0, "w": 10.0,
                                            "gamma": math.pi / 2, "eta": 0.0, "left": 1.0, "right": -1.0}
    pose: ClassVar[tuple[str, ...]] = ("u", "v")
    matrices: ClassVar[dict[str, MatrixSpec]] = {
        "jacobian": MatrixSpec(2, 2, _jacobian, "(q̇2, q̇3) = J (ẋ3, ẏ3) (A.42), (A.52)", "parallel"),
    }
