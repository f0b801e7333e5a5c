"""`isocull report` and `isocull reproduce --html`: self-contained HTML pages (isocull.viz.report).

The study is the shipped Table 4.1 row 1 (planar RR, inertia GII; 36,481 designs × 121 poses, culled
in well under a second once compiled). Browser tests need ``pip install 'playwright>=1.40'`` and
Debian's ``chromium``; without them they skip with the reason. ``ISOCULL_SCREENSHOT=1`` also writes
docs/figures/report-example.png.
"""

from __future__ import annotations

import base64
import contextlib
import io
import json
import math
import os
import re
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from browser import playwright_and_chromium

from isocull.cli.main import main
from isocull.reproduce import Reproduction
from isocull.studies import study_path
from isocull.engine import evaluate_poses
from isocull.robots import get_robot, known_robots
from isocull.study import Problem, load_study
from isocull.viz.report import reproduction_page

ROOT = Path(__file__).resolve().parents[1]
FIGURE = ROOT / "docs" / "figures" / "report-example.png"
STUDY = study_path("table-4.1-row1")
IMG = re.compile(r'<img src="data:image/png;base64,([A-Za-z0-9+/=]+)"')
EXTERNAL = re.compile(r"""(?:src|href)\s*=\s*["']?\s*(?:https?:)?//""", re.I)


def _cli(*argv: str) -> tuple[int, str]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        rc = main(list(argv))
    return rc, out.getvalue()


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    """The report of the study file, its `run --json` result, and the report of that result."""
    d = tmp_path_factory.mktemp("report")
    rc, text = _cli("run", STUDY, "--json")
    assert rc == 0
    result = d / "result.json"
    result.write_text(text)
    assert _cli("report", STUDY, "-o", str(d / "study.html"), "--quiet")[0] == 0
    assert _cli("report", str(result), "-o", str(d / "result.html"), "--quiet")[0] == 0
    return SimpleNamespace(dir=d, result=json.loads(text), result_file=result,
                           study=(d / "study.html").read_text(encoding="utf-8"),
                           from_json=(d / "result.html").read_text(encoding="utf-8"))


def _self_contained(page: str) -> list[bytes]:
    """Assert the page loads nothing from elsewhere; return its inline PNGs (each a valid PNG)."""
    assert not EXTERNAL.search(page), "an external src/href"
    assert not re.search(r"(?:src|href)\s*=\s*[\"']?\s*https?:", page, re.I)
    assert "<script" not in page and "<link" not in page and "@import" not in page
    pngs = [base64.b64decode(b) for b in IMG.findall(page)]
    assert page.count("<img") == len(pngs), "an <img> that is not an inline PNG"
    assert all(p.startswith(b"\x89PNG\r\n\x1a\n") and len(p) > 2000 for p in pngs)
    return pngs


def _loop_cells(r: dict) -> str:
    cells = [f"{r['present']:,}", f"{r['culled']:,}", f"{r['design_evaluations']:,}",
             f"{r['workspace_evaluations']:,}", f"{r['design_evaluations'] + r['workspace_evaluations']:,}"]
    return f"<tr><td>{r['loop']}</td>" + "".join(f'<td class="n">{c}</td>' for c in cells)


@pytest.mark.parametrize("which", ["study", "from_json"])
def test_report_shows_optimum_loops_effort_and_figures(pages, which):
    """The report of a study file and of its `--json` result name the optimum and its GII, list every culling
    loop in Table 5.8's columns, give the effort against exhaustive search, and embed ≥ 3 inline PNG figures
    (σ maps, culling progress, the planar mechanism) and nothing from the network."""
    page, res = getattr(pages, which), pages.result
    assert len(_self_contained(page)) >= 3
    assert f"GII = {res['value']:.6g} at l1 = 7.9, l2 = 8.7" in page
    assert res["optimum"] == {"l1": 7.9, "l2": 8.7} and res["study"] == str(Path(STUDY).resolve())
    assert "x = -3, y = 14" in page and "x = 0, y = 5" in page  # x̲, x̃ of the result
    assert res["x_min"] == {"x": -3.0, "y": 14.0} and res["x_max"] == {"x": 0.0, "y": 5.0}
    for h in ("loop", "designs present", "culled", "design evaluations", "workspace evaluations", "candidate value", "ŝ"):
        assert f">{h}</th>" in page
    for r in res["loops"]:
        assert _loop_cells(r) in page
    assert page.count('<tr class="total">') == 1 and len(res["loops"]) == 3
    assert f"{res['exhaustive_evaluations']:,}" in page and f"{res['ratio']:,.1f} : 1" in page
    assert "optimal" in page and res["message"] in page
    assert "planar-rr — parameters" in page and "l1: 1 … 20, step 0.1 (191 values)" in page and "convention mass" in page
    assert "all 121 poses" in page  # no subsampling for a small workspace


