"""The Stewart platform (A.76, A.77), its orientations (B.1), spatial workspaces and end-effector scaling."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isocull.api import cull, exhaustive
from isocull.model.orientation import rotation, rotation_columns_xy, rotation_into
from isocull.robots import Stewart, get_robot
from isocull.robots.stewart import stewart_geometry, stewart_jacobian, stewart_legs
from isocull.study import Problem, load_study, parse_study
from isocull.studies import study_path
from isocull.model.workspace import solid_angle_count

MIRROR_LEGS = [1, 0, 5, 4, 3, 2]  # q1↔q2, q3↔q6, q4↔q5 under x → −x (the pairing of (7.2))


def _random_design(rng: np.random.Generator, paired: float) -> Stewart:
    """A design of chapter 7's general parametrization (l1, l4–l8, η1, η2)."""
    l1, l4, l5, l6, l7, l8 = rng.uniform(1.0, 15.0, 6)
    e1, e2 = np.radians(rng.uniform(100.0, 175.0, 2))
    return Stewart(l1=l1, l4=l4, l5=l5, l6=l6, l7=l7, l8=l8, eta1=e1, eta2=e2, paired=paired)


def _random_pose(rng: np.random.Generator) -> np.ndarray:
    return np.r_[rng.uniform(-6, 6, 2), rng.uniform(15, 35), rng.uniform(0, 0.6), rng.uniform(0, 2 * math.pi),
                 rng.uniform(-0.6, 0.6)]


def _small_rotation(w: np.ndarray) -> np.ndarray:
    """exp([w]×) by Rodrigues' formula."""
    t = float(np.linalg.norm(w))
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]) / t
    return np.eye(3) + math.sin(t) * K + (1 - math.cos(t)) * K @ K


def test_orientation_is_tilt_and_torsion():
    """C (B.1) is Rz(θ2) Ry(θ1) Rz(θ0 − θ2): k̂ tipped θ1 towards azimuth θ2, roll θ0 about k̂; compiled = numpy."""
    rng = np.random.default_rng(0)
    for _ in range(50):
        t, s, r = rng.uniform(-1, 1), rng.uniform(0, 2 * math.pi), rng.uniform(-1, 1)
        C = np.empty((3, 3))
        rotation_into(t, s, r, C)
        np.testing.assert_allclose(C, rotation(t, s, r), atol=1e-14)
        np.testing.assert_allclose(C @ [0, 0, 1], [math.sin(t) * math.cos(s), math.sin(t) * math.sin(s), math.cos(t)], atol=1e-14)
        np.testing.assert_allclose(C.T @ C, np.eye(3), atol=1e-14)
        np.testing.assert_allclose(rotation_columns_xy(np.array([t]), np.array([s]), np.array([r]))[0],
                                   C[:, :2].ravel(), atol=1e-14)
    np.testing.assert_allclose(rotation(0.0, 1.3, 0.4), rotation(0.0, 0.0, 0.4), atol=1e-14)  # no tip: sweep is moot


@pytest.mark.parametrize("paired", [0.0, 1.0])
def test_jacobian_matches_finite_differences_of_the_ik(paired):
    """Row i of J (A.77) is ∂q_i/∂(q_p, ω) of (A.76), by central differences, at random designs and poses."""
    rng = np.random.default_rng(1 + int(paired))
    for _ in range(40):
        rob = _random_design(rng, paired)
        B, P = rob.points()
        x = _random_pose(rng)
        J, dist = rob.matrix("jacobian", x)
        assert dist == 0.0
        np.testing.assert_allclose(J, stewart_jacobian(B, P, x), atol=1e-12)
        h = 1e-6
        C = rotation(*x[3:])
        Jfd = np.empty((6, 6))
        for k in range(3):
            e = np.zeros(6)
            e[k] = h
            Jfd[:, k] = (stewart_legs(B, P, x + e) - stewart_legs(B, P, x - e)) / (2 * h)
            w = np.zeros(3)
            w[k] = h
            plus = np.linalg.norm(x[:3] + P @ (_small_rotation(w) @ C).T - B, axis=1)
            minus = np.linalg.norm(x[:3] + P @ (_small_rotation(-w) @ C).T - B, axis=1)
            Jfd[:, 3 + k] = (plus - minus) / (2 * h)
        np.testing.assert_allclose(J, Jfd, atol=2e-7)


