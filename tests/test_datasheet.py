"""Table 8.1 recomputed (isocull.haptics.datasheet): derivable rows, kinematics, PD bounds, inputs, CLI."""

import argparse
import json
import math
import sys
from dataclasses import replace

import numpy as np
import pytest

from isocull.errors import StudyError
from isocull.haptics import datasheet as dsm
from isocull.cli.haptics import main_datasheet
from isocull.haptics.datasheet import (D_82, THESIS, Datasheet, DatasheetInputs, datasheet,
                                       pd_limits, pd_readings, resolution_readings, torque_map, workspace_extents)
from isocull.haptics.pen import HOME, PenDesign

DESIGN = PenDesign()


@pytest.fixture(scope="module")
def sheet() -> Datasheet:
    return datasheet(DESIGN)


def _rows(ds, name):
    rows = [r for r in ds.rows if r.name == name]
    assert len(rows) == 5, name
    return rows


def test_derivable_rows_from_the_thesis_data_match_table_8_1(sheet):
    """Peak acceleration and dynamic range computed from Table 8.1's peak/minimum F/T and (8.2) match the print."""
    for name in ("peak acceleration (Table 8.1 data)", "dynamic range (Table 8.1 data)"):
        assert all(r.status == "match" for r in _rows(sheet, name)), name
    acc = [r.ours for r in _rows(sheet, "peak acceleration (Table 8.1 data)")]
    assert [round(a, 1) for a in acc[:3]] == [25.8, 9.5, 26.1]
    assert abs(acc[3] - 3147) < 2 and abs(acc[4] - 3143) < 1  # 324/0.103 = 3145.6: 324 is rounded
    rng = [r.ours for r in _rows(sheet, "dynamic range (Table 8.1 data)")]
    assert rng == [2200, 470, 1700, 1700, 2200]  # 2 significant figures, as printed


def test_effective_mass_is_the_diagonal_of_8_2(sheet):
    """Effective mass rows = diag (8.2) in g and g·cm² (N per cm/s² × 1e5)."""
    rows = _rows(sheet, "effective mass")
    assert [r.ours for r in rows] == pytest.approx(np.diag(D_82) * 1e5)
    assert [r.ours for r in rows] == [190, 226, 156, 10300, 12600]
    assert all(r.status == "match" for r in rows)


def test_translational_resolution_x_y_within_one_percent(sheet):
    """One count (4000/rev) of the worst joint at a tip: x ≈ 142 µm, y ≈ 314 µm (within 1 %); z 187 µm."""
    x, y, z, rx, rz = (r.ours for r in _rows(sheet, "spatial resolution"))
    assert x == pytest.approx(142, rel=0.01) and y == pytest.approx(314, rel=0.01)
    assert z == pytest.approx(187.07, abs=0.05)
    # rotation: δ/(2 l8), and the thesis's numbers are its tip resolutions over an 8.22 cm lever
    assert rx == pytest.approx(math.degrees(z * 1e-4 / 14), rel=1e-9)
    assert rz == pytest.approx(math.degrees(x * 1e-4 / 14), rel=1e-9)
    assert math.degrees(175e-4 / 8.22) == pytest.approx(0.122, abs=5e-4)
    assert math.degrees(142e-4 / 8.22) == pytest.approx(0.099, abs=5e-4)


def test_other_resolution_readings_are_further_from_the_thesis():
    """Every alternative reading is further (rms log error over x, y, z) from 142/314/175 µm than the chosen."""
    res = resolution_readings(DESIGN)

    def err(v):
        return math.sqrt(np.mean(np.log(np.array(v) / [142, 314, 175]) ** 2))

    chosen = err(res["tip max"])
    assert chosen < 0.05
    for k, v in res.items():
        if k != "tip max":
            assert err(v) > chosen, k


