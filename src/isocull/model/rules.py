"""The search rules: what "the optimum" of a study is, written once for every search (§5.2).

Culling (:mod:`isocull.search.culling`), the exhaustive search, the Ray backend and the compiled
engine (:mod:`isocull.engine`) all decide with these functions, which is why culling returns
exactly what an exhaustive grid search does:

* the index kinds (:class:`IndexKind`): the GII (3.6) and the two local (minimax) indices of
  §5.2.2 — the inverse condition number and the inertia index 1/(1 + σ_max);
* the value of a design from its workspace extremes (:func:`design_value`): the GII is
  min σ_min / max σ_max, 0 when min σ_min = 0 (singular or unreachable somewhere);
* the bound of a design from its running bounds (:func:`ratio_bound`) and the tie rule
  (:func:`worse`): a design whose bound equals ŝ survives only with a smaller index than the
  incumbent's, so the smallest-index optimum wins;
* the running extremes of a workspace search (:data:`WS_START`, :func:`merge_extremes`):
  x̲ is the least (v0, far, pose) and x̃ (GII) the least (−v1, pose), minima of total orders, so
  the records of any pose ranges combine in any order to the whole search's;
* the truncation test's value of a partial search (:func:`early_value`, §5.5).

:func:`ratio_bound` and :func:`worse` are compiled (the engine's design sweep inlines them) and
callable from Python as they are.
"""

from __future__ import annotations

import enum
import math

import numpy as np
from numba import njit

__all__ = ["INDEX_GII", "INDEX_INERTIA", "INDEX_INVCOND", "IndexKind", "WS_START", "design_value", "early_value",
           "merge_extremes", "ratio_bound", "worse"]


class IndexKind(enum.IntEnum):
    """The index a study optimizes (its ``index`` key)."""

    GII = 0  #: min σ_min / max σ_max over the workspace, (3.6)
    INVCOND = 1  #: min over the workspace of 1/κ = σ_min/σ_max (minimax culling, §5.2.2)
    INERTIA = 2  #: min over the workspace of 1/(1 + σ_max) (minimax culling, the inertia index of §5.3)

    @property
    def label(self) -> str:
        """The study file's name of the index."""
        return _LABELS[self]

    @classmethod
    def parse(cls, name: str) -> "IndexKind":
        return {v: k for k, v in _LABELS.items()}[name]


_LABELS = {IndexKind.GII: "gii", IndexKind.INVCOND: "inverse-condition", IndexKind.INERTIA: "inertia"}

#: Plain ints for compiled code (Numba folds module-level ints into constants).
INDEX_GII = int(IndexKind.GII)
INDEX_INVCOND = int(IndexKind.INVCOND)
INDEX_INERTIA = int(IndexKind.INERTIA)

#: The extremes (lo, i_lo, far, hi, i_hi) before any pose: the start of every workspace search.
WS_START = (math.inf, -1, 0.0, -math.inf, -1)


@njit(cache=True, inline="always")
def ratio_bound(u, l):
    """Upper bound of a GII from a σ_min upper bound u and a σ_max lower bound l (5.6)/(5.11)."""
    if u <= 0.0:
        return 0.0
    if l <= 0.0:
        return math.inf
    return np.float64(u) / np.float64(l)


@njit(cache=True, inline="always")
def worse(value, d, s_hat, inc):
    """True if a design with (bound) value ``value`` and index d cannot beat the incumbent (ŝ, inc): (5.7)/(5.19)
    with the tie rule (equal values: the smaller index wins)."""
    return value < s_hat or (value == s_hat and d > inc)


@njit(cache=True, inline="always")
def design_value(kind, lo, hi):
    """The index of a design from its workspace extremes: GII min σ_min / max σ_max (3.6), 0 when either is
    not positive; a local index: its minimum ``lo``."""
    if kind != INDEX_GII:
        return lo
    return (lo / hi) if (lo > 0.0 and hi > 0.0) else 0.0


def early_value(kind: int, lo: float, hi: float) -> float:
    """The truncation test's value of a partial search (§5.5): min σ_min / max σ_max so far (GII), else lo.

    A bound from above on the design's value (the rest of the workspace can only lower it)."""
    if kind != INDEX_GII:
        return lo
    if hi > 0.0:
        return ratio_bound.py_func(lo, hi)
    return 0.0 if lo <= 0.0 else math.inf


def merge_extremes(e: tuple, r, gii: bool = True) -> tuple:
    """The extremes e = (lo, i_lo, far, hi, i_hi) combined with another range's record r (its first five
    entries in the same order): the least (lo, far, pose) and, for the GII, the greatest (hi, −pose)."""
    lo, i_lo, far, hi, i_hi = e
    v0, x0, fk, v1, x1 = r[0], r[1], r[2], r[3], r[4]
    if v0 < lo or (v0 == lo and (fk < far or (fk == far and x0 < i_lo))):
        lo, i_lo, far = v0, x0, fk
    if gii and (v1 > hi or (v1 == hi and x1 < i_hi)):
        hi, i_hi = v1, x1
    return lo, i_lo, far, hi, i_hi
