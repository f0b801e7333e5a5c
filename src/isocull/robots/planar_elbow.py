"""Planar elbow (2R) manipulator of Fig 3.1 / 5.1, with the (5.23) forearm rule.

Parameters: l1, l2 (link lengths) and ``elbow`` (+1 or −1, the IK branch).
Pose: (x, y), the end point in the base frame. The Jacobian J maps joint rates to
end-point velocity, v = J q̇ (3.1); its transpose maps forces to torques (3.2); both
have the same singular values.

    J = [[−l1 s1 − l2 s12, −l2 s12], [l1 c1 + l2 c12, l2 c12]]

which is (A.67) written with the joint positions q0, q1, q2.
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

__all__ = ["PlanarElbow", "add_congruence_inv_2x2", "add_task_mass_2r", "ik_2r", "jacobian_2r", "lines_2r",
           "margin_forearm"]


def margin_forearm(l1: float, x_max: float, y: float, K: float) -> float:
    """Minimum forearm length of (5.23) that keeps a margin K inside the reachable set."""
    return max(abs(math.sqrt(x_max**2 + y**2) - l1), abs(y - l1)) + K


@njit(cache=True, error_model="numpy")
def ik_2r(l1, l2, x, y, elbow):
    """Inverse kinematics of a 2R arm: (dist, q1, q2) with dist > 0 if unreachable."""
    r2 = x * x + y * y
    r = math.sqrt(r2)
    if r > l1 + l2:
        return r - (l1 + l2), 0.0, 0.0
    if r < abs(l1 - l2):
        return abs(l1 - l2) - r, 0.0, 0.0
    c2 = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if c2 > 1.0:
        c2 = 1.0
    elif c2 < -1.0:
        c2 = -1.0
    s2 = math.sqrt(1.0 - c2 * c2)
    if elbow < 0:
        s2 = -s2
    q2 = math.atan2(s2, c2)
    q1 = math.atan2(y, x) - math.atan2(l2 * s2, l1 + l2 * c2)
    return 0.0, q1, q2


def lines_2r(values: Mapping[str, float], pose: Mapping[str, float]) -> list[NDArray[np.float64]]:
    """The 2R arm (l1, l2, elbow) at the end point (x, y): base, elbow, end point; [] if unreachable (ik_2r)."""
    l1 = values["l1"]
    d, q1, _ = ik_2r(l1, values["l2"], pose["x"], pose["y"], values["elbow"])
    return [] if d > 0 else [np.array([(0.0, 0.0), (l1 * math.cos(q1), l1 * math.sin(q1)), (pose["x"], pose["y"])])]


@njit(cache=True, error_model="numpy")
def jacobian_2r(l1, l2, q1, q2, out):
    s1 = math.sin(q1)
    c1 = math.cos(q1)
    s12 = math.sin(q1 + q2)
    c12 = math.cos(q1 + q2)
    out[0, 0] = -l1 * s1 - l2 * s12
    out[0, 1] = -l2 * s12
    out[1, 0] = l1 * c1 + l2 * c12
    out[1, 1] = l2 * c12


@njit(cache=True, error_model="numpy")
def add_congruence_inv_2x2(a, b, c, d, M00, M01, M11, out):
    """Add J⁻ᵀ M J⁻¹ into ``out`` for J = [[a, b], [c, d]] and symmetric M = [[M00, M01], [M01, M11]].

    A singular J (det = 0: a stretched or folded arm) gives an infinite matrix, which the
    engine counts as singular.
    """
    det = a * d - b * c
    if det == 0.0:
        out[0, 0] = math.inf
        out[0, 1] = math.inf
        out[1, 0] = math.inf
        out[1, 1] = math.inf
        return
    i00 = d / det
    i01 = -b / det
    i10 = -c / det
    i11 = a / det
    t00 = M00 * i00 + M01 * i10  # T = M J⁻¹
    t01 = M00 * i01 + M01 * i11
    t10 = M01 * i00 + M11 * i10
    t11 = M01 * i01 + M11 * i11
    out[0, 0] += i00 * t00 + i10 * t10
    out[0, 1] += i00 * t01 + i10 * t11
    out[1, 0] += i01 * t00 + i11 * t10
    out[1, 1] += i01 * t01 + i11 * t11


@njit(cache=True, error_model="numpy")
def add_task_mass_2r(l1, l2, q1, q2, M00, M01, M11, out):
    """Add the end-point inertia J⁻ᵀ M J⁻¹ of a 2R arm at (q1, q2) into ``out`` (A.73).

    M is the joint-space mass matrix in the coordinates of :func:`jacobian_2r` (q2 relative
    to link 1).
    """
    s1 = math.sin(q1)
    c1 = math.cos(q1)
    s12 = math.sin(q1 + q2)
    c12 = math.cos(q1 + q2)
    add_congruence_inv_2x2(-l1 * s1 - l2 * s12, -l2 * s12, l1 * c1 + l2 * c12, l2 * c12, M00, M01, M11, out)


@njit(cache=True, error_model="numpy")
def _jacobian(p, x, out):
    dist, q1, q2 = ik_2r(p[0], p[1], x[0], x[1], p[2])
    if dist > 0.0:
        return dist
    jacobian_2r(p[0], p[1], q1, q2, out)
    return 0.0


@njit(cache=True, error_model="numpy")
def _jacobian_t(p, x, out):
    dist, q1, q2 = ik_2r(p[0], p[1], x[0], x[1], p[2])
    if dist > 0.0:
        return dist
    jacobian_2r(p[0], p[1], q1, q2, out)
    t = out[0, 1]
    out[0, 1] = out[1, 0]
    out[1, 0] = t
    return 0.0


@dataclass(frozen=True)
class PlanarElbow(RobotBase):
    """Planar elbow manipulator (Fig 3.1), lengths in any consistent unit."""

    l1: float = 5.0
    l2: float = 4.0
    elbow: float = 1.0

    name: ClassVar[str] = "planar-elbow"
    pose: ClassVar[tuple[str, ...]] = ("x", "y")
    matrices: ClassVar[dict[str, MatrixSpec]] = {
        "jacobian": MatrixSpec(2, 2, _jacobian, "v = J q̇ (3.1)", "serial"),
        "jacobian_transpose": MatrixSpec(2, 2, _jacobian_t, "τ = Jᵀ f (3.2)", "serial"),
    }

    @classmethod
    def lines(cls, values: Mapping[str, float], pose: Mapping[str, float]) -> list[NDArray[np.float64]]:
        """The arm of Fig 3.1 at (x, y): one chain base → elbow → end point; [] if unreachable."""
        return lines_2r(values, pose)
