"""Conformance of every registered robot: shapes, Jacobian vs finite differences, mass SPD."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isocull.errors import RobotNotFound
from isocull.robots import PlanarElbow, PlanarRR, get_robot, known_robots


def _fk(l1, l2, q1, q2):
    return np.array([l1 * math.cos(q1) + l2 * math.cos(q1 + q2), l1 * math.sin(q1) + l2 * math.sin(q1 + q2)])


def test_registry_lists_known_names():
    """get_robot names the known robots when asked for an unknown one."""
    assert {"planar-elbow", "planar-rr"} <= set(known_robots())
    with pytest.raises(RobotNotFound, match="planar-elbow"):
        get_robot("no-such-robot")


@pytest.mark.parametrize("name", known_robots())
def test_every_matrix_has_its_declared_shape(name):
    """Each matrix kernel fills exactly rows × cols finite entries at a reachable pose."""
    cls = get_robot(name)
    robot = cls.from_values({})
    x = np.array([0.0, 0.0] if name == "five-bar" else [3.0, 4.0] + [0.0] * (len(cls.pose) - 2))
    for mname, spec in cls.matrices.items():
        G, dist = robot.matrix(mname, x)
        assert G.shape == (spec.rows, spec.cols)
        assert dist == 0.0 and np.all(np.isfinite(G)), mname


@pytest.mark.parametrize("elbow", [1.0, -1.0])
def test_elbow_jacobian_matches_finite_differences_and_ik(elbow):
    """IK∘FK is the identity and J = ∂x/∂q by central differences, on both branches."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        l1, l2 = rng.uniform(1, 5, 2)
        q = np.array([rng.uniform(-3, 3), elbow * rng.uniform(0.2, 2.9)])
        x = _fk(l1, l2, *q)
        J, dist = PlanarElbow(l1=l1, l2=l2, elbow=elbow).matrix("jacobian", x)
        assert dist == 0.0
        h = 1e-6
        Jfd = np.stack([(_fk(l1, l2, *(q + h * e)) - _fk(l1, l2, *(q - h * e))) / (2 * h) for e in np.eye(2)], 1)
        np.testing.assert_allclose(J, Jfd, atol=1e-6)
        JT, _ = PlanarElbow(l1=l1, l2=l2, elbow=elbow).matrix("jacobian_transpose", x)
        np.testing.assert_allclose(JT, J.T)


def test_unreachable_poses_report_distance():
    """Outside the annulus |l1 − l2| ≤ r ≤ l1 + l2 the kernel returns the distance to it."""
    r = PlanarElbow(l1=5, l2=4)
    assert r.matrix("jacobian", (10.0, 0.0))[1] == pytest.approx(1.0)
    assert r.matrix("jacobian", (0.5, 0.0))[1] == pytest.approx(0.5)
    assert r.matrix("jacobian", (9.0, 0.0))[1] == 0.0  # boundary: reachable (and singular)


def test_rr_mass_matrix_is_spd_and_equals_definition():
    """D = J⁻ᵀ M J⁻¹ (A.73) with M of (A.68)–(A.70) is symmetric positive definite."""
    rng = np.random.default_rng(4)
    for _ in range(50):
        l1, l2 = rng.uniform(2, 10, 2)
        q2 = rng.uniform(0.2, 2.9)
        x = _fk(l1, l2, 0.3, q2)
        rob = PlanarRR(l1=l1, l2=l2, m=10.0, m_q=50.0)
        D, _ = rob.matrix("mass", x)
        J, _ = rob.matrix("jacobian", x)
        M, _ = rob.matrix("joint_mass", x)
        m1, m2 = 50.0 + 10.0 * (l1 + l2) / 2, 10.0 * l2 / 2
        c2 = math.cos(q2)
        Mref = np.array([[l2**2 * m2 + 2 * l1 * l2 * m2 * c2 + l1**2 * (m1 + m2), l2**2 * m2 + l1 * l2 * m2 * c2],
                         [l2**2 * m2 + l1 * l2 * m2 * c2, l2**2 * m2]])
        np.testing.assert_allclose(M, Mref, rtol=1e-12)
        Ji = np.linalg.inv(J)
        np.testing.assert_allclose(D, Ji.T @ M @ Ji, rtol=1e-9)
        np.testing.assert_allclose(D, D.T, rtol=1e-9)
        assert np.all(np.linalg.eigvalsh(D) > 0)


