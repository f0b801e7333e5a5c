"""The stamped on-disk cache (isocull._numba.cache): an edit to a listed file recompiles, nothing else does."""

import importlib.util
import sys

from numba import njit

from isocull._numba import cache as _cache


def _load(path, dep, name):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    fn = njit(mod.f)
    _cache.enable(fn, [dep])
    assert fn(1.0) == 2.0
    return fn


def _hits_misses(fn):
    return sum(fn.stats.cache_hits.values()), sum(fn.stats.cache_misses.values())


def test_stamped_cache_hits_until_a_dependency_changes(tmp_path):
    mod, dep = tmp_path / "stamped_mod.py", tmp_path / "dep.py"
    mod.write_text("def f(x):\n    return x + 1.0\n")
    dep.write_text("A = 1\n")
    assert _hits_misses(_load(mod, dep, "stamped_mod_a")) == (0, 1)  # compiled and saved
    assert _hits_misses(_load(mod, dep, "stamped_mod_b")) == (1, 0)  # loaded from disk
    dep.write_text("A = 2\n")  # a file the compiled code depends on, not the function's own
    assert _hits_misses(_load(mod, dep, "stamped_mod_c")) == (0, 1)  # recompiled
    assert _hits_misses(_load(mod, dep, "stamped_mod_d")) == (1, 0)


def test_engine_stamp_covers_the_compiled_modules_and_not_the_rest():
    names = {p.name for p in _cache.engine_sources()}
    assert {"tasks.py", "pair.py", "svd.py", "expressions.py", "orientation.py", "rules.py"} <= names
    assert all(p.exists() for p in _cache.robot_sources())
    assert "stewart.py" in {p.name for p in _cache.robot_sources()} and "main.py" not in names


def test_every_cached_engine_function_is_stamped_with_the_engine_sources():
    """The engine's tasks inline code from svd, expressions and orientation: each of its cached
    dispatchers must carry the stamped cache (an edit to any engine file recompiles it), not Numba's
    default one keyed on its own file alone."""
    from numba.core.caching import FunctionCache
    from numba.core.registry import CPUDispatcher

    import isocull.engine.pair as P
    import isocull.engine.tasks as K

    cached = [o for M in (K, P) for o in vars(M).values()
              if isinstance(o, CPUDispatcher) and isinstance(o._cache, FunctionCache)]
    assert {"ws_piece", "sweep_chunk", "alive_chunk", "exhaustive_chunk", "decode"} <= {o.py_func.__name__ for o in cached}
    want = _cache.digest(_cache.engine_sources())
    for o in cached:
        assert isinstance(o._cache, _cache._Cache), o.py_func.__name__
        assert _cache._DIGESTS[o.py_func] == want, o.py_func.__name__


def test_every_problem_has_the_static_inputs_type():
    """The tasks' signatures are known before a study is read (engine.begin_compile): every problem's
    EngineInputs has the type INPUTS_TYPE, planar or spatial, scaled or not, with or without a frame."""
    from numba import typeof

    from isocull.engine.inputs import INPUTS_TYPE, inputs_of
    from isocull.studies import study_path
    from isocull.study import Problem, load_study, parse_study
    from test_stewart import _random_stewart_problem

    studies = [load_study(study_path(s)) for s in ("table-4.1-row1", "fig-5.2", "rr-mass-fine")]
    studies.append(parse_study(_random_stewart_problem(1)))
    for st in studies:
        assert typeof(inputs_of(Problem.from_study(st))) == INPUTS_TYPE, st.name


