"""2-DOF planar RR arm with point-mass inertia (Fig 4.8, A.67–A.73).

Parameters: l1, l2 (link lengths), m (mass per unit length), m_q (actuator mass),
``elbow`` (IK branch, ±1). Pose: (x, y). The masses are lumped at the elbow and the
end point (A.69), (A.70):

    m1 = m_q + m (l1 + l2)/2,   m2 = m l2 / 2

and the joint-space mass matrix is (A.68). The end-point inertia is
D = J⁻ᵀ M J⁻¹ (A.73), the effective mass of f = D ẍ (A.72), neglecting J̇.
Units in the thesis: cm and g (m = 10 g/cm, m_q = 50 g, §4.4).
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
from isocull.robots.planar_elbow import add_task_mass_2r, ik_2r, jacobian_2r, lines_2r

__all__ = ["PlanarRR"]


@njit(cache=True, error_model="numpy")
def _joint_mass(l1, l2, m, mq, q2, out):
    m1 = mq + m * (l1 + l2) / 2.0
    m2 = m * l2 / 2.0
    c2 = math.cos(q2)
    out[0, 0] = l2 * l2 * m2 + 2.0 * l1 * l2 * m2 * c2 + l1 * l1 * (m1 + m2)
    out[0, 1] = l2 * l2 * m2 + l1 * l2 * m2 * c2
    out[1, 0] = out[0, 1]
    out[1, 1] = l2 * l2 * m2


@njit(cache=True, error_model="numpy")
def _jac(p, x, out):
    dist, q1, q2 = ik_2r(p[0], p[1], x[0], x[1], p[4])
    if dist > 0.0:
        return dist
    jacobian_2r(p[0], p[1], q1, q2, out)
    return 0.0


@njit(cache=True, error_model="numpy")
def _mjoint(p, x, out):
    dist, q1, q2 = ik_2r(p[0], p[1], x[0], x[1], p[4])
    if dist > 0.0:
        return dist
    _joint_mass(p[0], p[1], p[2], p[3], q2, out)
    return 0.0


@njit(cache=True, error_model="numpy")
def _mass(p, x, out):
    l1 = p[0]
    l2 = p[1]
    dist, q1, q2 = ik_2r(l1, l2, x[0], x[1], p[4])
    if dist > 0.0:
        return dist
    m1 = p[3] + p[2] * (l1 + l2) / 2.0
    m2 = p[2] * l2 / 2.0
    c2 = math.cos(q2)
    out[0, 0] = 0.0
    out[0, 1] = 0.0
    out[1, 0] = 0.0
    out[1, 1] = 0.0
    add_task_mass_2r(l1, l2, q1, q2, l2 * l2 * m2 + 2.0 * l1 * l2 * m2 * c2 + l1 * l1 * (m1 + m2),
                     l2 * l2 * m2 + l1 * l2 * m2 * c2, l2 * l2 * m2, out)  # D = J⁻ᵀ M J⁻¹ (A.73)
    return 0.0


@dataclass(frozen=True)
class PlanarRR(RobotBase):
    """Planar RR arm with the simple inertia of A.8."""

    l1: float = 8.0
    l2: float = 8.0
    m: float = 10.0
    m_q: float = 50.0
    elbow: float = 1.0

    name: ClassVar[str] = "planar-rr"
    pose: ClassVar[tuple[str, ...]] = ("x", "y")
    matrices: ClassVar[dict[str, MatrixSpec]] = {
        "jacobian": MatrixSpec(2, 2, _jac, "v = J q̇ (A.67)", "serial"),
        "joint_mass": MatrixSpec(2, 2, _mjoint, "τ = M q̈ (A.68), (A.71)", "mass"),
        "mass": MatrixSpec(2, 2, _mass, "f = D ẍ, D = J⁻ᵀ M J⁻¹ (A.72), (A.73)", "mass"),
    }

    @classmethod
    def lines(cls, values: Mapping[str, float], pose: Mapping[str, float]) -> list[NDArray[np.float64]]:
        """The arm of Fig 4.8 at (x, y): one chain base → elbow → end point; [] if unreachable."""
        return lines_2r(values, pose)
