"""Benchmark of the ray backend (:mod:`isocull.search.ray`): wall time, messages, a speed-up model.

K actors on this machine, each running ``threads`` Numba threads, stand for K machines of
``threads`` cores. Every run must return the local engine's result. From the runs' per-round
figures (:attr:`RayExecutor.stats <isocull.search.ray.RayExecutor.stats>`) the model

    T(K) = T_s + β · T_p / K + R · (t_0 + t_1 · K)

predicts the search time on K machines: T_s the driver's own seconds (bookkeeping, a §5.5
warm start), T_p the actor seconds of the one-actor run (the sweeps (5.6)–(5.8), the workspace
searches (5.4), the shard checkpoints: the parallel part), β ≥ 1 the load imbalance (slowest
actor / mean, per round, measured at the largest K and held there), R the round trips (one per
workspace block and one per sweep: the same for every K) and t_0 + t_1 K one round's overhead
(messages, scheduling), a line fitted through the measured K. Speed-up S(K) = T(1) / T(K),
parallel efficiency S(K) / K. On this machine the K actors also share its cores, which costs
γ(K) = (actor seconds at K) / T_p; with γ and each run's own β the model decomposes the measured
times (``check``: exact for two worker counts, a test of the overhead line for more).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from isocull.search.culling import CullingSolver
from isocull.search.ray import STATS, RaySolver, _ray, actor_pool
from isocull.study import Problem

__all__ = ["bench_ray"]

def _local(problem: Problem, threads: int, repeats: int) -> float:
    """Best search seconds of the local engine on ``threads`` Numba threads."""
    import numba

    old = numba.get_num_threads()
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        return min(CullingSolver(problem).run().wall_s for _ in range(repeats))
    finally:
        numba.set_num_threads(old)


def bench_ray(study: str = "rr-mass-fine", workers: tuple[int, ...] = (1, 2), threads: int = 1, repeats: int = 2,
              pool: list[Any] | None = None) -> dict[str, Any]:
    """Measure the ray backend on a shipped study with each worker count; fit the model above.

    Args:
        study: a shipped study id (default rr-mass-fine: 3.6 M designs × 40 401 poses, ~1.5 s
            locally on one thread; a few seconds per run, the whole bench well under 2 minutes).
        workers: the actor counts to run; the first is the reference of measured speed-ups.
        threads: Numba threads per actor (and of the local baseline).
        repeats: runs per configuration; the fastest counts.
        pool: actors to use (default: a new pool of max(workers) actors, stopped at the end).

    Returns:
        ``local`` (search seconds on ``threads`` threads and on all), ``runs`` (per K: search
        and start-up seconds, rounds, bytes sent and received in all and per loop, critical
        path and overhead seconds, β, γ, measured speed-up and efficiency, per-loop rows) and
        ``model`` (its terms, ``predicted`` per K for separate machines, ``check`` here).
    """
    from isocull.studies import study_path
    from isocull.study import load_study

    ray = _ray()
    problem = Problem.from_study(load_study(study_path(study)))
    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=os.cpu_count(), include_dashboard=False)
    try:
        CullingSolver(problem).run()  # compile, or load from the disk cache
        ref = CullingSolver(problem).run().to_dict(timings=False)
        local = {"threads": threads, "wall_s": _local(problem, threads, repeats),
                 "all_threads": os.cpu_count(), "wall_s_all_threads": _local(problem, os.cpu_count() or 1, repeats)}
        actors = pool if pool is not None else actor_pool(max(workers))
        runs = []
        for K in workers:
            best = None
            for _ in range(repeats):
                s = RaySolver(problem, workers=K, threads=threads, pool=actors)
                res = s.run()
                if res.to_dict(timings=False) != ref:
                    raise AssertionError(f"the ray backend with {K} actors differs from the local engine")
                if best is None or res.wall_s < best[0].wall_s:
                    best = (res, s.executor.stats)
            res, st = best
            loops = st["loops"]
            tot = {k: sum(r[k] for r in loops) for k in STATS}
            runs.append({"workers": K, "threads_per_worker": threads, "wall_s": res.wall_s, "startup_s": st["startup_s"],
                         "loops": len(res.loops), **tot,
                         "bytes_per_loop": (tot["bytes_sent"] + tot["bytes_received"]) / max(len(res.loops), 1),
                         "overhead_s": res.wall_s - tot["critical_s"], "driver_s": res.wall_s - tot["round_s"],
                         "imbalance": tot["critical_s"] / tot["balanced_s"] if tot["balanced_s"] else 1.0,
                         "per_loop": loops})
        if pool is None:
            for a in actors:
                ray.kill(a)
    finally:
        if started:
            ray.shutdown()
    return {"study": study, "N": problem.design.size, "M": problem.workspace.size, "cpus": os.cpu_count(),
            "local": local, "runs": runs, "model": _model(runs)}


def _model(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Fit T(K) = T_s + β T_p / K + R (t_0 + t_1 K) to the runs (module docstring); measured speed-ups."""
    one = runs[0]
    work = {r["workers"]: r["compute_s"] + r["checkpoint_s"] for r in runs}  # actor seconds, all actors
    T_p = work[one["workers"]] * one["workers"]  # normally one["workers"] = 1
    T_s, R = one["driver_s"], one["rounds"]
    for r in runs:
        r["contention"] = work[r["workers"]] / work[one["workers"]]  # γ(K)
        r["speedup"] = one["wall_s"] / r["wall_s"]
        r["efficiency"] = r["speedup"] * one["workers"] / r["workers"]
    ks = np.array([r["workers"] for r in runs], dtype=float)
    per = np.array([(r["round_s"] - r["critical_s"]) / max(r["rounds"], 1) for r in runs])
    t1, t0 = (float(c) for c in np.polyfit(ks, per, 1)) if len(set(ks)) > 1 else (0.0, float(per[0]))
    beta = max(runs, key=lambda r: r["workers"])["imbalance"]

    def T(K: int, gamma: float = 1.0, b: float | None = None) -> float:
        b = (beta if K > 1 else 1.0) if b is None else b
        return T_s + gamma * b * T_p / K + R * (t0 + t1 * K)

    predicted = {K: {"seconds": T(K), "speedup": T(1) / T(K), "efficiency": T(1) / T(K) / K}
                 for K in (1, 2, 4, 8, 16, 32, 64)}
    check = {r["workers"]: {"model_s": T(r["workers"], r["contention"], r["imbalance"]), "measured_s": r["wall_s"]}
             for r in runs}
    return {"formula": "T(K) = T_s + beta*T_p/K + R*(t_0 + t_1*K)", "T_s": T_s, "T_p": T_p, "beta": beta, "R": R,
            "t_0": t0, "t_1": t1, "predicted": predicted, "check": check,
            "best_K": max(predicted, key=lambda K: predicted[K]["speedup"])}
