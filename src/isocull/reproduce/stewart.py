"""§5.4–5.5: the Stewart platform (Tables 5.5–5.10 and Table 5.7's last row).

The study is ``isocull/studies/table-5.5.toml`` (Tables 5.5 and 5.6). The culls are run once
per process and shared by the rows: the study as the thesis ran it (an arbitrary first
candidate: the middle of every axis, (5.3)), started from the optimum and from the farthest
design (Table 5.10), the double-spacing check of §5.4, and the coarse first guess of §5.5 (the
shipped study's ``[search]``). ``quick=True`` runs the same rows on a 36,000-design,
coarse-workspace version for the test suite.
"""

from __future__ import annotations

import copy
import math
import time
import tomllib
from functools import lru_cache
from typing import Any

from isocull.api import cull, exhaustive
from isocull.reproduce.core import Reproduction, study_path, value_of
from isocull.result import Result
from isocull.study import parse_study

THESIS = {"l1": 16.5, "l6": 10.0, "l7": 10.0, "L": 0.7, "eta1": 118.0}  # Table 5.5 (η in degrees)
THESIS_GII = 0.281
THESIS_DOUBLE = {"l1": 17.0, "l6": 10.0, "l7": 10.0, "L": 0.7, "eta1": 120.0}  # §5.4, half the resolution
THESIS_DOUBLE_GII = 0.285
THESIS_DOUBLE_EVALS = 8.77e5  # §5.5
FARTHEST = {"l1": 1.0, "l6": 20.0, "l7": 20.0, "L": 1.5, "eta1": 130.0}  # §5.5
STEPS = {"l1": 0.5, "l6": 0.5, "l7": 0.5, "L": 0.1, "eta1": 1.0}
# Table 5.8: (present, culled, parameter evaluations, workspace evaluations) per loop
TABLE_5_8 = [(13_702_689, 12_498_014, 27_405_378, 5_680_584), (1_204_675, 1_204_049, 2_409_350, 5_680_584),
             (626, 353, 1_252, 5_680_584), (273, 271, 546, 5_680_584), (2, 1, 4, 5_680_584), (1, 0, 0, 0)]
TABLE_5_9 = {"minimum": (1.37e7, 2.84e7), "maximum": (2.98e7, 2.84e7), "actual": (1.52e7, 2.84e7)}
TABLE_5_10 = {"arbitrary": 4.36e7, "optimum": 3.64e7, "farthest": 4.52e7}
RATIO_5_7 = 1.79e6  # Table 5.7, last row
EXHAUSTIVE_YEARS = 1200.0  # §5.5: "over 1,200 years" by global search on an SGI O2
CULLING_HOURS = 6.0  # §5.5: "less than 6 hours" by culling


def base_study() -> dict[str, Any]:
    with open(study_path("table-5.5"), "rb") as f:
        return tomllib.load(f)


def _double(st: dict[str, Any], factor: int = 2) -> dict[str, Any]:
    """The study with ``factor`` × the sample spacing of every parameter and workspace dimension (§5.4)."""
    d = copy.deepcopy(st)
    for a in d["design"]["axes"].values():
        a["step"] *= factor
    for name, a in d["workspace"]["axes"].items():
        a["step"] *= factor
    d["workspace"]["solid_angle"].pop("N", None)  # N from (B.3)/(B.4) for the coarser box
    return d


def _halve(st: dict[str, Any]) -> dict[str, Any]:
    """The study at half the design spacing (table-5.5-fine: 3.9·10⁸ designs), same workspace."""
    d = copy.deepcopy(st)
    for a in d["design"]["axes"].values():
        a["step"] /= 2
    return d


def _variant(quick: bool, *, search: dict | None = None, initial: dict | None = None, double: bool = False) -> dict:
    st = base_study()
    if quick:  # 4 × the design spacing, 2 × the workspace spacing
        st = _double(st, 1)
        for k, a in st["design"]["axes"].items():
            a["step"] *= 4 if k != "L" else 2
            if k in ("l1", "l6", "l7"):
                a["max"] = 19.0
        for a in st["workspace"]["axes"].values():
            a["step"] *= 2
        st["workspace"]["solid_angle"].pop("N", None)
    if double:
        st = _double(st)
    st["search"] = dict(search or {})
    if initial is not None:
        st["design"]["initial"] = dict(initial)
    return st


