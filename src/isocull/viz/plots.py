"""Figures (matplotlib). Sits on top of the core: nothing in the engine imports it."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from isocull.coarse_fine import CoarseFine, TimeSimulation  # noqa: E402

__all__ = ["coarse_fine_figures", "reproduction_figures"]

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


# -- reproduction figures ---------------------------------------------------------
def _fig_3_4(rep, d: Path) -> list[Path]:
    x, JT, smin, smax = rep.data["x"], rep.data["JT"], rep.data["smin"], rep.data["smax"]
    t = np.linspace(0, 2 * np.pi, 200)
    u = np.stack([np.cos(t), np.sin(t)])
    fig, ax = plt.subplots(figsize=(6, 6), dpi=120)
    cmap = plt.get_cmap("coolwarm")
    for k in range(0, len(x), 100):
        e = JT[k] @ u
        ax.plot(e[0], e[1], color=cmap(k / (len(x) - 1)), lw=1, label=f"x = {x[k]:g}" if k % 500 == 0 else None)
    for r, ls, name in ((smin.min(), "--", "largest inscribed circle (min σ_min)"), (smax.max(), ":", "smallest enclosing circle (max σ_max)")):
        ax.plot(r * np.cos(t), r * np.sin(t), "k" + ls, lw=1.2, label=name)
    ax.set_aspect("equal")
    ax.set_xlabel("τ₁ per unit force")
    ax.set_ylabel("τ₂ per unit force")
    ax.set_title(f"Fig 3.4: torque ellipses of Jᵀ, l1=5, l2=4, y=2, x ∈ [−5, 5]\nGII = {smin.min() / smax.max():.3f}")
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(alpha=0.3)
    p = d / "fig-3.4.png"
    fig.tight_layout()
    fig.savefig(p)
    plt.close(fig)
    return [p]


def _fig_5_2_to_5_5(rep, d: Path) -> list[Path]:
    D = rep.data
    l1, x, S, worst = D["l1"], D["x"], D["s"], D["worst"]
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
    cs = ax.contourf(x, l1, S, levels=20, cmap="viridis")
    fig.colorbar(cs, ax=ax, label="s = σ_min/σ_max")
    ax.set_xlabel("x")
    ax.set_ylabel("l1")
    ax.set_title("Fig 5.2: dexterity s(l1, x) of the elbow, l2 from (5.23), y = 2, K = 0.4")
    p1 = d / "fig-5.2.png"
    fig.tight_layout()
    fig.savefig(p1)
    plt.close(fig)
    snaps = D["snapshots"]
    fig, axes = plt.subplots(len(snaps), 1, figsize=(7, 2.4 * len(snaps)), dpi=120, sharex=True)
    axes = np.atleast_1d(axes)
    for i, (ax, (ub, alive)) in enumerate(zip(axes, snaps)):
        ax.plot(l1, worst, "k", lw=1.5, label="min_x s(l1, x) (exhaustive)")
        bound = np.where(np.isfinite(ub), ub, np.nan)  # searched candidates keep no bound
        ax.plot(l1, bound, "C1--", lw=1.2, label=f"upper bound Σ_{i + 1}(l1)")
        dead = alive == 0
        ax.fill_between(l1, 0, 1, where=dead, color="0.85", step="mid", label="culled")
        ax.axvline(D["candidates"][i], color="C3", lw=1, label=f"candidate p_{i} = {D['candidates'][i]:g}")
        ax.set_ylim(0, 0.8)
        ax.set_ylabel("s")
        ax.legend(fontsize=7, loc="upper right")
        ax.set_title(f"Fig 5.{3 + i}: after culling loop {i}", fontsize=9)
    axes[-1].set_xlabel("l1")
    p2 = d / "fig-5.3-5.5.png"
    fig.tight_layout()
    fig.savefig(p2)
    plt.close(fig)
    return [p1, p2]


def _draw_parallel(ax, o: dict, title: str, Q=None) -> None:
    l4 = 20.0
    th0 = np.radians(o["theta0"])
    B, P = [], []
    for i in range(3):
        phi = np.pi / 2 + i * 2 * np.pi / 3
        B.append(l4 * np.array([np.cos(phi), np.sin(phi)]))
        P.append(o[f"l{i + 1}"] * np.array([np.cos(phi + th0), np.sin(phi + th0)]))
    B, P = np.array(B), np.array(P)
    ax.fill(*B.T, color="0.92", zorder=0)
    ax.fill(*P.T, color="C0", alpha=0.5)
    for i in range(3):
        w = 1.0 + 3.0 * (Q[i] if Q is not None else 1.0)
        ax.plot([B[i, 0], P[i, 0]], [B[i, 1], P[i, 1]], "k-", lw=w)
        ax.text(*(0.5 * (B[i] + P[i])), f"{i + 1}", fontsize=8, color="C3")
    ax.add_patch(plt.Rectangle((-5, -5), 10, 10, fill=False, ls=":", color="C2"))
    ax.set_aspect("equal")
    ax.set_xlim(-22, 22)
    ax.set_ylim(-13, 22)
    ax.set_title(title, fontsize=8)
    ax.axis("off")


def _fig_4_3_4_4(rep, d: Path) -> list[Path]:
    f = rep.data["fig43"]
    CL = np.array(f["CL"])
    opt = f["opt"]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), dpi=120, sharex=True)
    for k, m in (("l1", "o-"), ("l2", "s-"), ("l3", "^-")):
        a1.loglog(CL, [o[k] for o in opt], m, label=k)
    a1.loglog(CL, CL / 1.27, "k:", label="CL / 1.27 (thesis)")
    a1.set_ylabel("platform radius (cm)")
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3, which="both")
    a1.set_title("Fig 4.3: optimum planar parallel robot vs τ̃_k / f̃_ij (θ0 = 90° throughout)")
    a2.semilogx(CL, f["gii"], "ko-")
    a2.axvline(0.7, color="C3", ls="--", lw=1, label="thesis natural length 0.7 cm")
    a2.set_ylabel("GII")
    a2.set_xlabel("τ̃_k / f̃_ij = CL (cm)")
    a2.legend(fontsize=8)
    a2.grid(alpha=0.3, which="both")
    p1 = d / "fig-4.3.png"
    fig.tight_layout()
    fig.savefig(p1)
    plt.close(fig)
    designs = rep.data["designs"]
    fig, axes = plt.subplots(1, len(designs), figsize=(3.3 * len(designs), 3.4), dpi=120)
    for ax, (name, o) in zip(np.atleast_1d(axes), designs.items()):
        _draw_parallel(ax, o, f"Fig 4.4: {name}\nl = ({o['l1']:g}, {o['l2']:g}, {o['l3']:g}), θ0 = {o['theta0']:g}°")
    p2 = d / "fig-4.4.png"
    fig.tight_layout()
    fig.savefig(p2)
    plt.close(fig)
    return [p1, p2]


def _fig_4_6_4_7(rep, d: Path) -> list[Path]:
    f46, f47, opt = rep.data["fig46"], rep.data["fig47"], rep.data["fig47_opt"]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), dpi=120, sharex=True)
    a1.semilogx(list(f46), list(f46.values()), "o-", label="Fig 4.6: homogeneous actuators")
    a1.semilogx(list(f47), list(f47.values()), "s-", label="Fig 4.7: actuator ratios free")
    a1.set_ylabel("GII")
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3, which="both")
    a1.set_title("Figs 4.6, 4.7: planar RRR, links ≤ 10 cm")
    a2.loglog(list(opt), [o["Q1"] for o in opt.values()], "o-", label="τ̃1/τ̃3")
    a2.loglog(list(opt), [o["Q2"] for o in opt.values()], "s-", label="τ̃2/τ̃3")
    a2.set_ylabel("optimal actuator ratio")
    a2.set_xlabel("τ̃_k / f̃_ij (cm)")
    a2.legend(fontsize=8)
    a2.grid(alpha=0.3, which="both")
    p1 = d / "fig-4.6-4.7.png"
    fig.tight_layout()
    fig.savefig(p1)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(3.6, 3.6), dpi=120)
    o = rep.data["parallel"]
    _draw_parallel(ax, o, f"Fig 4.4d: actuators sized (leg width ∝ f_i/f_1)\nl = ({o['l1']:g}, {o['l2']:g}, {o['l3']:g}), θ0 = {o['theta0']:g}°",
                   Q=[1.0, o["Q2"], o["Q3"]])
    p2 = d / "fig-4.4d.png"
    fig.tight_layout()
    fig.savefig(p2)
    plt.close(fig)
    return [p1, p2]


def _fig_5_7(rep, d: Path) -> list[Path]:
    c = rep.data["curves"]
    r = np.array(c["r"])
    B = c["best"]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), dpi=120, sharex=True)
    a1.plot(r, [b["gii"] for b in B], "-", color="0.6", lw=1)
    for name, col in (("elbow-out", "C0"), ("elbow-in", "C1"), ("M", "C2")):
        m = [b["posture"] == name for b in B]
        a1.plot(r[m], [b["gii"] for b, k in zip(B, m) if k], "o", ms=3, color=col, label=name)
    a1.set_ylabel("kinematic GII")
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    a1.set_title("Fig 5.7: five-bar optimum vs workspace distance r (Table 5.2 space, θ3, θ5 ∈ [0, π])", fontsize=9)
    for k, m in (("l1", "o-"), ("l2", "s-"), ("l3", "^-")):
        a2.plot(r, [b[k] for b in B], m, ms=2, lw=1, label={"l1": "l1", "l2": "l2,5", "l3": "l3,4"}[k])
    a2.set_ylabel("optimum link lengths (cm)")
    a2.set_xlabel("r (cm)")
    a2.legend(fontsize=8)
    a2.grid(alpha=0.3)
    p = d / "fig-5.7.png"
    fig.tight_layout()
    fig.savefig(p)
    plt.close(fig)
    return [p]


def _draw_five_bar(ax, o: dict, title: str) -> None:
    """The five-bar (l2 = l5, l3 = l4) in the middle pose of its w × w workspace at (0, r)."""
    l1, a, c, r = o["l1"], o["l2"], o["l3"], o["r"]
    lft, rgt = o.get("left", 1.0), o.get("right", -1.0)
    ax.add_patch(plt.Rectangle((-5, r - 5), 10, 10, fill=False, ls=":", color="C2"))
    for px, py in ((0.0, r), (-5.0, r - 5.0), (5.0, r + 5.0)):
        pts = []
        for bx, s in ((-l1, lft), (l1, rgt)):
            dx, dy = px - bx, py
            d = float(np.hypot(dx, dy))
            phi = np.arctan2(dy, dx) + s * np.arccos(np.clip((a * a - c * c + d * d) / (2 * a * d), -1, 1))
            pts.append([(bx, 0.0), (bx + a * np.cos(phi), a * np.sin(phi)), (px, py)])
        alpha = 1.0 if (px, py) == (0.0, r) else 0.25
        for arm in pts:
            xs, ys = zip(*arm)
            ax.plot(xs, ys, "o-", color="k", lw=2, ms=3, alpha=alpha)
    ax.plot([-l1, l1], [0, 0], "s", color="C3", ms=7)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=8)
    ax.grid(alpha=0.3)


def _table_5_3(rep, d: Path) -> list[Path]:
    a = rep.data["A"]
    t = rep.data["t"]
    curve = rep.data["curve"]
    fig, (a0, a1, a2) = plt.subplots(1, 3, figsize=(11, 3.8), dpi=120, gridspec_kw={"width_ratios": [1.6, 1, 1]})
    r = np.array(curve["r"])
    a0.plot(r, rep.data["a_values"], "-", lw=1)
    a0.axvline(a.optimum["r"], color="C3", ls=":", lw=1)
    a0.set_xlabel("r (cm)")
    a0.set_ylabel("inertia index (5.27) of the Fig 5.7 optimum")
    a0.set_title(f"space A: optimum r = {a.optimum['r']:g}, index {a.value:.3f} (t = {t:.2e} cm)", fontsize=8)
    a0.grid(alpha=0.3)
    _draw_five_bar(a1, a.optimum, f"A: l1 = {a.optimum['l1']:g}, l2,5 = {a.optimum['l2']:g}, l3,4 = {a.optimum['l3']:g}, "
                   f"r = {a.optimum['r']:g}")
    b = rep.data["B"].optimum
    _draw_five_bar(a2, b, f"B (ours): l1 = {b['l1']:g}, l2,5 = {b['l2']:g}, l3,4 = {b['l3']:g}, r = {b['r']:g}")
    p = d / "table-5.3.png"
    fig.tight_layout()
    fig.savefig(p)
    plt.close(fig)
    return [p]


def _fig_5_8(rep, d: Path) -> list[Path]:
    m = rep.data["maps"]
    X, Y = np.meshgrid(m["u"], m["v"])
    fig = plt.figure(figsize=(10, 4.4), dpi=120)
    for k, (key, name, unit) in enumerate((("jacobian", "Jacobian J (A.52)", "rad/cm"), ("mass", "mass matrix D (A.58)", "g, fitted t"))):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        S = m[key]
        ax.plot_surface(X, Y, S[0], color="C0", alpha=0.8, linewidth=0, shade=True)
        ax.plot_surface(X, Y, S[1], color="C3", alpha=0.5, linewidth=0, shade=True)
        ax.set_xlabel("x (cm)", fontsize=8)
        ax.set_ylabel("y (cm)", fontsize=8)
        ax.set_zlabel(f"σ ({unit})", fontsize=8)
        ax.set_title(f"{name}: σ_min (blue) and σ_max (red)", fontsize=9)
        ax.tick_params(labelsize=7)
    fig.suptitle("Fig 5.8: solution A (l1 = 1.6, l2,5 = 7.6, l3,4 = 9.8, r = 10.4), elbow-out", fontsize=9)
    p = d / "fig-5.8.png"
    fig.tight_layout()
    fig.savefig(p)
    plt.close(fig)
    return [p]


def _figures_devices() -> dict:
    from isocull.viz.devices import FIGURES

    return FIGURES


def _figures_pen() -> dict:
    from isocull.viz.pen import FIGURES

    return FIGURES


_FIGURES = {"fig-3.3": _fig_3_4, "fig-5.2": _fig_5_2_to_5_5, "sec-4.3": _fig_4_3_4_4, "sec-4.4": _fig_4_6_4_7, "fig-5.7": _fig_5_7,
            "table-5.3": _table_5_3, "fig-5.8": _fig_5_8, **_figures_devices(), **_figures_pen()}


def reproduction_figures(rep, out_dir: str | Path) -> list[str]:
    """Write the figures of reproduction ``rep`` (if it has any) into ``out_dir``."""
    if rep.id not in _FIGURES:
        return []
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    return [str(p) for p in _FIGURES[rep.id](rep, d)]
