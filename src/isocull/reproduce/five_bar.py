"""§5.3 and §5.5: the five-bar linkage (Tables 5.1, 5.3, 5.4, 5.7; Figs 5.7, 5.8).

The expensive pieces (the Table 5.1 search, the kinematic optimum for every r of Fig 5.7,
the Table 5.3 searches) are computed once per process and shared, so ``reproduce all``
pays for each once. ``quick=True`` runs smaller variants for the test suite; every
quick variant says in its notes what it leaves out.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import numpy as np

from isocull.api import cull, exhaustive
from isocull.reproduce.core import Reproduction, value_of
from isocull.result import Result
from isocull.robots import FiveBar
from isocull.study import Problem, parse_study

HALF_U = {"min": -0.5, "max": 0.5, "step": 0.01, "half": True}
FULL_U = {"min": -0.5, "max": 0.5, "step": 0.01}
V_AXIS = {"min": -0.5, "max": 0.5, "step": 0.01}
PLACE = {"w": 10.0, "gamma": math.pi / 2, "eta": 0.0}  # §5.3: w = 10 cm, Δw = 0.1 cm (u, v step 0.01)
OMEGA = 200.0 * math.pi  # §5.3: first natural frequency 100 Hz
THESIS_A = {"l1": 1.6, "l2": 7.6, "l3": 9.8, "r": 10.4}  # Table 5.3 A (l2 = l5, l3 = l4)
THESIS_B = {"l1": 0.4, "l2": 7.2, "l3": 8.2, "r": -8.6}  # Table 5.3 B
INERTIA_A, INERTIA_B = 0.896, 0.929  # Table 5.4, maximum inertia index
KIN_A, KIN_B = 0.366, 0.246  # Table 5.4, kinematic GII


# -- Table 5.1 ---------------------------------------------------------------------------
@lru_cache(maxsize=1)
def _table_5_1_result() -> Result:
    P = math.pi / 20
    st = {
        "robot": "five-bar", "matrix": "jacobian", "index": "gii",
        "robot_parameters": {"r": 10.0, "w": 10.0, "left": 1.0, "right": -1.0},
        "design": {"axes": {
            "l1": {"min": 0.0, "max": 3.0, "step": 0.5}, "l2": {"min": 4.0, "max": 10.0, "step": 0.5},
            "l3": {"min": 7.0, "max": 14.0, "step": 0.5}, "l4": {"min": 7.0, "max": 14.0, "step": 0.5},
            "l5": {"min": 4.0, "max": 10.0, "step": 0.5},
            "gamma": {"values": [i * P for i in range(11)]}, "eta": {"values": [i * P for i in range(10)]}}},
        "workspace": {"axes": {"u": FULL_U, "v": V_AXIS}},
        "search": {"warm_start": 2},
    }
    return cull(parse_study(st))


def _table_5_1(quick: bool = False) -> Reproduction:
    rep = Reproduction("table-5.1", "Seven-parameter kinematic optimum of the five-bar linkage (Table 5.1)")
    P = math.pi / 20
    res = _table_5_1_result()
    o = res.optimum
    thesis = {"l1": 1.5, "l2": 7.5, "l3": 9.5, "l4": 9.5, "l5": 7.5, "gamma": math.pi / 2, "eta": 0.0}
    tol = {"l1": 0.25, "l2": 0.25, "l3": 0.25, "l4": 0.25, "l5": 0.25, "gamma": P / 2, "eta": P / 2}
    for k, v in thesis.items():
        rep.row(f"optimum {k}", v, o[k], tol[k])
    rep.row("left/right symmetry: l2 − l5", 0.0, o["l2"] - o["l5"], 1e-12)
    rep.row("left/right symmetry: l3 − l4", 0.0, o["l3"] - o["l4"], 1e-12)
    rep.row("workspace on the symmetry axis: γ − π/2", 0.0, o["gamma"] - math.pi / 2, 1e-12)
    rep.row("workspace size M (Table 5.7)", 1.02e4, res.M, 50)
    rep.report("GII of the optimum", res.value, "not printed in the thesis")
    rep.report("design-space size N", res.N, "thesis: 2.66·10⁷ (its γ, η counts are not stated; ours 11 × 10)")
    rep.report("global : culling effort", res.ratio, "thesis (Table 5.7): 3670 : 1")
    rep.notes.append(
        "Placement (Fig 5.6 missing): a w × w square centred at distance r from the actuators' midpoint in direction γ, "
        "rotated by η; r = w = 10 cm, Δw = 0.1 cm (101 × 101 = 10,201 poses, Table 5.7's 1.02·10⁴). The same reading gives "
        "Table 5.4's kinematic GIIs of solutions A and B (0.366, 0.246) exactly (tests/test_robots.py). Posture: elbow "
        "branches (left, right) = (+1, −1), the elbow-out posture of §5.3. γ ∈ [0, π/2] and η ∈ [0, 9π/20] step π/20 "
        "(η = π/2 is the same square as η = 0)."
    )
    return rep


# -- Fig 5.7: the kinematic optimum for every r ------------------------------------------
def _five_bar_52(r: float, left: float, right: float, initial: dict | None = None) -> dict:
    """Table 5.2 space at distance r: l1 ∈ [0, 15], l2 = l5 and l3 = l4 ∈ [5, 30], step 0.2; x ≥ 0 half workspace."""
    st: dict[str, Any] = {
        "robot": "five-bar", "matrix": "jacobian", "index": "gii",
        "robot_parameters": {"r": r, **PLACE, "left": left, "right": right},
        "design": {"axes": {"l1": {"min": 0.0, "max": 15.0, "step": 0.2}, "l2": {"min": 5.0, "max": 30.0, "step": 0.2},
                            "l3": {"min": 5.0, "max": 30.0, "step": 0.2}},
                   "derived": {"l5": "l2", "l4": "l3"}},
        "workspace": {"axes": {"u": HALF_U, "v": V_AXIS}},
        "search": {"warm_start": 3},
    }
    if initial is not None:  # the neighbouring r's optimum: a good first guess (§5.5)
        st["design"]["initial"] = {k: initial[k] for k in ("l1", "l2", "l3")}
        st["search"]["warm_start"] = 1
    return st


def elbows(o: dict[str, float], point: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Left and right elbow positions of a (l2 = l5, l3 = l4) design ``o`` at an end point."""
    l1, a, c = o["l1"], o["l2"], o["l3"]
    out = []
    for bx, s in ((-l1, o.get("left", 1.0)), (l1, o.get("right", -1.0))):
        dx, dy = point[0] - bx, point[1]
        d = math.hypot(dx, dy)
        phi = math.atan2(dy, dx) + s * math.acos(max(-1.0, min(1.0, (a * a - c * c + d * d) / (2 * a * d))))
        out.append(np.array([bx + a * math.cos(phi), a * math.sin(phi)]))
    return out[0], out[1]


