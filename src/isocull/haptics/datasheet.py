"""Table 8.1, the haptic pen's performance specifications (§8.2–§8.4), recomputed from a design.

Every row is rebuilt at the home pose (§8.3: centre (0, 0, 20) cm, pen along j) and compared
with the printed value. *Derivable* rows come from the thesis's own data — the effective mass
is (8.2)'s diagonal, the peak acceleration peak F/T over it (G = 9.81 m/s²; s⁻² for rotations),
the dynamic range peak over minimum F/T — and must match within the thesis's rounding (each
input ± half a unit of its last printed digit). *Model* rows (spatial resolution, continuous and
peak F/T, stiffness, damping, workspace, unbalanced weight) match within ±5 % of the printed
value or its rounding, whichever is wider. The minimum F/T is an *input* (measured in the
thesis). Every row that does not match carries a numbered explanation.

Units: cm, N, N·cm, s, rad inside; rows print Table 8.1's units. Task axes: translation x, y
(vertical), z; rotation about the pen's i and k (§7.3). ``isocull.haptics.sim`` (the
link-mass model, MuJoCo) is imported lazily, only for ``mass="model"`` and the unbalanced weight.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from isocull.errors import StudyError
from isocull.haptics.pdloop import B_RATIO, K_RATIO, pd_limits, pd_readings
from isocull.haptics.pen import HOME, PenDesign, centre_wrench_to_tips, joint_torques, tip_jacobian

__all__ = ["AXES", "B_RATIO", "D_82", "K_RATIO", "THESIS", "TOLERANCE", "Datasheet", "DatasheetInputs", "Row",
           "datasheet", "pd_limits", "pd_readings", "resolution_readings", "torque_map",
           "workspace_extents"]

AXES = ("x", "y", "z", "rot x", "rot z")
#: (8.2): the home mass matrix, f (N), τ (N·cm) = D (ẍ (cm/s²), ω̇ (rad/s²))
D_82 = 1e-5 * np.array([[190, 0.197, -0.179, 0.333, 1.52], [0.197, 226, -0.035, -346, -0.515],
                        [-0.179, -0.035, 156, -0.642, -0.335], [0.333, -346, -0.642, 10300, 12],
                        [1.52, -0.515, -0.335, 12, 12600]])
#: Table 8.1 per row: ((value, unit of its last printed digit) per axis, (translation, rotation) units)
THESIS: dict[str, tuple[tuple[tuple[float, float], ...], tuple[str, str]]] = {
    "workspace": (((6, 1), (3.75, .01), (3.75, .01), (45, 1), (45, 1)), ("cm", "°")),
    "spatial resolution": (((142, 1), (314, 1), (175, 1), (.122, .001), (.099, .001)), ("µm", "°")),
    "minimum F/T": (((.022, .001), (.045, .001), (.023, .001), (.19, .01), (.18, .01)), ("N", "N·cm")),
    "continuous F/T": (((5.0, .1), (3.3, .1), (4.1, .1), (34, 1), (41, 1)), ("N", "N·cm")),
    "peak F/T": (((48, 1), (21, 1), (40, 1), (324, 1), (396, 1)), ("N", "N·cm")),
    "dynamic range": (((2200, 100), (470, 10), (1700, 100), (1700, 100), (2200, 100)), (":1", ":1")),
    "effective mass": (((190, 1), (226, 1), (156, 1), (10300, 100), (12600, 100)), ("g", "g·cm²")),
    "peak acceleration": (((25.8, .1), (9.5, .1), (26.1, .1), (3147, 1), (3143, 1)), ("G", "s⁻²")),
    "maximum stiffness": (((16, 1), (12, 1), (13, 1), (874, 1), (1076, 1)), ("N/cm", "N·cm")),
    "maximum damping": (((.44, .01), (.5, .1), (.36, .01), (24, 1), (30, 1)), ("N·s/cm", "N·s·cm")),
}
TOLERANCE = 0.05  #: model rows match within ±5 % of the printed value (or its rounding, if wider)
_NEED_DEVICE = "not computed (needs isocull.haptics.sim, the MuJoCo pen)"


@dataclass(frozen=True)
class DatasheetInputs:
    """Documented inputs of the datasheet; a bad field raises :class:`StudyError` naming it.

    Attributes:
        counts_per_rev: encoder counts per revolution (§8.2: 1000 windows, 4000 counts/rev).
        shoulder_continuous, shoulder_peak, waist_continuous, waist_peak: actuator torque limits
            (N·cm). ASSUMPTIONS of catalogue class, not thesis data: §8.2 names Maxon 90 W
            rare-earth motors (shoulders) and 80 W ferrite motors "with approximately twice the
            stall torque" (waists) but gives no figures.
        minimum_ft: minimum F/T per task axis (N, N·cm), the force that overcomes static friction,
            measured in the thesis (default Table 8.1's values).
        static_friction: optional static friction torques of q1 … q6 (N·cm); when given the minimum
            F/T is computed from them by virtual work instead.
        period: control period, s (§8.3: 1 kHz).
        filter_order, velocity_cutoff_hz, delay: the PD loop's velocity estimate: finite difference
            through ``filter_order`` cascaded first-order low-pass stages at the cutoff, ``delay``
            samples of computation delay. §8.3 cites [81] without the filter; the defaults are the
            reading that reproduces Table 8.1 best (:func:`pd_readings`: 2 stages, no delay, 19.5 Hz;
            19.4 Hz lies in the fit's flat optimum and puts two more damping rows within ±5 %).
        gravity: m/s² per G.
        ujoint_max_deg: U-joint bend limit (§8.2: 90° with the axial joints; the kernel's (A.100)
            keeps every bend below 90° whatever this is).
    """

    counts_per_rev: int = 4000
    shoulder_continuous: float = 10.0
    shoulder_peak: float = 100.0
    waist_continuous: float = 20.0
    waist_peak: float = 200.0
    minimum_ft: tuple[float, ...] = (0.022, 0.045, 0.023, 0.19, 0.18)
    static_friction: tuple[float, ...] | None = None
    period: float = 1e-3
    filter_order: int = 2
    velocity_cutoff_hz: float = 19.4
    delay: int = 0
    gravity: float = 9.81
    ujoint_max_deg: float = 90.0

    def __post_init__(self) -> None:
        def num(name: str, v: Any, strict: bool = True) -> float:
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) or not math.isfinite(v) \
                    or (v <= 0 if strict else v < 0):
                raise StudyError(f"inputs.{name}", v, f"must be a finite number {'>' if strict else '>='} 0")
            return float(v)

        for name in ("shoulder_continuous", "shoulder_peak", "waist_continuous", "waist_peak", "period",
                     "velocity_cutoff_hz", "gravity", "ujoint_max_deg"):
            num(name, getattr(self, name))
        for name, lo in (("counts_per_rev", 1), ("filter_order", 1), ("delay", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
                raise StudyError(f"inputs.{name}", v, f"must be an integer >= {lo}")
        for name, hi in (("velocity_cutoff_hz", 0.5 / self.period), ("ujoint_max_deg", 180.0)):
            if getattr(self, name) > hi:
                raise StudyError(f"inputs.{name}", getattr(self, name), f"must be at most {hi:g}")
        for name, n, strict in (("minimum_ft", 5, True), ("static_friction", 6, False)):
            v = getattr(self, name)
            if v is None and name == "static_friction":
                continue
            if not isinstance(v, (tuple, list, np.ndarray)) or len(v) != n:
                raise StudyError(f"inputs.{name}", v, f"must be {n} numbers")
            object.__setattr__(self, name, tuple(num(f"{name}[{i}]", x, strict) for i, x in enumerate(v)))

    def limits(self, kind: str) -> NDArray[np.float64]:
        """Torque limits (N·cm) of q1 … q6 (waist, shoulder, shoulder per linkage); ``kind`` 'continuous'/'peak'."""
        s, w = getattr(self, f"shoulder_{kind}"), getattr(self, f"waist_{kind}")
        return np.array([w, s, s, w, s, s], dtype=np.float64)


@dataclass(frozen=True)
class Row:
    """One datasheet row: ``thesis`` as printed, ``ours`` in ``unit`` (None: not computed)."""

    name: str
    axis: str
    thesis: str
    ours: float | None
    unit: str
    status: str  #: "match", "explained", "input" or "not computed"
    explanation: int | None = None
    note: str = ""


@dataclass
class Datasheet:
    """Table 8.1 recomputed: ``rows``, numbered ``explanations`` and the ``readings`` behind them."""

    design: dict[str, float]
    inputs: dict[str, Any]
    mass: str
    rows: list[Row] = field(default_factory=list)
    explanations: dict[int, str] = field(default_factory=dict)
    readings: dict[str, Any] = field(default_factory=dict)

    def explain(self, text: str) -> int:
        """The number of an explanation (registered on first use)."""
        if text not in (known := {v: k for k, v in self.explanations.items()}):
            known[text] = len(known) + 1
            self.explanations[known[text]] = text
        return known[text]

    def to_dict(self) -> dict[str, Any]:
        """The whole datasheet as a JSON-able dict."""
        return json.loads(json.dumps({"design": self.design, "inputs": self.inputs, "mass": self.mass,
                                      "tolerance": TOLERANCE, "rows": [asdict(r) for r in self.rows],
                                      "explanations": {str(k): v for k, v in self.explanations.items()},
                                      "readings": self.readings}, default=float))

    def table(self) -> str:
        """Plain-text table ``row | axis | thesis | ours | status | explanation no.``, then the explanations."""
        head = ("row", "axis", "thesis", "ours", "status", "explanation no.")
        body = [(r.name, r.axis, r.thesis, _fmt(r.ours, r.unit) + (f" ({r.note})" if r.note else ""), r.status,
                 "" if r.explanation is None else str(r.explanation)) for r in self.rows]
        w = [max(len(x[i]) for x in [head, *body]) for i in range(6)]
        lines = [" | ".join(c.ljust(w[i]) for i, c in enumerate(x)).rstrip() for x in [head, *body]]
        lines.insert(1, "-+-".join("-" * n for n in w))
        lines += ["", f"match: within ±{TOLERANCE:.0%} of the printed value or its rounding; derivable rows: "
                  "within the rounding of the thesis's inputs (interval in brackets).", ""]
        return "\n".join(lines + [f"{k}. {v}" for k, v in self.explanations.items()]) + "\n"


def _fmt(v: float | None, unit: str) -> str:
    s = _NEED_DEVICE if v is None else f"{v:.4g}" if abs(v) < 1e4 else f"{v:.0f}"
    return s if v is None else f"{s}{unit}" if unit in (":1", "°") else f"{s} {unit}"


def _printed(name: str, i: int) -> str:
    (v, u), unit = THESIS[name][0][i], THESIS[name][1][i >= 3]
    s = f"{v:.{max(0, -math.floor(math.log10(u) + 1e-9))}f}"
    return ("±" if name == "workspace" else "") + (f"{s}{unit}" if unit in (":1", "°") else f"{s} {unit}")


# -- kinematics at a pose -----------------------------------------------------------------------


def _tip_jacobians(design: PenDesign, centre=HOME) -> NDArray[np.float64]:
    try:
        q = design.joints(centre)
    except ValueError as e:
        raise StudyError("design", design.to_dict(), f"the pose is out of reach: {e}") from None
    J = np.zeros((2, 3, 3))
    for w in range(2):
        if not tip_jacobian(design.geometry(), w, q, J[w]):
            raise StudyError("design", design.to_dict(), f"linkage {w + 1} is singular at {list(centre)}")
    return J


def torque_map(design: PenDesign, centre=HOME) -> NDArray[np.float64]:
    """T (6 × 5): actuator torques q1 … q6 (N·cm) per unit centre wrench along each task axis (pen along j).

    A force or torque at the pen centre is split equally onto the tips (§8.4, Fig 8.6:
    :func:`~isocull.haptics.pen.centre_wrench_to_tips`) and mapped by τ_p = J_pᵀ f_p.
    """
    J = _tip_jacobians(design, centre)
    j6, T = np.array([0.0, 1.0, 0.0]), np.zeros((6, 5))
    for k in range(5):
        f, tau = np.zeros(3), np.zeros(3)
        (f if k < 3 else tau)[(0, 1, 2, 0, 2)[k]] = 1.0
        f1, f2 = np.zeros(3), np.zeros(3)
        centre_wrench_to_tips(design.l8, j6, f, tau, f1, f2)
        joint_torques(J[0], J[1], f1, f2, T[:, k])
    return T


def _capability(T: NDArray[np.float64], limits: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per task axis: min over actuators of τ_limit / |τ per unit wrench| (N or N·cm)."""
    a = np.abs(T)
    a = np.where(a > 1e-9 * a.max(axis=0), a, 0.0)
    with np.errstate(divide="ignore"):
        return np.min(limits[:, None] / a, axis=0)


def resolution_readings(design: PenDesign, counts_per_rev: int = 4000) -> dict[str, list[float]]:
    """Spatial resolution readings (x, y, z in µm): one encoder count Δq = 2π/counts at the home pose.

    ``tip max`` (the chosen reading): the largest tip displacement along the axis from one count of
    one joint, max_j |∂t/∂q_j| Δq; ``tip sum``: each joint of the linkage one count (= the centre
    with all six joints one count); ``tip rss``: root-sum-square; ``centre max``: one count seen at
    the pen centre (half a tip's); ``tip max, z = 25``: the chosen reading at (0, 0, 25) cm.
    """
    dq = 2.0 * math.pi / counts_per_rev * 1e4
    out = {}
    for key, c in (("", HOME), (", z = 25", (0.0, 0.0, 25.0))):
        A = np.abs(_tip_jacobians(design, c)).max(axis=0) * dq  # the worse linkage, entry by entry
        out[f"tip max{key}"] = A.max(axis=1).tolist()
        if not key:
            out["tip sum"], out["tip rss"] = A.sum(axis=1).tolist(), np.sqrt((A ** 2).sum(axis=1)).tolist()
            out["centre max"] = (A.max(axis=1) / 2).tolist()
    return out


def workspace_extents(design: PenDesign, ujoint_max_deg: float = 90.0) -> list[tuple[float, float]]:
    """(+, −) extents from home along each task axis (cm, degrees) where the pose stays reachable.

    Reachable: the twin-pantograph kernel's rule (both arms inside their annuli, both U-joint
    bends below ``ujoint_max_deg``, §8.2) and a finite pen Jacobian. A scan (0.25 cm, 0.5°)
    finds the first unreachable pose, bisection refines it; translations are searched to 60 cm.
    """
    rob = replace(design.robot(), bend_rule=2.0, ujoint_max=math.radians(ujoint_max_deg))

    def ok(k: int, s: float) -> bool:
        x = [*HOME, 0.0, 0.0, 0.0]
        if k < 3:
            x[k] += s
        else:  # tip |s|, sweep: j6 = Rx(s) j (rot x) or Rz(s) j (rot z), C6 = P C_B Pᵀ
            x[3], x[4] = abs(s), (-math.pi / 2 if s > 0 else math.pi / 2) if k == 3 else (math.pi if s > 0 else 0.0)
        G, dist = rob.matrix("pen_jacobian", x)
        return dist <= 0.0 and bool(np.isfinite(G).all())

    out = []
    for k in range(5):
        step, hi = (0.25, 60.0) if k < 3 else (math.radians(0.5), math.radians(179.5))
        ext = []
        for sg in (1.0, -1.0):
            a = 0.0
            while a + step <= hi and ok(k, sg * (a + step)):
                a += step
            b = min(a + step, hi)
            for _ in range(40):
                m = 0.5 * (a + b)
                a, b = (m, b) if ok(k, sg * m) else (a, m)
            ext.append(a if k < 3 else math.degrees(a))
        out.append((ext[0], ext[1]))
    return out


# -- the datasheet ---------------------------------------------------------------------------------


def _model(design: PenDesign, what: str) -> Any:
    """The link-mass model's home mass diagonal (g, g·cm²) or unbalanced weights (g); None without it."""
    try:  # optional and heavy (MuJoCo): imported only here
        from isocull.haptics.sim import weight  # noqa: PLC0415
    except ImportError:
        return None
    if what == "weight":
        return weight.unbalanced_weight(design)
    return np.diag(weight.home_task_mass(design))


def _matches(name: str, i: int, ours: float, interval: tuple[float, float] | None = None) -> bool:
    """Derivable rows: the printed value's rounding interval meets ``interval``; else ±5 % or the rounding."""
    v, u = THESIS[name][0][i]
    if interval is not None:
        return interval[0] <= v + u / 2 and interval[1] >= v - u / 2
    return abs(ours - v) <= max(TOLERANCE * abs(v), u / 2)


def _group(ds: Datasheet, name: str, ours: Any, expl: str, *, label: str = "", status: str = "",
           intervals: Any = None, notes: Any = None) -> None:
    """Append Table 8.1 row ``name``'s five axes to ``ds``: ours, its status (match by :func:`_matches`
    unless ``status`` is given) and, where it does not match, the explanation ``expl``'s number."""
    for i in range(5):
        v = None if ours is None else float(ours[i])
        iv = None if intervals is None else intervals[i]
        st = status or ("not computed" if v is None else "match" if _matches(name, i, v, iv) else "explained")
        n = None if st == "match" else ds.explain(_NEED_DEVICE if v is None else expl)
        note = f"{iv[0]:.4g}–{iv[1]:.4g}" if iv is not None else (notes[i] if notes else "")
        ds.rows.append(Row(label or name, AXES[i], _printed(name, i), v, THESIS[name][1][i >= 3], st, n, note))


def datasheet(design: PenDesign | None = None, *, inputs: DatasheetInputs = DatasheetInputs(),
              mass: str = "8.2") -> Datasheet:
    """Table 8.1 for ``design`` at home (§8.3).

    Args:
        design: the pen (default Table 7.6's optimum); home must be reachable and non-singular.
        inputs: the documented inputs (:class:`DatasheetInputs`).
        mass: "8.2" (the thesis's Pro/MECHANICA matrix) or "model" (the link-mass model of
            ``isocull.haptics.sim.mjmodel``) for the effective mass and the rows built on it.

    Returns:
        The :class:`Datasheet`.
    """
    design = PenDesign() if design is None else design
    if not isinstance(design, PenDesign):
        raise StudyError("design", design, "must be a PenDesign")
    if not isinstance(inputs, DatasheetInputs):
        raise StudyError("inputs", inputs, "must be a DatasheetInputs")
    if mass not in ("8.2", "model"):
        raise StudyError("mass", mass, "must be '8.2' or 'model'")
    ds = Datasheet(design.to_dict(), asdict(inputs), mass)
    T, J = torque_map(design), _tip_jacobians(design)
    _geometry_rows(ds, design, inputs, J)
    fmin, caps, e_ft = _force_rows(ds, design, inputs, T)
    m, dev = _mass_rows(ds, design, inputs, mass, fmin, caps, e_ft)
    _pd_rows(ds, inputs, mass, m, dev)
    _weight_row(ds, design)
    return ds


def _geometry_rows(ds: Datasheet, design: PenDesign, inputs: DatasheetInputs, J: NDArray[np.float64]) -> None:
    """Workspace and spatial resolution (Table 8.1's first two rows)."""
    # workspace: reach along each axis from home
    ext = workspace_extents(design, inputs.ujoint_max_deg)
    ds.readings["workspace"] = ext
    _group(ds, "workspace", [min(e) for e in ext], "Workspace: Table 8.1's ±6, ±3.75, ±3.75 cm are ¾ of Table 7.5's "
          "design box (±8, ±5, ±5 cm) and its ±45° the box's rotations: the thesis prints the hand's design "
          "workspace. Ours is the kinematic reach along one axis from home (arms inside their annuli, U-joints "
          f"< {inputs.ujoint_max_deg:g}°, §8.2, finite Jacobian), shown as the smaller of +/−; it contains the "
          "printed workspace.", status="explained", notes=[f"+{p:.3g}/−{n:.3g}" for p, n in ext])
    # spatial resolution: one count of the worst joint at a tip; rotation δ/(2 l8)
    res = resolution_readings(design, inputs.counts_per_rev)
    ds.readings["resolution_um"] = res
    dq, j6 = 2.0 * math.pi / inputs.counts_per_rev, np.array([0.0, 1.0, 0.0])
    rot = [math.degrees(max(abs(np.cross(j6, J[p][:, j]) @ e) for p in range(2) for j in range(3)) * dq
                        / (2.0 * design.l8)) for e in np.eye(3)[[0, 2]]]
    z = res["tip max"][2]
    _group(ds, "spatial resolution", [*res["tip max"], *rot],
          "Spatial resolution: translation = one count of the worst joint at a tip, max_j |∂t/∂q_j| Δq (thesis "
          f"142, 314, 175 µm); z is {z:.1f} µm ({z / 175 - 1:+.1%}); the other readings (sum or RSS over joints, at "
          "the centre, home at z = 25 cm) are further off (docs/reproduction-notes.md, table-8.1). Rotation = "
          "the pen's turn when one count moves one tip and the other stays, δ/(2 l8) with the tip resolution "
          f"δ along the moved axis (z for rot x, x for rot z; 2 l8 = {2 * design.l8:g} cm). The thesis's "
          "0.122° and 0.099° are its own 175 and 142 µm over one lever of "
          f"{175e-4 / math.radians(.122):.2f} cm, a length that is not in the design; δ/l8 gives "
          f"{2 * rot[0]:.3f}° / {2 * rot[1]:.3f}°.")


def _force_rows(ds: Datasheet, design: PenDesign, inputs: DatasheetInputs,
                T: NDArray[np.float64]) -> tuple[NDArray[np.float64], dict[str, NDArray[np.float64]], str]:
    """Minimum, continuous and peak F/T; returns (minimum F/T, capabilities by kind, their explanation)."""
    # minimum, continuous and peak F/T
    if inputs.static_friction is None:
        fmin, e_min = np.array(inputs.minimum_ft), "Minimum F/T: input, measured in the thesis (Table 8.1)."
    else:
        G, _ = design.robot().matrix("pen_jacobian", [*HOME, 0.0, 0.0, 0.0])
        fmin = np.abs(G).T @ np.array(inputs.static_friction)
        e_min = ("Minimum F/T: from the input static friction torques by virtual work, Σ_j τ_s,j |q̇_j| per unit "
                 "task rate (q̇ = G ẋ, the pen Jacobian at home).")
    _group(ds, "minimum F/T", fmin, e_min, status="input")
    caps = {k: _capability(T, inputs.limits(k)) for k in ("continuous", "peak")}
    th = {k: np.array([v for v, _ in THESIS[f"{k} F/T"][0]]) for k in caps}
    imp = {k: (np.abs(T) * th[k]).max(axis=0) for k in caps}  # the torque each printed value needs
    ds.readings["implied_torques_Ncm"] = {k: {"shoulder": imp[k][[0, 2, 3, 4]].tolist(), "waist": float(imp[k][1])}
                                          for k in caps}
    e_ft = ("Continuous and peak F/T: min over actuators of τ_limit/|τ per unit centre wrench| (§8.4's equal "
            f"split, τ = J_pᵀ f_p) with ASSUMED limits: shoulders {inputs.shoulder_continuous:g}/"
            f"{inputs.shoulder_peak:g} N·cm, waists {inputs.waist_continuous:g}/{inputs.waist_peak:g} N·cm "
            "(continuous/peak, catalogue class for §8.2's Maxon 90 W and 80 W motors, not thesis data). "
            "Diagnostic (a note, not an input): through the same Jacobians Table 8.1's rows need shoulder "
            "torques of " + ", ".join(f"{x:.0f}" for x in imp["continuous"][[0, 2, 3, 4]]) + " N·cm continuous "
            "and " + ", ".join(f"{x:.0f}" for x in imp["peak"][[0, 2, 3, 4]]) + " N·cm peak (x, z, rot x, "
            f"rot z) and waist torques of {imp['continuous'][1]:.0f} and {imp['peak'][1]:.0f} N·cm (y).")
    _group(ds, "continuous F/T", caps["continuous"], e_ft)
    _group(ds, "peak F/T", caps["peak"], e_ft)
    return fmin, caps, e_ft


def _mass_rows(ds: Datasheet, design: PenDesign, inputs: DatasheetInputs, mass: str, fmin: NDArray[np.float64],
               caps: dict[str, NDArray[np.float64]], e_ft: str) -> tuple[Any, str]:
    """Dynamic range, effective mass and peak acceleration; returns (the effective masses, their
    deviation from (8.2) as text)."""
    # derivable rows from the thesis's data (intervals from its rounding), then from our peak
    pk, mn = (np.array(THESIS[n][0]) for n in ("peak F/T", "minimum F/T"))
    e_slip = "Derivable row outside the rounding of the thesis's own data (a slip in Table 8.1)."
    _group(ds, "dynamic range", [float(f"{p / f:.2g}") for p, f in zip(pk[:, 0], mn[:, 0])], e_slip,
          label="dynamic range (Table 8.1 data)", intervals=[((p - pu / 2) / (f + fu / 2), (p + pu / 2) / (f - fu / 2))
                                                             for (p, pu), (f, fu) in zip(pk, mn)])
    _group(ds, "dynamic range", [float(f"{r:.2g}") for r in caps["peak"] / fmin], e_ft, label="dynamic range (our peak)")
    m82 = np.array(THESIS["effective mass"][0])
    m = m82[:, 0] if mass == "8.2" else _model(design, "mass")
    dev = "" if m is None else ", ".join(f"{x:+.0%}" for x in np.asarray(m) / m82[:, 0] - 1)
    _group(ds, "effective mass", m, f"Effective mass: the link-mass model's home diagonal differs from (8.2)'s by {dev}.",
          notes=["(8.2) diagonal" if mass == "8.2" else "link-mass model"] * 5)
    g = inputs.gravity
    acc = lambda f, mi, i: f / (mi * 1e-3) / g if i < 3 else f / (mi * 1e-5)  # noqa: E731  G, s⁻²
    _group(ds, "peak acceleration", [acc(p, mi, i) for i, (p, mi) in enumerate(zip(pk[:, 0], m82[:, 0]))], e_slip,
          label="peak acceleration (Table 8.1 data)",
          intervals=[(acc(p - pu / 2, mi + mu / 2, i), acc(p + pu / 2, mi - mu / 2, i))
                     for i, ((p, pu), (mi, mu)) in enumerate(zip(pk, m82))])
    _group(ds, "peak acceleration", None if m is None else [acc(c, mi, i) for i, (c, mi) in enumerate(zip(caps["peak"], m))],
          e_ft, label="peak acceleration (our peak)")
    return m, dev


def _pd_rows(ds: Datasheet, inputs: DatasheetInputs, mass: str, m: Any, dev: str) -> None:
    """Maximum stiffness and damping: the sampled PD loop (:func:`pd_limits`) on the effective mass."""
    # maximum stiffness and damping: the sampled PD loop on the effective mass
    k_m, b_m = pd_limits(inputs.period, inputs.filter_order, inputs.velocity_cutoff_hz, inputs.delay)
    ds.readings["pd"] = {"K/m": k_m, "B/m": b_m}
    e_pd = (f"Stiffness and damping: a PD loop on the effective mass m, T = {inputs.period * 1e3:g} ms, ZOH force, "
            f"{inputs.delay} sample(s) of delay, finite-difference velocity through {inputs.filter_order} first-order "
            f"low-pass stage(s) at {inputs.velocity_cutoff_hz:g} Hz. B_max = the damping's stability limit on the "
            f"velocity loop = {b_m:.0f}·m s⁻¹, K_max = the largest stable K over all dampings = {k_m:.0f}·m s⁻² "
            f"(Table 8.1: B ≈ {B_RATIO:.0f}·m on all five axes, K ≈ {K_RATIO:.0f}·m on four); the one free "
            f"parameter, the cutoff, is fitted to both, so B comes out {b_m / B_RATIO - 1:+.0%} and K "
            f"{k_m / K_RATIO - 1:+.0%}, and rows scattered by a few % about the thesis's ratios fall outside ±5 %. "
            "Y's printed stiffness is 5310·m (0.63×): not a mass effect (its damping is 221·m); §8.4 tunes the "
            "vertical (waist-driven) gains separately, so one mass-only model cannot give it."
            + ("" if mass == "8.2" else f" The link-mass model's masses ({dev} from (8.2)) move rows further."))
    for name, ratio in (("maximum stiffness", k_m), ("maximum damping", b_m)):
        _group(ds, name, None if m is None else ratio * m * 1e-5, e_pd)  # g → N/cm per s⁻², g·cm² → N·cm·s²


def _weight_row(ds: Datasheet, design: PenDesign) -> None:
    """The unbalanced weight over Table 8.1's box (the link-mass model)."""
    # unbalanced weight (link-mass model)
    why = _NEED_DEVICE
    try:
        w = _model(design, "weight")
    except ValueError as e:  # a pose of the box out of this design's reach
        w, why = None, f"not computed (the link-mass model cannot pose Table 8.1's box: {e})"
    ds.readings["unbalanced_weight_g"] = None if w is None else [float(w.min()), float(w.max())]
    n = ds.explain(why if w is None else
                   f"Unbalanced weight: the link-mass model's vertical holding force over Table 8.1's box (27 "
                   f"centres, pen along j; shown as the upper end): {w.min():.0f}–{w.max():.0f} g. For Table 7.6's "
                   "design the lower end is 70 g by construction (mjmodel's counterbalance is fitted to it); the spread "
                   "rests on estimated link masses, and the thesis's range covers its whole workspace.")
    ds.rows.append(Row("unbalanced weight", "all", "70 g – 130 g", None if w is None else float(w.max()), "g",
                       "not computed" if w is None else "explained", n,
                       "" if w is None else f"{w.min():.0f}–{w.max():.0f} g"))
