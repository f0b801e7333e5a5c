"""Chapter 7 device comparison (issue 10): fig-7.4, fig-7.5 and tables 7.2–7.4, quick variants."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isocull.reproduce import reproduce
from isocull.reproduce.devices import _angles, semi_dextrous, orientation_set, workspaces
from isocull.model.orientation import rotation


def test_angle_inversion():
    for C in orientation_set("axes") + orientation_set("combined"):
        assert np.allclose(rotation(*_angles(C)), C)


@pytest.mark.parametrize("rid", ["fig-7.4", "fig-7.5", "table-7.2", "table-7.3", "table-7.4"])
def test_quick_rows(rid):
    rep = reproduce(rid, quick=True)
    assert rep.rows
    assert not rep.unexplained, rep.unexplained


def test_workspace_invariants():
    W = workspaces(quick=True)
    for dev in ("inoue", "twin-pantograph"):
        lim, free = W[("7.5", dev)][2], W[("7.4", dev)][2]
        assert lim.sum() <= W[("90", dev)][2].sum() <= free.sum()
        assert not (lim & ~free).any()
    assert W[("7.5", "twin-pantograph")][2].sum() > W[("7.5", "inoue")][2].sum()
    assert W[("7.4", "stewart")][2].sum() < W[("7.4", "inoue")][2].sum()


def test_stricter_orientations_shrink():
    a = semi_dextrous("stewart", step=2.0)[2]
    b = semi_dextrous("stewart", step=2.0, rotations="combined")[2]
    assert not (b & ~a).any()


def test_figures_written(tmp_path):
    from isocull.cli.main import main

    assert main(["reproduce", "fig-7.4", "--quick", "--plots", str(tmp_path)]) == 0
    assert (tmp_path / "fig-7.4.png").stat().st_size > 10_000
    assert main(["reproduce", "fig-7.5", "--quick", "--plots", str(tmp_path)]) == 0
    assert (tmp_path / "fig-7.5.png").stat().st_size > 10_000