def test_singular_configuration_gives_nonfinite_mass():
    """At the fully stretched arm J is singular, so D is not finite (the engine then counts it)."""
    D, dist = PlanarRR(l1=5, l2=4).matrix("mass", (9.0, 0.0))
    assert dist == 0.0 and not np.all(np.isfinite(D))


def _fk_rrr(l, q):
    a = np.cumsum(q)
    return np.array([sum(l[i] * math.cos(a[i]) for i in range(3)), sum(l[i] * math.sin(a[i]) for i in range(3)), a[2]])


def _fk_rpr(l1, q):
    return np.array([q[1] * math.cos(q[0]) + l1 * math.cos(q[0] + q[2]),
                     q[1] * math.sin(q[0]) + l1 * math.sin(q[0] + q[2]), q[0] + q[2]])


def _fd(f, q, h=1e-6):
    return np.stack([(f(q + h * e) - f(q - h * e)) / (2 * h) for e in np.eye(len(q))], 1)


@pytest.mark.parametrize("elbow", [1.0, -1.0])
def test_rrr_jacobian_and_ik(elbow):
    """RRR (A.74): J = ∂(x, y, θ)/∂q by central differences; IK∘FK = identity on both branches."""
    from isocull.robots import PlanarRRR
    from isocull.robots.planar_rrr import ik_rrr

    rng = np.random.default_rng(5)
    for _ in range(40):
        l = rng.uniform(0.5, 6, 3)
        q = np.array([rng.uniform(-3, 3), elbow * rng.uniform(0.2, 2.9), rng.uniform(-3, 3)])
        x = _fk_rrr(l, q)
        dist, *qi = ik_rrr(*l, *x, elbow)
        assert dist == 0.0
        np.testing.assert_allclose(_fk_rrr(l, np.array(qi)), x, atol=1e-9)
        J, _ = PlanarRRR(*l, elbow=elbow).matrix("jacobian", x)
        np.testing.assert_allclose(J, _fd(lambda qq: _fk_rrr(l, qq), q), atol=1e-6)


def test_rpr_jacobian_and_reach():
    """RPR (A.75): J = ∂(x, y, θ)/∂(q1, q2, q3); a wrist at the base is singular (NaN)."""
    from isocull.robots import PlanarRPR

    rng = np.random.default_rng(6)
    for _ in range(40):
        l1 = rng.uniform(0, 5)
        q = np.array([rng.uniform(-3, 3), rng.uniform(0.5, 10), rng.uniform(-3, 3)])
        x = _fk_rpr(l1, q)
        J, dist = PlanarRPR(l1).matrix("jacobian", x)
        assert dist == 0.0
        np.testing.assert_allclose(J, _fd(lambda qq: _fk_rpr(l1, qq), q), atol=1e-6)
    J, _ = PlanarRPR(0.0).matrix("jacobian", (0.0, 0.0, 0.3))
    assert not np.all(np.isfinite(J))


def test_parallel_inverse_jacobian_and_mirror_symmetry():
    """3-RPR (A.65–A.66): J = ∂q/∂(x, y, θ) of the leg lengths; mirroring swaps legs 2, 3 and θ0 → −θ0."""
    from isocull.indices import extreme_singular_values
    from isocull.robots import PlanarParallel

    def legs(r, x):
        out = []
        for i in range(3):
            phi = math.pi / 2 + i * 2 * math.pi / 3
            o = r.__getattribute__(f"l{i + 1}") * np.array([math.cos(phi + math.radians(r.theta0)), math.sin(phi + math.radians(r.theta0))])
            R = np.array([[math.cos(x[2]), -math.sin(x[2])], [math.sin(x[2]), math.cos(x[2])]])
            out.append(np.linalg.norm(x[:2] - r.l4 * np.array([math.cos(phi), math.sin(phi)]) + R @ o))
        return np.array(out)

    rng = np.random.default_rng(7)
    for _ in range(20):
        r = PlanarParallel(*rng.uniform(1, 10, 3), 20.0, rng.uniform(-180, 180))
        x = np.array([*rng.uniform(-5, 5, 2), rng.uniform(-0.5, 0.5)])
        J, dist = r.matrix("jacobian", x)
        assert dist == 0.0
        np.testing.assert_allclose(J, _fd(lambda xx: legs(r, xx), x), atol=1e-6)
        m = PlanarParallel(r.l1, r.l3, r.l2, 20.0, -r.theta0)
        Jm, _ = m.matrix("jacobian", np.array([-x[0], x[1], -x[2]]))
        np.testing.assert_allclose(extreme_singular_values(Jm), extreme_singular_values(J), rtol=1e-10)


