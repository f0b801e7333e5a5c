"""Chapter 8 reproductions: Table 8.1 as thesis-vs-ours rows (``table-8.1``) and the §8.6 id."""

from isocull.reproduce import REPRODUCTIONS, reproduce


def test_table_8_1_rows_match_or_are_explained_and_the_derivable_rows_match():
    """Every Table 8.1 row is a match or carries an explanation; the rows computed from the thesis's own
    data (effective mass from (8.2), peak acceleration and dynamic range from Table 8.1's F/T) all match;
    the minimum F/T inputs are reported, not matched."""
    rep = reproduce("table-8.1")
    assert rep.rows and all(r["match"] or r.get("explanation") for r in rep.rows)
    derived = [r for r in rep.rows if "(Table 8.1 data)" in r["quantity"] or r["quantity"].startswith("effective mass")]
    assert len(derived) == 15 and all(r["match"] for r in derived)
    assert sum("minimum F/T" in r["quantity"] for r in rep.reported) == 5
    assert "sec-8.6" in REPRODUCTIONS
