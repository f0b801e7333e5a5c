"""Compiling the engine's tasks: once per machine and matrix shape, in parallel processes where it pays.

Numba compiles one function at a time in a process (a global lock), and the first run of a matrix shape
on a machine compiles three or four tasks one after the other. :func:`precompile` shares out what the
disk cache lacks (:func:`_plan`) between this process and child processes, which compile theirs into
the cache; this process then loads those. The CLI starts the children early (:func:`begin_compile`),
once it has read a study's matrix shape, while the problem is built.

The plan's per-task costs (:data:`_COMPILE_S`) are seconds measured on this project's 2-core machines;
they only order the work (a wrong estimate costs time, never a result). Without Numba's internals
(:mod:`isocull._numba.compat`, plain mode) the cache cannot be read ahead, and this process compiles
every task itself.
"""

from __future__ import annotations

import atexit
import functools
import itertools
import threading

from numba import typeof, types

from isocull._numba import compat
from isocull._numba.compat import kernel_ref_type
from isocull._numba.shape import Shape, sv_signature
from isocull.engine.inputs import INPUTS_TYPE, shape_of
from isocull.engine.pair import decode, scratch
from isocull.engine.svd import sv_2x2, sv_3x3
from isocull.engine.tasks import alive_chunk, exhaustive_chunk, sv_task, sweep_chunk, ws_piece

__all__ = ["ALL_TASKS", "CULLING_TASKS", "begin_compile", "compiled", "precompile", "takes_general_svd",
           "tasks_needed"]

# the tasks, and two helpers compiled like tasks so that the plan can give them to any worker: "svd_general",
# the general SVD path the tasks call through a pointer, and "decode", which a workspace search calls first
_FUNCS = {"ws_piece": ws_piece, "sweep_chunk": sweep_chunk, "alive_chunk": alive_chunk,
          "exhaustive_chunk": exhaustive_chunk, "svd_general": sv_task, "decode": decode}
_COMPILED: dict[tuple[str, object], object] = {}
_F1, _F2 = types.float64[::1], types.float64[:, ::1]
_I8, _F8 = types.int64, types.float64
# each task's signature for a ShapeType and an inputs type (the feasibility task does not read the matrix)
_ARGS = {
    "ws_piece": lambda st, it: (st, kernel_ref_type(st), it, _F1, _F1, _I8, _I8, _F8, _F8, types.boolean),
    "sweep_chunk": lambda st, it: (st, kernel_ref_type(st), _I8, _I8, it, types.float32[::1], types.float32[::1],
                                   types.uint8[::1], _I8, _I8, _F8, _I8, _I8),
    "alive_chunk": lambda st, it: (_I8, _I8, it, types.uint8[::1], _I8),
    "exhaustive_chunk": lambda st, it: (st, kernel_ref_type(st), _I8, _I8, _I8, it, _F1),
    "svd_general": lambda st, it: sv_signature(st).args,
    "decode": lambda st, it: (_I8, it, _F1, _F1, _F1),
}
_SHAPE_FREE = frozenset({"alive_chunk", "decode"})
_HELPERS = frozenset({"svd_general", "decode"})
def takes_general_svd(shape: Shape) -> bool:
    """Whether a task of this shape can call the general SVD path (:func:`isocull.engine.svd.extreme_sv_of`:
    not 2 × 2, which has its closed form everywhere, nor a single row or column)."""
    return not ((shape.m == 2 and shape.n == 2) or shape.m == 1 or shape.n == 1)


def _key(name: str, shape: Shape, ct) -> tuple:
    return (name, None if name in _SHAPE_FREE else shape, ct)


def compiled(name: str, inputs):
    """The compiled task ``name`` for the inputs' matrix shape and types (loaded from the disk cache when it can be).

    A callable taking the task's arguments after the shape. The cache is stamped with the engine's source
    files (:func:`isocull._numba.cache.engine_sources`), so an edit to any module the tasks compile in (``svd``,
    ``expressions``, …) recompiles them.
    """
    sh = shape_of(inputs)
    ct = typeof(inputs)
    key = _key(name, sh, ct)
    fn = _COMPILED.get(key)
    if fn is None:
        # the overload's own entry point, not the dispatcher: no typing of the arguments per call, and a
        # robot kernel passed in converts to the function-pointer type (a dispatcher would compile anew)
        with compat.compiling():
            entry = _FUNCS[name].compile(_ARGS[name](typeof(sh), ct))
        fn = entry if name in _SHAPE_FREE else functools.partial(entry, sh)
        _COMPILED[key] = fn
    return fn


