"""Chapter 3 (Fig 3.3) and the §5.2 culling walk-through (Figs 5.2–5.5) on the planar elbow."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

from isocull.api import condition_number, cull, exhaustive, extreme_singular_values, gii, inverse_condition, problem_of
from isocull.robots import PlanarElbow
from isocull.study import load_study

from isocull.reproduce.core import Reproduction, study_path


def _fig_3_3() -> Reproduction:
    rep = Reproduction("fig-3.3", "Torque ellipses of the elbow l1=5, l2=4 on x ∈ [−5, 5] at y = 2 (Figs 3.3, 3.4)")
    robot = PlanarElbow(l1=5.0, l2=4.0)
    xs = np.round(np.arange(-500, 501) / 100.0, 2)
    G = np.stack([robot.matrix("jacobian_transpose", (x, 2.0))[0] for x in xs])
    kappa = condition_number(G)
    smin, smax = extreme_singular_values(G)
    mean = 0.5 * (smin + smax)
    i0, i5, im5 = int(np.argmin(np.abs(xs))), len(xs) - 1, 0
    dk = 100.0 * (kappa[i0] / kappa[i5] - 1.0)
    dm = 100.0 * (mean[i5] / mean[i0] - 1.0)
    rep.row("condition number: κ(x=0)/κ(x=±5) − 1 (%)", 20.0, dk, 1.0)
    rep.row("mean singular value: mean(x=±5)/mean(x=0) − 1 (%)", 54.0, dm, 1.0)
    rep.row("symmetry: κ(x=5) − κ(x=−5)", 0.0, kappa[i5] - kappa[im5], 1e-9)
    rep.report("GII", float(gii(G[None])[0]), "Fig 3.4's torus: min σ_min / max σ_max over x ∈ [−5, 5], step 0.01")
    rep.data = {"x": xs, "JT": G, "smin": smin, "smax": smax}
    rep.report("κ(x=0)", float(kappa[i0]))
    rep.report("κ(x=5)", float(kappa[i5]))
    rep.notes.append("Percentages are relative to the smaller value; the thesis gives no GII for this robot.")
    return rep


def _cull_with_snapshots(prob) -> tuple:
    """The cull of ``prob`` and, after each loop's design sweep, its upper bounds and live designs (Figs 5.3–5.5).

    The front door's :func:`~isocull.api.cull` with a checkpoint written at every progress report
    (interval 0): the callback reads the state (``ub``, ``alive``) the checkpoint holds when a sweep
    reports its last chunk, the solver's state at that moment.
    """
    snaps: list[tuple[np.ndarray, np.ndarray]] = []
    with tempfile.TemporaryDirectory() as d:
        ckpt = Path(d) / "fig-5.2.npz"

        def snap(ev) -> bool:
            if ev.phase == "sweep" and ev.done == ev.total:
                with np.load(ckpt, allow_pickle=False) as z:
                    snaps.append((z["ub"].astype(float), z["alive"].copy()))
            return False

        res = cull(prob, callback=snap, checkpoint=ckpt, checkpoint_interval=0.0)
    return res, snaps


def _fig_5_2() -> Reproduction:
    rep = Reproduction("fig-5.2", "Minimax culling walk-through of §5.2 (elbow, l2 from (5.23), K = 0.4)")
    study = load_study(study_path("fig-5.2"))
    prob = problem_of(study)
    res, snaps = _cull_with_snapshots(prob)
    values = np.empty(prob.design.size)
    ex = exhaustive(prob, values_out=values)
    axis = prob.design.axes[0].values
    x = prob.workspace.points[:, 0]
    thesis = [(6.0, 0.0, 0.28), (3.3, -5.0, 0.16), (4.5, 0.0, 0.40)]
    for i, (l1, x_i, s_i) in enumerate(thesis):
        if i < len(res.loops):
            r = res.loops[i]
            ours_l1 = float(axis[r.candidate])
            rep.row(f"candidate p_{i}: l1", l1, ours_l1, 0.05)
            # s(l1, x) depends on |x| only (on r = √(x² + y²)); ±x tie to within rounding
            rep.row(f"|x_{i}|, x_{i} = argmin_x s(p_{i}, x)", abs(x_i), abs(float(x[r.x_min])), 0.05)
            rep.row(f"s({l1:g}, {x_i:g})", s_i, r.candidate_value, 0.005)
        else:
            rep.row(f"candidate p_{i}: l1", l1, math.nan, 0.05)
    rep.row("number of culling loops", 3, len(res.loops), 0)
    rep.row("optimum l1", 4.5, res.optimum["l1"], 0.05)
    rep.row("optimum l1 by exhaustive search (Fig 5.5)", 4.5, ex.optimum["l1"], 0.05)
    rep.row("min_x s(l1*, x)", 0.40, res.value, 0.005)
    if len(res.loops) >= 2:
        # P_1 = {2.3 … 5.9}: the live designs after loop 0, besides the incumbent
        rep.row("|P_1| besides the incumbent (P_1 = {2.3 … 5.9})", 37, res.loops[1].present - 1, 0)
        rep.row("|P_2| besides the incumbent (P_2 = {4.1 … 5.9})", 19, res.loops[2].present - 1 if len(res.loops) > 2 else math.nan, 0)
    rep.report("culling evaluations", res.evaluations)
    rep.report("exhaustive evaluations", ex.evaluations)
    S = np.empty((len(axis), len(x)))
    for i, l1 in enumerate(axis):
        rob = PlanarElbow(l1=float(l1), l2=prob.design.decode(i)[0]["l2"])
        S[i] = inverse_condition(np.stack([rob.matrix("jacobian", (xx, 2.0))[0] for xx in x]))
    rep.data = {"l1": axis, "x": x, "s": S, "worst": values, "snapshots": snaps,
                "candidates": [float(axis[r.candidate]) for r in res.loops], "optimum": res.optimum["l1"]}
    rep.notes.append("l1 grid step 0.1 and x step 0.1 (the text implies both by its values 3.3, 2.3, 4.1).")
    rep.notes.append(
        "s is even in x (it depends on r = √(x² + y²) only), so x = ±5 tie in exact arithmetic; rounding in the "
        "base-frame Jacobian picks one of them (the thesis reports −5), hence |x_i| is compared."
    )
    return rep

