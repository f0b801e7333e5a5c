"""The Twin-Pantograph (§7.2, §7.3, App. A.13–A.15): kinematics, both Jacobians, reachability, culling."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isocull.api import cull, exhaustive
from isocull.robots import get_robot
from isocull.robots.twin_pantograph import (TwinPantograph, pen_frame, twin_pantograph_dk, twin_pantograph_ik,
                                            twin_pantograph_jacobian)
from isocull.study import Problem, parse_study


ACTIVE_6DOF = [0, 1, 2, 4, 5, 6]  # §7.2: q4 passive


def _random_design(rng: np.random.Generator, **kw) -> TwinPantograph:
    d = dict(l1=rng.uniform(1, 5), l2=rng.uniform(10, 25), l3=rng.uniform(15, 30), l4=rng.uniform(1, 10),
             l6=rng.uniform(1, 8), l8=rng.uniform(1, 8), l4_sign=float(rng.choice([-1.0, 0.0, 1.0])), frame=0.0)
    return TwinPantograph(**{**d, **kw})


def _random_pose(rng: np.random.Generator) -> np.ndarray:
    return np.r_[rng.uniform(-8, 8), rng.uniform(-5, 5), rng.uniform(20, 30), rng.uniform(0, 0.8),
                 rng.uniform(0, 2 * math.pi), rng.uniform(-0.6, 0.6)]


def _reachable(rng, n, **kw):
    """n (robot, pose) pairs the kernel calls reachable."""
    out = []
    while len(out) < n:
        rob, x = _random_design(rng, **kw), _random_pose(rng)
        if rob.matrix("jacobian", x)[1] == 0.0:
            out.append((rob, x))
    return out


def _rot(w: np.ndarray) -> np.ndarray:
    """exp([w]×) by Rodrigues' formula."""
    t = float(np.linalg.norm(w))
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]) / t
    return np.eye(3) + math.sin(t) * K + (1 - math.cos(t)) * K @ K


def _fd_jacobian(rob, x, h=1e-6):
    """∂q/∂(q6, ω) of the IK (A.105)–(A.108) by central differences, ω a base-frame rotation C ← exp(ω×) C."""
    C = pen_frame(*x[3:])
    J = np.empty((7, 6))
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        J[:, k] = (twin_pantograph_ik(rob, x[:3] + e, C)[1] - twin_pantograph_ik(rob, x[:3] - e, C)[1]) / (2 * h)
        J[:, 3 + k] = (twin_pantograph_ik(rob, x[:3], _rot(e) @ C)[1] - twin_pantograph_ik(rob, x[:3], _rot(-e) @ C)[1]) / (2 * h)
    return J


def test_pen_frame_puts_the_solid_angle_on_the_j_axis():
    """C6 = P C_B Pᵀ: identity at zero angles, j6 tipped by `tip` from j; the kernel's j6, k6 columns agree."""
    rng = np.random.default_rng(0)
    np.testing.assert_allclose(pen_frame(0.0, 0.3, 0.0), np.eye(3), atol=1e-15)
    pts = np.array([_random_pose(rng) for _ in range(20)])
    extra = TwinPantograph.prepare_poses(pts)
    for x, e in zip(pts, extra):
        C = pen_frame(*x[3:])
        assert C[1, 1] == pytest.approx(math.cos(x[3]), abs=1e-14)
        np.testing.assert_allclose(C.T @ C, np.eye(3), atol=1e-14)
        np.testing.assert_allclose(e, np.r_[C[:, 1], C[:, 2]], atol=1e-14)