def posture(o: dict[str, float]) -> str:
    """§5.3's name for a design's shape at the workspace centre (0, r): "elbow-in" when the
    arms cross (left elbow right of the right one), "M" when both elbows are above the end
    point (the distal links point down), else "elbow-out"."""
    el, er = elbows(o, (0.0, o["r"]))
    if el[0] > er[0]:
        return "elbow-in"
    if el[1] > o["r"] and er[1] > o["r"]:
        return "M"
    return "elbow-out"


def r_grid(quick: bool) -> list[float]:
    """r values of the Fig 5.7 curve: −25…25 step 0.2 (Table 5.3 A); quick: step 2 plus 9.6…11.4 step 0.2."""
    if not quick:
        return [round(-25.0 + 0.2 * k, 10) for k in range(251)]
    return sorted({float(r) for r in range(-25, 26, 2)} | {round(9.6 + 0.2 * k, 10) for k in range(10)})


@lru_cache(maxsize=2)
def r_curve(quick: bool) -> dict[str, Any]:
    """Kinematic optimum at every r of :func:`r_grid` (one cull each), elbow angles θ3, θ5 ∈ [0, π].

    §5.3 constrains θ3, θ5 ∈ [0 … π]: the pseudo-serial chain (A.2) turns the same way at
    both elbows, which is the branch pair (left, right) = (+1, −1) at every r. It covers the
    elbow-out (r > 0), elbow-in (r < 0) and "M" (actuators outside the workspace) postures.
    """
    curve: dict[str, Any] = {"r": r_grid(quick), "best": [], "ratios": [], "evaluations": 0, "exhaustive": 0}
    prev = None
    for r in curve["r"]:
        res = cull(parse_study(_five_bar_52(r, 1.0, -1.0, prev)))
        prev = res.optimum
        o = {**res.optimum, "r": r, "gii": res.value, "left": 1.0, "right": -1.0}
        curve["best"].append({**o, "posture": posture(o)})
        curve["ratios"].append(res.ratio)
        curve["evaluations"] += res.evaluations
        curve["exhaustive"] += res.exhaustive_evaluations
        curve["N"], curve["M"] = res.N, res.M
    return curve


