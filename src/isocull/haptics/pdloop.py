"""The sampled PD loop on a mass behind Table 8.1's maximum stiffness and damping rows (§8.3).

:func:`pd_limits` gives the stability limits K_max/m and B_max/m of a 1 kHz PD loop with a
filtered finite-difference velocity; :func:`pd_readings` fits its one free parameter (the
filter's cutoff) to Table 8.1's ratios :data:`K_RATIO`, :data:`B_RATIO`. Used by
:mod:`isocull.haptics.datasheet`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize_scalar

__all__ = ["B_RATIO", "K_RATIO", "pd_limits", "pd_readings"]


def _pd_polys(period: float, order: int, cutoff_hz: float, delay: int) -> tuple[NDArray[np.float64], ...]:
    """Closed-loop characteristic polynomial of a sampled PD loop on a unit mass (§8.3).

    Plant: mass m under a zero-order-hold force, x(z) = T²(z + 1)/(2m (z − 1)²) u(z). Velocity:
    the finite difference (1 − z⁻¹)/T through ``order`` stages α z/(z − 1 + α),
    α = 1 − exp(−2π f_c T). Force u = −z⁻ᵈ (K x + B v̂). With κ = K T²/m and b = B T/m the loop
    is A + κ Kp + b Bp = 0. For K = 0 a free mass keeps a marginal pole at z = 1 (its position);
    the velocity loop without it is A1 + b B1 = 0. Returns (A, Kp, Bp, A1, B1), padded to A's length.
    """
    a = 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * period)
    num, den = np.array([1.0]), np.array([1.0])
    for _ in range(order):
        num, den = np.polymul(num, [a, 0.0]), np.polymul(den, [1.0, a - 1.0])
    A1 = 2.0 * np.polymul(np.polymul([1.0, -1.0], den), np.r_[1.0, np.zeros(delay + 1)])
    ps = (np.polymul(A1, [1.0, -1.0]), np.polymul(np.polymul([1.0, 1.0], den), [1.0, 0.0]),
          np.polymul(np.polymul([1.0, 1.0], num), [1.0, -1.0]))
    pad = lambda p, n: np.r_[np.zeros(n - len(p)), p]  # noqa: E731
    return (*(pad(p, len(ps[0])) for p in ps), A1, pad(np.polymul([1.0, 1.0], num), len(A1)))


def _radius(P: NDArray[np.float64]) -> NDArray[np.float64]:
    """Spectral radius of each row polynomial of P (n, d + 1) (companion-matrix eigenvalues)."""
    n, d = P.shape[0], P.shape[1] - 1
    C = np.zeros((n, d, d))
    C[:, 0, :] = -P[:, 1:] / P[:, :1]
    C[:, np.arange(1, d), np.arange(d - 1)] = 1.0
    return np.abs(np.linalg.eigvals(C)).max(axis=1)


def _edges(base: NDArray[np.float64], step: NDArray[np.float64], n: int = 44) -> NDArray[np.float64]:
    """Per row, the largest s with base[i] + s step stable (stable set [0, s)), by doubling and bisection."""
    lo, hi = np.zeros(base.shape[0]), np.full(base.shape[0], 1e-3)
    for _ in range(60):  # doubling until every row is unstable
        ok = _radius(base + hi[:, None] * step) < 1.0
        if not ok.any():
            break
        lo, hi = np.where(ok, hi, lo), np.where(ok, 2.0 * hi, hi)
    for _ in range(n):
        m = 0.5 * (lo + hi)
        ok = _radius(base + m[:, None] * step) < 1.0
        lo, hi = np.where(ok, m, lo), np.where(ok, hi, m)
    return lo


def pd_limits(period: float = 1e-3, order: int = 2, cutoff_hz: float = 19.4, delay: int = 0) -> tuple[float, float]:
    """(K_max/m in s⁻², B_max/m in s⁻¹) of the sampled PD loop of :func:`_pd_polys` (§8.3).

    B_max: the damping's stability limit on the velocity loop (K = 0). K_max: the tuned PD, the
    largest stable K over the dampings 0 < B < B_max (two 64-point grids). Both scale with the
    mass, so Table 8.1's rows are these ratios times the effective mass.
    """
    A, Kp, Bp, A1, B1 = _pd_polys(period, order, cutoff_hz, delay)
    b_max = float(_edges(A1[None], B1[None])[0])
    lo, hi = 0.0, b_max
    for _ in range(2):
        bs = np.linspace(lo, hi, 66)[1:-1]
        ks = _edges(A[None] + bs[:, None] * Bp, np.broadcast_to(Kp, (bs.size, Kp.size)))
        i, w = int(np.argmax(ks)), bs[1] - bs[0]
        lo, hi = max(bs[i] - w, 1e-12), min(bs[i] + w, b_max)
    return float(ks[i]) / period ** 2, b_max / period


#: Table 8.1's maximum stiffness and damping over the effective mass (x, z, rot x, rot z; all five)
K_RATIO, B_RATIO = 8450.0, 232.0


def pd_readings(period: float = 1e-3) -> list[dict[str, Any]]:
    """The readings of the stiffness/damping model tried against Table 8.1 (K ≈ 8450·m, B ≈ 232·m).

    For 1 or 2 first-order filter stages and 0 or 1 sample of delay the cutoff is fitted
    (bounded Brent search on log f_c over 1–400 Hz) to the rms log error of both ratios. The last
    entry is Colgate & Schenkel's passivity bound b > KT/2 + |B|, which needs a physical damping
    b: the b/m it would take to give K = 8450·m with B = 0.
    """
    out: list[dict[str, Any]] = []
    for order, delay in ((1, 0), (1, 1), (2, 0), (2, 1)):
        def err(lf: float) -> float:
            k, b = pd_limits(period, order, math.exp(lf), delay)
            return math.log(k / K_RATIO) ** 2 + math.log(b / B_RATIO) ** 2
        fit = minimize_scalar(err, bounds=(0.0, math.log(min(400.0, 0.45 / period))), method="bounded",
                              options={"xatol": 2e-4})
        fc = math.exp(fit.x)
        k, b = pd_limits(period, order, fc, delay)
        out.append({"filter_order": order, "delay": delay, "cutoff_hz": fc, "K/m": k, "B/m": b,
                    "rms_log_error": math.sqrt(err(math.log(fc)) / 2)})
    out.append({"bound": "passivity b > KT/2 + |B|, B = 0", "b/m": K_RATIO * period / 2})
    return out