def test_kernels_match_the_product_of_the_printed_transformations():
    """jacobian = (A.124) without the q4 row; pen_jacobian = rows q1–q6 on (v, ω·i6, ω·k6); the frame option."""
    rng = np.random.default_rng(1)
    for rob, x in _reachable(rng, 40):
        R = twin_pantograph_jacobian(rob, x)
        scale = np.abs(R).max()
        J = rob.matrix("jacobian", x)[0]
        np.testing.assert_allclose(J, R[ACTIVE_6DOF], atol=1e-10 * scale)
        C = pen_frame(*x[3:])
        Jp = rob.matrix("pen_jacobian", x)[0]
        np.testing.assert_allclose(Jp, np.column_stack([R[:6, :3], R[:6, 3:] @ C[:, 0], R[:6, 3:] @ C[:, 2]]),
                                   atol=1e-10 * scale)
        ee = TwinPantograph(**{**rob.__dict__, "frame": 1.0})
        D = np.zeros((6, 6))
        D[:3, :3] = D[3:, 3:] = C
        np.testing.assert_allclose(ee.matrix("jacobian", x)[0], J @ D, atol=1e-10 * scale)
        np.testing.assert_allclose(ee.matrix("pen_jacobian", x)[0], np.column_stack([Jp[:, :3] @ C, Jp[:, 3:]]),
                                   atol=1e-10 * scale)


def test_jacobians_match_finite_differences_of_the_inverse_kinematics():
    """Both matrices against ∂q/∂(q6, ω) of (A.105)–(A.108) at random designs and reachable poses (rel. < 1e-6)."""
    rng = np.random.default_rng(2)
    worst = 0.0
    for rob, x in _reachable(rng, 40):
        F = _fd_jacobian(rob, x)
        J = rob.matrix("jacobian", x)[0]
        worst = max(worst, np.abs(J - F[ACTIVE_6DOF]).max() / np.abs(J).max())
        C = pen_frame(*x[3:])
        Jp = rob.matrix("pen_jacobian", x)[0]
        Fp = np.column_stack([F[:6, :3], F[:6, 3:] @ C[:, 0], F[:6, 3:] @ C[:, 2]])
        worst = max(worst, np.abs(Jp - Fp).max() / np.abs(Jp).max())
        # the pen's roll moves no five-bar joint (q7 passive in §7.3)
        assert np.abs(F[:6, 3:] @ C[:, 1]).max() < 1e-6 * np.abs(F).max()
    assert worst < 1e-6


def test_direct_kinematics_inverts_the_inverse_kinematics():
    """DK (A.88)–(A.104) of IK (A.105)–(A.108) returns the pose's q6 and C6."""
    rng = np.random.default_rng(3)
    for rob, x in _reachable(rng, 40):
        _, q = twin_pantograph_ik(rob, x)
        fb_assembly = (1.0, 1.0)
        from isocull.robots.five_bar_3dof import assembly_of
        from isocull.robots.twin_pantograph import _five_bar3, _to_local

        C = pen_frame(*x[3:])
        fb_assembly = (assembly_of(_five_bar3(rob), _to_local(rob, 1, x[:3] - rob.l8 * C[:, 1])),
                       assembly_of(_five_bar3(rob), _to_local(rob, 2, x[:3] + rob.l8 * C[:, 1])))
        p, C6 = twin_pantograph_dk(rob, q, fb_assembly)
        np.testing.assert_allclose(p, x[:3], atol=1e-9)
        np.testing.assert_allclose(C6, C, atol=1e-9)
    rob, x = _reachable(rng, 1)[0]
    q = twin_pantograph_ik(rob, x)[1]
    q[3] += 0.1  # a waist angle that does not close the pen
    with pytest.raises(ValueError, match="apart"):
        twin_pantograph_dk(rob, q)


def _mirror(x: np.ndarray, axis: int) -> np.ndarray:
    """The pose mirrored about the jk (axis 0: x → −x) or ik (axis 1: y → −y, pen reversed) plane."""
    d = pen_frame(*x[3:])[:, 1]
    if axis == 0:
        p, d = x[:3] * [-1, 1, 1], d * [-1, 1, 1]
    else:
        p, d = x[:3] * [1, -1, 1], -(d * [1, -1, 1])  # the tips swap, so the pen axis turns round
    tip = math.acos(max(-1.0, min(1.0, d[1])))
    sweep = math.atan2(-d[2], d[0])  # Pᵀ d = (st cs, st ss, ct)
    return np.r_[p, tip, sweep, 0.0]