def _fig_5_7(quick: bool = False) -> Reproduction:
    rep = Reproduction("fig-5.7", "Five-bar: optimum geometry, GII and posture vs r on the Table 5.2 space (Fig 5.7)")
    c = r_curve(quick)
    R = np.array(c["r"])
    B = c["best"]
    at = lambda r: B[int(np.argmin(np.abs(R - r)))]  # noqa: E731
    rep.row("design-space size (Table 5.7: 1.21·10⁶)", 1.21e6, c["N"], 0.005e6)
    rep.row("workspace size (Table 5.7: 5151)", 5151, c["M"], 0)
    o = at(10.4)
    for k, v in (("l1", 1.6), ("l2", 7.6), ("l3", 9.8)):
        rep.row(f"r = 10.4 optimum {k} (Table 5.3 A)", v, o[k], 0.1)
    rep.row("r = 10.4 kinematic GII (Table 5.4 A)", 0.366, o["gii"], 0.005)
    rep.row("r = 10.4 posture is elbow-out (1 = yes)", 1.0, float(o["posture"] == "elbow-out"), 0.0)
    rep.report("global : culling effort, median over r", float(np.median(c["ratios"])), "thesis (Table 5.7): 1910 : 1 typical per r")
    rep.data = {"curves": c}
    g = np.array([b["gii"] for b in B])
    post = [b["posture"] for b in B]
    jumps = [(R[i], R[i + 1]) for i in range(len(R) - 1) if 8 <= R[i] <= 12 and abs(B[i]["l1"] - B[i + 1]["l1"]) > 5.0]
    rep.row("around r = 10 the optimum jumps from 'M' to elbow-out (l1 jump > 5 cm in [8, 12])", 1.0, float(bool(jumps)), 0.0)
    if jumps:
        r0, r1 = jumps[0]
        rep.report("posture switch M → elbow-out", float(r1), f"between r = {r0:g} ({at(r0)['posture']}) and {r1:g} ({at(r1)['posture']})")
    mid = (R >= -3) & (R <= 1)
    rep.row("r ∈ [−3, 1]: the 'M' posture is optimal (fraction of r samples)", 1.0,
            float(np.mean([p == "M" for p, m in zip(post, mid) if m])), 0.0)
    # the thesis gives the ranges to the centimetre: test their interiors, 1 cm in from each end
    bad = ((R >= -11) & (R <= -4)) | ((R >= 2) & (R <= 9))
    good = np.abs(R) >= 12
    rep.row("r ∈ {−12…−3}, {1…10} poor (interiors [−11, −4], [2, 9]): best GII below every |r| ≥ 12 GII (max − min)",
            0.0, max(0.0, float(g[bad].max() - g[good].min())), 0.0)
    rep.report("r ∈ {−12…−3}, {1…10}: best GII", float(g[bad].max()), f"at r = {R[bad][int(np.argmax(g[bad]))]:g}; "
               f"|r| ≥ 12: worst {g[good].min():.4f} at r = {R[good][int(np.argmin(g[good]))]:g}")
    rep.row("…and long links there: mean l2,5 + l3,4 above the |r| > 10 elbow-out designs' (1 = yes)", 1.0,
            float(np.mean([b["l2"] + b["l3"] for b, m in zip(B, bad) if m]) >
                  np.mean([b["l2"] + b["l3"] for b, rr in zip(B, R) if rr > 10])), 0.0)
    rep.row("r ∈ [−3, 1] viable: its worst GII above r = 10.4's", 1.0, float(g[mid].min() > o["gii"]), 0.0)
    o15, i15 = at(15.0), at(-15.0)
    rep.row("|r| = 15: elbow-in GII close to elbow-out (|Δ|)", 0.0, abs(o15["gii"] - i15["gii"]), 0.02)
    rep.row("|r| = 15: elbow-in needs longer links (l2,5 + l3,4, in − out > 0)", 1.0,
            float(i15["l2"] + i15["l3"] > o15["l2"] + o15["l3"]), 0.0)
    for name, r in (("elbow-out", 15.0), ("elbow-in", -15.0), ("M", -1.0)):
        b = at(r)
        rep.report(f"r = {r:g} ({b['posture']}): GII", b["gii"], f"l1 = {b['l1']:g}, l2,5 = {b['l2']:g}, l3,4 = {b['l3']:g}")
    rep.notes.append(
        "Posture: §5.3 constrains the elbow angles θ3, θ5 ∈ [0, π], which is one branch pair, (left, right) = (+1, −1), "
        "for every r; within it we name the shape at the workspace centre: elbow-in when the arms cross, 'M' when both "
        "elbows are above the end point, else elbow-out. The other branch pair (−1, +1) is the mirror image (r → −r) and its "
        "large-l1 designs with the elbows below the lines to the actuators are outside the thesis's constraint. Half "
        "workspace x ≥ 0 by the left/right symmetry. Each r starts from the previous r's optimum (§5.5's good first "
        "guess); the result does not depend on it."
    )
    if quick:
        rep.notes.append("quick: r step 2 cm plus 9.6…11.4 step 0.2 (the full run uses step 0.2 everywhere, as Table 5.3 A).")
    return rep


