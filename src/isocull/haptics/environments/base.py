"""What every virtual environment of §8.5 shares: a rigid bounding box, the reset button, point
trails (pencil marks, cuts, trenches), scripted hand paths and a kinematic dry run.

The environments sit in the equivalent-impedance block Z_e of Fig 8.8: each 1 kHz cycle of the
fast loop (§8.4) they receive the two tip positions and filtered velocities
(:class:`~isocull.haptics.protocol.Sense`) and return, per tip, a desired position error
x_e = x_d − x on the axes in contact with a stiff surface, the PD+B gains to render it with, and
an extra force f_ext (friction, damping, springs, digging) added as is — the command layout of
:mod:`isocull.haptics.protocol`. The controller turns it into f = Kp·x_e − Kd·v on the contact
axes, plus a braking pulse −Kb·v on the cycle a contact starts [64], plus f_ext
(:func:`~isocull.haptics.control.pd_b_force`, the one PD+B law; :func:`dry_run` calls it too).

Frame and units (those of :mod:`isocull.haptics.pen`): cm, N, s; the base frame's j (index 1) is
vertical, x (0) and z (2) horizontal; z grows away from the device base toward the user, so the
*front* of a box is its +z side and its *left* is −x. Row 0 of a command is the bottom tip t1
(the pencil lead, the scalpel blade), row 1 the top tip t2 (the eraser, the scalpel handle).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from isocull.haptics.control import ControllerParams, pd_force
from isocull.haptics.protocol import CMD_FEXT, CMD_MASK, CMD_WIDTH, CMD_XE, MASK, Environment, Sense
from isocull.haptics.trace import Trace

__all__ = ["BoundingBox", "PointTrail", "ResetButton", "Script", "as_xyz", "dry_run", "merge_contact"]


def as_xyz(a: Any) -> list[float]:
    """Three floats from a (3,) array (fast path) or any 3-sequence."""
    if type(a) is np.ndarray:
        return a.tolist()
    return [float(a[0]), float(a[1]), float(a[2])]


def merge_contact(cmd: NDArray[np.float64], row: int, axis: int, xe: float) -> None:
    """Mark ``axis`` of ``row`` in contact with error ``xe``; of two contacts on one axis the
    deeper (larger |x_e|) wins."""
    if cmd[row, CMD_MASK + axis] == 0.0 or abs(xe) > abs(cmd[row, CMD_XE + axis]):
        cmd[row, CMD_XE + axis] = xe
    cmd[row, CMD_MASK + axis] = 1.0


class BoundingBox:
    """An axis-aligned rigid box whose interior [lo, hi] holds the tool (§8.5.1, §8.5.2).

    Args:
        lo: the interior's lower corner (cm).
        hi: the interior's upper corner (cm).
    """

    def __init__(self, lo: ArrayLike, hi: ArrayLike) -> None:
        lo_, hi_ = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        if lo_.shape != (3,) or hi_.shape != (3,) or not np.all(hi_ > lo_):
            raise ValueError(f"a box needs lo < hi on three axes, got {lo_.tolist()} {hi_.tolist()}")
        self.lo: tuple[float, float, float] = tuple(lo_.tolist())  # type: ignore[assignment]
        self.hi: tuple[float, float, float] = tuple(hi_.tolist())  # type: ignore[assignment]

    def error(self, x: float, y: float, z: float) -> tuple[float, float, float]:
        """Per axis x_e = x_d − x back to the interior: > 0 below ``lo``, < 0 above ``hi``, 0 inside;
        its magnitude is the penetration depth into that wall."""
        lo, hi = self.lo, self.hi
        ex = lo[0] - x if x < lo[0] else (hi[0] - x if x > hi[0] else 0.0)
        ey = lo[1] - y if y < lo[1] else (hi[1] - y if y > hi[1] else 0.0)
        ez = lo[2] - z if z < lo[2] else (hi[2] - z if z > hi[2] else 0.0)
        return ex, ey, ez

    def write(self, cmd: NDArray[np.float64], row: int, x: float, y: float, z: float) -> tuple[float, float, float]:
        """Write this box's contacts of the point (x, y, z) into ``row``; returns :meth:`error`."""
        e = self.error(x, y, z)
        for axis in range(3):
            if e[axis] != 0.0:
                merge_contact(cmd, row, axis, e[axis])
        return e

    def to_dict(self) -> dict[str, list[float]]:
        return {"lo": list(self.lo), "hi": list(self.hi)}


