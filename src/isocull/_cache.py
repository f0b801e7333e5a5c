"""Numba's on-disk cache, keyed on every source file the compiled code depends on.

Numba invalidates a cached function when *its own* file changes, not when a function it calls
from another file does, so editing e.g. ``_svd.py`` would leave a stale engine loop in the
cache. :func:`enable` gives a dispatcher a cache whose source stamp also carries a digest of a
list of files (the engine's modules; a robot kernel's own module and isocull's), so any edit to
any of them recompiles. A cache directory that cannot be written falls back to compiling in
memory, with one warning per process.
"""

from __future__ import annotations

import hashlib
import warnings
from collections.abc import Iterable
from pathlib import Path

from numba.core.caching import (
    CompileResultCacheImpl,
    FunctionCache,
    InTreeCacheLocator,
    UserProvidedCacheLocator,
    UserWideCacheLocator,
)

__all__ = ["digest", "enable", "package_sources"]

_DIGESTS: dict[object, str] = {}  # py_func → digest of the files its compiled code depends on
_warned = False


def digest(paths: Iterable[str | Path]) -> str:
    """SHA-256 of the files' bytes (in sorted path order)."""
    h = hashlib.sha256()
    for p in sorted(str(x) for x in paths):
        h.update(p.encode())
        try:
            h.update(Path(p).read_bytes())
        except OSError:
            h.update(b"<missing>")
    return h.hexdigest()


def package_sources() -> list[Path]:
    """Every Python file of the isocull package."""
    root = Path(__file__).resolve().parent
    return sorted(root.rglob("*.py"))


def _stamped(base: type) -> type:
    class Stamped(base):  # type: ignore[misc, valid-type]
        def __init__(self, py_func, py_file, *args):
            super().__init__(py_func, py_file, *args)
            self._digest = _DIGESTS.get(py_func, "")

        def get_source_stamp(self):
            return (super().get_source_stamp(), self._digest)

    Stamped.__name__ = f"Stamped{base.__name__}"
    return Stamped


class _Impl(CompileResultCacheImpl):
    _locator_classes = [_stamped(UserProvidedCacheLocator), _stamped(InTreeCacheLocator), _stamped(UserWideCacheLocator)]


class _Cache(FunctionCache):
    _impl_class = _Impl


def enable(dispatcher, sources: Iterable[str | Path]) -> None:
    """Cache ``dispatcher`` on disk, stamped with the digest of ``sources`` (or compile in memory)."""
    global _warned
    _DIGESTS[dispatcher.py_func] = digest(sources)
    try:
        dispatcher._cache = _Cache(dispatcher.py_func)
    except RuntimeError as exc:  # no writable cache directory
        if not _warned:
            warnings.warn(f"isocull: compiled code cannot be cached ({exc}); compiling in memory", RuntimeWarning,
                          stacklevel=3)
            _warned = True