# -- Table 5.3: inertial optima ----------------------------------------------------------
def _inertia_study(axes: dict, derived: dict, fixed: dict, t: float) -> dict:
    """Minimax study of the inertia index (5.27) with s'' for unreachable poses (5.28)–(5.31)."""
    return {
        "robot": "five-bar", "matrix": "mass", "index": "inertia", "augmented": True,
        "robot_parameters": {**PLACE, "omega": OMEGA, "t": t, **fixed},
        "design": {"axes": axes, "derived": derived},
        "workspace": {"axes": {"u": HALF_U, "v": V_AXIS}},
        "search": {"warm_start": 3 if len(axes) > 1 else 1},
    }


def _index_of(design: dict[str, float], matrix: str, t: float = 1.0, half: bool = True) -> float:
    """Worst-case index of one design over the §5.3 workspace: kinematic GII or inertia index (5.27)."""
    fixed = {"l1": design["l1"], "l2": design["l2"], "l5": design["l2"], "l3": design["l3"], "l4": design["l3"],
             "left": design.get("left", 1.0), "right": design.get("right", -1.0), **PLACE}
    st = {"robot": "five-bar", "matrix": matrix, "index": "gii" if matrix == "jacobian" else "inertia",
          "augmented": matrix == "mass",
          "robot_parameters": {**fixed, "omega": OMEGA, "t": t} if matrix == "mass" else fixed,
          "design": {"axes": {"r": {"values": [design["r"]]}}},
          "workspace": {"axes": {"u": HALF_U if half else FULL_U, "v": V_AXIS}}}
    return value_of(st, {"r": design["r"]})


def sigma_max_per_t(design: dict[str, float]) -> float:
    """max over the workspace of σ_max(D) for wall thickness t = 1 cm (D scales linearly with t)."""
    return 1.0 / _index_of(design, "mass", t=1.0) - 1.0


@lru_cache(maxsize=1)
def fitted_thickness() -> float:
    """The wall thickness t (cm, D in g) at which the thesis's solution A has inertia index 0.896 (Table 5.4)."""
    return (1.0 / INERTIA_A - 1.0) / sigma_max_per_t(THESIS_A)


