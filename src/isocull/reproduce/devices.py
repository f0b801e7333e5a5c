"""Chapter 7 reproductions (devices): §7.2's workspace and static-force comparison.

* ``fig-7.4`` / ``fig-7.5``: semi-dextrous workspaces (§7.2: a point belongs if the platform
  origin can be placed there and rolled, pitched and yawed ±30°) of the Stewart platform, the
  Inoue platform and the Twin-Pantograph, without (Fig 7.4) and with (Fig 7.5) a ±85° U-joint
  bend limit. The thesis gives no geometry; ours (``GEOMETRIES``) follows its description:
  similar footprints (base joints on a circle of ≈ 8–9 cm, or the Twin-Pantograph's waists at
  ±8 cm), platforms half as large as the bases, prismatic legs 9 ≤ q ≤ 18, five-bars of the same
  reach (l2 + l3 = 18, |l3 − l2| = 2: forearm and upper arm similar, l3 > l1 + l2).
* ``table-7.2``, ``table-7.3``, ``table-7.4``: the 6 × 6 force-GII optima of the Twin-Pantograph,
  the Stewart platform and the Inoue platform (studies ``isocull/studies/table-7.{2,3,4}.toml``),
  culled with the warm start, the thesis designs' GIIs in our models, and §7.2's ratios 3.4×
  and 1.5× (in ``table-7.2``).

``quick=True`` variants: coarse grids and tiny design spaces around the thesis designs (the
notes say what they leave out).
"""

from __future__ import annotations

import itertools
import math
import time
import tomllib
from collections.abc import Callable
from functools import lru_cache
from typing import Any

import numpy as np
from numba import njit

from isocull.api import cull
from isocull.reproduce.core import Reproduction, study_path, value_of
from isocull.robots.inoue import Inoue
from isocull.robots.stewart import Stewart
from isocull.robots.twin_pantograph import TwinPantograph, _P
from isocull.study import parse_study

__all__ = ["GEOMETRIES", "REPRODUCTIONS", "NOT_IN_ALL", "semi_dextrous", "orientation_set"]

# ---------------------------------------------------------------------------------------------
# semi-dextrous workspaces (Figs 7.4, 7.5)

_DEG = math.radians
#: §7.2's comparison geometries (ours: the thesis gives none). Lengths in cm.
GEOMETRIES: dict[str, dict[str, float]] = {
    # hexapod (Fig 5.9 reading, paired = 0): base pairs at 8 cm, ±4 cm apart (joints on an 8.94 cm
    # circle), the platform the base scaled by 1/2 (joints on 4.47 cm), turned by 180°
    "stewart": dict(l1=4.0, l4=4.0, l5=4.0, l6=8.0, l7=8.0, l8=2.0, eta1=_DEG(120), eta2=_DEG(120), paired=0.0,
                    q_min=9.0, q_max=18.0),
    # three five-bars centred on an 8 cm circle, actuators ±1.5 cm, upper arms 8, forearms 10
    # (reach 2…18 cm like the legs' 9…18 from their joints), platform vertices on a 4 cm circle
    "inoue": dict(l1=1.5, l2=8.0, l3=10.0, l4=4.0, l5=4.0, l6=8.0, l7=8.0, eta1=_DEG(120), eta2=_DEG(120)),
    # the same five-bar, waists at ±8 cm (the base width 16 cm), the pen 8 cm (half the base)
    "twin-pantograph": dict(l1=1.5, l2=8.0, l3=10.0, l4=0.0, l6=8.0, l8=4.0, l4_sign=0.0),
}
DEVICES = {"stewart": Stewart, "inoue": Inoue, "twin-pantograph": TwinPantograph}
LABELS = {"stewart": "Stewart platform", "inoue": "Inoue platform", "twin-pantograph": "Twin-Pantograph"}
UJOINT_DEG = 85.0


def _unlimited(dev: str) -> dict[str, float]:
    """Fig 7.4: no U-joint limit (the Twin-Pantograph's bend rule off, the Inoue's limit infinite)."""
    return {"inoue": {"ujoint_max": math.inf}, "twin-pantograph": {"bend_rule": 0.0}}.get(dev, {})