@pytest.mark.parametrize("centre", [HOME, (2.0, -1.0, 21.0), (-4.0, 2.5, 18.0)])
def test_torque_map_power_balance(centre):
    """τ·q̇ = f·v + τ_r·ω for random rates: §8.4's split + J_pᵀ is the dual of the kernel's pen Jacobian."""
    T = torque_map(DESIGN, centre)
    G, dist = DESIGN.robot().matrix("pen_jacobian", [*centre, 0.0, 0.0, 0.0])  # q̇ = G (v, ω_i, ω_k)
    assert dist == 0.0
    rng = np.random.default_rng(1)
    for _ in range(20):
        w, xd = rng.normal(size=5), rng.normal(size=5)
        assert (T @ w) @ (G @ xd) == pytest.approx(w @ xd, rel=1e-9, abs=1e-9)
    assert T.T @ G == pytest.approx(np.eye(5), abs=1e-9)


def test_peak_force_scales_linearly_with_the_torque_limits(sheet):
    """Doubling every torque limit doubles the continuous and peak F/T rows."""
    inp = DatasheetInputs()
    big = replace(inp, **{k: 2 * getattr(inp, k) for k in ("shoulder_continuous", "shoulder_peak",
                                                             "waist_continuous", "waist_peak")})
    ds2 = datasheet(DESIGN, inputs=big)
    for name in ("continuous F/T", "peak F/T"):
        assert [r.ours for r in _rows(ds2, name)] == pytest.approx([2 * r.ours for r in _rows(sheet, name)])
    # y is waist-bound: 200 N·cm over 10 cm per N (20 cm lever, equal split) = 20 N (thesis 21)
    assert _rows(sheet, "peak F/T")[1].ours == pytest.approx(20.0)


def test_implied_torques_diagnostic(sheet):
    """Table 8.1's own rows imply shoulders ≈ 23–29 / 218–276 N·cm and waists ≈ 33 / 210 N·cm."""
    imp = sheet.readings["implied_torques_Ncm"]
    assert min(imp["continuous"]["shoulder"]) == pytest.approx(22.7, abs=0.1)
    assert max(imp["continuous"]["shoulder"]) == pytest.approx(28.9, abs=0.1)
    assert min(imp["peak"]["shoulder"]) == pytest.approx(218, abs=0.5)
    assert max(imp["peak"]["shoulder"]) == pytest.approx(275.6, abs=0.5)
    assert imp["continuous"]["waist"] == pytest.approx(33) and imp["peak"]["waist"] == pytest.approx(210)


def test_every_non_match_row_has_an_explanation(sheet):
    """Rows not matching carry a registered explanation; matches carry none; statuses are from the fixed set."""
    assert sheet.rows and sheet.explanations
    for r in sheet.rows:
        assert r.status in {"match", "explained", "input", "not computed"}
        if r.status == "match":
            assert r.explanation is None
        else:
            assert r.explanation in sheet.explanations and sheet.explanations[r.explanation]
    assert sorted(sheet.explanations) == list(range(1, len(sheet.explanations) + 1))


def test_to_dict_is_json_and_table_has_every_row(sheet):
    """to_dict round-trips through JSON; the table has the header and one line per row."""
    d = json.loads(json.dumps(sheet.to_dict()))
    assert len(d["rows"]) == len(sheet.rows) and d["tolerance"] == 0.05
    text = sheet.table()
    assert [c.strip() for c in text.splitlines()[0].split(" | ")] == ["row", "axis", "thesis", "ours", "status",
                                                                     "explanation no."]
    assert len([ln for ln in text.splitlines() if " | " in ln]) == len(sheet.rows) + 1


@pytest.mark.parametrize("field,value", [("shoulder_peak", -1.0), ("waist_continuous", 0.0),
                                         ("counts_per_rev", 0), ("velocity_cutoff_hz", 600.0),
                                         ("minimum_ft", (0.1, 0.2)), ("static_friction", (1, 1, 1, 1, 1, -1))])
