"""3-DOF five-bar linkage: a planar five-bar whose plane turns about the actuator line (Figs A.1–A.3, A.1–A.41).

The building block of the Inoue platform and the Twin-Pantograph. Actuators q2 (left,
at (−l1, 0, 0), proximal link l5, distal l4) and q3 (right, at (+l1, 0, 0), links l2, l3)
drive a planar five-bar exactly as :mod:`isocull.robots.five_bar`; actuator q1 turns the
plane of the linkage about the x axis (the line through both actuators, A.1, A.2). With
ρ = √(y² + z²) the in-plane end point is (x, ρ), and

    Q3 = (x, ρ cos q1, ρ sin q1)                                  (A.7)
    q1 = atan2(z, y)                      (A.20), (A.21): the angle of (y, z) from j
    q2, q3 = the planar actuator angles at (x, ρ)                  (A.13)–(A.19)

(A.18), (A.19) are the branches (left, right) = (+1, −1), the elbow-out posture of §5.3;
other branches are parameters as in the planar model. ρ ≥ 0 is the in-plane height: the
linkage works in its upper half-plane and q1 carries the side.

Matrices:

* ``jacobian`` — q̇ = J ẋ, the parallel-robot Jacobian (as A.42 for the planar linkage),
  from the derivative of the inverse kinematics; singular at ρ = 0 (q1 undefined) and
  where an arm is stretched or folded (the planar five-bar's own singularities).
* ``inverse_jacobian`` — ẋ = J⁻¹ q̇ computed the thesis's way (A.22)–(A.41): the serial
  pseudo-manipulator's Jacobian J'' (A.25) times the rate map T (A.27) of the pseudo joints
  θ1 = q1, θ2 = q3 and θ3 = V q̇2 + V' q̇3 (A.39)–(A.41). It is infinite where V = 0 (A.28).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numba import njit

from isocull.robots.base import MatrixSpec, RobotBase
from isocull.robots.five_bar import _arm_row, annulus_gap

__all__ = ["FiveBar3", "assembly_of", "direct_kinematics_3dof", "inverse_kinematics_3dof"]


@njit(cache=True, error_model="numpy")
def _arm_angle(bx, a, c, px, py, sigma):
    """(distance outside the annulus, actuator angle φ) of one planar arm (σ: branch)."""
    dx = px - bx
    d = math.sqrt(dx * dx + py * py)
    gap = annulus_gap(a, c, d)
    if gap > 0.0:
        return gap, 0.0
    u = min(1.0, max(-1.0, (a * a - c * c + d * d) / (2.0 * a * d)))
    return 0.0, math.atan2(py, dx) + sigma * math.acos(u)


@njit(cache=True, error_model="numpy")
def _ik(p, x, y, z):
    """(dist, q1, q2, q3, ρ) at end point (x, y, z)."""
    l1, l2, l3, l4, l5 = p[0], p[1], p[2], p[3], p[4]
    rho = math.sqrt(y * y + z * z)
    q1 = math.atan2(z, y)
    dl, q2 = _arm_angle(-l1, l5, l4, x, rho, p[5])
    dr, q3 = _arm_angle(l1, l2, l3, x, rho, p[6])
    return max(dl, dr), q1, q2, q3, rho


@njit(cache=True, error_model="numpy")
def _jacobian(p, x, out):
    dist, q1, q2, q3, rho = _ik(p, x[0], x[1], x[2])
    if dist > 0.0:
        return dist
    if rho == 0.0:
        for i in range(3):
            for j in range(3):
                out[i, j] = math.inf
        return 0.0
    y, z = x[1], x[2]
    # rows 1, 2: the planar ∂(q2, q3)/∂(x, ρ) (A.52), then ∂ρ/∂(y, z) = (y, z)/ρ
    _arm_row(-p[0], p[4], p[3], x[0], rho, p[5], out, 1)
    _arm_row(p[0], p[1], p[2], x[0], rho, p[6], out, 2)
    for k in (1, 2):
        out[k, 2] = out[k, 1] * (z / rho)
        out[k, 1] = out[k, 1] * (y / rho)
    out[0, 0] = 0.0
    out[0, 1] = -z / (rho * rho)
    out[0, 2] = y / (rho * rho)
    return 0.0


@njit(cache=True, error_model="numpy")
def _cross_k(ax, ay, bx, by):
    """k · (a × b) for vectors in the ij plane."""
    return ax * by - ay * bx


@njit(cache=True, error_model="numpy")
def _cross3(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True, error_model="numpy")
def _inverse_jacobian(p, x, out):
    """ẋ = J'' T q̇ (A.24): J'' of (A.25), T of (A.27) with V, V' of (A.40), (A.41)."""
    l1, l2, l5 = p[0], p[1], p[4]
    dist, q1, q2, q3, rho = _ik(p, x[0], x[1], x[2])
    if dist > 0.0:
        return dist
    # in-plane points of the pseudo-manipulator (A.29)–(A.33), base q_b at the origin
    q1x, q1y = l1, 0.0  # right actuator
    q2x, q2y = l1 + l2 * math.cos(q3), l2 * math.sin(q3)  # right elbow
    q3x, q3y = x[0], rho  # end point
    q5x, q5y = -l1, 0.0  # left actuator
    q4x, q4y = q5x + l5 * math.cos(q2), l5 * math.sin(q2)  # left elbow
    den = _cross_k(q4x - q2x, q4y - q2y, q4x - q3x, q4y - q3y)
    if den == 0.0:
        for i in range(3):
            for j in range(3):
                out[i, j] = math.inf
        return 0.0
    V = _cross_k(q4x - q3x, q4y - q3y, q5x - q4x, q5y - q4y) / den  # (A.40)
    Vp = 2.0 * l1 * (q4y - q3y) / den - V  # (A.41), j · (q'4 − q'3)
    # J'' (A.25): columns k0 × (q3 − q0), k1 × (q3 − q0), k1 × (q3 − q2) in 3-D, where k0 = i (the q1 axis,
    # through the base), k1 = the plane's normal after turning by q1, q0 the right actuator, q2 its elbow
    c, s = math.cos(q1), math.sin(q1)
    # a point (px, py) of the plane is (px, py c, py s) in space; the plane's normal is (0, −s, c)
    ex, ey, ez = q3x, q3y * c, q3y * s  # end point
    # k0 × (Q3 − Q0) with k0 = (1, 0, 0): (0, −(ez − 0), ey − 0)
    j0 = (0.0, -ez, ey)
    n = (0.0, -s, c)
    j1 = _cross3(n, (ex - q1x, ey - q1y * c, ez - q1y * s))
    j2 = _cross3(n, (ex - q2x, ey - q2y * c, ez - q2y * s))
    # T (A.27): θ̇1 = q̇1, θ̇2 = q̇3, θ̇3 = V q̇2 + V' q̇3; ẋ = J'' T q̇
    for i in range(3):
        out[i, 0] = j0[i]
        out[i, 1] = j2[i] * V
        out[i, 2] = j1[i] + j2[i] * Vp
    return 0.0


