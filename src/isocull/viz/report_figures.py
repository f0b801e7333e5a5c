"""The figures of a study report: σ_min and σ_max of the optimum over the workspace, the culling progress,
and the optimal planar mechanism drawn by the robot itself (:meth:`~isocull.robots.base.RobotBase.lines`).

Each returns an inline PNG URI (matplotlib, :func:`isocull.viz.html.png_uri`) and, where it has one, its
caption. σ comes from the engine through :func:`isocull.engine.evaluate.evaluate_poses`.
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

from isocull.engine.evaluate import MAX_POSES, evaluate_poses  # noqa: E402
from isocull.result import Result  # noqa: E402
from isocull.viz.html import fmt as _f  # noqa: E402
from isocull.viz.html import named as _named  # noqa: E402
from isocull.viz.html import png_uri as _png  # noqa: E402

__all__ = ["drawn_robots", "mechanism_figure", "progress_figure", "sigma_figure"]


def _varying(points: np.ndarray) -> list[int]:
    return [j for j in range(points.shape[1]) if len(np.unique(points[:, j])) > 1]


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


def sigma_figure(problem, res: Result, max_poses: int = MAX_POSES) -> tuple[str, str]:
    """σ_min and σ_max of the optimum over the workspace (:func:`~isocull.engine.evaluate.evaluate_poses`), x̲ and x̃
    marked: two maps for a two-axis grid, else a line or scatter over the poses. Returns (PNG URI, caption)."""
    names, W = problem.workspace.names, problem.workspace.points
    ilo, ihi = _pose_index(problem, res.x_min), _pose_index(problem, res.x_max)
    idx, lo, hi, k = evaluate_poses(problem, res.design_index, max_poses=max_poses, keep=(ilo, ihi))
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


def progress_figure(res: Result) -> str:
    """The culling progress per loop (designs present and alive, ŝ and the candidate's value); a PNG URI."""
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


def drawn_robots() -> list[str]:
    """The registered robots that draw themselves (:meth:`~isocull.robots.base.RobotBase.lines` is not None at
    their defaults and a zero pose)."""
    from isocull.robots import get_robot, known_robots

    robots = [get_robot(n) for n in known_robots()]
    return [r.name for r in robots if _lines(r, r.defaults, dict.fromkeys(r.pose, 0.0)) is not None]


def _lines(robot, values, pose) -> list[np.ndarray] | None:
    lines = getattr(robot, "lines", None)  # a robot class that does not derive RobotBase cannot draw
    return None if lines is None else lines(values, pose)


def mechanism_figure(problem, res: Result) -> tuple[str | None, str]:
    """The optimal planar mechanism (``robot.lines``) at x̲, x̃ and mid-workspace over its workspace's end points.

    Returns:
        (PNG URI, caption), or (None, a sentence saying why there is no drawing) for a robot that cannot be drawn.
    """
    robot, names, W = problem.robot, problem.workspace.names, problem.workspace.points
    name = robot.name
    vals, _ = problem.design.decode(res.design_index)
    mid = dict(zip(names, W[len(W) // 2]))
    if _lines(robot, vals, mid) is None:
        return None, (f"No drawing of the mechanism: {name} is not a planar robot the report draws "
                      f"({', '.join(drawn_robots())}).")
    sub = W[:: max(1, len(W) // MAX_POSES)]
    if "x" in names and "y" in names:
        ends = sub[:, [names.index("x"), names.index("y")]]
    else:  # the last chain ends at the end point (five-bar)
        ends = np.array([c[-1][-1] for c in (robot.lines(vals, dict(zip(names, w))) for w in sub) if c])
    fig, ax = plt.subplots(figsize=(8.4, 5.6), dpi=110, layout="constrained")
    if len(ends):
        ax.plot(ends[:, 0], ends[:, 1], ".", color="0.6", ms=3, label="workspace (end points)")
    poses = [(res.x_min, "x̲ (worst σ_min)" if problem.is_gii else "x̲ (worst s)", "C3", 3.6),
             (res.x_max, "x̃ (largest σ_max)", "C0", 2.4), (mid, "mid-workspace pose", "k", 1.3)]
    drawn = []
    for pose, label, col, lw in poses:  # thinner on top: coinciding poses stay visible
        lines = robot.lines(vals, pose) if pose else None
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
