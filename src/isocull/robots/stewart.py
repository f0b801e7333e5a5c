"""6-DOF Stewart platform (Fig 5.9, Fig A.10; inverse kinematics A.76, Jacobian A.77).

Six prismatic legs join base points ᵇq_i to platform points ᵖo'_i. With the platform origin
ᵇq_p and orientation ᵇC_p (the pose), each leg's length is (A.76)

    q_i = ‖ᵇq_p + ᵇC_p ᵖo'_i − ᵇq_i‖,

and q̇ = J [ᵇq̇_p; ᵇω_p] with row i of J (A.77)

    [ (ᵇq_p − ᵇq_i + ᵇC_p ᵖo'_i)ᵀ / q_i ,  −((ᵇq_p − ᵇq_i) × ᵇC_p ᵖo'_i)ᵀ / q_i ].

Geometry (Figs 5.9 and A.10 are missing from the text; the readings compared against the
thesis's numbers are in docs/reproduction-notes.md, "table-5.5"). The legs come in three
pairs on the base, placed like the three five-bar linkages of the Inoue platform (A.78),
whose parameter names this robot shares:

* base: pair 1's centre lies at distance ``l6`` from the base centre on the −j axis, pairs 2
  and 3 at distance ``l7`` in the directions turned by +η1 and −η1 about k from it (so the
  robot is symmetric about the jk plane, as §5.4 and §7.2 require). Each pair's two base
  points sit ``l1`` either side of its centre, along the tangent (like the five-bar's two
  actuators at ±l1, A.83, A.84);
* platform: the same construction with ``l4``, ``l5``, η2 and half-separation ``l8``, in the
  platform's ij plane. Two topologies:

  - ``paired = 0`` (default; the reading that reproduces §5.4 best): the standard
    Gough–Stewart hexapod. The platform pattern is turned by 180° and each base pair's two
    legs go to two *different* neighbouring platform pairs (the zig-zag). §5.4's "platform
    similar to the base, scaled by L" is l4 = L·l6, l5 = L·l7, l8 = L·l1, η2 = η1;
  - ``paired = 1``: base pair k's legs go to platform pair k (the same direction); with
    ``l8 = 0`` both legs of a pair meet at one platform vertex, the 6-3 platform, which is
    the Stewart Jacobian inside the Inoue platform's (A.79): chapter 7's likely reading.

Leg order: pair k gives legs 2k−1 (centre + l1·tangent) and 2k (centre − l1·tangent), which
makes the mirror image about the jk plane swap q1↔q2, q3↔q6 and q4↔q5, the pairing of (7.2).
§5.4's parametrization (l1, l6, l7, η, L) is written in a study as derived parameters of the
auxiliary design variable L (``isocull/studies/table-5.5.toml``); chapter 7's (l1, l4–l7,
η1, η2) are the robot's own parameters.

Pose: (x, y, z) the platform origin in the base frame, (tip, sweep, roll) its orientation
(:mod:`isocull.model.orientation`, App. B). Lengths in cm, angles in radians. The prismatic limits
``q_min`` ≤ q_i ≤ ``q_max`` (default: none; §7.2 uses 9 ≤ q ≤ 18) make a pose unreachable;
the kernel then returns the largest leg-length violation (cm), a lower bound of the distance
a pure translation must move the platform to reach.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from isocull.model.orientation import rotation, rotation_columns_xy
from isocull.robots.base import MatrixSpec, RobotBase, cos_sin

__all__ = ["Stewart", "stewart_geometry", "stewart_jacobian", "stewart_legs"]


# Leg i of the hexapod (``paired = 0``) joins base point (pair i // 2, side ±) to the platform
# point (_HEX_PAIR[i], _HEX_SIDE[i]) of the platform turned by 180°: each base pair's two legs go
# to the two neighbouring platform pairs (the standard zig-zag of a Gough–Stewart platform).
_HEX_PAIR = (2, 1, 0, 2, 1, 0)
_HEX_SIDE = (-1.0, 1.0, -1.0, 1.0, -1.0, 1.0)


@njit(cache=True, error_model="numpy")
def _leg(out, i, x, bx, by, px, py, qmin, qmax, viol):
    """Row i of J (A.77) for the leg from base point (bx, by, 0) to platform point (px, py, 0);
    returns the running leg-length violation. x[6:12]: the first two columns of C (pose_extra)."""
    # a = C o'_i (platform point in base orientation; o'_i has no k component), d = q_p − q_i
    a0 = x[6] * px + x[7] * py
    a1 = x[8] * px + x[9] * py
    a2 = x[10] * px + x[11] * py
    d0 = x[0] - bx
    d1 = x[1] - by
    d2 = x[2]
    g0 = d0 + a0
    g1 = d1 + a1
    g2 = d2 + a2
    q = math.sqrt(g0 * g0 + g1 * g1 + g2 * g2)  # (A.76)
    if q < qmin:
        viol = max(viol, qmin - q)
    elif q > qmax:
        viol = max(viol, q - qmax)
    inv = 1.0 / q
    out[i, 0] = g0 * inv
    out[i, 1] = g1 * inv
    out[i, 2] = g2 * inv
    # −(d × a) / q  (A.77)
    out[i, 3] = -(d1 * a2 - d2 * a1) * inv
    out[i, 4] = -(d2 * a0 - d0 * a2) * inv
    out[i, 5] = -(d0 * a1 - d1 * a0) * inv
    return viol


@njit(cache=True, error_model="numpy")
def _jacobian(p, x, out):
    """J of (A.77) at pose x into out[:6, :6]; returns the largest leg-length violation (0: reachable).

    Straight-line code, one :func:`_leg` per leg (the loop over legs with its per-leg branches
    cost 20 % more); cos and sin of η1 and η2 are the robot's ``parameter_extra`` (p[11:15]),
    computed once per design by the design decoder instead of at every pose (in a sweep over η,
    once per value of η: :attr:`isocull.model.designspace.DesignSpace.tail_table`); the arithmetic is
    that of :func:`stewart_geometry`'s points, operation for operation. ``_leg`` is
    a compiled function that LLVM inlines, not one inlined by Numba: 0.4 s less to compile, and
    Table 5.5's certified sweep and workspace search 3 % faster (2026-12-18, docs/benchmarks.md). The leg
    index is passed as a typed ``np.int64``: a literal 0…5 would have Numba compile ``_leg`` six times,
    once per value (1.2 s of a first run; LLVM folds the typed constant the same way).
    """
    l1, l4, l5, l6, l7, l8 = p[0], p[1], p[2], p[3], p[4], p[5]
    cb, sb, cp, sp = p[11], p[12], p[13], p[14]  # cos, sin of η1 and η2 (parameter_extra)
    qmin = p[9]
    qmax = p[10]
    # base pair k: direction φ = 0, +η1, −η1 from −j; centre r(sin φ, −cos φ), half-offset l1(cos φ, sin φ)
    b0x, b0y = l6 * 0.0, -l6 * 1.0
    b1x, b1y = l7 * sb, -l7 * cb
    b2x, b2y = l7 * -sb, -l7 * cb
    t0x, t0y = l1 * 1.0, l1 * 0.0
    t1x, t1y = l1 * cb, l1 * sb
    t2x, t2y = l1 * cb, l1 * -sb
    # platform pair j: the same with l4 (j = 0), l5, η2 and half-offset l8
    q0x, q0y = l4 * 0.0, -l4 * 1.0
    q1x, q1y = l5 * sp, -l5 * cp
    q2x, q2y = l5 * -sp, -l5 * cp
    u0x, u0y = l8 * 1.0, l8 * 0.0
    u1x, u1y = l8 * cp, l8 * sp
    u2x, u2y = l8 * cp, l8 * -sp
    viol = 0.0
    if p[8] != 0.0:  # paired: base pair k's legs to platform pair k, same side
        viol = _leg(out, np.int64(0), x, b0x + t0x, b0y + t0y, q0x + u0x, q0y + u0y, qmin, qmax, viol)
        viol = _leg(out, np.int64(1), x, b0x - t0x, b0y - t0y, q0x - u0x, q0y - u0y, qmin, qmax, viol)
        viol = _leg(out, np.int64(2), x, b1x + t1x, b1y + t1y, q1x + u1x, q1y + u1y, qmin, qmax, viol)
        viol = _leg(out, np.int64(3), x, b1x - t1x, b1y - t1y, q1x - u1x, q1y - u1y, qmin, qmax, viol)
        viol = _leg(out, np.int64(4), x, b2x + t2x, b2y + t2y, q2x + u2x, q2y + u2y, qmin, qmax, viol)
        viol = _leg(out, np.int64(5), x, b2x - t2x, b2y - t2y, q2x - u2x, q2y - u2y, qmin, qmax, viol)
    else:  # hexapod: the platform turned by 180°, leg i to (_HEX_PAIR[i], _HEX_SIDE[i])
        viol = _leg(out, np.int64(0), x, b0x + t0x, b0y + t0y, -(q2x - u2x), -(q2y - u2y), qmin, qmax, viol)
        viol = _leg(out, np.int64(1), x, b0x - t0x, b0y - t0y, -(q1x + u1x), -(q1y + u1y), qmin, qmax, viol)
        viol = _leg(out, np.int64(2), x, b1x + t1x, b1y + t1y, -(q0x - u0x), -(q0y - u0y), qmin, qmax, viol)
        viol = _leg(out, np.int64(3), x, b1x - t1x, b1y - t1y, -(q2x + u2x), -(q2y + u2y), qmin, qmax, viol)
        viol = _leg(out, np.int64(4), x, b2x + t2x, b2y + t2y, -(q1x - u1x), -(q1y - u1y), qmin, qmax, viol)
        viol = _leg(out, np.int64(5), x, b2x - t2x, b2y - t2y, -(q0x + u0x), -(q0y + u0y), qmin, qmax, viol)
    return viol


def stewart_geometry(l1: float, l4: float, l5: float, l6: float, l7: float, l8: float, eta1: float, eta2: float,
                     paired: bool = False) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(base points ᵇq_i, platform points ᵖo'_i), each shape (6, 3), in leg order (numpy reference)."""
    def pair(r: float, phi: float, half: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        c = r * np.array([math.sin(phi), -math.cos(phi), 0.0])
        t = np.array([math.cos(phi), math.sin(phi), 0.0])
        return c + half * t, c - half * t

    base = [pair(r, phi, l1) for r, phi in ((l6, 0.0), (l7, eta1), (l7, -eta1))]
    plat = [pair(r, phi, l8) for r, phi in ((l4, 0.0), (l5, eta2), (l5, -eta2))]
    B = np.array([pt for pr in base for pt in pr])
    if paired:
        P = np.array([pt for pr in plat for pt in pr])
    else:  # turned by 180°; base pair k's legs reach the two neighbouring platform pairs
        P = -np.array([plat[j][0 if side > 0 else 1] for j, side in zip(_HEX_PAIR, _HEX_SIDE)])
    return B, P


def stewart_legs(B: ArrayLike, P: ArrayLike, pose: ArrayLike) -> NDArray[np.float64]:
    """Leg lengths (A.76) for base/platform points (6, 3) at a pose (x, y, z, tip, sweep, roll)."""
    x = np.asarray(pose, dtype=np.float64)
    C = rotation(x[3], x[4], x[5])
    return np.linalg.norm(x[:3] + np.asarray(P) @ C.T - np.asarray(B), axis=1)


def stewart_jacobian(B: ArrayLike, P: ArrayLike, pose: ArrayLike) -> NDArray[np.float64]:
    """J of (A.77), shape (6, 6), from the points and a pose (numpy reference, as printed)."""
    x = np.asarray(pose, dtype=np.float64)
    C = rotation(x[3], x[4], x[5])
    d = x[:3] - np.asarray(B)
    a = np.asarray(P) @ C.T
    q = np.linalg.norm(d + a, axis=1)[:, None]
    return np.hstack([(d + a) / q, -np.cross(d, a) / q])


@dataclass(frozen=True)
class Stewart(RobotBase):
    """Stewart platform with three leg pairs on the base and on the platform (see the module docstring)."""

    l1: float = 16.5
    l4: float = 7.0
    l5: float = 7.0
    l6: float = 10.0
    l7: float = 10.0
    l8: float = 11.55
    eta1: float = math.radians(118.0)
    eta2: float = math.radians(118.0)
    paired: float = 0.0
    q_min: float = 0.0
    q_max: float = math.inf

    name: ClassVar[str] = "stewart"
    parameter_extra: ClassVar[dict[str, str]] = cos_sin("eta1", "eta2")
    pose: ClassVar[tuple[str, ...]] = ("x", "y", "z", "tip", "sweep", "roll")
    pose_extra: ClassVar[tuple[str, ...]] = ("c00", "c01", "c10", "c11", "c20", "c21")

    @classmethod
    def prepare_poses(cls, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """The first two columns of each pose's C (B.1), the only part the legs need."""
        return rotation_columns_xy(points[:, 3], points[:, 4], points[:, 5])
    matrices: ClassVar[dict[str, MatrixSpec]] = {
        "jacobian": MatrixSpec(6, 6, _jacobian, "q̇ = J [v; ω] (A.77); f = Jᵀ τ", "parallel"),
    }

    def points(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(base points, platform points), each (6, 3), in leg order."""
        return stewart_geometry(self.l1, self.l4, self.l5, self.l6, self.l7, self.l8, self.eta1, self.eta2,
                                bool(self.paired))