def inverse_kinematics_3dof(robot: "FiveBar3", point) -> tuple[float, np.ndarray]:
    """(distance outside the workspace, (q1, q2, q3)) at an end point (A.13)–(A.21)."""
    x, y, z = (float(v) for v in point)
    dist, q1, q2, q3, _ = _ik(robot.vector(), x, y, z)
    return float(dist), np.array([q1, q2, q3])


def direct_kinematics_3dof(robot: "FiveBar3", q, assembly: float = 1.0) -> np.ndarray:
    """End point Q3 from the actuator angles (A.1)–(A.12).

    The elbows are fixed by q2, q3 (A.9), (A.10); the end point is an intersection of the
    circles of radius l4 and l3 about them (the γ3, γ4 construction of A.8–A.12), then
    turned about x by q1 (A.1, A.2, A.7). Two assemblies exist: ``assembly`` = +1 puts the
    end point on the left of the line from the left elbow to the right elbow (above the
    elbows in the usual elbow-out pose), −1 on its right. Raises ValueError when the
    distal links cannot meet.
    """
    l1, l2, l3, l4, l5 = robot.l1, robot.l2, robot.l3, robot.l4, robot.l5
    q1, q2, q3 = (float(v) for v in q)
    el = np.array([-l1 + l5 * math.cos(q2), l5 * math.sin(q2)])
    er = np.array([l1 + l2 * math.cos(q3), l2 * math.sin(q3)])
    dv = er - el
    d = float(np.hypot(*dv))
    if d > l3 + l4 or d < abs(l3 - l4) or d == 0.0:
        raise ValueError(f"q = {tuple(q)!r}: the distal links l4 = {l4}, l3 = {l3} cannot meet (elbows {d:.4g} apart)")
    a = (l4 * l4 - l3 * l3 + d * d) / (2 * d)
    h = math.sqrt(max(l4 * l4 - a * a, 0.0))
    pt = el + a * dv / d + math.copysign(1.0, assembly) * h * np.array([-dv[1], dv[0]]) / d
    return np.array([pt[0], pt[1] * math.cos(q1), pt[1] * math.sin(q1)])


def assembly_of(robot: "FiveBar3", point) -> float:
    """The assembly (±1, as in :func:`direct_kinematics_3dof`) of the linkage at an end point."""
    _, (q1, q2, q3) = inverse_kinematics_3dof(robot, point)
    el = np.array([-robot.l1 + robot.l5 * math.cos(q2), robot.l5 * math.sin(q2)])
    er = np.array([robot.l1 + robot.l2 * math.cos(q3), robot.l2 * math.sin(q3)])
    x, y, z = (float(v) for v in point)
    p = np.array([x, math.hypot(y, z)])
    dv, w = er - el, p - el
    return 1.0 if dv[0] * w[1] - dv[1] * w[0] >= 0 else -1.0


@dataclass(frozen=True)
class FiveBar3(RobotBase):
    """3-DOF five-bar (Fig A.1); lengths in cm, angles in radians."""

    l1: float = 1.6
    l2: float = 7.6
    l3: float = 9.8
    l4: float = 9.8
    l5: float = 7.6
    left: float = 1.0
    right: float = -1.0

    name: ClassVar[str] = "five-bar-3dof"
    pose: ClassVar[tuple[str, ...]] = ("x", "y", "z")
    matrices: ClassVar[dict[str, MatrixSpec]] = {
        "jacobian": MatrixSpec(3, 3, _jacobian, "(q̇1, q̇2, q̇3) = J ẋ, from the IK (A.13)–(A.21)", "parallel"),
        "inverse_jacobian": MatrixSpec(3, 3, _inverse_jacobian, "ẋ = J⁻¹ q̇ = J'' T q̇ (A.22)–(A.41)", "serial"),
    }
