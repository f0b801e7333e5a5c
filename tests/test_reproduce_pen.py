"""§7.3 haptic pen reproductions (Tables 7.6–7.8, Fig 7.6): the quick variants, invariants and the figure."""

from __future__ import annotations

from pathlib import Path

import pytest

from isocull.reproduce import NOT_IN_ALL, REPRODUCTIONS, reproduce
from isocull.reproduce import pen

PEN_IDS = ("table-7.6", "table-7.7", "table-7.8", "fig-7.6")


def test_pen_ids_are_registered():
    for i in PEN_IDS:
        assert i in REPRODUCTIONS
        assert i not in NOT_IN_ALL


@pytest.mark.parametrize("rid", PEN_IDS)
def test_quick_variants_are_explained(rid):
    rep = reproduce(rid, quick=True)
    assert rep.quick
    assert rep.rows
    assert not rep.unexplained, rep.unexplained


def test_quick_table_7_6_finds_the_thesis_optimum():
    rep = reproduce("table-7.6", quick=True)
    o, v = rep.data["force"][25]
    assert (o["l1"], o["l2"], o["l3"], o["l6"], o["Q1"]) == pytest.approx((2.4, 17.0, 23.0, 7.0, 1.6))
    assert v == pytest.approx(0.2387, abs=0.002)  # full workspace: 0.2386 (thesis 0.234)


def test_force_gii_increases_with_distance():
    rep = reproduce("table-7.7", quick=True)
    vals = [rep.data["force"][d][1] for d in pen.DISTANCES]
    assert all(b > a for a, b in zip(vals, vals[1:]))
    assert vals[0] < 0.5 * vals[1]  # "substantially degraded" below 20 cm


def test_sensor_ratio_near_1_6():
    rep = reproduce("table-7.8", quick=True)
    R = {d: rep.data["velocity"][d][0] for d in pen.DISTANCES}
    for d in pen.DISTANCES[1:]:  # 15 cm: a plateau, see below
        assert 1.4 <= R[d] <= 1.8, (d, R[d])
    # 15 cm: the GII is flat in R; the thesis's 1.63 is a near-tie of our optimum
    best = rep.data["velocity"][15][1]
    assert pen.velocity_at(15, 1.63, True) == pytest.approx(best, abs=1e-4)
    vel = [rep.data["velocity"][d][1] for d in pen.DISTANCES]
    assert all(b > a for a, b in zip(vel, vel[1:]))


def test_velocity_study_scaling_reading():
    """(7.4) on rows q1 … q6 as the robot orders them: waists q1, q4 carry 1, the shoulders R; (7.8); (7.10)."""
    st = pen.velocity_study(25, pen.thesis_design(25))
    assert st["scaling"]["joint"] == [1.0, "R", "R", 1.0, "R", "R"]
    assert st["scaling"]["task"] == [1.0, 1.0, 1.0, 0.06, 0.06]
    assert st["scaling"]["convention"] == "velocity"
    full = pen.force_study(25)
    assert full["workspace"]["axes"]["z"] == {"min": 20.0, "max": 30.0, "step": 0.5}


def test_fig_7_6_is_written(tmp_path: Path):
    from isocull.cli.main import main

    rc = main(["reproduce", "fig-7.6", "--quick", "--plots", str(tmp_path)])
    assert rc == 0
    p = tmp_path / "fig-7.6.png"
    assert p.exists() and p.stat().st_size > 10_000
