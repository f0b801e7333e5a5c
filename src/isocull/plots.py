"""Figures (matplotlib). Sits on top of the core: nothing in the engine imports it."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from isocull.coarse_fine import CoarseFine, TimeSimulation  # noqa: E402

__all__ = ["coarse_fine_figures"]

K_FAMILY = (1e0, 1e2, 1e3, 1e4, 1e5, 1e6, 1e8)


def _freq_figure(dev: CoarseFine, which: str, path: Path) -> None:
    f = np.logspace(-1, 3, 400)
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
    cmap = plt.get_cmap("viridis")
    for i, K in enumerate(K_FAMILY):
        Fe, Ze = dev.response("hybrid", K, f)
        y = np.abs(Fe) if which == "force" else np.abs(Ze)
        ax.loglog(f, y, color=cmap(i / (len(K_FAMILY) - 1)), label=f"K_t = {K:.0e} N/m")
    s = 2j * np.pi * f
    Zf = dev.fine.mass * s + dev.fine.damping
    Zc = dev.coarse.mass * s + dev.coarse.damping
    if which == "force":
        ax.axhline(dev.fine.force, color="k", ls="--", lw=1, label="F_f (fine stage, 9.12)")
        ax.axhline(dev.coarse.force, color="k", ls=":", lw=1, label="F_c (coarse stage, 9.13)")
        ax.set_ylabel("|F_e| (N)")
        ax.set_title("Fig 9.5: equivalent force of the hybrid device (B_t for ζ = 1)")
    else:
        ax.loglog(f, np.abs(Zf), "k--", lw=1, label="|Z_f| (9.14)")
        ax.loglog(f, np.abs(Zc + Zf), "k:", lw=1, label="|Z_c + Z_f| (9.15)")
        ax.set_ylabel("|Z_e| (N·s/m)")
        ax.set_title("Fig 9.6: equivalent impedance of the hybrid device (B_t for ζ = 1)")
    ax.set_xlabel("frequency (Hz)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _time_figure(sim: TimeSimulation, path: Path) -> None:
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), dpi=120, sharex=True)
    a1.plot(sim.t, 1e3 * sim.travel, label="flotor travel x_f − x_c")
    a1.axhline(1e3 * sim.travel_limit, color="r", ls="--", lw=1, label="±4.5 mm travel limit")
    a1.axhline(-1e3 * sim.travel_limit, color="r", ls="--", lw=1)
    a1.set_ylabel("travel (mm)")
    a1.legend(fontsize=8, loc="upper left")
    a1.grid(alpha=0.3)
    a2.plot(sim.t, sim.hand, "k", label="hand force")
    a2.plot(sim.t, -sim.f_fine, label="fine actuator (maglev) reaction")
    a2.plot(sim.t, sim.f_coupling, label="coupling force (coarse stage share)")
    a2.set_ylabel("force (N)")
    a2.set_xlabel("time (s)")
    a2.legend(fontsize=8, loc="upper left")
    a2.grid(alpha=0.3)
    a1.set_title("Hybrid device with a stiffening foam coupling: small push, then large push")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def coarse_fine_figures(dev: CoarseFine, sim: TimeSimulation, out_dir: str | Path) -> list[str]:
    """Write fig-9.5.png, fig-9.6.png and coarse-fine-time.png into ``out_dir``."""
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    paths = [d / "fig-9.5.png", d / "fig-9.6.png", d / "coarse-fine-time.png"]
    _freq_figure(dev, "force", paths[0])
    _freq_figure(dev, "impedance", paths[1])
    _time_figure(sim, paths[2])
    return [str(p) for p in paths]