# joint permutations of the two mirrors (5-DOF pen: rows q1…q6)
MIRROR_ROWS = {0: [0, 2, 1, 3, 5, 4], 1: [3, 5, 4, 0, 2, 1]}


@pytest.mark.parametrize("axis", [0, 1])
def test_pen_is_symmetric_about_the_jk_and_ik_planes(axis):
    """§7.3: mirrors about jk (q2↔q3, q5↔q6) and ik (q1↔q4, q2↔q6, q3↔q5) permute the pen Jacobian's rows
    (up to sign, task axes up to sign) and keep the scaled GII's singular values (S_J (Q1,1,1,Q1,1,1))."""
    rng = np.random.default_rng(10 + axis)
    n = 0
    while n < 25:
        rob = _random_design(rng, frame=1.0)
        x = _random_pose(rng)
        x[5] = 0.0
        xm = _mirror(x, axis)
        J, d = rob.matrix("pen_jacobian", x)
        Jm, dm = rob.matrix("pen_jacobian", xm)
        assert (d > 0) == (dm > 0)
        if d > 0:
            continue
        n += 1
        np.testing.assert_allclose(np.abs(Jm), np.abs(J[MIRROR_ROWS[axis]]), rtol=1e-7, atol=1e-9 * np.abs(J).max())
        sj = np.diag([1.6, 1, 1, 1.6, 1, 1])
        st = np.diag(1 / np.array([1, 1, 1.5, 3.6, 3.9]))
        s = np.linalg.svd(sj @ J @ st, compute_uv=False)
        sm = np.linalg.svd(sj @ Jm @ st, compute_uv=False)
        np.testing.assert_allclose(sm, s, rtol=1e-8)


def test_six_dof_is_not_symmetric_about_the_jk_plane():
    """§7.2: the wrist q7 works relative to a forearm, so the full workspace is needed."""
    rng = np.random.default_rng(12)
    diffs = []
    for rob, x in _reachable(rng, 10, frame=1.0):
        x = x.copy()
        x[5] = 0.0
        xm = _mirror(x, 0)
        s = np.linalg.svd(rob.matrix("jacobian", x)[0], compute_uv=False)
        sm = np.linalg.svd(rob.matrix("jacobian", xm)[0], compute_uv=False)
        diffs.append(np.abs(s - sm).max() / s.max())
    assert max(diffs) > 1e-3


def test_reachability_rules():
    """An arm out of reach: cm outside its annulus; a U-joint beyond ujoint_max or (A.100): radians beyond it."""
    rob = TwinPantograph()  # Table 7.2's optimum, l8 = l6
    x = np.array([0.0, 0.0, 25.0, 0.0, 0.0, 0.0])
    assert rob.matrix("jacobian", x)[1] == 0.0
    far = np.array([0.0, 0.0, 45.0, 0.0, 0.0, 0.0])  # tips at (0, 0, 45) in each linkage: d = √(45² + 3²)
    d = math.hypot(45.0, 3.0) - (16 + 22)
    assert rob.matrix("jacobian", far)[1] == pytest.approx(d, rel=1e-12)
    assert rob.matrix("pen_jacobian", far)[1] == pytest.approx(d, rel=1e-12)
    # tipping the pen by t about k (j6 = (sin t, cos t, 0)) lifts each tip's plane off the vertical:
    # local tip (·, l6 (1 − cos t), 25), normal k3 = (0, −25, Y)/ρ, bend β = acos(−k3·j6) = acos(25 cos t / ρ)
    def bend(t):
        y = 3.0 * (1 - math.cos(t))
        return math.acos(25.0 * math.cos(t) / math.hypot(y, 25.0))

    lim = TwinPantograph(ujoint_max=math.radians(60))
    for t in (0.5, 1.2, 1.5):
        x = np.array([0.0, 0.0, 25.0, t, 0.0, 0.0])
        assert lim.matrix("jacobian", x)[1] == pytest.approx(max(0.0, bend(t) - math.radians(60)), abs=1e-12)
        assert lim.matrix("pen_jacobian", x)[1] == lim.matrix("jacobian", x)[1]
        assert rob.matrix("jacobian", x)[1] == 0.0  # (A.100): below 90°
    # (A.100) is strict: beyond a 90° bend the pose is unreachable, by the excess angle
    t = math.pi / 2 + 0.05
    x = np.array([0.0, 0.0, 25.0, t, 0.0, 0.0])
    assert rob.matrix("jacobian", x)[1] == pytest.approx(bend(t) - math.pi / 2, rel=1e-9)
    assert rob.matrix("pen_jacobian", x)[1] == pytest.approx(bend(t) - math.pi / 2, rel=1e-9)