def test_write_report_from_python_equals_the_command(pages, tmp_path):
    """viz.report.write_report(STUDY, FILE) (solving through isocull.api) writes the page `isocull report` writes,
    up to the wall and compile times; render_report of the result and problem gives that page too."""
    from isocull.api import solve
    from isocull.viz.report import render_report, write_report

    wall = re.compile(r"<tr><th>wall / compile</th><td>[^<]*</td></tr>")
    out = write_report(STUDY, tmp_path / "w.html")
    assert wall.sub("", out.read_text(encoding="utf-8")) == wall.sub("", pages.study)
    problem = Problem.from_study(load_study(STUDY))
    assert wall.sub("", render_report(solve(problem), problem, STUDY, STUDY)) == wall.sub("", pages.study)


def test_report_of_a_result_without_its_study(pages, tmp_path):
    """A result that names no study still reports the optimum, the loops and the progress figure, and says that
    the σ maps and the drawing need --study; with --study they are back."""
    bare = {k: v for k, v in pages.result.items() if k != "study"}
    f = tmp_path / "bare.json"
    f.write_text(json.dumps(bare))
    out = tmp_path / "bare.html"
    assert _cli("report", str(f), "-o", str(out), "--quiet")[0] == 0
    page = out.read_text()
    assert len(_self_contained(page)) == 1 and "pass --study STUDY.toml" in page
    assert f"{bare['value']:.6g}" in page and all(_loop_cells(r) in page for r in bare["loops"])
    assert _cli("report", str(f), "--study", STUDY, "-o", str(out), "--quiet")[0] == 0
    assert len(_self_contained(out.read_text())) >= 3


def test_sigma_over_the_workspace_matches_the_engine():
    """The optimum's σ_min and σ_max evaluated pose by pose (engine.evaluate_poses) have the extremes the search
    reported (min σ_min, max σ_max, their ratio the GII (3.13)); a subsample keeps the requested poses and the same
    values there, and so do poses given by index (sorted, each once); an index outside the workspace is refused."""
    from isocull.api import cull

    problem = Problem.from_study(load_study(STUDY))
    res = cull(problem)
    idx, lo, hi, k = evaluate_poses(problem, res.design_index)
    assert k == 1 and len(idx) == res.M == 121 and np.isfinite(lo).all()
    assert lo.min() == pytest.approx(res.sigma_min, rel=1e-12) and hi.max() == pytest.approx(res.sigma_max, rel=1e-12)
    assert lo.min() / hi.max() == pytest.approx(res.value, rel=1e-12)
    sub, slo, shi, sk = evaluate_poses(problem, res.design_index, max_poses=40, keep=(5, 77))
    assert sk == 2 and {5, 77} <= set(sub.tolist()) and len(sub) <= 40 + 2
    assert np.array_equal(slo, lo[sub]) and np.array_equal(shi, hi[sub])
    some = evaluate_poses(problem, res.design_index, poses=[77, 3, 77, 120])
    assert some.poses.tolist() == [3, 77, 120] and some.step == 1
    assert np.array_equal(some.sigma_min, lo[[3, 77, 120]]) and np.array_equal(some.sigma_max, hi[[3, 77, 120]])
    with pytest.raises(IndexError, match="121"):
        evaluate_poses(problem, res.design_index, poses=[0, 121])


