"""The engine's one boundary: :class:`EngineInputs`, everything the compiled tasks read of a problem.

A task receives one EngineInputs (a NamedTuple, so Numba types it as a record of arrays and
scalars) and the problem's :class:`~isocull._numba.shape.Shape`. :func:`inputs_of` builds it from a
:class:`~isocull.study.problem.Problem`; nothing else knows its layout. The scalars a pair's math
branches on are :class:`Flags`, a record of numbers passed by value (no reference counts per pair).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import typeof

from isocull._numba.shape import Shape
from isocull.model.scaling import FRAME_BASE

__all__ = ["INPUTS_TYPE", "EngineInputs", "Flags", "inputs_of", "shape_of"]


class Flags(NamedTuple):
    """The scalars of a problem that the per-pair math reads."""

    conv: int  #: normalization convention (:class:`~isocull.model.scaling.Convention`)
    m: int  #: matrix rows
    n: int  #: matrix columns
    index: int  #: :class:`~isocull.model.rules.IndexKind`
    augmented: int  #: 1: s'' (5.29) for unreachable poses of a local index
    rot_col: int  #: pose column of the end-effector frame's angle (−1: base frame)
    scaled: int  #: 1: the matrix is normalized
    diagonal: int  #: 1: T is diagonal
    frame: int  #: FRAME_BASE, FRAME_PLANAR or FRAME_SPATIAL (:mod:`isocull.model.scaling`)
    certificates: int  #: 1: decide threshold tests by certificates where they suffice
    tail: int  #: start of the design program's tail (:attr:`~isocull.model.designspace.DesignSpace.tail_pc`), −1: none
    general: int  #: 1: a full task matrix T(x) (:attr:`~isocull.model.scaling.Normalization.general`)
    alpha: float  #: S'_R's planar angle α (radians)


class EngineInputs(NamedTuple):
    """A problem as the compiled tasks read it (arrays C-contiguous; see :func:`inputs_of`)."""

    slots: np.ndarray  #: (k,) int64: the parameter slot of each design axis
    sizes: np.ndarray  #: (k,) int64: each axis's number of values (mixed radix, last axis fastest)
    offs: np.ndarray  #: (k,) int64: each axis's first value in ``vals``
    vals: np.ndarray  #: float64: the axes' values, concatenated
    template: np.ndarray  #: (P,) float64: the parameter vector's fixed entries
    poses: np.ndarray  #: (M, c) float64: the workspace's poses (with pose_extra columns)
    sj_slot: np.ndarray  #: (j,) int64: parameter slot of each S_J entry, −1: fixed
    sj_fixed: np.ndarray  #: (j,) float64: the fixed S_J entries
    T: np.ndarray  #: (k, k) float64: the task-side normalization matrix
    task: np.ndarray  #: (k,) float64: S'_T's diagonal
    flags: Flags  #: the scalars
    code: np.ndarray  #: int64: the design program (derived parameters and constraints)
    consts: np.ndarray  #: float64: the program's constants
    order: np.ndarray  #: (M,) int64: the workspace's search order
    tail_table: np.ndarray  #: (n_last, t) float64: values depending on the last axis alone
    tail_slots: np.ndarray  #: (t,) int64: their parameter slots


def inputs_of(problem) -> EngineInputs:
    """The engine inputs of a :class:`~isocull.study.problem.Problem`."""
    d, ws, nm = problem.design, problem.workspace, problem.normalization
    slots, sizes, offs, vals = d.kernel_arrays()
    flags = Flags(int(nm.convention), int(problem.rows), int(problem.cols), int(problem.index_kind),
                  int(problem.study.augmented), int(nm.frame_column), int(nm.scaled), int(nm.diagonal), int(nm.frame),
                  int(problem.study.search.certificates), int(d.tail_pc), int(nm.general), float(nm.alpha))
    return EngineInputs(slots, sizes, offs, vals, np.ascontiguousarray(d.template), ws.points, nm.sj_slot, nm.sj_fixed,
                        np.ascontiguousarray(nm.T), np.ascontiguousarray(nm.task, dtype=np.float64), flags, d.code,
                        d.consts, ws.order, np.ascontiguousarray(d.tail_table), d.tail_table_slots)


def shape_of(inputs: EngineInputs) -> Shape:
    """The design matrix's shape, and whether its T is general (not none or diagonal in the base frame)."""
    f = inputs.flags
    return Shape(int(f.m), int(f.n), bool(f.general))


def _sample() -> EngineInputs:
    i1, f1 = np.zeros(1, dtype=np.int64), np.zeros(1)
    return EngineInputs(i1, i1, i1, f1, f1, np.zeros((1, 1)), i1, f1, np.zeros((1, 1)), f1,
                        Flags(0, 1, 1, 0, 0, -1, 0, 1, FRAME_BASE, 0, -1, 0, 0.0), i1, f1, i1, np.zeros((1, 1)), i1)


#: The Numba type of every problem's EngineInputs (tests/test_cache.py): a task's signature is known once the
#: study's matrix shape is (its robot class says), so compiling can start before the problem is built.
INPUTS_TYPE = typeof(_sample())
