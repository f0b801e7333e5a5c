"""Reproductions of the thesis's numbers, computed from the models (never stored).

Each entry runs the models or studies and returns rows
``{"quantity", "thesis", "ours", "tolerance", "match"}``; conventions chosen where the
text is open are recorded in ``docs/reproduction.md``. Values the thesis does not give
but that a reader wants are listed under ``reported`` (no thesis value, no match).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

import numpy as np

from isocull.cull import cull, exhaustive
from isocull.errors import StudyError
from isocull.indices import condition_number, extreme_singular_values, gii
from isocull.robots import PlanarElbow
from isocull.study import Problem, load_study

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

    def row(self, quantity: str, thesis: float, ours: float, tolerance: float) -> None:
        match = bool(math.isfinite(ours) and abs(ours - thesis) <= tolerance + 1e-12)
        self.rows.append({"quantity": quantity, "thesis": thesis, "ours": float(ours), "tolerance": tolerance, "match": match})

    def report(self, quantity: str, ours: float, note: str = "") -> None:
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
    rep.report("κ(x=0)", float(kappa[i0]))
    rep.report("κ(x=5)", float(kappa[i5]))
    rep.notes.append("Percentages are relative to the smaller value; the thesis gives no GII for this robot.")
    return rep


def _fig_5_2() -> Reproduction:
    rep = Reproduction("fig-5.2", "Minimax culling walk-through of §5.2 (elbow, l2 from (5.23), K = 0.4)")
    study = load_study(study_path("fig-5.2"))
    prob = Problem.from_study(study)
    res = cull(prob)
    ex = exhaustive(prob)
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


REPRODUCTIONS: dict[str, tuple[str, Callable[[], Reproduction]]] = {
    "fig-3.3": ("Elbow torque ellipses: κ and mean σ along y = 2", _fig_3_3),
    "fig-5.2": ("§5.2 minimax culling walk-through", _fig_5_2),
    "table-4.1": ("Planar RR inertial optimization", _table_4_1),
}


def reproduce(rid: str) -> Reproduction:
    """Run reproduction ``rid``; the error lists the known ids."""
    if rid not in REPRODUCTIONS:
        raise StudyError("reproduction id", rid, "unknown; known: " + ", ".join(REPRODUCTIONS))
    return REPRODUCTIONS[rid][1]()
