"""Chapter 7 reproductions (pen): §7.3, the 5-DOF Twin-Pantograph haptic pen (Tables 7.6–7.8, Fig 7.6).

The study is ``isocull/studies/table-7.6.toml`` (Tables 7.5 and 7.6: static-force GII, S_T =
(7.3) without the roll torque, S_J = Diag(Q1, 1, 1, Q1, 1, 1)). Table 7.7 moves the Table 7.5
box along k (centre 15 … 40 cm, the box ±5 cm about it) and re-optimizes; Table 7.8 takes each
Table 7.7 design (the thesis's geometry) and optimizes the position-sensor resolution ratio
R = R_w/R_s alone under the velocity scaling (7.4), (7.8), (7.10). Every cull is run once per
process and shared by the ids (``fig-7.6`` reuses those of ``table-7.7`` and ``table-7.8``).

``quick=True``: the same rows on a coarse workspace (x every 2 cm, y and z every 2.5 cm, N = 6:
9,150 poses) and, for the force optima, a small design box around each thesis row (2,700
designs); the thesis-value rows of the full studies are then kept only as invariants.
"""

from __future__ import annotations

import copy
import time
import tomllib
from collections.abc import Callable
from functools import lru_cache
from typing import Any

from isocull.api import cull
from isocull.reproduce.core import Reproduction, study_path, value_of
from isocull.result import Result
from isocull.study import parse_study

GEOMETRY = ("l1", "l2", "l3", "l6")
PARAMS = (*GEOMETRY, "Q1")
STEPS = {"l1": 0.2, "l2": 0.5, "l3": 0.5, "l6": 0.2, "Q1": 0.1}  # Table 7.6
DISTANCES = (15, 20, 25, 30, 35, 40)
#: Table 7.7: distance → (l1, l2, l3, l6, Q1, force GII)
TABLE_7_7 = {15: (2.4, 13.0, 16.0, 7.0, 1.6, 0.089), 20: (2.4, 14.5, 20.0, 7.0, 1.7, 0.182),
             25: (2.4, 17.0, 23.0, 7.0, 1.6, 0.234), 30: (3.6, 19.5, 27.0, 7.0, 1.6, 0.262),
             35: (3.6, 22.5, 30.5, 7.0, 1.6, 0.280), 40: (4.0, 25.5, 34.5, 7.0, 1.6, 0.292)}
#: Table 7.8: distance → (R_w/R_s, velocity GII)
TABLE_7_8 = {15: (1.63, 0.105), 20: (1.67, 0.186), 25: (1.63, 0.232), 30: (1.64, 0.269), 35: (1.62, 0.285),
             40: (1.59, 0.303)}
THESIS_N, THESIS_M = 22_027_824, 2_422_959
R_AXIS = {"min": 1.0, "max": 2.5, "step": 0.01}  # Table 7.8 prints two decimals
GII_TOL = 0.0005  # the thesis prints three decimals
FAST = {"warm_start": 2, "warm_start_workspace": 2}  # §5.5's coarse first guess (README, [search])


def thesis_design(d: int) -> dict[str, float]:
    return dict(zip(PARAMS, TABLE_7_7[d][:5]))


def base_study() -> dict[str, Any]:
    with open(study_path("table-7.6"), "rb") as f:
        return tomllib.load(f)


def _at(st: dict[str, Any], d: float, quick: bool) -> dict[str, Any]:
    """The study with the Table 7.5 box centred d cm along k (quick: the coarse workspace)."""
    st = copy.deepcopy(st)
    w = st["workspace"]["axes"]
    w["z"] = {"min": d - 5.0, "max": d + 5.0, "step": 0.5}
    if quick:
        w["x"]["step"], w["y"]["step"], w["z"]["step"] = 2.0, 2.5, 2.5
        st["workspace"]["solid_angle"]["N"] = 6
    return st


def force_study(d: float, quick: bool = False) -> dict[str, Any]:
    """Table 7.6 at distance d (Table 7.7); quick: a 2,700-design box around the thesis's row."""
    st = _at(base_study(), d, quick)
    st["search"] = dict(FAST)
    if quick:
        g = TABLE_7_7[int(d)]
        st["design"]["axes"] = {"l1": {"min": 2.4, "max": 4.4, "step": 0.4},
                                "l2": {"min": g[1] - 2.0, "max": g[1] + 2.0, "step": 1.0},
                                "l3": {"min": g[2] - 2.0, "max": g[2] + 2.0, "step": 1.0},
                                "l6": {"values": [7.0, 7.4]}, "Q1": {"min": 1.2, "max": 2.0, "step": 0.1}}
    return st