def _limited(dev: str, deg: float = UJOINT_DEG) -> dict[str, float]:
    """Fig 7.5: U-joints within ±deg (the robots' readings of the bend angle)."""
    return {"inoue": {"ujoint_max": _DEG(deg)}, "twin-pantograph": {"ujoint_max": _DEG(deg), "bend_rule": 2.0}}.get(dev, {})


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def orientation_set(kind: str = "axes", deg: float = 30.0) -> list[np.ndarray]:
    """The test orientations of a semi-dextrous point, rotations of the nominal end-effector frame.

    ``axes`` (the default, §7.2's "rolled, pitched and yawed ±30°"): the nominal frame and single
    rotations about the base i, j, k axes by ±deg/2 and ±deg (13). ``combined``: Rz(a) Ry(b) Rx(c)
    for every a, b, c ∈ {−deg, 0, deg} (27, the stricter reading).
    """
    b = math.radians(deg)
    if kind == "axes":
        return [np.eye(3)] + [f(s * b * k / 2) for f in (_rx, _ry, _rz) for s in (-1.0, 1.0) for k in (1, 2)]
    if kind == "combined":
        return [_rz(a) @ _ry(p) @ _rx(r) for a, p, r in itertools.product((-b, 0.0, b), repeat=3)]
    raise ValueError(kind)


def _angles(C: np.ndarray) -> tuple[float, float, float]:
    """(tip, sweep, roll) of App. B's tilt-and-torsion C = Rz(sweep) Ry(tip) Rz(roll − sweep)."""
    t = math.acos(max(-1.0, min(1.0, C[2, 2])))
    if abs(math.sin(t)) < 1e-12:
        return 0.0, 0.0, math.atan2(C[1, 0], C[0, 0])
    s = math.atan2(C[1, 2], C[0, 2])
    return t, s, math.atan2(C[2, 1], -C[2, 0]) + s


@njit(cache=False, error_model="numpy")
def _all_reachable(kernel, p, pos, ang, extra, rows, cols):  # pragma: no cover - compiled
    """For each position: reachable, with a finite Jacobian, at every test orientation."""
    n = pos.shape[0]
    res = np.zeros(n, np.bool_)
    out = np.empty((rows, cols))
    x = np.empty(6 + extra.shape[1])
    for i in range(n):
        ok = True
        for j in range(ang.shape[0]):
            x[0] = pos[i, 0]
            x[1] = pos[i, 1]
            x[2] = pos[i, 2]
            for k in range(3):
                x[3 + k] = ang[j, k]
            for k in range(extra.shape[1]):
                x[6 + k] = extra[j, k]
            if kernel(p, x, out) > 0.0:
                ok = False
                break
            for a in range(rows):
                for b in range(cols):
                    if not math.isfinite(out[a, b]):
                        ok = False
            if not ok:
                break
        res[i] = ok
    return res


def semi_dextrous(dev: str, extra_params: dict[str, float] | None = None, step: float = 0.5, half: float = 20.0,
                  top: float = 20.0, rotations: str = "axes") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(grid axis xs (= ys), zs, mask (x, y, z)) of the semi-dextrous workspace of ``dev``.

    Positions (cell centres in z, above the base plane z = 0) of the platform origin, or the
    Twin-Pantograph's pen centre, in the box [−half, half]² × [0, top]; the nominal frame is the
    base frame (the platform level; the pen along the base j axis).
    """
    cls = DEVICES[dev]
    rob = cls(**{**GEOMETRIES[dev], **(extra_params or {})})
    xs = np.arange(-half, half + 1e-9, step)
    zs = np.arange(step / 2, top, step)
    X, Y, Z = np.meshgrid(xs, xs, zs, indexing="ij")
    pos = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    Rs = orientation_set(rotations)
    pen = dev == "twin-pantograph"  # its pose angles give C6 = P C_B Pᵀ
    ang = np.array([_angles(_P.T @ C @ _P) if pen else _angles(C) for C in Rs])
    extra = cls.prepare_poses(np.column_stack([np.zeros((len(Rs), 3)), ang]))
    s = cls.spec("jacobian")
    m = _all_reachable(s.kernel, rob.vector(), pos, ang, np.ascontiguousarray(extra), s.rows, s.cols)
    return xs, zs, m.reshape(X.shape)


def _central_void(xs: np.ndarray, zs: np.ndarray, m: np.ndarray, r: float = 2.0) -> float:
    """Empty fraction of the central column (x² + y² ≤ r²) between the workspace's lowest and highest points."""
    if not m.any():
        return math.nan
    X, Y, Z = np.meshgrid(xs, xs, zs, indexing="ij")
    col = (X ** 2 + Y ** 2 <= r * r) & (Z >= Z[m].min()) & (Z <= Z[m].max())
    return float(1.0 - m[col].mean())