def _cached(name: str, sig) -> bool:
    """True if task ``name`` for ``sig`` can be loaded from the disk cache (or is already compiled)."""
    return compat.load_cached(_FUNCS[name], sig)


#: The tasks a culling run uses, and with the exhaustive search (Table 5.7) every task.
CULLING_TASKS = ("alive_chunk", "sweep_chunk", "ws_piece")
ALL_TASKS = (*CULLING_TASKS, "exhaustive_chunk")


def tasks_needed(constrained: bool, exhaustive: bool = False) -> tuple[str, ...]:
    """The tasks a run uses: culling's, the feasibility task only for a design space with constraints
    (without them every design is feasible and none is decoded to find out: 1.5 s less to compile on a
    new machine), and with ``exhaustive`` the exhaustive search's."""
    t = CULLING_TASKS if constrained else tuple(n for n in CULLING_TASKS if n != "alive_chunk")
    return (*t, "exhaustive_chunk") if exhaustive else t
# seconds each task's first compilation takes here after the shared helpers (2 cores, 2026-12-18, the tasks
# compiled per shape and scaling kind; measured one after the other in one process, /tmp/s/ct.py), for
# sharing them out: shapes with the certificates (≥ 4 × 4; 6 × 6 measured) and those with closed forms
# (2 × 2 measured; the general SVD path 3 × 3's fallback). The exhaustive task is the workspace search's
# loop (_ws_scan) and a few lines, so the two go to one worker.
_COMPILE_S = {"sweep_chunk": 4.7, "ws_piece": 3.1, "exhaustive_chunk": 1.0, "alive_chunk": 1.5, "svd_general": 1.7,
              "decode": 0.5}
_COMPILE_S_SMALL = {"sweep_chunk": 3.1, "ws_piece": 1.9, "exhaustive_chunk": 0.9, "alive_chunk": 1.5,
                    "svd_general": 1.5, "decode": 0.5}
_TOGETHER = (("ws_piece", "exhaustive_chunk"),)
_CHILD_START_S = 1.0  # a child's interpreter start-up (imports), before its shared helpers
_SHARED_S = {"sv_2x2": 0.1, "sv_3x3": 0.5, "_scratch": 0.4}
#: What this process does between :func:`begin_compile` and its own compiling (building the problem: the
#: robot kernel and the program interpreter; the Stewart platform and a planar arm both ≈ 1.8 s).
_PARENT_START_S = 1.8


def _big(shape: Shape) -> bool:
    """Whether the shape's tasks hold the certificates (the compile-time estimates above differ)."""
    return shape.m >= 4 and shape.n >= 4




def _shared(shape: Shape, ct) -> list[tuple[str, tuple]]:
    """The compiled helpers that the shape's tasks link (all but alive_chunk): the closed form its
    :func:`isocull.engine.svd.extreme_sv_of` keeps, and the scratch arrays. One child compiles them first, into
    the disk cache, and says so; this process waits for that before its own tasks that need them instead
    of compiling them a second time. (The general SVD path is not linked but called through pointers,
    :func:`svd_at`: it is a unit of the plan like a task, ``svd_general``, needed only to run.)"""
    m, n = shape.m, shape.n
    svd = {(2, 2): [("sv_2x2", (_F8,) * 4)], (3, 3): [("sv_3x3", (_F8,) * 9)]}.get((m, n), [])
    return [*svd, ("_scratch", (ct,))]