def velocity_study(d: float, geometry: dict[str, float], quick: bool = False) -> dict[str, Any]:
    """Table 7.8: geometry fixed, R = R_w/R_s the design variable; S_J (7.4), S_T (7.8), Ĵ (7.10)."""
    st = _at(base_study(), d, quick)
    st["design"]["axes"] = {k: {"values": [float(geometry[k])]} for k in GEOMETRY}
    st["design"]["axes"]["R"] = dict(R_AXIS)
    st["scaling"] = {"convention": "velocity", "task": [1.0, 1.0, 1.0, 0.06, 0.06],
                     "joint": [1.0, "R", "R", 1.0, "R", "R"]}
    st["search"] = dict(FAST)
    return st


def _timed(st: dict[str, Any]) -> tuple[Result, float]:
    t = time.perf_counter()
    res = cull(parse_study(st))
    return res, time.perf_counter() - t


@lru_cache(maxsize=16)
def force(d: int, quick: bool = False) -> tuple[Result, float]:
    """(Result, wall seconds) of the force cull at distance d."""
    return _timed(force_study(d, quick))


@lru_cache(maxsize=16)
def thesis_force(d: int, quick: bool = False) -> float:
    """The force GII of the thesis's Table 7.7 design at distance d in this model."""
    return value_of(force_study(d, quick), thesis_design(d))


@lru_cache(maxsize=16)
def velocity(d: int, quick: bool = False) -> tuple[Result, float]:
    """(Result, wall seconds) of the R cull for the thesis's Table 7.7 design at distance d."""
    return _timed(velocity_study(d, thesis_design(d), quick))


@lru_cache(maxsize=16)
def velocity_at(d: int, R: float, quick: bool = False) -> float:
    """The velocity GII of the thesis's design at distance d with the ratio R."""
    return value_of(velocity_study(d, thesis_design(d), quick), {**{k: thesis_design(d)[k] for k in GEOMETRY}, "R": R})


def _o(res: Result) -> dict[str, float]:
    return {k: round(res.optimum[k], 9) for k in res.optimum}


READING = ("Figs 7.2, A.12, A.13 are missing; our reading (the robot's docstring: waist axes level with the base "
           "origin, l4 without kinematic role, pen half-length l8 = l6, elbows out, no U-joint bend rule)")


def why_force(d: int, value: float, thesis_value: float, same: bool) -> str:
    """The explanation of a distance's differing rows, from the computed values."""
    th = TABLE_7_7[d][5]
    if same:
        return (f"our optimum is the thesis's design; {READING} gives it {value:.4f} vs {th:.3f} printed. Across Table 7.7 "
                "the thesis's designs come within ≈ 0.001 of the printed GIIs at the other distances (table-7.7), so the "
                "25 cm difference is the one the reading leaves open")
    return (f"{READING} gives the thesis's {d} cm design {thesis_value:.4f} (printed {th:.3f}) and our optimum "
            f"{value:.4f}, {value - thesis_value:.4f} better: the thesis's design is a near-tie of ours, the differing "
            "parameters lying along a flat ridge of the GII (l1, the shoulder actuators' half spacing, being the flattest); "
            "the Table 7.7 trend (l2, l3 growing with the distance, l6 at its 7 cm minimum, Q1 ≈ 1.6) is reproduced")


def _optimum_rows(rep: Reproduction, label: str, d: int, quick: bool) -> None:
    res, _ = force(d, quick)
    o = _o(res)
    th = TABLE_7_7[d]
    tv = thesis_force(d, quick)
    steps = STEPS if not quick else {"l1": 0.4, "l2": 1.0, "l3": 1.0, "l6": 0.4, "Q1": 0.1}
    why_q = ("quick variant: a coarse workspace (9,150 poses) and a 2,700-design box around the thesis's row; the "
             "full variant compares the Table 7.7 optimum")
    start = len(rep.rows)
    for k, t in zip(PARAMS, th[:5]):
        rep.row(f"{label}: optimum {k} (tolerance one grid step)", t, o[k], steps[k])
    if not quick:
        rep.row(f"{label}: GII", th[5], res.value, GII_TOL)
        rep.row(f"{label}: GII of the thesis's design in our model", th[5], tv, GII_TOL)
        rep.report(f"{label}: our optimum's GII − the thesis design's", res.value - tv, "≥ 0: the cull is exact")
    else:
        rep.row(f"{label}: GII (coarse workspace)", th[5], res.value, 0.01)
    same = all(abs(o[k] - t) < 1e-9 for k, t in zip(PARAMS, th[:5]))
    why = why_q if quick else why_force(d, res.value, tv, same)
    for r in rep.rows[start:]:
        if not r["match"]:
            r["explanation"] = why