@lru_cache(maxsize=2)
def workspaces(quick: bool = False) -> dict[str, Any]:
    """Every semi-dextrous workspace the fig-7.4 and fig-7.5 rows need (computed once per process)."""
    step = 2.0 if quick else 0.5
    out: dict[str, Any] = {"step": step}
    t = time.perf_counter()
    for dev in DEVICES:
        out[("7.4", dev)] = semi_dextrous(dev, _unlimited(dev), step=step)
        if dev != "stewart":
            out[("7.5", dev)] = semi_dextrous(dev, _limited(dev), step=step)
            out[("90", dev)] = semi_dextrous(dev, _limited(dev, 90.0), step=step)
    out[("7.4", "stewart-6-3")] = semi_dextrous("stewart", {"paired": 1.0, "l8": 0.0}, step=step)
    if not quick:  # the stricter orientation set
        for dev in DEVICES:
            out[("combined", dev)] = semi_dextrous(dev, _unlimited(dev), step=1.0, rotations="combined")
    out["seconds"] = time.perf_counter() - t
    return out


def _volume(w: tuple, step: float) -> float:
    return float(w[2].sum() * step ** 3)


def _on_box_edge(w: tuple) -> bool:
    m = w[2]
    return bool(m[0].any() or m[-1].any() or m[:, 0].any() or m[:, -1].any() or m[:, :, -1].any())


def _geometry_note() -> str:
    g = GEOMETRIES
    return ("Geometries (ours; the thesis gives none): Stewart hexapod (Fig 5.9 reading, paired = 0) l1 = 4, l6 = l7 = 8, "
            "η1 = η2 = 120°, platform l4 = l5 = 4, l8 = 2 (joints on 8.94 and 4.47 cm circles), 9 ≤ q ≤ 18; Inoue "
            f"l1 = {g['inoue']['l1']:g}, l2 = {g['inoue']['l2']:g}, l3 = {g['inoue']['l3']:g}, l6 = l7 = 8, η1 = η2 = 120°, "
            "l4 = l5 = 4; Twin-Pantograph l1 = 1.5, l2 = 8, l3 = 10, waists at ±l6 = ±8 cm on the base plane (l4_sign = 0), "
            "pen 2·l8 = 8 cm. The five-bars reach 2…18 cm from a pivot like a leg's 9…18 cm; l3 > l1 + l2 (Fig 7.3b–d "
            "impossible) but not l1 > l2, which would contradict 'similar forearm and upper arm lengths'. Elbows out.")


