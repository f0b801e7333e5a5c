"""Self-contained HTML reports: ``isocull report`` and ``isocull reproduce --html``.

A report is one HTML file: inline CSS, every figure an inline base64 PNG (matplotlib), no
script and no external URL, so it opens from disk and can be mailed or archived as it is.
:func:`study_report` covers one study: its definition, the optimum with its poses x̲ and x̃,
the GII, the per-loop table in the layout of Table 5.8, the effort against exhaustive search,
and figures (σ_min and σ_max of the optimum over the workspace, the culling progress and, for
planar robots, the optimal mechanism over its workspace). :func:`write_reproduction_pages`
writes one page per reproduction (thesis vs ours) and an index linking them.
"""

from __future__ import annotations

import base64
import dataclasses
import html
import io
import json
import math
import re
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

from isocull.errors import StudyError  # noqa: E402
from isocull.result import LoopRow, Result, Status, json_safe  # noqa: E402

__all__ = ["MAX_POSES", "evaluate_workspace", "load_result", "mechanism_lines", "reproduction_page", "study_report",
           "write_report", "write_reproduction_pages"]

#: the most poses at which :func:`study_report` evaluates the optimum (a larger workspace is subsampled)
MAX_POSES = 3000
_CSS = """body{font:15px/1.45 system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;color:#1d2430;background:#eef1f5;margin:0}
main{max-width:1080px;margin:0 auto;padding:22px 30px 40px;background:#fff;box-shadow:0 0 14px #0002}
h1{font-size:1.55em;margin:.1em 0}h2{font-size:1.18em;margin:1.5em 0 .5em;border-bottom:2px solid #e3e8ef;padding-bottom:.15em}
.sub{color:#5b6472;margin:.2em 0 1em}.big{font-size:1.3em;font-weight:650}
table{border-collapse:collapse;margin:.3em 0 .8em;font-size:.92em}
th,td{border:1px solid #dde3ea;padding:3px 9px;text-align:left;vertical-align:top}th{background:#eef2f7;font-weight:600}
tr:nth-child(even) td{background:#f9fafc}td.n,th.n{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}
tr.total td{font-weight:600;border-top:2px solid #b8c2cf}table.kv{width:100%}table.kv th{width:11em}
.badge{display:inline-block;padding:0 9px;border-radius:10px;font-size:.82em;font-weight:650;color:#fff;vertical-align:middle;white-space:nowrap}
.ok{background:#1f8a4c}.warn{background:#c77c02}.bad{background:#c0392b}.y{color:#1f8a4c}.x{color:#b06a00}.no{color:#c0392b;font-weight:650}
figure{margin:1em 0;padding:10px;border:1px solid #e3e8ef;border-radius:6px}figure img{max-width:100%;height:auto;display:block;margin:auto}
figcaption{color:#4a5361;font-size:.88em;margin-top:.4em}.note{background:#fff8e6;border-left:4px solid #e0a800;padding:5px 12px;margin:.6em 0}
.cols{display:grid;grid-template-columns:1fr 1fr;gap:0 26px}code{background:#f0f2f5;padding:0 4px;border-radius:3px}
footer{color:#7a8390;font-size:.82em;margin-top:2em}a{color:#1f5fa8}td a{white-space:nowrap}"""


# -- HTML helpers --------------------------------------------------------------------------------
def _e(s: Any) -> str:
    return html.escape(str(s))