class ResetButton:
    """The reset button of §8.5.1: a square block standing on the floor of a box.

    From the side it is a hard surface (a wall on the face the tip came through); from the top it
    is a compliant linear spring, f = k·d at depression d, whose constant drops discontinuously
    from ``k_press`` to ``k_click`` once the button is fully depressed (d ≥ ``travel``) — the
    positive click of Massie and Salisbury [48]: force against depth has a downward jump there.
    Pressing it fully fires ``on_click`` once (it re-arms when the depression falls below
    ``release``); past ``bottom`` it bottoms out on a hard stop. Only the open faces, +x
    (``x_hi``) and −z (``z_lo``), can be reached from the side: the button sits in the box's front
    (+z) left (−x) corner, against its walls.

    Args:
        x_lo, x_hi, z_lo, z_hi: the footprint (cm).
        floor: the floor height it stands on (cm).
        height: its rest height above the floor (cm).
        travel: the depression of the click (cm).
        bottom: the depression of the hard stop (cm), > ``travel``.
        k_press: the spring constant before the click (N/cm).
        k_click: the spring constant after it (N/cm), < ``k_press``.
        release: the depression below which it re-arms (cm).
        on_click: called when the button clicks.
    """

    def __init__(self, x_lo: float, x_hi: float, z_lo: float, z_hi: float, floor: float, *, height: float = 1.0,
                 travel: float = 0.5, bottom: float = 0.7, k_press: float = 2.0, k_click: float = 0.8,
                 release: float = 0.2, on_click: Callable[[], None] | None = None) -> None:
        if not (0 < release < travel < bottom < height and 0 < k_click < k_press):
            raise ValueError("a button needs 0 < release < travel < bottom < height and 0 < k_click < k_press")
        self.x_lo, self.x_hi, self.z_lo, self.z_hi = x_lo, x_hi, z_lo, z_hi
        self.floor, self.height, self.top = floor, height, floor + height
        self.travel, self.bottom, self.release = travel, bottom, release
        self.k_press, self.k_click = k_press, k_click
        self.on_click = on_click
        self.reset()

    def reset(self) -> None:
        """Back to rest: up, armed, no contact, no clicks counted."""
        #: current depression of the cap (cm)
        self.depth = 0.0
        #: True from the click until the button rises past ``release``
        self.latched = False
        #: "free", "top" (pressing) or "side" (against a side face)
        self.mode = "free"
        self._face = 0  # side contact: 0 → the +x face, 2 → the −z face
        self._prev: tuple[float, float, float] | None = None
        #: how many times it has clicked
        self.clicks = 0

    def spring_force(self, d: float) -> float:
        """The upward spring force (N) at depression ``d`` (cm): k_press·d before the click,
        k_click·d from it on (the discontinuous drop of [48])."""
        if d <= 0.0:
            return 0.0
        return (self.k_press if d < self.travel else self.k_click) * d

    def write(self, cmd: NDArray[np.float64], row: int, x: float, y: float, z: float) -> bool:
        """Render the button for the tip at (x, y, z) into ``row``; True on the cycle it clicks."""
        prev, self._prev = self._prev, (x, y, z)
        if not (self.x_lo <= x <= self.x_hi and self.z_lo <= z <= self.z_hi):
            self.mode, self.depth = "free", 0.0
            self.latched = False
            return False
        if self.mode == "free":
            if y >= self.top or (prev is not None and prev[1] >= self.top):
                self.mode = "top"
            else:
                self.mode = "side"
                if prev is not None and prev[0] > self.x_hi:
                    self._face = 0
                elif prev is not None and prev[2] < self.z_lo:
                    self._face = 2
                else:
                    self._face = 0 if self.x_hi - x < z - self.z_lo else 2
        if self.mode == "side":
            if y >= self.top:
                self.mode = "top"
            else:
                if self._face == 0:
                    merge_contact(cmd, row, 0, self.x_hi - x)
                else:
                    merge_contact(cmd, row, 2, self.z_lo - z)
                return False
        d = self.top - y
        self.depth = min(max(d, 0.0), self.bottom)
        if d <= 0.0:
            if self.latched and self.depth < self.release:
                self.latched = False
            return False
        cmd[row, CMD_FEXT + 1] += self.spring_force(d)
        if d > self.bottom:
            merge_contact(cmd, row, 1, self.top - self.bottom - y)
        clicked = False
        if not self.latched and d >= self.travel:
            self.latched, clicked = True, True
            self.clicks += 1
            if self.on_click is not None:
                self.on_click()
        elif self.latched and d < self.release:
            self.latched = False
        return clicked

    def to_dict(self) -> dict[str, Any]:
        return {"footprint": [self.x_lo, self.x_hi, self.z_lo, self.z_hi], "floor": self.floor,
                "height": self.height, "travel": self.travel, "bottom": self.bottom, "depth": self.depth,
                "pressed": self.latched, "clicks": self.clicks, "mode": self.mode}


