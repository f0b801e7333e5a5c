"""The local executor: the culling state of every design in this process, one engine, one checkpoint file.

:class:`LocalExecutor` implements :class:`~isocull.search.executor.Executor` with three flat
arrays over design indices (σ_min upper bounds, σ_max lower bounds — GII only — and alive flags)
and :class:`isocull.engine.Engine` for the kernels of §5.2: the constraint check of P₀ (5.3), the
workspace search (5.4)/(5.16) and the design sweep (5.6)–(5.8)/(5.18)–(5.20). The initialization
and the sweep go a chunk of ``search.chunk`` designs per call, so the solver reports progress and
checkpoints between chunks. The checkpoint is one ``.npz`` file (the arrays and the
:class:`~isocull.search.state.SolverState` as JSON), written at most every ``checkpoint_interval``
seconds and whenever the solver forces it (a stop, the end).
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

import numpy as np

from isocull.engine import Engine, tasks_needed
from isocull.errors import CheckpointError
from isocull.search.state import SolverState
from isocull.study import Problem

__all__ = ["LocalExecutor", "compile_time"]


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


class LocalExecutor:
    """The designs' culling state in this process (module docstring); an :class:`~isocull.search.executor.Executor`.

    Args:
        problem: from :meth:`Problem.from_study`.
        checkpoint: file to write the state to (and resume from, if it exists); None: no checkpoint.
        checkpoint_interval: seconds between checkpoint writes (a forced one is written at once).

    Attributes:
        ub: float32 upper bounds of σ_min, one per design (+∞ until swept).
        lb: float32 lower bounds of σ_max (GII, one per design; minimax: a single unused entry).
        alive: uint8 flags, 1 for the designs in P_i.
        engine: the :class:`~isocull.engine.Engine` running the kernels.
    """

    def __init__(self, problem: Problem, *, checkpoint: str | Path | None = None, checkpoint_interval: float = 30.0):
        self.p = problem
        self.engine = Engine(problem)
        self.file = Path(checkpoint) if checkpoint is not None else None
        self.interval = checkpoint_interval
        self.N = N = problem.design.size
        self.ub = np.full(N, np.inf, dtype=np.float32)
        self.lb = np.zeros(N if problem.is_gii else 1, dtype=np.float32)
        self.alive = np.zeros(N, dtype=np.uint8)
        self._last_save = time.monotonic()

    @property
    def state_bytes_per_design(self) -> float:
        """Bytes of the three arrays per design: 9 for the GII, 5 for minimax."""
        return (self.ub.nbytes + self.lb.nbytes + self.alive.nbytes) / self.N

    # -- checkpoints -------------------------------------------------------------------------
    def load(self) -> SolverState | None:
        """The state of the checkpoint file, the arrays restored from it; None if there is no file.

        Raises:
            CheckpointError: the file cannot be read, belongs to another study or holds arrays
                of the wrong shape or a state of another format.
        """
        if self.file is None or not self.file.exists():
            return None
        try:
            with np.load(self.file, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                ub, lb, alive = z["ub"], z["lb"], z["alive"]
        except Exception as exc:  # noqa: BLE001 - any unreadable file is the same user error
            raise CheckpointError(f"checkpoint {self.file}: cannot be read ({exc})") from None
        if meta.get("fingerprint") != self.p.study.fingerprint() or meta.get("N") != self.N:
            raise CheckpointError(
                f"checkpoint {self.file} belongs to another study (fingerprint "
                f"{meta.get('fingerprint')}, this study {self.p.study.fingerprint()}); remove it or pick another file"
            )
        if ub.shape != self.ub.shape or lb.shape != self.lb.shape or alive.shape != self.alive.shape:
            raise CheckpointError(f"checkpoint {self.file}: state arrays have the wrong shape")
        try:
            state = SolverState.from_json(meta["state"], str(self.file))
        except (KeyError, TypeError) as exc:
            raise CheckpointError(f"checkpoint {self.file}: the state cannot be read ({exc})") from None
        self.ub[:], self.lb[:], self.alive[:] = ub, lb, alive
        return state

    def checkpoint(self, state: SolverState, force: bool = False) -> None:
        """Write ``state`` and the arrays if ``checkpoint_interval`` seconds have passed since the last write, or
        ``force``; atomically (a temporary file, then renamed). Without a checkpoint file: nothing is kept."""
        if self.file is None or not (force or time.monotonic() - self._last_save >= self.interval):
            return
        tmp = self.file.with_name(self.file.name + ".tmp.npz")
        meta = json.dumps({"fingerprint": self.p.study.fingerprint(), "N": self.N, "state": state.to_json()})
        np.savez(tmp, ub=self.ub, lb=self.lb, alive=self.alive, meta=np.array(meta))
        os.replace(tmp, self.file)
        self._last_save = time.monotonic()

    # -- the kernels ---------------------------------------------------------------------------
    def start(self) -> float:
        """Compile (or load from the disk cache) the engine's tasks: :func:`compile_time`."""
        return compile_time(self.engine)

    def init(self, start: int) -> tuple[int, int, int]:
        """P₀ (5.3) on the chunk from ``start``: (end, feasible count, first feasible or −1)."""
        end = min(self.N, start + self.p.study.search.chunk)
        if not self.p.design.constraints:  # every design is feasible, nothing to decode
            self.alive[start:end] = 1
            return end, end - start, start
        cnt, first = self.engine.init_alive(start, end, self.alive)
        return end, int(cnt), int(first)

    def is_alive(self, d: int) -> bool:
        """Whether design d is in P_i."""
        return bool(self.alive[d])

    def search(self, d: int, s_hat: float, inc: int, early: bool, block: int) -> tuple:
        """(5.4)/(5.16) by :meth:`isocull.engine.Engine.ws_search`, truncated with ``early`` (§5.5)."""
        return self.engine.ws_search(d, s_hat, inc, early, block)

    def sweep(self, kills: list[int], xa: int, xb: int, s_hat: float, inc: int, start: int) -> tuple:
        """(5.6)–(5.8)/(5.18)–(5.20) on the chunk from ``start``, its designs of ``kills`` removed first."""
        end = min(self.N, start + self.p.study.search.chunk)
        for d in kills:
            if start <= d < end:
                self.alive[d] = 0
        _present, *part = self.engine.design_sweep(start, end, self.ub, self.lb, self.alive, xa, xb, s_hat, inc)
        return (end, *part)

    def close(self) -> None:
        """Nothing to release: the arrays stay readable (:attr:`ub`, :attr:`alive`) after the run."""
