"""Figures of the chapter 7 reproductions (devices); matplotlib is imported here only."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

_LABELS = {"stewart": "Stewart platform", "inoue": "Inoue platform", "twin-pantograph": "Twin-Pantograph"}


def _surface_points(m: np.ndarray) -> np.ndarray:
    """Mask of the workspace points with a 6-neighbour outside it (its boundary shell)."""
    p = np.pad(m, 1)
    inner = p[1:-1, 1:-1, 1:-1]
    full = inner.copy()
    for ax in range(3):
        for s in (-1, 1):
            full &= np.roll(p, s, axis=ax)[1:-1, 1:-1, 1:-1]
    return inner & ~full


def _workspace_figure(rep, path: Path) -> Path:
    W = rep.data["workspaces"]
    step = rep.data["step"]
    vols = rep.data["volumes"]
    n = len(W)
    fig = plt.figure(figsize=(4.4 * n, 8.0), dpi=110)
    lim = max(float(np.abs(xs[m.any(axis=(1, 2))]).max()) if m.any() else 1.0 for xs, _, m in W.values()) + step
    ztop = max(float(zs[m.any(axis=(0, 1))].max()) if m.any() else 1.0 for _, zs, m in W.values()) + step
    for k, (dev, (xs, zs, m)) in enumerate(W.items()):
        ax = fig.add_subplot(2, n, k + 1, projection="3d")
        s = _surface_points(m)
        X, Y, Z = np.meshgrid(xs, xs, zs, indexing="ij")
        xs_, ys_, zs_ = X[s], Y[s], Z[s]
        if xs_.size > 12000:  # thin the shell for the scatter
            keep = np.random.default_rng(0).choice(xs_.size, 12000, replace=False)
            xs_, ys_, zs_ = xs_[keep], ys_[keep], zs_[keep]
        if xs_.size:
            ax.scatter(xs_, ys_, zs_, c=zs_, cmap="viridis", s=max(3.0, 5.0 * step ** 2), alpha=0.6, linewidths=0, vmin=0, vmax=ztop)
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_zlim(0, ztop)
        ax.set_box_aspect((2 * lim, 2 * lim, ztop))
        ax.set_xlabel("i (cm)", fontsize=7)
        ax.set_ylabel("j (cm)", fontsize=7)
        ax.set_zlabel("k (cm)", fontsize=7)
        ax.tick_params(labelsize=6)
        ax.view_init(elev=22, azim=-60)
        ax.set_title(f"({chr(97 + k)}) {_LABELS[dev]}: {vols[dev]:.0f} cm³", fontsize=9)
        # the section through the plane j = 0 (i–k), which shows a void
        a2 = fig.add_subplot(2, n, n + k + 1)
        iy = int(np.argmin(np.abs(xs)))
        a2.imshow(m[:, iy, :].T, origin="lower", extent=(xs[0] - step / 2, xs[-1] + step / 2, 0, zs[-1] + step / 2),
                  cmap="Greens", vmin=0, vmax=1.4, aspect="equal", interpolation="nearest")
        a2.set_xlim(-lim, lim)
        a2.set_ylim(0, ztop)
        a2.set_xlabel("i (cm)", fontsize=8)
        a2.set_ylabel("k (cm)", fontsize=8)
        a2.tick_params(labelsize=7)
        a2.grid(alpha=0.3)
        a2.set_title(f"section j = 0: {_LABELS[dev]}", fontsize=8)
    fig.suptitle(rep.data["title"] + f" (grid {step:g} cm; top: boundary points, bottom: the i–k section)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _fig_7_4(rep, d: Path) -> list[Path]:
    return [_workspace_figure(rep, d / "fig-7.4.png")]


def _fig_7_5(rep, d: Path) -> list[Path]:
    return [_workspace_figure(rep, d / "fig-7.5.png")]


#: reproduction id → function(rep, out_dir: Path) -> list[Path]
FIGURES: dict[str, Callable[..., list[Path]]] = {"fig-7.4": _fig_7_4, "fig-7.5": _fig_7_5}
