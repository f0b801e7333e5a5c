"""The Twin-Pantograph (§7.2, §7.3; Figs 7.2, A.12, A.13; App. A.13–A.15, (A.88)–(A.125)).

Two 3-DOF five-bars (:mod:`isocull.robots.five_bar_3dof`, App. A.1–A.3) carry the two ends
of a pen. Five-bar 1 (waist q1, shoulders q2 left / q3 right) is the five-bar of (A.7)
shifted by −l6 j (A.91); five-bar 2 (q4, q5, q6) is the same linkage turned by π about k
(A.92), so it sits at +l6 j with its own x axis along −i. Each waist axis is the line
through the linkage's two shoulder actuators (±l1 along its own x axis). The pen's ends are
the two five-bar tips (A.105), (A.106):

    q3 = q6 − l8 C6 j + l6 j            (five-bar 1's tip, in its own frame)
    q'3 = e^{−πk×} (q6 + l8 C6 j) + l6 j   (five-bar 2's tip, in its own frame)

so the pen axis is j6 = C6 j (A.99) and its centre q6 = (x, y, z) is the pose position. The
roll actuator q7 = θ4 turns the pen about five-bar 1's forearm axis k3 (the normal of its
plane) ahead of a U-joint whose axes are k4 = k3 × k6/‖·‖ and k5 = k6 (A.93)–(A.95), (A.107).

Geometry readings (Figs 7.2, A.12, A.13 are missing; docs/reproduction-notes.md,
"twin-pantograph", compares them against Tables 7.2, 7.6 and 7.8):

* each five-bar is symmetric: proximal ("upper arm") links l2, distal ("forearm") links l3 on
  both sides, actuators ±l1 from the waist-axis midpoint (Table 7.2 lists l1–l4, l6 only; the
  thesis's conditions "l1 > l2" and "l3 > l1 + l2" of Fig 7.3 name just these lengths, and
  every optimum of Tables 7.2, 7.6, 7.7 has l3 > l1 + l2, i.e. l3 is the forearm);
* ``l4`` is §7.3's "base length". (A.91), (A.92) place the linkages by ±l6 j only, and the
  reading that matches the thesis best puts the waist axes level with the base origin Q_b
  (``l4_sign = 0``, the default): the workspace centre is 25 cm along k from the waist axes
  and l4 has no kinematic role (Table 7.2 optimum: GII 0.312 here, 0.327 in the thesis;
  Table 7.6: 0.239 vs 0.234). ``l4_sign = −1`` puts the waist axes l4 below Q_b (the reading
  of "increases the distance between the workspace and the actuators": 0.262, and Table 7.6's
  optimum cannot reach its workspace, GII 0), ``+1`` above (0.276 / 0.090). What l4 is in
  Fig 7.2 remains open (see the notes);
* ``l8`` (A.95), half the pen length between the tips, is not in Tables 7.2/7.6; the studies
  tie it to ``l6`` (``l8 = "l6"``): the tips then sit straight above their waist axes at the
  nominal pose, the linkage planes are vertical and perpendicular to the pen (far from the
  passive-waist singularity of §7.2: pen in the plane of five-bar 2), and §7.3's "l6 … 7.0 cm
  so that the end-effector can be held comfortably" is then a 14 cm pen;
* elbows (``left``, ``right``: branch signs of each linkage's left and right arm, as in
  :class:`~isocull.robots.five_bar_3dof.FiveBar3`): elbows out (+1, −1) by default; five-bar 2,
  being five-bar 1 turned by π, uses the same signs (its mirror-image posture in the base).

Pose: (x, y, z) the pen centre q6 in the base frame; (tip, sweep, roll) its orientation. The
pen axis is the end-effector's j axis (S_T (7.3) gives τ_j = 0.5, the roll torque; Tables 7.1
and 7.5 sample "i,k" by solid angle and roll "j"), so App. B's tilt-and-torsion rotation
C_B (:func:`isocull.model.orientation.rotation`, whose k axis traces the cone) is carried onto the
j axis by P = Rx(−π/2) (P k = j, P i = i):

    C6 = P · C_B(tip, sweep, roll) · Pᵀ,    j6 = (sin tip cos sweep, cos tip, −sin tip sin sweep).

At zero angles C6 = I; ``tip`` is the angle of the pen from the base j axis. The 5-DOF pen
(§7.3) uses roll = 0 (its passive roll q7 makes the pen's roll moot).

Matrices (q̇ = J ẋ; force f = Jᵀ τ: the ``parallel`` convention (4.7); (7.10) is
``velocity``):

* ``jacobian`` 6 × 6 (§7.2): actuators (q1, q2, q3, q5, q6, q7) with the waist q4 passive;
  ẋ = (v, ω). It is (A.124) = T6 T4 T2 T1 with the q4 row dropped: with q4 passive, q4 is
  still a function of the pose (A.106, A.21), so every active rate is the same linear function
  of the twist as in the fully actuated (A.125), and the 6 active rows are the parallel
  Jacobian of the 6 actuators (singular exactly when a twist moves q4 only: the pen in the
  plane of five-bar 2, §7.2).
* ``pen_jacobian`` 6 × 5 (§7.3): actuators q1–q6 (q4 active and redundant), q7 passive;
  ẋ = (v, ω_i, ω_k) with ω_i, ω_k the pen's angular rate about its own i6 and k6 axes (the
  roll rate about j6 moves no five-bar: j6 × j6 = 0 in (A.110)).

``frame = 1`` (default) expresses v and ω in the end-effector frame C6 (§7.2: "the Jacobian is
expressed in the end-effector coordinate frame prior to scaling"), so a study's ``task`` is the
end-effector S_T (7.3) directly; do not also set ``scaling.frame_angles`` (whose C_B is not C6).
``frame = 0`` gives v and ω in the base frame (the pen's ω_i, ω_k stay along i6, k6).

Reachability: a pose is unreachable (the kernel returns the violation) when a five-bar arm
cannot reach its tip (cm outside the arm's annulus, the five-bar's own rule), or a U-joint
bends more than ``ujoint_max`` (radians beyond it): the bend at tip 1 is the angle between
j4 = −k3 and j6, at tip 2 between −k'3 and −j6. The default ``ujoint_max`` = π/2 is the
spherical-wrist condition (A.100), j4ᵀ j6 > 0 (strict: a 90° bend is unreachable); §7.2's
±85° is ``ujoint_max = radians(85)``. ``bend_rule``: 2 (default) checks both tips, 1 only tip 1 (the
spherical wrist of (A.100)), 0 neither. The wrist singularity k3 ∥ k6 gives an infinite q7 row.

Numpy references: :func:`twin_pantograph_ik` (A.105)–(A.108), :func:`twin_pantograph_dk`
(A.88)–(A.104) and :func:`twin_pantograph_jacobian` (A.109)–(A.124). (A.125) as printed has
two slips, which the product (A.124) does not: the q4–q6 block reads T'7 T3 for T'7 T'3, and
the q7 row's ω block reads iᵀT8 (I − T5 T3) for iᵀT8 (I − T5 T3 l8 j6×).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from isocull.model.orientation import rotation, rotation_columns_xy
from isocull.robots.base import MatrixSpec, RobotBase
from isocull.robots.five_bar import arm_angle_gradient as _arm
from isocull.robots.five_bar_3dof import FiveBar3, direct_kinematics_3dof, inverse_kinematics_3dof

__all__ = ["TwinPantograph", "pen_frame", "twin_pantograph_dk", "twin_pantograph_ik", "twin_pantograph_jacobian"]

# P = Rx(−π/2): carries App. B's cone about k onto the pen's j axis (C6 = P C_B Pᵀ)
_P = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
_RZ_PI = np.diag([-1.0, -1.0, 1.0])  # C' = e^{πk×} (A.92)


def pen_frame(tip: float, sweep: float, roll: float) -> NDArray[np.float64]:
    """C6 = P C_B(tip, sweep, roll) Pᵀ, the pen (end-effector) frame of a pose (numpy reference)."""
    return _P @ rotation(tip, sweep, roll) @ _P.T


# ---------------------------------------------------------------------------------------------
# compiled kernels


@njit(cache=True, error_model="numpy", inline="always")
def _five_bar(l1, l2, l3, sl, sr, X, Y, Z):
    """One symmetric 3-DOF five-bar at its local tip (X, Y, Z): (gap, ρ, q_right, rows of J).

    Rows (in the linkage's own frame) of (q̇_waist, q̇_left, q̇_right) = J Q̇3 (A.13)–(A.21).
    """
    rho = math.sqrt(Y * Y + Z * Z)
    gl, ql, lx, lr = _arm(-l1, l2, l3, X, rho, sl)
    gr, qr, rx, rr = _arm(l1, l2, l3, X, rho, sr)
    cy = Y / rho
    cz = Z / rho
    w = (0.0, -Z / (rho * rho), Y / (rho * rho))
    left = (lx, lr * cy, lr * cz)
    right = (rx, rr * cy, rr * cz)
    return max(gl, gr), rho, qr, w, left, right


@njit(cache=True, error_model="numpy", inline="always")
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True, error_model="numpy", inline="always")
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, error_model="numpy", inline="always")
def _bend_violation(cb, umax):
    """Radians by which a U-joint bend with cosine cb exceeds umax (0 inside); (A.100) is strict."""
    if cb < math.cos(umax) or cb <= 0.0:
        return max(math.acos(min(1.0, max(-1.0, cb))) - umax, 1e-12)
    return 0.0


@njit(cache=True, error_model="numpy", inline="always")
def _rows(p, x):
    """Violation and the base-frame rows (v part, ω part) of q1, q2, q3, q4, q5, q6, q7 (A.124)."""
    l1, l2, l3, l4, l6, l8 = p[0], p[1], p[2], p[3], p[4], p[5]
    sl, sr = p[6], p[7]
    h = p[8] * l4
    j6 = (x[6], x[7], x[8])
    k6 = (x[9], x[10], x[11])
    # tips (A.105), (A.106) in each linkage's own frame
    t1 = (x[0] - l8 * j6[0], x[1] - l8 * j6[1], x[2] - l8 * j6[2])
    t2 = (x[0] + l8 * j6[0], x[1] + l8 * j6[1], x[2] + l8 * j6[2])
    X1, Y1, Z1 = t1[0], t1[1] + l6, t1[2] - h
    X2, Y2, Z2 = -t2[0], l6 - t2[1], t2[2] - h
    g1, rho1, qr1, w1, a1, b1 = _five_bar(l1, l2, l3, sl, sr, X1, Y1, Z1)
    g2, rho2, qr2, w2, a2, b2 = _five_bar(l1, l2, l3, sl, sr, X2, Y2, Z2)
    # forearm axes k3, k'3 (the plane normals) in the base frame; U-joint bends (A.100)
    k3 = (0.0, -Z1 / rho1, Y1 / rho1)
    k3b = (0.0, Z2 / rho2, Y2 / rho2)  # e^{πk×} (0, −sin q4, cos q4)
    viol = max(g1, g2)
    if p[11] >= 1.0:
        viol = max(viol, _bend_violation(-_dot(k3, j6), p[9]))
    if p[11] >= 2.0:
        viol = max(viol, _bend_violation(_dot(k3b, j6), p[9]))
    # five-bar 1: q̇ = J1 (v + l8 j6 × ω): ω part l8 (row × j6)
    r1 = (w1, a1, b1)
    # five-bar 2: q̇ = J2 e^{−πk×} (v − l8 j6 × ω)
    r2 = ((-w2[0], -w2[1], w2[2]), (-a2[0], -a2[1], a2[2]), (-b2[0], -b2[1], b2[2]))
    # q7 = θ4 (A.115)–(A.123): θ̇4 = e·(ω − ω3), e = (k3 − c k6)/(1 − c²) the k3-component in the
    # basis (k3, k4, k6); ω3 = q̇1 i + ψ̇ k3 (T5 T3), ψ the right forearm's in-plane angle
    c = _dot(k3, k6)
    s2 = 1.0 - c * c
    e = ((k3[0] - c * k6[0]) / s2, (k3[1] - c * k6[1]) / s2, (k3[2] - c * k6[2]) / s2)
    fx = X1 - (l1 + l2 * math.cos(qr1))
    fy = rho1 - l2 * math.sin(qr1)
    cq = l2 * math.cos(qr1)
    sq = l2 * math.sin(qr1)
    inv = 1.0 / (l3 * l3)
    # ψ̇ = (fx (ρ̇ − l2 cos q q̇) − fy (Ẋ + l2 sin q q̇)) / l3², ρ̇ = (Y Ẏ + Z Ż)/ρ, q̇ = b1·Q̇
    g = ((fx * (-cq * b1[0]) - fy * (1.0 + sq * b1[0])) * inv,
         (fx * (Y1 / rho1 - cq * b1[1]) - fy * sq * b1[1]) * inv,
         (fx * (Z1 / rho1 - cq * b1[2]) - fy * sq * b1[2]) * inv)
    m = (e[0] * w1[0] + g[0], e[0] * w1[1] + g[1], e[0] * w1[2] + g[2])
    mx = _cross(m, j6)
    r7v = (-m[0], -m[1], -m[2])
    r7w = (e[0] - l8 * mx[0], e[1] - l8 * mx[1], e[2] - l8 * mx[2])
    return viol, r1, r2, r7v, r7w, j6, k6


@njit(cache=True, error_model="numpy", inline="always")
def _put(out, r, av, aw, j6, k6, frame, pen):
    """Row r of the design matrix from base-frame v and ω coefficient rows."""
    i6 = _cross(j6, k6)
    if frame != 0.0:
        out[r, 0] = _dot(av, i6)
        out[r, 1] = _dot(av, j6)
        out[r, 2] = _dot(av, k6)
    else:
        out[r, 0] = av[0]
        out[r, 1] = av[1]
        out[r, 2] = av[2]
    if pen:
        out[r, 3] = _dot(aw, i6)
        out[r, 4] = _dot(aw, k6)
    elif frame != 0.0:
        out[r, 3] = _dot(aw, i6)
        out[r, 4] = _dot(aw, j6)
        out[r, 5] = _dot(aw, k6)
    else:
        out[r, 3] = aw[0]
        out[r, 4] = aw[1]
        out[r, 5] = aw[2]


@njit(cache=True, error_model="numpy")
def _jacobian(p, x, out):
    viol, r1, r2, r7v, r7w, j6, k6 = _rows(p, x)
    if viol > 0.0:
        return viol
    l8 = p[5]
    frame = p[10]
    for r in range(3):
        a = r1[r]
        _put(out, r, a, _cross((l8 * a[0], l8 * a[1], l8 * a[2]), j6), j6, k6, frame, False)
    for r in range(1, 3):  # q5, q6 (the passive waist q4's row is dropped)
        b = r2[r]
        _put(out, r + 2, b, _cross((-l8 * b[0], -l8 * b[1], -l8 * b[2]), j6), j6, k6, frame, False)
    _put(out, 5, r7v, r7w, j6, k6, frame, False)
    return 0.0


@njit(cache=True, error_model="numpy")
def _pen_jacobian(p, x, out):
    viol, r1, r2, r7v, r7w, j6, k6 = _rows(p, x)
    if viol > 0.0:
        return viol
    l8 = p[5]
    frame = p[10]
    for r in range(3):
        a = r1[r]
        _put(out, r, a, _cross((l8 * a[0], l8 * a[1], l8 * a[2]), j6), j6, k6, frame, True)
        b = r2[r]
        _put(out, r + 3, b, _cross((-l8 * b[0], -l8 * b[1], -l8 * b[2]), j6), j6, k6, frame, True)
    return 0.0


# ---------------------------------------------------------------------------------------------
# numpy references


def _five_bar3(rob: "TwinPantograph") -> FiveBar3:
    """The robot's (symmetric) five-bar as a :class:`FiveBar3` (its l4, l5 are the left distal, proximal links)."""
    return FiveBar3(l1=rob.l1, l2=rob.l2, l3=rob.l3, l4=rob.l3, l5=rob.l2, left=rob.left, right=rob.right)


def _origins(rob: "TwinPantograph") -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Base-frame origins of the two linkages' frames (A.91), (A.92), with the l4 reading."""
    h = rob.l4_sign * rob.l4
    return np.array([0.0, -rob.l6, h]), np.array([0.0, rob.l6, h])


def _to_local(rob, which: int, P: ArrayLike) -> NDArray[np.float64]:
    o1, o2 = _origins(rob)
    P = np.asarray(P, dtype=np.float64)
    return P - o1 if which == 1 else _RZ_PI.T @ (P - o2)


def _to_base(rob, which: int, p: ArrayLike) -> NDArray[np.float64]:
    o1, o2 = _origins(rob)
    p = np.asarray(p, dtype=np.float64)
    return p + o1 if which == 1 else _RZ_PI @ p + o2


def _forearm_frame(rob, which: int, q3: ArrayLike) -> tuple[NDArray[np.float64], ...]:
    """(C3 = [i3 j3 k3], shoulder point q0, elbow q2, tip) of a linkage's right arm, base frame.

    Frames of (A.1)–(A.4): i3 along the right forearm (elbow → tip), k3 the normal of the
    linkage's plane, j3 = k3 × i3; q0 the right shoulder actuator (on the waist axis).
    """
    l1, l2 = rob.l1, rob.l2
    qw, _, qr = q3
    c, s = math.cos(qw), math.sin(qw)
    R = np.eye(3) if which == 1 else _RZ_PI

    def sp(px: float, py: float) -> NDArray[np.float64]:  # a point of the plane → base
        return _to_base(rob, which, [px, py * c, py * s])

    q0 = sp(l1, 0.0)
    q2 = sp(l1 + l2 * math.cos(qr), l2 * math.sin(qr))
    return R, q0, q2, np.array([0.0, -s, c]), np.array([0.0, c, s]), sp


def twin_pantograph_ik(rob: "TwinPantograph", pose: ArrayLike, C6: ArrayLike | None = None
                       ) -> tuple[float, NDArray[np.float64]]:
    """(distance outside the arms' reach, q = (q1, …, q7)) at a pose (A.105)–(A.108).

    The distance is the five-bars' own (cm outside an arm's annulus); the U-joint rule is the
    kernel's. q7 = θ4 is the angle from j3 to k4 = k3 × k6/‖·‖ about k3 (A.107), (A.108).
    ``C6``: the pen frame itself instead of the pose's angles (then only pose[:3] is used).
    """
    x = np.asarray(pose, dtype=np.float64)
    C6 = pen_frame(*x[3:6]) if C6 is None else np.asarray(C6, dtype=np.float64)
    j6, k6 = C6[:, 1], C6[:, 2]
    fb = _five_bar3(rob)
    d1, qa = inverse_kinematics_3dof(fb, _to_local(rob, 1, x[:3] - rob.l8 * j6))  # (A.105)
    d2, qb = inverse_kinematics_3dof(fb, _to_local(rob, 2, x[:3] + rob.l8 * j6))  # (A.106)
    q = np.r_[qa, qb, 0.0]
    if max(d1, d2) > 0.0:
        return max(d1, d2), q
    i3, j3, k3 = _c3(rob, qa, x[:3] - rob.l8 * j6)
    k4 = np.cross(k3, k6)
    k4 /= np.linalg.norm(k4)  # (A.107)
    q[6] = math.atan2(-k4 @ i3, k4 @ j3)  # (A.108): k4 = −sin θ4 i3 + cos θ4 j3
    return 0.0, q


def _c3(rob, q3: NDArray[np.float64], tip: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    """(i3, j3, k3) of five-bar 1's right forearm (A.4) at actuator angles q3 and base tip."""
    _, _, q2, n, _, _ = _forearm_frame(rob, 1, q3)
    i3 = (tip - q2) / np.linalg.norm(tip - q2)
    return i3, np.cross(n, i3), n


def twin_pantograph_dk(rob: "TwinPantograph", q: ArrayLike, assembly: tuple[float, float] = (1.0, 1.0)
                       ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(pen centre q6, pen frame C6) from all seven joint angles (A.88)–(A.104).

    The tips come from each linkage's direct kinematics (A.91), (A.92) (``assembly``: each
    linkage's, as in :func:`~isocull.robots.five_bar_3dof.direct_kinematics_3dof`), the pen axis
    from (A.99), the wrist as (A.101)–(A.104): k4 from θ4 = q7, k5 = k6 = j6 × k4/‖·‖, and
    q6 = Q3 + l8 j6 (A.95), (A.96). Raises ValueError if the tips are not 2·l8 apart (q4 of a
    passive waist must first be solved), or (A.100) fails.
    """
    q = np.asarray(q, dtype=np.float64)
    fb = _five_bar3(rob)
    t1 = _to_base(rob, 1, direct_kinematics_3dof(fb, q[0:3], assembly[0]))
    t2 = _to_base(rob, 2, direct_kinematics_3dof(fb, q[3:6], assembly[1]))
    d = t2 - t1
    L = float(np.linalg.norm(d))
    if abs(L - 2 * rob.l8) > 1e-9 * max(1.0, L):
        raise ValueError(f"the tips are {L:.6g} apart, not 2 l8 = {2 * rob.l8:.6g}")
    j6 = d / L  # (A.99)
    i3, j3, k3 = _c3(rob, q[0:3], t1)
    if -(k3 @ j6) <= 0.0:  # j4 = −k3 (A.93)
        raise ValueError("(A.100) fails: j4ᵀ j6 ≤ 0")
    k4 = -math.sin(q[6]) * i3 + math.cos(q[6]) * j3
    k6 = np.cross(j6, k4)
    k6 /= np.linalg.norm(k6)  # (A.101), k5 = k6
    return t1 + rob.l8 * j6, np.column_stack([np.cross(j6, k6), j6, k6])


def _serial_inverse(k0, k3, q0, q2, q3):
    """T3 (A.113): the inverse of the 3-DOF elbow's serial Jacobian."""
    return np.linalg.inv(np.column_stack([np.cross(k0, q3 - q0), np.cross(k3, q3 - q0), np.cross(k3, q3 - q2)]))


def _t7(rob, q3, tip_local) -> NDArray[np.float64]:
    """T7 = T⁻¹ (A.28) with V, V' of (A.40), (A.41), from the planar points (A.29)–(A.33)."""
    l1, l2 = rob.l1, rob.l2
    _, ql, qr = q3
    p1 = np.array([l1, 0.0])
    p2 = p1 + l2 * np.array([math.cos(qr), math.sin(qr)])
    p3 = np.array([tip_local[0], math.hypot(tip_local[1], tip_local[2])])
    p5 = np.array([-l1, 0.0])
    p4 = p5 + l2 * np.array([math.cos(ql), math.sin(ql)])  # l5 = l2

    def kx(a, b):
        return a[0] * b[1] - a[1] * b[0]

    den = kx(p4 - p2, p4 - p3)
    V = kx(p4 - p3, p5 - p4) / den
    Vp = 2 * l1 * (p4 - p3)[1] / den - V
    return np.array([[1.0, 0.0, 0.0], [0.0, -Vp / V, 1.0 / V], [0.0, 1.0, 0.0]])


def twin_pantograph_jacobian(rob: "TwinPantograph", pose: ArrayLike) -> NDArray[np.float64]:
    """J (7 × 6) of (A.124) = T6 T4 T2 T1, q̇ = J [v; ω] in the base frame (numpy reference).

    Built from the printed transformations: T1 (A.110), T3, T'3 (A.113), (A.114), T7, T'7
    ((A.28) with (A.40), (A.41)), T5 (A.117), T8 (A.121). Rows q1 … q7; drop row 4 for §7.2.
    """
    x = np.asarray(pose, dtype=np.float64)
    dist, q = twin_pantograph_ik(rob, x)
    if dist > 0.0:
        raise ValueError(f"pose {x.tolist()} is unreachable ({dist:.3g} cm)")
    C6 = pen_frame(*x[3:6])
    j6, k6 = C6[:, 1], C6[:, 2]
    l8 = rob.l8
    S = np.array([[0, -j6[2], j6[1]], [j6[2], 0, -j6[0]], [-j6[1], j6[0], 0]])
    I3, Z3 = np.eye(3), np.zeros((3, 3))
    T1 = np.block([[I3, l8 * S], [I3, -l8 * S], [Z3, I3]])  # (A.110)
    tips = (x[:3] - l8 * j6, x[:3] + l8 * j6)
    T3s, T7s, k3s = [], [], []
    for which, qs, tip in ((1, q[0:3], tips[0]), (2, q[3:6], tips[1])):
        R, q0, q2, n, _, _ = _forearm_frame(rob, which, qs)
        k0 = R @ np.array([1.0, 0.0, 0.0])  # the waist axis
        k3 = R @ n
        T3s.append(_serial_inverse(k0, k3, q0, q2, tip))
        T7s.append(_t7(rob, qs, _to_local(rob, which, tip)))
        k3s.append((k0, k3))
    T2 = np.zeros((9, 9))
    T2[0:3, 0:3], T2[3:6, 3:6], T2[6:9, 6:9] = T3s[0], T3s[1], I3  # (A.112)
    k0, k3 = k3s[0]
    T5 = np.column_stack([k0, k3, k3])  # (A.117)
    T4 = np.eye(9)
    T4[6:9, 0:3] = -T5  # (A.116)
    k4 = np.cross(k3, k6)
    k4 /= np.linalg.norm(k4)  # (A.107)
    T8 = np.linalg.inv(np.column_stack([k3, k4, k6]))  # (A.121), k5 = k6
    T6 = np.zeros((7, 9))
    T6[0:3, 0:3], T6[3:6, 3:6], T6[6, 6:9] = T7s[0], T7s[1], T8[0]  # (A.120)
    return T6 @ T4 @ T2 @ T1  # (A.124)


@dataclass(frozen=True)
class TwinPantograph(RobotBase):
    """Twin-Pantograph (Fig 7.2; see the module docstring); lengths in cm, angles in radians."""

    l1: float = 3.0
    l2: float = 16.0
    l3: float = 22.0
    l4: float = 2.0
    l6: float = 3.0
    l8: float = 3.0
    left: float = 1.0
    right: float = -1.0
    l4_sign: float = 0.0
    ujoint_max: float = math.pi / 2
    frame: float = 1.0
    bend_rule: float = 2.0

    name: ClassVar[str] = "twin-pantograph"
    pose: ClassVar[tuple[str, ...]] = ("x", "y", "z", "tip", "sweep", "roll")
    pose_extra: ClassVar[tuple[str, ...]] = ("j6x", "j6y", "j6z", "k6x", "k6y", "k6z")
    matrices: ClassVar[dict[str, MatrixSpec]] = {
        "jacobian": MatrixSpec(6, 6, _jacobian, "(q̇1, q̇2, q̇3, q̇5, q̇6, q̇7) = J [v; ω], q4 passive (A.124); f = Jᵀ τ",
                               "parallel"),
        "pen_jacobian": MatrixSpec(6, 5, _pen_jacobian, "(q̇1 … q̇6) = J (v, ω_i, ω_k), q7 passive (§7.3); f = Jᵀ τ",
                                   "parallel"),
    }

    @classmethod
    def prepare_poses(cls, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """j6 and k6 (the 2nd and 3rd columns of C6 = P C_B Pᵀ) of each pose."""
        tip, sweep, roll = points[:, 3], points[:, 4], points[:, 5]
        xy = rotation_columns_xy(tip, sweep, roll)  # C_B[:, 0], C_B[:, 1] as (c00, c01, c10, c11, c20, c21)
        st = np.sin(tip)
        cb2 = (st * np.cos(sweep), st * np.sin(sweep), np.cos(tip))  # C_B[:, 2]
        cb1 = (xy[:, 1], xy[:, 3], xy[:, 5])
        # C6[:, 1] = P C_B Pᵀ j = P C_B k; C6[:, 2] = P C_B Pᵀ k = −P C_B j; P (a, b, c) = (a, c, −b)
        out = np.empty((points.shape[0], 6))
        out[:, 0], out[:, 1], out[:, 2] = cb2[0], cb2[2], -cb2[1]
        out[:, 3], out[:, 4], out[:, 5] = -cb1[0], -cb1[2], cb1[1]
        return out