def _length(a, b) -> float:
    return float(np.hypot(*(np.asarray(b) - np.asarray(a))))


def _lines(robot: str, values: dict[str, float], pose: dict[str, float]):
    return get_robot(robot).lines(values, pose)


def test_mechanism_drawings_follow_the_kinematics():
    """Each planar robot draws its kinematic chain (RobotBase.lines): links of the robot's lengths, ending at the
    pose (the five-bar's two arms meet there); an unreachable pose gives no lines ([]), a robot without a drawing
    None."""
    from isocull.robots import FiveBar
    from isocull.robots.five_bar import five_bar_point

    (arm,) = _lines("planar-rr", {"l1": 8.0, "l2": 7.0, "elbow": 1.0}, {"x": 3.0, "y": 10.0})
    assert _length(arm[0], arm[1]) == pytest.approx(8.0) and _length(arm[1], arm[2]) == pytest.approx(7.0)
    assert tuple(arm[0]) == (0.0, 0.0) and arm[2] == pytest.approx([3.0, 10.0])
    assert _lines("planar-elbow", {"l1": 5.0, "l2": 4.0, "elbow": 1.0}, {"x": 20.0, "y": 0.0}) == []
    (rrr,) = _lines("planar-rrr", {"l1": 6.0, "l2": 6.0, "l3": 2.0, "elbow": -1.0}, {"x": 2.0, "y": 8.0, "theta": 1.2})
    assert [_length(rrr[i], rrr[i + 1]) for i in range(3)] == pytest.approx([6.0, 6.0, 2.0])
    assert math.atan2(*(rrr[3] - rrr[2])[::-1]) == pytest.approx(1.2) and rrr[3] == pytest.approx([2.0, 8.0])
    assert _lines("planar-rrr", {"l1": 6.0, "l2": 6.0, "l3": 2.0, "elbow": 1.0}, {"x": 30.0, "y": 0.0, "theta": 0.0}) == []
    (rpr,) = _lines("planar-rpr", {"l1": 2.0}, {"x": 1.0, "y": 6.0, "theta": 0.5})
    assert _length(rpr[1], rpr[2]) == pytest.approx(2.0) and rpr[2] == pytest.approx([1.0, 6.0])
    par = _lines("planar-parallel", {"l1": 3.0, "l2": 4.0, "l3": 5.0, "l4": 20.0, "theta0": 30.0},
                 {"x": 1.0, "y": -2.0, "theta": 0.3})
    assert [_length(leg[0], (0, 0)) for leg in par[:3]] == pytest.approx([20.0] * 3)
    assert [_length(leg[1], (1.0, -2.0)) for leg in par[:3]] == pytest.approx([3.0, 4.0, 5.0])
    assert np.array_equal(par[3][0], par[3][-1]) and len(par[3]) == 4  # the closed platform
    v = {**FiveBar.defaults, "l1": 1.5, "l2": 7.5, "l5": 7.0, "l3": 9.5, "l4": 9.0}
    base, left, right = _lines("five-bar", v, {"u": 0.2, "v": -0.3})
    end = five_bar_point(np.array([v[n] for n in FiveBar.parameters]), np.array([0.2, -0.3]))
    assert base == pytest.approx(np.array([(-1.5, 0.0), (1.5, 0.0)]))
    assert left[2] == pytest.approx(end) and right[2] == pytest.approx(end)
    assert [_length(left[0], left[1]), _length(left[1], left[2])] == pytest.approx([7.0, 9.0])
    assert [_length(right[0], right[1]), _length(right[1], right[2])] == pytest.approx([7.5, 9.5])
    assert _lines("five-bar", {**v, "r": 100.0}, {"u": 0.0, "v": 0.0}) == []
    assert _lines("stewart", {}, {}) is None


