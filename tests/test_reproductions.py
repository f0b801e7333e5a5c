"""The thesis reproductions match (each computed from the models, never stored)."""

from __future__ import annotations

import json

import pytest

from isocull.cli.main import main
from isocull.reproduce import reproduce


@pytest.mark.parametrize("rid", ["fig-3.3", "fig-5.2", "table-4.1"])
def test_reproduction_matches(rid):
    """Every row of the reproduction is within its tolerance of the thesis."""
    rep = reproduce(rid)
    bad = [r for r in rep.rows if not r["match"]]
    assert not bad, bad
    assert len(rep.rows) >= 3


def test_sec_4_3_matches_or_explains():
    """§4.3: the α = ±30°, 0° optima match (or are documented near-ties/mirrors); any miss is explained."""
    rep = reproduce("sec-4.3")
    assert not rep.unexplained, rep.unexplained
    alpha_rows = [r for r in rep.rows if r["quantity"].startswith("α")]
    assert len(alpha_rows) >= 20 and all(r["match"] for r in alpha_rows)


def test_fig_5_2_candidates_and_json(capsys):
    """`reproduce fig-5.2 --json` follows the documented schema and the candidate order 6, 3.3, 4.5."""
    assert main(["reproduce", "fig-5.2", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["id"] == "fig-5.2" and d["rows"]
    assert set(d["rows"][0]) == {"quantity", "thesis", "ours", "tolerance", "match"}
    cands = [r["ours"] for r in d["rows"] if r["quantity"].startswith("candidate")]
    assert cands == [6.0, 3.3, 4.5]


def test_table_4_1_rows_use_thesis_symbols(capsys):
    """Optimum parameters appear as rows named l1, l2 and the index as GII."""
    assert main(["reproduce", "table-4.1", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    q = [r["quantity"] for r in d["rows"]]
    assert sum(s.endswith(": l1") for s in q) == 3 and sum(s.endswith(": GII") for s in q) == 3


def test_sec_4_4_matches():
    """§4.4: free actuator ratios (parallel, RRR Figs 4.6/4.7), fixed ratios (RRR) and the RPR all match."""
    rep = reproduce("sec-4.4")
    bad = [r for r in rep.rows if not r["match"]]
    assert not bad, bad
    assert len(rep.rows) >= 25


def test_reproduction_figures(tmp_path, capsys):
    """`reproduce fig-3.3 --plots` and `fig-5.2 --plots` write Fig 3.4 and Figs 5.2–5.5 as PNG files."""
    for rid, names in (("fig-3.3", {"fig-3.4.png"}), ("fig-5.2", {"fig-5.2.png", "fig-5.3-5.5.png"})):
        assert main(["reproduce", rid, "--plots", str(tmp_path)]) == 0
    written = {p.name for p in tmp_path.iterdir()}
    assert {"fig-3.4.png", "fig-5.2.png", "fig-5.3-5.5.png"} <= written
    for p in tmp_path.iterdir():
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000


def test_table_5_1_matches():
    """Table 5.1: the seven-parameter five-bar optimum (1.5, 7.5, 9.5, 9.5, 7.5, π/2, 0) and its symmetry."""
    rep = reproduce("table-5.1")
    bad = [r for r in rep.rows if not r["match"]]
    assert not bad, bad


def test_fig_5_7_quick_matches():
    """Fig 5.7 (quick r grid): the r = 10.4 optimum is Table 5.3 A's (1.6, 7.6, 9.8), GII 0.366, and the posture claims hold."""
    rep = reproduce("fig-5.7", quick=True)
    assert rep.quick
    bad = [r for r in rep.rows if not r["match"]]
    assert not bad, bad
    assert sum(r["quantity"].startswith("r = 10.4") for r in rep.rows) == 5


def test_table_5_3_quick_matches_or_near_ties():
    """Table 5.3 (quick): space A's optimum is the thesis's exactly; space B's is a documented near-tie."""
    rep = reproduce("table-5.3", quick=True)
    assert not rep.unexplained, rep.unexplained
    a_rows = [r for r in rep.rows if r["quantity"].startswith("space A: optimum")]
    assert len(a_rows) == 4 and all(r["match"] and "explanation" not in r for r in a_rows)
    tie = next(r for r in rep.rows if "near-tie check" in r["quantity"])
    assert tie["match"] and abs(tie["ours"]) <= 0.005


def test_table_5_4_and_5_7_and_fig_5_8(tmp_path, capsys):
    """Table 5.4's kinematic GIIs match and its inertia rows are matched or explained; Table 5.7 has rows 1–4;
    Fig 5.8's surfaces are smooth with isotropic points; the figures are written."""
    t54 = reproduce("table-5.4")
    assert not t54.unexplained, t54.unexplained
    assert all(r["match"] for r in t54.rows if "kinematic" in r["quantity"])
    t57 = reproduce("table-5.7", quick=True)
    assert [r["quantity"].split(":")[0] for r in t57.rows] == ["Table 5.1", "Table 5.2 (median over r)", "Table 5.3 A", "Table 5.3 B"]
    assert not t57.unexplained or all("explanation" in r for r in t57.unexplained)
    assert main(["reproduce", "fig-5.8", "--quick", "--plots", str(tmp_path)]) == 0
    assert main(["reproduce", "table-5.3", "--quick", "--plots", str(tmp_path), "--markdown", str(tmp_path / "r.md")]) == 0
    assert {"fig-5.8.png", "table-5.3.png"} <= {p.name for p in tmp_path.iterdir()}
    md = (tmp_path / "r.md").read_text()
    assert "## table-5.3" in md and "| space A: optimum r |" in md and "--markdown" in md


def test_table_5_5_quick_rows_match_or_are_explained():
    """Table 5.5 (quick): the symmetric optimum, Table 5.8/5.10 claims and the resolution check hold or are explained."""
    rep = reproduce("table-5.5", quick=True)
    assert rep.quick
    assert not rep.unexplained, rep.unexplained
    q = {r["quantity"]: r for r in rep.rows}
    assert q["every design but the optimum culled (Table 5.8 total)"]["match"]
    assert q["Table 5.10: the same optimum from every start"]["match"]
    assert q["design evaluations within Table 5.9's [minimum, maximum]"]["match"]
    assert any(r["quantity"].startswith("Table 5.8 loop 0") for r in rep.reported)


def test_reproduce_all_leaves_out_the_long_fine_study(capsys):
    """`reproduce --list` shows table-5.5 and table-5.5-fine; `all` skips the fine one (NOT_IN_ALL)."""
    from isocull.reproduce import NOT_IN_ALL, REPRODUCTIONS

    assert "table-5.5" in REPRODUCTIONS and "table-5.5-fine" in NOT_IN_ALL
    assert main(["reproduce", "--list"]) == 0
    out = capsys.readouterr().out
    assert "table-5.5 " in out and "table-5.5-fine" in out


def test_explanations_are_numbered_once_per_text():
    """Rows sharing an explanation share its number, in JSON, in the markdown and in the table."""
    from isocull.reproduce import markdown
    from isocull.reproduce.core import Reproduction

    rep = Reproduction("x", "numbering")
    rep.row("a", 1.0, 2.0, 0.1)
    rep.row("b", 1.0, 1.0, 0.1)
    rep.row("c", 1.0, 3.0, 0.1)
    rep.row("d", 1.0, 4.0, 0.1)
    rep.rows[0]["explanation"] = rep.rows[3]["explanation"] = "first reason"
    rep.rows[2]["explanation"] = "second reason"
    assert rep.explanations() == ["first reason", "second reason"]
    assert [r.get("explanation_no") for r in rep.to_dict()["rows"]] == [1, None, 2, 1]
    md = markdown([rep], "test")
    assert "no (explained: 1)" in md and "no (explained: 2)" in md
    assert "1. first reason (rows: a; d)" in md and "2. second reason (rows: c)" in md