def _semi_notes(rep: Reproduction, W: dict, quick: bool) -> None:
    rep.notes += [
        "A point (the platform origin; the Twin-Pantograph's pen centre) belongs if every test orientation is reachable "
        "with a finite Jacobian: the nominal frame (platform level, pen along the base j axis) and rotations about the "
        "base i, j, k axes by ±15° and ±30° (13; `orientation_set('axes')`). The stricter set of all 27 products "
        "Rz Ry Rx of {−30°, 0, 30°} is reported separately (1 cm grid).",
        f"Grid: x, y ∈ [−20, 20], z ∈ [0, 20] cm (above the base plane z = 0; the models are symmetric about it), "
        f"step {W['step']:g} cm; volume = points × step³.",
        _geometry_note(),
        "U-joints: Fig 7.4 has no bend limit (Inoue `ujoint_max = inf`, Twin-Pantograph `bend_rule = 0`); Fig 7.5 "
        "±85°: the Inoue's bend is the angle between a forearm and the platform normal (isocull.robots.inoue's reading), "
        "the Twin-Pantograph's the angle between the pen and each five-bar's plane normal (its spherical wrist, A.100).",
    ]
    if quick:
        rep.notes.append("quick: a 2 cm grid (the full run: 0.5 cm) and no 27-orientation check; volumes are coarse.")


def _fig_7_4(quick: bool = False) -> Reproduction:
    rep = Reproduction("fig-7.4", "Semi-dextrous workspaces (±30°) of the Stewart, Inoue and Twin-Pantograph")
    W = workspaces(quick)
    st = W["step"]
    v = {d: _volume(W[("7.4", d)], st) for d in DEVICES}
    for d in DEVICES:
        rep.report(f"{LABELS[d]}: semi-dextrous volume, cm³", v[d], "no U-joint limit")
    rep.report("Stewart 6-3 (paired = 1, l8 = 0, chapter 7's GII reading): volume, cm³", _volume(W[("7.4", "stewart-6-3")], st),
               "same base and platform circles")
    others = 0.5 * (v["inoue"] + v["twin-pantograph"])
    rep.rows.append({"quantity": "Stewart volume / mean of the Inoue's and Twin-Pantograph's (match: < 0.5, 'much less')",
                     "thesis": 0.5, "ours": v["stewart"] / others, "tolerance": math.inf,
                     "match": bool(v["stewart"] / others < 0.5)})
    rep.rows.append({"quantity": "Inoue / Twin-Pantograph volume (match: within a factor 1.5, 'all similar in size')",
                     "thesis": 1.0, "ours": v["inoue"] / v["twin-pantograph"], "tolerance": 0.5,
                     "match": bool(1 / 1.5 <= v["inoue"] / v["twin-pantograph"] <= 1.5)})
    void = {d: _central_void(*W[("7.4", d)]) for d in DEVICES}
    for d in DEVICES:
        rep.report(f"{LABELS[d]}: empty fraction of the central column (r ≤ 2 cm) over the workspace's height", void[d], "")
    rep.rows.append({"quantity": "Stewart's central column emptier than the others' (the 'large void in its centre')",
                     "thesis": 1.0, "ours": float(void["stewart"] > max(void["inoue"], void["twin-pantograph"])),
                     "tolerance": 0.0,
                     "match": bool(void["stewart"] > max(void["inoue"], void["twin-pantograph"]))})
    if not rep.rows[-1]["match"]:
        rep.rows[-1]["explanation"] = ("our geometries are not the thesis's (it gives none); "
                                       + ("on the quick 2 cm grid the column holds few points" if quick else
                                          "the void depends on the base and platform sizes relative to q_min"))
    from scipy.ndimage import binary_fill_holes

    m = W[("7.4", "stewart")][2]
    enclosed = float((binary_fill_holes(m) & ~m).sum() * st ** 3)
    rep.report("Stewart: enclosed void volume (cavities), cm³", enclosed,
               "the void is not enclosed: the workspace is a lens whose underside rises towards the centre"
               if enclosed == 0 else "")
    for d in DEVICES:
        if ("combined", d) in W:
            rep.report(f"{LABELS[d]}: volume with all 27 combined rotations, cm³ (1 cm grid)", _volume(W[("combined", d)], 1.0), "")
    rep.row("no workspace touches the grid's box (x, y = ±20, z = 20)", 0.0,
            float(any(_on_box_edge(W[("7.4", d)]) for d in DEVICES)), 0.0)
    rep.report("wall time of all the workspaces (fig-7.4 and fig-7.5), s", W["seconds"], "")
    _semi_notes(rep, W, quick)
    rep.data = {"workspaces": {d: W[("7.4", d)] for d in DEVICES}, "volumes": v, "step": st,
                "title": "Fig 7.4: semi-dextrous workspaces (±30°), no U-joint limit"}
    return rep


