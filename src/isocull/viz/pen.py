"""Figures of the chapter 7 reproductions (pen); matplotlib is imported here only."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def _fig_7_6(rep, d: Path) -> list[Path]:
    """Fig 7.6: force and velocity GII vs workspace distance (thesis and ours), and the two waist ratios."""
    x = rep.data
    dist = x["distances"]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6.5), dpi=120, sharex=True, gridspec_kw={"height_ratios": [3, 2]})
    a1.plot(dist, x["force"], "o-", color="C0", label="force GII, ours (Table 7.7 culls)")
    a1.plot(dist, x["thesis_force"], "s", mfc="none", color="C0", ms=8, label="force GII, thesis (Table 7.7)")
    a1.plot(dist, x["velocity"], "o-", color="C3", label="velocity GII, ours (Table 7.8 culls)")
    a1.plot(dist, x["thesis_velocity"], "s", mfc="none", color="C3", ms=8, label="velocity GII, thesis (Table 7.8)")
    a1.set_ylabel("GII")
    a1.grid(alpha=0.3)
    a1.legend(fontsize=8, loc="lower right")
    a1.set_title("Fig 7.6: 5-DOF Twin-Pantograph, GII vs workspace distance" + (" (quick: coarse workspace)" if x.get("quick") else ""),
                 fontsize=9)
    a2.plot(dist, x["Q1"], "o-", color="C0", label="torque ratio Q1, ours")
    a2.plot(dist, x["thesis_Q1"], "s", mfc="none", color="C0", ms=8, label="Q1, thesis")
    a2.plot(dist, x["R"], "o-", color="C3", label="resolution ratio R_w/R_s, ours")
    a2.plot(dist, x["thesis_R"], "s", mfc="none", color="C3", ms=8, label="R_w/R_s, thesis")
    a2.axhline(1.6, color="k", ls=":", lw=1)
    a2.annotate("15 cm: GII nearly flat in R\n(ties 1.2–1.66; lowest shown)", (dist[0], x["R"][0]), xytext=(16.5, 1.08),
                fontsize=7, arrowprops={"arrowstyle": "->", "lw": 0.7})
    a2.set_ylabel("waist : shoulder ratio")
    a2.set_xlabel("workspace distance along k (cm)")
    a2.set_ylim(1.0, 2.0)
    a2.grid(alpha=0.3)
    a2.legend(fontsize=7, ncol=2, loc="lower right")
    p = d / "fig-7.6.png"
    fig.tight_layout()
    fig.savefig(p)
    plt.close(fig)
    return [p]


#: reproduction id → function(rep, out_dir: Path) -> list[Path]
FIGURES: dict[str, Callable[..., list[Path]]] = {"fig-7.6": _fig_7_6}