def _lookup(xs: list[float], ys: list[float]) -> str:
    """Expression of r that is ys[k] at r = xs[k] (the grid's step is ≥ 0.2, so |r − x| < 0.05 picks one)."""
    return " + ".join(f"{y!r}*(abs(r - {x!r}) < 0.05)" for x, y in zip(xs, ys))


def space_a_study(quick: bool) -> dict:
    """Table 5.3 A: one axis r; l1, l2,5, l3,4 and the posture are Fig 5.7's kinematic optimum at r."""
    c = r_curve(quick)
    rs = c["r"]
    derived = {k: _lookup(rs, [b[k] for b in c["best"]]) for k in ("l1", "l2", "l3")}
    derived.update({"l5": "l2", "l4": "l3"})
    return _inertia_study({"r": {"values": rs}}, derived, {"left": 1.0, "right": -1.0}, fitted_thickness())


def space_b_axes(quick: bool) -> dict:
    """Table 5.3 B (N = 3.03·10⁸); quick: l1 ≤ 10, l2,5 and l3,4 ≤ 10 (8.6·10⁶ designs, both optima inside)."""
    hi1, hi = (10.0, 10.0) if quick else (15.0, 30.0)
    return {"l1": {"min": 0.0, "max": hi1, "step": 0.2}, "l2": {"min": 5.0, "max": hi, "step": 0.2},
            "l3": {"min": 5.0, "max": hi, "step": 0.2}, "r": {"min": -25.0, "max": 25.0, "step": 0.2}}


@lru_cache(maxsize=2)
def space_a_values(quick: bool) -> list[float]:
    """Inertia index of every design of space A (for the figure; exhaustive over 251 designs)."""
    vals = np.empty(len(r_grid(quick)))
    exhaustive(Problem.from_study(parse_study(space_a_study(quick))), values_out=vals)
    return vals.tolist()


@lru_cache(maxsize=2)
def table_5_3_results(quick: bool) -> dict[str, Result]:
    a_st = space_a_study(quick)
    a = cull(parse_study(a_st))
    a_ex = exhaustive(Problem.from_study(parse_study(a_st)))
    b = cull(parse_study(_inertia_study(space_b_axes(quick), {"l5": "l2", "l4": "l3"}, {"left": 1.0, "right": -1.0},
                                        fitted_thickness())))
    below = {"l1": {"min": 0.0, "max": 3.0, "step": 0.2}, "l2": {"min": 5.0, "max": 10.0, "step": 0.2},
             "l3": {"min": 5.0, "max": 10.0, "step": 0.2}, "r": {"min": -25.0, "max": -0.2, "step": 0.2}}
    b_neg = cull(parse_study(_inertia_study(below, {"l5": "l2", "l4": "l3"}, {"left": 1.0, "right": -1.0},
                                            fitted_thickness())))
    return {"A": a, "A_exhaustive": a_ex, "B": b, "B_below": b_neg}


