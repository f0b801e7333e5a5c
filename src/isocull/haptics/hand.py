"""A simulated user's hand (§8.5's user): a spring-damper between a scripted path and the pen.

:class:`Hand` pulls the pen centre (and optionally its axis) toward a path; the MuJoCo pen
(:class:`~isocull.haptics.sim.device.SimulatedPen`) applies its wrench through ``xfrc_applied``
with the compiled :func:`_hand_wrench` and sums its work with :func:`_hand_power`, so the energy
the device puts into the hand, E = −∫ (f·v + τ·ω) dt, can be checked for passivity. Imports no
MuJoCo (the kernels read MuJoCo's qpos/qvel arrays, SI).

Units: cm, N, N·cm, s, rad (energies in N·cm).
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

__all__ = ["Hand"]

_NO_AXIS = np.zeros(3)


def _crossf(a, b) -> tuple[float, float, float]:
    """a × b of two 3-sequences of floats (np.cross costs ~50× more for one pair)."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True, error_model="numpy")
def _hand_wrench(qpos, qvel, pq, pv, k, b, kr, br, c0, a0, c1, a1, dt, out):
    """The hand's wrench on the pen (f N, τ N·cm → ``out`` (6,)) from MuJoCo's state (SI): see :meth:`Hand.wrench`.

    c0, a0: the path's centre (cm) and axis now (a0 need not be unit; zero: no axis), c1, a1 the
    previous call's, dt the time between them (≤ 0: the path is taken as at rest). Returns 0.
    """
    na = math.sqrt(a0[0] * a0[0] + a0[1] * a0[1] + a0[2] * a0[2])
    nb = math.sqrt(a1[0] * a1[0] + a1[1] * a1[1] + a1[2] * a1[2])
    rate = 1.0 / dt if dt > 0.0 else 0.0
    w, x, y, z = qpos[pq + 3], qpos[pq + 4], qpos[pq + 5], qpos[pq + 6]
    ax, ay, az = 2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)  # column j of R
    for i in range(3):
        out[i] = k * (c0[i] - qpos[pq + i] * 100.0) + b * ((c0[i] - c1[i]) * rate - qvel[pv + i] * 100.0)
    out[3] = out[4] = out[5] = 0.0
    if na == 0.0 or (kr == 0.0 and br == 0.0):
        return 0.0
    u0, u1, u2 = a0[0] / na, a0[1] / na, a0[2] / na
    if nb > 0.0:
        d0, d1, d2 = (u0 - a1[0] / nb) * rate, (u1 - a1[1] / nb) * rate, (u2 - a1[2] / nb) * rate
    else:
        d0 = d1 = d2 = 0.0
    wt0, wt1, wt2 = u1 * d2 - u2 * d1, u2 * d0 - u0 * d2, u0 * d1 - u1 * d0  # the path's ω = a × ȧ
    r00, r01, r02 = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    r10, r11, r12 = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    r20, r21, r22 = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    o0, o1, o2 = qvel[pv + 3], qvel[pv + 4], qvel[pv + 5]  # body-frame angular velocity
    wr0 = wt0 - (r00 * o0 + r01 * o1 + r02 * o2)
    wr1 = wt1 - (r10 * o0 + r11 * o1 + r12 * o2)
    wr2 = wt2 - (r20 * o0 + r21 * o1 + r22 * o2)
    sx, sy, sz = ay * u2 - az * u1, az * u0 - ax * u2, ax * u1 - ay * u0  # j6 × a0
    along = wr0 * ax + wr1 * ay + wr2 * az
    out[3] = kr * sx + br * (wr0 - along * ax)
    out[4] = kr * sy + br * (wr1 - along * ay)
    out[5] = kr * sz + br * (wr2 - along * az)
    return 0.0


@njit(cache=True, error_model="numpy")
def _hand_power(qpos, qvel, pq, pv, ft):
    """Power (N·cm/s) of the wrench ``ft`` (f N, τ N·cm, base frame) on the pen's current velocity."""
    w, x, y, z = qpos[pq + 3], qpos[pq + 4], qpos[pq + 5], qpos[pq + 6]
    o0, o1, o2 = qvel[pv + 3], qvel[pv + 4], qvel[pv + 5]
    om0 = (1 - 2 * (y * y + z * z)) * o0 + 2 * (x * y - w * z) * o1 + 2 * (x * z + w * y) * o2
    om1 = 2 * (x * y + w * z) * o0 + (1 - 2 * (x * x + z * z)) * o1 + 2 * (y * z - w * x) * o2
    om2 = 2 * (x * z - w * y) * o0 + 2 * (y * z + w * x) * o1 + (1 - 2 * (x * x + y * y)) * o2
    return (ft[0] * qvel[pv] + ft[1] * qvel[pv + 1] + ft[2] * qvel[pv + 2]) * 100.0 + ft[3] * om0 + ft[4] * om1 + ft[5] * om2


