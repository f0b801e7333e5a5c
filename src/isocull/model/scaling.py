"""Design-matrix normalization by task-space and actuator scale factors (thesis §4.2, §4.4).

Task space: S_T = S'_R S'_T (4.6), with S'_T = Diag(maximum task-space values) (4.9) and
S'_R the rotation of the desired ellipse's axes into the matrix's task frame (4.8),
(4.15). Joint space: S_J = Diag(maximum actuator values) (4.10); its entries may be
design variables (§4.4). Four conventions, by how the matrix is defined:

=============  =======================  ===========================================
convention     normalized matrix        use
=============  =======================  ===========================================
``parallel``   Ĵ = S_J J S_T^{-T}       (4.7): q̇ = J v, force Jacobian τ→f via Jᵀ
``mass``       D̂ = S_J⁻¹ D S_T         (4.22): f = D ẍ; S_J max forces, S_T max accel.
``serial``     Ĵ = S_Tᵀ J S_J⁻¹        (4.25): v = J q̇, τ = Jᵀ f
``velocity``   Ĵ = S_J⁻¹ J S_T          (7.10): q̇ = J v, S_J max joint rates
=============  =======================  ===========================================

(4.7) is printed as S_J J S'_T⁻¹; the general form from (4.4)–(4.6) is S_J J S_T^{-T},
which reduces to it when S'_R = I. Every convention is written here as
Ĝ = diag(l) · G · T (task on the right) or Ĝ = T · G · diag(r) (serial), where T is
computed from S_T once (or per pose for a rotation given in the end-effector frame).

Scalar multiples of S_T or S_J do not change any ratio of singular values (§4.2).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from isocull.errors import ShapeError, StudyError

__all__ = [
    "FRAME_BASE",
    "FRAME_PLANAR",
    "FRAME_SPATIAL",
    "Convention",
    "Normalization",
    "normalize",
    "rotation_2d",
    "task_matrix",
    "task_scaling",
]


class Convention(enum.IntEnum):
    """Which normalization formula applies; the integer is what the kernel sees."""

    PARALLEL = 0  # (4.7)
    MASS = 1  # (4.22)
    SERIAL = 2  # (4.25)
    VELOCITY = 3  # (7.10)

    @classmethod
    def parse(cls, name: str) -> "Convention":
        try:
            return cls[name.upper()]
        except KeyError:
            raise StudyError(
                "scaling.convention", name, "expected one of: " + ", ".join(c.name.lower() for c in cls)
            ) from None


#: Where a study's task specification is given: the base frame, or the end-effector frame of a planar pose
#: angle (S_R(x) of §4.2 after (4.12)) or of a spatial orientation (B.1) (§7.2).
FRAME_BASE, FRAME_PLANAR, FRAME_SPATIAL = 0, 1, 2


@dataclass(frozen=True, eq=False)
class Normalization:
    """A study's normalization of its design matrix, as the engine applies it (the module table).

    Attributes:
        convention: the formula (:class:`Convention`).
        T: (k, k) the task-side matrix of the module table (for the base frame; see ``frame``).
        task: (k,) S'_T's diagonal (the maximum task-space values, (4.9)).
        alpha: S'_R's planar angle α (4.8), radians (used per pose in an end-effector frame).
        frame: :data:`FRAME_BASE`, :data:`FRAME_PLANAR` or :data:`FRAME_SPATIAL`.
        frame_column: the pose column of the frame's (first) angle; −1 in the base frame.
        scaled: whether any scaling is given (else Ĝ = G).
        diagonal: whether T is diagonal.
        sj_slot: (j,) per actuator axis the parameter slot of its S_J entry (a design variable, §4.4), or −1.
        sj_fixed: (j,) the fixed S_J entries (1.0 where ``sj_slot`` names a variable).
    """

    convention: Convention
    T: NDArray[np.float64]
    task: NDArray[np.float64]
    alpha: float
    frame: int
    frame_column: int
    scaled: bool
    diagonal: bool
    sj_slot: NDArray[np.int64]
    sj_fixed: NDArray[np.float64]

    @property
    def general(self) -> bool:
        """Whether the task-side matrix is not diagonal in the base frame (a rotated S'_R or an end-effector frame)."""
        return self.scaled and not (self.diagonal and self.frame == FRAME_BASE)


def rotation_2d(alpha: float) -> NDArray[np.float64]:
    """S'_R of (4.8) for a rotation α (radians): [[cos α, sin α], [−sin α, cos α]]."""
    c, s = math.cos(alpha), math.sin(alpha)
    return np.array([[c, s], [-s, c]])


def task_scaling(
    maxima: ArrayLike, alpha: float = 0.0, rotation: ArrayLike | None = None
) -> NDArray[np.float64]:
    """S_T = S'_R S'_T (4.6).

    Args:
        maxima: diagonal of S'_T (4.9), shape (n,), all > 0.
        alpha: planar rotation (radians) applied to the first two task axes (4.8).
        rotation: a full n×n S'_R instead (e.g. Diag(R, R) of (4.15)); excludes alpha.

    Example (4.34): ``task_scaling([1, 5, 10], alpha=pi/6)`` gives
    [[0.866, 2.5, 0], [−0.5, 4.33, 0], [0, 0, 10]].
    """
    st = np.asarray(maxima, dtype=np.float64)
    if st.ndim != 1 or st.size == 0:
        raise ShapeError("scaling.task", st.shape, "a non-empty vector of maxima")
    if not np.all(np.isfinite(st)) or np.any(st <= 0):
        raise StudyError("scaling.task", st.tolist(), "task-space maxima must be finite and > 0")
    n = st.size
    if rotation is not None:
        R = np.asarray(rotation, dtype=np.float64)
        if R.shape != (n, n):
            raise ShapeError("scaling.task_rotation", R.shape, f"({n}, {n})")
        if not np.all(np.isfinite(R)):
            raise StudyError("scaling.task_rotation", R.tolist(), "must be finite")
    else:
        R = np.eye(n)
        if alpha != 0.0:
            if n < 2:
                raise StudyError("scaling.task_rotation_deg", math.degrees(alpha), "needs ≥ 2 task axes")
            R[:2, :2] = rotation_2d(alpha)
    return R @ np.diag(st)


def task_matrix(S_T: NDArray[np.float64], convention: Convention) -> NDArray[np.float64]:
    """The matrix T that multiplies G on the task side for ``convention``."""
    if convention == Convention.PARALLEL:
        return np.linalg.inv(S_T).T
    if convention == Convention.SERIAL:
        return S_T.T.copy()
    return S_T.copy()


def normalize(G: ArrayLike, convention: Convention | str, S_T: ArrayLike, S_J: ArrayLike) -> NDArray[np.float64]:
    """Reference (numpy) normalization of design matrices; see the module table.

    Args:
        G: shape (..., m, n).
        convention: one of :class:`Convention` or its name.
        S_T: task scaling, (k, k) matrix or (k,) diagonal, k the task dimension.
        S_J: joint scaling diagonal, shape (j,), j the actuator (or second task) dimension.
    """
    conv = Convention.parse(convention) if isinstance(convention, str) else Convention(convention)
    g = np.asarray(G, dtype=np.float64)
    st = np.asarray(S_T, dtype=np.float64)
    if st.ndim == 1:
        st = np.diag(st)
    sj = np.asarray(S_J, dtype=np.float64)
    if conv == Convention.PARALLEL:
        return sj[:, None] * g @ np.linalg.inv(st).T
    if conv == Convention.SERIAL:
        return st.T @ g / sj[None, :]
    return (g / sj[:, None]) @ st
