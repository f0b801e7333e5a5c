"""Normalization conventions (4.7), (4.22), (4.25), (7.10) and the engine's fused scaling."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isocull.api import cull, exhaustive
from isocull.engine.indices import gii
from isocull.robots import PlanarRR
from isocull.model.scaling import Convention, normalize, task_matrix, task_scaling
from isocull.study import Problem, parse_study


def test_s_t_of_eq_4_34():
    """S_T = S'_R S'_T for α = 30° and S'_T = Diag(1, 5, 10) is the printed (4.34)."""
    S = task_scaling([1, 5, 10], alpha=math.radians(30))
    np.testing.assert_allclose(S, [[0.866, 2.5, 0], [-0.5, 4.33, 0], [0, 0, 10]], atol=1e-3)


def test_conventions_formulas():
    """Each convention is the documented product of S_J, G and S_T."""
    rng = np.random.default_rng(0)
    G = rng.standard_normal((3, 3))
    S_T = task_scaling([1, 2, 3], alpha=0.3)
    sj = np.array([1.0, 0.5, 2.0])
    np.testing.assert_allclose(normalize(G, "parallel", S_T, sj), np.diag(sj) @ G @ np.linalg.inv(S_T).T)
    np.testing.assert_allclose(normalize(G, "mass", S_T, sj), np.linalg.inv(np.diag(sj)) @ G @ S_T)
    np.testing.assert_allclose(normalize(G, "serial", S_T, sj), S_T.T @ G @ np.linalg.inv(np.diag(sj)))
    np.testing.assert_allclose(normalize(G, "velocity", S_T, sj), np.linalg.inv(np.diag(sj)) @ G @ S_T)
    for conv in Convention:
        assert task_matrix(S_T, conv).shape == (3, 3)


def _rr_study(task, joint, conv="mass", rot=0.0):
    return parse_study({
        "robot": "planar-rr", "matrix": "mass", "index": "gii",
        "design": {"axes": {"l1": {"min": 6, "max": 10, "step": 0.5}, "l2": {"min": 6, "max": 10, "step": 0.5}}},
        "workspace": {"axes": {"x": {"min": -5, "max": 5, "step": 2.5}, "y": {"min": 5, "max": 15, "step": 2.5}}},
        "scaling": {"convention": conv, "task": task, "joint": joint, "task_rotation_deg": rot},
    })


@pytest.mark.parametrize("factor", [0.01, 3.0, 1e4])
def test_gii_invariant_to_scalar_multiples(factor):
    """Multiplying S_T or S_J by a scalar leaves the optimum and its GII unchanged (§4.2)."""
    base = cull(_rr_study([1.0, 1.5], [1.0, 2.0], rot=20.0))
    a = cull(_rr_study([factor, 1.5 * factor], [1.0, 2.0], rot=20.0))
    b = cull(_rr_study([1.0, 1.5], [factor, 2.0 * factor], rot=20.0))
    for r in (a, b):
        assert r.design_index == base.design_index
        assert r.value == pytest.approx(base.value, rel=1e-12)


def test_engine_scaling_matches_numpy_reference():
    """The fused kernel's GII equals numpy: normalize each D(x), then indices.gii."""
    study = _rr_study([1.0, 1.5], [2.0, 1.0], rot=30.0)
    problem = Problem.from_study(study)
    res = exhaustive(problem)
    vals, _ = problem.design.decode(res.design_index)
    robot = PlanarRR.from_values(vals)
    S_T = task_scaling([1.0, 1.5], alpha=math.radians(30.0))
    Ds = []
    for x in problem.workspace.points:
        D, dist = robot.matrix("mass", x)
        assert dist == 0.0
        Ds.append(normalize(D, "mass", S_T, [2.0, 1.0]))
    assert gii(np.stack(Ds)[None])[0] == pytest.approx(res.value, rel=1e-10)


def test_actuator_scale_factors_as_design_variables():
    """An S_J entry named by a design axis is searched (§4.4) and is part of the optimum."""
    study = parse_study({
        "robot": "planar-elbow", "matrix": "jacobian", "index": "gii",
        "design": {"axes": {"l1": {"min": 3, "max": 6, "step": 0.5}, "l2": {"min": 3, "max": 6, "step": 0.5},
                            "Q": {"values": [0.25, 0.5, 1.0, 2.0, 4.0]}}},
        "workspace": {"axes": {"x": {"min": -3, "max": 3, "step": 1}, "y": {"value": 4.0}}},
        "scaling": {"convention": "serial", "joint": ["Q", 1.0], "task": [3.0, 1.0]},
    })
    c, e = cull(study), exhaustive(Problem.from_study(study))
    assert "Q" in c.optimum and c.design_index == e.design_index and c.value == e.value
    d = study.model_dump()
    d["design"]["axes"]["Q"] = {"values": [1.0]}  # homogeneous actuators, one of the grid's choices
    fixed = cull(parse_study({k: v for k, v in d.items()}))
    assert c.value >= fixed.value
    assert c.optimum["Q"] != 1.0 and c.value > fixed.value  # actuator sizing pays off here