_NEEDS_SHARED = frozenset({"sweep_chunk", "ws_piece", "exhaustive_chunk"})
_CHILD_CODE = ("import pickle, sys\n"
               "from isocull.engine import plan\n"
               "shared, tasks = pickle.loads(bytes.fromhex(sys.argv[1]))\n"
               "for name, sig in shared:\n"
               "    plan._SHARED_FUNCS[name].compile(sig)\n"
               "print('shared', flush=True)\n"
               "for name, sig in tasks:\n"
               "    plan._FUNCS[name].compile(sig)\n")


_SHARED_FUNCS = {"sv_2x2": sv_2x2, "sv_3x3": sv_3x3, "_scratch": scratch}


def _plan(missing: list[str], max_children: int, child_start: float = _CHILD_START_S,
          parent_start: float = 0.0, costs: dict[str, float] = _COMPILE_S) -> list[list[str]]:
    """Tasks per worker: [this process's, child 1's, …], the assignment that finishes first.

    A child starts ``child_start`` seconds in (its start-up and the shared helpers), this process
    ``parent_start`` (what it does before its own compiling); tasks that share
    a compiled loop (:data:`_TOGETHER`) go to one worker. With a handful of units (a run has two to six)
    every assignment is tried and the first with the least makespan kept (greedy longest-first to the
    least-loaded worker misses it: 6.3 s against 6.1 s for culling's three tasks with a child starting
    0.7 s in); with more, greedy. Children without a task are left out.
    """
    units = [[n] for n in missing]
    for group in _TOGETHER:
        together = [u for u in units if u[0] in group]
        if len(together) > 1:
            units = [u for u in units if u[0] not in group] + [[n for n in group if [n] in together]]
    units.sort(key=lambda u: -sum(costs[t] for t in u))
    nchild = max(0, min(len(units) - 1, max_children))
    starts = [parent_start] + [child_start] * nchild
    cost = [sum(costs[t] for t in u) for u in units]

    def makespan(assign):
        loads = list(starts)
        for c, w in zip(cost, assign):
            loads[w] += c
        return max(loads)

    if len(starts) ** len(units) <= 4096:  # a handful of units: the best assignment (the first of equals)
        assign = min(itertools.product(range(len(starts)), repeat=len(units)), key=makespan)
    else:  # longest first to the least-loaded worker
        loads = list(starts)
        assign = []
        for c in cost:
            w = min(range(len(loads)), key=lambda i: loads[i])
            assign.append(w)
            loads[w] += c
    plan: list[list[str]] = [[] for _ in starts]
    for u, w in zip(units, assign):
        plan[w].extend(u)
    return [plan[0]] + [g for g in plan[1:] if g]


