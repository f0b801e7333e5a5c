"""The inputs of a study report: a ``run --json`` result read back, or a study solved by the front door.

:func:`load_result` reads the JSON of ``isocull run --json``; :func:`load_input` returns what
:func:`isocull.viz.report.render_report` needs (the result, the built problem and the study file) for a
RESULT.json or a STUDY.toml, solving a study through :func:`isocull.api.solve`.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from isocull.errors import StudyError
from isocull.result import LoopRow, Result, Status
from isocull.study import Problem, load_study

__all__ = ["load_input", "load_result"]

_LOOP_FIELDS = {f.name for f in dataclasses.fields(LoopRow)}


def _num(v: Any) -> float:
    return math.nan if v is None else float(v)


def load_result(path: str | Path, field: str = "input") -> tuple[Result, Path | None]:
    """Read the JSON of ``isocull run --json``: the result and the study file it names (key ``study``), if any.

    Raises:
        StudyError: naming ``field`` and the path: a missing file, invalid JSON, not a result, or no optimum.
    """
    p = Path(path)
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise StudyError(field, str(p), exc.strerror or "cannot be read") from None
    except (ValueError, UnicodeDecodeError) as exc:
        raise StudyError(field, str(p), f"not valid JSON: {exc}") from None
    if not isinstance(d, dict):
        raise StudyError(field, str(p), "not a result: expected the JSON object of `isocull run --json`")
    pose = lambda v: None if v is None else {k: _num(x) for k, x in v.items()}  # noqa: E731
    opt = lambda k: None if d.get(k) is None else float(d[k])  # noqa: E731
    try:
        res = Result(
            status=Status(d["status"]), message=str(d.get("message", "")), method=str(d["method"]), index=str(d["index"]),
            design_index=int(d["design_index"]), optimum={k: _num(v) for k, v in (d.get("optimum") or {}).items()},
            value=_num(d.get("value")), x_min=pose(d.get("x_min")), x_max=pose(d.get("x_max")),
            sigma_min=opt("sigma_min"), sigma_max=opt("sigma_max"),
            **{k: int(d[k]) for k in ("N", "N_feasible", "M", "evaluations", "design_evaluations",
                                      "workspace_evaluations", "unreachable", "nonfinite")},
            loops=tuple(LoopRow(**{k: (_num(v) if k.endswith("_value") else v) for k, v in r.items() if k in _LOOP_FIELDS})
                        for r in d.get("loops") or ()),
            warm_start_evaluations=int(d.get("warm_start_evaluations") or 0), wall_s=_num(d.get("wall_s", 0.0)),
            compile_s=_num(d.get("compile_s", 0.0)), on_boundary=tuple(d.get("on_boundary") or ()))
    except KeyError as exc:
        raise StudyError(field, str(p), f"not a result of `isocull run --json`: no key {exc.args[0]!r}") from None
    except (TypeError, ValueError, AttributeError) as exc:
        raise StudyError(field, str(p), f"not a result of `isocull run --json`: {exc}") from None
    if not 0 <= res.design_index < max(res.N, 1) or not res.optimum or not math.isfinite(res.value):
        raise StudyError(field, str(p), f"the result has no optimum (status {res.status.value}: {res.message})")
    study = d.get("study")
    if not isinstance(study, str) or not study:
        return res, None
    s = Path(study).expanduser()
    return res, (s if s.is_absolute() or not (p.parent / s).exists() else p.parent / s)


def load_input(input: str | Path, study: str | Path | None = None,
               log: Callable[[str], Any] | None = None) -> tuple[Result, Problem | None, Path | None]:
    """What a study report shows: (result, problem or None, the study file or None).

    Args:
        input: a STUDY.toml (built and solved here by its own method, :func:`isocull.api.solve`) or a
            RESULT.json written by ``isocull run --json`` (read by :func:`load_result`).
        study: the study file of a RESULT.json (default: the one the result names, if any); the problem is
            built from it and checked against the result (N, M and the optimum's values).
        log: called with a line of progress, if given.

    Raises:
        StudyError: a missing or invalid file, a result without an optimum, or a study that does not match the
            result (field ``--study`` or the study named by the result).
    """
    from isocull.api import solve

    p = Path(input)
    if p.suffix.lower() != ".json":
        problem = Problem.from_study(load_study(p))
        if log:
            log(f"running {p} ({problem.study.method}: {problem.design.size:,} designs × {problem.workspace.size:,} poses)…")
        res = solve(problem)
        if res.design_index < 0:
            raise StudyError("input", str(p), f"the study has no optimum ({res.status.value}: {res.message})")
        return res, problem, p
    res, named = load_result(p)
    spath, field = (Path(study), "--study") if study else (named, "study (named by the result)")
    if spath is None:
        return res, None, None
    try:
        problem = Problem.from_study(load_study(spath))
    except StudyError as exc:
        raise (StudyError(field, str(spath), exc.reason) if exc.field == "study file" else exc) from None
    vals = problem.design_values(res.design_index) if res.design_index < problem.design.size else {}
    if ((problem.design.size, problem.workspace.size) != (res.N, res.M)
            or any(not math.isclose(vals.get(k, math.nan), v, rel_tol=1e-9, abs_tol=1e-12) for k, v in res.optimum.items())):
        raise StudyError(field, str(spath), f"does not match the result: N = {problem.design.size:,}, M = "
                         f"{problem.workspace.size:,} (result: {res.N:,}, {res.M:,}), or another optimum")
    return res, problem, spath