def test_a_robot_without_a_drawing_says_so():
    """For a robot that cannot draw itself (a spatial one: lines is None), the page gets a sentence naming it and
    the robots that draw instead of a figure; those are the six planar robots."""
    from isocull.viz.report_figures import drawn_robots, mechanism_figure

    rob = get_robot("stewart")
    problem = SimpleNamespace(robot=rob, design=SimpleNamespace(decode=lambda d: (dict(rob.defaults), None)),
                              workspace=SimpleNamespace(names=rob.pose, points=np.zeros((3, len(rob.pose)))))
    uri, note = mechanism_figure(problem, SimpleNamespace(design_index=0))
    assert uri is None and "No drawing" in note and "stewart" in note
    drawn = ["five-bar", "planar-elbow", "planar-parallel", "planar-rpr", "planar-rr", "planar-rrr"]
    assert drawn_robots() == drawn and f"({', '.join(drawn)})" in note
    assert set(known_robots()) - set(drawn) and all(get_robot(n).lines(get_robot(n).defaults, {}) is None
                                                   for n in set(known_robots()) - set(drawn))


def _no_optimum(tmp_path):
    f = tmp_path / "none.json"
    f.write_text(json.dumps({"status": "infeasible", "message": "no design satisfies the constraints", "method": "culling",
                             "index": "gii", "design_index": -1, "optimum": {}, "value": None, "N": 4, "N_feasible": 0,
                             "M": 3, "evaluations": 0, "design_evaluations": 0, "workspace_evaluations": 0,
                             "unreachable": 0, "nonfinite": 0, "loops": []}))
    return str(f)


INFEASIBLE = """
robot = "planar-rr"
matrix = "mass"
[design.axes]
l1 = { min = 6.0, max = 9.0, step = 1.0 }
l2 = { min = 6.0, max = 9.0, step = 1.0 }
[design]
constraints = ["l1 + l2 > 100"]
[workspace.axes]
x = { min = -5.0, max = 5.0, step = 5.0 }
y = { min = 5.0, max = 15.0, step = 5.0 }
"""

BAD = [  # (files to write, argv builder, what the message must name)
    ({}, lambda d, r: ["report", str(d / "missing.json")], lambda d: ["input", str(d / "missing.json"), "No such file"]),
    ({}, lambda d, r: ["report", str(d / "missing.toml")], lambda d: ["study file", str(d / "missing.toml")]),
    ({"bad.json": "{oops"}, lambda d, r: ["report", str(d / "bad.json")], lambda d: ["input", "bad.json", "not valid JSON"]),
    ({"list.json": "[1, 2]"}, lambda d, r: ["report", str(d / "list.json")], lambda d: ["input", "list.json", "not a result"]),
    ({"part.json": '{"status": "optimal"}'}, lambda d, r: ["report", str(d / "part.json")],
     lambda d: ["input", "part.json", "no key"]),
    ({"bad.toml": "robot = ["}, lambda d, r: ["report", str(d / "bad.toml")], lambda d: ["study file", "bad.toml", "TOML"]),
    ({"inf.toml": INFEASIBLE}, lambda d, r: ["report", str(d / "inf.toml")], lambda d: ["input", "inf.toml", "no optimum"]),
    ({}, lambda d, r: ["report", _no_optimum(d)], lambda d: ["input", "none.json", "no optimum", "infeasible"]),
    ({"inf.toml": INFEASIBLE}, lambda d, r: ["report", r, "--study", str(d / "inf.toml")],
     lambda d: ["--study", "inf.toml", "does not match"]),
    ({}, lambda d, r: ["report", r, "--study", str(d / "nope.toml")], lambda d: ["--study", "nope.toml"]),
    ({}, lambda d, r: ["report", STUDY, "-o", str(d / "no" / "dir" / "r.html")], lambda d: ["--output", "no/dir"]),
    ({}, lambda d, r: ["report", STUDY, "--max-poses", "0"], lambda d: ["--max-poses", "0"]),
    ({"file": "x"}, lambda d, r: ["reproduce", "fig-3.3", "--html", str(d / "file")], lambda d: ["--html", "file"]),
]


@pytest.mark.parametrize("files,argv,named", BAD)
def test_bad_input_exits_2_naming_the_argument(pages, tmp_path, capsys, files, argv, named):
    """Missing or invalid files, a result without an optimum, a study that does not match the result and bad
    options give exit code 2 and one message naming the argument and its value, never a traceback."""
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    assert main(argv(tmp_path, str(pages.result_file))) == 2
    err = capsys.readouterr().err
    assert all(s in err for s in named(tmp_path)), err
    assert "Traceback" not in err and not list(tmp_path.glob("*.html"))