@lru_cache(maxsize=2)
def results(quick: bool = False) -> dict[str, Any]:
    """Every cull the rows need, with its wall time (the rows are computed, never stored)."""
    out: dict[str, Any] = {}

    def run(name: str, st: dict) -> Result:
        t = time.perf_counter()
        res = cull(parse_study(st))
        out[name] = res
        out[name + "_s"] = time.perf_counter() - t
        return res

    arb = run("arbitrary", _variant(quick))
    opt = {k: (math.degrees(v) if k == "eta1" else v) for k, v in arb.optimum.items() if k in THESIS}
    out["optimum_deg"] = opt
    run("optimum", _variant(quick, initial=opt))
    run("farthest", _variant(quick, initial=FARTHEST))
    run("double", _variant(quick, double=True))
    run("warm", _variant(quick, search=base_study()["search"]))
    out["thesis_design_gii"] = value_of(_variant(quick), {k: (math.radians(v) if k == "eta1" else v) for k, v in THESIS.items()})
    out["exhaustive_pairs_per_s"] = exhaustive_rate(_variant(quick))
    return out


def exhaustive_rate(st: dict) -> float:
    """Measured pairs per second of the engine's exhaustive loop on the first design of ``st``.

    The front door's :func:`~isocull.api.exhaustive` on the sub-study of that one design (every
    design axis at its first value) and the whole workspace: the search compiles (or loads) and
    triggers its loop before the timing (:attr:`Result.compile_s`), so its ``wall_s`` is the loop alone.
    """
    one = copy.deepcopy(st)
    for a in one["design"]["axes"].values():
        a["max"] = a["min"]
    res = exhaustive(parse_study(one))
    return res.M / res.wall_s


def _deg(o: dict[str, float]) -> dict[str, float]:
    return {k: (round(math.degrees(v), 9) if k == "eta1" else v) for k, v in o.items()}


def _why_geometry(R: dict[str, Any]) -> str:
    """Why the optimum's parameters and GII differ from Table 5.5 (the explanation of those rows)."""
    return (
        "Fig 5.9 is missing. Our reading (the standard hexapod: three leg pairs on the base, the platform the base "
        f"scaled by L and turned by 180°, docs/reproduction-notes.md) gives the thesis's design a GII of "
        f"{R['thesis_design_gii']:.4f} and its own optimum {R['arbitrary'].value:.4f}; no reading we tried makes the "
        "printed design optimal (the notes list eleven with their optima), so the optimum's parameters and GII differ "
        "while N, M, the effort and every qualitative claim are reproduced.")


def _optimum_rows(rep: Reproduction, R: dict[str, Any], quick: bool, why: str) -> None:
    """Table 5.5 (the first rows of the reproduction): N, M, the optimum and its GII, its symmetry."""
    arb = R["arbitrary"]
    o = _deg(arb.optimum)
    if not quick:
        rep.row("N: designs (Table 5.8, loop 0)", 13_702_689, arb.N, 0)
        rep.row("M: poses (Table 5.6)", 5_680_584, arb.M, 0)
        for k, tv in THESIS.items():
            rep.rows.append({"quantity": f"optimum {k}", "thesis": tv, "ours": o[k], "tolerance": STEPS[k] / 2,
                             "match": abs(o[k] - tv) <= STEPS[k] / 2 + 1e-9})
        rep.row("optimum GII", THESIS_GII, arb.value, 0.0005)
        rep.row("GII of the thesis's design (near-tie check)", THESIS_GII, R["thesis_design_gii"], 0.0005)
        for row in rep.rows[2:]:
            if not row["match"]:
                row["explanation"] = why
    rep.row("symmetric optimum: l6 − l7 within one step (thesis: l6 = l7)", 0.0, o["l6"] - o["l7"], STEPS["l6"])
    rep.row("optimum L < 1: platform smaller than the base (thesis 0.7)", 1.0, float(o["L"] < 1.0), 0)
    rep.row("optimum η within 3° of 120° (thesis 118°)", 120.0, o["eta1"], 3.0)


