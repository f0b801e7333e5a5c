"""Dual-stage coarse-fine haptic interface with a flexible coupling (thesis chapter 9).

Impedances (9.3)–(9.5): Z_c = M_c s + B_c, Z_f = M_f s + B_f, Z_t = B_t + K_t/s.

* Parallel device (Figs 9.1, 9.2): F_e = Z_t F_c/(Z_c + Z_t) + F_f (9.1),
  Z_e = Z_t Z_c/(Z_c + Z_t) + Z_f (9.2), with the limits (9.6)–(9.9).
* Hybrid series/parallel device (Figs 9.3, 9.4): F_e = ((Z_t + B_f) F_c + Z_c F_f)/(Z_c + Z_t + B_f)
  (9.10), Z_e = (Z_t + B_f) Z_c/(Z_c + Z_t + B_f) + Z_f (9.11), with the limits (9.12)–(9.15),
  which assume B_f ≪ |Z_c|.
* Coupling damping for a critically damped fine stage (9.16): B_t = 2ζ√(K_t M_f), ζ = 1.

Forces are amplitudes of in-phase actuator commands, so F_e(s) is a transfer function
weighting F_c and F_f; |F_e(jω)| is what Fig 9.5 plots, |Z_e(jω)| Fig 9.6.

Parameters: Table 9.1 gives the maglev's flotor mass (0.65 kg) and continuous force
(18 N); it gives no damping, so B_f = 0.1 N·s/m is our assumption (a nearly frictionless
flotor; see docs/coarse-fine.md). The coarse stage is F_c = 10 F_f, M_c = 50 M_f,
B_c = 1000 B_f (§9.3). Units: N, kg, N·s/m, N/m, m, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from isocull.errors import StudyError

__all__ = [
    "CoarseFine",
    "Foam",
    "Stage",
    "TimeSimulation",
    "coupling_damping",
    "limit_checks",
    "monotonicity",
    "simulate_hybrid",
]


@dataclass(frozen=True)
class Stage:
    """One stage: maximum force F (N), moving mass M (kg), damping B (N·s/m)."""

    force: float
    mass: float
    damping: float
    name: str = "stage"

    def __post_init__(self) -> None:
        for f in ("force", "mass", "damping"):
            v = getattr(self, f)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise StudyError(f"{self.name}.{f}", v, "must be a finite number")
        if self.force <= 0:
            raise StudyError(f"{self.name}.force", self.force, "must be > 0")
        if self.mass < 0:
            raise StudyError(f"{self.name}.mass", self.mass, "a mass cannot be negative")
        if self.damping < 0:
            raise StudyError(f"{self.name}.damping", self.damping, "damping cannot be negative")

    def impedance(self) -> control.TransferFunction:
        """Z = M s + B, (9.3)/(9.4) (an improper transfer function: a mechanical impedance)."""
        return control.tf([self.mass, self.damping], [1.0])


def coupling_damping(K_t: float, M_f: float, zeta: float = 1.0) -> float:
    """B_t = 2ζ√(K_t M_f): the coupling carrying the fine-stage mass has damping ratio ζ (9.16)."""
    if not (math.isfinite(K_t) and K_t >= 0):
        raise StudyError("K_t", K_t, "coupling stiffness must be finite and ≥ 0")
    if not (math.isfinite(zeta) and zeta >= 0):
        raise StudyError("zeta", zeta, "damping ratio must be finite and ≥ 0")
    if M_f <= 0:
        raise StudyError("fine.mass", M_f, "critical damping of the coupling (9.16) needs a fine-stage mass > 0")
    return 2.0 * zeta * math.sqrt(K_t * M_f)


@dataclass(frozen=True)
class CoarseFine:
    """A coarse and a fine stage joined by a coupling Z_t = B_t + K_t/s."""

    fine: Stage
    coarse: Stage

    @classmethod
    def maglev(cls, B_f: float = 0.1, force_ratio: float = 10.0, mass_ratio: float = 50.0,
               damping_ratio: float = 1000.0) -> "CoarseFine":
        """Table 9.1 maglev fine stage (18 N continuous, 0.65 kg) with F_c = 10 F_f, M_c = 50 M_f, B_c = 1000 B_f."""
        fine = Stage(18.0, 0.65, B_f, "fine")
        return cls(fine, Stage(force_ratio * fine.force, mass_ratio * fine.mass, damping_ratio * fine.damping, "coarse"))

    def coupling(self, K_t: float, B_t: float | None = None) -> control.TransferFunction:
        """Z_t = B_t + K_t/s (9.5); B_t defaults to critical damping of the fine stage (9.16)."""
        if B_t is None:
            B_t = coupling_damping(K_t, self.fine.mass)
        elif not (math.isfinite(B_t) and B_t >= 0):
            raise StudyError("B_t", B_t, "coupling damping must be finite and ≥ 0")
        return control.tf([B_t, K_t], [1.0, 0.0])

    def parallel(self, K_t: float, B_t: float | None = None) -> tuple[control.TransferFunction, control.TransferFunction]:
        """(F_e, Z_e) of the parallel device, (9.1) and (9.2)."""
        Zc, Zf, Zt = self.coarse.impedance(), self.fine.impedance(), self.coupling(K_t, B_t)
        Fe = Zt * self.coarse.force / (Zc + Zt) + self.fine.force
        Ze = Zt * Zc / (Zc + Zt) + Zf
        return Fe, Ze

    def hybrid(self, K_t: float, B_t: float | None = None) -> tuple[control.TransferFunction, control.TransferFunction]:
        """(F_e, Z_e) of the hybrid series/parallel device, (9.10) and (9.11)."""
        Zc, Zf, Zt = self.coarse.impedance(), self.fine.impedance(), self.coupling(K_t, B_t)
        Bf = self.fine.damping
        den = Zc + Zt + Bf
        Fe = ((Zt + Bf) * self.coarse.force + Zc * self.fine.force) / den
        Ze = (Zt + Bf) * Zc / den + Zf
        return Fe, Ze

    def response(self, device: str, K_t: float, freqs_hz: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
        """Complex F_e(jω), Z_e(jω) at ``freqs_hz`` for ``device`` = parallel | hybrid."""
        if device not in ("parallel", "hybrid"):
            raise StudyError("device", device, "expected 'parallel' or 'hybrid'")
        Fe, Ze = (self.parallel if device == "parallel" else self.hybrid)(K_t)
        s = 2j * np.pi * np.asarray(freqs_hz, dtype=float)
        return np.asarray(Fe(s)).ravel(), np.asarray(Ze(s)).ravel()


def _rel(a: NDArray, b: NDArray) -> float:
    return float(np.max(np.abs(a - b) / np.abs(b)))


def limit_checks(dev: CoarseFine, freqs_hz: NDArray[np.float64] | None = None, K_small: float = 1e-16,
                 K_large: float = 1e18) -> list[dict]:
    """Check (9.6)–(9.9) and (9.12)–(9.15) numerically at K_t = K_small (Z_t → 0) and K_large (Z_t → ∞).

    Over 1 Hz–1 kHz, |Z_t| is then ≤ 1e-9·|Z_c| or ≥ 1e9·|Z_c| (B_t = 2√(K_t M_f) grows
    only as √K_t, so "Z_t → ∞" needs a very large K_t). Exact limits must hold to 1e-6
    (relative, over the band); the hybrid's Z_t → 0 limits
    (9.12), (9.14) rest on B_f ≪ |Z_c| (and, for 9.14, B_f ≪ |Z_f|), so their tolerance is
    twice that first-order error bound, reported as ``tolerance``.
    """
    f = np.logspace(0, 3, 61) if freqs_hz is None else np.asarray(freqs_hz, dtype=float)
    s = 2j * np.pi * f
    Zc = dev.coarse.mass * s + dev.coarse.damping
    Zf = dev.fine.mass * s + dev.fine.damping
    Fc, Ff, Bf = dev.coarse.force, dev.fine.force, dev.fine.damping
    out = []
    for device, cases in (
        ("parallel", [("9.6", "F_e", K_small, Ff + 0 * s), ("9.7", "F_e", K_large, Fc + Ff + 0 * s),
                      ("9.8", "Z_e", K_small, Zf), ("9.9", "Z_e", K_large, Zc + Zf)]),
        ("hybrid", [("9.12", "F_e", K_small, Ff + 0 * s), ("9.13", "F_e", K_large, Fc + 0 * s),
                    ("9.14", "Z_e", K_small, Zf), ("9.15", "Z_e", K_large, Zc + Zf)]),
    ):
        for eq, q, K, ref in cases:
            Fe, Ze = dev.response(device, K, f)
            err = _rel(Fe if q == "F_e" else Ze, ref)
            tol = 1e-6
            if eq == "9.12":
                tol = 2.0 * float(np.max(Bf * abs(Fc - Ff) / (np.abs(Zc) * Ff))) + 1e-6
            elif eq == "9.14":
                tol = 2.0 * float(np.max(Bf / np.abs(Zf))) + 1e-6
            out.append({"equation": eq, "device": device, "quantity": q,
                        "limit": "Z_t -> 0" if K == K_small else "Z_t -> inf", "K_t": K,
                        "max_rel_error": err, "tolerance": tol, "holds": bool(err <= tol)})
    return out


def monotonicity(dev: CoarseFine, device: str = "hybrid", K_values: NDArray | None = None,
                 freqs_hz: NDArray | None = None) -> dict:
    """How F_e and Z_e move from fine-stage to coarse-stage values as K_t rises.

    Returns the band mean of log|F_e| and log|Z_e| per K_t (these rise monotonically), the
    fine/coarse reference means, and the largest overshoot of |F_e| above F_c at any single
    frequency (the coupling resonance near √(K_t/M_c), damped at ζ ≈ √(M_f/M_c)).

    The default K_t range ends at 1e8 N/m, where that resonance (≈ 280 Hz) is still inside
    the band; stiffer couplings push the resonance peak out through the band's upper edge,
    and the band mean then settles onto the coarse value from slightly above (< 1 %).
    """
    K = np.logspace(-2, 8, 41) if K_values is None else np.asarray(K_values, dtype=float)
    f = np.logspace(0, 3, 121) if freqs_hz is None else np.asarray(freqs_hz, dtype=float)
    s = 2j * np.pi * f
    logF, logZ, over = [], [], 0.0
    for k in K:
        Fe, Ze = dev.response(device, float(k), f)
        logF.append(float(np.mean(np.log(np.abs(Fe)))))
        logZ.append(float(np.mean(np.log(np.abs(Ze)))))
        over = max(over, float(np.max(np.abs(Fe)) / dev.coarse.force))
    Zc = dev.coarse.mass * s + dev.coarse.damping
    Zf = dev.fine.mass * s + dev.fine.damping
    F_coarse = dev.coarse.force + (dev.fine.force if device == "parallel" else 0.0)
    return {
        "K_t": K.tolist(),
        "mean_log_F": logF,
        "mean_log_Z": logZ,
        "F_monotone": bool(np.all(np.diff(logF) >= -1e-12)),
        "Z_monotone": bool(np.all(np.diff(logZ) >= -1e-12)),
        "fine_mean_log_F": math.log(dev.fine.force),
        "coarse_mean_log_F": math.log(F_coarse),
        "fine_mean_log_Z": float(np.mean(np.log(np.abs(Zf)))),
        "coarse_mean_log_Z": float(np.mean(np.log(np.abs(Zc + Zf)))),
        "max_F_over_F_c": over,
    }


# -- time-domain simulation --------------------------------------------------------
@dataclass(frozen=True)
class Foam:
    """Stiffening coupling between flotor and stator: F = k₀ δ / (1 − (δ/δ_max)²) + B_t δ̇.

    Compliant near the centre (slope k₀) and stiffening without bound as the gap δ_max
    closes, like light foam rubber compressed between the maglev's flotor and stator (§9.3).
    """

    k0: float = 400.0  # N/m
    gap: float = 0.0045  # m; the foam fills the flotor's ±4.5 mm travel (Table 9.1)
    damping: float = 2.0 * math.sqrt(400.0 * 0.65)  # N·s/m: critically damped at the centre (9.16)

    def __post_init__(self) -> None:
        for f in ("k0", "gap", "damping"):
            v = getattr(self, f)
            if not (math.isfinite(v) and v >= 0):
                raise StudyError(f"foam.{f}", v, "must be finite and ≥ 0")
        if self.gap <= 0:
            raise StudyError("foam.gap", self.gap, "must be > 0")

    def force(self, d: float, dd: float) -> float:
        r = min(abs(d) / self.gap, 1.0 - 1e-12)
        return self.k0 * d / (1.0 - r * r) + self.damping * dd

    def stiffness(self, d: float) -> float:
        """Local stiffness dF/dδ."""
        r2 = min((d / self.gap) ** 2, 1.0 - 1e-12)
        return self.k0 * (1.0 + r2) / (1.0 - r2) ** 2


@dataclass(frozen=True)
class TimeSimulation:
    """Result of :func:`simulate_hybrid`; arrays have shape (T,), SI units.

    Attributes:
        t: time; hand: hand force on the flotor; x_f, x_c: flotor and coarse positions;
        travel: x_f − x_c (flotor travel in its stator); f_fine: fine actuator force;
        f_coupling: force the coupling transmits between the stages (coarse stage's share);
        f_coarse: coarse actuator force; phases: per-phase summary rows.
    """

    t: NDArray
    hand: NDArray
    x_f: NDArray
    x_c: NDArray
    travel: NDArray
    f_fine: NDArray
    f_coupling: NDArray
    f_coarse: NDArray
    phases: list[dict] = field(default_factory=list)
    travel_limit: float = 0.0045

    @property
    def peak_travel(self) -> float:
        return float(np.max(np.abs(self.travel)))


def simulate_hybrid(dev: CoarseFine | None = None, foam: Foam | None = None, *, small: float = 5.0,
                    large: float = 120.0, k_env: float = 2000.0, duration: float = 4.0,
                    linear: bool = False) -> TimeSimulation:
    """1-DOF hybrid device rendering a virtual spring (k_env, b_env) to a hand that pushes
    with ``small`` N for 1 s, rests, then pushes with ``large`` N.

    Model (absolute positions; the hand holds the flotor, the stator rides on the coarse stage):

        M_f ẍ_f = F_h + F_fine − F_t − B_f ẋ_f
        M_c ẍ_c = F_coarse + F_t − B_c ẋ_c,     F_t = foam(x_f − x_c, ẋ_f − ẋ_c)

    Both stages render the same spring on their own position, each with the damping gain
    that makes its own mass critically damped; each actuator saturates at its stage's
    maximum force. The hand force ramps on and off over 0.2 s. Integrated by scipy's implicit Radau method (the foam is stiff).
    ``linear=True`` replaces the foam by a linear spring of the same centre stiffness k₀ and
    damping, for comparison (it lets the flotor run far past its travel).
    """
    dev = dev or CoarseFine.maglev()
    foam = foam or Foam()
    if not (math.isfinite(small) and math.isfinite(large) and small >= 0 and large >= 0):
        raise StudyError("hand force", (small, large), "must be finite and ≥ 0")
    if dev.fine.mass <= 0 or dev.coarse.mass <= 0:
        raise StudyError("mass", (dev.fine.mass, dev.coarse.mass), "the time simulation needs positive masses")
    Mf, Bf, Ffm = dev.fine.mass, dev.fine.damping, dev.fine.force
    Mc, Bc, Fcm = dev.coarse.mass, dev.coarse.damping, dev.coarse.force
    ramp = 0.2
    b_f = 2.0 * math.sqrt(k_env * Mf)
    b_c = max(0.0, 2.0 * math.sqrt(k_env * Mc) - Bc)

    def hand(t: float) -> float:
        def pulse(t0: float, t1: float, F: float) -> float:
            if t < t0 or t > t1 + ramp:
                return 0.0
            if t < t0 + ramp:
                return F * (t - t0) / ramp
            if t > t1:
                return F * (1.0 - (t - t1) / ramp)
            return F

        return pulse(0.1, 1.2, small) + pulse(1.8, 2.9, large)

    def forces(t: float, y: NDArray) -> tuple[float, float, float, float]:
        xf, vf, xc, vc = y
        ff = float(np.clip(-k_env * xf - b_f * vf, -Ffm, Ffm))
        fc = float(np.clip(-k_env * xc - b_c * vc, -Fcm, Fcm))
        ft = foam.k0 * (xf - xc) + foam.damping * (vf - vc) if linear else foam.force(xf - xc, vf - vc)
        return hand(t), ff, fc, ft

    def rhs(t: float, y: NDArray) -> list[float]:
        fh, ff, fc, ft = forces(t, y)
        return [y[1], (fh + ff - ft - Bf * y[1]) / Mf, y[3], (fc + ft - Bc * y[3]) / Mc]

    t_eval = np.linspace(0.0, duration, 3001)
    sol = solve_ivp(rhs, (0.0, duration), [0.0, 0.0, 0.0, 0.0], method="Radau", t_eval=t_eval,
                    rtol=1e-7, atol=1e-10, max_step=2e-3)
    if not sol.success:  # pragma: no cover - would be a modelling error
        raise RuntimeError(f"integration failed: {sol.message}")
    F = np.array([forces(t, y) for t, y in zip(sol.t, sol.y.T)])
    res = TimeSimulation(sol.t, F[:, 0], sol.y[0], sol.y[2], sol.y[0] - sol.y[2], F[:, 1], F[:, 3], F[:, 2])
    phases = []
    for name, t0, t1, t_end, Fh in (("small push", 0.1, 1.2, 1.75, small), ("large push", 1.8, 2.9, duration, large)):
        m = (res.t >= t0) & (res.t <= t_end)  # the push, its release and the settling after
        steady = (res.t >= t1 - 0.3) & (res.t <= t1)
        ff = float(np.mean(-res.f_fine[steady]))
        ft = float(np.mean(res.f_coupling[steady]))
        phases.append({
            "phase": name,
            "hand_force_N": Fh,
            "peak_flotor_travel_mm": 1e3 * float(np.max(np.abs(res.travel[m]))),
            "fine_actuator_force_N": ff,
            "coupling_force_N": ft,
            "fine_share": ff / Fh if Fh else float("nan"),
            "coarse_share": ft / Fh if Fh else float("nan"),
            "coupling_stiffness_N_per_mm": (foam.k0 if linear else foam.stiffness(float(np.mean(res.travel[steady])))) / 1e3,
            "fine_saturated": bool(np.any(np.abs(res.f_fine[m]) >= Ffm * (1 - 1e-9))),
        })
    return TimeSimulation(res.t, res.hand, res.x_f, res.x_c, res.travel, res.f_fine, res.f_coupling,
                          res.f_coarse, phases)
