"""The robot protocol: what the engine needs to know about a mechanism.

A robot module defines one final, frozen dataclass whose *class attributes* describe
the model to the engine, and whose *instances* hold parameter values for use from
Python. The engine never imports plotting and never sees a robot instance: it uses
only the class metadata and the compiled matrix kernels.

A matrix kernel is a Numba ``@njit`` function::

    kernel(p: float64[:], x: float64[:], out: float64[:, :]) -> float

``p`` is the parameter vector laid out as ``parameters``, then the values named in
``parameter_extra`` if the robot declares them (plus, after those, any scaling design variables,
which the kernel ignores; read only: a design sweep keeps the values that did not change from one
design to the next in it). ``parameter_extra`` maps each name to an expression of the parameters
(and of the names before it; :mod:`isocull.model.expressions`), which the design decoder evaluates once
per design, as it does a study's derived parameters: work the kernel would otherwise repeat at
every pose (the Stewart platform's cos and sin of its angles η₁, η₂). ``x`` the pose laid out as
``pose``, followed by the columns named in ``pose_extra`` if the robot declares them:
values its classmethod ``prepare_poses(points) -> (M, e) array`` computes once per workspace
(e.g. a platform's rotation matrix from its angles), so the kernel need not recompute them
for every design. It writes the design matrix into ``out[:rows, :cols]`` and returns 0.0
if ``x`` is reachable, or the distance from ``x`` to the reachable workspace
(> 0, ``inf`` if unknown) if it is not, in which case ``out`` is ignored. The
distance feeds the augmented index s'' (5.28). A reachable but singular pose is
reachable: write the (possibly infinite) matrix; non-finite entries are counted and
treated as singular by the engine.

A planar robot may also draw itself for the figures (:meth:`RobotBase.lines`): polylines of the
mechanism in the plane, as arrays; plotting itself lives in :mod:`isocull.viz`, never here.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from isocull._numba.shape import KERNEL_SIGNATURE
from isocull.errors import StudyError
from isocull.model.expressions import evaluate

__all__ = ["KERNEL_SIGNATURE", "MAX_DIM", "MatrixSpec", "Robot", "RobotBase", "cos_sin"]

#: The largest design matrix (rows and columns) a robot may declare; the engine's scratch matrices are this size.
MAX_DIM = 8

#: KERNEL_SIGNATURE (from :mod:`isocull._numba.shape`) is the type of every robot matrix kernel,
#: ``kernel(p, x, out) -> distance``: p the parameter vector, x the pose (with its ``pose_extra`` columns), out a
#: MAX_DIM × MAX_DIM matrix whose leading rows × cols block it fills; it returns 0.0 where the pose is
#: reachable, else a distance > 0 to the reachable set.


def cos_sin(*angles: str) -> dict[str, str]:
    """``parameter_extra`` for the cosine and sine of each named angle parameter: ``cos_a``, ``sin_a``, in order."""
    return {f"{f}_{a}": f"{f}({a})" for a in angles for f in ("cos", "sin")}


@dataclass(frozen=True)
class MatrixSpec:
    """One design matrix a robot offers.

    Attributes:
        rows, cols: its shape.
        kernel: the compiled kernel (see module docstring).
        doc: what the matrix maps, with the thesis equation.
        convention: the scaling convention that fits its definition (scaling module).
    """

    rows: int
    cols: int
    kernel: Callable[..., float]
    doc: str
    convention: str


@runtime_checkable
class Robot(Protocol):
    """What every registered robot class provides."""

    name: ClassVar[str]
    parameters: ClassVar[tuple[str, ...]]
    defaults: ClassVar[Mapping[str, float]]
    pose: ClassVar[tuple[str, ...]]
    matrices: ClassVar[Mapping[str, MatrixSpec]]


class _FromFields:
    """``parameters`` / ``defaults`` of a robot class, read off its dataclass fields (one source of truth)."""

    def __init__(self, what: str) -> None:
        self.what = what

    def __get__(self, obj: object, cls: type) -> Any:
        fs = fields(cls)  # type: ignore[arg-type]
        if self.what == "parameters":
            return tuple(f.name for f in fs)
        return {f.name: f.default for f in fs}


class RobotBase:
    """Shared Python-side helpers; subclasses are frozen dataclasses with one field per parameter.

    The fields, in order, are the kernel's parameter vector and their defaults the robot's
    defaults: ``parameters`` and ``defaults`` are derived from them.
    """

    name: ClassVar[str]
    parameters: ClassVar[tuple[str, ...]] = _FromFields("parameters")  # type: ignore[assignment]
    defaults: ClassVar[Mapping[str, float]] = _FromFields("defaults")  # type: ignore[assignment]
    pose: ClassVar[tuple[str, ...]]
    pose_extra: ClassVar[tuple[str, ...]] = ()
    parameter_extra: ClassVar[Mapping[str, str]] = {}
    matrices: ClassVar[Mapping[str, MatrixSpec]]

    @classmethod
    def prepare_poses(cls, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """The ``pose_extra`` columns of poses (M, len(pose)); none by default."""
        return np.empty((points.shape[0], 0))

    def vector(self) -> NDArray[np.float64]:
        """Parameter vector in kernel order: the parameters, then the ``parameter_extra`` values."""
        vals = {n: float(getattr(self, n)) for n in self.parameters}
        for n, src in self.parameter_extra.items():
            vals[n] = float(evaluate(src, vals, f"{self.name}.parameter_extra.{n}"))
        return np.array(list(vals.values()))

    @classmethod
    def spec(cls, matrix: str) -> MatrixSpec:
        if matrix not in cls.matrices:
            raise StudyError("matrix", matrix, f"robot {cls.name!r} offers: " + ", ".join(cls.matrices))
        return cls.matrices[matrix]

    def matrix(self, matrix: str, pose: ArrayLike) -> tuple[NDArray[np.float64], float]:
        """Evaluate one design matrix at one pose: (G, distance outside the reachable set)."""
        s = self.spec(matrix)
        x = np.asarray(pose, dtype=np.float64)
        if x.shape != (len(self.pose),):
            raise StudyError("pose", x.tolist(), f"expected {len(self.pose)} coordinates {self.pose}")
        if self.pose_extra:
            x = np.concatenate([x, self.prepare_poses(x[None, :])[0]])
        out = np.full((s.rows, s.cols), np.nan)
        dist = float(s.kernel(self.vector(), x, out))
        return out, dist

    @classmethod
    def lines(cls, values: Mapping[str, float], pose: Mapping[str, float]) -> list[NDArray[np.float64]] | None:
        """Polylines drawing the mechanism in the plane at a named pose, for plots.

        Args:
            values: every robot parameter by name (e.g. ``DesignSpace.decode``).
            pose: the pose by coordinate name (``pose``).

        Returns:
            k × 2 arrays, joint to joint (a chain's base first, a closed loop's first point repeated at its
            end); ``[]`` where the pose is unreachable; None (this default) for a robot that cannot be drawn.
        """
        return None

    @classmethod
    def from_values(cls, values: Mapping[str, Any]):
        kw = {**cls.defaults, **{k: v for k, v in values.items() if k in cls.parameters}}
        return cls(**kw)  # type: ignore[call-arg]