def _fig_7_5(quick: bool = False) -> Reproduction:
    rep = Reproduction("fig-7.5", "Semi-dextrous workspaces with the U-joints within ±85° (Inoue, Twin-Pantograph)")
    W = workspaces(quick)
    st = W["step"]
    devs = ("inoue", "twin-pantograph")
    v = {d: _volume(W[("7.5", d)], st) for d in devs}
    for d in devs:
        rep.report(f"{LABELS[d]}: volume with U-joints ±85°, cm³", v[d], f"without: {_volume(W[('7.4', d)], st):.0f}")
        rep.report(f"{LABELS[d]}: volume with U-joints ±90°, cm³", _volume(W[("90", d)], st), "")
        rep.row(f"{LABELS[d]}: the ±85° workspace lies inside Fig 7.4's", 1.0,
                float(not (W[("7.5", d)][2] & ~W[("7.4", d)][2]).any()), 0.0)
    r = v["twin-pantograph"] / max(v["inoue"], 1e-9)
    rep.rows.append({"quantity": "Twin-Pantograph / Inoue volume, ±85° (match: > 2, 'clearly larger')", "thesis": 2.0,
                     "ours": r, "tolerance": math.inf, "match": bool(r > 2.0)})
    _semi_notes(rep, W, quick)
    rep.data = {"workspaces": {d: W[("7.5", d)] for d in devs}, "volumes": v, "step": st,
                "title": "Fig 7.5: semi-dextrous workspaces (±30°), U-joints within ±85°"}
    return rep


# ---------------------------------------------------------------------------------------------
# static-force GII (Tables 7.2–7.4)

THESIS_DESIGNS: dict[str, dict[str, float]] = {
    "table-7.2": dict(l1=3.0, l2=16.0, l3=22.0, l4=2.0, l6=3.0, Q1=1.9, Q2=0.03),
    "table-7.3": dict(l1=10.0, l4=6.0, l5=6.0, l6=3.0, l7=4.0, eta1=120.0, eta2=170.0, Q1=0.5, Q2=0.9),
    "table-7.4": dict(l1=2.0, l2=16.0, l3=24.0, l4=2.0, l5=2.0, l6=2.0, l7=4.0, eta1=120.0, eta2=170.0, Q1=0.75, Q2=0.75),
}
THESIS_GII = {"table-7.2": 0.327, "table-7.3": 0.096, "table-7.4": 0.215}
THESIS_N = {"table-7.2": 46_080_000, "table-7.3": 46_118_408, "table-7.4": 45_000_000}
THESIS_M = {"table-7.2": 4_492_488, "table-7.3": 2_653_020, "table-7.4": 2_653_020}
ROBOT_LABEL = {"table-7.2": "Twin-Pantograph", "table-7.3": "Stewart platform", "table-7.4": "Inoue platform"}
GII_TOL = 0.005

# the readings of the geometry and their GIIs for the thesis's designs (full workspace; computed by
# the exploration recorded in docs/reproduction-notes.md, not re-run here)
EXPLAIN_DESIGN = {
    "table-7.2": ("Figs 7.2, A.12, A.13 are missing: the reading (symmetric five-bars, l8 = l6, waist axes level with Q_b, "
                  "isocull.robots.twin_pantograph) gives the thesis's design 0.312 and puts our optimum one step away; "
                  "l4 has no kinematic role in this reading."),
    "table-7.3": ("Fig 5.9 is missing and Table 7.3 has no l8: the paired 6-3 platform (chapter 7's reading, the Stewart "
                  "inside the Inoue Jacobian A.79) gives the thesis's design 0.058 in the end-effector frame; every other "
                  "reading tried is lower (base frame 0.010, hexapod ≤ 0.005, η2 → 180° − η2 0.001, the platform turned "
                  "180° 0.056, l6/l7 swapped 0.061, S_T with the handle along the platform normal 0.005, legs "
                  "9 ≤ q ≤ 18: 0, the workspace unreachable; docs/reproduction-notes.md)."),
    "table-7.4": ("Figs 7.1, A.11 are missing: the Inoue reading of isocull.robots.inoue (the vertex at l4 on −ĵ, η2 "
                  "measured like η1, upper arms l2) gives the thesis's design far less than 0.215 and its neighbours more; "
                  "the reading is doubtful (docs/reproduction-notes.md, 'table-7.4')."),
}


