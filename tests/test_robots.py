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
    if len(cls.pose) == 6:  # spatial platforms: 25 cm above the base, where their studies are
        x = np.array([1.0, 1.0, 25.0, 0.1, 0.2, 0.1])
    else:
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
    from isocull.engine.indices import extreme_singular_values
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
    from isocull.api import exhaustive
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


def _five_bar_links_ke(links, pt, vel, branches, m, rt, rod, h=1e-6):
    """Kinetic energy of the four moving links at end-point velocity ``vel`` (reference, numpy).

    Elbow velocities by central differences of the reference IK. rod = 0: the thesis's
    model, mass m l at the link centre plus I_L = m l r_t²/2 (A.54), (A.59); rod = 1: the
    exact energy of a uniform thin tube, M/6 (|v_a|² + v_a·v_b + |v_b|²) + ½ (M r_t²/2) ω².
    """
    l1 = links[0]

    def joints(p):
        q = _five_bar_ik(links, p, *branches)
        el = np.array([-l1 + links[4] * math.cos(q[0]), links[4] * math.sin(q[0])])
        er = np.array([l1 + links[1] * math.cos(q[1]), links[1] * math.sin(q[1])])
        return el, er

    (el_p, er_p), (el_m, er_m) = joints(pt + h * vel), joints(pt - h * vel)
    el, er = joints(pt)
    v_el, v_er = (el_p - el_m) / (2 * h), (er_p - er_m) / (2 * h)
    ke = 0.0
    base_l, base_r = np.array([-l1, 0.0]), np.array([l1, 0.0])
    for a, b, va, vb in ((base_l, el, np.zeros(2), v_el), (el, pt, v_el, vel),
                         (base_r, er, np.zeros(2), v_er), (er, pt, v_er, vel)):
        seg = b - a
        ln = float(np.hypot(*seg))
        M = m * ln
        omega = (seg[0] * (vb - va)[1] - seg[1] * (vb - va)[0]) / ln**2
        if rod:
            ke += M / 6 * (va @ va + va @ vb + vb @ vb) + 0.5 * (M * rt**2 / 2) * omega**2
        else:
            vm = (va + vb) / 2
            ke += 0.5 * M * (vm @ vm) + 0.5 * (M * rt**2 / 2) * omega**2
    return ke


@pytest.mark.parametrize("rod", [0.0, 1.0])
@pytest.mark.parametrize("branches", [(1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)])
def test_five_bar_mass_matrix_is_the_links_kinetic_energy(branches, rod):
    """(A.53): ½ vᵀ D v equals the links' kinetic energy; D is symmetric positive definite, linear in t."""
    from isocull.robots import FiveBar
    from isocull.robots.five_bar import five_bar_point, tube_sizing

    rng = np.random.default_rng(9)
    checked = 0
    for _ in range(40):
        links = (rng.uniform(0, 3), *rng.uniform(6, 10, 4))
        fb = FiveBar(*links, r=rng.uniform(-12, 12), w=6.0, gamma=math.pi / 2, eta=rng.uniform(0, 1),
                     left=branches[0], right=branches[1], t=rng.uniform(0.05, 0.3), rod=rod)
        x = rng.uniform(-0.5, 0.5, 2)
        D, dist = fb.matrix("mass", x)
        _, dj = fb.matrix("jacobian", x)
        assert dist == dj  # one reachability rule for both matrices
        if dist > 0:
            continue
        np.testing.assert_allclose(D, D.T, rtol=1e-12, atol=0)
        assert np.all(np.linalg.eigvalsh(D) > 0)
        pt = np.array(five_bar_point(fb.vector(), x))
        rt, m = tube_sizing(sum(links[1:]), fb.omega, fb.t)
        for v in rng.normal(size=(3, 2)):
            ke = _five_bar_links_ke(links, pt, v, branches, m, rt, rod)
            assert 0.5 * v @ D @ v == pytest.approx(ke, rel=1e-6)
        D2, _ = FiveBar(*links, r=fb.r, w=6.0, gamma=fb.gamma, eta=fb.eta, left=fb.left, right=fb.right,
                        t=2 * fb.t, rod=rod).matrix("mass", x)
        np.testing.assert_allclose(D2, 2 * D, rtol=1e-12)
        checked += 1
    assert checked >= 15


