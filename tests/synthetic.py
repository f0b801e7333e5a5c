"""A synthetic robot for property tests of the engine.

Its matrices are cheap closed-form functions of three design parameters (a, b, c)
and a pose (u, v); the fixed parameter ``mode`` (a bit set, read at run time so one
compilation serves every problem) switches on pathologies:

=====  ==============================================================
bit    behaviour
=====  ==============================================================
1      non-smooth: |a − u| on the diagonal
2      discontinuous: off-diagonal entries jump with floor(3 (a + u))
4      unreachable region: poses outside a disc around (a, b) of radius c·k
8      ties: entries rounded to multiples of 1/4 (many exactly equal values)
16     NaN entries where u > k·a
32     singular everywhere along the line u = b (rank drop)
=====  ==============================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from numba import njit

from isocull.robots import MatrixSpec, RobotBase, register


@njit(cache=True)
def _fill(p, x, out, r, c):
    a, b, cc, mode, k = p[0], p[1], p[2], int(p[3]), p[4]
    u, v = x[0], x[1]
    if mode & 4:
        d = math.sqrt((u - a) ** 2 + (v - b) ** 2) - abs(cc) * k
        if d > 0.0:
            return d
    for i in range(r):
        for j in range(c):
            g = 0.5 * b * math.sin(cc * u * v + 1.3 * i + 0.7 * j) + 0.2 * k * a * (i - j) * v
            if i == j:
                g += 1.0 + a * math.cos(u + i) * 0.5 + 0.3 * cc
                if mode & 1:
                    g += abs(a - u)
            elif mode & 2:
                g *= math.floor(3.0 * (a + u))
            if mode & 32 and i == 0 and abs(u - b) < 1e-12:
                g = 0.0 if j == 0 else g
            if mode & 8:
                g = round(g * 4.0) / 4.0
            out[i, j] = g
    if mode & 32 and abs(u - b) < 1e-12:
        for j in range(c):
            out[0, j] = 0.0
    if mode & 16 and u > k * a:
        out[0, 0] = math.nan
    return 0.0


@njit(cache=True)
def _m2(p, x, out):
    return _fill(p, x, out, 2, 2)


@njit(cache=True)
def _m3(p, x, out):
    return _fill(p, x, out, 3, 3)


@njit(cache=True)
def _m6(p, x, out):
    return _fill(p, x, out, 6, 6)


@njit(cache=True)
def _m76(p, x, out):
    return _fill(p, x, out, 7, 6)


@register
@dataclass(frozen=True)
class Synthetic(RobotBase):
    a: float = 1.0
    b: float = 1.0
    c: float = 1.0
    mode: float = 0.0
    k: float = 1.0

    name: ClassVar[str] = "synthetic"
    pose: ClassVar[tuple[str, ...]] = ("u", "v")
    matrices: ClassVar[dict[str, MatrixSpec]] = {
        "m2": MatrixSpec(2, 2, _m2, "synthetic 2×2", "parallel"),
        "m3": MatrixSpec(3, 3, _m3, "synthetic 3×3", "parallel"),
        "m6": MatrixSpec(6, 6, _m6, "synthetic 6×6", "parallel"),
        "m76": MatrixSpec(7, 6, _m76, "synthetic 7×6 (redundant actuation)", "parallel"),
    }