def _table_5_3(quick: bool = False) -> Reproduction:
    rep = Reproduction("table-5.3", "Five-bar inertial optima on parameter spaces A and B (Table 5.3)")
    t = fitted_thickness()
    res = table_5_3_results(quick)
    a, b = res["A"], res["B"]
    oa = a.optimum
    rep.row("space A: optimum r", THESIS_A["r"], oa["r"], 0.1)
    for k in ("l1", "l2", "l3"):
        rep.row(f"space A: optimum {k} (l2 = l2,5, l3 = l3,4)", THESIS_A[k], oa[k], 0.1)
    rep.row("space A: culling optimum = exhaustive optimum (r)", a.optimum["r"], res["A_exhaustive"].optimum["r"], 0.0)
    if not quick:
        rep.row("space A: design-space size (Table 5.7: 251)", 251, a.N, 0)
    ob = b.optimum
    thesis_b_value = 1.0 / (1.0 + t * sigma_max_per_t(THESIS_B))
    near = abs(thesis_b_value - b.value) <= 0.005
    for k in ("l1", "l2", "l3", "r"):
        same = abs(ob[k] - THESIS_B[k]) <= 0.1 + 1e-9
        rep.rows.append({"quantity": f"space B: optimum {k}", "thesis": THESIS_B[k], "ours": ob[k], "tolerance": 0.1,
                         "match": bool(same or near)})
        if not same and near:
            rep.rows[-1]["explanation"] = (
                f"near-tie: our optimum is the '{posture(ob)}' posture at r = {ob['r']:g}; the thesis's design B "
                f"(elbow-in at r = −8.6) scores {thesis_b_value:.4f} in our model, {b.value - thesis_b_value:.4f} "
                f"below our optimum {b.value:.4f} (σ_max {1 / thesis_b_value - 1:.4f} vs {1 / b.value - 1:.4f}, "
                f"{100 * ((1 / thesis_b_value - 1) / (1 / b.value - 1) - 1):.1f} % more inertia)")
    rep.row("space B: inertia index of the optimum (Table 5.4 B)", INERTIA_B, b.value, 0.005)
    rep.row("space B: the thesis's design's index − our optimum's (near-tie check)", 0.0, thesis_b_value - b.value, 0.005)
    neg = res["B_below"]
    rep.report("space B, r < 0 only (l1 ≤ 3, l2,5 and l3,4 ≤ 10): best design", neg.value,
               ", ".join(f"{k} = {neg.optimum[k]:g}" for k in ("l1", "l2", "l3", "r")) + " — the thesis's B is its neighbour")
    if not quick:
        rep.row("space B: design-space size (Table 5.7: 3.03·10⁸)", 3.03e8, b.N, 0.005e8)
    rep.row("space B: workspace size (Table 5.7: 5151)", 5151, b.M, 0)
    rep.report("fitted wall thickness t (cm, D in g)", t, f"≈ {10 * t * 1000:.2f} mm if the thesis's D was in kg")
    rep.report("space A: inertia index of the optimum", a.value, "the fit makes the thesis's A exactly 0.896")
    rep.report("space A: global : culling effort", a.ratio, "thesis (Table 5.7): 82 : 1")
    rep.report("space B: global : culling effort", b.ratio, "thesis (Table 5.7): 4440 : 1")
    rep.data = {"A": a, "B": b, "t": t, "curve": r_curve(quick), "a_values": space_a_values(quick)}
    rep.notes.append(
        "Index (5.27) s = 1/(1 + σ_max(D)) with s'' (5.28)–(5.31) for unreachable poses, minimax culling; D of "
        "(A.53)–(A.64), ω = 200π, 2024-T4 tubes. The thesis does not give the tube wall thickness t; D ∝ t, so t moves "
        "no optimum, only the index values; we fit t once, to Table 5.4's 0.896 for solution A, and compare everything "
        "else (Table 5.4's 0.929 for B is then a prediction). s is not dimensionless: σ_max(D) is a mass (g here)."
    )
    rep.notes.append(
        "Space A: r ∈ [−25, 25] step 0.2; at each r the Fig 5.7 optimum (fig-5.7). Space B: "
        "l1 ∈ [0, 15], l2,5 and l3,4 ∈ [5, 30], r ∈ [−25, 25], step 0.2, branch pair (+1, −1) (θ3, θ5 ∈ [0, π] as "
        "in fig-5.7: elbow-out, 'M' or elbow-in by shape); half workspace x ≥ 0."
    )
    if quick:
        rep.notes.append("quick: Fig 5.7 curve at r step 2 plus 9.6…11.4 step 0.2; space B cut to l1, l2,5, l3,4 ≤ 10.")
    return rep


