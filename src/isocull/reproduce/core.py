"""Shared pieces of the reproductions: the report type and the near-tie rule."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

from isocull.api import cull
from isocull.studies import study_path
from isocull.study import parse_study

__all__ = ["Reproduction", "optimum_rows", "study_path", "value_of"]


@dataclass
class Reproduction:
    id: str
    title: str
    rows: list[dict[str, Any]] = field(default_factory=list)
    reported: list[dict[str, Any]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    data: dict[str, Any] = field(default_factory=dict)  # for figures (isocull.viz.plots); not in to_dict()
    seconds: float = math.nan  # wall time of the run (set by reproduce())
    quick: bool = False  # the smaller test-suite variant was run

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

    def explanations(self) -> list[str]:
        """The distinct explanations, in row order: explanation k (1-based) is ``explanations()[k - 1]``."""
        out: list[str] = []
        for r in self.rows:
            e = r.get("explanation")
            if e and e not in out:
                out.append(e)
        return out

    def explanation_number(self, row: dict[str, Any]) -> int | None:
        """The number of ``row``'s explanation (rows sharing a text share the number), None without one."""
        e = row.get("explanation")
        return self.explanations().index(e) + 1 if e else None

    def to_dict(self) -> dict[str, Any]:
        rows = [{**r, "explanation_no": self.explanation_number(r)} if r.get("explanation") else r for r in self.rows]
        return {"id": self.id, "title": self.title, "match": self.match, "rows": rows,
                "reported": self.reported, "notes": self.notes, "seconds": self.seconds, "quick": self.quick}


def value_of(study: dict, design: dict[str, float]) -> float:
    """Index of one named design under ``study``, searched over the whole workspace.

    A one-design cull: its only candidate's workspace search is never cut short (there is
    no incumbent), so the value is the exhaustive one, and the engine's exhaustive loop
    (≈ 7 s of compilation per robot matrix) is not needed.
    """
    d = json.loads(json.dumps(study))
    d["design"]["axes"] = {k: {"values": [float(v)]} for k, v in design.items()}
    d["design"].pop("initial", None)
    d["search"] = {}
    return cull(parse_study(d)).value


def optimum_rows(rep: Reproduction, label: str, ours: dict[str, float], value: float, thesis: dict[str, float],
                  thesis_gii: float, thesis_design_value: float, steps: dict[str, float], gii_tol: float) -> None:
    """Rows for an optimum under the issue's rule: parameters equal, or the thesis design is a near-tie."""
    near_tie = abs(thesis_design_value - value) <= gii_tol
    for k, tv in thesis.items():
        same = abs(ours[k] - tv) <= 0.5 * steps[k] + 1e-9
        rep.rows.append({"quantity": f"{label}: {k}", "thesis": tv, "ours": ours[k], "tolerance": 0.5 * steps[k],
                         "match": bool(same or near_tie)})
    rep.row(f"{label}: GII", thesis_gii, value, gii_tol)
    rep.row(f"{label}: GII of the thesis's design (near-tie check)", thesis_gii, thesis_design_value, gii_tol)

