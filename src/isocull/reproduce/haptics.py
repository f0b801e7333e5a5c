"""Reproduction of chapter 8's numbers: Table 8.1 (the haptic pen's datasheet) and §8.6's stability.

``table-8.1`` wraps :func:`isocull.haptics.datasheet.datasheet` (the Table 7.6 design at home)
as thesis-vs-ours rows: Table 8.1's printed value per axis (the numbers of
:data:`isocull.haptics.datasheet.THESIS`), ours, the datasheet's own match rule (±5 % or the
printed rounding for model rows, the rounding intervals for the rows derived from the thesis's
own data) and its numbered explanations; the minimum F/T row is an input (reported, not
matched). ``sec-8.6`` runs the corner test of :mod:`isocull.haptics.corner` with the thesis's
gains and a ten-times-stiffer set and reports their stability figures (the thesis judges Fig 8.10
by eye: its rows are "stable" = 1 and "unstable" = 0).
"""

from __future__ import annotations

import math
import re

from isocull.reproduce.core import Reproduction

__all__ = ["REPRODUCTIONS"]


def _base(name: str) -> str:
    return re.sub(r"\s*\(.*\)$", "", name)


def _table_8_1() -> Reproduction:
    from isocull.haptics.datasheet import AXES, THESIS, TOLERANCE, datasheet

    ds = datasheet()
    rep = Reproduction("table-8.1", "Haptic pen performance specifications (Table 8.1) from the Table 7.6 design")
    for r in ds.rows:
        label = f"{r.name}, {r.axis} ({r.unit})"
        if r.ours is None:
            rep.report(label, math.nan, r.status)
            continue
        if r.status == "input":
            rep.report(label, r.ours, "an input: the thesis's measured value (static friction)")
            continue
        base = _base(r.name)
        if base in THESIS and r.axis in AXES:
            thesis, digit = THESIS[base][0][AXES.index(r.axis)]
        elif base == "unbalanced weight":
            thesis, digit = 130.0, 1.0  # the upper end of "70 g – 130 g"
            label = "unbalanced weight, upper end of the workspace range (g)"
        else:
            continue
        tol = max(TOLERANCE * abs(thesis), 0.5 * digit)
        match = r.status == "match"
        row = {"quantity": label + (f" [{r.note}]" if r.note else ""), "thesis": float(thesis), "ours": float(r.ours),
               "tolerance": tol, "match": match}
        if not match and r.explanation is not None:
            row["explanation"] = ds.explanations[r.explanation]
        rep.rows.append(row)
    w = ds.readings.get("unbalanced_weight_g")
    if w:
        rep.rows.append({"quantity": "unbalanced weight, lower end of the workspace range (g)", "thesis": 70.0,
                         "ours": float(w[0]), "tolerance": 3.5, "match": abs(w[0] - 70.0) <= 3.5})
    rep.notes.append("Rows `(Table 8.1 data)` recompute peak acceleration and dynamic range from Table 8.1's own peak and "
                     "minimum F/T and (8.2): they must match (the thesis's arithmetic). Rows `(our peak)` use our peak "
                     "F/T from assumed catalogue-class torque limits. Readings: docs/reproduction-notes.md, 'table-8.1'.")
    return rep


def _sec_8_6() -> Reproduction:
    from isocull.haptics.corner import DECAY_MAX, TOO_STIFF, run_corner

    rep = Reproduction("sec-8.6", "Hard contact in the stiff box's corner (§8.6, Figs 8.10, 8.11), simulated")
    for gains, label, thesis in ((None, "thesis", 1.0), (TOO_STIFF, "too-stiff", 0.0)):
        run = run_corner() if gains is None else run_corner(gains, label)
        f = run.figures
        row = {"quantity": f"{label} gains {run.gains}: stable (1) / unstable (0)", "thesis": thesis,
               "ours": 1.0 if run.stable else 0.0, "tolerance": 0.0, "match": run.stable == bool(thesis)}
        if label == "too-stiff":
            row["quantity"] += " — not in the thesis: the check must be able to fail"
        rep.rows.append(row)
        rep.report(f"{label}: median decay of the impact oscillation (≤ {DECAY_MAX})", f["decay_ratio_median"])
        rep.report(f"{label}: bounces per second while pressing", f["bounces_per_s_pressing"])
        rep.report(f"{label}: net energy into the hand (N·cm)", f["energy_into_hand_Ncm"],
                   f"of {f['energy_exchanged_Ncm']:.1f} N·cm exchanged")
        for k, v in f["peak_penetration_cm"].items():
            rep.report(f"{label}: peak penetration, {k} (cm)", v)
    rep.notes.append("The thesis shows Fig 8.10 and calls the system 'very stable'; our check is numeric (decay, bounces, "
                     "energy: isocull.haptics.corner). Figures: `isocull haptics corner --plots DIR`.")
    return rep


REPRODUCTIONS = {
    "table-8.1": ("Haptic pen datasheet (Table 8.1) from the Table 7.6 design", _table_8_1),
    "sec-8.6": ("Hard-contact stability in the box corner (§8.6), simulated pen, thesis vs too-stiff gains", _sec_8_6),
}