class PointTrail:
    """Points (x, y, z, w) grouped in strokes, with erasing: pencil marks, cuts, trenches.

    Storage is preallocated (it doubles when full, rarely); ``w`` is what the point carries (the
    pressing depth, the cut depth, …). Erased points are dropped from the strokes they split.
    """

    def __init__(self, capacity: int = 4096, spacing: float = 0.02) -> None:
        self.spacing = spacing
        self._p = np.zeros((capacity, 4))
        self._stroke = np.zeros(capacity, dtype=np.int64)
        self._alive = np.zeros(capacity, dtype=bool)
        self.clear()

    def clear(self) -> None:
        """Remove every point."""
        self.n = 0
        self._n_alive = 0
        self._alive[:] = False
        self._n_stroke = 0
        self._open = False
        self._last = (math.inf, math.inf, math.inf)

    def end_stroke(self) -> None:
        """The tool left the surface: the next point starts a new stroke."""
        self._open = False

    def add(self, x: float, y: float, z: float, w: float) -> None:
        """Extend the current stroke (or start one) by (x, y, z) if it is at least ``spacing``
        from the last point."""
        lx, ly, lz = self._last
        if self._open and (x - lx) ** 2 + (y - ly) ** 2 + (z - lz) ** 2 < self.spacing ** 2:
            return
        if not self._open:
            self._open = True
            self._n_stroke += 1
        if self.n == len(self._p):
            cap = 2 * self.n
            self._p = np.resize(self._p, (cap, 4))
            self._stroke = np.resize(self._stroke, cap)
            self._alive = np.resize(self._alive, cap)
            self._alive[self.n:] = False
        i = self.n
        self._p[i, 0], self._p[i, 1], self._p[i, 2], self._p[i, 3] = x, y, z, w
        self._stroke[i] = self._n_stroke
        self._alive[i] = True
        self.n = i + 1
        self._n_alive += 1
        self._last = (x, y, z)

    def erase_near(self, x: float, z: float, radius: float) -> int:
        """Erase the points within ``radius`` of (x, z) horizontally; returns how many."""
        if self.n == 0:
            return 0
        p = self._p[:self.n]
        hit = ((p[:, 0] - x) ** 2 + (p[:, 2] - z) ** 2 < radius * radius) & self._alive[:self.n]
        k = int(np.count_nonzero(hit))
        if k:
            self._alive[:self.n] &= ~hit
            self._n_alive -= k
        return k

    @property
    def count(self) -> int:
        """How many points are left."""
        return self._n_alive

    def points(self) -> NDArray[np.float64]:
        """The points left, shape (m, 4)."""
        return self._p[:self.n][self._alive[:self.n]].copy()

    def strokes(self) -> list[NDArray[np.float64]]:
        """The polylines left, each (m, 4): a stroke is cut where points were erased."""
        out: list[NDArray[np.float64]] = []
        idx = np.flatnonzero(self._alive[:self.n])
        if idx.size == 0:
            return out
        breaks = np.flatnonzero((np.diff(idx) != 1) | (np.diff(self._stroke[idx]) != 0)) + 1
        for run in np.split(idx, breaks):
            out.append(self._p[run].copy())
        return out

    def to_list(self) -> list[list[list[float]]]:
        """The strokes as nested lists of (x, y, z, w), for JSON."""
        return [s.tolist() for s in self.strokes()]