def _five_bar_ik(p, pt, sl, sr):
    """Actuator angles of the five-bar at end point pt (reference, numpy)."""
    l1, l2, l3, l4, l5 = p

    def arm(bx, a, c, s):
        d = np.hypot(pt[0] - bx, pt[1])
        return math.atan2(pt[1], pt[0] - bx) + s * math.acos((a * a - c * c + d * d) / (2 * a * d))

    return np.array([arm(-l1, l5, l4, sl), arm(l1, l2, l3, sr)])


@pytest.mark.parametrize("branches", [(1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)])
def test_five_bar_inverse_jacobian_matches_finite_differences(branches):
    """(A.52) generalized to every posture: J = ∂(q2, q3)/∂(x3, y3); elbows close their loops (FK∘IK)."""
    from isocull.robots import FiveBar
    from isocull.robots.five_bar import five_bar_point

    rng = np.random.default_rng(8)
    for _ in range(30):
        links = (rng.uniform(0, 3), *rng.uniform(6, 10, 4))
        fb = FiveBar(*links, r=10.0, w=6.0, gamma=math.pi / 2, eta=rng.uniform(0, 1), left=branches[0], right=branches[1])
        x = rng.uniform(-0.5, 0.5, 2)
        J, dist = fb.matrix("jacobian", x)
        if dist > 0:
            continue
        pt = np.array(five_bar_point(fb.vector(), x))
        h = 1e-6
        Jfd = np.stack([(_five_bar_ik(links, pt + h * e, *branches) - _five_bar_ik(links, pt - h * e, *branches)) / (2 * h)
                        for e in np.eye(2)], 1)
        np.testing.assert_allclose(J, Jfd, atol=1e-5)
        # forward check: both elbows at their link lengths from the end point
        q = _five_bar_ik(links, pt, *branches)
        for bx, a, c, qi in ((-links[0], links[4], links[3], q[0]), (links[0], links[1], links[2], q[1])):
            elbow = np.array([bx + a * math.cos(qi), a * math.sin(qi)])
            assert np.hypot(*(pt - elbow)) == pytest.approx(c, rel=1e-9)


def test_five_bar_table_5_4_kinematic_gii():
    """Table 5.4: solutions A and B have kinematic GII 0.366 and 0.246 (w = 10, Δw = 0.1, elbow-out)."""
    from isocull.cull import exhaustive
    from isocull.study import Problem, parse_study

    def gii_of(**kw):
        st = parse_study({"robot": "five-bar", "matrix": "jacobian", "index": "gii", "robot_parameters": kw,
                          "design": {"axes": {"w": {"values": [10.0]}}},
                          "workspace": {"axes": {"u": {"min": -0.5, "max": 0.5, "step": 0.01},
                                                 "v": {"min": -0.5, "max": 0.5, "step": 0.01}}}})
        return exhaustive(Problem.from_study(st)).value

    A = gii_of(l1=1.6, l2=7.6, l5=7.6, l3=9.8, l4=9.8, r=10.4, gamma=math.pi / 2, eta=0.0)
    B = gii_of(l1=0.4, l2=7.2, l5=7.2, l3=8.2, l4=8.2, r=-8.6, gamma=math.pi / 2, eta=0.0)
    assert A == pytest.approx(0.366, abs=0.0005)
    assert B == pytest.approx(0.246, abs=0.0005)
