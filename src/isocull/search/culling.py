"""The culling algorithm (thesis §5.2) and exhaustive search over the same grids.

GII culling, (5.1)–(5.10) with the (5.11) improvement, and minimax culling,
(5.13)–(5.22), share one loop:

1. search the whole workspace of the candidate p_i (5.4)/(5.16) — stopping early once it
   is proven no better than the incumbent (§5.5) — and update the incumbent (5.5)/(5.17);
2. sweep every live design at x̲_i (and x̃_i for the GII), pushing down its bound, culling
   it as soon as the bound falls below ŝ (5.7)/(5.19) — the second pose is evaluated only
   if the first did not cull it — and pick the design with the best bound as p_{i+1}
   (5.8)/(5.20);
3. stop when no live design other than the incumbent is left (5.10)/(5.22).

Ties: a design whose bound equals ŝ survives only if its index is smaller than the
incumbent's, so the result is the smallest-index optimum, exactly what
:func:`exhaustive` returns. The initial ŝ is −∞ (the first candidate always becomes the
incumbent), which subsumes (5.1), (5.13) and (5.31).

The solver state (flat bound arrays over design indices plus a few scalars) is written
to a checkpoint at intervals; a run given the same file resumes where it stopped and
returns the same result as an uninterrupted run.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from isocull.errors import CheckpointError
from isocull.engine import Engine, tasks_needed
from isocull.model.rules import IndexKind, design_value
from isocull.result import LoopRow, Result, Status
from isocull.study import Problem

__all__ = ["Callback", "CullingSolver", "Progress", "index_label"]


@dataclass(frozen=True)
class Progress:
    """What a callback receives: ``phase`` is init, workspace, sweep or done."""

    phase: str
    loop: int
    done: int
    total: int
    incumbent_value: float
    alive: int


Callback = Callable[[Progress], bool | None]


def index_label(problem: Problem) -> str:
    """The index's name in a Result: the study's, with '' for s'' (5.29)."""
    return IndexKind(problem.index_kind).label + ("''" if problem.study.augmented else "")


def compile_time(engine: Engine) -> float:
    """Compile (or load) the culling tasks (:func:`isocull.engine.plan.precompile`: those not cached yet in
    parallel processes) and trigger each with a tiny call; return the seconds it took (≈ 0 if cached)."""
    t0 = time.perf_counter()
    constrained = bool(engine.problem.design.constraints)  # without constraints the feasibility task never runs
    engine.precompile(tasks_needed(constrained))
    alive = np.zeros(1, dtype=np.uint8)
    if constrained:
        engine.init_alive(0, 1, alive)
    engine.ws_search(0, math.inf, -1, True, 1)  # stops after one pose: nothing beats ŝ = inf
    ub = np.full(1, np.inf, dtype=np.float32)
    lb = np.zeros(1, dtype=np.float32)
    alive[0] = 1
    engine.design_sweep(0, 1, ub, lb, alive, 0, -1, -math.inf, -1)
    return time.perf_counter() - t0


def _warm_start(p: Problem) -> tuple[int, int]:
    """(first candidate, evaluations spent): §5.5's good first guess from a coarse optimization.

    The design grid (and with ``warm_start_workspace`` > 1 the workspace) is coarsened by the
    strides and solved; with a coarse workspace, the fine design grid around that optimum
    (± one coarse step on every axis) is then solved on the same coarse workspace, which puts
    the first candidate on the fine grid near the optimum. Every evaluation is counted.
    """
    k, kw = p.study.search.warm_start, p.study.search.warm_start_workspace
    coarse = CullingSolver(Problem.from_study(p.study.coarse(k, kw))).run()
    evals = int(coarse.evaluations)
    if coarse.design_index < 0:
        return -1, evals
    best = coarse.optimum
    if kw > 1:
        local = CullingSolver(Problem.from_study(p.study.coarse(1, kw, around=best, radius=k))).run()
        evals += int(local.evaluations)
        if local.design_index >= 0 and local.value >= coarse.value:
            best = local.optimum
    return p.design.index_of(best), evals


@dataclass
class Incumbent:
    """The best design so far, p̂ with ŝ (5.5)/(5.17), and where its extremes lie."""

    index: int = -1
    value: float = -math.inf  # ŝ; −∞ before the first candidate (subsumes 5.1, 5.13, 5.31)
    sigma_min: float = math.nan
    sigma_max: float = math.nan
    x_min: int = -1  # x̲ of (5.4)
    x_max: int = -1  # x̃ of (5.4), GII only


@dataclass
class PendingLoop:
    """A candidate's workspace search (5.4)/(5.16), waiting for the design sweep of its loop."""

    loop: int
    candidate: int
    candidate_value: float
    complete: bool
    present: int
    removed: int
    workspace_evaluations: int


