"""§8.6's stiff virtual box: the hard-contact test's environment, a compiled force law.

The box's interior [lo, hi] holds the tips; a tip outside the interior on an axis penetrates that
wall and gets x_e = clamp(x, lo, hi) − x with mask 1 on that axis, both tips with the same PD+B
gains (§8.6: :data:`~isocull.haptics.protocol.STIFF_BOX`), braking on, no extra force. The
command is filled by the compiled :func:`box_command` (also called inside
:func:`box_cycle`, the box's compiled hook, which :func:`isocull.haptics.bench.step` times), so :class:`StiffBox` is an
:class:`~isocull.haptics.protocol.Environment` like the pencil, the scalpel and the excavator.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from isocull.haptics.control import actuate, measure
from isocull.haptics.protocol import CMD_BRAKE, CMD_FEXT, CMD_KP_H, CMD_MASK, CMD_WIDTH, CMD_XE, THESIS_BOX_GAINS, Sense

__all__ = ["StiffBox", "box_command", "box_cycle"]


@njit(cache=True, error_model="numpy")
def box_command(lo, hi, gains, t1, t2, cmd):
    """§8.6's stiff virtual box: fill ``cmd`` (2, 16) for tips t1, t2 inside the box [lo, hi] (cm).

    A tip outside the interior on an axis penetrates that wall: x_e = clamp(x, lo, hi) − x and
    mask 1 on that axis (else 0). ``gains`` = (Kp_h, Kp_v, Kd_h, Kd_v, Kb_h, Kb_v) for both tips
    (``THESIS_BOX_GAINS``: §8.6's values); braking enabled; no extra force.
    """
    for i in range(2):
        t = t1 if i == 0 else t2
        for a in range(3):
            x = t[a]
            c = min(max(x, lo[a]), hi[a])
            cmd[i, CMD_XE + a] = c - x
            cmd[i, CMD_MASK + a] = 1.0 if c != x else 0.0
            cmd[i, CMD_FEXT + a] = 0.0
        for k in range(6):
            cmd[i, CMD_KP_H + k] = gains[k]
        cmd[i, CMD_BRAKE] = 1.0


@njit(cache=True, error_model="numpy")
def box_cycle(state, p, geo, q, t, lo, hi, gains):
    """One full fast cycle against the box in one compiled call: :func:`~isocull.haptics.control.measure`,
    :func:`box_command`, :func:`~isocull.haptics.control.actuate` — the same operations as the three calls
    (so the same numbers), without two round trips of the controller's state through Python.

    Returns:
        (new state, tau (6,) N·cm).
    """
    state, sense = measure(state, p, geo, q, t)
    cmd = np.zeros((2, CMD_WIDTH))
    box_command(lo, hi, gains, sense.t1, sense.t2, cmd)
    return actuate(state, p, cmd)


class StiffBox:
    """§8.6's stiff virtual box: interior [lo, hi] (cm), PD+B gains (Kp_h, Kp_v, Kd_h, Kd_v, Kb_h, Kb_v).

    Default: the interior x ∈ [−4, 7], y ∈ [−9, 9], z ∈ [17, 23.5] cm around the home pose, so the
    bottom tip (pencil lead, at y = −7 at home) meets the floor 2 cm below home and the bottom,
    back (−z, away from the user) and left (−x) walls meet in a corner within reach; the thesis's
    gains (:data:`~isocull.haptics.protocol.THESIS_BOX_GAINS`).
    """

    name = "box"

    def __init__(self, lo: ArrayLike = (-4.0, -9.0, 17.0), hi: ArrayLike = (7.0, 9.0, 23.5),
                 gains: ArrayLike = THESIS_BOX_GAINS):
        self.lo = np.asarray(lo, dtype=np.float64)
        self.hi = np.asarray(hi, dtype=np.float64)
        self.gains = np.asarray(gains, dtype=np.float64)
        self._cmd = np.zeros((2, CMD_WIDTH))

    @property
    def state(self) -> dict[str, Any]:
        """Nothing to show beyond the walls: an empty dict."""
        return {}

    def reset(self) -> None:
        """The box has no state."""

    def command(self, sense: Sense) -> NDArray[np.float64]:
        """One 1 kHz cycle: :func:`box_command` for the sensed tips (the array is reused each cycle)."""
        box_command(self.lo, self.hi, self.gains, sense.t1, sense.t2, self._cmd)
        return self._cmd

    def cycle(self, state, p: NDArray[np.float64], geo: NDArray[np.float64], q: NDArray[np.float64], t: float):
        """The controller's whole cycle against the box as one compiled call (:func:`box_cycle`): the
        environment's compiled hook, which :class:`~isocull.haptics.loop.Controller` uses when an environment
        has one (chosen when the controller is made, not per tick)."""
        return box_cycle(state, p, geo, q, t, self.lo, self.hi, self.gains)

    def scene(self) -> dict[str, Any]:
        """The box's bounds, for a viewer."""
        return {"name": self.name, "box": {"lo": self.lo.tolist(), "hi": self.hi.tolist()}}
