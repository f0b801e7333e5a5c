"""What the haptic pen's layers agree on (§8.4, Figs 8.6–8.8); imports no MuJoCo and no numba.

* :class:`Device`: §8.4's hardware interface — read the six encoders, write six torques, advance
  one 1 kHz tick — implemented by the MuJoCo pen (:mod:`isocull.haptics.sim.device`) or a driver;
* :class:`Sense`: what the controller's sensing half hands a virtual environment each cycle;
* the **command**: a float64 (2, 16) array an environment returns, row :data:`BOTTOM` the bottom
  tip t1, row :data:`TOP` the top tip t2, columns ``CMD_*`` (:func:`empty_command`);
* :class:`Environment`: a §8.5 virtual environment, Fig 8.8's Z_e, as a force law
  ``command(sense) -> (2, 16)``;
* :class:`Gains`: one tip's PD+B gains, and :data:`STIFF_BOX`, §8.6's stiff-box gains.

Frame and units (those of :mod:`isocull.haptics.pen`): cm, N, s; the base frame's j (index 1) is
vertical, gravity −j; x (0) and z (2) horizontal.
"""

from __future__ import annotations

from dataclasses import astuple, dataclass
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["BOTTOM", "CMD_BRAKE", "CMD_FEXT", "CMD_KB_H", "CMD_KB_V", "CMD_KD_H", "CMD_KD_V", "CMD_KP_H", "CMD_KP_V",
           "CMD_MASK", "CMD_WIDTH", "CMD_XE", "Device", "Environment", "FEXT", "Gains", "MASK", "STIFF_BOX", "Sense",
           "THESIS_BOX_GAINS", "TOP", "XE", "empty_command"]

# -- the command: float64 (2, CMD_WIDTH), row 0 the bottom tip t1, row 1 the top tip t2 ------------
#: rows: the bottom tip t1 (pencil lead, scalpel blade) and the top tip t2 (eraser, handle)
BOTTOM, TOP = 0, 1
CMD_XE = 0  #: columns 0–2: position error x_e = x_d − x per base axis (cm; zero off contact)
CMD_MASK = 3  #: columns 3–5: contact mask per base axis (1.0: in contact, PD+B active)
CMD_KP_H = 6  #: proportional gain, horizontal axes i, k (N/cm)
CMD_KP_V = 7  #: proportional gain, vertical axis j (N/cm)
CMD_KD_H = 8  #: damping gain, horizontal (N·s/cm)
CMD_KD_V = 9  #: damping gain, vertical (N·s/cm)
CMD_KB_H = 10  #: braking gain, horizontal (N·s/cm)
CMD_KB_V = 11  #: braking gain, vertical (N·s/cm)
CMD_FEXT = 12  #: columns 12–14: extra force added as is (N): friction, tissue damping, buttons, loads
CMD_BRAKE = 15  #: 1.0: the braking pulse is enabled for this tip
CMD_WIDTH = 16  #: columns per row
#: the three-column blocks as slices: x_e, mask, f_ext
XE, MASK, FEXT = slice(CMD_XE, CMD_XE + 3), slice(CMD_MASK, CMD_MASK + 3), slice(CMD_FEXT, CMD_FEXT + 3)


def empty_command() -> NDArray[np.float64]:
    """A zero command (2, 16): no contact, no gains, no extra force, braking off (layout: ``CMD_*``)."""
    return np.zeros((2, CMD_WIDTH))


class Sense(NamedTuple):
    """What the fast loop knows each cycle (§8.4): the time stamp ``t`` (s), the tips ``t1`` (bottom),
    ``t2`` (top) in cm and their low-pass filtered finite-difference velocities ``v1``, ``v2`` in
    cm/s, each (3,). The controller's :func:`~isocull.haptics.control.measure` returns one (copies)."""

    t: float
    t1: Any
    t2: Any
    v1: Any
    v2: Any


@dataclass(frozen=True)
class Gains:
    """PD+B gains of one tip (Fig 8.8): Kp N/cm, Kd and Kb N·s/cm, horizontal / vertical; ``brake``
    enables the braking pulse [64]."""

    kp_h: float
    kp_v: float
    kd_h: float
    kd_v: float
    kb_h: float = 0.0
    kb_v: float = 0.0
    brake: bool = True

    def scaled(self, f: float, brake: bool | None = None) -> "Gains":
        """All gains times ``f`` (``brake`` kept unless given)."""
        return Gains(self.kp_h * f, self.kp_v * f, self.kd_h * f, self.kd_v * f, self.kb_h * f, self.kb_v * f,
                     self.brake if brake is None else brake)

    def as_tuple(self) -> tuple[float, float, float, float, float, float]:
        """(Kp_h, Kp_v, Kd_h, Kd_v, Kb_h, Kb_v): columns ``CMD_KP_H`` … ``CMD_KB_V`` in order."""
        return astuple(self)[:6]  # type: ignore[return-value]

    @classmethod
    def of(cls, gains: ArrayLike, brake: bool = True) -> "Gains":
        """Gains from a 6-sequence (Kp_h, Kp_v, Kd_h, Kd_v, Kb_h, Kb_v)."""
        g = [float(x) for x in np.asarray(gains, dtype=np.float64).reshape(6)]
        return cls(*g, brake=brake)

    def write(self, cmd: NDArray[np.float64], row: int) -> None:
        """Put these gains and the braking flag in row ``row`` of a command."""
        cmd[row, CMD_KP_H:CMD_KB_V + 1] = self.as_tuple()
        cmd[row, CMD_BRAKE] = 1.0 if self.brake else 0.0


#: §8.6: the stiff box, Kp 3 / 2.1 N/cm, Kd 0.05 / 0.02 N·s/cm, Kb 6 / 3 N·s/cm, braking on
STIFF_BOX = Gains(3.0, 2.1, 0.05, 0.02, 6.0, 3.0, True)
#: :data:`STIFF_BOX` as (Kp_h, Kp_v, Kd_h, Kd_v, Kb_h, Kb_v)
THESIS_BOX_GAINS = STIFF_BOX.as_tuple()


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


@runtime_checkable
class Environment(Protocol):
    """A §8.5 virtual environment as the fast loop sees it: a force law.

    ``command`` is called once per 1 kHz cycle and returns a (2, 16) command; ``state`` is
    readable at any time for display (marks, cuts, soil, button, …); ``scene`` is a JSON-able dict
    of the geometry and that state for a viewer; ``reset`` returns everything to the start.
    """

    name: str

    @property
    def state(self) -> Any: ...

    def reset(self) -> None: ...

    def command(self, sense: Sense) -> NDArray[np.float64]: ...

    def scene(self) -> dict[str, Any]: ...
