"""Self-contained HTML reports of studies: ``isocull report``.

A report is one HTML file (:mod:`isocull.viz.html`: inline CSS, every figure an inline base64 PNG, no script
and no external URL), so it opens from disk and can be mailed or archived as it is. :func:`render_report`
covers one solved study: its definition, the optimum with its poses x̲ and x̃, the GII (3.13), the per-loop
table in the layout of Table 5.8, the effort against exhaustive search (Table 5.9), and figures
(:mod:`isocull.viz.report_figures`: σ_min and σ_max of the optimum over the workspace, the culling progress
and, for a robot that draws itself, the optimal mechanism over its workspace). :func:`study_report` and
:func:`write_report` take a file instead (:func:`~isocull.viz.inputs.load_input`: a study is solved by
:func:`isocull.api.solve`). The reproduction pages of ``isocull reproduce --html`` are
:mod:`isocull.viz.reproduction_pages` (re-exported here).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from isocull.engine.evaluate import MAX_POSES
from isocull.errors import StudyError
from isocull.result import Result
from isocull.study.problem import Problem
from isocull.viz.html import esc as _e
from isocull.viz.html import figure as _figure
from isocull.viz.html import fmt as _f
from isocull.viz.html import kv as _kv
from isocull.viz.html import named as _named
from isocull.viz.html import note as _note
from isocull.viz.html import page as _page
from isocull.viz.html import table as _table
from isocull.viz.inputs import load_input, load_result
from isocull.viz.report_figures import mechanism_figure, progress_figure, sigma_figure
from isocull.viz.reproduction_pages import reproduction_page, write_reproduction_pages

__all__ = ["MAX_POSES", "load_input", "load_result", "render_report", "report_output", "reproduction_page",
           "study_report", "write_report", "write_reproduction_pages"]


def _axis_text(name: str, a, n: int) -> str:
    u = "°" if a.deg else ""
    if a.value is not None:
        return f"{name} = {_f(a.value)}{u} (fixed)"
    if a.values is not None:
        return f"{name} ∈ {{{', '.join(_f(v) + u for v in a.values)}}} ({n} values)"
    return f"{name}: {_f(a.min)}{u} … {_f(a.max)}{u}, step {_f(a.step)}{u} ({n:,} values{', half' if a.half else ''})"


def _study_rows(study, problem) -> list[tuple[str, str]]:
    from isocull.model.workspace import Workspace

    rob, spec, sc, ds = problem.robot, problem.robot.spec(study.matrix), study.scaling, study.design
    sizes = {a.name: len(a) for a in problem.design.axes}
    fixed = ", ".join(f"{k} = {_f(study.robot_parameters.get(k, rob.defaults[k]))}"
                      + ("" if k in study.robot_parameters else " (default)")
                      for k in rob.parameters if k not in ds.axes and k not in ds.derived)
    ws = [_axis_text(k, a, len(Workspace.axis_values(k, a.as_dict()))) for k, a in study.workspace.axes.items()]
    if (s := study.workspace.solid_angle) is not None:
        ws.append(f"solid angle ({s.tip}, {s.sweep}): tip ≤ {_f(s.tip_max_deg)}°, N = {s.N or 'by (B.3)/(B.4)'}")
    scal = [f"convention {sc.convention or spec.convention}", f"S'_T = {sc.task or 'I'}", f"S_J = {sc.joint or 'I'}"]
    if sc.task_rotation_deg or sc.task_rotation:
        scal.append(f"S'_R: {sc.task_rotation or f'α = {_f(sc.task_rotation_deg)}°'}")
    if sc.task_frame != "base":
        scal.append(f"task frame: end-effector ({sc.frame_angle or sc.frame_angles})")
    br = lambda xs: "<br>".join(map(_e, xs)) or "—"  # noqa: E731
    rows = [("robot", _e(f"{study.robot} — parameters {', '.join(rob.parameters)}; pose {', '.join(rob.pose)}")),
            ("matrix", _e(f"{study.matrix} ({spec.rows}×{spec.cols}): {spec.doc}")),
            ("index, method", _e(f"{study.index}{' (augmented, 5.29)' if study.augmented else ''}; {study.method}")),
            ("design axes", br(_axis_text(k, a, sizes[k]) for k, a in ds.axes.items()))]
    rows += [("derived", br(f"{k} = {v}" for k, v in ds.derived.items()))] if ds.derived else []
    rows += [("constraints", br(ds.constraints))] if ds.constraints else []
    return rows + [("fixed parameters", _e(fixed or "none")), ("workspace", br(ws)), ("scaling", br(scal))]


def _loops_html(res: Result) -> str:
    if not res.loops:
        return _note(f"{res.method} search: no culling loops.")
    L = res.loops
    rows = [[_f(r.loop), _f(r.present), _f(r.culled), _f(r.design_evaluations), _f(r.workspace_evaluations),
             _f(r.total_evaluations), _f(r.candidate_value) + ("" if r.complete else " (cut)"), _f(r.incumbent_value)]
            for r in L]
    tot = ["Total", "n/a", *(_f(sum(getattr(r, a) for r in L)) for a in ("culled", "design_evaluations",
                                                                           "workspace_evaluations", "total_evaluations")), "", ""]
    head = ["loop", "designs present", "culled", "design evaluations", "workspace evaluations", "total evaluations",
            "candidate value", "ŝ"]
    cut = ("<p class='sub'>(cut): the candidate's workspace search stopped once it was proven no better than ŝ (§5.5); "
           "its value is then an upper bound.</p>") if not all(r.complete for r in L) else ""
    t59 = [[k, *(_f(v[c]) for c in ("design", "workspace", "total"))] for k, v in res.totals().items()]
    return _table(head, rows, num=1, total=tot) + cut + _table(["Table 5.9", "design", "workspace", "total"], t59, num=1)


def study_report(input: str | Path, study: str | Path | None = None, max_poses: int = MAX_POSES,
                 log: Callable[[str], Any] | None = None) -> str:
    """The self-contained HTML report of a study file (run first, by its method) or of a ``--json`` result.

    :func:`~isocull.viz.inputs.load_input`, then :func:`render_report`.

    Args:
        input: a STUDY.toml, or a RESULT.json written by ``isocull run --json``.
        study: the study file of a RESULT.json (default: the one the result names, if any).
        max_poses: the most poses at which the optimum is evaluated for the σ figure.
        log: called with a line of progress, if given.

    Raises:
        StudyError: a missing or invalid file, a result without an optimum, or a study that does not match the result.
    """
    res, problem, where = load_input(input, study, log)
    return render_report(res, problem, input, where, max_poses=max_poses, log=log)


def render_report(res: Result, problem: Problem | None, source: str | Path, study_file: str | Path | None = None,
                  max_poses: int = MAX_POSES, log: Callable[[str], Any] | None = None) -> str:
    """The self-contained HTML report of a solved study: its definition, the optimum, the loops, the effort, figures.

    Args:
        res: the result, with an optimum.
        problem: the built study of ``res`` (None: the report says that the σ maps and the drawing need it).
        source: the file the result came from (a STUDY.toml or a RESULT.json), named on the page.
        study_file: the study file, if it is another file than ``source``.
        max_poses: the most poses at which the optimum is evaluated for the σ figure.
        log: called with a line of progress, if given.
    """
    p, where = Path(source), (None if study_file is None else Path(study_file))
    st = problem.study if problem else None
    deg = frozenset(k for k, a in {**st.design.axes, **st.workspace.axes}.items() if a.deg) if st else frozenset()
    deg |= {k for k, v in (st.design.derived.items() if st else ()) if v.strip() in deg}  # a tie to a degree axis
    label = "GII" if res.index == "gii" else f"min_x {res.index}"
    badge = {"optimal": "ok", "stopped": "warn"}.get(res.status.value, "bad")
    b = [f"<h1>{_e(st.name if st else p.stem)} <span class='badge {badge}'>{_e(res.status.value)}</span></h1>",
         f"<p class='sub'>{_e(st.description if st and st.description else '')}<br>Source: <code>{_e(p)}</code>"
         f"{f' (study <code>{_e(where)}</code>)' if where and where != p else ''}.</p>",
         f"<p class='big'>{_e(label)} = {_f(res.value)} at {_e(_named(res.optimum, deg))}</p>",
         "<div class='cols'><div><h2>Study</h2>"]
    if st:
        b.append(_kv(_study_rows(st, problem)))
    else:
        b += [_note("The result names no study file (pass --study STUDY.toml): the study's definition, the σ maps and "
                    "the drawing need it."), _kv([("method, index", _e(f"{res.method}, {res.index}")),
                                                 ("design variables", _e(", ".join(res.optimum)))])]
    b += ["</div><div><h2>Optimum</h2>", _kv(
        [("status", _e(f"{res.status.value}: {res.message}")), (label, _f(res.value)),
         *[(k, _e(_named({k: v}, deg).split(" = ", 1)[1])) for k, v in res.optimum.items()],
         ("x̲ (worst σ_min)" if res.index == "gii" else "x̲ (worst s)", _e(_named(res.x_min, deg))),
         ("x̃ (largest σ_max)", _e(_named(res.x_max, deg) if res.x_max else "— (GII only)")),
         ("σ_min, σ_max", f"{_f(res.sigma_min)}, {_f(res.sigma_max)}"), ("design index", _f(res.design_index))])]
    if res.on_boundary:
        b.append(_note(f"The optimum lies on the edge of design axis {', '.join(res.on_boundary)}: widening its range "
                       "may improve it."))
    warm = f", warm start {_f(res.warm_start_evaluations)}" if res.warm_start_evaluations else ""
    b += ["<h2>Effort</h2>", _kv([
        ("designs N (feasible)", f"{_f(res.N)} ({_f(res.N_feasible)})"), ("poses M", _f(res.M)),
        ("evaluations", f"{_f(res.evaluations)} (design {_f(res.design_evaluations)}, workspace "
                        f"{_f(res.workspace_evaluations)}{warm})"),
        ("exhaustive N×M", _f(res.exhaustive_evaluations)),
        ("global search : culling", f"{res.ratio:,.1f} : 1" if math.isfinite(res.ratio) else "n/a"),
        ("unreachable / non-finite", f"{_f(res.unreachable)} / {_f(res.nonfinite)} pairs (treated as singular)"),
        ("wall / compile", f"{res.wall_s:.3f} s / {res.compile_s:.2f} s")]), "</div></div>",
        "<h2>Culling loops (Table 5.8)</h2>", _loops_html(res), "<h2>Figures</h2>"]
    if problem is not None:
        if log:
            log("evaluating the optimum over the workspace…")
        b.append(_figure(*sigma_figure(problem, res, max_poses)))
    if res.loops:
        b.append(_figure(progress_figure(res), "Designs present at the start of each loop and alive after it (log "
                         "scale), the best value ŝ after each loop and the candidate's value."))
    if problem is None:
        b.append(_note("No σ maps and no drawing: they need the study (pass --study STUDY.toml)."))
    else:
        uri, cap = mechanism_figure(problem, res)
        b.append(_figure(uri, cap) if uri else _note(cap))
    return _page(f"isocull report: {st.name if st else p.stem}", "".join(b))


def report_output(output: str | Path) -> Path:
    """``output`` as the path of a report to write: checked before any work (its folder must exist).

    Raises:
        StudyError: field ``--output``: ``output`` is a folder, or its folder does not exist.
    """
    out = Path(output)
    if not out.parent.is_dir() or out.is_dir():
        raise StudyError("--output", str(out), "is a folder" if out.is_dir() else "its folder does not exist")
    return out


def write_report(input: str | Path, output: str | Path, **kw: Any) -> Path:
    """Write :func:`study_report` of ``input`` (keywords as there) to ``output``, whose folder must exist."""
    out = report_output(output)
    out.write_text(study_report(input, **kw), encoding="utf-8")
    return out
