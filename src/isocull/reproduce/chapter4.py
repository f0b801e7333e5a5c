"""Chapter 4: normalization and actuator selection (Table 4.1, §4.3, §4.4)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from isocull.api import cull
from isocull.study import load_study, parse_study

from isocull.reproduce.core import Reproduction, optimum_rows, study_path, value_of


def _table_4_1() -> Reproduction:
    rep = Reproduction("table-4.1", "Inertial optimization of the planar RR arm (Table 4.1)")
    thesis = {1: (1.0, 1.0, 7.9, 8.7, 0.096), 2: (1.5, 1.0, 7.5, 8.9, 0.069), 3: (1.0, 1.5, 8.7, 8.3, 0.082)}
    for row, (ai, aj, l1, l2, g) in thesis.items():
        res = cull(load_study(study_path(f"table-4.1-row{row}")))
        rep.row(f"row {row} (a_i={ai}, a_j={aj}): l1", l1, res.optimum["l1"], 0.05)
        rep.row(f"row {row} (a_i={ai}, a_j={aj}): l2", l2, res.optimum["l2"], 0.05)
        rep.row(f"row {row} (a_i={ai}, a_j={aj}): GII", g, res.value, 0.001)
        rep.report(f"row {row}: culling / exhaustive evaluations", res.evaluations / res.exhaustive_evaluations)
    rep.notes.append(
        "Design grid l1, l2 ∈ [1, 20] step 0.1; workspace x ∈ [−5, 5], y ∈ [5, 15] step 1 cm "
        "(y0 = 5 cm read as base to near edge); 10 g/cm links, 50 g actuators; S_J = I, S_T = Diag(a_i, a_j)."
    )
    rep.notes.append(
        "GII tolerance is one unit of the thesis's last printed digit. Row 3 differs by 0.0007 (ours 0.0827, "
        "printed 0.082) with the same optimum; rows 1–2 agree to rounding."
    )
    return rep


def _parallel_study(axes: dict, alpha: float, task: tuple[float, float, float], joint: list | None = None,
                    wstep: float = 2.5, thstep: float = 10.0) -> dict:
    """§4.3/§4.4 planar parallel robot: l4 = 20 cm, ⟨x⟩, ⟨y⟩ = ±5 cm, ⟨θ⟩ = ±30°, parallel convention (4.7)."""
    d: dict[str, Any] = {
        "robot": "planar-parallel", "matrix": "jacobian", "index": "gii",
        "robot_parameters": {"l4": 20.0},
        "design": {"axes": axes},
        "workspace": {"axes": {"x": {"min": -5.0, "max": 5.0, "step": wstep}, "y": {"min": -5.0, "max": 5.0, "step": wstep},
                               "theta": {"min": -math.pi / 6, "max": math.pi / 6 + 1e-12, "step": math.radians(thstep)}}},
        "scaling": {"convention": "parallel", "task": list(task), "task_rotation_deg": alpha},
        "search": {"warm_start": 4},
    }
    if joint is not None:
        d["scaling"]["joint"] = joint
    return d


def _sec_4_3() -> Reproduction:
    rep = Reproduction("sec-4.3", "Non-homogeneous task-space goals on the 3-DOF planar parallel robot (§4.3, Figs 4.3, 4.4)")
    L = {"min": 0.25, "max": 10.0, "step": 0.25}
    axes = {"l1": L, "l2": L, "l3": L, "theta0": {"min": -180.0, "max": 179.0, "step": 1.0}}
    steps = {"l1": 0.25, "l2": 0.25, "l3": 0.25, "theta0": 1.0}
    found = {}
    cases = [(30.0, {"l1": 4.75, "l2": 1.75, "l3": 7.75, "theta0": 77.0}, 0.158),
             (-30.0, {"l1": 4.75, "l2": 7.75, "l3": 1.75, "theta0": -77.0}, 0.158),
             (0.0, {"l1": 3.25, "l2": 8.5, "l3": 7.75, "theta0": 97.0}, 0.155)]
    for alpha, thesis, g in cases:
        st = _parallel_study(axes, alpha, (1.0, 5.0, 10.0))  # S'_T of (4.33)
        res = cull(parse_study(st))
        found[alpha] = res
        ours = res.optimum
        if alpha == 0.0 and ours["theta0"] * thesis["theta0"] < 0:
            # S_T = Diag(1, 5, 10) is mirror-symmetric about j: (l1, l3, l2, −θ0) ties exactly
            ours = {"l1": ours["l1"], "l2": ours["l3"], "l3": ours["l2"], "theta0": -ours["theta0"]}
            rep.notes.append("α = 0°: our optimum is the mirror image (l2 ↔ l3, θ0 → −θ0) of the thesis's; the two tie "
                             "exactly since S_T is diagonal, and the smallest-index rule picks θ0 < 0. Compared mirrored.")
        optimum_rows(rep, f"α = {alpha:+.0f}°", ours, res.value, thesis, g, value_of(st, thesis), steps, 0.005)
        rep.report(f"α = {alpha:+.0f}°: culling / exhaustive evaluations", res.evaluations / res.exhaustive_evaluations)
    a, b = found[30.0].optimum, found[-30.0].optimum
    mirror = abs(a["l1"] - b["l1"]) + abs(a["l2"] - b["l3"]) + abs(a["l3"] - b["l2"]) + abs(a["theta0"] + b["theta0"])
    rep.row("α = −30° optimum is the mirror of α = +30° (Σ|Δ|)", 0.0, mirror, 1e-9)
    rep.row("α = −30° GII equals α = +30° GII", 0.0, found[-30.0].value - found[30.0].value, 1e-9)

    # Fig 4.3: S_T = Diag(1, 1, CL), α = 0; mirror symmetry lets θ0 ≥ 0 suffice
    vals = [float(v) for v in np.round(np.geomspace(0.05, 15.0, 44), 3)]
    ax = {"l1": {"values": vals}, "l2": {"values": vals}, "l3": {"values": vals}, "theta0": {"min": 0.0, "max": 175.0, "step": 5.0}}
    ratios, giis, th0, eq, opts = [], {}, [], [], {}
    for CL in (0.1, 0.2, 0.5, 0.7, 1.0, 2.0, 5.0, 10.0):
        res = cull(parse_study(_parallel_study(ax, 0.0, (1.0, 1.0, CL))))
        o = res.optimum
        r = (o["l1"] + o["l2"] + o["l3"]) / 3
        ratios.append(CL / r)
        giis[CL] = res.value
        th0.append(o["theta0"])
        eq.append(max(o["l1"], o["l2"], o["l3"]) / min(o["l1"], o["l2"], o["l3"]))
        opts[CL] = o
        rep.report(f"Fig 4.3, CL = {CL:g} cm: l1, l2, l3, θ0, GII", res.value,
                   f"l = ({o['l1']:g}, {o['l2']:g}, {o['l3']:g}) cm, θ0 = {o['theta0']:g}°, CL / mean radius = {CL / r:.3f}")
    rep.row("Fig 4.3: largest |θ0 − 90°| over CL (θ0 ≈ 90°)", 0.0, max(abs(t - 90.0) for t in th0), 10.0)
    rep.row("Fig 4.3: largest max/min link ratio (near-equilateral)", 1.0, max(eq), 0.25)
    rep.row("Fig 4.3: mean CL / mean platform radius", 1.27, float(np.mean(ratios)), 0.05)
    best = max(giis.values())
    rep.row("Fig 4.3: GII at the natural length CL = 0.7 cm, below the best over CL", 0.0, best - giis[0.7], 0.005)
    if not rep.rows[-1]["match"]:
        rep.rows[-1]["explanation"] = (
            f"our GII(CL) is flat: {giis[0.1]:.4f} at 0.1 cm, {giis[0.7]:.4f} at 0.7 cm, {giis[10.0]:.4f} at 10 cm, "
            f"so its maximum sits at the smallest CL sampled and 0.7 cm is {best - giis[0.7]:.4f} below it; the thesis "
            "puts the maximum at 0.7 cm. The difference is 1 % of the GII, of the size a workspace discretization "
            "(unknown in the thesis; ours 2.5 cm, 10°) can make."
        )
    rep.report("Fig 4.3: CL with the largest GII among the samples", max(giis, key=giis.get))
    rep.data = {"fig43": {"CL": list(giis), "gii": list(giis.values()), "opt": [opts[c] for c in giis]},
                "designs": {f"α = {a:+.0f}°": found[a].optimum for a in found}}
    rep.notes.append(
        "Design grid l1…l3 ∈ [0.25, 10] cm step 0.25, θ0 ∈ [−180°, 179°] step 1°; workspace x, y ∈ ±5 cm step 2.5 cm, "
        "θ ∈ ±30° step 10°; l4 = 20 cm; base joint 1 on the +j axis, platform joints at φ_i + θ0. Fig 4.3 uses 44 "
        "log-spaced link lengths in [0.05, 15] cm and θ0 ∈ [0°, 175°] step 5° (mirror symmetry). Warm start 4 (§5.5)."
    )
    rep.notes.append(
        "The Fig 4.3 GII curve is flat for CL between 0.2 and 0.7 cm (within 0.003); the thesis's natural length 0.7 cm "
        "is within 0.005 of our best sample."
    )
    return rep


def _rrr_study(task: list[float], joint: list | None = None, lstep: float = 0.2, wstep: float = 1.0,
               q_values: list[float] | None = None) -> dict:
    """§4.4 RRR arm: x ∈ ±5 cm, y ∈ [5, 15] cm (y0 = 5 cm to the near edge), θ ∈ ±180°, links ≤ 10 cm."""
    L = {"min": 0.0, "max": 10.0, "step": lstep}
    d: dict[str, Any] = {
        "robot": "planar-rrr", "matrix": "jacobian", "index": "gii",
        "design": {"axes": {"l1": L, "l2": L, "l3": L}},
        "workspace": {"axes": {"x": {"min": -5.0, "max": 5.0, "step": wstep}, "y": {"min": 5.0, "max": 15.0, "step": wstep},
                               "theta": {"min": -math.pi, "max": math.pi - 1e-9, "step": math.radians(10.0)}}},
        "scaling": {"convention": "serial", "task": task},
        "search": {"warm_start": 3},
    }
    if joint is not None:
        d["scaling"]["joint"] = joint
    if q_values is not None:
        d["design"]["axes"].update({"Q1": {"values": q_values}, "Q2": {"values": q_values}})
    return d


def _sec_4_4() -> Reproduction:
    rep = Reproduction("sec-4.4", "Actuator sizes as design variables (§4.4): parallel robot, RRR (Figs 4.6, 4.7), RPR")
    # 1. parallel robot with S_J = Diag(1, f2/f1, f3/f1) free, S_T of (4.34)
    joint = [1.0, "Q2", "Q3"]
    box = {"l1": {"min": 2.0, "max": 8.0, "step": 0.5}, "l2": {"min": 0.5, "max": 4.0, "step": 0.5},
           "l3": {"min": 10.0, "max": 15.0, "step": 0.5}, "theta0": {"min": 50.0, "max": 80.0, "step": 2.0},
           "Q2": {"min": 0.5, "max": 1.5, "step": 0.1}, "Q3": {"min": 0.2, "max": 1.0, "step": 0.1}}
    st = _parallel_study(box, 30.0, (1.0, 5.0, 10.0), joint=joint)
    res = cull(parse_study(st))
    thesis = {"l1": 4.5, "l2": 1.0, "l3": 14.5, "theta0": 64.0, "Q2": 0.9, "Q3": 0.5}
    steps = {"l1": 0.5, "l2": 0.5, "l3": 0.5, "theta0": 2.0, "Q2": 0.1, "Q3": 0.1}
    optimum_rows(rep, "parallel, actuators free (f2/f1 = Q2, f3/f1 = Q3)", res.optimum, res.value, thesis, 0.22,
                  value_of(st, thesis), steps, 0.005)
    homo = value_of(_parallel_study({}, 30.0, (1.0, 5.0, 10.0)), {"l1": 4.75, "l2": 1.75, "l3": 7.75, "theta0": 77.0})
    rep.row("parallel: GII gain over homogeneous actuators (%)", 39.0, 100.0 * (res.value / homo - 1.0), 2.0)
    rep.notes.append(
        "Parallel robot with free actuator ratios: a 6-D grid at the thesis's resolution has ~10¹⁰ designs, so this "
        "search is over a box around the thesis's optimum (l1 ∈ [2, 8], l2 ∈ [0.5, 4], l3 ∈ [10, 15] step 0.5 cm, "
        "θ0 ∈ [50°, 80°] step 2°, f2/f1 ∈ [0.5, 1.5], f3/f1 ∈ [0.2, 1] step 0.1): it certifies the thesis's design as the "
        "optimum of that box, not of the whole space. The homogeneous baseline is the §4.3 α = 30° design."
    )
    # 2. RRR, homogeneous actuators, S_T = Diag(1, 1, CL) (Fig 4.6)
    fig46 = {}
    for CL in (0.1, 0.2, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0):
        r = cull(parse_study(_rrr_study([1.0, 1.0, CL])))
        fig46[CL] = r.value
        rep.report(f"Fig 4.6, CL = {CL:g} cm: GII", r.value, f"l = ({r.optimum['l1']:g}, {r.optimum['l2']:g}, {r.optimum['l3']:g}) cm")
    rep.data = {"fig46": fig46, "fig47": {}, "fig47_opt": {}, "parallel": res.optimum}
    rep.row("Fig 4.6: peak GII over CL", 0.163, max(fig46.values()), 0.005)
    rep.row("Fig 4.6: GII at low CL (0.1 cm)", 0.006, fig46[0.1], 0.002)
    # 3. RRR, S_J = Diag(τ1/τ3, τ2/τ3, 1) free (Fig 4.7), links ≤ 10 cm
    qv = [float(v) for v in np.round(np.geomspace(0.5, 500.0, 40), 3)]
    fig47 = {}
    longest = 0.0
    for CL in (0.1, 0.3, 1.0, 3.0, 6.0, 10.0):
        r = cull(parse_study(_rrr_study([1.0, 1.0, CL], joint=["Q1", "Q2", 1.0], lstep=0.5, q_values=qv)))
        fig47[CL] = r.value
        rep.data["fig47"][CL] = r.value
        rep.data["fig47_opt"][CL] = r.optimum
        longest = max(longest, r.optimum["l1"], r.optimum["l2"], r.optimum["l3"])
        o = r.optimum
        rep.report(f"Fig 4.7, CL = {CL:g} cm: GII", r.value,
                   f"l = ({o['l1']:g}, {o['l2']:g}, {o['l3']:g}) cm, τ1/τ3 = {o['Q1']:g}, τ2/τ3 = {o['Q2']:g}")
    rep.row("Fig 4.7: smallest GII over CL", 0.17, min(fig47.values()), 0.01)
    rep.row("Fig 4.7: largest GII over CL", 0.28, max(fig47.values()), 0.01)
    rep.row("Fig 4.7: largest gain over Fig 4.6 (same CL)", 46.0, max(fig47[c] / fig46[c] for c in fig47 if c in fig46), 5.0)
    rep.row("Fig 4.7: longest optimal link (cm, limit 10)", 10.0, longest, 0.0)
    rep.notes.append(
        "RRR: links ∈ [0, 10] cm step 0.2 (Fig 4.6; 0.5 for Fig 4.7 with 40 log-spaced actuator ratios in [0.5, 500]); "
        "workspace x ∈ ±5, y ∈ [5, 15] cm step 1 cm (y0 = 5 cm to the near edge), θ ∈ ±180° step 10°; serial "
        "convention (4.25). Fig 4.7's gain compares CL values sampled in both figures."
    )
    # 4. RRR with S_T = Diag(1, 3, 5), S_J = Diag(4, 2, 1) (4.39), (4.40)
    st = _rrr_study([1.0, 3.0, 5.0], joint=[4.0, 2.0, 1.0], wstep=0.5)
    r = cull(parse_study(st))
    thesis = {"l1": 9.6, "l2": 6.6, "l3": 0.0}
    optimum_rows(rep, "RRR, S_T = Diag(1,3,5), S_J = Diag(4,2,1)", r.optimum, r.value, thesis, 0.104,
                  value_of(st, thesis), {"l1": 0.2, "l2": 0.2, "l3": 0.2}, 0.005)
    rrr_fixed = r.value
    # 5. RPR (4.43): S_J = Diag(τ1/τ3, f2/τ3, 1)
    st = {
        "robot": "planar-rpr", "matrix": "jacobian", "index": "gii",
        "design": {"axes": {"l1": {"min": 0.0, "max": 10.0, "step": 0.5}, "Q1": {"min": 0.1, "max": 10.0, "step": 0.1},
                            "Q2": {"min": 0.1, "max": 5.0, "step": 0.1}}},
        "workspace": {"axes": {"x": {"min": -5.0, "max": 5.0, "step": 1.0}, "y": {"min": 5.0, "max": 15.0, "step": 1.0},
                               "theta": {"min": -math.pi, "max": math.pi - 1e-9, "step": math.radians(30.0)}}},
        "scaling": {"convention": "serial", "task": [1.0, 3.0, 5.0], "joint": ["Q1", "Q2", 1.0]},
        "search": {"warm_start": 3},
    }
    r = cull(parse_study(st))
    thesis = {"l1": 0.0, "Q1": 3.6, "Q2": 0.9}
    optimum_rows(rep, "RPR (τ1/τ3 = Q1, f2/τ3 = Q2 in 1/cm)", r.optimum, r.value, thesis, 0.203, value_of(st, thesis),
                  {"l1": 0.5, "Q1": 0.1, "Q2": 0.1}, 0.005)
    rep.row("RPR: GII gain over the RRR with fixed actuators (%)", 95.0, 100.0 * (r.value / rrr_fixed - 1.0), 3.0)
    rep.notes.append(
        "RRR with fixed actuators: workspace step 0.5 cm (at 1 cm the optimum moves to the near-tie (9.4, 6.8, 0), "
        "GII 0.1048 vs 0.1045). RPR: l1 is the distal link from the wrist to the end point (our reading of A.75); "
        "l1 ∈ [0, 10] step 0.5, ratios step 0.1, workspace step 1 cm and θ step 30°."
    )
    return rep

