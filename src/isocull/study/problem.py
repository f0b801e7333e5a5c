"""The :class:`Problem` a search runs, built from a :class:`~isocull.study.schema.Study`.

:meth:`Problem.from_study` resolves the robot and its matrix, then builds the parts one builder each:
the parameter vector and design space (:func:`design_space`), the workspace (:func:`workspace_of`),
the normalization (:func:`normalization_of`, §4.2/§4.4), and compiles and checks the robot's matrix
kernel (:func:`compiled_kernel`). A Problem is a plain description: the engine
(:class:`isocull.engine.Engine`) is bound to it by the search that runs it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from isocull.errors import ShapeError, StudyError
from isocull.model.designspace import DesignSpace
from isocull.model.expressions import names_read
from isocull.model.hand import task_preset
from isocull.model.rules import IndexKind
from isocull.model.scaling import (FRAME_BASE, FRAME_PLANAR, FRAME_SPATIAL, Convention, Normalization, task_matrix,
                                   task_scaling)
from isocull.model.workspace import Workspace, choose_tip_samples, rotational_sample_target, solid_angle_samples
from isocull.robots import get_robot
from isocull.robots.base import KERNEL_SIGNATURE, MAX_DIM
from isocull.study.schema import ScalingSpec, Study

__all__ = ["Problem", "compiled_kernel", "design_space", "normalization_of", "workspace_of"]


def _frame_columns(sc: ScalingSpec, robot: type, task_dim: int) -> tuple[int, int]:
    """(first pose column of the frame's angle(s), frame kind) for ``task_frame = "end-effector"``."""
    if sc.frame_angles is not None:
        names = list(sc.frame_angles)
        if len(names) != 3 or any(n not in robot.pose for n in names):
            raise StudyError("scaling.frame_angles", names, "name the (tip, sweep, roll) pose coordinates of (B.1); known: " + ", ".join(robot.pose))
        cols = [robot.pose.index(n) for n in names]
        if cols != list(range(cols[0], cols[0] + 3)):
            raise StudyError("scaling.frame_angles", names, f"must be consecutive pose coordinates of {robot.name} in (tip, sweep, roll) order")
        if task_dim not in (3, 6):
            raise StudyError("scaling.task_frame", sc.task_frame, f"a spatial frame turns 3 or 6 task axes (Diag(C, C)), not {task_dim}")
        return cols[0], FRAME_SPATIAL
    if sc.frame_angle is None or sc.frame_angle not in robot.pose:
        raise StudyError("scaling.frame_angle", sc.frame_angle, "the end-effector frame needs the pose coordinate of its planar angle (or frame_angles for a spatial pose); known: " + ", ".join(robot.pose))
    if task_dim < 2:
        raise StudyError("scaling.task_frame", sc.task_frame, "needs ≥ 2 task axes")
    return robot.pose.index(sc.frame_angle), FRAME_PLANAR


def _names_used(expressions: Any, constraints: Any) -> set[str]:
    """Every name read by the derived expressions and constraints (unparsable ones are reported later)."""
    out: set[str] = set()
    for src in [*expressions, *constraints]:
        out |= names_read(src)
    return out


def _check_kernel(study: Study, spec, design: DesignSpace, workspace: Workspace, initial: int, poses: int = 16) -> None:
    """Run the matrix kernel on the first candidate at a few poses: it must return a number ≥ 0
    (or inf), must not raise, and must write nothing outside its declared rows × cols."""
    p = design.template.copy()
    for a, i in zip(design.axes, design.unravel(initial)):
        p[design.slots[a.name]] = a.values[i]
    design.finish(p)
    out = np.empty((MAX_DIM, MAX_DIM))
    m, n = spec.rows, spec.cols
    for j in np.linspace(0, workspace.size - 1, min(poses, workspace.size)).astype(np.int64):
        x = np.ascontiguousarray(workspace.points[j])
        out.fill(np.nan)
        where = f"the {study.matrix!r} kernel at the first candidate and pose {j}"
        try:
            r = spec.kernel(p, x, out)
        except Exception as exc:
            raise StudyError("robot", study.robot, f"{where} raised {type(exc).__name__}: {exc}") from None
        if not isinstance(r, float) or math.isnan(r) or r < 0:
            raise StudyError("robot", study.robot, f"{where} returned {r!r}; a kernel returns 0.0 (reachable) or a "
                             "distance > 0 (unreachable)")
        outside = ~np.isnan(out)
        outside[:m, :n] = False
        if outside.any():
            i, k = (int(v) for v in np.argwhere(outside)[0])
            raise StudyError("robot", study.robot, f"{where} wrote out[{i}, {k}], outside its declared {m}×{n} matrix")


@dataclass(frozen=True, eq=False)
class Problem:
    """Everything a search needs, built once from a study (:meth:`from_study`).

    Attributes:
        study: the validated study.
        robot: the robot class.
        design: the design space (axes, derived parameters, constraints).
        workspace: the poses.
        index_kind: the index (:class:`~isocull.model.rules.IndexKind`).
        rows, cols: the design matrix's shape.
        initial: the first candidate's design index (5.3).
        kernel: the robot's compiled matrix kernel (:data:`~isocull.robots.base.KERNEL_SIGNATURE`).
        normalization: how the matrix is normalized (§4.2).
    """

    study: Study
    robot: type
    design: DesignSpace
    workspace: Workspace
    index_kind: IndexKind
    rows: int
    cols: int
    initial: int
    kernel: Any
    normalization: Normalization

    @property
    def is_gii(self) -> bool:
        return self.index_kind == IndexKind.GII

    def pose(self, i: int) -> dict[str, float] | None:
        if i < 0:
            return None
        return {n: float(v) for n, v in zip(self.workspace.names, self.workspace.points[i])}

    def design_values(self, d: int) -> dict[str, float]:
        """Named values of design d: its axes, derived parameters and scaling variables."""
        vals, _ = self.design.decode(d)
        own = set(getattr(self.robot, "parameter_extra", {}))  # the robot's, not the study's
        keep = (set(self.design.names) | {n for n, _ in self.design.derived}) - own
        return {n: v for n, v in vals.items() if n in keep}

    @classmethod
    def from_study(cls, study: Study) -> "Problem":
        """Build the problem of a study; a :class:`~isocull.errors.StudyError` names the first bad field."""
        robot = get_robot(study.robot)
        spec = robot.spec(study.matrix)
        conv = _convention(study, spec)
        joint = _joint_scales(study, robot, spec, conv)
        design, slots = design_space(study, robot, joint)
        workspace = workspace_of(study, robot)
        norm = normalization_of(study, robot, spec, slots)
        kind = IndexKind.parse(study.index)
        if study.augmented and kind == IndexKind.GII:
            raise StudyError("augmented", True, "s'' (5.29) applies to local (minimax) indices, not the GII")
        initial = _initial(study, design)
        kernel = compiled_kernel(study, spec)
        _check_kernel(study, spec, design, workspace, initial)
        return cls(study, robot, design, workspace, kind, spec.rows, spec.cols, initial, kernel, norm)


def _convention(study: Study, spec) -> Convention:
    return Convention.parse(study.scaling.convention or spec.convention)


def _dims(spec, conv: Convention) -> tuple[int, int]:
    """(joint dimension, task dimension) of an m × n matrix under ``conv``."""
    m, n = spec.rows, spec.cols
    return (n, m) if conv == Convention.SERIAL else (m, n)


def _joint_scales(study: Study, robot: type, spec, conv: Convention) -> list[float | str]:
    """S_J's entries (numbers, or names of design variables, §4.4), checked."""
    sc, m, n = study.scaling, spec.rows, spec.cols
    joint_dim, _ = _dims(spec, conv)
    extra = dict(getattr(robot, "parameter_extra", {}))
    joint = list(sc.joint) if sc.joint is not None else [1.0] * joint_dim
    if len(joint) != joint_dim:
        raise ShapeError("scaling.joint", (len(joint),), f"({joint_dim},): one entry per {'joint' if conv != Convention.MASS else 'force'} axis of the {m}×{n} {study.matrix}")
    for j, v in enumerate(joint):
        if isinstance(v, str):
            if v in robot.parameters or v in extra:
                raise StudyError(f"scaling.joint[{j}]", v, "names a robot parameter; use a new variable name")
        elif not (math.isfinite(v) and v > 0):
            raise StudyError(f"scaling.joint[{j}]", v, "actuator maxima must be finite and > 0")
    return joint


def _parameters(study: Study, robot: type, joint: list[float | str]) -> list[str]:
    """The parameter vector's names: the robot's parameters, its own derived values (parameter_extra), the
    scaling design variables, then auxiliary design variables (names that are not robot parameters, e.g.
    §5.4's ratio L with l4 = "L*l6"), each of which must feed a derived parameter, a constraint or S_J, so
    that a misspelt parameter name is an error rather than a variable nobody reads."""
    extra = dict(getattr(robot, "parameter_extra", {}))
    for where, names in (("design.axes", study.design.axes), ("design.derived", study.design.derived),
                         ("robot_parameters", study.robot_parameters)):
        for name in names:
            if name in extra:
                raise StudyError(f"{where}.{name}", name,
                                 f"is computed by {robot.name} itself (parameter_extra: {extra[name]!r})")
    params = [*robot.parameters, *extra]
    for v in joint:
        if isinstance(v, str) and v not in params:
            params.append(v)
    used = _names_used(study.design.derived.values(), study.design.constraints) | {v for v in joint if isinstance(v, str)}
    for name in [*study.design.axes, *study.design.derived]:
        if name in params:
            continue
        where = "axes" if name in study.design.axes else "derived"
        if name not in used:
            raise StudyError(
                f"design.{where}.{name}", name,
                f"unknown parameter of {robot.name}; known: " + ", ".join(robot.parameters)
                + " (a design variable of your own must be used by a derived parameter, a constraint or scaling.joint)",
            )
        params.append(name)
    return params


def design_space(study: Study, robot: type, joint: list[float | str]) -> tuple[DesignSpace, dict[str, int]]:
    """The design space of a study (its axes, fixed and derived parameters, constraints) and the slots of
    the parameter vector, by name."""
    params = _parameters(study, robot, joint)
    slots = {p: i for i, p in enumerate(params)}
    axes = []
    for name, a in study.design.axes.items():
        if a.value is not None or a.half:
            raise StudyError(f"design.axes.{name}", a.as_dict(), "design axes take {min, max, step} or values")
        ax = a.axis(name)
        if name in joint and np.any(ax.values <= 0):
            raise StudyError(f"design.axes.{name}", ax.values.min(), "actuator scale factors must be > 0")
        axes.append(ax)
    missing_extra = {v for v in joint if isinstance(v, str)} - set(study.design.axes) - set(study.design.derived)
    if missing_extra:
        raise StudyError("scaling.joint", sorted(missing_extra), "names that are neither design axes nor derived")
    fixed = {k: v for k, v in robot.defaults.items() if k not in study.design.axes and k not in study.design.derived}
    for k, v in study.robot_parameters.items():
        if k not in robot.parameters:
            raise StudyError(f"robot_parameters.{k}", v, f"unknown parameter of {robot.name}; known: " + ", ".join(robot.parameters))
        if k in study.design.axes or k in study.design.derived:
            raise StudyError(f"robot_parameters.{k}", v, "is also a design axis or derived parameter")
        fixed[k] = v
    extra = dict(getattr(robot, "parameter_extra", {}))
    design = DesignSpace.build(axes, params, fixed, {**study.design.derived, **extra}, study.design.constraints)
    if design.size > 2**40:
        raise StudyError("design.axes", design.size, "more than 2⁴⁰ designs")
    return design, slots


def workspace_of(study: Study, robot: type) -> Workspace:
    """The workspace of a study: its box grid, App. B's solid-angle samples, and the robot's extra pose columns."""
    ws = study.workspace
    for name in ws.axes:
        if name not in robot.pose:
            raise StudyError(f"workspace.axes.{name}", name, f"unknown pose coordinate of {robot.name}; known: " + ", ".join(robot.pose))
    values = {k: Workspace.axis_values(f"workspace.axes.{k}", a.as_dict()) for k, a in ws.axes.items()}
    solid = None
    if ws.solid_angle is not None:
        sa = ws.solid_angle
        for k in (sa.tip, sa.sweep):
            if k not in robot.pose:
                raise StudyError("workspace.solid_angle", k, "unknown pose coordinate; known: " + ", ".join(robot.pose))
            if k in ws.axes:
                raise StudyError(f"workspace.axes.{k}", k, "is already sampled by the solid angle")
        tip_max = math.radians(sa.tip_max_deg)
        N = sa.N
        if N is None:
            counts = [len(v) for v in values.values() if len(v) > 1]
            N = choose_tip_samples(rotational_sample_target(counts, 2), tip_max)
        solid = (sa.tip, sa.sweep, solid_angle_samples(tip_max, N))
    workspace = Workspace.grid(list(robot.pose), values, solid)
    if getattr(robot, "pose_extra", ()):
        extra = np.asarray(robot.prepare_poses(workspace.points), dtype=np.float64)
        if extra.shape != (workspace.size, len(robot.pose_extra)):
            raise StudyError("robot", robot.name, f"prepare_poses returned shape {extra.shape}, expected {(workspace.size, len(robot.pose_extra))}")
        workspace = workspace.with_columns(extra)
    return workspace


def _task_maxima(study: Study, spec, task_dim: int) -> list[float]:
    """S'_T's diagonal: the study's numbers, a hand preset of chapter 6 (e.g. "hand-force"), or ones."""
    sc, m, n = study.scaling, spec.rows, spec.cols
    if isinstance(sc.task, str):
        task = task_preset(sc.task)
        if len(task) != task_dim:
            raise ShapeError("scaling.task", (len(task),), f"({task_dim},): the preset {sc.task!r} has {len(task)} "
                             f"entries, the {m}×{n} {study.matrix} has {task_dim} task axes")
    else:
        task = sc.task if sc.task is not None else [1.0] * task_dim
    if len(task) != task_dim:
        raise ShapeError("scaling.task", (len(task),), f"({task_dim},): one maximum per task axis of the {m}×{n} {study.matrix}")
    return list(task)


def _frame(sc: ScalingSpec, robot: type, task_dim: int, alpha: float) -> tuple[int, int]:
    """(frame column, frame kind) of the task specification (§4.2, §7.2)."""
    rot_col, frame = -1, FRAME_BASE
    if sc.task_frame == "end-effector":
        if sc.task_rotation is not None:
            raise StudyError("scaling.task_rotation", sc.task_rotation, "use task_rotation_deg with an end-effector frame")
        rot_col, frame = _frame_columns(sc, robot, task_dim)
    elif sc.frame_angle is not None or sc.frame_angles is not None:
        raise StudyError("scaling.task_frame", sc.task_frame, 'frame_angle(s) need task_frame = "end-effector"')
    if frame == FRAME_SPATIAL and alpha != 0.0:
        raise StudyError("scaling.task_rotation_deg", sc.task_rotation_deg, "a planar α does not apply to a spatial end-effector frame")
    return rot_col, frame


def normalization_of(study: Study, robot: type, spec, slots: dict[str, int] | None = None) -> Normalization:
    """The study's normalization of its matrix (§4.2: S'_T, S'_R, S_J; §4.4: S_J entries as design variables).

    ``slots`` (the parameter vector's, :func:`design_space`) places S_J's variables; without it they are
    left at −1 (enough to know the normalization's kind, e.g. :attr:`Normalization.general`)."""
    sc = study.scaling
    conv = _convention(study, spec)
    _, task_dim = _dims(spec, conv)
    joint = _joint_scales(study, robot, spec, conv)
    task = _task_maxima(study, spec, task_dim)
    alpha = math.radians(sc.task_rotation_deg)
    rot_col, frame = _frame(sc, robot, task_dim, alpha)
    S_T = task_scaling(task, 0.0 if rot_col >= 0 else alpha, sc.task_rotation)
    T = np.ascontiguousarray(task_matrix(S_T, conv))
    scaled = bool(sc.task is not None or sc.joint is not None or sc.task_rotation is not None or alpha != 0.0
                  or rot_col >= 0)
    diagonal = bool(np.count_nonzero(T - np.diag(np.diag(T))) == 0)
    slots = slots or {}
    sj_slot = np.array([slots.get(v, -1) if isinstance(v, str) else -1 for v in joint], dtype=np.int64)
    sj_fixed = np.array([1.0 if isinstance(v, str) else float(v) for v in joint])
    return Normalization(conv, T, np.asarray(task, dtype=np.float64), alpha, frame, rot_col, scaled, diagonal,
                         sj_slot, sj_fixed)


def _initial(study: Study, design: DesignSpace) -> int:
    """The first candidate p₀ (5.3): the study's ``design.initial``, else the middle of every axis."""
    if not study.design.initial:
        return design.center()
    init = {k: (math.radians(v) if k in study.design.axes and study.design.axes[k].deg else v)
            for k, v in study.design.initial.items()}
    return design.index_of(init)


def compiled_kernel(study: Study, spec):
    """The robot's matrix kernel compiled for :data:`~isocull.robots.base.KERNEL_SIGNATURE` (or loaded from
    the disk cache); a user robot's kernel that Numba cannot compile is a :class:`StudyError`."""
    try:
        spec.kernel.compile(KERNEL_SIGNATURE.args)
    except Exception as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise StudyError("robot", study.robot, f"the {study.matrix!r} kernel does not compile for "
                         f"(p: float64[:], x: float64[:], out: float64[:, :]) -> float: {first}") from None
    return spec.kernel