def _load(sid: str) -> dict[str, Any]:
    with open(study_path(sid), "rb") as f:
        return tomllib.load(f)


def _design(sid: str, d: dict[str, float]) -> dict[str, float]:
    return {k: (math.radians(v) if k.startswith("eta") else v) for k, v in d.items()}


def _quick_study(sid: str) -> dict[str, Any]:
    """Two values per design axis (the thesis's and its upper neighbour) and a coarse workspace."""
    st = _load(sid)
    th = THESIS_DESIGNS[sid]
    for k, a in st["design"]["axes"].items():
        v = th[k]
        nxt = v + a["step"] if v + a["step"] <= a["max"] + 1e-9 else v - a["step"]
        st["design"]["axes"][k] = {"values": sorted([v, nxt]), **({"deg": True} if a.get("deg") else {})}
    ws = st["workspace"]["axes"]
    ws["x"] = {"min": ws["x"]["min"], "max": 8.0, "step": 4.0}
    ws["y"] = {"min": -5.0, "max": 5.0, "step": 5.0}
    ws["z"] = {"min": 20.0, "max": 30.0, "step": 5.0}
    ws["roll"] = {"min": -30, "max": 30, "step": 30, "deg": True}
    st["workspace"]["solid_angle"]["N"] = 2
    st["search"] = {}
    return st


@lru_cache(maxsize=8)
def gii_results(sid: str, quick: bool = False) -> dict[str, Any]:
    """The cull of study ``sid`` (warm start when full) and the thesis design's value, with wall times."""
    st = _quick_study(sid) if quick else _load(sid)
    if not quick:
        st["search"] = {"warm_start": 2, "warm_start_workspace": 2}
    t = time.perf_counter()
    res = cull(parse_study(st))
    wall = time.perf_counter() - t
    t = time.perf_counter()
    tv = value_of(st, _design(sid, THESIS_DESIGNS[sid]))
    return {"result": res, "wall_s": wall, "thesis_design": tv, "thesis_design_s": time.perf_counter() - t}


def _deg(o: dict[str, float]) -> dict[str, float]:
    return {k: (round(math.degrees(v), 6) if k.startswith("eta") else round(v, 6)) for k, v in o.items()}


