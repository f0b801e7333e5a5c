"""The thesis reproductions match (each computed from the models, never stored)."""

from __future__ import annotations

import json

import pytest

from isocull.cli import main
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


def test_fig_5_7_matches_or_explains():
    """Fig 5.7: the r = 10.4 elbow-out optimum is Table 5.3 A's (1.6, 7.6, 9.8), GII 0.366; misses are explained."""
    rep = reproduce("fig-5.7")
    assert not rep.unexplained, rep.unexplained
    assert all(r["match"] for r in rep.rows if r["quantity"].startswith("r = 10.4"))