class Hand:
    """A hand holding the pen: a spring-damper between a scripted path and the pen (§8.5's user).

    Args:
        target: t (s) → the hand's centre (cm), or (centre, axis).
        stiffness: translational spring, N/cm.
        damping: translational damper on the velocity relative to the path, N·s/cm.
        rot_stiffness: rotational spring pulling the pen axis toward the path's axis, N·cm/rad
            (0: the hand does not twist the pen; a path without axis keeps it off).
        rot_damping: rotational damper on the pen's angular velocity across its axis, N·cm·s/rad.

    The force f (N) and torque τ (N·cm) it applies to the pen at its centre are held over each
    integration step; the work it does on the pen accumulates as Σ dt (f·v + τ·ω) with the
    velocities at the step's end (exact for MuJoCo's semi-implicit position update).

    Attributes:
        force, torque: the last wrench applied (N; N·cm). power: the last step's power into the
            pen (N·cm/s). work: the work done on the pen since :meth:`reset` (N·cm).
    """

    def __init__(self, target: Callable[[float], Any], *, stiffness: float = 2.0, damping: float = 0.02,
                 rot_stiffness: float = 0.0, rot_damping: float = 0.0):
        self.target = target
        self.stiffness, self.damping = float(stiffness), float(damping)
        self.rot_stiffness, self.rot_damping = float(rot_stiffness), float(rot_damping)
        self.reset()

    def reset(self) -> None:
        """Forget the recorded work and forces."""
        self.work = 0.0  # N·cm done on the pen
        self.force: tuple[float, ...] = (0.0, 0.0, 0.0)
        self.torque: tuple[float, ...] = (0.0, 0.0, 0.0)
        self.power = 0.0
        self._prev: tuple[float, list, list | None] | None = None
        self._fast: tuple[float, NDArray, NDArray] | None = None
        self.log: dict[str, list] = {"t": [], "force": [], "torque": [], "power": []}

    def _path(self, t: float) -> tuple[list[float], list[float] | None]:
        p = self.target(t)
        if isinstance(p, np.ndarray):
            return p.tolist(), None
        if isinstance(p, tuple) and len(p) == 2 and np.ndim(p[0]) == 1:
            ax, ay, az = (float(x) for x in p[1])
            n = math.sqrt(ax * ax + ay * ay + az * az)
            return [float(x) for x in p[0]], [ax / n, ay / n, az / n]
        return [float(x) for x in p], None

    def _wrench(self, t: float, c: list, v: list, a: list, w: list) -> tuple[tuple, tuple]:
        """Floats in, floats out (the 2 kHz inner loop): see :meth:`wrench`. The path's velocity is
        the backward difference over the last call (a forward one at the first)."""
        c0, a0 = self._path(t)
        prev = self._prev
        if prev is not None and t > prev[0]:
            dt, c1, a1 = t - prev[0], prev[1], prev[2]
            vt = [(x - y) / dt for x, y in zip(c0, c1)]
            at = [(x - y) / dt for x, y in zip(a0, a1)] if a0 is not None and a1 is not None else None
        else:
            dt = 1e-5
            c1, a1 = self._path(t + dt)
            vt = [(y - x) / dt for x, y in zip(c0, c1)]
            at = [(y - x) / dt for x, y in zip(a0, a1)] if a0 is not None and a1 is not None else None
        self._prev = (t, c0, a0)
        k, b = self.stiffness, self.damping
        f = (k * (c0[0] - c[0]) + b * (vt[0] - v[0]), k * (c0[1] - c[1]) + b * (vt[1] - v[1]),
             k * (c0[2] - c[2]) + b * (vt[2] - v[2]))
        tau = (0.0, 0.0, 0.0)
        if a0 is not None and (self.rot_stiffness or self.rot_damping):
            wt = _crossf(a0, at) if at is not None else (0.0, 0.0, 0.0)
            wr = [wt[i] - w[i] for i in range(3)]
            along = sum(wr[i] * a[i] for i in range(3))
            spring = _crossf(a, a0)
            tau = tuple(self.rot_stiffness * spring[i] + self.rot_damping * (wr[i] - along * a[i]) for i in range(3))
        self.force, self.torque = f, tau
        return f, tau

    def _now(self, t: float) -> tuple[NDArray, NDArray, NDArray, NDArray, float]:
        """(c0, a0, c1, a1, dt) for :func:`_hand_wrench`: the path now (a0 zero without an axis),
        at the previous call, and the time between (0 at the first call)."""
        p = self.target(t)
        if isinstance(p, tuple) and len(p) == 2 and np.ndim(p[0]) == 1:
            c0, a0 = np.asarray(p[0], dtype=np.float64), np.asarray(p[1], dtype=np.float64)
        else:
            c0, a0 = np.asarray(p, dtype=np.float64), _NO_AXIS
        prev = self._fast
        self._fast = (t, c0, a0)
        if prev is None:
            return c0, a0, c0, a0, 0.0
        return c0, a0, prev[1], prev[2], t - prev[0]

    def wrench(self, t: float, centre: ArrayLike, velocity: ArrayLike, axis: ArrayLike,
               omega: ArrayLike) -> tuple[NDArray, NDArray]:
        """(f N, τ N·cm) on the pen at its centre for the pen state (cm, cm/s, unit axis, rad/s) at t:
        f = k (c_path − c) + b (ċ_path − v); τ = k_r (j6 × a_path) + b_r (ω_path − ω)⊥ (across the pen)."""
        f, tau = self._wrench(t, *(np.asarray(x, dtype=np.float64).tolist() for x in (centre, velocity, axis, omega)))
        return np.array(f), np.array(tau)

    def record(self, t: float) -> None:
        self.log["t"].append(t)
        self.log["force"].append(self.force)
        self.log["torque"].append(self.torque)
        self.log["power"].append(self.power)

    def energy_into_hand(self) -> float:
        """E = −∫ (f_hand→pen·v + τ·ω) dt so far, N·cm: positive when the device gives the hand energy."""
        return -self.work

    def traces(self) -> dict[str, NDArray[np.float64]]:
        """The hand's samples at the control ticks (t s, force N, torque N·cm, power N·cm/s into the pen)."""
        return {k: np.array(v) for k, v in self.log.items()}