def _gii_table(sid: str, quick: bool) -> Reproduction:
    label = ROBOT_LABEL[sid]
    rep = Reproduction(sid, f"{label}: 6 × 6 static-force GII optimum (Table {sid[6:]})")
    R = gii_results(sid, quick)
    res = R["result"]
    o = _deg(res.optimum)
    th = THESIS_DESIGNS[sid]
    if not quick:
        rep.row("N: designs", THESIS_N[sid], res.N, 0)
        rep.row("M: poses", THESIS_M[sid], res.M, 0)
        if res.M != THESIS_M[sid]:
            rep.rows[-1]["explanation"] = ("Table 7.1's half workspace (x 0…8, 9 × 11 × 11 positions × 168 × 13) is "
                                           "2,378,376 poses; the thesis's 2,653,020 does not factor as a box × 168 × 13 "
                                           "(it is 1214.8 positions × 2184).")
        rep.row(f"GII of the thesis's design {tuple(th.values())}", THESIS_GII[sid], R["thesis_design"], GII_TOL)
        if not rep.rows[-1]["match"]:
            rep.rows[-1]["explanation"] = EXPLAIN_DESIGN[sid]
        rep.row("optimum GII", THESIS_GII[sid], res.value, GII_TOL)
        if not rep.rows[-1]["match"]:
            rep.rows[-1]["explanation"] = (f"our optimum {tuple(o[k] for k in th)} in the same model; " + EXPLAIN_DESIGN[sid])
        for k, v in th.items():
            rep.report(f"optimum {k}", o[k], f"thesis {v:g}")
        rep.report("optimum on the design space's boundary", float(bool(res.on_boundary)), ", ".join(res.on_boundary or ()))
        rep.report("cull wall time, s (warm start 2 × 2)", R["wall_s"], "")
        rep.report("evaluations / (N + M)", res.evaluations / (res.N + res.M), f"{res.evaluations:,} evaluations")
    else:
        rep.report("GII of the thesis's design (coarse workspace)", R["thesis_design"], "")
        rep.report("optimum GII over the small space (coarse workspace)", res.value, str(o))
        rep.notes.append("quick: two values per design axis (the thesis's and its neighbour), a coarse workspace "
                         "(x step 4, y, z step 5 cm, roll step 30°, N = 2 directions); leaves out N, M, the thesis-value "
                         "rows and the timings of the full study.")
    rep.row("optimum at least as good as the thesis's design (it is in the space)", 1.0,
            float(res.value >= R["thesis_design"] - 1e-12), 0)
    rep.report("thesis design evaluation wall time, s", R["thesis_design_s"], "one-design cull over the workspace")
    st = _load(sid)
    rep.notes.append(f"Study isocull/studies/{sid}.toml: {st.get('description', '')}; its header records the reading.")
    return rep


def _table_7_2(quick: bool = False) -> Reproduction:
    rep = _gii_table("table-7.2", quick)
    g = {sid: gii_results(sid, quick)["result"].value for sid in THESIS_GII}
    for other, ratio in (("table-7.3", 3.4), ("table-7.4", 1.5)):
        ours = g["table-7.2"] / g[other] if g[other] > 0 else math.inf
        rep.row(f"GII ratio Twin-Pantograph / {ROBOT_LABEL[other]}", ratio, ours, 0.1 * ratio)
        if not rep.rows[-1]["match"]:
            rep.rows[-1]["explanation"] = (
                ("quick variant: small design spaces and a coarse workspace; " if quick else "")
                + f"our optima: {g['table-7.2']:.4f} (thesis 0.327) and {g[other]:.4f} (thesis {THESIS_GII[other]}); "
                + EXPLAIN_DESIGN[other])
    best = max(g, key=g.get)
    rep.row("the Twin-Pantograph has the largest GII (§7.2's conclusion)", 1.0, float(best == "table-7.2"), 0)
    if not rep.rows[-1]["match"]:
        rep.rows[-1]["explanation"] = ("quick variant: small design spaces and a coarse workspace"
                                       if quick else "see the table-7.3 and table-7.4 readings")
    rep.notes.append("The ratio rows run the table-7.3 and table-7.4 culls too (shared within a process).")
    return rep


def _table_7_3(quick: bool = False) -> Reproduction:
    return _gii_table("table-7.3", quick)


def _table_7_4(quick: bool = False) -> Reproduction:
    return _gii_table("table-7.4", quick)


#: id → (title, function(quick=False) -> Reproduction)
REPRODUCTIONS: dict[str, tuple[str, Callable[..., Reproduction]]] = {
    "fig-7.4": ("Semi-dextrous workspaces (±30°) of the three 6-DOF devices (§7.2)", _fig_7_4),
    "fig-7.5": ("Semi-dextrous workspaces with U-joints within ±85° (§7.2)", _fig_7_5),
    "table-7.2": ("Twin-Pantograph 6 × 6 force GII optimum, and §7.2's ratios 3.4× and 1.5×", _table_7_2),
    "table-7.3": ("Stewart platform 6 × 6 force GII optimum (Table 7.3)", _table_7_3),
    "table-7.4": ("Inoue platform 6 × 6 force GII optimum (Table 7.4)", _table_7_4),
}
#: ids that `reproduce all` leaves out
NOT_IN_ALL: tuple[str, ...] = ()