def _effort_rows(rep: Reproduction, arb: Result) -> None:
    """Tables 5.8 (per-loop effort) and 5.9 (minimum, maximum and actual evaluations)."""
    rep.row("every design but the optimum culled (Table 5.8 total)", arb.N_feasible - 1, sum(r.culled for r in arb.loops), 0)
    rep.row("a complete workspace search evaluates M poses (Table 5.8)", arb.M,
            max(r.workspace_evaluations for r in arb.loops), 0)
    for i, r in enumerate(arb.loops):
        th = TABLE_5_8[i] if i < len(TABLE_5_8) else None
        rep.report(f"Table 5.8 loop {i}: present / culled / design / workspace evaluations",
                   r.present, f"culled {r.culled:,}, design {r.design_evaluations:,}, workspace {r.workspace_evaluations:,}"
                   + ("" if th is None else f"; thesis {th[0]:,} / {th[1]:,} / {th[2]:,} / {th[3]:,}")
                   + ("" if r.complete else "; search truncated (§5.5)"))
    rep.report("Table 5.8: loops", len(arb.loops), f"thesis {len(TABLE_5_8)} (loops 0–5)")
    n_min = arb.N_feasible - 1
    n_max = 2 * sum(r.present for r in arb.loops)
    rep.report("Table 5.9 minimum design evaluations (each design once)", n_min, f"thesis {TABLE_5_9['minimum'][0]:.3g}")
    rep.report("Table 5.9 maximum design evaluations (two poses per design per loop)", n_max, f"thesis {TABLE_5_9['maximum'][0]:.3g}")
    rep.report("Table 5.9 actual design evaluations", arb.design_evaluations, f"thesis {TABLE_5_9['actual'][0]:.3g}")
    rep.report("Table 5.9 actual workspace evaluations", arb.workspace_evaluations, f"thesis {TABLE_5_9['actual'][1]:.3g}")
    rep.report("Table 5.9 actual total evaluations", arb.evaluations, f"thesis 4.36e7 = 2.25 (N+M); ours {arb.evaluations / (arb.N + arb.M):.2f} (N+M)")
    rep.row("design evaluations within Table 5.9's [minimum, maximum]", 1.0, float(n_min <= arb.design_evaluations <= n_max), 0)


def _start_rows(rep: Reproduction, R: dict[str, Any]) -> float:
    """Table 5.10: the effort's sensitivity to the first candidate; returns the mean evaluations of its starts."""
    ev = {k: R[k].evaluations for k in ("arbitrary", "optimum", "farthest")}
    mean = sum(ev.values()) / 3
    th_mean = sum(TABLE_5_10.values()) / 3
    for k, v in ev.items():
        rep.report(f"Table 5.10 {k} start: evaluations (% from the mean)", v,
                   f"{100 * (v / mean - 1):+.1f} %; thesis {TABLE_5_10[k]:.3g} ({100 * (TABLE_5_10[k] / th_mean - 1):+.1f} %)")
    rep.row("Table 5.10: starting at the optimum costs least", 1.0, float(ev["optimum"] <= min(ev.values())), 0)
    same = all(R[k].design_index == R["arbitrary"].design_index for k in ("optimum", "farthest", "warm"))
    rep.row("Table 5.10: the same optimum from every start", 1.0, float(same), 0)
    return mean


def _resolution_rows(rep: Reproduction, R: dict[str, Any], quick: bool, why: str) -> None:
    """§5.4: the resolution check at double spacing."""
    arb, dbl = R["arbitrary"], R["double"]
    o, od = _deg(arb.optimum), _deg(dbl.optimum)
    if not quick:
        for k, tv in THESIS_DOUBLE.items():
            rep.rows.append({"quantity": f"double spacing: optimum {k}", "thesis": tv, "ours": od[k],
                             "tolerance": STEPS[k], "match": abs(od[k] - tv) <= STEPS[k] + 1e-9})
        rep.row("double spacing: GII", THESIS_DOUBLE_GII, dbl.value, 0.0005)
        for row in rep.rows[-6:]:
            if not row["match"]:
                row["explanation"] = why
        rep.row("double spacing: evaluations (match: within a factor of 3)", THESIS_DOUBLE_EVALS, dbl.evaluations,
                2 * THESIS_DOUBLE_EVALS)
    change = 100 * abs(dbl.value - arb.value) / arb.value
    rep.rows.append({"quantity": "GII change between the resolutions, % (match: < 5 %, the thesis's 'resolution is "
                     "adequate')", "thesis": 1.4, "ours": change, "tolerance": 5.0, "match": bool(change < 5.0)})
    if quick and not rep.rows[-1]["match"]:
        rep.rows[-1]["explanation"] = ("quick variant: its grid is already 2–4 × coarser than Table 5.5's, so the check "
                                       "compares 4–8 × the thesis spacing with 2–4 ×; the full run tests the claim")
    worst = max(abs(od[k] - o[k]) / max(abs(o[k]), 1e-9) for k in THESIS) * 100
    rep.report("largest relative parameter change between the resolutions, %", worst, "thesis: 3 %")