@dataclass
class SweepProgress:
    """The design sweep (5.6)–(5.8) in progress: position, culls, and the best bound seen (5.8)."""

    pos: int = 0
    culled: int = 0
    evaluations: int = 0
    best: float = -math.inf
    best_index: int = -1


@dataclass
class SolverState:
    """Everything but the per-design arrays; checkpointed as JSON (``VERSION`` guards the format)."""

    VERSION: ClassVar[int] = 2

    phase: str = "init"  # init → workspace ⇄ sweep → done
    init_pos: int = 0  # designs checked against the constraints so far
    feasible: int = 0
    first_feasible: int = -1
    loop: int = 0
    candidate: int = -1  # p_i
    incumbent: Incumbent = field(default_factory=Incumbent)
    x_a: int = -1  # the sweep's poses: x̲_i and (GII) x̃_i
    x_b: int = -1
    pending: PendingLoop | None = None
    sweep: SweepProgress | None = None
    loops: list[dict[str, Any]] = field(default_factory=list)
    unreachable: int = 0
    nonfinite: int = 0
    design_evaluations: int = 0
    workspace_evaluations: int = 0
    warm_start_evaluations: int = 0
    wall_s: float = 0.0

    def to_json(self) -> dict[str, Any]:
        return {"version": self.VERSION, **asdict(self)}

    @classmethod
    def from_json(cls, d: dict[str, Any], where: str) -> "SolverState":
        if d.get("version") != cls.VERSION:
            raise CheckpointError(f"checkpoint {where}: written by another isocull version (state format "
                                  f"{d.get('version', 1)}, this one {cls.VERSION}); remove it and run again")
        d = dict(d)
        d.pop("version")
        inc = Incumbent(**d.pop("incumbent"))
        pending = d.pop("pending")
        sweep = d.pop("sweep")
        return cls(**d, incumbent=inc, pending=PendingLoop(**pending) if pending else None,
                   sweep=SweepProgress(**sweep) if sweep else None)


class _Stopped(Exception):
    """The callback asked to stop (raised inside a phase, caught by :meth:`CullingSolver.run`)."""


