"""Chapter 9: coarse-fine limits, monotone trade-off in K_t, and the stiffening-coupling simulation."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from isocull.cli.main import main
from isocull.coarse_fine import CoarseFine, Foam, Stage, coupling_damping, limit_checks, monotonicity, simulate_hybrid
from isocull.errors import StudyError


@pytest.fixture(scope="module")
def dev():
    return CoarseFine.maglev()


def test_parameters_follow_table_9_1(dev):
    """Fine stage 18 N / 0.65 kg; coarse F_c = 10 F_f, M_c = 50 M_f, B_c = 1000 B_f."""
    assert (dev.fine.force, dev.fine.mass) == (18.0, 0.65)
    assert dev.coarse.force == pytest.approx(180.0) and dev.coarse.mass == pytest.approx(32.5)
    assert dev.coarse.damping == pytest.approx(1000 * dev.fine.damping)


def test_critical_damping_9_16(dev):
    """B_t = 2√(K_t M_f) makes M_f s² + B_t s + K_t a double root (ζ = 1)."""
    for K in (1.0, 1e3, 1e6):
        Bt = coupling_damping(K, dev.fine.mass)
        r = np.roots([dev.fine.mass, Bt, K])
        assert r[0] == pytest.approx(r[1], rel=1e-6)
        assert abs(r[0]) == pytest.approx(math.sqrt(K / dev.fine.mass), rel=1e-6)


@pytest.mark.parametrize("eq", ["9.6", "9.7", "9.8", "9.9", "9.12", "9.13", "9.14", "9.15"])
def test_limits_hold(dev, eq):
    """Each limit of (9.6)–(9.9) and (9.12)–(9.15) holds numerically over 1 Hz–1 kHz."""
    row = next(r for r in limit_checks(dev) if r["equation"] == eq)
    assert row["holds"], row
    if eq not in ("9.12", "9.14"):
        assert row["max_rel_error"] < 1e-6


def test_limits_are_not_vacuous(dev):
    """At moderate K_t the device is neither stage: the limit checks would fail there."""
    rows = limit_checks(dev, K_small=1e3, K_large=1e3)
    assert not any(r["holds"] for r in rows)


def test_direct_formula_matches_transfer_functions(dev):
    """python-control's F_e, Z_e equal (9.10), (9.11) evaluated by hand."""
    f = np.array([1.0, 10.0, 100.0])
    s = 2j * np.pi * f
    K = 1e4
    Bt = coupling_damping(K, dev.fine.mass)
    Zt, Zc, Zf = Bt + K / s, dev.coarse.mass * s + dev.coarse.damping, dev.fine.mass * s + dev.fine.damping
    Bf, Fc, Ff = dev.fine.damping, dev.coarse.force, dev.fine.force
    Fe, Ze = dev.response("hybrid", K, f)
    np.testing.assert_allclose(Fe, ((Zt + Bf) * Fc + Zc * Ff) / (Zc + Zt + Bf), rtol=1e-9)
    np.testing.assert_allclose(Ze, (Zt + Bf) * Zc / (Zc + Zt + Bf) + Zf, rtol=1e-9)
    Fp, Zp = dev.response("parallel", K, f)
    np.testing.assert_allclose(Fp, Zt * Fc / (Zc + Zt) + Ff, rtol=1e-9)
    np.testing.assert_allclose(Zp, Zt * Zc / (Zc + Zt) + Zf, rtol=1e-9)


@pytest.mark.parametrize("device", ["hybrid", "parallel"])
def test_monotone_from_fine_to_coarse(dev, device):
    """As K_t rises the band-mean |F_e| and |Z_e| rise monotonically from the fine to the coarse values."""
    m = monotonicity(dev, device)
    assert m["F_monotone"] and m["Z_monotone"]
    assert m["mean_log_F"][0] == pytest.approx(m["fine_mean_log_F"], abs=0.01)
    assert m["mean_log_Z"][0] == pytest.approx(m["fine_mean_log_Z"], abs=0.01)
    stiff = monotonicity(dev, device, K_values=[1e14])
    assert stiff["mean_log_F"][0] == pytest.approx(m["coarse_mean_log_F"], abs=0.01)
    assert stiff["mean_log_Z"][0] == pytest.approx(m["coarse_mean_log_Z"], abs=0.01)
    assert m["max_F_over_F_c"] > 1.0  # the coupling resonance overshoots F_c (reported, see docs)


def test_time_simulation_fine_then_coarse():
    """Small push: the maglev carries most of it. Large push: the coarse stage does, travel stays inside ±4.5 mm."""
    sim = simulate_hybrid()
    small, large = sim.phases
    assert small["fine_share"] > 0.7 and not small["fine_saturated"]
    assert large["coarse_share"] > 0.7 and large["fine_saturated"]
    assert small["fine_share"] + small["coarse_share"] == pytest.approx(1.0, abs=0.02)
    assert large["fine_share"] + large["coarse_share"] == pytest.approx(1.0, abs=0.02)
    assert sim.peak_travel < 0.0045
    assert small["peak_flotor_travel_mm"] < 2.5 < large["peak_flotor_travel_mm"]
    lin = simulate_hybrid(linear=True)
    assert lin.peak_travel > 0.0045  # a linear coupling of the same centre stiffness runs into the stops


def test_nonphysical_parameters_are_rejected():
    """Negative masses, zero fine mass with critical damping, bad forces: clear errors naming the field."""
    with pytest.raises(StudyError, match="fine.mass"):
        Stage(18.0, -1.0, 0.1, "fine")
    with pytest.raises(StudyError, match="coarse.force"):
        Stage(0.0, 1.0, 0.1, "coarse")
    with pytest.raises(StudyError, match="damping"):
        Stage(1.0, 1.0, -0.1, "fine")
    with pytest.raises(StudyError, match="fine.mass"):
        coupling_damping(100.0, 0.0)
    zero = CoarseFine(Stage(18.0, 0.0, 0.1, "fine"), Stage(180.0, 30.0, 100.0, "coarse"))
    with pytest.raises(StudyError, match="critical damping"):
        zero.hybrid(1e3)
    with pytest.raises(StudyError, match="K_t"):
        coupling_damping(-1.0, 0.65)
    with pytest.raises(StudyError, match="foam.gap"):
        Foam(gap=0.0)
    with pytest.raises(StudyError, match="hand force"):
        simulate_hybrid(small=float("nan"))


def test_cli_json_and_plots(tmp_path, capsys):
    """`isocull coarse-fine --json --plots DIR` reports the limits and travel and writes three PNGs."""
    assert main(["coarse-fine", "--json", "--plots", str(tmp_path)]) == 0
    d = json.loads(capsys.readouterr().out)
    assert {r["equation"] for r in d["limits"]} == {"9.6", "9.7", "9.8", "9.9", "9.12", "9.13", "9.14", "9.15"}
    assert all(r["holds"] for r in d["limits"])
    ts = d["time_simulation"]
    assert ts["travel_limit_mm"] == 4.5 and ts["peak_flotor_travel_mm"] < 4.5
    for p in d["plots"]:
        with open(p, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    assert main(["coarse-fine", "--B-f", "-1"]) == 2
    assert "fine.damping" in capsys.readouterr().err
