"""The compiled evaluation: (design, pose) pairs → extreme singular values, and the loops over them.

Layout (each module one concern):

* :mod:`~isocull.engine.inputs` — :class:`EngineInputs`, the one boundary: a problem as the tasks read it;
* :mod:`~isocull.engine.pair` — the per-pair math (decode, normalize, index values, certificates);
* :mod:`~isocull.engine.svd`, :mod:`~isocull.engine.svd_lanes` — extreme singular values (one matrix;
  batches in SIMD lanes);
* :mod:`~isocull.engine.tasks` — the compiled loops (workspace search, design sweep, exhaustive);
* :mod:`~isocull.engine.plan` — compiling them once per machine and shape, in parallel processes;
* :mod:`~isocull.engine.threads` — running them on threads;
* :mod:`~isocull.engine.driver` — :class:`Engine`, the loops bound to a problem;
* :mod:`~isocull.engine.evaluate` — :func:`evaluate_poses`, one design at chosen poses (reports, figures);
* :mod:`~isocull.engine.indices` — the local indices (κ, Yoshikawa, …) on numpy arrays, for comparison.

Numba's internals are used only through :mod:`isocull._numba.compat` (``ISOCULL_PLAIN_NUMBA=1``: public API).
"""

from isocull.engine.driver import Engine
from isocull.engine.evaluate import PoseValues, evaluate_poses
from isocull.engine.inputs import EngineInputs, Flags, inputs_of, shape_of
from isocull.engine.plan import ALL_TASKS, CULLING_TASKS, begin_compile, precompile, tasks_needed

__all__ = ["ALL_TASKS", "CULLING_TASKS", "Engine", "EngineInputs", "Flags", "PoseValues", "begin_compile", "evaluate_poses",
           "inputs_of", "precompile", "shape_of", "tasks_needed"]