def test_registered():
    cls = get_robot("twin-pantograph")
    assert cls is TwinPantograph and cls.pose == ("x", "y", "z", "tip", "sweep", "roll")
    assert set(cls.matrices) == {"jacobian", "pen_jacobian"}
    assert (cls.spec("jacobian").rows, cls.spec("jacobian").cols) == (6, 6)
    assert (cls.spec("pen_jacobian").rows, cls.spec("pen_jacobian").cols) == (6, 5)


def _random_problem(seed: int, matrix: str) -> dict:
    """A small study; short arms leave some poses out of reach, a U-joint limit others."""
    rng = np.random.default_rng(seed)

    def vals(lo, hi, n):
        return {"values": [float(v) for v in np.round(rng.uniform(lo, hi, int(rng.integers(1, n + 1))), 1)]}

    axes = {"l1": vals(1, 5, 2), "l2": vals(10, 20, 2), "l3": vals(15, 25, 2), "l6": vals(2, 8, 2), "Q1": vals(0.6, 2.0, 2)}
    joint = ["Q1", 1, 1, 1, 1, 0.03] if matrix == "jacobian" else ["Q1", 1, 1, "Q1", 1, 1]
    task = [1, 1, 1.5, 3.6, 0.5, 3.9] if matrix == "jacobian" else [1, 1, 1.5, 3.6, 3.9]
    ws = {"x": {"min": -6, "max": 6, "step": 6.0}, "y": {"min": -4, "max": 4, "step": 4.0},
          "z": {"min": 20, "max": 30, "step": 5.0}}
    ws["roll"] = {"min": -20, "max": 20, "step": 20, "deg": True} if matrix == "jacobian" else {"value": 0.0}
    return {
        "robot": "twin-pantograph", "matrix": matrix,
        "robot_parameters": {"ujoint_max": math.radians(float(rng.choice([30, 40, 90])))},
        "design": {"axes": axes, "derived": {"l8": "l6"}},
        "workspace": {"axes": ws, "solid_angle": {"tip": "tip", "sweep": "sweep", "tip_max_deg": 35, "N": 2}},
        "scaling": {"task": task, "joint": joint},
        "search": {"truncate": bool(rng.random() < 0.7), "block": int(rng.choice([1, 5, 4096])),
                   "certificates": bool(rng.random() < 0.7), "chunk": int(rng.choice([3, 1 << 20]))},
    }


@pytest.mark.parametrize("matrix", ["jacobian", "pen_jacobian"])
@pytest.mark.parametrize("seed", range(12))
def test_culling_equals_exhaustive(seed, matrix):
    """6 × 6 and 6 × 5 problems with unreachable poses: culling returns exhaustive search's design and GII."""
    problem = Problem.from_study(parse_study(_random_problem(seed, matrix)))
    a = cull(problem)
    b = exhaustive(problem)
    assert a.status == b.status
    assert a.design_index == b.design_index
    assert a.value == b.value
    assert a.x_min == b.x_min and a.x_max == b.x_max


def test_random_problems_reach_the_unreachable_rule():
    unreachable = nonzero = 0
    for matrix in ("jacobian", "pen_jacobian"):
        for seed in range(12):
            r = exhaustive(Problem.from_study(parse_study(_random_problem(seed, matrix))))
            unreachable += r.unreachable > 0
            nonzero += r.value > 0
    assert unreachable >= 6 and nonzero >= 6