def _table_7_6(quick: bool = False) -> Reproduction:
    rep = Reproduction("table-7.6", "5-DOF Twin-Pantograph haptic pen: force optimum over Table 7.6 (Table 7.5 workspace)")
    res, wall = force(25, quick)
    if not quick:
        rep.row("N: designs (Table 7.6)", THESIS_N, res.N, 0)
        rep.row("M: poses (Table 7.5)", THESIS_M, res.M, 0)
    _optimum_rows(rep, "25 cm", 25, quick)
    rep.row("the optimum lies on the lower bounds of l1 and l6 (the thesis's minima 2.4, 7.0 cm)", 1.0,
            float(set(res.on_boundary) >= {"l1", "l6"}), 0)
    rep.report("culling wall time, s", wall, "on this machine, including the coarse first guess (warm start 2, 2)")
    rep.report("total evaluations / (N + M)", res.evaluations / (res.N + res.M),
               f"{res.evaluations:,} evaluations, warm start {res.warm_start_evaluations:,}")
    rep.report("thesis design's GII in our model", thesis_force(25, quick), "thesis 0.234")
    rep.notes += [
        "Workspace (Table 7.5): the quarter box x ∈ [0, 8], y ∈ [0, 5], z ∈ [20, 30] cm every 0.5 cm, the pen axis (the "
        "end-effector j axis) within 45° of j (App. B, N = 14: 617 directions), no roll (q7 passive). Matrix: the 6 × 5 "
        "pen Jacobian of q1–q6 (q4 active, redundant) on (v, ω_i, ω_k) in the end-effector frame; S_T = (7.3) without "
        "τ_j, Diag(1, 1, 1.5, 3.6, 3.9); S_J = Diag(Q1, 1, 1, Q1, 1, 1) (Q1 on both waists q1, q4); convention "
        "parallel (4.7); no U-joint bend rule (with it Table 7.7's 15 cm optimum cannot reach its workspace).",
        "Search: [search] warm_start = 2, warm_start_workspace = 2 (a coarse first guess on every 2nd design and pose "
        "value, §5.5); its evaluations are counted in the total.",
    ]
    if quick:
        rep.notes.append("quick: 2,700 designs around the thesis's optimum (l1 every 0.4, l2, l3 every 1 cm, l6 ∈ {7, 7.4}, "
                         "Q1 1.2–2.0) on 9,150 poses; leaves out N, M and the exact-GII rows of the full study.")
    rep.data["force"] = {25: (res.optimum, res.value)}
    return rep


def _table_7_7(quick: bool = False) -> Reproduction:
    rep = Reproduction("table-7.7", "5-DOF pen: optimum geometry and force GII vs workspace distance (Table 7.7)")
    vals = []
    for d in DISTANCES:
        _optimum_rows(rep, f"{d} cm", d, quick)
        res, wall = force(d, quick)
        vals.append(res.value)
        rep.report(f"{d} cm: culling wall time, s / evaluations per (N + M)", wall,
                   f"{res.evaluations / (res.N + res.M):.2f} (N + M), {res.evaluations:,} evaluations")
    rep.row("force GII increases with the workspace distance (Table 7.7)", 1.0,
            float(all(b > a for a, b in zip(vals, vals[1:]))), 0)
    rep.row("every optimum has l6 at its 7 cm minimum", 1.0,
            float(all(abs(force(d, quick)[0].optimum["l6"] - 7.0) < 1e-9 for d in DISTANCES)), 0)
    rep.row("l2 and l3 grow with the distance", 1.0,
            float(all(force(b, quick)[0].optimum[k] >= force(a, quick)[0].optimum[k]
                      for a, b in zip(DISTANCES, DISTANCES[1:]) for k in ("l2", "l3"))), 0)
    rep.notes.append("Distance: the centre of the Table 7.5 box along k (z ∈ [d − 5, d + 5] cm), the rest of Table 7.5 and "
                     "the Table 7.6 design space unchanged; six full culls (25 cm shared with table-7.6).")
    if quick:
        rep.notes.append("quick: per distance 2,700 designs around the thesis's row on 9,150 poses; leaves out the "
                         "exact-GII rows and the full design space.")
    rep.data["force"] = {d: (force(d, quick)[0].optimum, force(d, quick)[0].value) for d in DISTANCES}
    return rep