def test_five_bar_tube_sizing_constants():
    """(A.63), (A.64): r = 1.27·10⁻⁶ (Σl)² ω and m = 2.21·10⁻⁵ (Σl)² ω t (g/cm), to the printed digits."""
    from isocull.robots.five_bar import tube_sizing

    L, omega, t = 34.8, 200 * math.pi, 0.1
    rt, m = tube_sizing(L, omega, t)
    assert rt / (L**2 * omega) == pytest.approx(1.27e-6, rel=0.005)
    assert m / (L**2 * omega * t) == pytest.approx(2.21e-5, rel=0.005)


def test_five_bar_mass_singular_at_a_stretched_arm():
    """A stretched right arm (end point at l2 + l3 from its actuator) has an unbounded end-point inertia."""
    from isocull.robots import FiveBar

    fb = FiveBar(l1=1.0, l2=5.0, l3=5.0, l4=8.0, l5=6.0, r=9.0, w=2.0, gamma=0.0, eta=0.0)
    D, dist = fb.matrix("mass", np.array([0.0, 0.0]))  # end point (9, 0): right arm d = 8 < 10, fine
    assert dist == 0.0 and np.all(np.isfinite(D))
    fb = FiveBar(l1=1.0, l2=4.0, l3=4.0, l4=9.0, l5=6.0, r=9.0, w=2.0, gamma=0.0, eta=0.0)
    D, dist = fb.matrix("mass", np.array([0.0, 0.0]))  # right arm exactly stretched (d = 8)
    assert dist == 0.0
    assert not np.all(np.isfinite(D)) or np.linalg.svd(D, compute_uv=False)[0] > 1e8


@pytest.mark.parametrize("branches", [(1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)])
def test_five_bar_3dof_kinematics_and_jacobians(branches):
    """A.1–A.41: DK∘IK = identity, J = ∂q/∂x (finite differences), and the thesis's J⁻¹ = J'' T (A.24) inverts J."""
    from isocull.robots import FiveBar3
    from isocull.robots.five_bar_3dof import assembly_of, direct_kinematics_3dof, inverse_kinematics_3dof

    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(60):
        fb = FiveBar3(rng.uniform(0.5, 3), *rng.uniform(6, 10, 4), left=branches[0], right=branches[1])
        x = np.array([rng.uniform(-4, 4), rng.uniform(-9, 9), rng.uniform(-9, 9)])
        dist, q = inverse_kinematics_3dof(fb, x)
        J, dj = fb.matrix("jacobian", x)
        Ji, di = fb.matrix("inverse_jacobian", x)
        assert dist == dj == di
        if dist > 0:
            continue
        np.testing.assert_allclose(direct_kinematics_3dof(fb, q, assembly_of(fb, x)), x, atol=1e-9)
        h = 1e-6
        Jfd = np.stack([(inverse_kinematics_3dof(fb, x + h * e)[1] - inverse_kinematics_3dof(fb, x - h * e)[1]) / (2 * h)
                        for e in np.eye(3)], 1)
        np.testing.assert_allclose(J, Jfd, atol=1e-6)
        np.testing.assert_allclose(Ji @ J, np.eye(3), atol=1e-9)
        checked += 1
    assert checked >= 20


def test_five_bar_3dof_reduces_to_the_planar_linkage_and_is_singular_where_expected():
    """At z = 0 (q1 = 0) rows 2–3 of J are the planar (A.52); J is singular on the q1 axis (ρ = 0) and at a stretched arm."""
    from isocull.robots import FiveBar, FiveBar3

    fb3 = FiveBar3(1.6, 7.6, 9.8, 9.8, 7.6)
    fb2 = FiveBar(1.6, 7.6, 9.8, 9.8, 7.6, r=0.0, w=1.0, gamma=0.0, eta=0.0)
    for px, py in ((0.0, 10.4), (3.0, 6.0), (-4.0, 12.0)):
        J3, _ = fb3.matrix("jacobian", (px, py, 0.0))
        J2, _ = fb2.matrix("jacobian", (px, py))
        np.testing.assert_allclose(J3[1:, :2], J2, rtol=1e-12)
        assert J3[0, 0] == 0.0 and J3[0, 1] == 0.0 and J3[0, 2] == pytest.approx(1.0 / py)
        assert J3[1, 2] == 0.0 and J3[2, 2] == 0.0
    J, dist = FiveBar3(1.6, 8.0, 8.0, 8.0, 8.0).matrix("jacobian", (0.5, 0.0, 0.0))  # on the q1 axis: q1 undefined
    assert dist == 0.0 and not np.all(np.isfinite(J))
    # right arm stretched: end point at distance l2 + l3 from (l1, 0): q̇3 unbounded
    a = math.radians(100)
    p = (1.6 + (17.4 - 1e-9) * math.cos(a), (17.4 - 1e-9) * math.sin(a), 0.0)
    J, dist = fb3.matrix("jacobian", p)
    assert dist == 0.0 and np.abs(J).max() > 1e3
    Ji, _ = fb3.matrix("inverse_jacobian", p)
    assert np.linalg.svd(Ji, compute_uv=False)[-1] < 1e-3