@pytest.mark.parametrize("paired", [0.0, 1.0])
def test_mirror_symmetry_about_the_jk_plane(paired):
    """x → −x maps the robot onto itself: legs swap q1↔q2, q3↔q6, q4↔q5 and σ(J) is unchanged."""
    rng = np.random.default_rng(7 + int(paired))
    for _ in range(30):
        rob = _random_design(rng, paired)
        B, P = rob.points()
        x = _random_pose(rng)
        xm = np.r_[-x[0], x[1], x[2], x[3], math.pi - x[4], -x[5]]  # M C M = C(θ1, π − θ2, −θ0)
        np.testing.assert_allclose(stewart_legs(B, P, xm), stewart_legs(B, P, x)[MIRROR_LEGS], rtol=1e-12)
        s = np.linalg.svd(rob.matrix("jacobian", x)[0], compute_uv=False)
        sm = np.linalg.svd(rob.matrix("jacobian", xm)[0], compute_uv=False)
        np.testing.assert_allclose(sm, s, rtol=1e-10)


def test_section_5_4_parametrization_is_a_similar_platform():
    """§5.4: l4 = L·l6, l5 = L·l7, l8 = L·l1, η2 = η1 make the platform the base scaled by L and turned by 180°."""
    l1, l6, l7, L, eta = 16.5, 10.0, 9.0, 0.7, math.radians(118)
    B, P = stewart_geometry(l1, L * l6, L * l7, l6, l7, L * l1, eta, eta)
    np.testing.assert_allclose(np.sort(np.linalg.norm(P, axis=1)), np.sort(L * np.linalg.norm(B, axis=1)))
    turned = -L * B[:, :2]  # every platform point is a base point scaled by L and turned by 180°
    for p in P[:, :2]:
        assert np.min(np.linalg.norm(turned - p, axis=1)) < 1e-12
    assert np.all(B[:, 2] == 0) and np.all(P[:, 2] == 0)


def test_prismatic_limits_make_poses_unreachable_with_the_violation_as_distance():
    """With q_min ≤ q ≤ q_max the kernel returns 0 inside and the largest leg-length violation outside."""
    rng = np.random.default_rng(3)
    hits = 0
    for _ in range(200):
        base = _random_design(rng, 0.0)
        x = _random_pose(rng)
        q = stewart_legs(*base.points(), x)
        lo, hi = float(np.quantile(q, 0.3)), float(np.quantile(q, 0.8))
        rob = Stewart(**{**base.__dict__, "q_min": lo, "q_max": hi})
        _, dist = rob.matrix("jacobian", x)
        expect = max(0.0, float(np.max(lo - q)), float(np.max(q - hi)))
        assert dist == pytest.approx(expect, abs=1e-12)
        hits += dist > 0
    assert hits > 150
    assert Stewart(q_max=1e9).matrix("jacobian", [0, 0, 25, 0, 0, 0])[1] == 0.0


def test_registered_and_listed():
    """`stewart` is in the registry with its pose and the (A.77) matrix."""
    cls = get_robot("stewart")
    assert cls is Stewart and cls.pose == ("x", "y", "z", "tip", "sweep", "roll")
    assert set(cls.matrices) == {"jacobian"}


def test_spatial_workspace_counts_of_tables_5_6_7_1_7_5():
    """App. B counts: 168 samples (30°, N = 7), 617 (45°, N = 14), and the totals 5,680,584 / 4,492,488 / 2,422,959."""
    assert solid_angle_count(math.radians(30), 7) == 168
    assert solid_angle_count(math.radians(45), 14) == 617
    assert Problem.from_study(load_study(study_path("table-5.5"))).workspace.size == 5_680_584
    assert 17 * 11 * 11 * 168 * 13 == 4_492_488  # Table 7.1 as a box × solid angle × roll product
    st = {"robot": "stewart", "matrix": "jacobian", "design": {"axes": {"l1": {"values": [10.0]}}},
          "workspace": {"axes": {"x": {"min": -8, "max": 8, "step": 0.5, "half": True},
                                 "y": {"min": -5, "max": 5, "step": 0.5, "half": True},
                                 "z": {"min": 20, "max": 30, "step": 0.5}, "roll": {"value": 0.0}},
                        "solid_angle": {"tip": "tip", "sweep": "sweep", "tip_max_deg": 45, "N": 14}}}
    assert Problem.from_study(parse_study(st)).workspace.size == 2_422_959  # Table 7.5: the quarter workspace


