"""The Inoue platform (A.78–A.87): kernel vs the literal equations, finite differences, symmetry, culling."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isocull.api import cull, exhaustive
from isocull.model.orientation import rotation
from isocull.robots import get_robot, known_robots
from isocull.robots.inoue import MIRROR_ACTUATORS, Inoue, inoue_ik, inoue_jacobian
from isocull.study import Problem, parse_study


POSTURES = [(1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)]


def _random_design(rng: np.random.Generator, left: float = 1.0, right: float = -1.0) -> Inoue:
    """A design of Table 7.4's kind (l1–l7, η1, η2), widened a little."""
    l1 = rng.uniform(0.5, 6.0)
    l2, l3 = rng.uniform(12.0, 22.0), rng.uniform(20.0, 30.0)
    l4, l5 = rng.uniform(1.0, 9.0, 2) * rng.choice([-1.0, 1.0])
    l6, l7 = rng.uniform(0.5, 6.0, 2)
    e1, e2 = np.radians(rng.uniform(90.0, 150.0)), np.radians(rng.uniform(100.0, 175.0))
    return Inoue(l1=l1, l2=l2, l3=l3, l4=l4, l5=l5, l6=l6, l7=l7, eta1=e1, eta2=e2, left=left, right=right)


def _random_pose(rng: np.random.Generator) -> np.ndarray:
    return np.r_[rng.uniform(-8, 8), rng.uniform(-5, 5), rng.uniform(20, 30), rng.uniform(0, 0.55),
                 rng.uniform(0, 2 * math.pi), rng.uniform(-0.55, 0.55)]


def _reachable(rng: np.random.Generator, left: float = 1.0, right: float = -1.0) -> tuple[Inoue, np.ndarray]:
    while True:
        rob, x = _random_design(rng, left, right), _random_pose(rng)
        if inoue_ik(rob, x)[0] == 0.0:
            return rob, x


def _small_rotation(w: np.ndarray) -> np.ndarray:
    """exp([w]×) by Rodrigues' formula."""
    t = float(np.linalg.norm(w))
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]) / t
    return np.eye(3) + math.sin(t) * K + (1 - math.cos(t)) * K @ K


@pytest.mark.parametrize("posture", POSTURES)
def test_kernel_matches_the_literal_equations_and_finite_differences(posture):
    """J of the kernel = Diag(T3, T3', T3'') J_Stew (A.87) as printed = ∂q/∂(q_p, ω) of the IK (A.78, A.18, A.19)."""
    rng = np.random.default_rng(1 + POSTURES.index(posture))
    worst = 0.0
    for _ in range(40):
        rob, x = _reachable(rng, *posture)
        J, dist = rob.matrix("jacobian", x)
        assert dist == 0.0
        np.testing.assert_allclose(J, inoue_jacobian(rob, x), rtol=1e-10, atol=1e-13 * np.abs(J).max())
        h = 1e-6
        C = rotation(*x[3:])
        Jfd = np.empty((6, 6))
        for k in range(3):
            e = np.zeros(6)
            e[k] = h
            Jfd[:, k] = (inoue_ik(rob, x + e)[1] - inoue_ik(rob, x - e)[1]) / (2 * h)
            w = np.zeros(3)
            w[k] = h
            Jfd[:, 3 + k] = (inoue_ik(rob, x, _small_rotation(w) @ C)[1]
                             - inoue_ik(rob, x, _small_rotation(-w) @ C)[1]) / (2 * h)
        err = np.abs(J - Jfd).max() / np.abs(J).max()
        worst = max(worst, err)
    assert worst < 1e-6


def test_mirror_symmetry_about_the_jk_plane():
    """x → −x (with the mirrored orientation) gives q' = π − q permuted q1↔q2, q3↔q6, q4↔q5; σ(J) is unchanged."""
    rng = np.random.default_rng(7)
    for _ in range(30):
        rob, x = _reachable(rng)
        xm = np.r_[-x[0], x[1], x[2], x[3], math.pi - x[4], -x[5]]  # M C M = C(θ1, π − θ2, −θ0)
        dm, qm = inoue_ik(rob, xm)
        assert dm == 0.0
        np.testing.assert_allclose(qm[list(MIRROR_ACTUATORS)], math.pi - inoue_ik(rob, x)[1], atol=1e-11)
        s = np.linalg.svd(rob.matrix("jacobian", x)[0], compute_uv=False)
        sm = np.linalg.svd(rob.matrix("jacobian", xm)[0], compute_uv=False)
        np.testing.assert_allclose(sm, s, rtol=1e-9)


def test_unreachable_poses_return_the_annulus_gap():
    """A vertex outside an arm's annulus [|l2 − l3|, l2 + l3] makes the pose unreachable; the kernel returns the largest gap."""
    rng = np.random.default_rng(3)
    hits = 0
    for _ in range(300):
        base = _random_design(rng)
        short = float(rng.uniform(0.55, 1.1))  # arms between 55 % and 110 % of what the pose needs
        x = _random_pose(rng)
        rob = Inoue(**{**base.__dict__, "l2": base.l2 * short, "l3": base.l3 * short})
        B, O, _ = rob.geometry()
        vert = x[:3] + O @ rotation(*x[3:]).T
        d = np.linalg.norm(np.repeat(vert, 2, axis=0) - B, axis=1)
        expect = max(0.0, float(np.max(d - (rob.l2 + rob.l3))), float(np.max(abs(rob.l2 - rob.l3) - d)))
        _, dist = rob.matrix("jacobian", x)
        assert dist == pytest.approx(expect, abs=1e-11)
        assert inoue_ik(rob, x)[0] == pytest.approx(expect, abs=1e-11)
        hits += dist > 0
    assert 60 < hits < 290