class CullingSolver:
    """Stepwise culling solver with checkpoint/resume.

    One method per step of §5.2: :meth:`_initial_candidate` (feasibility and p₀, 5.3),
    :meth:`_workspace_search` ((5.4)/(5.16) and the incumbent update (5.5)/(5.17)) and
    :meth:`_design_sweep` ((5.6)–(5.8)/(5.18)–(5.20), the stop test (5.10)/(5.22)). The state
    is a :class:`SolverState` plus three arrays over design indices (σ_min upper bounds,
    σ_max lower bounds, alive flags). The state transitions (:meth:`_choose_first`,
    :meth:`_searched`, :meth:`_swept`, :meth:`_close_loop`) are apart from the kernel calls, so
    :class:`isocull.search.ray.RaySolver` runs the same ones over sharded arrays.

    Args:
        problem: from :meth:`Problem.from_study`.
        checkpoint: file to write the state to (and resume from, if it exists).
        checkpoint_interval: seconds between checkpoint writes (also written at the end).
        callback: called with a :class:`Progress` after every chunk; returning True
            stops the run (status STOPPED, state checkpointed).
    """

    def __init__(
        self,
        problem: Problem,
        *,
        checkpoint: str | Path | None = None,
        checkpoint_interval: float = 30.0,
        callback: Callback | None = None,
    ):
        self.p = problem
        self.engine = Engine(problem)
        self.checkpoint = Path(checkpoint) if checkpoint is not None else None
        self.interval = checkpoint_interval
        self.callback = callback
        N = problem.design.size
        self.N = N
        self.ub = np.full(N, np.inf, dtype=np.float32)
        self.lb = np.zeros(N if problem.is_gii else 1, dtype=np.float32)
        self.alive = np.zeros(N, dtype=np.uint8)
        self.st = SolverState()
        self._last_save = time.monotonic()
        if self.checkpoint is not None and self.checkpoint.exists():
            self._load()

    # -- checkpointing ---------------------------------------------------------
    @property
    def state_bytes_per_design(self) -> float:
        return (self.ub.nbytes + self.lb.nbytes + self.alive.nbytes) / self.N

    def _save(self) -> None:
        if self.checkpoint is None:
            return
        tmp = self.checkpoint.with_name(self.checkpoint.name + ".tmp.npz")
        meta = json.dumps({"fingerprint": self.p.study.fingerprint(), "N": self.N, "state": self.st.to_json()})
        np.savez(tmp, ub=self.ub, lb=self.lb, alive=self.alive, meta=np.array(meta))
        os.replace(tmp, self.checkpoint)
        self._last_save = time.monotonic()

    def _load(self) -> None:
        assert self.checkpoint is not None
        try:
            with np.load(self.checkpoint, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                ub, lb, alive = z["ub"], z["lb"], z["alive"]
        except Exception as exc:  # noqa: BLE001 - any unreadable file is the same user error
            raise CheckpointError(f"checkpoint {self.checkpoint}: cannot be read ({exc})") from None
        if meta.get("fingerprint") != self.p.study.fingerprint() or meta.get("N") != self.N:
            raise CheckpointError(
                f"checkpoint {self.checkpoint} belongs to another study (fingerprint "
                f"{meta.get('fingerprint')}, this study {self.p.study.fingerprint()}); remove it or pick another file"
            )
        if ub.shape != self.ub.shape or lb.shape != self.lb.shape or alive.shape != self.alive.shape:
            raise CheckpointError(f"checkpoint {self.checkpoint}: state arrays have the wrong shape")
        try:
            self.st = SolverState.from_json(meta["state"], str(self.checkpoint))
        except (KeyError, TypeError) as exc:
            raise CheckpointError(f"checkpoint {self.checkpoint}: the state cannot be read ({exc})") from None
        self.ub[:], self.lb[:], self.alive[:] = ub, lb, alive

    def _maybe_save(self, force: bool = False) -> None:
        if self.checkpoint is not None and (force or time.monotonic() - self._last_save >= self.interval):
            self._save()

    def _progress(self, phase: str, done: int, total: int) -> None:
        """Checkpoint if due and report; raise :class:`_Stopped` if the callback asks to stop."""
        self._maybe_save()
        if self.callback is not None:
            st = self.st
            if self.callback(Progress(phase, st.loop, done, total, st.incumbent.value, st.feasible)):
                raise _Stopped

    # -- the algorithm ------------------------------------------------------------
    def run(self) -> Result:
        """Run (or resume) to the end, or until the callback asks to stop."""
        compile_s = self._compile()
        t0 = time.perf_counter() - self.st.wall_s
        steps = {"init": self._initial_candidate, "workspace": self._workspace_search, "sweep": self._design_sweep}
        try:
            while self.st.phase != "done":
                steps[self.st.phase]()
        except _Stopped:
            self.st.wall_s = time.perf_counter() - t0
            self._save()
            return self._result(Status.STOPPED, "stopped by the callback; run again with the checkpoint to resume", compile_s)
        self.st.wall_s = time.perf_counter() - t0
        self._maybe_save(force=True)
        if self.callback is not None:
            self.callback(Progress("done", self.st.loop, self.N, self.N, self.st.incumbent.value, self.st.feasible))
        if self.st.feasible == 0:
            return self._result(Status.INFEASIBLE, "no design satisfies the constraints", compile_s)
        msg = "certified optimum of the discrete design space"
        if self.st.incumbent.value <= 0:
            msg += "; every design is singular or unreachable somewhere in the workspace (value 0 or below)"
        return self._result(Status.OPTIMAL, msg, compile_s)

    def _compile(self) -> float:
        """Seconds spent compiling the engine loops (about 0 when they load from the disk cache)."""
        return compile_time(self.engine)

    def _initial_candidate(self) -> None:
        """Mark the designs meeting the constraints alive, then choose p₀ (:meth:`_choose_first`)."""
        p, st, k = self.p, self.st, self.engine
        chunk = p.study.search.chunk
        while st.init_pos < self.N:
            end = min(self.N, st.init_pos + chunk)
            if p.design.constraints:
                cnt, first = k.init_alive(st.init_pos, end, self.alive)
            else:  # no constraint: every design is feasible, nothing to decode
                self.alive[st.init_pos:end] = 1
                cnt, first = end - st.init_pos, st.init_pos
            st.feasible += int(cnt)
            if st.first_feasible < 0 and first >= 0:
                st.first_feasible = int(first)
            st.init_pos = end
            self._progress("init", end, self.N)
        self._choose_first(lambda d: bool(self.alive[d]))

    def _choose_first(self, is_alive: Callable[[int], bool]) -> None:
        """p₀ (5.3), once the feasible designs are known (``is_alive(d)``; none: done).

        p₀ is the study's first candidate (default: the middle of every axis), or the first
        feasible design if that one is not, or §5.5's good first guess (``warm_start``).
        """
        p, st = self.p, self.st
        if st.feasible == 0:
            st.phase = "done"
            return
        init = p.initial if is_alive(p.initial) else st.first_feasible
        if p.study.search.warm_start > 1:
            guess, st.warm_start_evaluations = _warm_start(p)
            if guess >= 0 and is_alive(guess):
                init = guess
        st.candidate = int(init)
        st.phase = "workspace"

    def _workspace_search(self) -> None:
        """(5.4)/(5.16): the candidate's extremes over the whole workspace, then (5.5)/(5.17).

        The search stops once the candidate is proven no better than ŝ (§5.5, ``truncate``).
        """
        p, st = self.p, self.st
        inc = st.incumbent
        ws = self.engine.ws_search(st.candidate, inc.value, inc.index, p.study.search.truncate, p.study.search.block)
        for d in self._searched(*ws):
            self.alive[d] = 0
        self._progress("workspace", st.loop, st.loop)

    def _searched(self, lo: float, ilo: int, hi: float, ihi: int, ev: int, nu: int, nn: int, complete: bool) -> list[int]:
        """(5.5)/(5.17) from the candidate's search; returns the designs it removes from P_i.

        A complete search that beats ŝ (or ties it with a smaller index) makes the candidate
        the incumbent and removes the old one; otherwise the beaten candidate is removed.
        """
        p, st = self.p, self.st
        inc, cand = st.incumbent, st.candidate
        st.workspace_evaluations += int(ev)
        st.unreachable += int(nu)
        st.nonfinite += int(nn)
        value = float(design_value.py_func(p.index_kind, lo, hi))
        present = st.feasible - sum(r["culled"] for r in st.loops)
        removed = []
        if complete and (value > inc.value or (value == inc.value and cand < inc.index) or inc.index < 0):
            if inc.index >= 0:
                removed.append(inc.index)
            st.incumbent = Incumbent(cand, value, lo, hi, int(ilo), int(ihi))
        else:
            removed.append(cand)
        st.pending = PendingLoop(st.loop, cand, value, bool(complete), present, len(removed), int(ev))
        st.x_a = int(ilo)
        st.x_b = int(ihi) if p.is_gii else -1
        st.sweep = SweepProgress()
        st.phase = "sweep"
        return removed

    def _design_sweep(self) -> None:
        """(5.6)–(5.8)/(5.18)–(5.20): every live design at x̲_i (and x̃_i), then (5.10)/(5.22).

        Each design's bound is pushed down and the design culled once it falls below ŝ; the
        live design with the best bound is the next candidate p_{i+1}; none left: done.
        """
        p, st, k = self.p, self.st, self.engine
        sw, chunk = st.sweep, p.study.search.chunk
        while sw.pos < self.N:
            end = min(self.N, sw.pos + chunk)
            _present, *part = k.design_sweep(
                sw.pos, end, self.ub, self.lb, self.alive, st.x_a, st.x_b, st.incumbent.value, st.incumbent.index
            )
            self._swept(*part)
            sw.pos = end
            self._progress("sweep", end, self.N)
        self._close_loop()

    def _swept(self, culled: int, evaluations: int, best: float, best_index: int, nu: int, nn: int) -> None:
        """Add one part of the sweep (a chunk or a shard): culls (5.7), evaluations, the best bound (5.8).

        The best is the largest bound, ties to the smallest index: parts combine in any order.
        """
        st = self.st
        sw = st.sweep
        sw.culled += int(culled)
        sw.evaluations += int(evaluations)
        st.unreachable += int(nu)
        st.nonfinite += int(nn)
        if best_index >= 0 and (best > sw.best or (best == sw.best and best_index < sw.best_index) or sw.best_index < 0):
            sw.best, sw.best_index = float(best), int(best_index)

    def _close_loop(self) -> None:
        """The loop's row (Table 5.8), then p_{i+1} (5.8)/(5.20), or done (5.10)/(5.22)."""
        st = self.st
        sw = st.sweep
        row = st.pending
        st.design_evaluations += sw.evaluations
        st.loops.append({
            "loop": row.loop, "candidate": row.candidate, "candidate_value": row.candidate_value,
            "complete": row.complete, "incumbent": st.incumbent.index, "incumbent_value": st.incumbent.value,
            "present": row.present, "culled": row.removed + sw.culled,
            "design_evaluations": sw.evaluations, "workspace_evaluations": row.workspace_evaluations,
            "x_min": st.x_a, "x_max": st.x_b,
        })
        st.loop += 1
        if sw.best_index < 0:
            st.phase = "done"
        else:
            st.candidate = sw.best_index
            st.phase = "workspace"

    def _result(self, status: Status, message: str, compile_s: float) -> Result:
        p, st = self.p, self.st
        inc = st.incumbent
        ok = inc.index >= 0
        return Result(
            status=status,
            message=message,
            method="culling",
            index=index_label(p),
            design_index=inc.index,
            optimum=p.design_values(inc.index) if ok else {},
            value=float(inc.value) if ok else math.nan,
            x_min=p.pose(inc.x_min) if ok else None,
            x_max=p.pose(inc.x_max) if (ok and p.is_gii) else None,
            sigma_min=float(inc.sigma_min) if (ok and p.is_gii) else None,
            sigma_max=float(inc.sigma_max) if (ok and p.is_gii) else None,
            N=self.N,
            N_feasible=int(st.feasible),
            M=p.workspace.size,
            evaluations=int(st.design_evaluations + st.workspace_evaluations + st.warm_start_evaluations),
            design_evaluations=int(st.design_evaluations),
            workspace_evaluations=int(st.workspace_evaluations),
            unreachable=int(st.unreachable),
            nonfinite=int(st.nonfinite),
            loops=tuple(LoopRow(**r) for r in st.loops),
            warm_start_evaluations=int(st.warm_start_evaluations),
            wall_s=float(st.wall_s),
            compile_s=compile_s,
            on_boundary=p.design.on_boundary(inc.index) if ok else (),
        )