def test_bad_inputs_raise_study_error_naming_the_field(field, value):
    """A bad input is a StudyError whose field names it."""
    with pytest.raises(StudyError) as e:
        DatasheetInputs(**{field: value})
    assert e.value.field.startswith(f"inputs.{field}")
    with pytest.raises(StudyError) as e:
        datasheet(DESIGN, mass="bogus")
    assert e.value.field == "mass"


def test_missing_design_file(tmp_path, capsys):
    """A missing design file is a StudyError naming 'design'; the CLI prints field and value and returns 2."""
    missing = tmp_path / "nope.json"
    with pytest.raises(StudyError) as e:
        PenDesign.from_file(missing)
    assert e.value.field == "design"
    for field in ("design", "study_result"):
        args = argparse.Namespace(design=None, study_result=None, json=False)
        setattr(args, field, str(missing))
        assert main_datasheet(args) == 2
        err = capsys.readouterr().err
        assert field in err and "nope.json" in err
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"l2": -3}))
    assert main_datasheet(argparse.Namespace(design=str(bad), study_result=None, json=False)) == 2
    assert "design.l2" in capsys.readouterr().err


def test_cli_prints_table_and_json(tmp_path, capsys):
    """main_datasheet prints the table (or parseable JSON) for a design file and returns 0."""
    p = tmp_path / "d.json"
    p.write_text(json.dumps(DESIGN.to_dict()))
    assert main_datasheet(argparse.Namespace(design=str(p), study_result=None, json=True)) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["design"]["l2"] == 17.0 and any(r["name"] == "peak F/T" for r in d["rows"])


def _step_matrix(K, B, order, fc, delay, T=1e-3):
    """The loop's one-step transition on (x, v, x_prev, filter stages, delayed forces), unit mass, built
    by stepping unit states — independent of the polynomials in the module."""
    a, n = 1.0 - math.exp(-2 * math.pi * fc * T), 3 + order + delay

    def step(s):
        x, v, xp, f, buf = s[0], s[1], s[2], list(s[3:3 + order]), list(s[3 + order:])
        y = (x - xp) / T
        for i in range(order):
            f[i] += a * (y - f[i])
            y = f[i]
        u = -K * x - B * y
        buf.append(u)
        ua = buf.pop(0)
        return [x + T * v + T * T / 2 * ua, v + T * ua, x, *f, *buf]

    return np.array([step(e) for e in np.eye(n)]).T


def _radius(M, drop_unit=False):
    ev = np.linalg.eigvals(M)
    if drop_unit:  # K = 0: the free position's eigenvalue at 1
        ev = np.delete(ev, np.argmin(np.abs(ev - 1)))
    return np.abs(ev).max()


@pytest.mark.parametrize("order,fc,delay", [(2, 19.4, 0), (1, 10.0, 1), (2, 27.0, 1)])
def test_pd_limits_are_stability_limits(order, fc, delay):
    """B_max (K = 0, velocity loop) and K_max (best damping) are the edges of stability of the sampled loop."""
    T = 1e-3
    k, b = pd_limits(T, order, fc, delay)
    assert _radius(_step_matrix(0, 0.99 * b, order, fc, delay), True) < 1
    assert _radius(_step_matrix(0, 1.01 * b, order, fc, delay), True) > 1
    bs = np.linspace(0.01, 0.99, 99) * b
    assert min(_radius(_step_matrix(0.98 * k, x, order, fc, delay)) for x in bs) < 1
    assert min(_radius(_step_matrix(1.02 * k, x, order, fc, delay)) for x in bs) > 1


def test_first_order_filter_without_delay_allows_b_below_2m_over_t():
    """With one first-order stage and no delay, B_max = 2m/T at any cutoff (the product of the roots is β + bα/2)."""
    for fc in (5.0, 40.0, 200.0):
        assert pd_limits(1e-3, 1, fc, 0)[1] == pytest.approx(2000.0, rel=1e-6)