def _ee_study(frame: bool, pose: list[float], task: list[float], joint: list[float]) -> dict:
    sc = {"task": task, "joint": joint}
    if frame:
        sc |= {"task_frame": "end-effector", "frame_angles": ["tip", "sweep", "roll"]}
    return {"robot": "stewart", "matrix": "jacobian", "robot_parameters": {"l1": 10, "l4": 6, "l5": 6, "l6": 3, "l7": 4,
                                                                        "l8": 0.0, "paired": 1.0, "eta2": math.radians(170)},
            "design": {"axes": {"eta1": {"values": [math.radians(120)]}}},
            "workspace": {"axes": {k: {"value": v} for k, v in zip(Stewart.pose, pose)}}, "scaling": sc}


def test_end_effector_frame_scaling_matches_numpy():
    """task_frame = end-effector: Ĵ = S_J J Diag(C, C) S'_T⁻¹ (§7.2, (4.7)); its GII at one pose is σ_min/σ_max."""
    rng = np.random.default_rng(11)
    task = [1, 1, 1.5, 3.6, 0.5, 3.9]  # (7.3)
    joint = [1, 1, 0.5, 0.9, 0.9, 0.5]  # (7.2) with Q1, Q2 of Table 7.3
    rob = Stewart(l1=10, l4=6, l5=6, l6=3, l7=4, l8=0.0, eta1=math.radians(120), eta2=math.radians(170), paired=1.0)
    for _ in range(10):
        x = _random_pose(rng)
        J = rob.matrix("jacobian", x)[0]
        C = rotation(*x[3:])
        R = np.zeros((6, 6))
        R[:3, :3] = R[3:, 3:] = C
        for frame in (False, True):
            Jh = np.diag(joint) @ J @ (R if frame else np.eye(6)) @ np.diag(1 / np.array(task))
            s = np.linalg.svd(Jh, compute_uv=False)
            res = cull(parse_study(_ee_study(frame, list(x), task, joint)))
            assert res.value == pytest.approx(s[-1] / s[0], rel=1e-9)
    # the frame matters for this S_T (it would not for S_T = Diag(1, 1, 1, c, c, c))
    x = [2.0, -1.0, 25.0, 0.5, 1.0, 0.4]
    assert cull(parse_study(_ee_study(True, x, task, joint))).value != pytest.approx(
        cull(parse_study(_ee_study(False, x, task, joint))).value, rel=1e-3)


def test_frame_angles_are_validated():
    """A spatial frame needs three consecutive (tip, sweep, roll) pose names and 3 or 6 task axes."""
    from isocull.errors import StudyError

    st = _ee_study(True, [0, 0, 25, 0, 0, 0], [1] * 6, [1] * 6)
    st["scaling"]["frame_angles"] = ["tip", "roll", "sweep"]
    with pytest.raises(StudyError, match="frame_angles"):
        Problem.from_study(parse_study(st))
    st["scaling"]["frame_angles"] = ["tip", "sweep", "nope"]
    with pytest.raises(StudyError, match="frame_angles"):
        Problem.from_study(parse_study(st))


def _random_stewart_problem(seed: int) -> dict:
    """A small 6 × 6 Stewart study whose prismatic limits leave some poses unreachable."""
    rng = np.random.default_rng(seed)
    axes = {
        "l1": {"values": [float(v) for v in np.round(rng.uniform(2, 14, int(rng.integers(1, 4))), 1)]},
        "l6": {"values": [float(v) for v in np.round(rng.uniform(2, 12, int(rng.integers(1, 4))), 1)]},
        "L": {"values": [float(v) for v in np.round(rng.uniform(0.4, 1.4, int(rng.integers(1, 3))), 2)]},
        "eta": {"values": [float(v) for v in np.round(rng.uniform(100, 140, int(rng.integers(1, 3))))], "deg": True},
    }
    lo = float(rng.uniform(8, 24))  # leg lengths run about 18–40 cm here: some designs reach every pose
    hi = float(lo + rng.uniform(8, 30)) if rng.random() < 0.5 else 1e3
    return {
        "robot": "stewart", "matrix": "jacobian",
        "robot_parameters": {"q_min": lo, "q_max": hi, "paired": float(seed % 2)},
        # paired legs with a similar platform are architecturally singular: halve its separation there
        "design": {"axes": axes, "derived": {"l7": "l6", "l4": "L*l6", "l5": "L*l6", "l8": "L*l1" if seed % 2 == 0 else "0.5*L*l1",
                                             "eta1": "eta", "eta2": "eta"}},
        "workspace": {"axes": {"x": {"min": -4, "max": 4, "step": 4.0}, "y": {"min": -4, "max": 4, "step": 4.0},
                               "z": {"min": 20, "max": 30, "step": 5.0}, "roll": {"min": -20, "max": 20, "step": 20, "deg": True}},
                      "solid_angle": {"tip": "tip", "sweep": "sweep", "tip_max_deg": 30, "N": 2}},
        "scaling": {"task": [1, 1, 1, 12, 12, 12]},
        "search": {"truncate": bool(rng.random() < 0.7), "block": int(rng.choice([1, 5, 4096])),
                   "certificates": bool(rng.random() < 0.7), "chunk": int(rng.choice([3, 1 << 20]))},
    }


