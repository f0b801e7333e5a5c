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

The ``mass`` matrix is the end-point inertia D of (A.53), f = D ẍ, in g when lengths are in
cm. (A.58) writes it as D = Jᵀ Rᵀ diag(D'', D''') R J with R (A.57) the map from actuator
rates to the elbow rates (V, V', W, W' of A.40, A.41, A.55). Because R J stacks, for each
arm, the inverse of that arm's own 2R Jacobian (actuator angle, relative elbow angle), the
same matrix is the sum of the two arms' end-point inertias, D = Σ J_armᵀ⁻¹ D'_arm J_arm⁻¹,
which is how we compute it (no division by the closure determinant of A.40; the tests
check it against the kinetic energy of the moving links from finite differences). D'_arm
is (A.54) with the arm's links (l5, l4 left; l2, l3 right). Links are 2024-T4 tubes
(A.62: ρ = 2.768 g/cm³, E = 2.758·10¹¹ g/(cm s²)) whose mean radius is set so that the
four links in series, as a cantilever, have first natural frequency ω (A.60, A.63),
r_t = ω (l2+l3+l4+l5)² / (3.52 √(E/2ρ)) ≈ 1.27·10⁻⁶ (Σl)² ω, mass per length
m = 2πρ r_t t (A.64) and centroidal inertia I_L = m l r_t²/2 (A.59). The thesis does not
state the wall thickness ``t`` (cm); it scales D linearly, so it moves no optimum, only the
index values. (A.59) leaves out a rod's own m l³/12 about its centre; ``rod`` = 1 adds it.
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
from isocull.robots.planar_elbow import add_congruence_inv_2x2

__all__ = ["FiveBar", "annulus_gap", "arm_angle_gradient", "five_bar_point", "tube_sizing"]

RHO_2024_T4 = 2.768  # g/cm³ (A.62)
E_2024_T4 = 2.758e11  # g/(cm s²) (A.62)
_RADIUS_PER_OMEGA_L2 = 1.0 / (3.52 * math.sqrt(E_2024_T4 / (2.0 * RHO_2024_T4)))  # (A.60)–(A.63): 1.27e-6


@njit(cache=True, error_model="numpy")
def tube_sizing(total_length, omega, t):
    """(mean tube radius r_t in cm, mass per unit length m in g/cm) from (A.63), (A.64)."""
    rt = _RADIUS_PER_OMEGA_L2 * total_length * total_length * omega
    return rt, 2.0 * math.pi * RHO_2024_T4 * rt * t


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
def annulus_gap(a, c, d):
    """Distance of a point at distance d from an arm's base to the arm's reachable annulus
    [|a − c|, a + c] (proximal a, distal c); 0 inside it."""
    if d > a + c:
        return d - (a + c)
    if d < abs(a - c):
        return abs(a - c) - d
    return 0.0


@njit(cache=True, error_model="numpy", inline="always")
def arm_angle_gradient(bx, a, c, px, py, sigma):
    """One arm at its pivot bx: (gap outside its annulus, actuator angle, ∂φ/∂x_plane, ∂φ/∂y_plane).

    φ = atan2(py, px − bx) + σ acos((a² − c² + d²)/(2ad)) (A.18, A.19; proximal a, distal c);
    its gradient is a row of (A.52).
    """
    dx = px - bx
    dy = py
    d2 = dx * dx + dy * dy
    d = math.sqrt(d2)
    gap = annulus_gap(a, c, d)
    if gap > 0.0:
        return gap, 0.0, 0.0, 0.0
    num = a * a - c * c + d2
    u = min(1.0, max(-1.0, num / (2.0 * a * d)))
    phi = math.atan2(dy, dx) + sigma * math.acos(u)
    root = 4.0 * a * a * d2 - num * num
    if root < 0.0:
        root = 0.0
    k = -sigma * (d2 - a * a + c * c) / (d2 * math.sqrt(root)) if root > 0.0 else math.inf
    return 0.0, phi, -dy / d2 + k * dx, dx / d2 + k * dy


@njit(cache=True, error_model="numpy")
def _arm_row(bx, a, c, px, py, sigma, out, row):
    """Fill out[row] with ∂φ/∂(x, y) of one arm; return the distance outside its annulus (0 inside)."""
    dx = px - bx
    dy = py
    d2 = dx * dx + dy * dy
    d = math.sqrt(d2)
    gap = annulus_gap(a, c, d)
    if gap > 0.0:
        return gap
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


@njit(cache=True, error_model="numpy")
def _add_arm_mass(bx, a, c, px, py, sigma, m, rt, rod, out):
    """out += J_arm⁻ᵀ D' J_arm⁻¹ for one arm; return its distance outside the annulus (0 inside).

    Algebraic (one square root, no trigonometry): the elbow e = b + h₁ û + σ h₂ n̂ is the
    circle intersection of the branch σ (the φ of :func:`_arm_row`), J_arm maps (φ̇, θ̇) with
    θ the relative elbow angle to ṗ, and a c cos θ = (e − b)·(p − e). D' is (A.54) with
    I = m l (r_t²/2 + rod l²/12) (A.59).
    """
    dx = px - bx
    dy = py
    d2 = dx * dx + dy * dy
    d = math.sqrt(d2)
    gap = annulus_gap(a, c, d)
    if gap > 0.0:
        return gap
    h1 = (a * a - c * c + d2) / (2.0 * d)
    h2 = math.sqrt(max(a * a - h1 * h1, 0.0))
    ux = dx / d
    uy = dy / d
    ax = h1 * ux - sigma * h2 * uy  # e − b
    ay = h1 * uy + sigma * h2 * ux
    cx = dx - ax  # p − e
    cy = dy - ay
    dot = ax * cx + ay * cy  # a c cos θ
    ia = m * a * (0.5 * rt * rt + rod * a * a / 12.0)
    ic = m * c * (0.5 * rt * rt + rod * c * c / 12.0)
    c3 = c * c * c
    M00 = m * ((a * a * a + c3) / 4.0 + a * a * c + c * dot) + ia + ic
    M01 = m * (c3 / 4.0 + c * dot / 2.0) + ic
    M11 = m * c3 / 4.0 + ic
    add_congruence_inv_2x2(-dy, -cy, dx, cx, M00, M01, M11, out)
    return 0.0


@njit(cache=True, error_model="numpy")
def _mass(p, x, out):
    l1, l2, l3, l4, l5 = p[0], p[1], p[2], p[3], p[4]
    px, py = five_bar_point(p, x)
    rt, m = tube_sizing(l2 + l3 + l4 + l5, p[11], p[12])
    out[0, 0] = 0.0
    out[0, 1] = 0.0
    out[1, 0] = 0.0
    out[1, 1] = 0.0
    dl = _add_arm_mass(-l1, l5, l4, px, py, p[9], m, rt, p[13], out)  # left arm, D'' of (A.58)
    dr = _add_arm_mass(l1, l2, l3, px, py, p[10], m, rt, p[13], out)  # right arm, the last block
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
    omega: float = 200.0 * math.pi
    t: float = 0.1
    rod: float = 0.0

    name: ClassVar[str] = "five-bar"
    pose: ClassVar[tuple[str, ...]] = ("u", "v")
    matrices: ClassVar[dict[str, MatrixSpec]] = {
        "jacobian": MatrixSpec(2, 2, _jacobian, "(q̇2, q̇3) = J (ẋ3, ẏ3) (A.42), (A.52)", "parallel"),
        "mass": MatrixSpec(2, 2, _mass, "f = D ẍ, end-point inertia in g (A.53)–(A.64)", "mass"),
    }

    @classmethod
    def lines(cls, values: Mapping[str, float], pose: Mapping[str, float]) -> list[NDArray[np.float64]]:
        """The linkage of Fig 5.6 at (u, v): the base (−l1, 0)–(l1, 0), then the left arm (l5, l4) and the right
        arm (l2, l3), each actuator → elbow → end point (A.18, A.19); [] if an arm cannot reach the end point."""
        v = values
        px, py = five_bar_point(np.array([v[n] for n in cls.parameters]), np.array([pose["u"], pose["v"]]))
        out = [np.array([(-v["l1"], 0.0), (v["l1"], 0.0)])]
        for bx, a, c, sg in ((-v["l1"], v["l5"], v["l4"], v["left"]), (v["l1"], v["l2"], v["l3"], v["right"])):
            gap, phi, _, _ = arm_angle_gradient(bx, a, c, px, py, sg)
            if gap > 0:
                return []
            out.append(np.array([(bx, 0.0), (bx + a * math.cos(phi), a * math.sin(phi)), (px, py)]))
        return out