def test_ujoint_limit():
    """ujoint_max bounds the angle between each forearm and the platform normal; infinite (default) never binds."""
    rng = np.random.default_rng(5)
    hits = 0
    for _ in range(100):
        rob, x = _reachable(rng)
        Q = rob.geometry()
        _, q = inoue_ik(rob, x)
        # forearm directions from the elbows, in the base frame
        B, O, E = Q
        C = rotation(*x[3:])
        vert = x[:3] + O @ C.T
        bends = []
        for k in range(3):
            t = E[k].T @ [1.0, 0.0, 0.0]
            w = vert[k] - (B[2 * k] + B[2 * k + 1]) / 2
            up = w - (w @ t) * t
            up /= np.linalg.norm(up)
            for i in range(2):
                elbow = B[2 * k + i] + rob.l2 * (math.cos(q[2 * k + i]) * t + math.sin(q[2 * k + i]) * up)
                f = (vert[k] - elbow) / rob.l3
                assert np.linalg.norm(f) == pytest.approx(1.0, abs=1e-9)
                bends.append(math.acos(np.clip(f @ C[:, 2], -1, 1)))
        lim = float(np.quantile(bends, 0.7))
        _, dist = Inoue(**{**rob.__dict__, "ujoint_max": lim}).matrix("jacobian", x)
        assert dist == pytest.approx(rob.l3 * (max(bends) - lim), abs=1e-9)
        hits += dist > 0
        assert rob.matrix("jacobian", x)[1] == 0.0
    assert hits == 100


def test_registered_and_listed():
    """`inoue` is in the registry with its pose and the (A.87) matrix."""
    cls = get_robot("inoue")
    assert "inoue" in known_robots() and cls is Inoue and cls.pose == ("x", "y", "z", "tip", "sweep", "roll")
    assert set(cls.matrices) == {"jacobian"}
    assert Inoue.parameters[:9] == ("l1", "l2", "l3", "l4", "l5", "l6", "l7", "eta1", "eta2")


def test_table_7_4_study_size():
    """The shipped study has Table 7.4's 45,000,000 designs and the half Table 7.1 workspace (9·11·11·168·13)."""
    from isocull.studies import study_path
    from isocull.study import load_study

    pr = Problem.from_study(load_study(study_path("table-7.4")))
    assert pr.workspace.size == 9 * 11 * 11 * 168 * 13 == 2_378_376
    assert pr.design.size == 45_000_000


def _random_inoue_problem(seed: int) -> dict:
    """A small 6 × 6 Inoue study whose short arms leave some poses unreachable."""
    rng = np.random.default_rng(seed)

    def vals(lo, hi, n, nd=1):
        return [float(v) for v in np.round(rng.uniform(lo, hi, int(rng.integers(1, n + 1))), nd)]

    axes = {
        "l1": {"values": vals(1, 5, 2)},
        "l2": {"values": vals(10, 20, 2)},
        "l3": {"values": vals(12, 26, 3)},
        "l5": {"values": vals(2, 8, 2)},
        "eta2": {"values": vals(130, 170, 2, 0), "deg": True},
        "Q1": {"values": vals(0.5, 1.5, 2, 2)},
    }
    return {
        "robot": "inoue", "matrix": "jacobian",
        "robot_parameters": {"l4": float(rng.uniform(2, 8)), "l6": float(rng.uniform(1, 5)), "l7": float(rng.uniform(1, 5)),
                             "eta1": math.radians(float(rng.uniform(100, 140)))},
        "design": {"axes": axes},
        "workspace": {"axes": {"x": {"min": 0, "max": 8, "step": 4.0}, "y": {"min": -5, "max": 5, "step": 5.0},
                               "z": {"min": 20, "max": 30, "step": 5.0}, "roll": {"min": -30, "max": 30, "step": 30, "deg": True}},
                      "solid_angle": {"tip": "tip", "sweep": "sweep", "tip_max_deg": 30, "N": 2}},
        "scaling": {"task": [1, 1, 1.5, 3.6, 0.5, 3.9], "joint": [1, 1, "Q1", 0.9, 0.9, "Q1"],
                    **({"task_frame": "end-effector", "frame_angles": ["tip", "sweep", "roll"]} if seed % 2 else {})},
        "search": {"truncate": bool(rng.random() < 0.7), "block": int(rng.choice([1, 5, 4096])),
                   "certificates": bool(rng.random() < 0.7), "chunk": int(rng.choice([3, 1 << 20]))},
    }


@pytest.mark.parametrize("seed", range(16))
def test_culling_equals_exhaustive_on_random_inoue_problems(seed):
    """6 × 6 Inoue problems with unreachable poses: culling returns exhaustive search's design and GII exactly."""
    problem = Problem.from_study(parse_study(_random_inoue_problem(seed)))
    a = cull(problem)
    b = exhaustive(problem)
    assert a.status == b.status
    assert a.design_index == b.design_index
    assert a.value == b.value
    assert a.x_min == b.x_min and a.x_max == b.x_max


def test_random_inoue_problems_reach_the_unreachable_rule():
    """The random problems above do exercise unreachable poses and non-zero GIIs."""
    unreachable = nonzero = 0
    for seed in range(16):
        r = exhaustive(Problem.from_study(parse_study(_random_inoue_problem(seed))))
        unreachable += r.unreachable > 0
        nonzero += r.value > 0
    assert unreachable >= 4 and nonzero >= 4