class _Compiling:
    """Child processes compiling tasks into the disk cache (:func:`begin_compile`), and this process's share."""

    def __init__(self, names: tuple[str, ...], shape: Shape, ct, early: bool = False) -> None:
        import os
        import pickle
        import subprocess
        import sys

        self.shape = shape
        self.ct = ct
        self.children: list = []
        self.watcher: threading.Thread | None = None
        self.shared_ready = threading.Event()  # set when the helper child has cached _SHARED, or is gone
        # the helpers compiled like tasks: the general SVD path (called through pointers) where the tasks may
        # call it, and the decoder where a workspace search runs
        units = list(names)
        if takes_general_svd(shape) and _NEEDS_SHARED.intersection(names):
            units.append("svd_general")
        if "ws_piece" in names:
            units.append("decode")
        sigs = {n: _ARGS[n](typeof(shape), ct) for n in units}
        missing = [n for n in units if _key(n, shape, ct) not in _COMPILED and not _cached(n, sigs[n])]
        try:
            cap = int(os.environ.get("ISOCULL_COMPILE_PROCESSES", "8")) if compat.parallel_compile() else 0
        except ValueError:
            cap = 0
        shared = _shared(shape, ct)
        child_start = _CHILD_START_S + sum(_SHARED_S[n] for n, _ in shared)
        big = _big(shape)
        plan = _plan(missing, max(0, min((os.cpu_count() or 1) - 1, cap)), child_start,
                     _PARENT_START_S if early else 0.0,
                     _COMPILE_S if big else _COMPILE_S_SMALL)
        # this process: tasks without the shared helpers first (while the helper child compiles them)
        self.mine = sorted(plan[0], key=lambda n: n in _NEEDS_SHARED)
        helper = None
        for g in plan[1:]:
            first = helper is None and any(n in _NEEDS_SHARED for n in self.mine)
            arg = pickle.dumps((shared if first else [], [(n, sigs[n]) for n in g])).hex()
            try:
                c = subprocess.Popen([sys.executable, "-c", _CHILD_CODE, arg], stdin=subprocess.DEVNULL,
                                     stdout=subprocess.PIPE if first else subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL, text=True)
            except OSError:
                break
            self.children.append(c)
            if first:
                helper = c
                self.watcher = threading.Thread(target=self._watch, args=(c,), daemon=True)
                self.watcher.start()
        if helper is None:
            self.shared_ready.set()

    def _watch(self, c) -> None:
        try:
            for line in c.stdout:
                if line.strip() == "shared":
                    break
        finally:
            self.shared_ready.set()  # also when the child failed: this process compiles them itself

    def finish(self, names: tuple[str, ...], inputs) -> None:
        """Compile this process's share, wait for the children, then load every task of ``names``."""
        try:
            for n in self.mine:
                if n in names or n in _HELPERS:
                    if n in _NEEDS_SHARED:
                        self.shared_ready.wait(120.0)
                    compiled(n, inputs)
        finally:
            self.close()
        for n in names:
            compiled(n, inputs)

    def close(self) -> None:
        for c in self.children:
            c.wait()
        if self.watcher is not None:
            self.watcher.join()  # the pipe is at its end: the child is gone
        for c in self.children:
            if c.stdout is not None:
                c.stdout.close()
        self.children = []
        self.watcher = None

    def abandon(self) -> None:
        """Stop children still running (this process exits without having used them: e.g. a study error)."""
        for c in self.children:
            if c.poll() is None:
                c.terminate()
        self.close()


_STARTED: _Compiling | None = None


@atexit.register
def _abandon_started() -> None:
    if _STARTED is not None:
        _STARTED.abandon()


def begin_compile(names: tuple[str, ...], shape: tuple[int, int] | tuple[int, int, bool]) -> None:
    """Start compiling the tasks ``names`` for an m × n design matrix that the disk cache lacks, in child
    processes, before the problem is built (the CLI calls this once it has read the study and its robot's
    matrix shape; a third entry True: a general task matrix, :class:`~isocull._numba.pipeline.Shape`):
    :func:`precompile` then does this process's share and waits (and compiles for itself if the problem's
    shape turns out to be another)."""
    global _STARTED
    if _STARTED is None:
        general = bool(shape[2]) if len(shape) > 2 else False
        _STARTED = _Compiling(names, Shape(int(shape[0]), int(shape[1]), general), INPUTS_TYPE, early=True)


def precompile(names: tuple[str, ...], inputs) -> None:
    """Compile the tasks ``names`` for the inputs, those missing from the disk cache in parallel processes.

    Numba compiles one function at a time in a process (a global lock), and the first run on a
    machine compiles three or four tasks one after the other (≈ 35–45 s). When two or more are
    missing from the cache and there is more than one CPU, they are shared out (:func:`_plan`)
    between this process and child processes (``python -c``, same
    interpreter and environment, so the same stamped cache entries: :mod:`isocull._numba.cache`),
    which compile theirs into the cache; this process then loads those from it. The first child
    compiles the small helpers that all but one task link (:func:`_shared`) before its tasks, and this
    process waits for them rather than compiling them again; the general SVD path (:func:`_sv_task`,
    called through a pointer) and the decoder are units of the plan like the tasks. A child that fails, for any reason, costs only its
    time: the task is compiled here as before. ``ISOCULL_COMPILE_PROCESSES`` caps the children
    (0: none). Started early by :func:`begin_compile`, for the same tasks and inputs type, the
    children are those already running.
    """
    global _STARTED
    ct = typeof(inputs)
    shape = shape_of(inputs)
    started, _STARTED = _STARTED, None
    if started is not None and (started.ct != ct or started.shape != shape):
        started.close()  # compiled for another shape or inputs type: of no use here
        started = None
    (started or _Compiling(names, shape, ct)).finish(names, inputs)


