"""Reproductions of the thesis's numbers, computed from the models (never stored).

Each entry runs the models or studies and returns rows
``{"quantity", "thesis", "ours", "tolerance", "match"}``; conventions chosen where the
text is open are recorded in ``docs/reproduction.md``. Values the thesis does not give
but that a reader wants are listed under ``reported`` (no thesis value, no match).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

import numpy as np

from isocull.cull import CullingSolver, cull, exhaustive
from isocull.errors import StudyError
from isocull.indices import condition_number, extreme_singular_values, gii, inverse_condition
from isocull.robots import PlanarElbow
from isocull.study import Problem, load_study, parse_study

__all__ = ["REPRODUCTIONS", "Reproduction", "reproduce", "study_path"]


def study_path(name: str) -> str:
    """Path of a study shipped with the package (``isocull/studies/NAME.toml``)."""
    p = resources.files("isocull") / "studies" / f"{name}.toml"
    return str(p)


@dataclass
class Reproduction:
    id: str
    title: str
    rows: list[dict[str, Any]] = field(default_factory=list)
    reported: list[dict[str, Any]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    data: dict[str, Any] = field(default_factory=dict)  # for figures (isocull.plots); not in to_dict()

    @property
    def unexplained(self) -> list[dict[str, Any]]:
        """Rows that neither match nor carry a written explanation of the difference."""
        return [r for r in self.rows if not r["match"] and not r.get("explanation")]

    def row(self, quantity: str, thesis: float, ours: float, tolerance: float) -> None:
        match = bool(math.isfinite(ours) and abs(ours - thesis) <= tolerance + 1e-12)
        self.rows.append({"quantity": quantity, "thesis": thesis, "ours": float(ours), "tolerance": tolerance, "match": match})

    def report(self, quantity: str, ours: float, note: str = "") -> None:  # noqa: D401
        self.reported.append({"quantity": quantity, "ours": float(ours), "note": note})

    @property
    def match(self) -> bool:
        return all(r["match"] for r in self.rows)

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "title": self.title, "match": self.match, "rows": self.rows,
                "reported": self.reported, "notes": self.notes}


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


def _fig_5_2() -> Reproduction:
    rep = Reproduction("fig-5.2", "Minimax culling walk-through of §5.2 (elbow, l2 from (5.23), K = 0.4)")
    study = load_study(study_path("fig-5.2"))
    prob = Problem.from_study(study)
    snaps: list[tuple[np.ndarray, np.ndarray]] = []

    def snap(ev) -> bool:
        if ev.phase == "sweep" and ev.done == ev.total:
            snaps.append((solver.ub.astype(float), solver.alive.copy()))
        return False

    solver = CullingSolver(prob, callback=snap)
    res = solver.run()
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
    from isocull.robots import PlanarElbow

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


def _value_of(study: dict, design: dict[str, float]) -> float:
    """GII of one named design under ``study`` (exhaustive over the workspace)."""
    d = json.loads(json.dumps(study))
    d["design"]["axes"] = {k: {"values": [float(v)]} for k, v in design.items()}
    d["design"].pop("initial", None)
    d["search"] = {}
    return exhaustive(Problem.from_study(parse_study(d))).value


def _optimum_rows(rep: Reproduction, label: str, ours: dict[str, float], value: float, thesis: dict[str, float],
                  thesis_gii: float, thesis_design_value: float, steps: dict[str, float], gii_tol: float) -> None:
    """Rows for an optimum under the issue's rule: parameters equal, or the thesis design is a near-tie."""
    near_tie = abs(thesis_design_value - value) <= gii_tol
    for k, tv in thesis.items():
        same = abs(ours[k] - tv) <= 0.5 * steps[k] + 1e-9
        rep.rows.append({"quantity": f"{label}: {k}", "thesis": tv, "ours": ours[k], "tolerance": 0.5 * steps[k],
                         "match": bool(same or near_tie)})
    rep.row(f"{label}: GII", thesis_gii, value, gii_tol)
    rep.row(f"{label}: GII of the thesis's design (near-tie check)", thesis_gii, thesis_design_value, gii_tol)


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
        _optimum_rows(rep, f"α = {alpha:+.0f}°", ours, res.value, thesis, g, _value_of(st, thesis), steps, 0.005)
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
    _optimum_rows(rep, "parallel, actuators free (f2/f1 = Q2, f3/f1 = Q3)", res.optimum, res.value, thesis, 0.22,
                  _value_of(st, thesis), steps, 0.005)
    homo = _value_of(_parallel_study({}, 30.0, (1.0, 5.0, 10.0)), {"l1": 4.75, "l2": 1.75, "l3": 7.75, "theta0": 77.0})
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
    _optimum_rows(rep, "RRR, S_T = Diag(1,3,5), S_J = Diag(4,2,1)", r.optimum, r.value, thesis, 0.104,
                  _value_of(st, thesis), {"l1": 0.2, "l2": 0.2, "l3": 0.2}, 0.005)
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
    _optimum_rows(rep, "RPR (τ1/τ3 = Q1, f2/τ3 = Q2 in 1/cm)", r.optimum, r.value, thesis, 0.203, _value_of(st, thesis),
                  {"l1": 0.5, "Q1": 0.1, "Q2": 0.1}, 0.005)
    rep.row("RPR: GII gain over the RRR with fixed actuators (%)", 95.0, 100.0 * (r.value / rrr_fixed - 1.0), 3.0)
    rep.notes.append(
        "RRR with fixed actuators: workspace step 0.5 cm (at 1 cm the optimum moves to the near-tie (9.4, 6.8, 0), "
        "GII 0.1048 vs 0.1045). RPR: l1 is the distal link from the wrist to the end point (our reading of A.75); "
        "l1 ∈ [0, 10] step 0.5, ratios step 0.1, workspace step 1 cm and θ step 30°."
    )
    return rep


