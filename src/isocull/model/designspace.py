"""Lazily indexed discrete design spaces (thesis §5.2: the parameter set P₀).

A design space is the product of named axes (``min/max/step`` or explicit values),
plus tied parameters (``l5 = "l2"``), derived parameters (e.g. (5.23): l2 from l1
and a margin K) and constraints (predicates that drop combinations).

A design is an integer ``d ∈ [0, N)``: mixed radix over the axes in the order given,
the *last axis varying fastest* (like ``itertools.product``). It is decoded on the fly
inside the compiled kernels; no N×d table is ever built (N reaches 10⁸–10⁹).
The smallest index is also the deterministic tie rule of every search: among
designs of equal value, the one that comes first in this order wins.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from isocull.errors import StudyError
from isocull.model.expressions import CONSTANTS, FUNCTIONS, STACK, compile_program, names_read, run_program

__all__ = ["Axis", "DesignSpace", "grid_values"]

_MAX_POINTS = 10**7


def grid_values(field_name: str, lo: float, hi: float, step: float) -> NDArray[np.float64]:
    """Inclusive grid lo, lo+step, …, ≤ hi, robust to floating point (0.1 steps land on 0.1·k)."""
    for k, v in (("min", lo), ("max", hi), ("step", step)):
        if not math.isfinite(v):
            raise StudyError(f"{field_name}.{k}", v, "must be finite")
    if step <= 0:
        raise StudyError(f"{field_name}.step", step, "must be > 0")
    if lo > hi:
        raise StudyError(f"{field_name}.min", lo, f"must be ≤ max ({hi})")
    count = int(math.floor((hi - lo) / step + 1e-9)) + 1
    if count > _MAX_POINTS:
        raise StudyError(f"{field_name}.step", step, f"gives {count} values on one axis (limit {_MAX_POINTS})")
    vals = lo + step * np.arange(count)
    # round away representation noise (e.g. 0.30000000000000004) at 12 significant digits
    scale = max(abs(lo), abs(hi), step)
    digits = max(0, 12 - int(math.floor(math.log10(scale))) - 1) if scale > 0 else 12
    return np.round(vals, digits)


@dataclass(frozen=True)
class Axis:
    """One design variable and its discrete values (in study units)."""

    name: str
    values: NDArray[np.float64]

    @classmethod
    def range(cls, name: str, lo: float, hi: float, step: float) -> "Axis":
        return cls(name, grid_values(f"design.axes.{name}", lo, hi, step))

    @classmethod
    def of(cls, name: str, values: Sequence[float]) -> "Axis":
        v = np.asarray(values, dtype=np.float64)
        if v.ndim != 1 or v.size == 0:
            raise StudyError(f"design.axes.{name}.values", list(np.ravel(v)), "expected a non-empty list")
        if not np.all(np.isfinite(v)):
            raise StudyError(f"design.axes.{name}.values", v.tolist(), "values must be finite")
        return cls(name, v)

    def __len__(self) -> int:
        return int(self.values.size)


def tail_split(derived: tuple[tuple[str, str], ...], last: str) -> tuple[list, list] | None:
    """(rest, tail): the derived assignments that do not and that do read the last axis ``last``.

    Consecutive designs of a sweep differ mostly in the last axis (it varies fastest), and the
    rest's values depend only on the other axes and the fixed parameters, so a sweep recomputes
    only the last axis's value, the tail and the constraints while the other digits stay
    (:func:`isocull.engine.pair.decode_next`). The rest then the tail is an order the assignments may
    run in, as none of the rest reads a tail value. None when an assignment reads a derived value
    not assigned before it (itself or a later one): in the full program it reads the template's
    NaN, and reusing the last design's values would not.
    """
    assigned: set[str] = set()
    names_of = {n: names_read(src) for n, src in derived}
    dependent = {last}
    rest, tail = [], []
    for n, src in derived:
        reads = names_of[n]
        if any(r in names_of and r not in assigned for r in reads):
            return None
        assigned.add(n)
        if reads & dependent:
            dependent.add(n)
            tail.append((n, src))
        else:
            rest.append((n, src))
    return rest, tail


def table_split(tail: list, last: str, fixed: set[str]) -> tuple[list, list]:
    """(table, rest): the tail's assignments that depend on the last axis alone, and the others.

    An assignment belongs to the table if it reads only the last axis, fixed parameters, constants
    and values already in the table: it then takes one value per value of the last axis, computed
    once (:attr:`DesignSpace.tail_table`) instead of once per design of a sweep (a tie ``eta2 =
    eta1``, a robot's ``cos(eta1)``). The rest keep their order; none of the table reads one of them.
    """
    known = {last} | set(fixed) | set(CONSTANTS) | set(FUNCTIONS)
    table, rest = [], []
    for n, src in tail:
        if names_read(src) <= known:
            table.append((n, src))
            known.add(n)
        else:
            rest.append((n, src))
    return table, rest


@dataclass(frozen=True)
class DesignSpace:
    """A product of axes with ties, derived values and constraints, indexed lazily.

    Attributes:
        axes: the free design variables, slowest first.
        slots: every parameter name of the kernel parameter vector → its index.
        template: the parameter vector with fixed values filled in (NaN where unset).
        derived: name → expression, evaluated in order after the axes are decoded.
        constraints: boolean expressions; a design failing any is infeasible.
    """

    axes: tuple[Axis, ...]
    slots: Mapping[str, int]
    template: NDArray[np.float64]
    derived: tuple[tuple[str, str], ...] = ()
    constraints: tuple[str, ...] = ()
    code: NDArray[np.int64] = field(default_factory=lambda: np.zeros(1, dtype=np.int64), repr=False)
    consts: NDArray[np.float64] = field(default_factory=lambda: np.zeros(1), repr=False)
    #: Where the program's part that depends on the last (fastest) axis begins (−1: none can be
    #: split off): the derived values that read it, then every constraint (:func:`tail_split`).
    #: With a :attr:`tail_table`, the program from here is one of its own after the whole program's
    #: end: the tail's assignments not in the table, then every constraint.
    tail_pc: int = -1
    #: The tail's values that depend on the last axis alone (:func:`table_split`): row i holds them at
    #: the last axis's i-th value, computed by the design program itself; (n, 0) if there are none.
    tail_table: NDArray[np.float64] = field(default_factory=lambda: np.zeros((1, 0)), repr=False)
    #: The parameter slot of each column of :attr:`tail_table`.
    tail_table_slots: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64), repr=False)

    @classmethod
    def build(
        cls,
        axes: Sequence[Axis],
        parameters: Sequence[str],
        fixed: Mapping[str, float],
        derived: Mapping[str, str] | None = None,
        constraints: Sequence[str] = (),
    ) -> "DesignSpace":
        """Check names, lay out the parameter vector and compile the expressions.

        Args:
            axes: free variables; each name must be in ``parameters``.
            parameters: every name in the kernel parameter vector, in order.
            fixed: values for parameters that are neither axes nor derived.
            derived: name → expression (a tie is just ``"l2"``).
            constraints: boolean expressions over any parameter.
        """
        derived = dict(derived or {})
        slots = {n: i for i, n in enumerate(parameters)}
        if not axes:
            raise StudyError("design.axes", {}, "the design space needs at least one axis")
        seen: set[str] = set()
        for a in axes:
            if a.name not in slots:
                raise StudyError(f"design.axes.{a.name}", a.name, "unknown parameter; known: " + ", ".join(parameters))
            if a.name in seen:
                raise StudyError(f"design.axes.{a.name}", a.name, "axis given twice")
            seen.add(a.name)
        for n in derived:
            if n not in slots:
                raise StudyError(f"design.derived.{n}", n, "unknown parameter; known: " + ", ".join(parameters))
            if n in seen:
                raise StudyError(f"design.derived.{n}", n, "is already a design axis")
        template = np.full(len(parameters), np.nan)
        for n, v in fixed.items():
            if n not in slots:
                raise StudyError(f"robot_parameters.{n}", n, "unknown parameter; known: " + ", ".join(parameters))
            if n in seen or n in derived:
                raise StudyError(f"robot_parameters.{n}", v, "is also a design axis or derived parameter")
            if math.isnan(v):
                raise StudyError(f"robot_parameters.{n}", v, "must be a number")
            template[slots[n]] = float(v)
        code, consts = compile_program(list(derived.items()), list(constraints), slots)  # validates
        tail_pc = -1
        table: list = []
        order = tail_split(tuple(derived.items()), axes[-1].name)
        if order is not None:
            rest, tail = order
            table, others = table_split(tail, axes[-1].name, set(fixed))
            pcs: list[int] = []
            code, consts = compile_program([*rest, *tail], list(constraints), slots, pcs,
                                           more=[(others, list(constraints))] if table else ())
            tail_pc = pcs[-1] if table else pcs[len(rest)]
        missing = [
            n for n in parameters if n not in seen and n not in derived and math.isnan(template[slots[n]])
        ]
        if missing:
            raise StudyError("robot_parameters", sorted(missing), "parameters without a value, axis or derivation")
        tab_slots = np.array([slots[n] for n, _ in table], dtype=np.int64)
        tab = np.zeros((len(axes[-1]), len(table)))
        if table:  # the whole program at each value of the last axis (the other axes at their first values)
            p = template.copy()
            for a in axes:
                p[slots[a.name]] = a.values[0]
            stk = np.empty(STACK)
            for i, v in enumerate(axes[-1].values):
                p[slots[axes[-1].name]] = v
                run_program(code, consts, p, stk)
                tab[i] = p[tab_slots]
        return cls(tuple(axes), dict(slots), template, tuple(derived.items()), tuple(constraints), code, consts,
                   tail_pc, tab, tab_slots)

    # -- sizes and indexing -------------------------------------------------
    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a) for a in self.axes)

    @property
    def size(self) -> int:
        """N, the number of grid combinations (feasible or not)."""
        return int(np.prod([len(a) for a in self.axes], dtype=object))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.axes)

    def kernel_arrays(self) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
        """(slots, sizes, offsets, flat values) describing the axes to the compiled decoder."""
        slots = np.array([self.slots[a.name] for a in self.axes], dtype=np.int64)
        sizes = np.array([len(a) for a in self.axes], dtype=np.int64)
        offs = np.zeros(len(self.axes), dtype=np.int64)
        offs[1:] = np.cumsum(sizes)[:-1]
        vals = np.concatenate([a.values for a in self.axes])
        return slots, sizes, offs, vals

    def finish(self, p: NDArray[np.float64]) -> bool:
        """Apply the derived values to p in place; True if every constraint holds."""
        return bool(run_program(self.code, self.consts, p, np.empty(STACK)))

    def unravel(self, d: int) -> tuple[int, ...]:
        if not 0 <= d < self.size:
            raise StudyError("design index", d, f"must be in [0, {self.size})")
        return tuple(int(i) for i in np.unravel_index(d, self.shape))

    def decode(self, d: int) -> tuple[dict[str, float], bool]:
        """Parameter values of design ``d`` (all parameters) and its feasibility."""
        p = self.template.copy()
        for a, i in zip(self.axes, self.unravel(d)):
            p[self.slots[a.name]] = a.values[i]
        ok = bool(self.finish(p))
        return {n: float(p[i]) for n, i in self.slots.items()}, ok

    def index_of(self, values: Mapping[str, float]) -> int:
        """Index of the grid design nearest to ``values`` (one value per axis)."""
        idx = []
        for a in self.axes:
            if a.name not in values:
                raise StudyError(f"initial.{a.name}", None, "a value is needed for every design axis")
            v = float(values[a.name])
            if not math.isfinite(v):
                raise StudyError(f"initial.{a.name}", v, "must be finite")
            idx.append(int(np.argmin(np.abs(a.values - v))))
        return int(np.ravel_multi_index(idx, self.shape))

    def on_boundary(self, d: int) -> tuple[str, ...]:
        """The axes (of more than one value) on whose first or last value design ``d`` lies."""
        return tuple(a.name for a, i in zip(self.axes, self.unravel(d)) if len(a) > 1 and i in (0, len(a) - 1))

    def center(self) -> int:
        """The intermediate design (middle of every axis), the default first candidate (5.3)."""
        return int(np.ravel_multi_index([(len(a) - 1) // 2 for a in self.axes], self.shape))
