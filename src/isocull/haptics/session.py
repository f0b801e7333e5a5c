"""The closed haptic loop of §8.4 (Fig 8.7): device, controller, virtual environment and a hand.

One :class:`Simulation` runs, every 1 kHz tick,

    q, t = device.read()                              encoders (4000 counts/rev, §8.2)
    state, sense = control.measure(state, p, geo, q, t)   DK, filtered velocity, 200 Hz Jacobians
    cmd = environment.command(sense)                  Fig 8.8's Z_e: PD+B terms and extra forces
    state, tau = control.actuate(state, p, cmd)       gravity compensation, rate limit, Jᵀ, saturation
    device.write(tau); device.advance()

on a :class:`~isocull.haptics.device.Device` (by default the MuJoCo :class:`SimulatedPen`) whose
pen a :class:`~isocull.haptics.device.Hand` drags toward a target that a script, a test or the
browser viewer sets. The environment is any object with ``command(sense) -> (2, 16)`` (see
:mod:`isocull.haptics.environments`) or :class:`StiffBox`, §8.6's box through the controller's
compiled :func:`~isocull.haptics.control.box_command`.

Gravity compensation (§8.4) is fitted once per design from the simulated pen's static holding
forces over Table 8.1's workspace (:func:`gravity_fit`), linear in k for the j force and in j for
the k force, per pantograph.

Units: cm, s, N, N·cm.
"""

from __future__ import annotations

import functools
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from isocull.haptics import control
from isocull.haptics.device import Hand, SimulatedPen, workspace_poses
from isocull.haptics.pen import HOME, PenDesign

__all__ = ["Record", "Simulation", "StiffBox", "gravity_fit", "linkage_weight_forces"]

_J = np.array([0.0, 1.0, 0.0])


class StiffBox:
    """§8.6's stiff virtual box: interior [lo, hi] (cm), PD+B gains (Kp_h, Kp_v, Kd_h, Kd_v, Kb_h, Kb_v).

    Default: the interior x ∈ [−4, 7], y ∈ [−9, 9], z ∈ [17, 23.5] cm around the home pose, so the
    bottom tip (pencil lead, at y = −7 at home) meets the floor 2 cm below home and the bottom,
    back (−z, away from the user) and left (−x) walls meet in a corner within reach; the thesis's
    gains (:data:`~isocull.haptics.control.THESIS_BOX_GAINS`).
    """

    name = "box"

    def __init__(self, lo: ArrayLike = (-4.0, -9.0, 17.0), hi: ArrayLike = (7.0, 9.0, 23.5),
                 gains: ArrayLike = control.THESIS_BOX_GAINS):
        self.lo = np.asarray(lo, dtype=np.float64)
        self.hi = np.asarray(hi, dtype=np.float64)
        self.gains = np.asarray(gains, dtype=np.float64)
        self.state: dict[str, Any] = {}
        self._cmd = np.zeros((2, control.CMD_WIDTH))

    def reset(self) -> None:
        pass

    def command(self, sense) -> NDArray[np.float64]:
        control.box_command(self.lo, self.hi, self.gains, sense.t1, sense.t2, self._cmd)
        return self._cmd

    def scene(self) -> dict[str, Any]:
        return {"name": self.name, "box": {"lo": self.lo.tolist(), "hi": self.hi.tolist()}}


