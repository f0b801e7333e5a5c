"""The haptic pen as a device (§8.2–§8.4): a driver protocol, a MuJoCo-simulated pen and a simulated hand.

§8.4's fast loop reads the six encoders, computes a reaction and writes six torques once per
1 kHz tick. :class:`Device` is that interface — ``read`` (encoder angles q1 … q6 in
:mod:`isocull.haptics.pen`'s order, rad, and the time, s), ``write`` (torques, N·cm),
``advance`` (the next tick) and ``period`` (s) — so a controller written against it runs on
:class:`SimulatedPen` (the MuJoCo model of :mod:`isocull.haptics.mjmodel`) or on a hardware
driver alike. :func:`run` is the loop read → policy → write → advance, with traces.

:class:`Hand` is a user: a spring-damper pulling the pen centre (and optionally its axis) toward a
scripted path, applied through MuJoCo's ``xfrc_applied``; it integrates the work it does on the pen
so the energy the device puts into the hand, E = −∫ (f·v + τ·ω) dt, can be checked for passivity.

Units: cm, N, N·cm, s, rad (energies in N·cm) at this interface; SI inside MuJoCo.
"""

from __future__ import annotations

import itertools
import math
import time as _time
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol, runtime_checkable

import mujoco
import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from isocull.haptics import mjmodel as mj
from isocull.haptics.pen import HOME, PenDesign, tip_jacobian

__all__ = ["Device", "Hand", "PenState", "SimulatedPen", "Trace", "counterbalance_for", "joint_pd_policy",
           "realtime_factor", "run", "unbalanced_weight", "workspace_poses"]

_CM = 0.01
_NO_AXIS = np.zeros(3)
_J = (0.0, 1.0, 0.0)


