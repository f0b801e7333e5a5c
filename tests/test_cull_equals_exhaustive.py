"""Culling returns exactly the exhaustive optimum (value and design index) on random problems.

Problems mix smooth, non-smooth, discontinuous, unreachable, NaN-producing and tie-heavy
matrices (see tests/synthetic.py), GII and minimax indices (with and without s''), all four
scaling conventions with fixed and design-variable S_J, constraints, derived parameters,
explicit-value axes with duplicates, tiny chunks and blocks, truncated or full workspace
searches and random initial candidates.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from isocull.api import cull, exhaustive
from isocull.result import Status
from isocull.study import Problem, parse_study

CONSTRAINTS = ["a + b <= 2.5", "a * c >= 0.3 or b < 0.5"]
MATRICES = ["m2"] * 8 + ["m3", "m6", "m76"]


def random_study(seed: int) -> dict:
    rng = np.random.default_rng(seed)
    matrix = MATRICES[seed % len(MATRICES)]
    index = rng.choice(["gii", "gii", "gii", "inverse-condition", "inertia"])
    mode = int(rng.integers(0, 64))
    names = ["a", "b", "c"]
    n_axes = int(rng.integers(1, 4))
    axes_names = list(rng.choice(names, size=n_axes, replace=False))
    axes = {}
    for n in axes_names:
        if rng.random() < 0.5:
            lo = float(np.round(rng.uniform(0.1, 1.5), 2))
            axes[n] = {"min": lo, "max": float(np.round(lo + rng.uniform(0, 1.5), 2)), "step": float(rng.choice([0.1, 0.25, 0.3]))}
        else:
            vals = np.round(rng.uniform(0.1, 2.0, size=int(rng.integers(1, 9))), 1)
            if rng.random() < 0.5:
                vals = np.concatenate([vals, vals[: int(rng.integers(1, len(vals) + 1))]])  # duplicates: ties
            axes[n] = {"values": [float(v) for v in vals]}
    fixed = {n: float(np.round(rng.uniform(0.2, 1.8), 2)) for n in names if n not in axes}
    fixed["mode"] = float(mode)
    fixed["k"] = float(np.round(rng.uniform(0.5, 2.0), 2))
    study = {
        "robot": "synthetic",
        "matrix": matrix,
        "index": str(index),
        "robot_parameters": fixed,
        "design": {"axes": axes},
        "workspace": {"axes": {
            "u": {"values": [float(v) for v in np.round(rng.uniform(-1.5, 2.0, size=int(rng.integers(1, 12))), 1)]},
            "v": {"values": [float(v) for v in np.round(rng.uniform(-1.0, 1.5, size=int(rng.integers(1, 8))), 1)]},
        }},
        "search": {"truncate": bool(rng.random() < 0.7), "block": int(rng.choice([1, 3, 4096])), "chunk": int(rng.choice([1, 7, 1 << 20]))},
    }
    if index != "gii" and rng.random() < 0.5:
        study["augmented"] = True
    if rng.random() < 0.25 and "c" not in axes and len(axes) >= 1 and "a" in axes:
        study["design"]["derived"] = {"c": "a * 0.5 + 0.25"}
        study["robot_parameters"].pop("c", None)
    if rng.random() < 0.25:
        study["design"]["constraints"] = [CONSTRAINTS[int(rng.integers(0, 2))]]
    if rng.random() < 0.5:
        rows = {"m2": 2, "m3": 3, "m6": 6, "m76": 7}[matrix]
        cols = 6 if matrix == "m76" else rows
        conv = str(rng.choice(["parallel", "mass", "serial", "velocity"]))
        if conv in ("mass", "velocity") and matrix == "m76":
            conv = "parallel"
        joint_dim, task_dim = (cols, rows) if conv == "serial" else (rows, cols)
        sc = {"convention": conv, "task": [float(v) for v in np.round(rng.uniform(0.5, 3.0, size=task_dim), 2)],
              "task_rotation_deg": float(rng.choice([0.0, 30.0, -45.0]))}
        joint: list = [float(v) for v in np.round(rng.uniform(0.5, 2.0, size=joint_dim), 2)]
        if rng.random() < 0.5:
            joint[0] = "Q"
            study["design"]["axes"]["Q"] = {"values": [0.5, 1.0, 1.5]}
        sc["joint"] = joint
        study["scaling"] = sc
    if rng.random() < 0.4:
        study["design"]["initial"] = {n: float(rng.uniform(0, 2)) for n in study["design"]["axes"]}
    # warm start from a coarse sub-grid (§5.5) on a third of the problems
    study["search"]["warm_start"] = int(np.random.default_rng(10_000 + seed).choice([1, 1, 2, 3]))
    return study


@pytest.mark.parametrize("seed", range(520))
def test_cull_equals_exhaustive(seed: int) -> None:
    """The culling optimum (design index and value) equals the exhaustive one, exactly."""
    problem = Problem.from_study(parse_study(random_study(seed)))
    c = cull(problem)
    e = exhaustive(problem)
    assert c.status == e.status
    assert c.N_feasible == e.N_feasible
    if e.status == Status.INFEASIBLE:
        assert c.design_index == -1
        return
    assert c.design_index == e.design_index, (c.optimum, c.value, e.optimum, e.value)
    assert c.value == e.value or (math.isnan(c.value) and math.isnan(e.value))
    assert c.evaluations <= e.evaluations + problem.workspace.size * (len(c.loops) + 1) + 2 * c.N
    if problem.is_gii:
        assert c.sigma_min == e.sigma_min and c.sigma_max == e.sigma_max


def test_problem_mix_covers_pathologies() -> None:
    """The random mix really contains each pathology, ties, constraints and every index."""
    studies = [random_study(s) for s in range(520)]
    modes = [int(s["robot_parameters"]["mode"]) for s in studies]
    for bit in (1, 2, 4, 8, 16, 32):
        assert sum(1 for m in modes if m & bit) > 100
    assert sum(1 for s in studies if s["index"] != "gii") > 100
    assert sum(1 for s in studies if s.get("augmented")) > 30
    assert sum(1 for s in studies if s["design"].get("constraints")) > 50
    assert sum(1 for s in studies if "Q" in s["design"]["axes"]) > 30
    assert sum(1 for s in studies if s["search"]["warm_start"] > 1) > 100


@pytest.mark.parametrize("matrix", ["m3", "m6", "m76"])
@pytest.mark.parametrize("scale", [1e70, 1e-70])
def test_extreme_magnitudes_take_the_rescaled_path(matrix: str, scale: float) -> None:
    """A uniform task scale of 1e±70 puts every entry of Ĵ beyond the Gram matrix's safe range (|ĵ| < 1e-60
    or > 1e60), so the engine's tasks take the general path on Ĵ / max|ĵ_ij| (with the task's scratch, not
    an allocation): culling still equals exhaustive exactly, the GII and its design are those of the unscaled
    study, and σ_min, σ_max scale by 1/scale."""
    task_dim = {"m3": 3, "m6": 6, "m76": 6}[matrix]  # parallel: one factor per column (task coordinate)
    base = {"robot": "synthetic", "matrix": matrix, "robot_parameters": {"c": 0.7, "mode": 0.0, "k": 1.0},
            "design": {"axes": {"a": {"min": 0.2, "max": 1.6, "step": 0.2}, "b": {"values": [0.3, 0.9, 1.4]}}},
            "workspace": {"axes": {"u": {"values": [-1.0, 0.0, 0.5, 1.5]}, "v": {"values": [-0.5, 0.4, 1.0]}}}}
    plain = Problem.from_study(parse_study(base))
    big = Problem.from_study(parse_study({**base, "scaling": {"convention": "parallel", "task": [scale] * task_dim}}))
    ref = cull(plain)
    c = cull(big)
    e = exhaustive(big)
    assert c.design_index == e.design_index == ref.design_index
    assert c.value == e.value and c.sigma_min == e.sigma_min and c.sigma_max == e.sigma_max
    assert c.value == pytest.approx(ref.value, rel=1e-12)
    assert c.sigma_min * scale == pytest.approx(ref.sigma_min, rel=1e-9)
    assert c.sigma_max * scale == pytest.approx(ref.sigma_max, rel=1e-12)