def test_stiffness_damping_rows_scale_with_mass_and_reading_is_the_best(sheet):
    """K and B rows are (K/m, B/m) × (8.2)'s mass; the default reading is the best fitting one of pd_readings."""
    km, bm = sheet.readings["pd"]["K/m"], sheet.readings["pd"]["B/m"]
    m = np.diag(D_82)
    assert [r.ours for r in _rows(sheet, "maximum stiffness")] == pytest.approx(km * m)
    assert [r.ours for r in _rows(sheet, "maximum damping")] == pytest.approx(bm * m)
    k_rows = _rows(sheet, "maximum stiffness")
    assert [r.status for r in k_rows] == ["match", "explained", "match", "match", "match"]  # y: separate gains
    assert sum(r.status == "match" for r in _rows(sheet, "maximum damping")) >= 4
    readings = [r for r in pd_readings() if "filter_order" in r]
    best = min(readings, key=lambda r: r["rms_log_error"])
    inp = DatasheetInputs()
    assert (best["filter_order"], best["delay"]) == (inp.filter_order, inp.delay)
    assert best["cutoff_hz"] == pytest.approx(inp.velocity_cutoff_hz, rel=0.01)
    assert best["rms_log_error"] < 0.05


def test_workspace_contains_table_8_1_and_bend_limit_binds():
    """Reach along each axis contains Table 8.1's workspace; rotation about k stops at the U-joint limit."""
    ext = workspace_extents(DESIGN)
    for (p, n), (v, _) in zip(ext, THESIS["workspace"][0]):
        assert min(p, n) >= v
    assert ext[4][0] == pytest.approx(90.0, abs=1e-6)
    # at 85° the limit binds a little earlier: the tilted tips also turn their linkage planes
    assert 84.0 < workspace_extents(DESIGN, 85.0)[4][0] < 85.0


def test_minimum_ft_from_static_friction_by_virtual_work():
    """With friction torques the minimum F/T is Σ_j τ_s,j |q̇_j| per unit task rate (q̇ = G ẋ)."""
    tau_s = (0.5, 0.2, 0.2, 0.5, 0.2, 0.2)
    ds = datasheet(DESIGN, inputs=DatasheetInputs(static_friction=tau_s))
    G, _ = DESIGN.robot().matrix("pen_jacobian", [*HOME, 0.0, 0.0, 0.0])
    assert [r.ours for r in _rows(ds, "minimum F/T")] == pytest.approx(np.abs(G).T @ np.array(tau_s))
    assert _rows(ds, "minimum F/T")[1].ours == pytest.approx(2 * 0.5 / 20)  # y: the two waists, 20 cm lever


def test_without_the_link_mass_model_rows_are_not_computed(monkeypatch):
    """If the simulated pen (isocull.haptics.sim) cannot be imported, the model rows say so (and carry
    that explanation)."""
    import isocull.haptics.sim as sim_pkg

    for name in ("device", "mjmodel", "weight"):
        monkeypatch.setitem(sys.modules, f"isocull.haptics.sim.{name}", None)
        monkeypatch.delattr(sim_pkg, name, raising=False)
    ds = datasheet(DESIGN, mass="model")
    assert all(r.status == "not computed" for r in _rows(ds, "effective mass"))
    uw = [r for r in ds.rows if r.name == "unbalanced weight"][0]
    assert uw.status == "not computed" and ds.explanations[uw.explanation] == dsm._NEED_DEVICE
    assert all(r.status == "match" for r in _rows(ds, "peak acceleration (Table 8.1 data)"))


def test_link_mass_model_rows():
    """With the link-mass model: its home diagonal is within 7 % of (8.2); the unbalanced weight starts at 70 g."""
    pytest.importorskip("mujoco")
    ds = datasheet(DESIGN, mass="model")
    m = [r.ours for r in _rows(ds, "effective mass")]
    assert m == pytest.approx(np.diag(D_82) * 1e5, rel=0.07)
    lo, hi = ds.readings["unbalanced_weight_g"]
    assert lo == pytest.approx(70, abs=1) and 70 < hi < 130
