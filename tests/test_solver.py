"""Solver behaviour: checkpoint/resume identity, statistics, NaN accounting, infeasible spaces."""

from __future__ import annotations

import numpy as np
import pytest

from isocull.search.culling import CullingSolver

from isocull.api import cull, exhaustive
from isocull.errors import CheckpointError
from isocull.result import Status
from isocull.study import Problem, parse_study


def _study(**over):
    d = {
        "robot": "planar-rr", "matrix": "mass", "index": "gii",
        "design": {"axes": {"l1": {"min": 4, "max": 12, "step": 0.2}, "l2": {"min": 4, "max": 12, "step": 0.2}}},
        "workspace": {"axes": {"x": {"min": -5, "max": 5, "step": 1}, "y": {"min": 5, "max": 15, "step": 1}}},
        "search": {"chunk": 97},
    }
    d.update(over)
    return parse_study(d)


def test_resume_after_interruption_gives_identical_result(tmp_path):
    """Stopping mid-run and resuming from the checkpoint reproduces the uninterrupted result."""
    problem = Problem.from_study(_study())
    total = {"n": 0}

    def count(ev):
        total["n"] += 1

    ref = CullingSolver(problem, callback=count).run()
    assert total["n"] > 30
    ck = tmp_path / "state.npz"
    for stop_at in (3, total["n"] // 2, total["n"] - 2):
        if ck.exists():
            ck.unlink()
        calls = {"n": 0}

        def stopper(ev):
            calls["n"] += 1
            return calls["n"] == stop_at

        first = CullingSolver(problem, checkpoint=ck, checkpoint_interval=1e9, callback=stopper).run()
        assert first.status == Status.STOPPED and ck.exists()
        resumed = CullingSolver(problem, checkpoint=ck).run()
        assert resumed.to_dict(timings=False) == ref.to_dict(timings=False)


def test_checkpoint_of_another_study_is_refused(tmp_path):
    """A checkpoint written for one study cannot silently seed another."""
    ck = tmp_path / "s.npz"
    CullingSolver(Problem.from_study(_study()), checkpoint=ck).run()
    other = _study(workspace={"axes": {"x": {"min": -4, "max": 4, "step": 1}, "y": {"min": 5, "max": 15, "step": 1}}})
    with pytest.raises(CheckpointError, match="another study"):
        CullingSolver(Problem.from_study(other), checkpoint=ck)
    (tmp_path / "junk.npz").write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="cannot be read"):
        CullingSolver(Problem.from_study(_study()), checkpoint=tmp_path / "junk.npz")


def test_statistics_add_up_like_table_5_8():
    """Per-loop rows: present_{i+1} = present_i − culled_i, totals sum, last loop culls to 1."""
    res = cull(_study())
    rows = res.loops
    assert rows[0].present == res.N_feasible
    for a, b in zip(rows, rows[1:]):
        assert b.present == a.present - a.culled
    assert rows[-1].present - rows[-1].culled == 1
    assert sum(r.design_evaluations for r in rows) == res.design_evaluations
    assert sum(r.workspace_evaluations for r in rows) == res.workspace_evaluations
    assert res.evaluations < res.exhaustive_evaluations and res.ratio > 1
    d = res.to_dict()
    assert d["exhaustive_evaluations"] == res.N_feasible * res.M
    t = d["totals"]  # Table 5.9
    assert t["minimum"]["design"] <= t["actual"]["design"] <= t["maximum"]["design"]
    assert t["actual"]["total"] == res.evaluations


def test_nonfinite_and_unreachable_pairs_are_counted():
    """Poses where D is infinite (singular J) or the arm cannot reach are counted, GII 0 there."""
    study = _study(design={"axes": {"l1": {"values": [5.0, 2.0]}, "l2": {"values": [4.0]}}},
                   workspace={"axes": {"x": {"values": [9.0, 3.0, 30.0]}, "y": {"value": 0.0}}})
    e = exhaustive(Problem.from_study(study))
    assert e.nonfinite >= 1 and e.unreachable >= 1
    assert e.value == 0.0 and e.status == Status.OPTIMAL and "singular" in e.message
    c = cull(study)
    assert c.value == 0.0 and c.design_index == e.design_index


def test_infeasible_space_is_a_status_not_an_exception():
    """Constraints that exclude every design give status INFEASIBLE."""
    study = _study(design={"axes": {"l1": {"values": [5.0]}, "l2": {"values": [4.0]}}, "constraints": ["l1 + l2 > 100"]})
    for r in (cull(study), exhaustive(Problem.from_study(study))):
        assert r.status == Status.INFEASIBLE and r.design_index == -1