def _table_5_1() -> Reproduction:
    rep = Reproduction("table-5.1", "Seven-parameter kinematic optimum of the five-bar linkage (Table 5.1)")
    P = math.pi / 20
    st = {
        "robot": "five-bar", "matrix": "jacobian", "index": "gii",
        "robot_parameters": {"r": 10.0, "w": 10.0, "left": 1.0, "right": -1.0},
        "design": {"axes": {
            "l1": {"min": 0.0, "max": 3.0, "step": 0.5}, "l2": {"min": 4.0, "max": 10.0, "step": 0.5},
            "l3": {"min": 7.0, "max": 14.0, "step": 0.5}, "l4": {"min": 7.0, "max": 14.0, "step": 0.5},
            "l5": {"min": 4.0, "max": 10.0, "step": 0.5},
            "gamma": {"values": [i * P for i in range(11)]}, "eta": {"values": [i * P for i in range(10)]}}},
        "workspace": {"axes": {"u": {"min": -0.5, "max": 0.5, "step": 0.01}, "v": {"min": -0.5, "max": 0.5, "step": 0.01}}},
        "search": {"warm_start": 2},
    }
    res = cull(parse_study(st))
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


def _five_bar_52(r: float, left: float, right: float) -> dict:
    """Table 5.2 space at distance r: l1 ∈ [0, 15], l2 = l5 and l3 = l4 ∈ [5, 30], step 0.2; x ≥ 0 half workspace."""
    return {
        "robot": "five-bar", "matrix": "jacobian", "index": "gii",
        "robot_parameters": {"r": r, "w": 10.0, "gamma": math.pi / 2, "eta": 0.0, "left": left, "right": right},
        "design": {"axes": {"l1": {"min": 0.0, "max": 15.0, "step": 0.2}, "l2": {"min": 5.0, "max": 30.0, "step": 0.2},
                            "l3": {"min": 5.0, "max": 30.0, "step": 0.2}},
                   "derived": {"l5": "l2", "l4": "l3"}},
        "workspace": {"axes": {"u": {"min": -0.5, "max": 0.5, "step": 0.01, "half": True},
                               "v": {"min": -0.5, "max": 0.5, "step": 0.01}}},
        "search": {"warm_start": 3},
    }