@pytest.mark.parametrize("seed", range(24))
def test_culling_equals_exhaustive_on_random_stewart_problems(seed):
    """6 × 6 Stewart problems with unreachable poses: culling returns exhaustive search's design and GII exactly."""
    problem = Problem.from_study(parse_study(_random_stewart_problem(seed)))
    a = cull(problem)
    b = exhaustive(problem)
    assert a.status == b.status
    assert a.design_index == b.design_index
    assert a.value == b.value
    assert a.x_min == b.x_min and a.x_max == b.x_max


@pytest.mark.parametrize("seed", range(0, 24, 3))
def test_certificates_change_nothing_but_time(seed):
    """With and without certificates: the same result, loops and evaluation counts (a certificate
    culls or skips only what the exact path would at the same pose)."""
    st = _random_stewart_problem(seed)
    out = []
    for c in (True, False):
        st["search"].update(certificates=c, block=5)
        out.append(cull(Problem.from_study(parse_study(st))).to_dict(timings=False))
    assert out[0] == out[1]


def test_random_stewart_problems_reach_the_unreachable_rule():
    """The random problems above do exercise unreachable poses and non-zero GIIs."""
    unreachable = nonzero = 0
    for seed in range(24):
        r = exhaustive(Problem.from_study(parse_study(_random_stewart_problem(seed))))
        unreachable += r.unreachable > 0
        nonzero += r.value > 0
    assert unreachable >= 8 and nonzero >= 6


def test_6x6_results_do_not_depend_on_the_thread_count():
    """Certified 6 × 6 culling in blocks of 5 poses: the same result, loops and counts on 1, 2 and 3 threads."""
    import numba

    old = numba.get_num_threads()
    studies = []
    for seed in range(6):
        st = _random_stewart_problem(seed)
        st["search"].update(certificates=True, block=5, truncate=True)
        studies.append(Problem.from_study(parse_study(st)))
    try:
        out = {}
        for nt in (1, 2, min(3, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(nt)
            out[nt] = [cull(p).to_dict(timings=False) for p in studies]
    finally:
        numba.set_num_threads(old)
    assert sum(r["value"] > 0 for r in out[1]) >= 2
    assert all(v == out[1] for v in out.values())


def test_cos_and_sin_of_the_angles_are_computed_once_per_value_of_eta():
    """The kernel reads cos, sin of η1, η2 from p (Stewart.parameter_extra); in §5.4's parametrization, where η
    is the last axis and η2 = η1, the design decoder tabulates them once per value of η (tail_table), and
    they are not reported as design values."""
    st = load_study(study_path("table-5.5")).coarse(4, 4)
    p = Problem.from_study(st)
    ds = p.design
    cols = {n: list(ds.tail_table_slots).index(i) for n, i in ds.slots.items() if i in ds.tail_table_slots}
    assert set(cols) == {"eta2", "cos_eta1", "sin_eta1", "cos_eta2", "sin_eta2"}
    eta = ds.axes[-1].values
    assert ds.axes[-1].name == "eta1"
    assert list(ds.tail_table[:, cols["cos_eta1"]]) == [math.cos(e) for e in eta]
    assert list(ds.tail_table[:, cols["sin_eta2"]]) == [math.sin(e) for e in eta]
    res = cull(st)
    assert not {"cos_eta1", "sin_eta1", "cos_eta2", "sin_eta2"} & set(res.optimum)
    rob = Stewart.from_values(res.optimum)
    v = rob.vector()
    assert len(v) == len(Stewart.parameters) + 4 and v[-4] == math.cos(rob.eta1) and v[-1] == math.sin(rob.eta2)
    bad = st.model_copy(update={"design": st.design.model_copy(update={"derived": {**st.design.derived,
                                                                                   "cos_eta1": "0.5"}})})
    with pytest.raises(Exception, match="cos_eta1.*computed by stewart"):
        Problem.from_study(bad)