def test_state_is_at_most_nine_bytes_per_design():
    """σ_min/σ_max bounds in float32 plus one alive byte."""
    solver = CullingSolver(Problem.from_study(_study()))
    assert solver.state_bytes_per_design == 9.0
    assert solver.executor.ub.dtype == np.float32


def test_on_boundary_names_the_axes_whose_edge_holds_the_optimum(capsys):
    """The optimum of the RR mass study sits inside l1's range only when the range is wide enough."""
    from isocull.cli.main import main

    wide = cull(_study())
    assert set(wide.on_boundary) <= {"l1", "l2"}
    narrow = cull(_study(design={"axes": {"l1": {"min": 4, "max": 6, "step": 0.2}, "l2": {"values": [8.0]}}}))
    ex = exhaustive(Problem.from_study(_study(design={"axes": {"l1": {"min": 4, "max": 6, "step": 0.2}, "l2": {"values": [8.0]}}})))
    assert narrow.on_boundary == ex.on_boundary == ("l1",)  # a one-value axis is never "on the boundary"
    assert narrow.to_dict()["on_boundary"] == ("l1",)
    assert wide.on_boundary == ()  # the wide grid's optimum is interior …
    o = wide.optimum
    sub = cull(_study(design={"axes": {k: {"values": [o[k] - 0.2, o[k], o[k] + 0.2]} for k in ("l1", "l2")}}))
    assert sub.optimum == o and sub.on_boundary == ()  # … and stays so on a 3 × 3 grid around it


def test_exhaustive_result_fields_are_in_their_places():
    """wall_s is the search time, warm_start_evaluations 0, loops empty (positional-order regression)."""
    ex = exhaustive(Problem.from_study(_study()))
    assert ex.warm_start_evaluations == 0 and isinstance(ex.warm_start_evaluations, int)
    assert ex.loops == () and ex.wall_s >= 0 and ex.compile_s >= 0


def test_checkpoint_of_an_older_state_format_is_refused_clearly(tmp_path):
    """A checkpoint whose state format differs (e.g. the string-keyed dict of format 1) is refused by name."""
    import json

    ck = tmp_path / "old.npz"
    problem = Problem.from_study(_study())
    stop = {"n": 0}

    def cb(ev):
        stop["n"] += 1
        return stop["n"] >= 3

    assert CullingSolver(problem, checkpoint=ck, callback=cb).run().status == Status.STOPPED
    with np.load(ck) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays["meta"]))
    meta["state"] = {"phase": "sweep", "pos": 0, "s_hat": 0.1}  # format 1 had no version
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez(ck, **arrays)
    with pytest.raises(CheckpointError, match="another isocull version"):
        CullingSolver(problem, checkpoint=ck)



@pytest.mark.parametrize("block", [7, 4096])
def test_result_does_not_depend_on_the_thread_count(block):
    """The engine's tasks run on threads; every count, loop and the optimum are the same on 1, 2 and 3.

    Small blocks make the workspace searches run many rounds (truncated ones stop mid-round);
    tests/test_stewart.py does the same for 6 × 6 problems with certificates.
    """
    import numba

    old = numba.get_num_threads()
    problem = Problem.from_study(_study(search={"chunk": 97, "block": block}))
    try:
        out = {}
        for nt in (1, 2, min(3, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(nt)
            out[nt] = CullingSolver(problem).run().to_dict(timings=False)
    finally:
        numba.set_num_threads(old)
    assert out[1]["loops"] and out[1]["value"] > 0
    assert all(v == out[1] for v in out.values())


def test_prefetch_hint_compiles_for_any_layout_and_changes_nothing():
    """isocull.engine.kernels.prefetch_row (the workspace search's pose prefetch) on C-contiguous and strided arrays."""
    from numba import njit

    from isocull._numba.compat import prefetch_row

    @njit
    def touch(a):
        s = 0.0
        for i in range(a.shape[0]):
            prefetch_row(a, min(i + 4, a.shape[0] - 1))
            s += a[i, 0]
        return s

    a = np.arange(60.0).reshape(10, 6)
    before = a.copy()
    assert touch(a) == a[:, 0].sum() and touch(a[:, ::2]) == a[:, 0].sum() and touch(a.T.copy()[:1]) == 0.0
    assert np.array_equal(a, before)
