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


@pytest.mark.parametrize("name", ["planar-elbow", "planar-rr", "synthetic"])
def test_every_matrix_has_its_declared_shape(name):
    """Each matrix kernel fills exactly rows × cols finite entries at a reachable pose."""
    cls = get_robot(name)
    robot = cls.from_values({})
    x = np.array([3.0, 4.0] + [0.0] * (len(cls.pose) - 2))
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