def _fig_5_7() -> Reproduction:
    rep = Reproduction("fig-5.7", "Five-bar: optimum geometry, GII and posture vs r on the Table 5.2 space (Fig 5.7)")
    res = cull(parse_study(_five_bar_52(10.4, 1.0, -1.0)))
    o = res.optimum
    rep.row("design-space size (Table 5.7: 1.21·10⁶)", 1.21e6, res.N, 0.005e6)
    rep.row("workspace size (Table 5.7: 5151)", 5151, res.M, 0)
    for k, v in (("l1", 1.6), ("l2", 7.6), ("l3", 9.8)):
        rep.row(f"r = 10.4, elbow-out optimum {k} (Table 5.3 A)", v, o[k], 0.1)
    rep.row("r = 10.4, elbow-out kinematic GII (Table 5.4 A)", 0.366, res.value, 0.005)
    rep.report("global : culling effort at r = 10.4", res.ratio, "thesis (Table 5.7): 1910 : 1 typical per r")
    curves: dict[str, list] = {"r": [], "out": [], "in": []}
    for r in range(-25, 26, 2):
        curves["r"].append(float(r))
        for key, (lft, rgt) in (("out", (1.0, -1.0)), ("in", (-1.0, 1.0))):
            c = cull(parse_study(_five_bar_52(float(r), lft, rgt)))
            curves[key].append({**c.optimum, "gii": c.value})
    rep.data = {"curves": curves}
    R = np.array(curves["r"])
    best = np.array([max(a["gii"], b["gii"]) for a, b in zip(curves["out"], curves["in"])])
    mid = best[(R >= 1) & (R <= 9)]
    good = best[(R >= 11)]
    rep.row("r ∈ [1, 10] GII below every |r| > 10 GII (max − min)", 0.0, max(0.0, float(mid.max() - good.min())), 0.0)
    if not rep.rows[-1]["match"]:
        lo = [f"{x:g}: {g:.3f}" for x, g in zip(R, best) if 1 <= x <= 9]
        rep.rows[-1]["explanation"] = (
            "our best GII for r ∈ [1, 9] (" + ", ".join(lo) + ") is poor only from r ≈ 5 on; at r = 1–3 it equals the "
            f"|r| > 10 values ({good.min():.3f} at r = 11) with the actuators at the 15 cm bound (long links, as the "
            "thesis says). The thesis's boundary of the 'M' range (r ≤ 1) and ours (r ≈ 3–4) differ."
        )
    at15 = int(np.where(R == 15)[0][0])
    out15, in15 = curves["out"][at15], curves["in"][at15]
    rep.row("r = 15: elbow-in GII close to elbow-out (|Δ|)", 0.0, abs(out15["gii"] - in15["gii"]), 0.02)
    rep.row("r = 15: elbow-in needs longer links (l2 + l3, in − out > 0)", 1.0,
            float(in15["l2"] + in15["l3"] > out15["l2"] + out15["l3"]), 0.0)
    bests = [max(a, b, key=lambda q: q["gii"]) for a, b in zip(curves["out"], curves["in"])]
    jumps = [(R[i], R[i + 1]) for i in range(len(R) - 1)
             if 8 <= R[i] <= 14 and abs(bests[i]["l1"] - bests[i + 1]["l1"]) > 5.0]
    rep.row("the optimum's l1 jumps (> 5 cm) between r samples around r = 10 (in [8, 14])", 1.0, float(bool(jumps)), 0.0)
    if jumps:
        rep.report("where the optimum jumps (posture switch)", float(jumps[0][1]), f"between r = {jumps[0][0]:g} and {jumps[0][1]:g}")
    rep.row("r ∈ [−3, 1] is viable: its best GII exceeds r = 10.4's elbow-out GII", 1.0,
            float(best[(R >= -3) & (R <= 1)].min() > res.value), 0.0)
    rep.notes.append(
        "Postures are the two mirror-symmetric elbow branches: (+1, −1) is elbow-out for r > 0, (−1, +1) elbow-in; "
        "for r < 0 they swap (the curves are mirror images in r). The thesis's 'M' posture, best for r ∈ [−3, 1], is "
        "the branch that wins there with the actuators far apart (l1 at its 15 cm bound). r step 2 cm for the curves; "
        "half workspace x ≥ 0 by the left/right symmetry (valid for these two postures)."
    )
    return rep


REPRODUCTIONS: dict[str, tuple[str, Callable[[], Reproduction]]] = {
    "fig-3.3": ("Elbow torque ellipses: κ and mean σ along y = 2", _fig_3_3),
    "fig-5.2": ("§5.2 minimax culling walk-through", _fig_5_2),
    "table-4.1": ("Planar RR inertial optimization", _table_4_1),
    "sec-4.3": ("Planar parallel robot: task-space goals, α = ±30°, 0° and the Fig 4.3 trend", _sec_4_3),
    "sec-4.4": ("Actuator selection: parallel robot, RRR (Figs 4.6, 4.7, fixed ratios), RPR", _sec_4_4),
    "table-5.1": ("Five-bar seven-parameter kinematic optimum and its symmetry", _table_5_1),
    "fig-5.7": ("Five-bar optimum geometry, GII and posture vs r (Table 5.2 space)", _fig_5_7),
}


def reproduce(rid: str) -> Reproduction:
    """Run reproduction ``rid``; the error lists the known ids."""
    if rid not in REPRODUCTIONS:
        raise StudyError("reproduction id", rid, "unknown; known: " + ", ".join(REPRODUCTIONS))
    return REPRODUCTIONS[rid][1]()