# -- scripted hand paths and the kinematic dry run ------------------------------------------------
class Script:
    """A hand path t → (centre, axis) through keyframes, eased between them (zero velocity at
    each keyframe, smoothstep 3u² − 2u³), constant after the last.

    Args:
        keys: (t, centre, axis) keyframes with increasing t (s, cm, any non-zero vector).
    """

    def __init__(self, keys: Sequence[tuple[float, ArrayLike, ArrayLike]]) -> None:
        self.t = np.array([k[0] for k in keys], dtype=float)
        if self.t.size < 1 or np.any(np.diff(self.t) <= 0):
            raise ValueError("keyframe times must increase")
        self.c = np.array([k[1] for k in keys], dtype=float)
        a = np.array([k[2] for k in keys], dtype=float)
        self.a = a / np.linalg.norm(a, axis=1, keepdims=True)
        #: the time of the last keyframe (s)
        self.duration = float(self.t[-1])

    def __call__(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        i = int(np.searchsorted(self.t, t, side="right")) - 1
        if i < 0:
            return self.c[0].copy(), self.a[0].copy()
        if i >= len(self.t) - 1:
            return self.c[-1].copy(), self.a[-1].copy()
        u = (t - self.t[i]) / (self.t[i + 1] - self.t[i])
        s = u * u * (3.0 - 2.0 * u)
        c = self.c[i] + s * (self.c[i + 1] - self.c[i])
        a = self.a[i] + s * (self.a[i + 1] - self.a[i])
        return c, a / np.linalg.norm(a)


def dry_run(env: Environment, script: Callable[[float], tuple[ArrayLike, ArrayLike]], duration: float | None = None,
            dt: float = 1e-3, *, l8: float = 7.0, reset: bool = True,
            probe: Callable[[Environment], float] | None = None,
            rearm: float = ControllerParams().brake_rearm) -> Trace:
    """Move the tips along ``script`` directly (no device, no dynamics: an open-loop playback) and
    record what ``env`` says.

    Each cycle k (t = k·dt) the tips are t1 = c − l8·a, t2 = c + l8·a of the script's centre c
    and unit axis a; their velocities are backward finite differences (zero at k = 0); ``env``
    gets the :class:`Sense` and its command is turned into tip forces by the controller's PD+B
    law (:func:`~isocull.haptics.control.pd_force`, braking re-armed after ``rearm`` s out of
    contact, as :func:`~isocull.haptics.control.actuate` does).

    Args:
        env: the environment.
        script: t → (centre, axis), e.g. a :class:`Script`.
        duration: how long (s); default the script's ``duration``.
        dt: the cycle (s), 1 ms for the 1 kHz fast loop of §8.4.
        l8: half the pen length (cm).
        reset: reset ``env`` first.
        probe: called after each cycle, its value recorded (e.g. the number of marks).
        rearm: the braking pulse's re-arm time (s).

    Returns:
        The :class:`~isocull.haptics.trace.Trace`, one row per cycle: ``t`` (n,), the tips ``t1``,
        ``t2`` and velocities ``v1``, ``v2`` (n, 3), the commands ``cmd`` (n, 2, 16), their contact
        ``mask`` (n, 2, 3) bool, the tip forces ``force`` (n, 2, 3) and ``probe`` (n,) (zeros
        without a probe).
    """
    if duration is None:
        duration = float(getattr(script, "duration"))
    n = int(round(duration / dt))
    if reset:
        env.reset()
    ts = np.arange(n) * dt
    T1, T2, V1, V2 = (np.zeros((n, 3)) for _ in range(4))
    C = np.zeros((n, 2, CMD_WIDTH))
    F = np.zeros((n, 2, 3))
    P = np.zeros(n)
    prev_mask = np.zeros((2, 3))
    released = np.full((2, 3), 1e9)
    v = np.zeros((2, 3))
    for k in range(n):
        c, a = script(float(ts[k]))
        c = np.asarray(c, dtype=float)
        a = np.asarray(a, dtype=float)
        a = a / np.linalg.norm(a)
        T1[k], T2[k] = c - l8 * a, c + l8 * a
        if k:
            V1[k] = (T1[k] - T1[k - 1]) / dt
            V2[k] = (T2[k] - T2[k - 1]) / dt
        cmd = env.command(Sense(float(ts[k]), T1[k].copy(), T2[k].copy(), V1[k].copy(), V2[k].copy()))
        C[k] = cmd
        v[0], v[1] = V1[k], V2[k]
        F[k] = pd_force(cmd, v, prev_mask, released, rearm)
        prev_mask = cmd[:, MASK].copy()
        released = np.where(prev_mask > 0.5, 0.0, np.minimum(released + dt, 1e9))
        if probe is not None:
            P[k] = probe(env)
    return Trace({"t": ts, "t1": T1, "t2": T2, "v1": V1, "v2": V2, "cmd": C, "mask": C[:, :, MASK] > 0.5,
                  "force": F, "probe": P})
