"""The search layer: the culling solver of §5.2, its executors, and exhaustive search.

The solver (:class:`isocull.search.culling.CullingSolver`) runs the loop; an executor
(:class:`isocull.search.executor.Executor`) holds the designs' culling state and runs the kernels.
:func:`executor_for` is the one place that maps a backend's name to its executor.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from isocull.errors import StudyError

if TYPE_CHECKING:
    from isocull.search.executor import Executor
    from isocull.study import Problem

__all__ = ["BACKENDS", "executor_for"]

#: The backends :func:`executor_for` knows: ``local`` (this process) and ``ray`` (shards on Ray actors).
BACKENDS = ("local", "ray")


def executor_for(backend: str, problem: "Problem", *, checkpoint: str | Path | None = None,
                 checkpoint_interval: float = 30.0, **options: Any) -> "Executor":
    """The executor of ``backend`` for ``problem``, for ``CullingSolver(problem, executor)``.

    Args:
        backend: ``"local"``: :class:`~isocull.search.local.LocalExecutor`, the arrays in this process and a
            checkpoint file written every ``checkpoint_interval`` seconds; ``"ray"``:
            :class:`~isocull.search.ray.RayExecutor`, the arrays in shards on Ray actors and a checkpoint
            directory committed once per loop.
        problem: from :meth:`Problem.from_study`.
        checkpoint: local: a file; ray: a directory. An existing one is resumed from.
        checkpoint_interval: seconds between local checkpoints (the ray executor commits every loop).
        **options: the ray executor's own (``workers``, ``address``, ``threads``, ``pool``,
            ``call_timeout``, ...), passed as given. The local executor has none: there each must be None.

    Raises:
        StudyError: an unknown backend, an option the backend does not take, or ray not installed.
    """
    if backend == "local":
        from isocull.search.local import LocalExecutor

        for name, value in sorted(options.items()):
            if value is not None:
                raise StudyError(name, value, "applies to the ray backend only (--backend ray)")
        return LocalExecutor(problem, checkpoint=checkpoint, checkpoint_interval=checkpoint_interval)
    if backend == "ray":
        from isocull.search.ray import RayExecutor

        return RayExecutor(problem, checkpoint=checkpoint, **options)
    raise StudyError("backend", backend, "unknown backend; known: " + ", ".join(BACKENDS))
