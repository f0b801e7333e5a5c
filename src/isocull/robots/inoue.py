"""6-DOF Inoue platform (Fig 7.1, Fig A.11; inverse kinematics A.78 with A.18, A.19; Jacobian A.79–A.87).

Three 3-DOF five-bar linkages (App. A.1–A.3) whose waists are passive: each linkage's plane
turns freely about the line through its two actuators, and its end point carries one vertex
of a triangular platform (a spherical joint: the five-bar's tip revolute plus a U-joint).
Six actuators, two per linkage, give the platform six degrees of freedom.

Inverse kinematics (A.78): the platform vertices ᵇq_p + ᵇC_p ᵖo'_k (k = 1, 3, 5 in the
thesis's numbering) are carried into the frames of the three linkages,

    q = (ᵇq_p + ᵇC_p ᵖo'_1) + l6 j,   q' = e^{−η k×}(ᵇq_p + ᵇC_p ᵖo'_3) + l7 j,
    q'' = e^{+η k×}(ᵇq_p + ᵇC_p ᵖo'_5) + l7 j,

and each linkage solves its planar problem at x_plane = x, y_plane = √(y² + z²) (A.81,
A.82) by (A.18), (A.19): q1, q2 from q; q3, q4 from q'; q5, q6 from q''.

Jacobian (A.87): q̇ = J [ᵇq̇_p; ᵇω_p] with

    J = Diag(T3, T3', T3'') · J_Stew,   T3 = T2 T1 (A.86),

J_Stew the Stewart Jacobian (A.77, A.79) of the six "legs" d1, d2 from each linkage's two
actuator pivots to its vertex (the paired 6-3 Stewart platform, ``stewart`` with
``paired = 1``, ``l8 = 0``), T1 (A.80) the map (ḋ1, ḋ2) → (ẋ_plane, ẏ_plane) and T2 (A.85)
the planar five-bar Jacobian (A.52) at (x_plane, y_plane). The kernel computes the same
matrix by the chain rule through (x_plane, y_plane) directly (rows [t, a × t] and
[u, a × u] for the linkage's actuator-line direction t and in-plane "up" direction u, with
a = ᵇC_p ᵖo'), which needs neither d_i nor the division by y_plane of (A.80);
:func:`inoue_jacobian` is the literal A.77–A.87 product, and the tests check the two
against each other and against finite differences of :func:`inoue_ik`.

Geometry (Figs 7.1, A.11 are missing from the text; our reading, the alternatives and their
GIIs for Table 7.4's optimum belong in docs/reproduction-notes.md, "table-7.4"):

* base (A.78): linkage 1's centre at distance ``l6`` on −j, linkages 2 and 3 at distance
  ``l7`` in the directions turned by +η1 and −η1 about k (the e^{∓η k×} of A.78), each
  linkage's actuator line along the tangent (its local i axis, A.83, A.84), its actuators
  at ±``l1`` along it — the same placement as :mod:`isocull.robots.stewart`'s leg pairs;
* platform: vertex 1 (ᵖo'_1) at ``l4`` on the platform's −ĵ axis, vertices 3 and 5 at
  ``l5`` turned by +η2 and −η2 about k̂ (η2 measured like η1). Negative ``l4``, ``l5`` give
  the platform turned by 180° (vertex 1 on +ĵ), one of the readings compared;
* each linkage is symmetric: upper arms ``l2`` on the actuators, forearms ``l3`` meeting
  at the vertex — as (A.19), where l2 is the proximal link (K2, atan2(l3 sin, l2 + l3 cos));
  Table 7.4's optimum (l2 = 16, l3 = 24) then has forearms longer than upper arms, like the
  Twin-Pantograph's (§7.2, "l3 > l1 + l2");
* postures ``left``, ``right`` (±1, the branch σ of each arm's actuator angle
  φ = atan2(y_plane, x_plane ∓ l1) + σ acos(…), as :mod:`isocull.robots.five_bar`): the
  default (+1, −1) is (A.18), (A.19), the elbow-out posture that avoids the linkage's own
  singularities. The in-plane height y_plane ≥ 0: the linkage works in its upper
  half-plane and its passive waist carries the side.

Actuator order: linkage k (1, 2, 3) drives q_{2k−1} (its actuator at −l1 along its tangent,
the left arm of A.18, d1) and q_{2k} (at +l1, A.19, d2). The angles are measured from the
linkage's own +i axis in its plane, so the mirror image about the jk plane maps q to
π − q permuted q1↔q2, q3↔q6, q4↔q5 (the pairing of (7.2)); J's rows change sign with it.

Pose: (x, y, z) the platform origin in the base frame, (tip, sweep, roll) its orientation
(:mod:`isocull.model.orientation`, App. B). Lengths in cm, angles in radians. A pose is
unreachable when a vertex is outside an arm's annulus [|l2 − l3|, l2 + l3] (the kernel
returns the largest gap, in cm: a lower bound of how far that vertex, hence the platform,
must move) or, with ``ujoint_max`` finite (default: no limit), when the angle between a
forearm (elbow → vertex) and the platform normal ᵇC_p k̂ exceeds it — our reading of the
U-joint bend limit (±85°) of §7.2; the returned violation is then l3 times the excess angle
(the arc the forearm's end would have to travel, a distance-like measure, not a bound).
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
from isocull.robots.five_bar import arm_angle_gradient as _arm

__all__ = ["Inoue", "inoue_geometry", "inoue_ik", "inoue_jacobian", "MIRROR_ACTUATORS"]

#: q index of the mirror image (x → −x) of each actuator: q1↔q2, q3↔q6, q4↔q5.
MIRROR_ACTUATORS = (1, 0, 5, 4, 3, 2)


@njit(cache=True, error_model="numpy")
def _jacobian(p, x, out):
    """The Inoue platform's matrix kernel: IK (A.78), the U-joint limit and the Jacobian rows (A.79)–(A.87).

    One compiled function on purpose (82 lines): it is the robot kernel the engine calls through a
    pointer for every pair, and its legs share the per-design cosines and the platform rotation; split
    into calls, each would be a call per leg and pair that Numba does not inline across a pointer."""
    l1, l2, l3, l4, l5, l6, l7 = p[0], p[1], p[2], p[3], p[4], p[5], p[6]
    cb, sb, cp, sp = p[12], p[13], p[14], p[15]  # cos, sin of η1 and η2 (parameter_extra: once per design)
    left = p[9]
    right = p[10]
    umax = p[11]
    # x[6:12]: the first two columns of C, precomputed per pose (pose_extra)
    c00, c01, c10, c11, c20, c21 = x[6], x[7], x[8], x[9], x[10], x[11]
    limit = umax < math.pi
    n0 = n1 = n2 = 0.0
    if limit:  # platform normal C k
        st = math.sin(x[3])
        n0 = st * math.cos(x[4])
        n1 = st * math.sin(x[4])
        n2 = math.cos(x[3])
    viol = 0.0
    for k in range(3):
        # linkage k: centre r (sin φ, −cos φ, 0), actuator line t = (cos φ, sin φ, 0), φ = 0, +η1, −η1 (A.78)
        c = 1.0 if k == 0 else cb
        sn = 0.0 if k == 0 else (sb if k == 1 else -sb)
        r = l6 if k == 0 else l7
        # vertex ᵖo' = R (sin ψ, −cos ψ, 0), ψ = 0, +η2, −η2
        pc = 1.0 if k == 0 else cp
        ps = 0.0 if k == 0 else (sp if k == 1 else -sp)
        R = l4 if k == 0 else l5
        ox = R * ps
        oy = -R * pc
        a0 = c00 * ox + c01 * oy  # a = C o'
        a1 = c10 * ox + c11 * oy
        a2 = c20 * ox + c21 * oy
        w0 = x[0] + a0 - r * sn  # vertex − centre
        w1 = x[1] + a1 + r * c
        w2 = x[2] + a2
        xl = c * w0 + sn * w1  # x_plane (A.81): along t
        yl = -sn * w0 + c * w1  # the linkage's local j component
        rho = math.sqrt(yl * yl + w2 * w2)  # y_plane (A.82)
        gl, ql, al, bl = _arm(-l1, l2, l3, xl, rho, left)
        gr, qr, ar, br = _arm(l1, l2, l3, xl, rho, right)
        g = max(gl, gr)
        if g > 0.0:
            viol = max(viol, g)
            continue
        if rho == 0.0:
            for i in range(2):
                for j in range(6):
                    out[2 * k + i, j] = math.inf
            continue
        # u: unit in-plane "up" direction, (yl (−sin φ, cos φ, 0) + z k) / ρ
        u0 = -sn * yl / rho
        u1 = c * yl / rho
        u2 = w2 / rho
        if limit:
            for i in range(2):
                sgn = -1.0 if i == 0 else 1.0
                q = ql if i == 0 else qr
                fx = xl - (sgn * l1 + l2 * math.cos(q))  # forearm, in the plane (x_plane, y_plane)
                fy = rho - l2 * math.sin(q)
                f0 = fx * c + fy * u0
                f1 = fx * sn + fy * u1
                f2 = fy * u2
                cosb = (f0 * n0 + f1 * n1 + f2 * n2) / l3
                bend = math.acos(min(1.0, max(-1.0, cosb)))
                if bend > umax:
                    viol = max(viol, l3 * (bend - umax))
        # ∂x_plane/∂[v; ω] = [t, a × t], ∂y_plane/∂[v; ω] = [u, a × u]
        tx0 = -a2 * sn
        tx1 = a2 * c
        tx2 = a0 * sn - a1 * c
        ux0 = a1 * u2 - a2 * u1
        ux1 = a2 * u0 - a0 * u2
        ux2 = a0 * u1 - a1 * u0
        for i in range(2):
            ex = al if i == 0 else ar
            ey = bl if i == 0 else br
            row = 2 * k + i
            out[row, 0] = ex * c + ey * u0
            out[row, 1] = ex * sn + ey * u1
            out[row, 2] = ey * u2
            out[row, 3] = ex * tx0 + ey * ux0
            out[row, 4] = ex * tx1 + ey * ux1
            out[row, 5] = ex * tx2 + ey * ux2
    return viol


# ----------------------------------------------------------------------------------------------
# numpy reference, literally from the equations as printed


def _rot_k(a: float) -> NDArray[np.float64]:
    """e^{a k×}."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def inoue_geometry(l1: float, l4: float, l5: float, l6: float, l7: float, eta1: float, eta2: float
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(actuator pivots ᵇq_i (6, 3) in actuator order, platform vertices ᵖo'_{1,3,5} (3, 3),
    the three linkages' A.78 rotations e^{−φ k×} (3, 3, 3))."""
    phis = (0.0, eta1, -eta1)
    radii = (l6, l7, l7)
    B = []
    for r, phi in zip(radii, phis):
        c = r * np.array([math.sin(phi), -math.cos(phi), 0.0])
        t = np.array([math.cos(phi), math.sin(phi), 0.0])
        B += [c - l1 * t, c + l1 * t]  # q_{2k−1}: −l1 (d1, A.83); q_{2k}: +l1 (d2, A.84)
    O = np.array([R * np.array([math.sin(psi), -math.cos(psi), 0.0])
                  for R, psi in ((l4, 0.0), (l5, eta2), (l5, -eta2))])
    E = np.array([_rot_k(-phi) for phi in phis])
    return np.array(B), O, E


def _local_points(rob: "Inoue", pose: ArrayLike, C: ArrayLike | None = None
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(q, q', q'') of (A.78), shape (3, 3), and the platform rotation C (from the pose's angles unless given)."""
    x = np.asarray(pose, dtype=np.float64)
    C = rotation(x[3], x[4], x[5]) if C is None else np.asarray(C, dtype=np.float64)
    _, O, E = inoue_geometry(rob.l1, rob.l4, rob.l5, rob.l6, rob.l7, rob.eta1, rob.eta2)
    offs = (rob.l6, rob.l7, rob.l7)
    Q = np.array([E[k] @ (x[:3] + C @ O[k]) + np.array([0.0, offs[k], 0.0]) for k in range(3)])
    return Q, C


def inoue_ik(rob: "Inoue", pose: ArrayLike, C: ArrayLike | None = None) -> tuple[float, NDArray[np.float64]]:
    """(largest annulus gap, the six actuator angles) at a pose: (A.78), then (A.18), (A.19)
    with (A.14)–(A.17) at each linkage's point (the elbow branches of ``rob.left``, ``rob.right``).

    ``C`` (3 × 3), if given, replaces the rotation of the pose's (tip, sweep, roll)."""
    Q, _ = _local_points(rob, pose, C)
    l1, l2, l3 = rob.l1, rob.l2, rob.l3
    q = np.empty(6)
    gap = 0.0
    for k in range(3):
        x3, y3, z3 = Q[k]
        rho = math.sqrt(y3 * y3 + z3 * z3)
        for i, (sgn, sigma) in enumerate(((1.0, rob.left), (-1.0, rob.right))):
            d = math.sqrt((x3 + sgn * l1) ** 2 + rho * rho)  # (A.14), (A.15)
            gap = max(gap, max(0.0, d - (l2 + l3), abs(l2 - l3) - d))
            K = (d * d - l2 * l2 - l3 * l3) / (2 * l2 * l3)  # (A.16), (A.17)
            K = min(1.0, max(-1.0, K))
            th = math.atan2(math.sqrt(1 - K * K), K)
            q[2 * k + i] = math.atan2(rho, x3 + sgn * l1) + sigma * math.atan2(l3 * math.sin(th), l2 + l3 * math.cos(th))
    return gap, q


def _t2(l1: float, l2: float, l3: float, x3: float, y3: float, left: float, right: float) -> NDArray[np.float64]:
    """T2 (A.85): the planar five-bar Jacobian (A.52) with both arms (l5, l4) = (l2, l3) = (upper, fore).

    (A.52) is printed for the branches (+1, −1); ``left``, ``right`` scale its acos terms."""
    d1s = (x3 + l1) ** 2 + y3 ** 2
    d2s = (x3 - l1) ** 2 + y3 ** 2
    r1 = math.sqrt(4 * l2 ** 2 * d1s - (l2 ** 2 - l3 ** 2 + d1s) ** 2)
    r2 = math.sqrt(4 * l2 ** 2 * d2s - (l2 ** 2 - l3 ** 2 + d2s) ** 2)
    a1 = left * (l2 ** 2 - l3 ** 2 - d1s) / (d1s * r1)
    a2 = -right * (l2 ** 2 - l3 ** 2 - d2s) / (d2s * r2)
    return np.array([[-y3 / d1s + a1 * (x3 + l1), (x3 + l1) / d1s + y3 * a1],
                     [-y3 / d2s - a2 * (x3 - l1), (x3 - l1) / d2s - y3 * a2]])


def inoue_jacobian(rob: "Inoue", pose: ArrayLike) -> NDArray[np.float64]:
    """J (A.87) = Diag(T3, T3', T3'') J_Stew (A.79), T3 = T2 T1 (A.80)–(A.86), shape (6, 6)."""
    from isocull.robots.stewart import stewart_jacobian

    x = np.asarray(pose, dtype=np.float64)
    B, O, _ = inoue_geometry(rob.l1, rob.l4, rob.l5, rob.l6, rob.l7, rob.eta1, rob.eta2)
    P = np.repeat(O, 2, axis=0)  # both legs of linkage k meet at vertex k (6-3)
    Js = stewart_jacobian(B, P, x)  # (A.77), (A.79): rows ḋ1, ḋ2, ḋ1', ḋ2', ḋ1'', ḋ2''
    Q, _ = _local_points(rob, x)
    l1 = rob.l1
    T = np.zeros((6, 6))
    for k in range(3):
        xp = Q[k, 0]  # (A.81)
        yp = math.sqrt(Q[k, 1] ** 2 + Q[k, 2] ** 2)  # (A.82)
        d1 = math.sqrt((xp + l1) ** 2 + yp ** 2)  # (A.83)
        d2 = math.sqrt((xp - l1) ** 2 + yp ** 2)  # (A.84)
        T1 = np.array([[d1 * yp, -d2 * yp], [d1 * (l1 - xp), d2 * (l1 + xp)]]) / (2 * l1 * yp)  # (A.80)
        T2 = _t2(l1, rob.l2, rob.l3, xp, yp, rob.left, rob.right)  # (A.85)
        T[2 * k:2 * k + 2, 2 * k:2 * k + 2] = T2 @ T1  # (A.86)
    return T @ Js  # (A.87)


@dataclass(frozen=True)
class Inoue(RobotBase):
    """Inoue platform: three passive-waist five-bars carrying a triangular platform (see the module docstring)."""

    l1: float = 2.0
    l2: float = 16.0
    l3: float = 24.0
    l4: float = 2.0
    l5: float = 2.0
    l6: float = 2.0
    l7: float = 4.0
    eta1: float = math.radians(120.0)
    eta2: float = math.radians(170.0)
    left: float = 1.0
    right: float = -1.0
    ujoint_max: float = math.inf

    name: ClassVar[str] = "inoue"
    parameter_extra: ClassVar[dict[str, str]] = cos_sin("eta1", "eta2")
    pose: ClassVar[tuple[str, ...]] = ("x", "y", "z", "tip", "sweep", "roll")
    pose_extra: ClassVar[tuple[str, ...]] = ("c00", "c01", "c10", "c11", "c20", "c21")

    @classmethod
    def prepare_poses(cls, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """The first two columns of each pose's C (B.1), the only part the vertices need."""
        return rotation_columns_xy(points[:, 3], points[:, 4], points[:, 5])

    matrices: ClassVar[dict[str, MatrixSpec]] = {
        "jacobian": MatrixSpec(6, 6, _jacobian, "q̇ = J [v; ω] (A.87); f = Jᵀ τ", "parallel"),
    }

    def geometry(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(actuator pivots (6, 3), platform vertices (3, 3), A.78 rotations (3, 3, 3))."""
        return inoue_geometry(self.l1, self.l4, self.l5, self.l6, self.l7, self.eta1, self.eta2)