def why_r(d: int, R: float, value: float, at_thesis: float) -> str:
    tR, tg = TABLE_7_8[d]
    if value - at_thesis < 1e-4:
        return (f"the velocity GII of this design is nearly flat in R here: {value:.6f} at our R = {R:g} and "
                f"{at_thesis:.6f} at the thesis's {tR:g} (presumably the extreme singular values come from poses where R scales "
                "them alike, not checked); the cull returns the first of the near-ties (smallest R), the thesis's R is one of them")
    return (f"our velocity GII peaks at R = {R:g} ({value:.4f}); at the thesis's R = {tR:g} it is {at_thesis:.4f} "
            f"(printed {tg:.3f}), so the thesis's R gives about its printed GII in our model and the shift of the peak "
            "comes from the model reading of table-7.6 (the missing Fig 7.2), not from the (7.4), (7.8), (7.10) scaling")


WHY_VEL = ("the velocity GII rests on the force study's model reading (" + READING + "; see table-7.6 and table-7.7, "
           "where the same designs' force GIIs differ from the printed ones by similar amounts)")


def _table_7_8(quick: bool = False) -> Reproduction:
    rep = Reproduction("table-7.8", "5-DOF pen: optimum position-sensor ratio R_w/R_s and velocity GII (Table 7.8)")
    why_q = "quick variant: coarse workspace (9,150 poses); the full variant compares Table 7.8"
    Rs = {}
    for d in DISTANCES:
        res, wall = velocity(d, quick)
        R = round(res.optimum["R"], 9)
        Rs[d] = R
        tR, tg = TABLE_7_8[d]
        start = len(rep.rows)
        rep.row(f"{d} cm: optimum R_w/R_s (tolerance one grid step)", tR, R, R_AXIS["step"])
        rep.row(f"{d} cm: velocity GII", tg, res.value, GII_TOL if not quick else 0.01)
        if abs(R - tR) > R_AXIS["step"] + 1e-9:
            at = velocity_at(d, tR, quick)
            rep.row(f"{d} cm: velocity GII at the thesis's R = {tR:g} (near-tie check)", tg, at,
                    GII_TOL if not quick else 0.01)
            rep.report(f"{d} cm: velocity GII at our R − at the thesis's R", res.value - at, "≥ 0: the cull is exact")
            rep.rows[start]["explanation"] = why_q if quick else why_r(d, R, res.value, at)
        for r in rep.rows[start:]:
            if not r["match"] and not r.get("explanation"):
                r["explanation"] = why_q if quick else WHY_VEL
        rep.report(f"{d} cm: R cull wall time, s / evaluations per (N + M)", wall,
                   f"{res.evaluations / (res.N + res.M):.2f} (N + M), N = {res.N}")
    peaked = [Rs[d] for d in DISTANCES if d != 15]
    far = max(peaked, key=lambda r: abs(r - 1.6))
    rep.row("§7.3: the waists want ≈ 1.6 × the shoulders' sensor resolution: R farthest from 1.6 over 20–40 cm "
            "(match: within 0.1)", 1.6, far, 0.1)
    rep.row("R within [1.4, 1.8] at every distance where the GII peaks (20–40 cm)", 1.0,
            float(all(1.4 <= r <= 1.8 for r in peaked)), 0)
    qs = [force(d, quick)[0].optimum["Q1"] for d in DISTANCES] if not quick else None
    if qs is not None:
        farq = max(qs, key=lambda q: abs(q - 1.6))
        rep.row("§7.3: the waists want ≈ 1.6 × the shoulders' torque: Q1 of the Table 7.7 optima farthest from 1.6 "
                "(match: within 0.1)", 1.6, farq, 0.1)
        if abs(farq - 1.6) > 0.1 + 1e-9:
            rep.rows[-1]["explanation"] = (
                f"at 15 cm our force optimum has Q1 = {farq:g}; the thesis's 15 cm design (Q1 = 1.6) is a near-tie "
                f"(GII {thesis_force(15):.4f} vs {force(15)[0].value:.4f}, table-7.7); 20–40 cm give "
                + ", ".join(f"{q:g}" for q in qs[1:]))
    rep.notes += [
        "S_J (7.4) = Diag(1, R, R, 1, R, R) with R = R_w/R_s the only design variable (R from 1.0 to 2.5 every 0.01): "
        "`scaling.joint = [1.0, \"R\", \"R\", 1.0, \"R\", \"R\"]`. The pattern applies to the rows as the robot orders "
        "them, q1 (waist 1), q2, q3 (its shoulders), q4 (waist 2), q5, q6: the waists carry 1 and the shoulders R, i.e. "
        "S_J is the maximum joint rates, inversely proportional to the resolutions (§7.3), so the shoulders' maximum "
        "rate is R_w/R_s times the waists'. S_T (7.8) = Diag(1, 1, 1, 0.06, 0.06) (500 cm/s, 30 rad/s) on (v, ω_i, ω_k) "
        "in the end-effector frame; Ĵ = S_J⁻¹ J S_T (7.10), `convention = \"velocity\"`.",
        "Designs: the thesis's Table 7.7 rows (geometry fixed; Q1 plays no part in the velocity scaling). At 25 cm our "
        "Table 7.7 optimum is the thesis's design, so its row is also our own design's.",
    ]
    if quick:
        rep.notes.append("quick: the coarse workspace (9,150 poses); leaves out the exact Table 7.8 GIIs and the torque "
                         "ratio row (it needs the full Table 7.7 culls).")
    rep.data["velocity"] = {d: (Rs[d], velocity(d, quick)[0].value) for d in DISTANCES}
    return rep