def _crossf(a, b) -> tuple[float, float, float]:
    """a × b of two 3-sequences of floats (np.cross costs ~50× more for one pair)."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _quat_mat(q) -> tuple[float, ...]:
    """Row-major rotation matrix of a unit quaternion (w, x, y, z), floats."""
    w, x, y, z = q
    return (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y))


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


@runtime_checkable
class Device(Protocol):
    """What §8.4's control loop needs of a haptic pen, simulated or real.

    ``period``: the control period, s. ``read()``: (q (6,) encoder angles, rad, in pen.py order;
    t, s). ``write(tau)``: the six actuator torques, N·cm (a device clips them to its limits).
    ``advance()``: a simulation integrates one period; a hardware driver waits for the next tick.
    """

    @property
    def period(self) -> float: ...

    def read(self) -> tuple[NDArray[np.float64], float]: ...

    def write(self, tau: ArrayLike) -> None: ...

    def advance(self) -> None: ...


@dataclass(frozen=True)
class PenState:
    """The simulated pen's true state: centre (cm), unit axis j6, tips t1 (bottom) and t2 (top) (cm),
    centre velocity (cm/s) and angular velocity (rad/s, base frame)."""

    centre: NDArray[np.float64]
    axis: NDArray[np.float64]
    t1: NDArray[np.float64]
    t2: NDArray[np.float64]
    velocity: NDArray[np.float64]
    omega: NDArray[np.float64]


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


class SimulatedPen:
    """The Twin-Pantograph pen simulated in MuJoCo (§8.2), implementing :class:`Device`.

    Args:
        design: the geometry (default: Table 7.6's optimum).
        period: the control period, s (§8.4: 1 kHz).
        substeps: MuJoCo steps per period (timestep = period / substeps).
        encoder_counts: counts per revolution the readings are quantized to (§8.2: 4000); 0 = exact.
        hand: a :class:`Hand` acting on the pen, or None.
        masses, damping, friction, torque_limits: passed to :func:`isocull.haptics.mjmodel.pen_mjcf`.

    Attributes:
        model, data: the MuJoCo model and state.
    """

    def __init__(self, design: PenDesign = PenDesign(), *, period: float = 1e-3, substeps: int = 1,
                 encoder_counts: int = 4000, hand: Hand | None = None, masses: mj.LinkMasses | None = None,
                 **mjcf: Any):
        if period <= 0 or substeps < 1:
            raise ValueError("period must be > 0 and substeps ≥ 1")
        self.design = design
        self._period = float(period)
        self.substeps = int(substeps)
        self.encoder_counts = int(encoder_counts)
        self._res = 2 * math.pi / encoder_counts if encoder_counts else 0.0
        self._inv_res = 1.0 / self._res if self._res else 0.0
        self.hand = hand
        self._ft = np.zeros(6)
        self.model = mj.build_model(design, masses=masses, timestep=period / substeps, **mjcf)
        self.data = mujoco.MjData(self.model)
        self._scratch = mujoco.MjData(self.model)
        m = self.model
        self._qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in mj.ACTIVE_JOINTS])
        pen = m.joint("pen")
        self._pq, self._pv = int(m.jnt_qposadr[pen.id]), int(m.jnt_dofadr[pen.id])
        self._pen_body = m.body("pen").id
        self._pen_ipos = m.body_ipos[self._pen_body] / _CM
        self._pen_offset = bool(np.any(np.abs(self._pen_ipos) > 1e-9))
        self._R = np.empty(9)
        self._sites = [m.site(n).id for n in ("tip_l1", "tip_l2")]
        self._lo, self._hi = m.actuator_ctrlrange[:, 0].copy(), m.actuator_ctrlrange[:, 1].copy()  # N·m
        # views into MjData (its buffers live as long as it does): attribute access costs µs each
        self._views = (float(m.opt.timestep), self.data.xfrc_applied[self._pen_body], self.data.qpos, self.data.qvel)
        try:
            self.reset()
        except ValueError:  # the design cannot reach home: call reset() with a reachable pose
            pass

    # -- Device --------------------------------------------------------------------------------
    @property
    def period(self) -> float:
        return self._period

    @property
    def time(self) -> float:
        return float(self.data.time)

    def read(self) -> tuple[NDArray[np.float64], float]:
        """Encoder angles q1 … q6 (rad, quantized to ``encoder_counts``) and the time (s)."""
        q = self.data.qpos.take(self._qadr)
        if self._res:
            np.multiply(np.rint(np.multiply(q, self._inv_res, out=q), out=q), self._res, out=q)
        return q, float(self.data.time)

    def write(self, tau: ArrayLike) -> None:
        """Command the six torques (N·cm); values beyond the motors' limits are clipped."""
        ctrl = self.data.ctrl
        np.minimum(np.maximum(np.multiply(tau, _CM, out=ctrl), self._lo, out=ctrl), self._hi, out=ctrl)

    def advance(self) -> None:
        """Integrate one control period (``substeps`` MuJoCo steps).

        The hand's wrench is computed once per period from the state at its start and held over
        the substeps (a 1 kHz zero-order hold, like the motors' torques); the work it does is summed
        over every substep with the velocities at each step's end.
        """
        m, d, hand = self.model, self.data, self.hand
        if hand is None:
            mujoco.mj_step(m, d, self.substeps)
            return
        dt, xfrc, qpos, qvel = self._views
        pq, pv = self._pq, self._pv
        ft = self._ft
        _hand_wrench(qpos, qvel, pq, pv, hand.stiffness, hand.damping, hand.rot_stiffness, hand.rot_damping,
                     *hand._now(d.time), ft)
        hand.force, hand.torque = ft[:3].copy(), ft[3:].copy()
        xfrc[:] = ft
        xfrc[3:] *= _CM
        if self._pen_offset:  # the force acts at the centre, MuJoCo applies it at the COM
            R = _quat_mat(qpos[pq + 3:pq + 7].tolist())
            off = self._pen_ipos.tolist()
            arm = [-(R[3 * i] * off[0] + R[3 * i + 1] * off[1] + R[3 * i + 2] * off[2]) for i in range(3)]
            xfrc[3:] += np.array(_crossf(arm, hand.force)) * _CM
        for _ in range(self.substeps):
            mujoco.mj_step(m, d)
            power = _hand_power(qpos, qvel, pq, pv, ft)
            hand.power = power
            hand.work += dt * power
        hand.record(d.time)

    # -- state ---------------------------------------------------------------------------------
    def _pen_kin(self):
        """(centre cm, velocity cm/s, axis, ω rad/s) from qpos/qvel (current after ``mj_step``,
        unlike the ``x*`` fields, which are one step old)."""
        d, R = self.data, self._R
        mujoco.mju_quat2Mat(R, d.qpos[self._pq + 3:self._pq + 7])
        R3 = R.reshape(3, 3)
        c = d.qpos[self._pq:self._pq + 3] / _CM
        v = d.qvel[self._pv:self._pv + 3] / _CM
        return c, v, R3[:, 1].copy(), R3 @ d.qvel[self._pv + 3:self._pv + 6]

    def reset(self, centre: ArrayLike = HOME, axis: ArrayLike = _J) -> NDArray[np.float64]:
        """Rest at a pen pose in a closed configuration (IK (A.105)–(A.108), elbows from the
        planar five-bars), time 0, zero torques; returns the exact q1 … q6."""
        mujoco.mj_resetData(self.model, self.data)
        q = mj.set_pose(self.model, self.data, self.design, centre, axis)
        if self.hand is not None:
            self.hand.reset()
        return q

    def pen_state(self) -> PenState:
        """The true pen state now (not quantized; refreshes the kinematics with ``mj_kinematics``)."""
        mujoco.mj_kinematics(self.model, self.data)
        c, v, a, w = self._pen_kin()
        t1, t2 = (self.data.site_xpos[s] / _CM for s in self._sites)
        return PenState(c.copy(), a, t1.copy(), t2.copy(), v.copy(), w)

    def applied_torques(self) -> NDArray[np.float64]:
        """The torques the motors apply now (after clipping), N·cm."""
        return self.data.actuator_force / _CM

    def loop_violation(self) -> float:
        """The largest violation of the four connect constraints at the last step's start, m."""
        return mj.loop_violation(self.model, self.data)

    def holding_torques(self, centre: ArrayLike = HOME, axis: ArrayLike = _J) -> NDArray[np.float64]:
        """Torques (N·cm) that hold the pen at rest at a pose against gravity (least norm; §8.3's
        "unbalanced weight", gravity compensation). The simulation state is left alone."""
        mj.set_pose(self.model, self._scratch, self.design, centre, axis)
        return mj.holding_torques(self.model, self._scratch)

    def holding_tip_forces(self, centre: ArrayLike = HOME, axis: ArrayLike = _J) -> NDArray[np.float64]:
        """(2, 3) forces at t1, t2 (N) equivalent to :meth:`holding_torques` through the tip
        Jacobians, τ_p = J_pᵀ f_p (Fig 8.6): what a hand pushes on the unpowered pen to hold it.
        Their sum's j component over g is the unbalanced weight (Table 8.1)."""
        tau = self.holding_torques(centre, axis)
        q = self.design.joints(centre, axis)
        geo, J = self.design.geometry(), np.empty((3, 3))
        out = np.empty((2, 3))
        for p in range(2):
            tip_jacobian(geo, p, q, J)
            out[p] = np.linalg.solve(J.T, tau[3 * p:3 * p + 3])
        return out


# ---------------------------------------------------------------------------------------------
# loop


@dataclass
class Trace:
    """Samples of :func:`run` at each tick (before ``advance``): t (n,), q (n, 6), tau (n, 6) as
    commanded, tips (n, 2, 3) cm (simulated devices: the true tips), hand_force (n, 3) N and
    hand_torque (n, 3) N·cm (with a hand: the wrench of the last step before the tick), and ``info``:
    each number a policy reported (e.g. a virtual wall's penetration), (n,)."""

    t: NDArray[np.float64]
    q: NDArray[np.float64]
    tau: NDArray[np.float64]
    tips: NDArray[np.float64] | None = None
    hand_force: NDArray[np.float64] | None = None
    hand_torque: NDArray[np.float64] | None = None
    info: dict[str, NDArray[np.float64]] = field(default_factory=dict)


def run(device: Device, policy: Callable[[NDArray, float], Any], duration: float, *, record: bool = True) -> Trace:
    """Run §8.4's loop for ``duration`` s: q, t = read(); policy(q, t) → tau or (tau, info dict);
    write(tau); advance(). Returns the :class:`Trace` (empty arrays when ``record`` is False)."""
    n = int(round(duration / device.period))
    sim = hasattr(device, "pen_state")
    hand = getattr(device, "hand", None)
    ts, qs, taus, tips, hf, ht = [], [], [], [], [], []
    info: dict[str, list] = {}
    for _ in range(n):
        q, t = device.read()
        out = policy(q, t)
        if isinstance(out, tuple):
            tau, extra = out
        else:
            tau, extra = out, None
        device.write(tau)
        if record:
            ts.append(t)
            qs.append(np.array(q, dtype=np.float64))
            taus.append(np.array(tau, dtype=np.float64))
            if sim:
                s = device.pen_state()
                tips.append((s.t1, s.t2))
            if hand is not None:
                hf.append(hand.force)
                ht.append(hand.torque)
            for k, v in (extra or {}).items():
                info.setdefault(k, []).append(v)
        device.advance()
    arr = lambda x, shape: np.array(x, dtype=np.float64).reshape(shape)  # noqa: E731
    return Trace(arr(ts, (-1,)), arr(qs, (-1, 6)), arr(taus, (-1, 6)),
                 arr(tips, (-1, 2, 3)) if sim else None,
                 arr(hf, (-1, 3)) if hand is not None else None, arr(ht, (-1, 3)) if hand is not None else None,
                 {k: np.array(v, dtype=np.float64) for k, v in info.items()})


def joint_pd_policy(q_ref: ArrayLike, *, kp: float = 50.0, kd: float = 0.5, feedforward: ArrayLike | None = None,
                    period: float = 1e-3) -> Callable[[NDArray, float], NDArray]:
    """τ = τ_ff + kp (q_ref − q) − kd q̇ (N·cm, rad), q̇ by finite differences of the readings."""
    q_ref = np.asarray(q_ref, dtype=np.float64)
    ff = np.zeros(6) if feedforward is None else np.asarray(feedforward, dtype=np.float64)
    prev = [None]

    def policy(q: NDArray, t: float) -> NDArray:
        qd = np.zeros(6) if prev[0] is None else (q - prev[0]) / period
        prev[0] = q
        return ff + kp * (q_ref - q) - kd * qd

    return policy


def realtime_factor(design: PenDesign = PenDesign(), seconds: float = 2.0, *, clock: str = "wall", **pen: Any) -> float:
    """Simulated seconds per clock second of :func:`run` with a joint-PD policy holding home
    (gravity feed-forward), one thread, nothing recorded (``pen``: :class:`SimulatedPen` options).

    ``clock`` "wall" (``perf_counter``) or "cpu" (this process's CPU time: the figure without other
    processes' competition for the core)."""
    timer = {"wall": _time.perf_counter, "cpu": _time.process_time}[clock]
    dev = SimulatedPen(design, **pen)
    q0 = dev.reset(HOME)
    policy = joint_pd_policy(q0, feedforward=dev.holding_torques(HOME), period=dev.period)
    t0 = timer()
    run(dev, policy, seconds, record=False)
    return seconds / (timer() - t0)


# ---------------------------------------------------------------------------------------------
# unbalanced weight (Table 8.1)


def workspace_poses(tilt_deg: float = 0.0, n: int = 3) -> list[tuple[tuple[float, ...], tuple[float, ...]]]:
    """Table 8.1's workspace as poses: an n³ grid of centres x ±6, y ±3.75, z 20 ± 3.75 cm, each
    with the pen along j and, if ``tilt_deg``, tilted by it toward ±i and ±k."""
    axes = [_J]
    if tilt_deg:
        s, c = math.sin(math.radians(tilt_deg)), math.cos(math.radians(tilt_deg))
        axes += [(s, c, 0.0), (-s, c, 0.0), (0.0, c, s), (0.0, c, -s)]
    grid = [np.linspace(-6, 6, n), np.linspace(-3.75, 3.75, n), np.linspace(16.25, 23.75, n)]
    return [(tuple(map(float, cen)), a) for cen in itertools.product(*grid) for a in axes]


def unbalanced_weight(design: PenDesign = PenDesign(), masses: mj.LinkMasses | None = None,
                      poses: list | None = None) -> NDArray[np.float64]:
    """Table 8.1's unbalanced weight at each pose (default :func:`workspace_poses` ()): the vertical
    force (as grams, g = 9.81) a hand must give the unpowered pen to hold it, (f1 + f2)·j / g of
    :meth:`SimulatedPen.holding_tip_forces`; negative where the pen would "fall up" (§8.2)."""
    dev = SimulatedPen(design, masses=masses, encoder_counts=0)
    poses = workspace_poses() if poses is None else poses
    return np.array([dev.holding_tip_forces(c, a).sum(axis=0)[1] / 9.81 * 1e3 for c, a in poses])


def counterbalance_for(design: PenDesign = PenDesign(), masses: mj.LinkMasses | None = None, floor: float = 70.0,
                       poses: list | None = None) -> float:
    """The counterbalance (g per waist) whose least unbalanced weight over ``poses`` is ``floor`` g
    (0: §8.2's "as much as possible without causing the device to fall up"; 70: Table 8.1's
    lower bound). The weight is affine in the counterbalance mass, so two evaluations suffice."""
    mm = masses or mj.LinkMasses()
    w0 = unbalanced_weight(design, mm.with_(counterbalance=0.0), poses)
    w1 = unbalanced_weight(design, mm.with_(counterbalance=100.0), poses)
    slope = (w1 - w0) / 100.0
    if np.any(slope >= 0):
        raise ValueError("the counterbalance does not lighten the pen at every pose")
    return float(np.min((floor - w0) / slope))