def test_compile_plan_shares_the_tasks_out():
    """The assignment with the least makespan, counting when each worker starts (a child after its start-up
    and shared helpers, this process after building the problem); the workspace and exhaustive tasks
    (one compiled loop) together; nothing for children when one task is missing or no child may run."""
    import itertools

    import isocull.engine.plan as K

    # the plan's own estimates are re-measured from time to time: these fixed ones keep the cases apart
    C = {"sweep_chunk": 5.4, "ws_piece": 4.1, "exhaustive_chunk": 1.7, "alive_chunk": 1.5, "svd_general": 1.7,
         "decode": 0.5}
    assert set(C) == set(K._COMPILE_S) == set(K._COMPILE_S_SMALL) == set(K._FUNCS)

    def plan(units, children, child_start=K._CHILD_START_S, parent_start=0.0):
        return K._plan(list(units), children, child_start, parent_start, C)

    def makespan(p, child_start, parent_start=0.0):
        return max(s + sum(C[t] for t in g) for s, g in zip([parent_start] + [child_start] * (len(p) - 1), p))

    # a child that starts late gets the workspace task only
    assert plan(K.CULLING_TASKS, 1, 3.0) == [["sweep_chunk", "alive_chunk"], ["ws_piece"]]
    # one that starts early gets the longest task (5.4 + 0.7 s against 4.1 + 1.5 s here): greedy longest-first
    # would give this process the sweep and the child the other two (6.3 s)
    assert plan(K.CULLING_TASKS, 1, 0.7) == [["ws_piece", "alive_chunk"], ["sweep_chunk"]]
    assert makespan(plan(K.CULLING_TASKS, 1, 0.7), 0.7) == 0.7 + C["sweep_chunk"]
    # this process starting later than the child
    assert plan(K.CULLING_TASKS, 1, 0.7, 1.5) == [["sweep_chunk"], ["ws_piece", "alive_chunk"]]
    assert plan(K.ALL_TASKS, 3, 0.7) == [["ws_piece", "exhaustive_chunk"], ["sweep_chunk"], ["alive_chunk"]]
    assert plan(K.CULLING_TASKS, 0) == [["sweep_chunk", "ws_piece", "alive_chunk"]]
    assert plan(["ws_piece"], 4) == [["ws_piece"]] and plan([], 4) == [[]]
    # a 6 × 6 run: the general SVD path and the decoder are units too, and go where they fit
    units = ["sweep_chunk", "ws_piece", "svd_general", "decode"]
    p = plan(units, 1, 1.1, 2.6)
    assert p == [["sweep_chunk"], ["ws_piece", "svd_general", "decode"]]
    # no assignment of the units to the two workers finishes sooner
    best = min(makespan([[u for u, w in zip(units, a) if w == k] for k in (0, 1)], 1.1, 2.6)
               for a in itertools.product((0, 1), repeat=len(units)))
    assert makespan(p, 1.1, 2.6) == best


def test_waiting_for_the_helper_child_ends_when_it_reports_or_fails():
    """This process waits for the child compiling the shared helpers until it says so, or exits."""
    import subprocess
    import threading

    import isocull.engine.plan as K

    for code, reports in (("print('shared', flush=True); import time; time.sleep(30)", True),
                          ("import sys; sys.exit(3)", False)):
        c = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
        state = K._Compiling.__new__(K._Compiling)  # only the watcher, no compilation
        state.shared_ready = threading.Event()
        state.children = [c]
        state.watcher = threading.Thread(target=state._watch, args=(c,), daemon=True)
        state.watcher.start()
        try:
            assert state.shared_ready.wait(20.0)
            if reports:  # reported while still running (it sleeps 30 s)
                assert c.poll() is None
            else:  # the pipe reached its end because the child exited; reaping it may lag the EOF
                assert c.wait(timeout=20.0) == 3
        finally:
            state.abandon()  # a running child is stopped, its pipe closed (also when an assert failed)
        assert c.returncode is not None and c.stdout.closed and state.children == []


def test_the_spatial_startup_study_is_a_small_6x6_problem():
    """bench's 6 × 6 start-up figure (bench.STARTUP_6X6) measures the compile of a 6 × 6 matrix shape, not
    a search: a small problem of the Stewart platform."""
    import tomllib

    from isocull.bench.suite import STARTUP_6X6
    from isocull.study import Problem, parse_study

    pr = Problem.from_study(parse_study(tomllib.loads(STARTUP_6X6)))
    assert (pr.rows, pr.cols) == (6, 6) and pr.design.size * pr.workspace.size < 2e7