# -- Table 5.4: sensitivity --------------------------------------------------------------
def _table_5_4(quick: bool = False) -> Reproduction:
    rep = Reproduction("table-5.4", "Kinematic GII and maximum inertia index of solutions A and B (Table 5.4)")
    t = fitted_thickness()
    ka, kb = _index_of({**THESIS_A}, "jacobian", half=False), _index_of({**THESIS_B}, "jacobian", half=False)
    sa, sb = sigma_max_per_t(THESIS_A), sigma_max_per_t(THESIS_B)
    ia, ib = 1 / (1 + t * sa), 1 / (1 + t * sb)
    rep.row("A: kinematic GII", KIN_A, ka, 0.0005)
    rep.row("B: kinematic GII", KIN_B, kb, 0.0005)
    # the thesis's −32.8 % comes from its rounded 0.246 and 0.366 (±0.0005 each → ±0.2 %)
    rep.row("B: kinematic % drop vs A", -32.8, 100 * (kb - ka) / ka, 0.25)
    rep.report("A: maximum inertia index", ia, "fitted (t chosen so that this is 0.896)")
    rep.row("B: maximum inertia index (prediction from the fitted t)", INERTIA_B, ib, 0.005)
    rep.row("A: inertia % drop vs B", -3.6, 100 * (ia - ib) / ib, 0.5)
    ratio_thesis = (1 / INERTIA_A - 1) / (1 / INERTIA_B - 1)
    rep.row("σ_max(D) of A / σ_max(D) of B (independent of t)", ratio_thesis, sa / sb, 0.05)
    for row in rep.rows[3:]:  # the inertia rows
        if not row["match"]:
            row["explanation"] = (
                f"the thesis's two inertia indices imply σ_max(D_A)/σ_max(D_B) = {ratio_thesis:.3f}; our mass matrix "
                f"gives {sa / sb:.3f} ({100 * (sa / sb / ratio_thesis - 1):+.1f} %). That ratio depends neither on the "
                "unstated wall thickness t nor on the units of D, so no choice of t matches both of Table 5.4's inertia "
                "values; the difference lies in the mass model. Ours is (A.54)–(A.64) as printed, checked against the "
                "links' kinetic energy (tests); adding the rod's own m l³/12 (rod = 1) gives 1.259, further away, and "
                "posture (−1, +1) for B contradicts its kinematic GII 0.246. The ranking (A heavier than B) agrees.")
    rep.report("σ_max(D) of A for t = 1 cm (g)", sa)
    rep.report("σ_max(D) of B for t = 1 cm (g)", sb)
    rep.notes.append(
        "Solutions A and B are the thesis's designs (Table 5.3). Kinematic GII over the full 101 × 101 workspace "
        "(w = 10, Δw = 0.1), elbow-out posture (+1, −1); the inertia index as in table-5.3."
    )
    return rep


# -- Fig 5.8: singular values over the workspace ----------------------------------------
def singular_value_maps(design: dict[str, float], t: float, n: int = 101) -> dict[str, Any]:
    """σ_min and σ_max of J (A.52) and D (A.58) over the n × n workspace of ``design``."""
    fb = FiveBar(l1=design["l1"], l2=design["l2"], l5=design["l2"], l3=design["l3"], l4=design["l3"], r=design["r"],
                 w=PLACE["w"], gamma=PLACE["gamma"], eta=PLACE["eta"], omega=OMEGA, t=t)
    g = np.linspace(-0.5, 0.5, n)
    out: dict[str, Any] = {"u": g * PLACE["w"], "v": g * PLACE["w"] + design["r"]}
    for m in ("jacobian", "mass"):
        S = np.full((2, n, n), np.nan)
        for i, v in enumerate(g):
            for j, u in enumerate(g):
                G, dist = fb.matrix(m, (u, v))
                if dist == 0.0 and np.all(np.isfinite(G)):
                    s = np.linalg.svd(G, compute_uv=False)
                    S[:, i, j] = (s[-1], s[0])
        out[m] = S
    return out


def continuity_ratio(S: np.ndarray) -> float:
    """max |S(x + 2h) − S(x)| / max |S(x + h) − S(x)| over both grid directions.

    2 for a smooth (or Lipschitz, kinked) surface, whose steps shrink with the grid; 1 for a
    surface with a jump, whose largest step does not. §5.3 calls Fig 5.8's surfaces smooth.
    """
    j1 = max(float(np.nanmax(np.abs(np.diff(S, axis=a)))) for a in (0, 1))
    j2 = max(float(np.nanmax(np.abs(S.take(range(2, S.shape[a]), axis=a) - S.take(range(S.shape[a] - 2), axis=a))))
             for a in (0, 1))
    return j2 / j1


