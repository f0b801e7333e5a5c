"""One shard of the designs on a Ray actor: the local executor's arrays restricted to [a, b).

:class:`Shard` is the class the ray executor (:mod:`isocull.search.ray`) starts as actors; it
does not import Ray itself until :meth:`Shard.setup` runs in the actor. Its methods are the
executor's steps on one shard — P₀ (5.3), a pose range of a workspace search (5.4)/(5.16), the
design sweep (5.6)–(5.8)/(5.18)–(5.20) — and the shard checkpoints: after each sweep the actor
writes its arrays to ``shard-A-B-loopC.npz`` (:func:`shard_file`), which the driver's commit of
``driver.json`` then makes the state a restarted actor or a resumed run restores.
"""

from __future__ import annotations

import json
import os
import re
import time
from pathlib import Path

import numpy as np

from isocull.engine import Engine
from isocull.errors import CheckpointError
from isocull.robots import known_robots
from isocull.search.local import compile_time
from isocull.study import Problem, Study

__all__ = ["SHARD_NAME", "Shard", "shard_file"]

#: The name of a shard file: designs [A, B), the state after loop C (0: after the initialization).
SHARD_NAME = re.compile(r"^shard-(\d+)-(\d+)-loop(\d+)\.npz$")


def shard_file(directory: Path, a: int, b: int, tag: int) -> Path:
    """The checkpoint file of shard [a, b) after loop ``tag`` (:data:`SHARD_NAME`)."""
    return directory / f"shard-{a}-{b}-loop{tag}.npz"


class Shard:
    """One actor: designs [a, b) and their culling state, the local executor's arrays restricted.

    :meth:`setup` points it at a problem and a shard (an actor of a pool serves run after run).
    Every method returns (payload, compute seconds, checkpoint seconds).
    """

    def setup(self, study: Study, robot: type | None, a: int, b: int, directory: str, threads: int) -> tuple:
        """Build the problem and the engine (compiled), and empty arrays for [a, b); the actor's facts."""
        import numba
        import ray

        from isocull.robots import register

        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
        if robot is not None and robot.name not in known_robots():
            register(robot)  # a robot registered in the driver's process only
        self.p = Problem.from_study(study)
        self.engine = Engine(self.p)
        compile_s = compile_time(self.engine)
        self.a, self.b, self.dir = a, b, Path(directory)
        self.ub = np.full(b - a, np.inf, dtype=np.float32)
        self.lb = np.zeros(b - a if self.p.is_gii else 1, dtype=np.float32)
        self.alive = np.zeros(b - a, dtype=np.uint8)
        ctx = ray.get_runtime_context()
        return {"pid": os.getpid(), "node": ctx.get_node_id(), "cpus": ctx.get_assigned_resources().get("CPU", 0.0),
                "threads": numba.get_num_threads(), "compile_s": compile_s}, 0.0, 0.0

    def init(self) -> tuple[tuple[int, int], float, float]:
        """P₀ of the shard: the designs meeting the constraints (5.3); then its loop-0 checkpoint."""
        t0 = time.perf_counter()
        if self.p.design.constraints:
            cnt, first = self.engine.init_alive(self.a, self.b, self.alive, self.a)
        else:
            self.alive[:] = 1
            cnt, first = self.b - self.a, self.a
        return (int(cnt), int(first)), time.perf_counter() - t0, self._save(0)

    def is_alive(self, d: int) -> tuple[bool, float, float]:
        """Whether design d (of this shard) is in P_i."""
        return bool(self.alive[d - self.a]), 0.0, 0.0

    def search(self, d: int, first: int, last: int, block: int, extremes: tuple) -> tuple[tuple, float, float]:
        """Search positions [first, last) of design d's workspace (part of (5.4)/(5.16))."""
        t0 = time.perf_counter()
        lo, ilo, far, hi, ihi, ev, nu, nn, _ = self.engine.ws_range(d, first, last, block, extremes=extremes)
        part = (float(lo), int(ilo), float(far), float(hi), int(ihi), int(ev), int(nu), int(nn))
        return part, time.perf_counter() - t0, 0.0

    def sweep(self, kills: list[int], xa: int, xb: int, s_hat: float, inc: int, tag: int) -> tuple[tuple, float, float]:
        """Remove ``kills`` (5.5)/(5.17), sweep the shard at x̲_i, x̃_i ((5.6)–(5.8), (5.18)–(5.20)), checkpoint."""
        t0 = time.perf_counter()
        for d in kills:
            self.alive[d - self.a] = 0
        _present, cul, ev, best, bidx, nu, nn = self.engine.design_sweep(
            self.a, self.b, self.ub, self.lb, self.alive, xa, xb, s_hat, inc, self.a)
        part = (int(cul), int(ev), float(best), int(bidx), int(nu), int(nn))
        return part, time.perf_counter() - t0, self._save(tag)

    def _save(self, tag: int) -> float:
        t0 = time.perf_counter()
        f = shard_file(self.dir, self.a, self.b, tag)
        tmp = f.with_name(f.name + ".tmp.npz")
        meta = json.dumps({"fingerprint": self.p.study.fingerprint(), "range": [self.a, self.b], "tag": tag})
        np.savez(tmp, ub=self.ub, lb=self.lb, alive=self.alive, meta=np.array(meta))
        os.replace(tmp, f)
        shard_file(self.dir, self.a, self.b, tag - 2).unlink(missing_ok=True)  # the driver has committed tag − 1
        return time.perf_counter() - t0

    def restore(self, layout: list[tuple[int, int]], tag: int) -> tuple[None, float, float]:
        """Load the shard's state after loop ``tag`` from the shard files of ``layout`` (any layout)."""
        t0 = time.perf_counter()
        for a, b in layout:
            lo, hi = max(a, self.a), min(b, self.b)
            if lo >= hi:
                continue
            f = shard_file(self.dir, a, b, tag)
            try:
                with np.load(f, allow_pickle=False) as z:
                    meta = json.loads(str(z["meta"]))
                    ub, lb, alive = z["ub"], z["lb"], z["alive"]
            except Exception as exc:  # noqa: BLE001 - a missing or unreadable file is one user error
                raise CheckpointError(f"checkpoint {f}: cannot be read ({exc}); on a cluster the checkpoint "
                                      "directory must be shared by every node") from None
            if meta.get("fingerprint") != self.p.study.fingerprint() or meta.get("range") != [a, b]:
                raise CheckpointError(f"checkpoint {f} belongs to another study or shard")
            self.ub[lo - self.a:hi - self.a] = ub[lo - a:hi - a]
            self.alive[lo - self.a:hi - self.a] = alive[lo - a:hi - a]
            if self.p.is_gii:
                self.lb[lo - self.a:hi - self.a] = lb[lo - a:hi - a]
        return None, time.perf_counter() - t0, 0.0