def test_reproduce_html_pages_and_index(tmp_path, capsys):
    """`reproduce ID --quick --html DIR` writes DIR/ID.html (thesis vs ours rows with match status, notes, figures
    inline) and DIR/index.html linking every page written there with its match summary."""
    d = tmp_path / "html"
    assert main(["reproduce", "fig-3.3", "--quick", "--html", str(d)]) == 0
    assert main(["reproduce", "fig-5.2", "--quick", "--html", str(d), "--json"]) == 0
    out = capsys.readouterr().out
    assert json.loads(out.splitlines()[-1])["id"] == "fig-5.2" and "fig-3.3.html" in out
    assert sorted(p.name for p in d.iterdir()) == ["fig-3.3.html", "fig-5.2.html", "index.html"]
    index = (d / "index.html").read_text()
    _self_contained(index)
    for rid, n_rows, n_figs in (("fig-3.3", 3, 1), ("fig-5.2", 15, 2)):
        assert f"<a href='{rid}.html'>{rid}</a>" in index
        page = (d / f"{rid}.html").read_text()
        assert len(_self_contained(page)) == n_figs and "<a href='index.html'>" in page
        assert page.count("<span class='y'>yes</span>") == n_rows and "all match" in page
        assert "Conventions and notes" in page
    assert index.count("all match") == 2 and "<td class=\"n\">15</td>" in index


def test_reproduction_page_numbers_the_explanations():
    """Rows that differ carry the number of their explanation, listed in order; unexplained rows say NO."""
    rep = Reproduction("synthetic", "A made-up reproduction", seconds=1.0)
    rep.row("a", 1.0, 1.0, 0.1)
    rep.row("b", 1.0, 2.0, 0.1)
    rep.rows[-1]["explanation"] = "the thesis rounds <differently>"
    rep.row("c", 1.0, 3.0, 0.1)
    rep.report("d", 4.0, "not in the thesis")
    rep.notes.append("a note")
    page = reproduction_page(rep)
    assert "no (explained: 1)" in page and "<li>the thesis rounds &lt;differently&gt;</li>" in page
    assert "<span class='no'>NO</span>" in page and "1 unexplained" in page and "not in the thesis" in page
    assert "<li>a note</li>" in page and _self_contained(page) == []


# ---- in the browser --------------------------------------------------------------------------



def test_browser_renders_the_report(pages, tmp_path):
    """In headless Chromium the report (opened from a file:// URL) logs no console error or page error, every
    image decodes (naturalWidth > 0), and the page's width fits the viewport; a screenshot is saved (and, with
    ISOCULL_SCREENSHOT set, copied to docs/figures/report-example.png)."""
    sync_playwright, exe = playwright_and_chromium()
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, headless=True, args=["--no-sandbox"])
        try:
            page = browser.new_page(viewport={"width": 1200, "height": 900})
            errors: list[str] = []
            page.on("console", lambda m: errors.append(f"console.{m.type}: {m.text}") if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(f"pageerror: {e}"))
            requests: list[str] = []
            page.on("request", lambda r: requests.append(r.url))
            page.goto((pages.dir / "study.html").as_uri())
            page.wait_for_load_state("load")
            widths = page.evaluate("Array.from(document.images, i => i.complete ? i.naturalWidth : 0)")
            assert len(widths) >= 3 and all(w > 0 for w in widths), widths
            assert page.evaluate("document.documentElement.scrollWidth") <= 1200
            assert "GII = 0.0955555" in page.inner_text("main")
            shot = tmp_path / "report-example.png"
            page.screenshot(path=str(shot), full_page=True)
            assert shot.stat().st_size > 50_000
            assert errors == [] and all(u.startswith(("file:", "data:")) for u in requests), (errors, requests)
        finally:
            browser.close()
    if os.environ.get("ISOCULL_SCREENSHOT"):
        FIGURE.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(shot, FIGURE)
