"""The closed haptic loop of §8.4 (Fig 8.7), once: device, policy, record.

:func:`run` is the loop; every tick

    q, t = device.read()                                  encoders (4000 counts/rev, §8.2)
    tau = policy(q, t)                                    (or (tau, info): numbers to record)
    device.write(tau)
    row = sample(q, t, tau, info)                         what the trace keeps this tick
    device.advance()

on any :class:`~isocull.haptics.protocol.Device`. :class:`Controller` is §8.4's policy:

    state, sense = control.measure(state, p, geo, q, t)   DK, filtered velocity, 200 Hz Jacobians
    cmd = environment.command(sense)                      Fig 8.8's Z_e: PD+B terms and extra forces
    state, tau = control.actuate(state, p, cmd)           PD+B, gravity compensation, rate limit, Jᵀ, saturation

for any :class:`~isocull.haptics.protocol.Environment` (§8.5's pencil, scalpel, excavator or
§8.6's stiff box, :mod:`isocull.haptics.environments`) or none (free space).
:class:`isocull.haptics.sim.session.Simulation` runs a controller on a :class:`~isocull.haptics.sim.device.SimulatedPen`
(MuJoCo, imported when one is built) whose pen a :class:`~isocull.haptics.hand.Hand` drags
toward a target that a script, a test or the browser viewer sets. :func:`joint_pd_policy` is a
plain joint-space policy for device tests.

Gravity compensation (§8.4) is fitted once per design from the simulated pen's static holding
forces over Table 8.1's workspace (:func:`isocull.haptics.sim.weight.gravity_fit`).

Units: cm, s, N, N·cm.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from isocull.haptics import control
from isocull.haptics.protocol import CMD_WIDTH, Device, Environment, Sense
from isocull.haptics.trace import Recorder, Trace

__all__ = ["Controller", "device_sample", "joint_pd_policy", "run", "tick"]


Policy = Callable[[NDArray[np.float64], float], Any]
Sample = Callable[[NDArray[np.float64], float, NDArray[np.float64], dict[str, Any] | None], dict[str, Any]]


def tick(device: Device, policy: Policy, sample: Sample | None = None) -> dict[str, Any] | None:
    """One control period of the loop (module docstring); returns ``sample``'s row (None without one)."""
    q, t = device.read()
    out = policy(q, t)
    tau, info = out if isinstance(out, tuple) else (out, None)
    device.write(tau)
    row = None if sample is None else sample(q, t, tau, info)
    device.advance()
    return row


def device_sample(device: Device) -> Sample:
    """The default row of :func:`run`: ``t``, ``q`` (6,), ``tau`` (6,) as commanded; with a simulated
    device ``tips`` (2, 3), the true tips (cm); with a hand ``hand_force`` (3,) N and ``hand_torque``
    (3,) N·cm (the wrench of the last step before the tick); and each number the policy reported."""
    sim = hasattr(device, "pen_state")
    hand = getattr(device, "hand", None)

    def sample(q: NDArray[np.float64], t: float, tau: NDArray[np.float64], info: dict[str, Any] | None):
        row: dict[str, Any] = {"t": t, "q": q, "tau": tau}
        if sim:
            s = device.pen_state()  # type: ignore[attr-defined]
            row["tips"] = (s.t1, s.t2)
        if hand is not None:
            row["hand_force"], row["hand_torque"] = hand.force, hand.torque
        row.update(info or {})
        return row

    return sample


def run(device: Device, policy: Policy, duration: float, *, record: bool = True, sample: Sample | None = None,
        recorder: Recorder | None = None, after: Callable[[], None] | None = None) -> Trace:
    """Run §8.4's loop for ``duration`` s (``round(duration / period)`` ticks).

    Args:
        device: the device; policy: (q, t) → tau (N·cm) or (tau, info dict).
        record: keep a row per tick; sample: what a row holds (default :func:`device_sample`).
        recorder: add the rows to this one (a run continued over several calls).
        after: called after each tick's ``advance``.

    Returns:
        The :class:`~isocull.haptics.trace.Trace` of the rows so far (no columns without ``record``).
    """
    n = int(round(duration / device.period))
    rec = Recorder() if recorder is None else recorder
    keep = (sample or device_sample(device)) if record else None
    for _ in range(n):
        row = tick(device, policy, keep)
        if row is not None:
            rec.add(**row)
        if after is not None:
            after()
    return rec.trace()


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


class Controller:
    """§8.4's controller and an environment as a policy (q, t) → tau (module docstring).

    Args:
        env: an :class:`~isocull.haptics.protocol.Environment`, or None (free space).
        params: the controller's settings; geo: ``PenDesign.geometry()``.

    Attributes:
        state: the :class:`~isocull.haptics.control.ControllerState`; sense, cmd, tau: this
            cycle's :class:`~isocull.haptics.protocol.Sense`, command and torques.
    """

    def __init__(self, env: Environment | None, params: control.ControllerParams, geo: NDArray[np.float64]):
        self.env = env
        self.params = params
        self.p = params.to_array()
        self.geo = geo
        self._free = np.zeros((2, CMD_WIDTH))
        self._sense: Sense | None = None
        self._cmd: NDArray[np.float64] | None = self._free
        self._t = 0.0
        self.tau = np.zeros(6)
        # an environment with a compiled hook (``cycle``: measure, command and actuate in one compiled call, the
        # stiff box's) runs through it; decided here, once, so the tick has no branch on the environment
        self._hook = getattr(env, "cycle", None)
        self._step = self._generic if self._hook is None else self._compiled

    def start(self, q: ArrayLike, t: float) -> None:
        """The controller's state at joints q, time t (:func:`~isocull.haptics.control.init`)."""
        self.state = control.init(self.p, self.geo, q, t)

    def __call__(self, q: NDArray[np.float64], t: float) -> NDArray[np.float64]:
        return self._step(q, t)

    def _generic(self, q: NDArray[np.float64], t: float) -> NDArray[np.float64]:
        self.state, self._sense = control.measure(self.state, self.p, self.geo, q, t)
        self._cmd = self.env.command(self._sense) if self.env is not None else self._free
        self.state, self.tau = control.actuate(self.state, self.p, self._cmd)
        return self.tau

    def _compiled(self, q: NDArray[np.float64], t: float) -> NDArray[np.float64]:
        self.state, self.tau = self._hook(self.state, self.p, self.geo, q, t)
        self._sense, self._cmd, self._t = None, None, t
        return self.tau

    @property
    def sense(self) -> Sense | None:
        """This cycle's :class:`~isocull.haptics.protocol.Sense` (after a compiled hook: read off the state, as
        measure returns it)."""
        if self._sense is None and self._hook is not None and hasattr(self, "state"):
            s = self.state
            self._sense = Sense(self._t, s.tips[0].copy(), s.tips[1].copy(), s.vel[0].copy(), s.vel[1].copy())
        return self._sense

    @property
    def cmd(self) -> NDArray[np.float64]:
        """This cycle's command (2, CMD_WIDTH) (after a compiled hook: the environment's for :attr:`sense`)."""
        if self._cmd is None:
            self._cmd = self.env.command(self.sense).copy()
        return self._cmd

    def reaction(self) -> NDArray[np.float64]:
        """(2, 3) the reaction force at each tip this cycle (N): the commanded force less the gravity compensation."""
        return self.state.f_prev - control.gravity_forces(self.p, self.state.tips)
