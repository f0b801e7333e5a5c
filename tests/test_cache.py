"""The stamped on-disk cache (isocull._cache): an edit to a listed file recompiles, nothing else does."""

import importlib.util
import sys

from numba import njit

from isocull import _cache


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
    assert {"kernels.py", "_svd.py", "expressions.py", "orientation.py"} <= names
    assert all(p.exists() for p in _cache.robot_sources())
    assert "stewart.py" in {p.name for p in _cache.robot_sources()} and "cli.py" not in names


def test_every_cached_engine_function_is_stamped_with_the_engine_sources():
    """The engine's tasks inline code from _svd, expressions and orientation: each of its cached
    dispatchers must carry the stamped cache (an edit to any engine file recompiles it), not Numba's
    default one keyed on kernels.py alone."""
    from numba.core.caching import FunctionCache
    from numba.core.registry import CPUDispatcher

    import isocull.kernels as K

    cached = [o for o in vars(K).values() if isinstance(o, CPUDispatcher) and isinstance(o._cache, FunctionCache)]
    assert {"_ws_piece", "_sweep_chunk", "_alive_chunk", "_exhaustive_chunk"} <= {o.py_func.__name__ for o in cached}
    want = _cache.digest(_cache.engine_sources())
    for o in cached:
        assert isinstance(o._cache, _cache._Cache), o.py_func.__name__
        assert _cache._DIGESTS[o.py_func] == want, o.py_func.__name__