def _f(v: Any) -> str:
    """A number as the tables print it: integers with separators, floats to 6 digits, — for none."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    if isinstance(v, bool) or not isinstance(v, (int, float, np.number)):
        return str(v)
    if isinstance(v, (int, np.integer)):
        return f"{int(v):,}"
    return ("∞" if v > 0 else "−∞") if math.isinf(v) else f"{v:.6g}"


def _named(d: dict[str, float] | None, deg: frozenset[str] = frozenset()) -> str:
    if not d:
        return "—"
    return ", ".join(f"{k} = {_f(math.degrees(v))}°" if k in deg else f"{k} = {_f(v)}" for k, v in d.items())


def _kv(rows: Sequence[tuple[str, str]]) -> str:
    return '<table class="kv">' + "".join(f"<tr><th>{_e(k)}</th><td>{v}</td></tr>" for k, v in rows) + "</table>"


def _table(head: Sequence[str], rows: Sequence[Sequence[str]], num: int = 0, total: Sequence[str] | None = None) -> str:
    """Rows of pre-escaped cells; with ``num`` > 0 the columns from ``num`` on are right-aligned numbers."""
    def cell(tag, i, c):
        return f'<{tag} class="n">{c}</{tag}>' if num and i >= num else f"<{tag}>{c}</{tag}>"

    def tr(cells, cls=""):
        return f"<tr{cls}>" + "".join(cell("td", i, c) for i, c in enumerate(cells)) + "</tr>"
    return (f"<table><tr>{''.join(cell('th', i, _e(c)) for i, c in enumerate(head))}</tr>" + "".join(map(tr, rows))
            + (tr(total, ' class="total"') if total else "") + "</table>")


def _figure(uri: str, caption: str) -> str:
    return f'<figure><img src="{uri}" alt="{_e(caption[:90])}"><figcaption>{_e(caption)}</figcaption></figure>'


def _note(text: str) -> str:
    return f'<p class="note">{_e(text)}</p>'


def _page(title: str, body: str, meta: str = "") -> str:
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><meta name="viewport" content="width=device-'
            f'width, initial-scale=1">{meta}<title>{_e(title)}</title><style>{_CSS}</style></head><body><main>{body}'
            "<footer>generated by isocull (Stocco 1999, GII culling)</footer></main></body></html>\n")


def _png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


# -- results -------------------------------------------------------------------------------------
_LOOP_FIELDS = {f.name for f in dataclasses.fields(LoopRow)}


def _num(v: Any) -> float:
    return math.nan if v is None else float(v)


def load_result(path: str | Path, field: str = "input") -> tuple[Result, Path | None]:
    """Read the JSON of ``isocull run --json``: the result and the study file it names (key ``study``), if any.

    Raises:
        StudyError: naming ``field`` and the path: a missing file, invalid JSON, not a result, or no optimum.
    """
    p = Path(path)
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise StudyError(field, str(p), exc.strerror or "cannot be read") from None
    except (ValueError, UnicodeDecodeError) as exc:
        raise StudyError(field, str(p), f"not valid JSON: {exc}") from None
    if not isinstance(d, dict):
        raise StudyError(field, str(p), "not a result: expected the JSON object of `isocull run --json`")
    pose = lambda v: None if v is None else {k: _num(x) for k, x in v.items()}  # noqa: E731
    opt = lambda k: None if d.get(k) is None else float(d[k])  # noqa: E731
    try:
        res = Result(
            status=Status(d["status"]), message=str(d.get("message", "")), method=str(d["method"]), index=str(d["index"]),
            design_index=int(d["design_index"]), optimum={k: _num(v) for k, v in (d.get("optimum") or {}).items()},
            value=_num(d.get("value")), x_min=pose(d.get("x_min")), x_max=pose(d.get("x_max")),
            sigma_min=opt("sigma_min"), sigma_max=opt("sigma_max"),
            **{k: int(d[k]) for k in ("N", "N_feasible", "M", "evaluations", "design_evaluations",
                                      "workspace_evaluations", "unreachable", "nonfinite")},
            loops=tuple(LoopRow(**{k: (_num(v) if k.endswith("_value") else v) for k, v in r.items() if k in _LOOP_FIELDS})
                        for r in d.get("loops") or ()),
            warm_start_evaluations=int(d.get("warm_start_evaluations") or 0), wall_s=_num(d.get("wall_s", 0.0)),
            compile_s=_num(d.get("compile_s", 0.0)), on_boundary=tuple(d.get("on_boundary") or ()))
    except KeyError as exc:
        raise StudyError(field, str(p), f"not a result of `isocull run --json`: no key {exc.args[0]!r}") from None
    except (TypeError, ValueError, AttributeError) as exc:
        raise StudyError(field, str(p), f"not a result of `isocull run --json`: {exc}") from None
    if not 0 <= res.design_index < max(res.N, 1) or not res.optimum or not math.isfinite(res.value):
        raise StudyError(field, str(p), f"the result has no optimum (status {res.status.value}: {res.message})")
    study = d.get("study")
    if not isinstance(study, str) or not study:
        return res, None
    s = Path(study).expanduser()
    return res, (s if s.is_absolute() or not (p.parent / s).exists() else p.parent / s)


# -- the optimum over the workspace --------------------------------------------------------------
def _varying(points: np.ndarray) -> list[int]:
    return [j for j in range(points.shape[1]) if len(np.unique(points[:, j])) > 1]


def evaluate_workspace(problem, design: int, max_poses: int = MAX_POSES,
                       keep: Sequence[int] = ()) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """σ_min and σ_max of one design's normalized matrix at the workspace poses, by the engine's kernels.

    Each pose is one call of the engine's workspace search (``Kernels.ws_search``, the code that found
    the optimum) on a one-pose workspace, with the GII's rules also for a minimax study; single-threaded,
    since starting threads would cost more than the pose. Above ``max_poses`` poses the workspace is
    subsampled (every k-th value of both axes of a two-axis grid, else every k-th pose); the pose
    indices in ``keep`` (e.g. x̲ and x̃) are evaluated in any case.

    Returns:
        (pose indices, σ_min, σ_max, k): σ is NaN where the pose is unreachable or the matrix non-finite.
    """
    import numba

    from isocull.engine.kernels import I_CERT, I_INDEX, INDEX_GII

    P = problem.ctx[5]
    M, k, idx = P.shape[0], 1, np.arange(P.shape[0])
    pts = problem.workspace.points[:, : len(problem.workspace.names)]
    if M > max_poses:
        cols = _varying(pts)
        inv = [np.unique(pts[:, c], return_inverse=True)[1] for c in cols]
        if len(cols) == 2 and (inv[0].max() + 1) * (inv[1].max() + 1) == M:
            k = math.ceil(math.sqrt(M / max_poses))
            idx = np.flatnonzero((inv[0] % k == 0) & (inv[1] % k == 0))
        else:
            k = math.ceil(M / max_poses)
            idx = np.arange(0, M, k)
    idx = np.union1d(idx, [i for i in keep if 0 <= i < M]).astype(np.int64)
    one, ip, ctx = np.zeros((1, P.shape[1])), problem.ctx[10].copy(), list(problem.ctx)
    ip[I_INDEX], ip[I_CERT] = INDEX_GII, 0
    ctx[5], ctx[10], ctx[14] = one, ip, np.zeros(1, dtype=problem.ctx[14].dtype)
    ctx = tuple(ctx)
    lo, hi = np.full(len(idx), np.nan), np.full(len(idx), np.nan)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        for t, j in enumerate(idx):
            one[0] = P[j]
            a, _, b, _, _, nu, nn, _ = problem.kernels.ws_search(design, ctx, -math.inf, -1, False, 1)
            if not (nu or nn):
                lo[t], hi[t] = a, b
    finally:
        numba.set_num_threads(threads)
    return idx, lo, hi, k


def _pose_index(problem, pose: dict[str, float] | None) -> int:
    if not pose:
        return -1
    names = problem.workspace.names
    x = np.array([pose[n] for n in names])
    return int(np.argmin(np.abs(problem.workspace.points[:, : len(names)] - x).sum(axis=1)))


def _sigma_map(fig, ax, ua, ub, ia, ib, v, lab, cmap) -> None:
    Z = np.full((len(ub), len(ua)), np.nan)
    Z[ib, ia] = v
    fin = v[np.isfinite(v)]
    flat = fin.size and np.ptp(fin) <= 1e-9 * np.abs(fin).max()  # constant up to roundoff
    c = float(fin.mean()) if flat else 0.0
    lim = {"vmin": c - 1e-3 * abs(c) - 1e-12, "vmax": c + 1e-3 * abs(c) + 1e-12} if flat else {}
    cb = fig.colorbar(ax.pcolormesh(ua, ub, Z, shading="nearest", cmap=cmap, **lim), ax=ax, label=lab)
    cb.ax.yaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%.5g"))
    ax.set_facecolor("0.82")
    ax.set_title(f"{lab} of the optimum" + (f": constant {c:.6g} (to roundoff)" if flat else " over the workspace"),
                 fontsize=10)


def _sigma_figure(problem, res: Result, max_poses: int) -> tuple[str, str]:
    names, W = problem.workspace.names, problem.workspace.points
    ilo, ihi = _pose_index(problem, res.x_min), _pose_index(problem, res.x_max)
    idx, lo, hi, k = evaluate_workspace(problem, res.design_index, max_poses, (ilo, ihi))
    pts, cols = W[idx, : len(names)], _varying(W[:, : len(names)])
    grid = len(cols) == 2 and problem.study.workspace.solid_angle is None
    fig, axes = plt.subplots(1, 2 if grid else 1, figsize=(11, 4.3) if grid else (9, 3.8), dpi=110, squeeze=False,
                             layout="constrained")
    marks = ((ilo, "x̲ (worst σ_min)" if problem.is_gii else "x̲ (worst s)", "C3"), (ihi, "x̃ (largest σ_max)", "C0"))
    if grid:
        a, b = cols
        (ua, ia), (ub, ib) = (np.unique(pts[:, c], return_inverse=True) for c in cols)
        for ax, v, lab, cmap, (im, ml, mc) in zip(axes[0], (lo, hi), ("σ_min", "σ_max"), ("viridis", "magma"), marks):
            _sigma_map(fig, ax, ua, ub, ia, ib, v, lab, cmap)
            if im >= 0:
                ax.plot(W[im, a], W[im, b], "o", mfc="none", mec="w", mew=2.2, ms=11)
                ax.plot(W[im, a], W[im, b], "o", mfc="none", mec=mc, mew=1.2, ms=11, label=ml)
                ax.legend(fontsize=8, loc="upper right", framealpha=0.85)
            ax.set(xlabel=names[a], ylabel=names[b])
    else:
        ax, one = axes[0, 0], len(cols) == 1
        x = pts[:, cols[0]] if one else idx
        for v, lab, c, f in ((lo, "σ_min", "C0", np.nanmin), (hi, "σ_max", "C1", np.nanmax)):
            ax.plot(x, v, ".-" if one else ".", color=c, ms=3, lw=1, label=lab)
            if np.isfinite(v).any():
                ax.axhline(f(v), color=c, ls=":", lw=1)
        for (im, ml, mc), v in zip(marks, (lo, hi)):
            if im >= 0:
                t = int(np.searchsorted(idx, im))
                ax.plot(x[t], v[t], "o", mfc="none", mec=mc, mew=1.5, ms=10, label=ml)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        ax.set(xlabel=names[cols[0]] if one else f"pose index ({', '.join(names)}; the last varies fastest)",
               ylabel="singular value")
        ax.set_title("σ_min and σ_max of the optimum at the workspace poses", fontsize=10)
    bad = int(np.isnan(lo).sum())
    s_lo, s_hi = (float(np.nanmin(lo)), float(np.nanmax(hi))) if bad < len(lo) else (math.nan, math.nan)
    sub = (f"subsampled: {len(idx):,} of {res.M:,} poses (every {k}th {'value of each axis' if grid else 'pose'}, "
           "x̲ and x̃ included)" if k > 1 else f"all {res.M:,} poses")
    cap = (f"σ_min and σ_max of the optimum's normalized {problem.study.matrix} matrix, evaluated by the engine's kernels "
           f"at {sub}; min σ_min = {_f(s_lo)}, max σ_max = {_f(s_hi)}, ratio {_f(s_lo / s_hi)}"
           + (f"; {bad:,} poses unreachable or non-finite (gray)" if bad else "") + ".")
    return _png(fig), cap


def _progress_figure(res: Result) -> str:
    L = res.loops
    i = [r.loop for r in L]
    fig, ax = plt.subplots(figsize=(9, 4.0), dpi=110, layout="constrained")
    ax.semilogy(i, [r.present for r in L], "o-", color="C0", label="designs present (start of loop)")
    ax.semilogy(i, [max(r.present - r.culled, 1) for r in L], "s--", color="C2", label="designs alive after the loop")
    ax.set(xlabel="culling loop i", ylabel="designs", xticks=i)
    ax.grid(alpha=0.3)
    a2 = ax.twinx()
    a2.plot(i, [r.incumbent_value for r in L], "^-", color="C3", label="ŝ (best value so far)")
    a2.plot(i, [r.candidate_value for r in L], "x", color="C1", ms=8, label="candidate value (cut: an upper bound)")
    a2.set_ylabel("index value")
    h = [*ax.get_legend_handles_labels()[0], *a2.get_legend_handles_labels()[0]]
    fig.legend(h, [x.get_label() for x in h], fontsize=8, loc="outside lower center", ncol=4, frameon=False)
    ax.set_title("Culling progress: designs alive and ŝ per loop", fontsize=10)
    return _png(fig)


# -- planar mechanisms ---------------------------------------------------------------------------
def _chain_2r(v, x):
    from isocull.robots.planar_elbow import ik_2r

    d, q1, _ = ik_2r(v["l1"], v["l2"], x["x"], x["y"], v["elbow"])
    return None if d > 0 else [np.array([(0.0, 0.0), (v["l1"] * math.cos(q1), v["l1"] * math.sin(q1)), (x["x"], x["y"])])]


def _chain_rrr(v, x):
    from isocull.robots.planar_rrr import ik_rrr

    d, q1, q2, _ = ik_rrr(v["l1"], v["l2"], v["l3"], x["x"], x["y"], x["theta"], v["elbow"])
    e = np.array([v["l1"] * math.cos(q1), v["l1"] * math.sin(q1)])
    w = e + v["l2"] * np.array([math.cos(q1 + q2), math.sin(q1 + q2)])
    return None if d > 0 else [np.array([(0.0, 0.0), e, w, (x["x"], x["y"])])]


def _chain_rpr(v, x):
    w = (x["x"] - v["l1"] * math.cos(x["theta"]), x["y"] - v["l1"] * math.sin(x["theta"]))
    return [np.array([(0.0, 0.0), w, (x["x"], x["y"])])]


def _chain_parallel(v, x):
    c, s, th0 = math.cos(x["theta"]), math.sin(x["theta"]), math.radians(v["theta0"])
    legs, plat = [], []
    for i in range(3):
        phi = math.pi / 2 + i * 2 * math.pi / 3
        ox, oy = v[f"l{i + 1}"] * math.cos(phi + th0), v[f"l{i + 1}"] * math.sin(phi + th0)
        plat.append((x["x"] + c * ox - s * oy, x["y"] + s * ox + c * oy))
        legs.append(np.array([(v["l4"] * math.cos(phi), v["l4"] * math.sin(phi)), plat[-1]]))
    return [*legs, np.array([*plat, plat[0]])]


def _chain_five_bar(v, x):
    from isocull.robots import FiveBar
    from isocull.robots.five_bar import arm_angle_gradient, five_bar_point

    px, py = five_bar_point(np.array([v[n] for n in FiveBar.parameters]), np.array([x["u"], x["v"]]))
    out = [np.array([(-v["l1"], 0.0), (v["l1"], 0.0)])]
    for bx, a, c, sg in ((-v["l1"], v["l5"], v["l4"], v["left"]), (v["l1"], v["l2"], v["l3"], v["right"])):
        gap, phi, _, _ = arm_angle_gradient(bx, a, c, px, py, sg)
        if gap > 0:
            return None
        out.append(np.array([(bx, 0.0), (bx + a * math.cos(phi), a * math.sin(phi)), (px, py)]))
    return out


_CHAINS: dict[str, Callable] = {"planar-rr": _chain_2r, "planar-elbow": _chain_2r, "planar-rrr": _chain_rrr,
                                "planar-rpr": _chain_rpr, "planar-parallel": _chain_parallel, "five-bar": _chain_five_bar}


def mechanism_lines(robot: str, values: dict[str, float], pose: dict[str, float]) -> list[np.ndarray] | None:
    """Polylines (k × 2 arrays, joint to joint, the base first) drawing a planar ``robot`` at a named ``pose``.

    ``values`` holds every robot parameter (``DesignSpace.decode``). Drawn: planar-rr, planar-elbow,
    planar-rrr, planar-rpr, planar-parallel (its legs, then the closed platform) and five-bar (its base,
    then the arms); None for another robot or an unreachable pose.
    """
    fn = _CHAINS.get(robot)
    return None if fn is None else fn(values, pose)


def _mechanism_figure(problem, res: Result) -> tuple[str | None, str]:
    name = problem.robot.name
    if name not in _CHAINS:
        return None, f"No drawing of the mechanism: {name} is not a planar robot the report draws ({', '.join(_CHAINS)})."
    vals, _ = problem.design.decode(res.design_index)
    names, W = problem.workspace.names, problem.workspace.points
    sub = W[:: max(1, len(W) // MAX_POSES)]
    if "x" in names and "y" in names:
        ends = sub[:, [names.index("x"), names.index("y")]]
    else:  # the last chain ends at the end point (five-bar)
        ends = np.array([c[-1][-1] for c in (mechanism_lines(name, vals, dict(zip(names, w))) for w in sub) if c])
    fig, ax = plt.subplots(figsize=(8.4, 5.6), dpi=110, layout="constrained")
    if len(ends):
        ax.plot(ends[:, 0], ends[:, 1], ".", color="0.6", ms=3, label="workspace (end points)")
    poses = [(res.x_min, "x̲ (worst σ_min)" if problem.is_gii else "x̲ (worst s)", "C3", 3.6),
             (res.x_max, "x̃ (largest σ_max)", "C0", 2.4), (dict(zip(names, W[len(W) // 2])), "mid-workspace pose", "k", 1.3)]
    drawn = []
    for pose, label, col, lw in poses:  # thinner on top: coinciding poses stay visible
        lines = mechanism_lines(name, vals, pose) if pose else None
        for j, ln in enumerate(lines or ()):
            ax.plot(ln[:, 0], ln[:, 1], "o-", color=col, lw=lw, ms=4, label=None if j else label)
            if not np.array_equal(ln[0], ln[-1]):  # a chain, not the platform
                ax.plot(*ln[0], "^", color="k", ms=9)
        drawn += [label] if lines else []
    ax.set_aspect("equal")
    bb = ax.dataLim
    fig.set_size_inches(8.4, float(np.clip(6.0 * bb.height / max(bb.width, 1e-9) + 0.9, 2.8, 6.4)))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), frameon=False)
    ax.set_title(f"Optimal {name}: {_named(res.optimum)}", fontsize=9)
    return _png(fig), (f"The optimal {name} drawn at {', '.join(drawn) or 'no reachable pose'} (base joints ▲) over the "
                       "end points of its workspace poses.")


# -- the study report ----------------------------------------------------------------------------
def _axis_text(name: str, a, n: int) -> str:
    u = "°" if a.deg else ""
    if a.value is not None:
        return f"{name} = {_f(a.value)}{u} (fixed)"
    if a.values is not None:
        return f"{name} ∈ {{{', '.join(_f(v) + u for v in a.values)}}} ({n} values)"
    return f"{name}: {_f(a.min)}{u} … {_f(a.max)}{u}, step {_f(a.step)}{u} ({n:,} values{', half' if a.half else ''})"


def _study_rows(study, problem) -> list[tuple[str, str]]:
    from isocull.model.workspace import Workspace

    rob, spec, sc, ds = problem.robot, problem.robot.spec(study.matrix), study.scaling, study.design
    sizes = {a.name: len(a) for a in problem.design.axes}
    fixed = ", ".join(f"{k} = {_f(study.robot_parameters.get(k, rob.defaults[k]))}"
                      + ("" if k in study.robot_parameters else " (default)")
                      for k in rob.parameters if k not in ds.axes and k not in ds.derived)
    ws = [_axis_text(k, a, len(Workspace.axis_values(k, a.as_dict()))) for k, a in study.workspace.axes.items()]
    if (s := study.workspace.solid_angle) is not None:
        ws.append(f"solid angle ({s.tip}, {s.sweep}): tip ≤ {_f(s.tip_max_deg)}°, N = {s.N or 'by (B.3)/(B.4)'}")
    scal = [f"convention {sc.convention or spec.convention}", f"S'_T = {sc.task or 'I'}", f"S_J = {sc.joint or 'I'}"]
    if sc.task_rotation_deg or sc.task_rotation:
        scal.append(f"S'_R: {sc.task_rotation or f'α = {_f(sc.task_rotation_deg)}°'}")
    if sc.task_frame != "base":
        scal.append(f"task frame: end-effector ({sc.frame_angle or sc.frame_angles})")
    br = lambda xs: "<br>".join(map(_e, xs)) or "—"  # noqa: E731
    rows = [("robot", _e(f"{study.robot} — parameters {', '.join(rob.parameters)}; pose {', '.join(rob.pose)}")),
            ("matrix", _e(f"{study.matrix} ({spec.rows}×{spec.cols}): {spec.doc}")),
            ("index, method", _e(f"{study.index}{' (augmented, 5.29)' if study.augmented else ''}; {study.method}")),
            ("design axes", br(_axis_text(k, a, sizes[k]) for k, a in ds.axes.items()))]
    rows += [("derived", br(f"{k} = {v}" for k, v in ds.derived.items()))] if ds.derived else []
    rows += [("constraints", br(ds.constraints))] if ds.constraints else []
    return rows + [("fixed parameters", _e(fixed or "none")), ("workspace", br(ws)), ("scaling", br(scal))]


def _loops_html(res: Result) -> str:
    if not res.loops:
        return _note(f"{res.method} search: no culling loops.")
    L = res.loops
    rows = [[_f(r.loop), _f(r.present), _f(r.culled), _f(r.design_evaluations), _f(r.workspace_evaluations),
             _f(r.total_evaluations), _f(r.candidate_value) + ("" if r.complete else " (cut)"), _f(r.incumbent_value)]
            for r in L]
    tot = ["Total", "n/a", *(_f(sum(getattr(r, a) for r in L)) for a in ("culled", "design_evaluations",
                                                                           "workspace_evaluations", "total_evaluations")), "", ""]
    head = ["loop", "designs present", "culled", "design evaluations", "workspace evaluations", "total evaluations",
            "candidate value", "ŝ"]
    cut = ("<p class='sub'>(cut): the candidate's workspace search stopped once it was proven no better than ŝ (§5.5); "
           "its value is then an upper bound.</p>") if not all(r.complete for r in L) else ""
    t59 = [[k, *(_f(v[c]) for c in ("design", "workspace", "total"))] for k, v in res.totals().items()]
    return _table(head, rows, num=1, total=tot) + cut + _table(["Table 5.9", "design", "workspace", "total"], t59, num=1)


def _load(p: Path, study: str | Path | None, log: Callable[[str], Any] | None):
    """(result, problem or None, the study file or None) of a RESULT.json or a STUDY.toml (run here)."""
    from isocull.api import solve
    from isocull.study import Problem, load_study

    if p.suffix.lower() != ".json":
        problem = Problem.from_study(load_study(p))
        if log:
            log(f"running {p} ({problem.study.method}: {problem.design.size:,} designs × {problem.workspace.size:,} poses)…")
        res = solve(problem)
        if res.design_index < 0:
            raise StudyError("input", str(p), f"the study has no optimum ({res.status.value}: {res.message})")
        return res, problem, p
    res, named = load_result(p)
    spath, field = (Path(study), "--study") if study else (named, "study (named by the result)")
    if spath is None:
        return res, None, None
    try:
        problem = Problem.from_study(load_study(spath))
    except StudyError as exc:
        raise (StudyError(field, str(spath), exc.reason) if exc.field == "study file" else exc) from None
    vals = problem.design_values(res.design_index) if res.design_index < problem.design.size else {}
    if ((problem.design.size, problem.workspace.size) != (res.N, res.M)
            or any(not math.isclose(vals.get(k, math.nan), v, rel_tol=1e-9, abs_tol=1e-12) for k, v in res.optimum.items())):
        raise StudyError(field, str(spath), f"does not match the result: N = {problem.design.size:,}, M = "
                         f"{problem.workspace.size:,} (result: {res.N:,}, {res.M:,}), or another optimum")
    return res, problem, spath


def study_report(input: str | Path, study: str | Path | None = None, max_poses: int = MAX_POSES,
                 log: Callable[[str], Any] | None = None) -> str:
    """The self-contained HTML report of a study file (run first, by its method) or of a ``--json`` result.

    Args:
        input: a STUDY.toml, or a RESULT.json written by ``isocull run --json``.
        study: the study file of a RESULT.json (default: the one the result names, if any).
        max_poses: the most poses at which the optimum is evaluated for the σ figure.
        log: called with a line of progress, if given.

    Raises:
        StudyError: a missing or invalid file, a result without an optimum, or a study that does not match the result.
    """
    p = Path(input)
    res, problem, where = _load(p, study, log)
    st = problem.study if problem else None
    deg = frozenset(k for k, a in {**st.design.axes, **st.workspace.axes}.items() if a.deg) if st else frozenset()
    deg |= {k for k, v in (st.design.derived.items() if st else ()) if v.strip() in deg}  # a tie to a degree axis
    label = "GII" if res.index == "gii" else f"min_x {res.index}"
    badge = {"optimal": "ok", "stopped": "warn"}.get(res.status.value, "bad")
    b = [f"<h1>{_e(st.name if st else p.stem)} <span class='badge {badge}'>{_e(res.status.value)}</span></h1>",
         f"<p class='sub'>{_e(st.description if st and st.description else '')}<br>Source: <code>{_e(p)}</code>"
         f"{f' (study <code>{_e(where)}</code>)' if where and where != p else ''}.</p>",
         f"<p class='big'>{_e(label)} = {_f(res.value)} at {_e(_named(res.optimum, deg))}</p>",
         "<div class='cols'><div><h2>Study</h2>"]
    if st:
        b.append(_kv(_study_rows(st, problem)))
    else:
        b += [_note("The result names no study file (pass --study STUDY.toml): the study's definition, the σ maps and "
                    "the drawing need it."), _kv([("method, index", _e(f"{res.method}, {res.index}")),
                                                 ("design variables", _e(", ".join(res.optimum)))])]
    b += ["</div><div><h2>Optimum</h2>", _kv(
        [("status", _e(f"{res.status.value}: {res.message}")), (label, _f(res.value)),
         *[(k, _e(_named({k: v}, deg).split(" = ", 1)[1])) for k, v in res.optimum.items()],
         ("x̲ (worst σ_min)" if res.index == "gii" else "x̲ (worst s)", _e(_named(res.x_min, deg))),
         ("x̃ (largest σ_max)", _e(_named(res.x_max, deg) if res.x_max else "— (GII only)")),
         ("σ_min, σ_max", f"{_f(res.sigma_min)}, {_f(res.sigma_max)}"), ("design index", _f(res.design_index))])]
    if res.on_boundary:
        b.append(_note(f"The optimum lies on the edge of design axis {', '.join(res.on_boundary)}: widening its range "
                       "may improve it."))
    warm = f", warm start {_f(res.warm_start_evaluations)}" if res.warm_start_evaluations else ""
    b += ["<h2>Effort</h2>", _kv([
        ("designs N (feasible)", f"{_f(res.N)} ({_f(res.N_feasible)})"), ("poses M", _f(res.M)),
        ("evaluations", f"{_f(res.evaluations)} (design {_f(res.design_evaluations)}, workspace "
                        f"{_f(res.workspace_evaluations)}{warm})"),
        ("exhaustive N×M", _f(res.exhaustive_evaluations)),
        ("global search : culling", f"{res.ratio:,.1f} : 1" if math.isfinite(res.ratio) else "n/a"),
        ("unreachable / non-finite", f"{_f(res.unreachable)} / {_f(res.nonfinite)} pairs (treated as singular)"),
        ("wall / compile", f"{res.wall_s:.3f} s / {res.compile_s:.2f} s")]), "</div></div>",
        "<h2>Culling loops (Table 5.8)</h2>", _loops_html(res), "<h2>Figures</h2>"]
    if problem is not None:
        if log:
            log("evaluating the optimum over the workspace…")
        b.append(_figure(*_sigma_figure(problem, res, max_poses)))
    if res.loops:
        b.append(_figure(_progress_figure(res), "Designs present at the start of each loop and alive after it (log "
                         "scale), the best value ŝ after each loop and the candidate's value."))
    if problem is None:
        b.append(_note("No σ maps and no drawing: they need the study (pass --study STUDY.toml)."))
    else:
        uri, cap = _mechanism_figure(problem, res)
        b.append(_figure(uri, cap) if uri else _note(cap))
    return _page(f"isocull report: {st.name if st else p.stem}", "".join(b))


def write_report(input: str | Path, output: str | Path, **kw: Any) -> Path:
    """Write :func:`study_report` of ``input`` (keywords as there) to ``output``, whose folder must exist."""
    out = Path(output)
    if not out.parent.is_dir() or out.is_dir():
        raise StudyError("--output", str(out), "is a folder" if out.is_dir() else "its folder does not exist")
    page = study_report(input, **kw)
    out.write_text(page, encoding="utf-8")
    return out


# -- reproductions -------------------------------------------------------------------------------
def _summary(rep) -> dict[str, Any]:
    ok, bad = sum(1 for r in rep.rows if r["match"]), len(rep.unexplained)
    return json_safe({"id": rep.id, "title": rep.title, "rows": len(rep.rows), "match": ok, "unexplained": bad,
                      "explained": len(rep.rows) - ok - bad, "seconds": float(rep.seconds), "quick": bool(rep.quick)})


def _status(s: dict[str, Any]) -> str:
    if s["unexplained"]:
        return f"<span class='badge bad'>{s['unexplained']} unexplained</span>"
    return f"<span class='badge warn'>{s['explained']} explained</span>" if s["explained"] else \
        "<span class='badge ok'>all match</span>"


def _secs(s: dict[str, Any]) -> str:
    return ("—" if s.get("seconds") is None else f"{s['seconds']:.1f}") + (" (quick)" if s.get("quick") else "")


def reproduction_page(rep) -> str:
    """The page of a :class:`~isocull.reproduce.Reproduction`: thesis vs ours with the match status, numbered
    explanations, notes and its figures (:func:`isocull.viz.plots.reproduction_figures`), inline; its summary
    sits in a ``<meta name="isocull-summary">`` for the index."""
    from isocull.viz.plots import reproduction_figures

    s, rows = _summary(rep), []
    for r in rep.rows:
        k = rep.explanation_number(r)
        m = ((f"<span class='y'>yes (near-tie, {k})</span>" if k else "<span class='y'>yes</span>") if r["match"]
             else (f"<span class='x'>no (explained: {k})</span>" if k else "<span class='no'>NO</span>"))
        rows.append([_e(r["quantity"]), _f(r["thesis"]), _f(r["ours"]), _f(r["tolerance"]), m])
    rows += [[_e(r["quantity"]), "—", _f(r["ours"]), "—", _e(r["note"] or "reported")] for r in rep.reported]
    b = [f"<p><a href='index.html'>← all reproductions</a></p><h1>{_e(rep.id)}: {_e(rep.title)} {_status(s)}</h1>",
         f"<p class='sub'>{s['match']} of {s['rows']} rows match, {s['explained']} explained, {s['unexplained']} "
         f"unexplained; {_secs(s)} s.</p><h2>Thesis vs ours</h2>",
         _table(["quantity", "thesis", "ours", "tolerance", "match"], rows)]
    if rep.explanations():
        b += ["<h2>Differences and near-ties</h2><ol>", *(f"<li>{_e(x)}</li>" for x in rep.explanations()), "</ol>"]
    if rep.notes:
        b += ["<h2>Conventions and notes</h2><ul>", *(f"<li>{_e(x)}</li>" for x in rep.notes), "</ul>"]
    with tempfile.TemporaryDirectory() as tmp:
        figs = [Path(f) for f in reproduction_figures(rep, tmp)]
        b += ["<h2>Figures</h2>"] if figs else []
        b += [_figure("data:image/png;base64," + base64.b64encode(f.read_bytes()).decode("ascii"), f.stem) for f in figs]
    return _page(f"{rep.id}: {rep.title}", "".join(b), f'<meta name="isocull-summary" content="{_e(json.dumps(s))}">')


_META = re.compile(r'<meta name="isocull-summary" content="([^"]*)">')


def write_reproduction_pages(reps: Sequence, out_dir: str | Path) -> list[str]:
    """Write DIR/ID.html per reproduction and DIR/index.html (listing the pages already in DIR too).

    Returns:
        The paths written, the index last.

    Raises:
        StudyError: ``out_dir`` cannot be created (field ``--html``).
    """
    from isocull.reproduce import REPRODUCTIONS

    d = Path(out_dir)
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise StudyError("--html", str(d), f"cannot create the folder: {exc.strerror or exc}") from None
    paths, summ = [], {}
    for f in sorted(d.glob("*.html")):  # pages of earlier runs stay listed
        m = _META.search(f.read_text(encoding="utf-8", errors="replace")) if f.name != "index.html" else None
        if m:
            summ[f.stem] = json.loads(html.unescape(m.group(1)))
    for rep in reps:
        p = d / f"{rep.id}.html"
        p.write_text(reproduction_page(rep), encoding="utf-8")
        summ[rep.id], paths = _summary(rep), [*paths, str(p)]
    order = list(REPRODUCTIONS)
    rows = [[f"<a href='{_e(k)}.html'>{_e(k)}</a>", _e(s["title"]), _f(s["rows"]), _f(s["match"]), _f(s["explained"]),
             _f(s["unexplained"]), _status(s), _secs(s)]
            for k, s in sorted(summ.items(), key=lambda kv: (order.index(kv[0]) if kv[0] in order else len(order), kv[0]))]
    body = ("<h1>Reproductions: thesis vs isocull</h1><p class='sub'>Every number is computed from the models; a row "
            "matches when |ours − thesis| ≤ tolerance, and a row that does not match carries a numbered explanation.</p>"
            + _table(["id", "what", "rows", "match", "explained", "unexplained", "status", "time (s)"], rows, num=2))
    (d / "index.html").write_text(_page("isocull reproductions", body), encoding="utf-8")
    return [*paths, str(d / "index.html")]