def test_five_bar_3dof_distal_links_collinear_is_a_forward_singularity():
    """Fig 7.3's pantograph singularity: with both distal links on one line the linkage gains a motion,
    so J (q̇ = J ẋ) loses rank and the thesis's J⁻¹ = J'' T blows up through V (A.40)'s zero denominator."""
    from isocull.robots import FiveBar3

    fb = FiveBar3(1.0, 8.0, 5.0, 5.0, 8.0)  # elbows at (±5, √48) with the end point between them
    x = (0.0, math.sqrt(48.0), 0.0)
    J, dist = fb.matrix("jacobian", x)
    assert dist == 0.0
    s = np.linalg.svd(J, compute_uv=False)
    assert s[-1] / s[0] < 1e-6
    Ji, _ = fb.matrix("inverse_jacobian", x)
    assert not np.all(np.isfinite(Ji)) or np.abs(Ji).max() > 1e6
    J2, _ = fb.matrix("jacobian", (0.0, math.sqrt(48.0) + 1.0, 0.0))  # away from it: well conditioned
    s2 = np.linalg.svd(J2, compute_uv=False)
    assert s2[-1] / s2[0] > 1e-2


@pytest.mark.parametrize("name", known_robots())
def test_every_robot_draws_itself_or_says_it_cannot(name):
    """RobotBase.lines at a reachable pose is None (the robot cannot be drawn: the spatial ones) or a non-empty
    list of k × 2 float polylines (k ≥ 2) with finite points; for the serial arms the last chain ends at the
    end point (x, y) of the pose."""
    cls = get_robot(name)
    x = [0.0, 0.0] if name == "five-bar" else [3.0, 4.0] + [0.0] * (len(cls.pose) - 2)
    pose = dict(zip(cls.pose, x))
    lines = cls.lines(dict(cls.defaults), pose)
    if name not in ("five-bar", "planar-elbow", "planar-parallel", "planar-rpr", "planar-rr", "planar-rrr"):
        assert lines is None
        return
    assert isinstance(lines, list) and lines
    for ln in lines:
        assert isinstance(ln, np.ndarray) and ln.dtype == np.float64 and ln.ndim == 2 and ln.shape[1] == 2
        assert ln.shape[0] >= 2 and np.isfinite(ln).all()
    if name in ("planar-rr", "planar-elbow", "planar-rrr", "planar-rpr"):
        assert lines[-1][-1] == pytest.approx([3.0, 4.0]) and tuple(lines[-1][0]) == (0.0, 0.0)


def test_drawing_uses_no_plotting_library():
    """Robots return arrays only: importing every robot module and drawing leaves matplotlib unimported when it
    was not imported before (plotting lives in isocull.viz)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    import isocull

    code = ("import sys; from isocull.robots import get_robot, known_robots\n"
            "for n in known_robots():\n"
            "    c = get_robot(n); c.lines(dict(c.defaults), dict.fromkeys(c.pose, 0.0))\n"
            "assert 'matplotlib' not in sys.modules, 'matplotlib imported'\n")
    src = str(Path(isocull.__file__).resolve().parents[1])  # this checkout's isocull, not an installed one
    r = subprocess.run([sys.executable, "-c", code], env={**os.environ, "PYTHONPATH": src}, capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr[-2000:]
