"""Study files: parse and validate a TOML study into a :class:`Problem` the engine can run.

A study names the robot and its fixed parameters, the design space, the workspace,
the scaling, the matrix and index, and the method. Every error is reported with its
dotted path and value (pydantic collects them all); see ``README.md`` for the format.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from isocull.model.designspace import Axis, DesignSpace
from isocull.errors import ShapeError, StudyError
from isocull.model.expressions import names_read
from isocull.engine.kernels import (FRAME_BASE, FRAME_PLANAR, FRAME_SPATIAL, INDEX_GII, INDEX_INERTIA, INDEX_INVCOND, Kernels,
                             build_kernels)
from isocull.robots import get_robot, is_file_robot
from isocull.model.scaling import Convention, task_matrix, task_scaling
from isocull.model.workspace import Workspace, choose_tip_samples, rotational_sample_target, solid_angle_samples

__all__ = ["Problem", "Study", "StudyValidationError", "load_study", "parse_study"]

INDEX_KINDS = {"gii": INDEX_GII, "inverse-condition": INDEX_INVCOND, "inertia": INDEX_INERTIA}


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class AxisSpec(_Model):
    """One axis: ``{min, max, step}``, ``{values}`` or ``{value}`` (workspace only)."""

    min: float | None = None
    max: float | None = None
    step: float | None = None
    values: list[float] | None = None
    value: float | None = None
    half: bool = False
    deg: bool = False  # the numbers are degrees; the engine sees radians


    @model_validator(mode="after")
    def _one_form(self) -> "AxisSpec":
        rng = [self.min is not None, self.max is not None, self.step is not None]
        forms = int(all(rng)) + int(self.values is not None) + int(self.value is not None)
        if any(rng) and not all(rng):
            raise ValueError("a range needs all of min, max and step")
        if forms != 1:
            raise ValueError("give exactly one of {min, max, step}, values, or value")
        if all(rng):
            if self.step <= 0:  # type: ignore[operator]
                raise ValueError(f"step must be > 0, got {self.step}")
            if self.min > self.max:  # type: ignore[operator]
                raise ValueError(f"min ({self.min}) must be ≤ max ({self.max})")
        if self.values is not None and len(self.values) == 0:
            raise ValueError("values must not be empty")
        return self

    def as_dict(self) -> dict[str, Any]:
        """The spec in radians (``deg`` applied), without unset keys."""
        d = {k: v for k, v in self.model_dump().items() if v is not None and k != "deg"}
        if self.deg:
            for k in ("min", "max", "step", "value"):
                if k in d:
                    d[k] = math.radians(d[k])
            if "values" in d:
                d["values"] = [math.radians(v) for v in d["values"]]
        return d

    def axis(self, name: str) -> Axis:
        """The design axis this spec describes (radians if ``deg``)."""
        d = self.as_dict()
        if self.values is None:
            return Axis.range(name, d["min"], d["max"], d["step"])
        return Axis.of(name, d["values"])


class DesignSpec(_Model):
    axes: dict[str, AxisSpec] = Field(min_length=1)
    derived: dict[str, str] = {}
    constraints: list[str] = []
    initial: dict[str, float] | None = None


class SolidAngleSpec(_Model):
    """Uniform (tip, sweep) sampling of a cone of half-angle ``tip_max_deg`` (B.2)."""

    tip: str
    sweep: str
    tip_max_deg: float = Field(gt=0, le=180)
    N: int | None = Field(default=None, ge=1, le=1000)


class WorkspaceSpec(_Model):
    axes: dict[str, AxisSpec] = {}
    solid_angle: SolidAngleSpec | None = None


class ScalingSpec(_Model):
    """S'_T (``task``), S'_R (``task_rotation_deg`` or ``task_rotation``) and S_J (``joint``)."""

    convention: Literal["parallel", "mass", "serial", "velocity"] | None = None
    task: list[float] | str | None = None  # or a preset name of isocull.model.hand, e.g. "hand-force"
    task_rotation_deg: float = 0.0
    task_rotation: list[list[float]] | None = None
    task_frame: Literal["base", "end-effector"] = "base"
    frame_angle: str | None = None
    frame_angles: list[str] | None = None  # spatial: the (tip, sweep, roll) pose coordinates of (B.1)
    joint: list[float | str] | None = None


class SearchSpec(_Model):
    truncate: bool = True
    certificates: bool = True  # decide threshold tests by Cholesky certificates where they suffice
    warm_start: int = Field(default=1, ge=1, le=1000)
    warm_start_workspace: int = Field(default=1, ge=1, le=1000)  # the pre-run's workspace stride too
    block: int = Field(default=4096, ge=1, le=1 << 22)
    chunk: int = Field(default=1 << 22, ge=1)


class Study(_Model):
    name: str = "study"
    description: str = ""
    robot: str
    matrix: str
    index: Literal["gii", "inverse-condition", "inertia"] = "gii"
    augmented: bool = False
    method: Literal["culling", "exhaustive"] = "culling"
    robot_parameters: dict[str, float] = {}
    design: DesignSpec
    workspace: WorkspaceSpec
    scaling: ScalingSpec = ScalingSpec()
    search: SearchSpec = SearchSpec()

    def coarse(self, stride: int, workspace_stride: int = 1, around: dict[str, float] | None = None,
               radius: int = 0) -> "Study":
        """The same study on every ``stride``-th value of each design axis (for a warm start).

        With ``workspace_stride`` > 1 the workspace is coarsened too, as in §5.5's "double the
        sample spacing of every parameter and workspace dimension": every k-th value of each
        box axis (its last value kept, so the workspace keeps its extent) and 1/k of the
        solid angle's rings. With ``around`` (named axis values, e.g. a coarse optimum), each
        axis keeps only its values within ``radius`` grid steps of the given value.
        """
        d = self.model_dump()
        for name, a in self.design.axes.items():
            vals = a.axis(name).values
            if around is not None:  # the values within ``radius`` grid steps of ``around``
                i = int(np.argmin(np.abs(vals - around[name])))
                vals = vals[max(0, i - radius): i + radius + 1]
            d["design"]["axes"][name] = {"values": [float(v) for v in vals[::stride]]}
        if workspace_stride > 1:
            for name, a in self.workspace.axes.items():
                vals = Workspace.axis_values(f"workspace.axes.{name}", a.as_dict())
                keep = list(vals[::workspace_stride]) + ([vals[-1]] if (len(vals) - 1) % workspace_stride else [])
                d["workspace"]["axes"][name] = {"values": [float(v) for v in keep]}
            sa = d["workspace"]["solid_angle"]
            if sa is not None and sa.get("N") is not None:
                sa["N"] = max(1, round(sa["N"] / workspace_stride))
        d["design"]["initial"] = None
        d["search"]["warm_start"] = 1
        d["search"]["warm_start_workspace"] = 1
        return parse_study(d)

    def fingerprint(self) -> str:
        """Hash of everything that determines the result (not the method's tuning)."""
        d = self.model_dump(exclude={"search": {"chunk", "certificates"}, "name": True, "description": True})
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


class StudyValidationError(StudyError):
    """All validation errors of a study at once, one ``path = value: reason`` per line."""

    def __init__(self, errors: list[tuple[str, Any, str]]):
        self.errors = errors
        f, v, r = errors[0]
        StudyError.__init__(self, f, v, r)
        self.args = ("\n".join(f"{f} = {v!r}: {r}" for f, v, r in errors),)

    def __str__(self) -> str:
        return self.args[0]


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


def parse_study(data: dict[str, Any]) -> Study:
    """Validate a study given as a dict (e.g. parsed TOML)."""
    try:
        return Study.model_validate(data)
    except ValidationError as exc:
        errs = []
        for e in exc.errors():
            path = ".".join(str(p) for p in e["loc"]) or "study"
            msg = e["msg"]
            if e["type"] == "extra_forbidden":
                msg = "unknown key"
            errs.append((path, e.get("input"), msg))
        raise StudyValidationError(errs) from None


def load_study(path: str | Path) -> Study:
    """Read and validate a TOML study file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise StudyError("study file", str(p), exc.strerror or "cannot be read") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyError("study file", str(p), f"not valid TOML: {exc}") from None
    robot = data.get("robot")
    if isinstance(robot, str) and is_file_robot(robot):  # a robot file is relative to the study file
        path, _, cls = robot.rpartition(":")
        if not Path(path).expanduser().is_absolute():
            data["robot"] = f"{(p.parent / path).resolve()}:{cls}"
    return parse_study(data)


def _check_kernel(study: Study, spec, design: DesignSpace, workspace: Workspace, initial: int, poses: int = 16) -> None:
    """Run the matrix kernel on the first candidate at a few poses: it must return a number ≥ 0
    (or inf), must not raise, and must write nothing outside its declared rows × cols."""
    from isocull.engine.svd import MAX_DIM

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


@dataclass(frozen=True)
class Problem:
    """Everything the engine needs, built once from a study."""

    study: Study
    robot: type
    design: DesignSpace
    workspace: Workspace
    index_kind: int
    rows: int
    cols: int
    ctx: tuple
    initial: int
    kernels: Kernels

    @property
    def is_gii(self) -> bool:
        return self.index_kind == INDEX_GII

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
        robot = get_robot(study.robot)
        spec = robot.spec(study.matrix)
        m, n = spec.rows, spec.cols
        sc = study.scaling
        conv = Convention.parse(sc.convention or spec.convention)
        joint_dim, task_dim = (n, m) if conv == Convention.SERIAL else (m, n)

        # parameter vector: robot parameters, the robot's own derived values (parameter_extra), then
        # scaling design variables
        extra = dict(getattr(robot, "parameter_extra", {}))
        for where, names in (("design.axes", study.design.axes), ("design.derived", study.design.derived),
                             ("robot_parameters", study.robot_parameters)):
            for name in names:
                if name in extra:
                    raise StudyError(f"{where}.{name}", name,
                                     f"is computed by {robot.name} itself (parameter_extra: {extra[name]!r})")
        params = [*robot.parameters, *extra]
        joint = list(sc.joint) if sc.joint is not None else [1.0] * joint_dim
        if len(joint) != joint_dim:
            raise ShapeError("scaling.joint", (len(joint),), f"({joint_dim},): one entry per {'joint' if conv != Convention.MASS else 'force'} axis of the {m}×{n} {study.matrix}")
        for j, v in enumerate(joint):
            if isinstance(v, str):
                if v in robot.parameters or v in extra:
                    raise StudyError(f"scaling.joint[{j}]", v, "names a robot parameter; use a new variable name")
                if v not in params:
                    params.append(v)
            elif not (math.isfinite(v) and v > 0):
                raise StudyError(f"scaling.joint[{j}]", v, "actuator maxima must be finite and > 0")
        # auxiliary design variables: names that are not robot parameters (e.g. §5.4's ratio L,
        # with l4 = "L*l6"); each must feed a derived parameter, a constraint or S_J, so that a
        # misspelt parameter name is an error rather than a variable nobody reads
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
        design = DesignSpace.build(axes, params, fixed, {**study.design.derived, **extra}, study.design.constraints)
        if design.size > 2**40:
            raise StudyError("design.axes", design.size, "more than 2⁴⁰ designs")

        # workspace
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

        # scaling
        if isinstance(sc.task, str):
            from isocull.model.hand import task_preset

            task = task_preset(sc.task)
            if len(task) != task_dim:
                raise ShapeError("scaling.task", (len(task),), f"({task_dim},): the preset {sc.task!r} has {len(task)} "
                                 f"entries, the {m}×{n} {study.matrix} has {task_dim} task axes")
        else:
            task = sc.task if sc.task is not None else [1.0] * task_dim
        if len(task) != task_dim:
            raise ShapeError("scaling.task", (len(task),), f"({task_dim},): one maximum per task axis of the {m}×{n} {study.matrix}")
        rot_col, frame = -1, FRAME_BASE
        alpha = math.radians(sc.task_rotation_deg)
        if sc.task_frame == "end-effector":
            if sc.task_rotation is not None:
                raise StudyError("scaling.task_rotation", sc.task_rotation, "use task_rotation_deg with an end-effector frame")
            rot_col, frame = _frame_columns(sc, robot, task_dim)
        elif sc.frame_angle is not None or sc.frame_angles is not None:
            raise StudyError("scaling.task_frame", sc.task_frame, 'frame_angle(s) need task_frame = "end-effector"')
        if frame == FRAME_SPATIAL and alpha != 0.0:
            raise StudyError("scaling.task_rotation_deg", sc.task_rotation_deg, "a planar α does not apply to a spatial end-effector frame")
        S_T = task_scaling(task, 0.0 if rot_col >= 0 else alpha, sc.task_rotation)
        T = task_matrix(S_T, conv)
        scaled = int(sc.task is not None or sc.joint is not None or sc.task_rotation is not None or alpha != 0.0 or rot_col >= 0)
        diagonal = int(np.count_nonzero(T - np.diag(np.diag(T))) == 0)
        sj_slot = np.array([slots[v] if isinstance(v, str) else -1 for v in joint], dtype=np.int64)
        sj_fixed = np.array([1.0 if isinstance(v, str) else float(v) for v in joint])
        kind = INDEX_KINDS[study.index]
        if study.augmented and kind == INDEX_GII:
            raise StudyError("augmented", True, "s'' (5.29) applies to local (minimax) indices, not the GII")
        d_slots, sizes, offs, vals = design.kernel_arrays()
        ip = np.array([int(conv), m, n, kind, int(study.augmented), rot_col, scaled, diagonal, frame,
                       int(study.search.certificates), design.tail_pc], dtype=np.int64)
        ctx = (
            d_slots, sizes, offs, vals,
            np.ascontiguousarray(design.template),
            workspace.points,
            sj_slot, sj_fixed,
            np.ascontiguousarray(T), np.asarray(task, dtype=np.float64),
            ip, np.array([alpha]),
            design.code, design.consts,
            workspace.order,
            np.ascontiguousarray(design.tail_table), design.tail_table_slots,
        )
        initial = design.center()
        if study.design.initial:
            init = {k: (math.radians(v) if k in study.design.axes and study.design.axes[k].deg else v)
                    for k, v in study.design.initial.items()}
            initial = design.index_of(init)
        try:
            kernels = build_kernels(spec.kernel)
        except Exception as exc:  # a user robot's kernel that numba cannot compile
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise StudyError("robot", study.robot, f"the {study.matrix!r} kernel does not compile for "
                             f"(p: float64[:], x: float64[:], out: float64[:, :]) -> float: {first}") from None
        _check_kernel(study, spec, design, workspace, initial)
        return cls(study, robot, design, workspace, kind, m, n, ctx, initial, kernels)