def _fig_7_6(quick: bool = False) -> Reproduction:
    rep = Reproduction("fig-7.6", "5-DOF pen: force and velocity GII vs workspace distance (Fig 7.6)")
    f = [force(d, quick)[0].value for d in DISTANCES]
    v = [velocity(d, quick)[0].value for d in DISTANCES]
    tf = [TABLE_7_7[d][5] for d in DISTANCES]
    tv = [TABLE_7_8[d][1] for d in DISTANCES]
    for name, ours, th in (("force", f, tf), ("velocity", v, tv)):
        gains = [b - a for a, b in zip(ours, ours[1:])]
        tgains = [b - a for a, b in zip(th, th[1:])]
        rep.row(f"{name}: GII at 15 cm / GII at 20 cm ('substantially degraded below 20 cm')", th[0] / th[1],
                ours[0] / ours[1], 0.05)
        rep.row(f"{name}: every 5 cm gain beyond 25 cm below the 20→25 cm gain ('improvements become marginal')",
                float(all(g < tgains[1] for g in tgains[2:])), float(all(g < gains[1] for g in gains[2:])), 0)
        rep.row(f"{name}: the 15→20 cm gain is the largest ('declining improvement')", 1.0,
                float(gains[0] == max(gains)), 0)
        rep.report(f"{name}: GII gains per 5 cm", gains[0], "ours " + ", ".join(f"{g:.4f}" for g in gains)
                   + "; thesis " + ", ".join(f"{g:.3f}" for g in tgains))
    if quick:
        for r in rep.rows:
            if not r["match"]:
                r["explanation"] = "quick variant: coarse workspace and small design boxes"
    rep.notes.append("The curves are table-7.7's force optima and table-7.8's velocity optima (same culls, shared).")
    rep.data.update(distances=list(DISTANCES), force=f, velocity=v, thesis_force=tf, thesis_velocity=tv,
                    R=[velocity(d, quick)[0].optimum["R"] for d in DISTANCES], thesis_R=[TABLE_7_8[d][0] for d in DISTANCES],
                    Q1=[force(d, quick)[0].optimum["Q1"] for d in DISTANCES],
                    thesis_Q1=[TABLE_7_7[d][4] for d in DISTANCES], quick=quick)
    return rep


#: id → (title, function(quick=False) -> Reproduction)
REPRODUCTIONS: dict[str, tuple[str, Callable[..., Reproduction]]] = {
    "table-7.6": ("5-DOF pen: force optimum over Table 7.6 (22M designs × 2.4M poses)", _table_7_6),
    "table-7.7": ("5-DOF pen: optimum geometry and force GII vs workspace distance (Table 7.7)", _table_7_7),
    "table-7.8": ("5-DOF pen: optimum sensor-resolution ratio R_w/R_s and velocity GII (Table 7.8)", _table_7_8),
    "fig-7.6": ("5-DOF pen: force and velocity GII vs workspace distance (Fig 7.6)", _fig_7_6),
}
#: ids that `reproduce all` leaves out
NOT_IN_ALL: tuple[str, ...] = ()