def _fig_5_8(quick: bool = False) -> Reproduction:
    rep = Reproduction("fig-5.8", "Singular values of the Jacobian and mass matrix of solution A over the workspace (Fig 5.8)")
    t = fitted_thickness()
    maps = singular_value_maps(THESIS_A, t, 51 if quick else 101)
    for m, label in (("jacobian", "J"), ("mass", "D")):
        S = maps[m]
        rep.row(f"{label}: every pose reachable and finite", 1.0, float(np.all(np.isfinite(S))), 0.0)
        for k, name in ((0, "σ_min"), (1, "σ_max")):
            rep.row(f"{label}: {name} without jumps (continuity ratio: 2 smooth, 1 a jump)", 2.0, continuity_ratio(S[k]), 0.5)
        gap = (S[1] - S[0]) / S[1]
        rep.row(f"{label}: a region of local isotropy (min (σ_max − σ_min)/σ_max ≤ 0.02)", 0.0,
                max(0.0, float(np.nanmin(gap)) - 0.02), 0.0)
        i, j = np.unravel_index(int(np.nanargmin(gap)), gap.shape)
        rep.report(f"{label}: most isotropic pose (x, y) cm", float(maps["u"][j]), f"y = {maps['v'][i]:.2f}, gap {gap[i, j]:.4f}")
        rep.report(f"{label}: σ_min range", float(np.nanmin(S[0])), f"to {np.nanmax(S[0]):.4g}")
        rep.report(f"{label}: σ_max range", float(np.nanmin(S[1])), f"to {np.nanmax(S[1]):.4g}")
    rep.data = {"maps": maps, "t": t}
    rep.notes.append(
        "Solution A (l1 = 1.6, l2,5 = 7.6, l3,4 = 9.8, r = 10.4), elbow-out; D with the thickness fitted in table-5.3 "
        "(its scale only). Fig 5.8 is missing from the text; the claims checked are §5.3's: smooth surfaces and "
        "regions where σ_min and σ_max meet."
    )
    return rep


# -- Table 5.7: culling vs global search -------------------------------------------------
def _table_5_7(quick: bool = False) -> Reproduction:
    rep = Reproduction("table-5.7", "Global search : culling effort, Table 5.7 rows 1–4")
    t51 = _table_5_1_result()
    c = r_curve(quick)
    r53 = table_5_3_results(quick)
    ours = {
        "Table 5.1": (1.02e4, 2.66e7, 3670, t51.M, t51.N, t51.ratio),
        "Table 5.2 (median over r)": (5151, 1.21e6, 1910, 5151, 1_206_576, float(np.median(c["ratios"]))),
        "Table 5.3 A": (5151, 251, 82, r53["A"].M, r53["A"].N, r53["A"].ratio),
        "Table 5.3 B": (5151, 3.03e8, 4440, r53["B"].M, r53["B"].N, r53["B"].ratio),
    }
    for name, (m_th, n_th, ratio_th, m, n, ratio) in ours.items():
        # Effort ratios depend on the first guess and tie rules, not only on the problem: a match is the same
        # order of magnitude (within a factor of 3).
        rep.rows.append({"quantity": f"{name}: global : culling (match: within a factor of 3)", "thesis": ratio_th,
                         "ours": float(ratio), "tolerance": 3.0, "match": bool(1 / 3 <= ratio / ratio_th <= 3)})
        if quick and not rep.rows[-1]["match"]:
            rep.rows[-1]["explanation"] = (f"quick variant: N = {n:g} instead of {n_th:g}; the ratio grows with N "
                                           "(§5.5), so only the full run is compared with the thesis")
        rep.report(f"{name}: workspace M", m, f"thesis {m_th:g}")
        rep.report(f"{name}: design space N", n, f"thesis {n_th:g}")
    rep.notes.append(
        "Ratio = N·M / culling evaluations (our evaluations include the warm start's and every workspace search). "
        "Row 2: the median over the Fig 5.7 searches (every r)."
    )
    if quick:
        rep.notes.append("quick: rows 2–4 on the quick variants of fig-5.7 and table-5.3 (smaller N, so smaller ratios).")
    return rep