def _linkage_qpos(design: PenDesign, t1: NDArray[np.float64], t2: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """qpos of both linkages with their tips at t1, t2 (the pen's joint is left at home): IK + elbows."""
    from isocull.haptics import mjmodel
    from isocull.haptics.pen import joints_from_tips

    q = np.empty(6)
    if joints_from_tips(design.geometry(), t1, t2, q) > 0.0:
        return None
    h = design.l4_sign * design.l4
    e1 = mjmodel._planar_passive(design, q, t1[0], float(np.hypot(t1[1] + design.l6, t1[2] - h)), 0)
    e2 = mjmodel._planar_passive(design, q, -t2[0], float(np.hypot(t2[1] - design.l6, t2[2] - h)), 1)
    return np.array([q[0], q[1], e1[0], q[2], e1[1], q[3], q[4], e2[0], q[5], e2[1]])


def linkage_weight_forces(dev: SimulatedPen, t1: ArrayLike, t2: ArrayLike, eps: float = 1e-4) -> NDArray[np.float64]:
    """(2, 3) the force at each tip (N) that holds *that pantograph alone* against gravity (§8.4:
    "computed individually for each pantograph while the gravity of the handle itself is
    neglected"): f_p = ∇_{t_p} U_p, U_p = M_p g y_p the potential of linkage p's links, motors and
    counterbalance (MuJoCo's subtree mass and centre of mass of its waist body), by central
    differences of the tip position (ε cm)."""
    import mujoco

    m, d = dev.model, dev._scratch
    design = dev.design
    tips = [np.asarray(t1, dtype=np.float64), np.asarray(t2, dtype=np.float64)]
    roots = [m.body(f"waist{p}").id for p in (1, 2)]
    g = -float(m.opt.gravity[1])
    out = np.zeros((2, 3))
    base = _linkage_qpos(design, *tips)
    if base is None:
        raise ValueError(f"tips {tips[0].tolist()}, {tips[1].tolist()} are out of reach")
    nq = base.size
    for p in range(2):
        for a in range(3):
            u = []
            for sgn in (1.0, -1.0):
                tt = [tips[0].copy(), tips[1].copy()]
                tt[p][a] += sgn * eps
                qp = _linkage_qpos(design, *tt)
                d.qpos[:nq] = qp
                mujoco.mj_kinematics(m, d)
                mujoco.mj_comPos(m, d)
                u.append(m.body_subtreemass[roots[p]] * g * d.subtree_com[roots[p], 1])
            out[p, a] = (u[0] - u[1]) / (2 * eps * 0.01)  # J per m → N
    return out


@functools.lru_cache(maxsize=8)
def _gravity_cached(design: PenDesign) -> tuple[tuple[tuple[float, ...], ...], tuple[tuple[float, ...], ...]]:
    dev = SimulatedPen(design, encoder_counts=0)
    poses = workspace_poses(tilt_deg=20.0, n=3)
    samples = np.array([np.r_[design.tips(c, a)[0], design.tips(c, a)[1]] for c, a in poses])
    g, ref = control.fit_gravity(lambda t1, t2: linkage_weight_forces(dev, t1, t2), samples)
    return tuple(map(tuple, np.asarray(g))), tuple(map(tuple, np.asarray(ref)))


def gravity_fit(design: PenDesign = PenDesign()) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """§8.4's gravity compensation for a design: (coefficients (2, 4), reference (2, 2)) for
    :class:`~isocull.haptics.control.ControllerParams`: per pantograph, its own weight at its tip
    (:func:`linkage_weight_forces`; the pen's weight is neglected, as in the thesis), fitted by
    least squares — j force linear in k, k force linear in j — over Table 8.1's workspace (27
    centres × 5 pen axes up to 20° of tilt)."""
    g, ref = _gravity_cached(design)
    return np.array(g), np.array(ref)


class Record:
    """Per-tick samples of a :class:`Simulation` (lists while running, arrays from :meth:`arrays`)."""

    FIELDS = ("t", "t1", "t2", "true_t1", "true_t2", "tau", "f1", "f2", "hand_force", "hand_target", "mask",
              "fault", "energy")

    def __init__(self) -> None:
        self.data: dict[str, list] = {k: [] for k in self.FIELDS}

    def add(self, **values: Any) -> None:
        for k, v in values.items():
            self.data[k].append(np.array(v, dtype=np.float64, copy=True))

    def arrays(self) -> dict[str, NDArray[np.float64]]:
        return {k: np.array(v) for k, v in self.data.items() if v}


class Simulation:
    """Device + controller + environment + hand at 1 kHz (the loop in the module docstring).

    Args:
        env: an environment name ("pencil", "scalpel", "excavator", "box"), an environment object,
            or None (free space).
        design: the pen (default: Table 7.6's optimum).
        params: controller settings (default: :class:`~isocull.haptics.control.ControllerParams`
            with the fitted gravity compensation unless ``gravity_compensation`` is False).
        hand_stiffness, hand_damping: the hand's grip, N/cm and N·s/cm (a relaxed pencil grip);
            ``hand_rot_stiffness`` (N·cm/rad) also holds the pen's tilt.
        device: a :class:`~isocull.haptics.device.Device` to use instead of a new
            :class:`SimulatedPen` (it must then carry the hand itself).
        record: keep per-tick samples (:attr:`record`).
    """

    def __init__(self, env: Any = "pencil", design: PenDesign = PenDesign(), *,
                 params: control.ControllerParams | None = None, gravity_compensation: bool = True,
                 hand_stiffness: float = 2.0, hand_damping: float = 0.02, hand_rot_stiffness: float = 30.0,
                 hand_rot_damping: float = 0.3, device: Any = None, record: bool = False, **device_options: Any):
        self.env_name = env if isinstance(env, str) else getattr(env, "name", type(env).__name__)
        self.env = _make_env(env)
        self.design = design
        if params is None:
            if gravity_compensation:
                g, ref = gravity_fit(design)
                params = control.ControllerParams(gravity=tuple(map(tuple, g)), gravity_ref=tuple(map(tuple, ref)))
            else:
                params = control.ControllerParams()
        self.params = params
        self._p = params.to_array()
        self._geo = design.geometry()
        self._hand_k = (float(hand_stiffness), float(hand_damping), float(hand_rot_stiffness), float(hand_rot_damping))
        self.target_centre = np.array(HOME, dtype=np.float64)
        self.target_axis = _J.copy()
        self.engaged = True
        self._held: tuple[Any, Any] = (self.target_centre, self.target_axis)
        self.hand = Hand(lambda t: self._held, stiffness=hand_stiffness, damping=hand_damping,
                         rot_stiffness=hand_rot_stiffness, rot_damping=hand_rot_damping)
        self.device = device if device is not None else SimulatedPen(design, hand=self.hand, **device_options)
        self.script: Callable[[float], Any] | None = None
        self.keep = record
        self.reset()

    # -- the hand's target -----------------------------------------------------------------------
    def _target(self, t: float):
        if self.script is not None:
            out = self.script(t)
            if isinstance(out, tuple) and len(out) == 3:  # (centre, axis, engaged)
                c, a, e = out
                self._engage(bool(e))
                return np.asarray(c, float), np.asarray(a, float)
            return out
        return self.target_centre, self.target_axis

    def _engage(self, engaged: bool) -> None:
        if engaged != self.engaged:
            self.engaged = engaged
            k = self._hand_k if engaged else (0.0, 0.0, 0.0, 0.0)
            self.hand.stiffness, self.hand.damping, self.hand.rot_stiffness, self.hand.rot_damping = k

    def set_hand(self, centre: ArrayLike, axis: ArrayLike | None = None, engaged: bool = True) -> None:
        """Move the hand's target (cm; axis: the pen direction it holds, default vertical)."""
        c = np.asarray(centre, dtype=np.float64)
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise ValueError(f"hand centre must be 3 finite numbers (cm), got {np.asarray(centre).tolist()}")
        a = _J if axis is None else np.asarray(axis, dtype=np.float64)
        n = float(np.linalg.norm(a)) if a.shape == (3,) else 0.0
        if not np.isfinite(n) or n == 0.0:
            raise ValueError(f"hand axis must be a non-zero 3-vector, got {np.asarray(axis).tolist()}")
        self.target_centre, self.target_axis = c, a / n
        self._held = (c, a / n)
        self._engage(bool(engaged))

    # -- running ---------------------------------------------------------------------------------
    def reset(self, centre: ArrayLike = HOME, axis: ArrayLike = _J) -> None:
        """Pen at rest at a pose (time 0), the environment reset, the hand's target there."""
        q = self.device.reset(centre, axis)
        if self.env is not None:
            self.env.reset()
        q_read, t = self.device.read()
        self.state = control.init(self._p, self._geo, q_read, t - self.device.period)
        self.set_hand(centre, axis, self.engaged)
        self.record = Record()
        self._free = np.zeros((2, control.CMD_WIDTH))
        self.f = np.zeros((2, 3))
        self.tau = np.zeros(6)
        self.sense = None
        self._q0 = q

    def reaction(self) -> NDArray[np.float64]:
        """(2, 3) the reaction force at each tip this cycle (N): the commanded force less the gravity compensation."""
        return self.state.f_prev - control.gravity_forces(self._p, self.state.tips)

    def tick(self) -> None:
        """One control period: the hand's target for this period, then the loop of the module docstring."""
        dev = self.device
        q, t = dev.read()
        self._held = self._target(t)
        env = self.env
        if isinstance(env, StiffBox):  # one compiled call: measure + box_command + actuate
            self.state, tau = control.step(self.state, self._p, self._geo, q, t, env.lo, env.hi, env.gains)
            sense = None
            cmd = None
        else:
            self.state, sense = control.measure(self.state, self._p, self._geo, q, t)
            cmd = env.command(sense) if env is not None else self._free
            self.state, tau = control.actuate(self.state, self._p, cmd)
        dev.write(tau)
        self.sense, self.tau = sense, tau
        if self.keep:
            self.f = self.reaction()
            if cmd is None:
                sense = control.Sense(t, self.state.tips[0], self.state.tips[1], self.state.vel[0], self.state.vel[1])
                cmd = env.command(sense)
            ps = dev.pen_state() if hasattr(dev, "pen_state") else None
            self.record.add(t=t, t1=sense.t1, t2=sense.t2, true_t1=ps.t1 if ps else sense.t1,
                            true_t2=ps.t2 if ps else sense.t2, tau=dev.applied_torques() if ps else tau,
                            f1=self.f[0], f2=self.f[1], hand_force=self.hand.force,
                            hand_target=np.asarray(self._held[0]), mask=cmd[:, 3:6], fault=self.state.fault,
                            energy=self.hand.energy_into_hand())
        dev.advance()

    def advance(self, seconds: float) -> None:
        """Run the loop for ``seconds`` of simulated time."""
        for _ in range(int(round(seconds / self.device.period))):
            self.tick()

    def run_script(self, script: Callable[[float], Any], duration: float) -> dict[str, NDArray[np.float64]]:
        """Drive the hand by ``script`` (t → (centre, axis) or (centre, axis, engaged)) for ``duration``
        s from the current state, recording every tick; returns the record's arrays."""
        self.script, self.keep = script, True
        try:
            self.advance(duration)
        finally:
            self.script = None
        return self.record.arrays()

    def snapshot(self) -> dict[str, Any]:
        """The viewer's frame (JSON-able): time, tips, centre and axis (cm), reaction forces (N), scene."""
        dev = self.device
        if hasattr(dev, "pen_state"):
            ps = dev.pen_state()
            t1, t2 = ps.t1, ps.t2
        else:
            t1, t2 = self.state.tips[0], self.state.tips[1]
        self.f = self.reaction()
        c = 0.5 * (t1 + t2)
        a = (t2 - t1) / max(float(np.linalg.norm(t2 - t1)), 1e-12)
        scene = self.env.scene() if self.env is not None else {}
        return {"t": float(getattr(dev, "time", self.state.t_prev)), "t1": t1.tolist(), "t2": t2.tolist(), "centre": c.tolist(), "axis": a.tolist(),
                "f1": self.f[0].tolist(), "f2": self.f[1].tolist(), "f": (self.f[0] + self.f[1]).tolist(),
                "hand": {"centre": self.target_centre.tolist(), "engaged": self.engaged},
                "fault": int(self.state.fault), "scene": scene}


def _make_env(env: Any):
    if env is None or not isinstance(env, str):
        return env
    if env == "box":
        return StiffBox()
    from isocull.haptics.environments import make_environment

    return make_environment(env)