def _cost_rows(rep: Reproduction, R: dict[str, Any], quick: bool, mean: float) -> None:
    """§5.5's coarse first guess, Table 5.7's last row, and the global search's cost against culling's."""
    arb, warm = R["arbitrary"], R["warm"]
    net = 100 * (1 - warm.evaluations / mean)
    rep.report("coarse first guess: evaluations including the coarse runs", warm.evaluations,
               f"{warm.evaluations / (warm.N + warm.M):.2f} (N+M); warm start {warm.warm_start_evaluations:,}")
    rep.rows.append({"quantity": "coarse first guess: net effort reduction vs the mean of Table 5.10's starts, % "
                     "(match: a reduction)", "thesis": 9.9, "ours": net, "tolerance": math.inf, "match": bool(net > 0)})
    rep.rows.append({"quantity": "Table 5.7: global : culling (match: within a factor of 3)", "thesis": RATIO_5_7,
                     "ours": float(arb.ratio), "tolerance": 3.0, "match": bool(1 / 3 <= arb.ratio / RATIO_5_7 <= 3)})
    if quick and not rep.rows[-1]["match"]:
        rep.rows[-1]["explanation"] = "quick variant: N·M is 10⁴ times smaller; the ratio grows with the problem (§5.5)"
    rate = R["exhaustive_pairs_per_s"]
    years = arb.N * arb.M / rate / 3.156e7
    rep.report("exhaustive loop rate on this machine, pairs/s", rate, "measured on one design × M poses")
    rep.report("global search time extrapolated, years", years,
               f"thesis: over {EXHAUSTIVE_YEARS:,.0f} years on an SGI O2; {arb.N * arb.M:.3g} pairs")
    rep.report("culling wall time, s (arbitrary start)", R["arbitrary_s"], f"thesis: under {CULLING_HOURS:g} hours")
    rep.report("culling wall time, s (coarse first guess, the shipped study)", R["warm_s"], "")


_NOTES_5_5 = [
    "Workspace (Table 5.6): x ∈ [0, 5] (the jk-plane symmetry), y, z − 25 ∈ [−5, 5] step 0.625 cm; the platform's k "
    "axis in a 30° cone (App. B, N = 7: 168 samples) combined with a roll of ±30° every 5° (13), as tilt-and-torsion "
    "angles (isocull.model.orientation). S_T = Diag(1, 1, 1, 12, 12, 12): a torque/force scale factor of 12 cm (4.7).",
    "'Arbitrary' first candidate: the middle of every axis (5.3). Our engine evaluates a design's second pose only "
    "if the first did not cull it and stops a candidate's workspace search once it is beaten (§5.5's proposal, "
    "boundary poses first), so per-loop counts are not the thesis's; the totals are compared instead.",
    "Coarse first guess (§5.5): the study at double spacing of every parameter and workspace dimension, then the fine "
    "design grid within one coarse step of its optimum on the same coarse workspace; its evaluations are counted.",
]


def _table_5_5(quick: bool = False) -> Reproduction:
    rep = Reproduction("table-5.5", "Stewart platform kinematic optimum and culling effort (Tables 5.5–5.10)")
    R = results(quick)
    why = _why_geometry(R)
    _optimum_rows(rep, R, quick, why)
    _effort_rows(rep, R["arbitrary"])
    mean = _start_rows(rep, R)
    _resolution_rows(rep, R, quick, why)
    _cost_rows(rep, R, quick, mean)
    rep.notes += _NOTES_5_5
    if quick:
        rep.notes.append("quick: design steps 2, 2, 2 cm, 0.2, 4° and the workspace at double spacing (N = 36,000); "
                         "leaves out the thesis-value rows of the full study (N, M, the optimum and its GII).")
    return rep


def _table_5_5_fine() -> Reproduction:
    """Beyond the thesis: the design spacing halved (3.9·10⁸ designs), the Table 5.6 workspace."""
    rep = Reproduction("table-5.5-fine", "Stewart platform at half the design spacing (3.9·10⁸ designs)")
    st = _halve(base_study())
    t = time.perf_counter()
    res = cull(parse_study(st))
    wall = time.perf_counter() - t
    base = cull(parse_study(base_study()))  # the shipped study (only this cull of the table-5.5 rows is needed)
    o, ob = _deg(res.optimum), _deg(base.optimum)
    for k in THESIS:
        rep.report(f"optimum {k}", o[k], f"Table 5.5 grid: {ob[k]:g}")
    rep.report("GII", res.value, f"Table 5.5 grid: {base.value:.4f}")
    rep.report("N", res.N, "")
    rep.report("evaluations", res.evaluations, f"{res.evaluations / (res.N + res.M):.2f} (N+M)")
    rep.report("wall time, s", wall, "")
    rep.row("finer grid is at least as good (it contains the coarse one)", 1.0, float(res.value >= base.value), 0)
    rep.notes.append("Not part of `reproduce all` (minutes and ≈ 4 GB of culling state); docs/benchmarks.md has a run.")
    return rep
