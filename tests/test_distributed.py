"""The ray backend (isocull.search.ray): the local engine's result, bit for bit, on any shard
layout; recovery from a killed actor, a stalled actor and a stopped driver; the API around it.

Ray starts once for the module (4 logical CPUs, no dashboard) with a pool of four actors that
every run re-targets, so each test pays for its runs, not for starting processes.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import time

import pytest

from isocull.api import cull
from isocull.errors import CheckpointError, IsocullError, StudyError
from isocull.search.culling import CullingSolver
from isocull.result import Status
from isocull.studies import study_path
from isocull.study import Problem, load_study, parse_study

try:
    import ray
except ImportError:  # the optional extra is not installed
    ray = None

needs_ray = pytest.mark.skipif(ray is None, reason="ray is not installed (pip install 'isocull[ray]')")
TESTS = os.path.dirname(os.path.abspath(__file__))


def _synthetic(index: str = "gii", mode: int = 4, block: int = 3, **over) -> dict:
    """The synthetic robot (tests/synthetic.py): mode 4 makes poses outside a disc unreachable."""
    d = {"robot": "synthetic", "matrix": "m3" if index == "gii" else "m2", "index": index,
         "robot_parameters": {"mode": float(mode), "k": 1.0},
         "design": {"axes": {"a": {"min": 0.1, "max": 1.5, "step": 0.05}, "b": {"min": 0.1, "max": 1.5, "step": 0.1},
                             "c": {"min": 0.5, "max": 2.5, "step": 0.1}},
                    "constraints": ["a + b <= 2.5"], "initial": {"a": 0.1, "b": 0.1, "c": 0.5}},
         "workspace": {"axes": {"u": {"min": -0.5, "max": 1.0, "step": 0.25},
                                "v": {"min": -0.5, "max": 1.0, "step": 0.25}}},
         "search": {"block": block}}
    d.update(over)
    return d


STUDIES = {
    "table-4.1-row1": lambda: load_study(study_path("table-4.1-row1")),  # shipped; unreachable poses
    "gii-ties-unreachable": lambda: parse_study(_synthetic(mode=4 + 8)),
    "gii-nonsmooth-unreachable": lambda: parse_study(_synthetic(mode=4 + 1)),
    "minimax-s''-warm-start": lambda: parse_study(_synthetic(
        "inverse-condition", mode=4 + 2, block=5, augmented=True, search={"block": 5, "warm_start": 2})),
}


@pytest.fixture(scope="module")
def pool():
    """A local Ray instance (workers find tests/synthetic.py, and the driver's PYTHONPATH, on PYTHONPATH) and
    four idle actors."""
    from isocull.search.ray import actor_pool

    path = os.pathsep.join(filter(None, [TESTS, os.environ.get("PYTHONPATH")]))  # and the driver's isocull
    ray.init(num_cpus=4, include_dashboard=False, log_to_driver=False, runtime_env={"env_vars": {"PYTHONPATH": path}})
    actors = actor_pool(4, cpus=0.5)
    yield actors
    ray.shutdown()


@pytest.fixture(scope="module")
def problems():
    return {name: Problem.from_study(make()) for name, make in STUDIES.items()}


def _run(problem, pool, **kw):
    from isocull.search.ray import RaySolver

    return RaySolver(problem, pool=pool, **kw).run()


@needs_ray
@pytest.mark.parametrize("name", list(STUDIES))
def test_ray_result_equals_local_for_1_2_4_actors(name, problems, pool):
    """With 1, 2 and 4 actors the result (optimum, value, every count, every loop row) is the local one."""
    problem = problems[name]
    ref = cull(problem)
    assert ref.status == Status.OPTIMAL and len(ref.loops) >= 1
    for K in (1, 2, 4):
        res = cull(problem, backend="ray", workers=K) if K == 1 and name == "table-4.1-row1" else \
            _run(problem, pool, workers=K)
        assert res.to_dict(timings=False) == ref.to_dict(timings=False), (name, K)
    if name != "minimax-s''-warm-start":
        assert ref.unreachable > 0  # the studies include unreachable poses
    if name == "gii-nonsmooth-unreachable":
        assert not all(r.complete for r in ref.loops)  # and truncated workspace searches (§5.5)


@needs_ray
def test_random_problems_equal_local_on_an_uneven_layout(pool):
    """Random engine-test problems (pathologies, ties, chunks, blocks) on 3 uneven shards equal the local run."""
    from test_cull_equals_exhaustive import random_study

    for seed in range(0, 48, 4):
        problem = Problem.from_study(parse_study(random_study(seed)))
        ref = cull(problem)
        assert _run(problem, pool, workers=3).to_dict(timings=False) == ref.to_dict(timings=False), seed


@needs_ray
def test_messages_per_round_are_small_and_do_not_grow_with_N(problems, pool):
    """Per round and actor the driver sends and receives under 1 kB, whatever N (only poses, ŝ, culls, bounds)."""
    from isocull.search.ray import RaySolver

    s = RaySolver(problems["table-4.1-row1"], workers=4, pool=pool)
    s.run()
    for row in s.executor.stats["loops"]:
        assert (row["bytes_sent"] + row["bytes_received"]) / (row["rounds"] * 4) < 1000, row
    assert s.executor.stats["startup_s"] >= 0 and all(a["threads"] >= 1 for a in s.executor.stats["actors"])


@needs_ray
def test_killed_actor_restarts_from_its_shard_checkpoint(problems, pool, tmp_path):
    """Actors killed between loops and in the middle of a sweep call are restarted from their shard
    checkpoints; the run completes with the uninterrupted result."""
    from isocull.search.ray import RaySolver

    problem = problems["gii-nonsmooth-unreachable"]
    ref = cull(problem)
    s = RaySolver(problem, workers=2, pool=pool, checkpoint=tmp_path / "ck")
    sweeps = []

    def kill_between_loops(ev):
        if ev.phase == "workspace" and ev.loop == 1:
            ray.kill(s.executor.actors[1])  # the next call, the sweep of loop 1, finds it dead

    def kill_during_sweep(method, _round):
        if method == "sweep":
            sweeps.append(1)
            if len(sweeps) == 3:
                ray.kill(s.executor.actors[0])  # its sweep call is sent and not yet collected

    s.callback, s.executor.fault_hook = kill_between_loops, kill_during_sweep
    res = s.run()
    assert s.executor.restarts == 2
    assert res.to_dict(timings=False) == ref.to_dict(timings=False)


def _stalling(method: str, loop: int | None = None) -> type:
    """A shard actor class whose ``method`` (sweep or restore: their last argument is the loop) does its work,
    then hangs, at ``loop`` or every time; made here, so Ray ships the class itself to the workers."""
    from isocull.search.shard import Shard

    def stall(self, *args):
        out = getattr(Shard, method)(self, *args)
        if loop is None or args[-1] == loop:
            time.sleep(3600)  # until the driver kills the actor
        return out

    return type("StallingShard", (Shard,), {method: stall})


@needs_ray
def test_stalled_actor_restarts_from_its_shard_checkpoint(problems, pool, tmp_path):
    """An actor whose sweep of loop 2 hangs, after it changed its shard and wrote that shard's file, runs past
    call_timeout: it is killed, started again from the checkpoint of loop 1 and the sweep repeated; the run
    returns the uninterrupted result, evaluation counts and loop rows included."""
    from isocull.search.ray import RaySolver, _start_actors

    problem = problems["gii-nonsmooth-unreachable"]
    ref = cull(problem)
    assert len(ref.loops) >= 3
    actors = [pool[0], _start_actors(1, 0.5, _stalling("sweep", loop=2))[0]]
    stalling = actors[1]
    s = RaySolver(problem, workers=2, pool=actors, checkpoint=tmp_path / "ck", call_timeout=3.0)
    res = s.run()
    assert res.to_dict(timings=False) == ref.to_dict(timings=False)
    assert s.executor.restarts >= 1 and s.executor.stats["stalls"] >= 1 and actors[1] is not stalling  # the pool list, repaired


@needs_ray
@pytest.mark.parametrize("restarted", ["sweep", "restore"])
def test_actor_that_always_stalls_ends_in_a_clear_error(restarted, problems, pool):
    """A shard whose every sweep hangs (restarted="sweep"), or whose restarted actors hang in the restore of
    the restart itself ("restore": a restart's calls are bounded too), ends after max_restarts restarts in an
    IsocullError naming the call, the shard and the timeout, within a bounded time."""
    from isocull.search.ray import RaySolver, _start_actors

    problem = problems["gii-nonsmooth-unreachable"]
    s = RaySolver(problem, workers=2, pool=[pool[0], _start_actors(1, 0.5, _stalling("sweep"))[0]],
                  call_timeout=2.0, max_restarts=1)
    s.executor.shard_class = _stalling(restarted)
    t0 = time.perf_counter()
    step = "sweep" if restarted == "sweep" else r"restart \(setup, restore\)"
    message = (rf"the sweep call of shard 1 \(designs \[\d+, \d+\)\) failed 2 times \(max_restarts = 1 restarts of its "
               rf"actor\); last: the {step} stalled .*call_timeout 2 s")
    with pytest.raises(IsocullError, match=message):
        s.run()
    assert time.perf_counter() - t0 < 120  # two 2 s timeouts and one restart (a process start, a setup)
    assert s.executor.restarts == 1 and s.executor.stats["stalls"] == 2


def test_timeouts_are_validated():
    """call_timeout must be positive (or None: no limit), setup_grace at least 0; checked before Ray starts."""
    from isocull.search.ray import RaySolver

    problem = Problem.from_study(load_study(study_path("table-4.1-row1")))
    for kw in ({"call_timeout": 0}, {"call_timeout": -1.0}, {"setup_grace": -5}, {"call_timeout": float("nan")}):
        with pytest.raises(StudyError, match="seconds"):
            RaySolver(problem, **kw)


@needs_ray
def test_driver_that_stops_resumes_from_the_checkpoints(problems, pool, tmp_path):
    """A driver that dies after loop k (an exception from the callback) is resumed from driver.json and
    the shard files, with the same or another number of workers, and returns the uninterrupted result."""
    problem = problems["gii-nonsmooth-unreachable"]
    ref = cull(problem)
    assert len(ref.loops) >= 3
    ck = tmp_path / "ck"

    def crash(ev):
        if ev.phase == "sweep" and ev.loop == 2:
            raise RuntimeError("driver lost")

    with pytest.raises(RuntimeError, match="driver lost"):
        _run(problem, pool, workers=2, checkpoint=ck, callback=crash)
    assert (ck / "driver.json").exists() and len(list(ck.glob("shard-*.npz"))) == 2
    shutil.copytree(ck, tmp_path / "copy")
    assert _run(problem, pool, workers=2, checkpoint=ck).to_dict(timings=False) == ref.to_dict(timings=False)
    again = _run(problem, pool, workers=3, checkpoint=tmp_path / "copy")  # re-sharded on resume
    assert again.to_dict(timings=False) == ref.to_dict(timings=False)
    done = _run(problem, pool, workers=2, checkpoint=ck)  # a finished checkpoint: the result, no actor work
    assert done.to_dict(timings=False) == ref.to_dict(timings=False)


@needs_ray
def test_callback_stop_returns_stopped_and_resumes(problems, pool, tmp_path):
    """A callback returning True gives status STOPPED mid-loop; a run on the same directory finishes identically."""
    problem = problems["table-4.1-row1"]
    ref = cull(problem)
    ck = tmp_path / "ck"
    first = _run(problem, pool, workers=2, checkpoint=ck, callback=lambda ev: ev.phase == "workspace" and ev.loop == 1)
    assert first.status == Status.STOPPED
    assert _run(problem, pool, workers=4, checkpoint=ck).to_dict(timings=False) == ref.to_dict(timings=False)


@needs_ray
def test_checkpoint_of_another_study_or_a_file_is_refused(problems, pool, tmp_path):
    """A checkpoint directory written for one study cannot seed another; a file is not a directory."""
    from isocull.search.ray import RaySolver

    ck = tmp_path / "ck"
    _run(problems["gii-ties-unreachable"], pool, workers=2, checkpoint=ck)
    with pytest.raises(CheckpointError, match="another study"):
        RaySolver(problems["gii-nonsmooth-unreachable"], pool=pool, checkpoint=ck)
    (tmp_path / "f.npz").write_bytes(b"")
    with pytest.raises(CheckpointError, match="directory"):
        RaySolver(problems["gii-ties-unreachable"], pool=pool, checkpoint=tmp_path / "f.npz")


@needs_ray
def test_bench_ray_reports_times_messages_and_a_model(pool):
    """bench_ray measures 1 and 2 actors against the local engine and fits T(K) = T_s + T_p/K + R(t_0 + t_1 K)."""
    from isocull.bench.ray import bench_ray

    out = bench_ray("table-4.1-row1", workers=(1, 2), repeats=1, pool=pool)
    assert [r["workers"] for r in out["runs"]] == [1, 2]
    for r in out["runs"]:
        assert r["wall_s"] > 0 and r["rounds"] > 0 and 0 < r["bytes_per_loop"] < 50_000 and r["efficiency"] > 0
    m = out["model"]
    assert m["T_p"] > 0 and m["predicted"][1]["speedup"] == pytest.approx(1.0) and set(m["check"]) == {1, 2}


def test_pose_ranges_combine_to_the_whole_workspace_search():
    """Searches of disjoint pose ranges, each from the start, combine (the extremes of (5.4) are minima of
    total orders) to the whole search: the same extremes, poses and counts, whatever the cut points."""
    import numpy as np

    from isocull.engine import Engine
    from isocull.model.rules import WS_START, merge_extremes
    from test_cull_equals_exhaustive import random_study

    rng = np.random.default_rng(0)
    problems = [Problem.from_study(load_study(study_path("table-4.1-row1")))]
    problems += [Problem.from_study(parse_study(random_study(seed))) for seed in range(0, 60, 5)]
    for problem in problems:
        k, M, block = Engine(problem), problem.workspace.size, problem.study.search.block
        for d in {problem.initial, 0, problem.design.size - 1}:
            full = k.ws_range(d, 0, M, block)
            cuts = sorted({0, M, *rng.integers(0, M + 1, size=3).tolist()})
            ext, counts = WS_START, np.zeros(3, dtype=np.int64)
            for a, b in zip(cuts, cuts[1:]):
                part = k.ws_range(d, a, b, block)
                ext = merge_extremes(ext, part[:5], problem.is_gii)
                counts += part[5:8]
            assert ext == tuple(full[:5]) and counts.tolist() == list(full[5:8]), (problem.study.robot, d)


def test_missing_ray_is_a_clear_study_error(monkeypatch):
    """Without the ray extra, backend="ray" says how to install it."""
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray → ImportError
    problem = Problem.from_study(load_study(study_path("table-4.1-row1")))
    with pytest.raises(StudyError, match=r"pip install 'isocull\[ray\]'") as exc:
        cull(problem, backend="ray", workers=2)
    assert exc.value.field == "backend" and exc.value.value == "ray"


def test_backend_arguments_are_validated():
    """Unknown backends, workers < 1 and ray options with the local backend are StudyErrors; local runs as cull."""
    from isocull.search.ray import shard_layout

    problem = Problem.from_study(load_study(study_path("table-4.1-row1")))
    with pytest.raises(StudyError, match="unknown backend"):
        cull(problem, backend="dask")
    with pytest.raises(StudyError, match="≥ 1"):
        cull(problem, backend="ray", workers=0)
    with pytest.raises(StudyError, match="ray backend only"):
        cull(problem, backend="local", address="auto")
    assert cull(problem).to_dict(timings=False) == CullingSolver(problem).run().to_dict(timings=False)
    assert shard_layout(10, 4) == [(0, 2), (2, 5), (5, 7), (7, 10)] and shard_layout(2, 4) == [(0, 1), (1, 2)]


def test_add_backend_options_extends_the_run_subcommand():
    """--backend, --address and --workers land on the run subparser, with choices and a positive K."""
    from isocull.cli.main import _add_backend_options

    p = argparse.ArgumentParser()
    sub = p.add_subparsers(dest="cmd")
    run = sub.add_parser("run")
    run.add_argument("study")
    sub.add_parser("bench")
    _add_backend_options(run)
    a = p.parse_args(["run", "s.toml", "--backend", "ray", "--address", "auto", "--workers", "3"])
    assert (a.backend, a.address, a.workers) == ("ray", "auto", 3)
    assert p.parse_args(["run", "s.toml"]).backend == "local"
    for bad in (["run", "s.toml", "--workers", "0"], ["run", "s.toml", "--backend", "mpi"], ["bench", "--workers", "2"]):
        with pytest.raises(SystemExit):
            p.parse_args(bad)
