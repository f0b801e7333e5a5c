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
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from isocull.errors import CheckpointError
from isocull.result import LoopRow, Result, Status
from isocull.study import Problem, Study

__all__ = ["CullingSolver", "Progress", "cull", "exhaustive", "solve"]

INDEX_NAMES = {0: "gii", 1: "inverse-condition", 2: "inertia"}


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


def _compile_time(problem: Problem) -> float:
    """Trigger compilation with a tiny call; return the seconds it took (0 if cached)."""
    k = problem.kernels
    t0 = time.perf_counter()
    alive = np.zeros(1, dtype=np.uint8)
    k.init_alive(0, 1, problem.ctx, alive)
    k.ws_search(0, problem.ctx, math.inf, -1, True, 1)  # stops after one pose: nothing beats ŝ = inf
    ub = np.full(1, np.inf, dtype=np.float32)
    lb = np.zeros(1, dtype=np.float32)
    alive[0] = 1
    k.design_sweep(0, 1, problem.ctx, ub, lb, alive, 0, -1, -math.inf, -1)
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


def _value_of(problem: Problem, lo: float, hi: float) -> float:
    if problem.is_gii:
        return lo / hi if (lo > 0.0 and hi > 0.0) else 0.0
    return lo


class CullingSolver:
    """Stepwise culling solver with checkpoint/resume.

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
        self.checkpoint = Path(checkpoint) if checkpoint is not None else None
        self.interval = checkpoint_interval
        self.callback = callback
        N = problem.design.size
        self.N = N
        self.ub = np.full(N, np.inf, dtype=np.float32)
        self.lb = np.zeros(N if problem.is_gii else 1, dtype=np.float32)
        self.alive = np.zeros(N, dtype=np.uint8)
        self.s: dict[str, Any] = {
            "phase": "init",
            "pos": 0,
            "feasible": 0,
            "first": -1,
            "loop": 0,
            "cand": -1,
            "inc": -1,
            "s_hat": -math.inf,
            "inc_lo": math.nan,
            "inc_hi": math.nan,
            "inc_xlo": -1,
            "inc_xhi": -1,
            "xa": -1,
            "xb": -1,
            "row": None,
            "acc": None,
            "loops": [],
            "unreachable": 0,
            "nonfinite": 0,
            "design_evals": 0,
            "ws_evals": 0,
            "warm_evals": 0,
            "wall_s": 0.0,
        }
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
        meta = json.dumps({"fingerprint": self.p.study.fingerprint(), "N": self.N, "state": self.s})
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
        self.ub[:], self.lb[:], self.alive[:] = ub, lb, alive
        self.s = meta["state"]

    def _maybe_save(self, force: bool = False) -> None:
        if self.checkpoint is not None and (force or time.monotonic() - self._last_save >= self.interval):
            self._save()

    def _report(self, phase: str, done: int, total: int) -> bool:
        if self.callback is None:
            return False
        s = self.s
        return bool(self.callback(Progress(phase, s["loop"], done, total, s["s_hat"], s["feasible"])))

    # -- the algorithm ------------------------------------------------------------
    def run(self) -> Result:
        """Run (or resume) to the end, or until the callback asks to stop."""
        p, s, k, ctx = self.p, self.s, self.p.kernels, self.p.ctx
        compile_s = _compile_time(p)
        t0 = time.perf_counter() - s["wall_s"]
        chunk = p.study.search.chunk
        block = p.study.search.block
        truncate = p.study.search.truncate

        def stop() -> Result:
            s["wall_s"] = time.perf_counter() - t0
            self._save()
            return self._result(Status.STOPPED, "stopped by the callback; run again with the checkpoint to resume", compile_s)

        while True:
            if s["phase"] == "init":
                while s["pos"] < self.N:
                    end = min(self.N, s["pos"] + chunk)
                    if p.design.constraints:
                        cnt, first = k.init_alive(s["pos"], end, ctx, self.alive)
                    else:  # no constraint: every design is feasible, nothing to decode
                        self.alive[s["pos"]:end] = 1
                        cnt, first = end - s["pos"], s["pos"]
                    s["feasible"] += int(cnt)
                    if s["first"] < 0 and first >= 0:
                        s["first"] = int(first)
                    s["pos"] = end
                    self._maybe_save()
                    if self._report("init", end, self.N):
                        return stop()
                if s["feasible"] == 0:
                    s["phase"] = "done"
                    continue
                init = p.initial if self.alive[p.initial] else s["first"]
                if p.study.search.warm_start > 1:
                    guess, s["warm_evals"] = _warm_start(p)
                    if guess >= 0 and self.alive[guess]:
                        init = guess
                s["cand"] = int(init)
                s["phase"] = "workspace"
            elif s["phase"] == "workspace":
                cand = s["cand"]
                lo, ilo, hi, ihi, ev, nu, nn, complete = k.ws_search(
                    cand, ctx, s["s_hat"], s["inc"], truncate, block
                )
                s["ws_evals"] += int(ev)
                s["unreachable"] += int(nu)
                s["nonfinite"] += int(nn)
                value = _value_of(p, lo, hi)
                present = s["feasible"] - sum(r["culled"] for r in s["loops"])
                removed = 0
                if complete and (value > s["s_hat"] or (value == s["s_hat"] and cand < s["inc"]) or s["inc"] < 0):
                    if s["inc"] >= 0:
                        self.alive[s["inc"]] = 0
                        removed += 1
                    s.update(inc=cand, s_hat=value, inc_lo=lo, inc_hi=hi, inc_xlo=int(ilo), inc_xhi=int(ihi))
                else:
                    self.alive[cand] = 0
                    removed += 1
                s["row"] = {
                    "loop": s["loop"], "candidate": cand, "candidate_value": value, "complete": bool(complete),
                    "present": present, "removed": removed, "workspace_evaluations": int(ev),
                }
                s["xa"] = int(ilo)
                s["xb"] = int(ihi) if p.is_gii else -1
                s["acc"] = {"pos": 0, "culled": 0, "evals": 0, "best": -math.inf, "bidx": -1}
                s["phase"] = "sweep"
                self._maybe_save()
                if self._report("workspace", s["loop"], s["loop"]):
                    return stop()
            elif s["phase"] == "sweep":
                acc = s["acc"]
                while acc["pos"] < self.N:
                    end = min(self.N, acc["pos"] + chunk)
                    _pres, cul, ev, best, bidx, nu, nn = k.design_sweep(
                        acc["pos"], end, ctx, self.ub, self.lb, self.alive, s["xa"], s["xb"], s["s_hat"], s["inc"]
                    )
                    acc["culled"] += int(cul)
                    acc["evals"] += int(ev)
                    s["unreachable"] += int(nu)
                    s["nonfinite"] += int(nn)
                    if bidx >= 0 and (best > acc["best"] or (best == acc["best"] and bidx < acc["bidx"]) or acc["bidx"] < 0):
                        acc["best"], acc["bidx"] = float(best), int(bidx)
                    acc["pos"] = end
                    self._maybe_save()
                    if self._report("sweep", end, self.N):
                        return stop()
                row = s["row"]
                s["design_evals"] += acc["evals"]
                s["loops"].append(
                    {
                        "loop": row["loop"], "candidate": row["candidate"], "candidate_value": row["candidate_value"],
                        "complete": row["complete"], "incumbent": s["inc"], "incumbent_value": s["s_hat"],
                        "present": row["present"], "culled": row["removed"] + acc["culled"],
                        "design_evaluations": acc["evals"], "workspace_evaluations": row["workspace_evaluations"],
                        "x_min": s["xa"], "x_max": s["xb"],
                    }
                )
                s["loop"] += 1
                if acc["bidx"] < 0:
                    s["phase"] = "done"
                else:
                    s["cand"] = acc["bidx"]
                    s["phase"] = "workspace"
            else:  # done
                s["wall_s"] = time.perf_counter() - t0
                self._maybe_save(force=True)
                self._report("done", self.N, self.N)
                if s["feasible"] == 0:
                    return self._result(Status.INFEASIBLE, "no design satisfies the constraints", compile_s)
                msg = "certified optimum of the discrete design space"
                if s["s_hat"] <= 0:
                    msg += "; every design is singular or unreachable somewhere in the workspace (value 0 or below)"
                return self._result(Status.OPTIMAL, msg, compile_s)

    def _result(self, status: Status, message: str, compile_s: float) -> Result:
        p, s = self.p, self.s
        inc = s["inc"]
        loops = tuple(LoopRow(**r) for r in s["loops"])
        return Result(
            status=status,
            message=message,
            method="culling",
            index=INDEX_NAMES[p.index_kind] + ("''" if p.study.augmented else ""),
            design_index=inc,
            optimum=p.design_values(inc) if inc >= 0 else {},
            value=float(s["s_hat"]) if inc >= 0 else math.nan,
            x_min=p.pose(s["inc_xlo"]) if inc >= 0 else None,
            x_max=p.pose(s["inc_xhi"]) if (inc >= 0 and p.is_gii) else None,
            sigma_min=float(s["inc_lo"]) if (inc >= 0 and p.is_gii) else None,
            sigma_max=float(s["inc_hi"]) if (inc >= 0 and p.is_gii) else None,
            N=self.N,
            N_feasible=int(s["feasible"]),
            M=p.workspace.size,
            evaluations=int(s["design_evals"] + s["ws_evals"] + s.get("warm_evals", 0)),
            design_evaluations=int(s["design_evals"]),
            workspace_evaluations=int(s["ws_evals"]),
            unreachable=int(s["unreachable"]),
            nonfinite=int(s["nonfinite"]),
            loops=loops,
            warm_start_evaluations=int(s.get("warm_evals", 0)),
            wall_s=float(s["wall_s"]),
            compile_s=compile_s,
            on_boundary=p.design.on_boundary(inc) if inc >= 0 else (),
        )


def exhaustive(problem: Problem, *, chunk: int = 1 << 16, callback: Callback | None = None, values_out: np.ndarray | None = None) -> Result:
    """Global search: every feasible design at every pose (the baseline of Table 5.7).

    Args:
        values_out: optional float64 array of length N receiving every design's value
            (NaN for infeasible designs), e.g. for plots like Fig 5.5.
    """
    p, k, ctx = problem, problem.kernels, problem.ctx
    N, M = p.design.size, p.workspace.size
    t0 = time.perf_counter()
    alive = np.zeros(1, dtype=np.uint8)
    k.init_alive(0, 1, ctx, alive)
    vals = np.empty(1)
    k.exhaustive(0, 1, ctx, vals)
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    best, bidx = -math.inf, -1
    evals = nu = nn = feas = 0
    buf = np.empty(min(chunk, N))
    for start in range(0, N, chunk):
        end = min(N, start + chunk)
        v = buf[: end - start]
        e, u, f, ok = k.exhaustive(start, end, ctx, v)
        evals += int(e)
        nu += int(u)
        nn += int(f)
        feas += int(ok)
        if values_out is not None:
            values_out[start:end] = v
        fin = np.where(np.isnan(v), -np.inf, v)
        if ok:
            j = int(np.argmax(fin))  # first maximum = smallest index among ties
            if fin[j] > best:
                best, bidx = float(fin[j]), start + j
        if callback is not None and callback(Progress("exhaustive", 0, end, N, best, feas)):
            break
    wall = time.perf_counter() - t0
    name = INDEX_NAMES[p.index_kind] + ("''" if p.study.augmented else "")
    if bidx < 0:
        return Result(Status.INFEASIBLE, "no design satisfies the constraints", "exhaustive", name, -1, {}, math.nan,
                      None, None, None, None, N, 0, M, evals, 0, evals, nu, nn, wall_s=wall, compile_s=compile_s)
    lo, ilo, hi, ihi, *_ = k.ws_search(bidx, ctx, -math.inf, -1, False, 4096)
    msg = "global optimum of the discrete design space (exhaustive search)"
    if best <= 0:
        msg += "; every design is singular or unreachable somewhere in the workspace (value 0 or below)"
    return Result(
        Status.OPTIMAL, msg, "exhaustive", name, bidx, p.design_values(bidx), best,
        p.pose(int(ilo)), p.pose(int(ihi)) if p.is_gii else None,
        float(lo) if p.is_gii else None, float(hi) if p.is_gii else None,
        N, feas, M, evals, 0, evals, nu, nn, wall_s=wall, compile_s=compile_s, on_boundary=p.design.on_boundary(bidx),
    )


def cull(study: Study | Problem, *, callback: Callback | None = None, checkpoint: str | Path | None = None,
         checkpoint_interval: float = 30.0) -> Result:
    """Front door: certified optimum of a study by the culling algorithm."""
    problem = study if isinstance(study, Problem) else Problem.from_study(study)
    return CullingSolver(problem, checkpoint=checkpoint, checkpoint_interval=checkpoint_interval, callback=callback).run()


def solve(study: Study | Problem, **kw: Any) -> Result:
    """Run the study's own method (``culling`` or ``exhaustive``)."""
    problem = study if isinstance(study, Problem) else Problem.from_study(study)
    if problem.study.method == "exhaustive":
        return exhaustive(problem, callback=kw.get("callback"))
    return cull(problem, **kw)


def result_rows(res: Result) -> list[dict[str, Any]]:
    """Per-loop rows as plain dicts (Table 5.8 layout)."""
    return [asdict(r) for r in res.loops]
