"""The culling algorithm (thesis §5.2) on a Ray cluster: design shards on actors, one driver.

The design index space [0, N) is split into K contiguous shards (:func:`shard_layout`), each
held by one Ray actor with that shard's culling state: the σ_min upper bounds, σ_max lower
bounds and alive flags that :class:`~isocull.search.culling.CullingSolver` keeps, restricted to the
shard. The driver, :class:`RaySolver`, is a :class:`~isocull.search.culling.CullingSolver` whose three
steps send work to the actors; the state transitions between them (p₀ (5.3), the incumbent
update (5.5)/(5.17), p_{i+1} (5.8)/(5.20), the stop test (5.10)/(5.22)) and the
:class:`~isocull.result.Result` are the local solver's own methods. Per loop i:

1. the workspace search of p_i, (5.4)/(5.16): each block of the search order (the unit of
   §5.5's truncated search) is split into pose ranges, one per actor, all continuing from the
   extremes so far; the driver combines the extremes (minima of total orders, so exactly) and
   applies the truncation test after each block as the compiled search does;
2. the design sweep, (5.6)–(5.8), (5.11), (5.18)–(5.20): the driver broadcasts x̲_i, x̃_i, ŝ,
   p̂ and the designs step 1 removed; each actor sweeps its shard with the compiled kernel and
   returns its culls, evaluations and best surviving bound; the driver picks p_{i+1} (largest
   bound, ties to the smallest design index).

So a run returns the local engine's result bit for bit, evaluation counts and per-loop rows
included, for any number of actors. Messages are a few hundred bytes per actor and round,
independent of N and M.

Faults: after its sweep each actor writes its shard (``shard-A-B-loopC.npz``); the driver then
commits ``driver.json`` (the :class:`~isocull.search.culling.SolverState`, the layout and C). A dead actor,
or a stalled one (a call without its result ``call_timeout`` seconds after it was sent, 600 s by
default; a ``setup`` gets ``setup_grace`` = 300 s more for the process start, the scheduling and
a cold Numba compile), is killed, started again from its shard of the last commit and its call
repeated (every call is deterministic given that state: a sweep stalled after it changed its
shard is repeated on the committed shard, the removals resent); after ``max_restarts`` restarts
of one call the run stops with an :class:`~isocull.errors.IsocullError` naming the call, the
shard and the timeout. A driver started on a directory holding a commit resumes from it, with any
number of workers. On a multi-node cluster the directory must be shared.
"""

from __future__ import annotations

import bisect
import json
import os
import pickle
import re
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from isocull.engine import Engine
from isocull.model.rules import WS_START, early_value, merge_extremes, worse
from isocull.search.culling import Callback, CullingSolver, SolverState, compile_time
from isocull.errors import CheckpointError, IsocullError, StudyError
from isocull.result import Result
from isocull.robots import known_robots
from isocull.study import Problem, Study

__all__ = ["RaySolver", "STATS", "actor_pool", "shard_layout"]

STATE_FILE = "driver.json"
FORMAT = 1
#: Default seconds an actor call may take from being sent to its result before the actor counts as
#: stalled (:class:`RaySolver` ``call_timeout``): an order of magnitude above a large study's sweep round.
CALL_TIMEOUT = 600.0
#: Default extra seconds of a ``setup`` call (``setup_grace``): process start, scheduling, a cold compile.
SETUP_GRACE = 300.0
#: Per-loop figures of :attr:`RaySolver.stats` (seconds: wall of the rounds, slowest actor per round
#: summed, mean actor per round summed, all actors' compute, all actors' checkpoint writes).
STATS = ("rounds", "bytes_sent", "bytes_received", "round_s", "critical_s", "balanced_s", "compute_s", "checkpoint_s")


def _ray():
    """The ``ray`` module, imported on first use; a :class:`StudyError` saying how to install it."""
    try:
        import ray
    except ImportError:
        raise StudyError("backend", "ray", "needs the ray extra: pip install 'isocull[ray]'") from None
    return ray


def shard_layout(N: int, K: int) -> list[tuple[int, int]]:
    """K contiguous, near-equal design ranges [a, b) covering [0, N) (at most N, at least one)."""
    K = max(1, min(K, N))
    cuts = [N * k // K for k in range(K + 1)]
    return [(cuts[k], cuts[k + 1]) for k in range(K)]


def _cpu_share(K: int) -> float:
    """CPUs Ray reserves per shard actor: none.

    An earlier rule reserved the cluster's free CPUs / K; ``available_resources`` lags actor
    creation and release, so a pool made right after another (or a restarted actor) could ask for
    CPUs still counted as taken and wait forever (a hang seen in a fresh-clone CI run). Actors now
    reserve nothing: each sets its own Numba thread count, and ``SPREAD`` still places the K
    actors on different nodes where it can.
    """
    del K
    return 0.0


def actor_pool(workers: int, cpus: float | None = None) -> list[Any]:
    """``workers`` idle shard actors for ``RaySolver(pool=...)``: processes started once for many runs.

    Args:
        workers: how many.
        cpus: Ray CPUs each (default :func:`_cpu_share`); spread over the nodes.
    """
    return _start_actors(workers, cpus)


def _start_actors(workers: int, cpus: float | None, cls: type | None = None) -> list[Any]:
    """``workers`` actors of class ``cls`` (default :class:`_Shard`; a test's subclass), as :func:`actor_pool`."""
    remote = _ray().remote(_Shard if cls is None else cls).options(
        num_cpus=_cpu_share(workers) if cpus is None else cpus, max_restarts=0, scheduling_strategy="SPREAD")
    return [remote.remote() for _ in range(workers)]


def _shard_file(directory: Path, a: int, b: int, tag: int) -> Path:
    return directory / f"shard-{a}-{b}-loop{tag}.npz"


_SHARD_NAME = re.compile(r"^shard-(\d+)-(\d+)-loop(\d+)\.npz$")


class _Shard:
    """One actor: designs [a, b) and their culling state, the local solver's arrays restricted.

    :meth:`setup` points it at a problem and a shard (an actor of a pool serves run after run).
    Every method returns (payload, compute seconds, checkpoint seconds).
    """

    def setup(self, study: Study, robot: type | None, a: int, b: int, directory: str, threads: int) -> tuple:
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
        f = _shard_file(self.dir, self.a, self.b, tag)
        tmp = f.with_name(f.name + ".tmp.npz")
        meta = json.dumps({"fingerprint": self.p.study.fingerprint(), "range": [self.a, self.b], "tag": tag})
        np.savez(tmp, ub=self.ub, lb=self.lb, alive=self.alive, meta=np.array(meta))
        os.replace(tmp, f)
        _shard_file(self.dir, self.a, self.b, tag - 2).unlink(missing_ok=True)  # the driver has committed tag − 1
        return time.perf_counter() - t0

    def restore(self, layout: list[tuple[int, int]], tag: int) -> tuple[None, float, float]:
        """Load the shard's state after loop ``tag`` from the shard files of ``layout`` (any layout)."""
        t0 = time.perf_counter()
        for a, b in layout:
            lo, hi = max(a, self.a), min(b, self.b)
            if lo >= hi:
                continue
            f = _shard_file(self.dir, a, b, tag)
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


class RaySolver(CullingSolver):
    """The culling solver with its design state in K Ray actors (see the module docstring).

    Args:
        problem: from :meth:`Problem.from_study`.
        workers: K, the number of shards and actors (default: one per node of the cluster).
        address: the cluster: None (this process's Ray, started on this machine if not running),
            ``"auto"`` or ``"HOST:PORT"``.
        checkpoint: directory for the shard files and ``driver.json``; a run resumes from the
            commit it holds. Default: a temporary directory, removed at the end.
        callback: as for :class:`CullingSolver`, called after the initialization, after each
            workspace search and after each committed loop.
        threads: Numba threads per actor (default: the cluster's CPUs / K, at least 1).
        max_restarts: how often one call may find its actor dead or stalled and start it again;
            then the run raises :class:`~isocull.errors.IsocullError`.
        pool: actors from :func:`actor_pool` to use (and leave running) instead of new ones.
        call_timeout: seconds an actor's call (``init``, ``is_alive``, ``search``, ``sweep``,
            ``restore``) may take from being sent until its result is in; later, the actor counts
            as stalled and is restarted like a dead one. The default, :data:`CALL_TIMEOUT` = 600 s,
            is an order of magnitude above the slowest healthy call of a large study (a sweep
            round of tens of seconds); raise it for a study whose rounds take minutes (its
            ``stats["loops"]`` rows show the per-round times). None: wait without a limit.
        setup_grace: extra seconds of a ``setup`` call (the first of a run, and a restart's), so
            ``call_timeout + setup_grace`` (default 900 s): it includes the actor's process start and
            scheduling and a Numba compile (up to ~15 s on a cold machine).

    The timeout rule: each call has its own deadline, counted from when it was sent (the calls of a
    round run in parallel, so a slow shard does not eat another's allowance); a repeated call, and
    each call of a restart (``setup``, then ``restore`` of the last commit), gets a fresh one.

    Attributes:
        actors: the actor handles, shard k's at index k (``ray.kill`` one to test recovery).
        restarts: actors started again (dead or stalled), over the run.
        stats: per-loop wall time, round trips, bytes sent and received (pickled arguments and
            results), actors' compute and checkpoint seconds; ``stalls``, the calls that ran past
            their timeout.
        fault_hook: test hook, called as ``fault_hook(method, round)`` once a round's calls are sent.
        shard_class: the class of the actors a restart (or a run without a pool) starts; a test
            stands in a subclass of the shard actor that stalls.
    """

    shard_class: type = _Shard

    def __init__(self, problem: Problem, *, workers: int | None = None, address: str | None = None,
                 checkpoint: str | Path | None = None, callback: Callback | None = None,
                 threads: int | None = None, max_restarts: int = 3, pool: list[Any] | None = None,
                 call_timeout: float | None = CALL_TIMEOUT, setup_grace: float = SETUP_GRACE):
        if call_timeout is not None and not call_timeout > 0:
            raise StudyError("call_timeout", call_timeout, "must be a positive number of seconds, or None")
        if not setup_grace >= 0:
            raise StudyError("setup_grace", setup_grace, "must be a number of seconds ≥ 0")
        self.p, self.N, self.callback, self.st = problem, problem.design.size, callback, SolverState()
        self.workers, self.threads, self.max_restarts, self.pool = workers, threads, max_restarts, pool
        self.call_timeout, self.setup_grace = call_timeout, setup_grace
        self._ray = _ray()
        self._own_dir = checkpoint is None
        self.checkpoint = Path(tempfile.mkdtemp(prefix="isocull-ray-") if checkpoint is None else checkpoint)
        if self.checkpoint.exists() and not self.checkpoint.is_dir():
            raise CheckpointError(f"checkpoint {self.checkpoint}: the ray backend checkpoints into a directory; "
                                  "this is a file")
        self.checkpoint.mkdir(parents=True, exist_ok=True)
        self.actors: list[Any] = []
        self.layout: list[tuple[int, int]] = []
        self._base: tuple[list[tuple[int, int]], int] | None = None  # (layout, loop) the actors' state derives from
        self._kills: list[int] = []
        self.restarts = 0
        self.fault_hook: Callable[[str, int], None] | None = None
        self.stats: dict[str, Any] = {"startup_s": 0.0, "rounds": 0, "stalls": 0, "loops": []}
        self._acc = self._new_acc()
        self._started_ray = not self._ray.is_initialized()
        if self._started_ray:
            self._ray.init(**({"include_dashboard": False} if address is None else {"address": address}))
        self._load()

    @property
    def state_bytes_per_design(self) -> float:
        return 9.0 if self.p.is_gii else 5.0  # float32 bounds (one for minimax) and an alive byte, on the actors

    # -- checkpoints: shard files written by the actors, driver.json committed here ------------
    def _load(self) -> None:
        f = self.checkpoint / STATE_FILE
        if not f.exists():
            return
        try:
            d = json.loads(f.read_text())
        except (OSError, ValueError) as exc:
            raise CheckpointError(f"checkpoint {f}: cannot be read ({exc})") from None
        if d.get("format") != FORMAT or d.get("fingerprint") != self.p.study.fingerprint() or d.get("N") != self.N:
            raise CheckpointError(f"checkpoint {f} belongs to another study (fingerprint {d.get('fingerprint')}, this "
                                  f"study {self.p.study.fingerprint()}) or isocull version; remove it or pick another")
        self.st = SolverState.from_json(d["state"], str(f))
        self._base = ([tuple(r) for r in d["layout"]], int(d["tag"]))

    def _commit(self) -> None:
        """Write driver.json for the state the actors' files of ``self._base`` belong to."""
        layout, tag = self._base
        d = {"format": FORMAT, "fingerprint": self.p.study.fingerprint(), "N": self.N,
             "layout": [list(r) for r in layout], "tag": tag, "state": self.st.to_json()}
        f = self.checkpoint / STATE_FILE
        tmp = f.with_name(f.name + ".tmp")
        tmp.write_text(json.dumps(d))
        os.replace(tmp, f)
        keep = {_shard_file(self.checkpoint, a, b, t).name for a, b in layout for t in (tag, tag + 1)}
        for old in self.checkpoint.glob("shard-*.npz"):  # older loops, and an earlier layout's files
            m = _SHARD_NAME.match(old.name)
            if m and old.name not in keep and int(m[3]) <= tag:
                old.unlink(missing_ok=True)

    def _save(self) -> None:
        """Nothing to do: the last commit is on disk, and a resumed run repeats the loop in progress."""

    def _maybe_save(self, force: bool = False) -> None:
        """Commits happen once per loop (:meth:`_design_sweep`)."""

    # -- actors ------------------------------------------------------------------------------
    def _compile(self) -> float:
        """Set the actors up (started, or taken from the pool) and restore a commit; the slowest compile."""
        if self.st.phase == "done":
            return 0.0
        t0, ray = time.perf_counter(), self._ray
        K = self.workers or (len(self.pool) if self.pool else sum(1 for n in ray.nodes() if n.get("Alive")))
        if self.pool is not None and K > len(self.pool):
            raise StudyError("workers", K, f"more than the pool's {len(self.pool)} actors")
        self.layout = shard_layout(self.N, K)
        K = len(self.layout)
        self._robot = self.p.robot if self.p.study.robot in known_robots() else None
        self.actors = self.pool if self.pool is not None else _start_actors(K, None, self.shard_class)
        self._threads = self.threads or max(1, int(float(ray.cluster_resources().get("CPU", 1.0)) / K))
        infos = self._round("setup", [(k, self._setup_args(k)) for k in range(K)])
        self.stats["actors"] = infos
        if self._base is not None:
            self._round("restore", [(k, self._base) for k in range(K)])
        self.stats["startup_s"] = time.perf_counter() - t0
        self._acc = self._new_acc()
        return max(i["compile_s"] for i in infos)

    def _setup_args(self, k: int) -> tuple:
        return self.p.study, self._robot, *self.layout[k], str(self.checkpoint), self._threads

    def _timeout(self, method: str) -> float | None:
        """The seconds a call of ``method`` may take (see the class docstring); None: no limit."""
        if self.call_timeout is None:
            return None
        return self.call_timeout + (self.setup_grace if method == "setup" else 0.0)

    def _get(self, ref: Any, method: str, sent: float) -> Any:
        """``ray.get`` of a call of ``method`` sent at ``sent`` (perf_counter), bounded by its timeout."""
        timeout = self._timeout(method)
        return self._ray.get(ref, timeout=None if timeout is None else max(0.0, sent + timeout - time.perf_counter()))

    def _restart(self, k: int, method: str = "") -> None:
        """Start shard k's actor again, from the state of ``self._base`` (its last checkpoint).

        The stalled or dead actor is killed first (a stalled sweep's changes to its shard go with
        it); the new actor is set up and restored, each call bounded by its timeout. Before a
        repeated ``setup`` (``method``) the new actor is only started: that call is the setup.
        """
        self.restarts += 1
        self._ray.kill(self.actors[k])
        infos = self.stats.get("actors")
        cpus = infos[k]["cpus"] if infos else None
        self.actors[k] = _start_actors(1, cpus, self.shard_class)[0]  # a pool's list is repaired in place
        if method == "setup":
            return
        self._get(self.actors[k].setup.remote(*self._setup_args(k)), "setup", time.perf_counter())
        if self._base is not None:
            self._get(self.actors[k].restore.remote(*self._base), "restore", time.perf_counter())

    def _collect(self, k: int, method: str, args: tuple, ref: Any, sent: float) -> Any:
        """The result of shard k's call; a dead or stalled actor is restarted (:meth:`_restart`) and the call repeated.

        Raises:
            IsocullError: the call (or the restart before it) failed ``max_restarts`` + 1 times.
        """
        ray = self._ray
        why, last = "", None
        for attempt in range(self.max_restarts + 1):
            step = method
            try:
                if attempt:
                    step = "restart (setup, restore)"
                    self._restart(k, method)
                    step, sent = method, time.perf_counter()
                    ref = getattr(self.actors[k], method).remote(*args)
                return self._get(ref, method, sent)
            except ray.exceptions.GetTimeoutError as exc:
                self.stats["stalls"] += 1
                why, last = f"the {step} stalled (no result within its timeout)", exc
            except ray.exceptions.RayActorError as exc:
                why, last = f"the actor died during the {step}: {exc}", exc
        ray.kill(self.actors[k])  # stalled, in a pool: the next run finds it dead and restarts it
        a, b = self.layout[k]
        limits = ("no timeout" if self.call_timeout is None else
                  f"call_timeout {self.call_timeout:g} s, {self._timeout('setup'):g} s for a setup")
        raise IsocullError(f"ray backend: the {method} call of shard {k} (designs [{a}, {b})) failed "
                           f"{self.max_restarts + 1} times (max_restarts = {self.max_restarts} restarts of its actor); "
                           f"last: {why} ({limits})") from last

    def _round(self, method: str, calls: list[tuple[int, tuple]]) -> list[Any]:
        """Call ``method`` on the actors of ``calls`` = [(k, args)] at once; a dead or stalled actor is restarted and
        its call repeated (:meth:`_collect`)."""
        t0 = time.perf_counter()
        refs = [getattr(self.actors[k], method).remote(*args) for k, args in calls]
        self.stats["rounds"] += 1
        if self.fault_hook is not None:
            self.fault_hook(method, self.stats["rounds"])
        out = [self._collect(k, method, args, ref, t0) for (k, args), ref in zip(calls, refs)]
        acc = self._acc
        acc["rounds"] += 1
        acc["bytes_sent"] += sum(len(pickle.dumps((method, args))) for _, args in calls)
        acc["bytes_received"] += sum(len(pickle.dumps(r)) for r in out)
        acc["round_s"] += time.perf_counter() - t0
        acc["critical_s"] += max(c + s for _, c, s in out)
        acc["balanced_s"] += sum(c + s for _, c, s in out) / len(out)
        acc["compute_s"] += sum(c for _, c, _ in out)
        acc["checkpoint_s"] += sum(s for _, _, s in out)
        return [r for r, _, _ in out]

    @staticmethod
    def _new_acc() -> dict[str, Any]:
        return dict.fromkeys(STATS, 0) | {"t0": time.perf_counter()}

    def _close_stats(self, label: str | int) -> None:
        acc, self._acc = self._acc, self._new_acc()
        self.stats["loops"].append({"loop": label, "wall_s": time.perf_counter() - acc.pop("t0"), **acc})

    def _shard_of(self, d: int) -> int:
        return bisect.bisect_right([a for a, _ in self.layout], d) - 1

    def close(self) -> None:
        """Stop the actors (not a pool's); remove a temporary checkpoint directory; stop Ray if started here."""
        for a in self.actors if self.pool is None else []:
            self._ray.kill(a)
        self.actors = []
        if self._own_dir:
            shutil.rmtree(self.checkpoint, ignore_errors=True)
        if self._started_ray:
            self._ray.shutdown()
            self._started_ray = False

    def run(self) -> Result:
        """Run (or resume) to the end, or until the callback asks to stop; the actors stop with it."""
        try:
            return super().run()
        finally:
            self.close()

    # -- the three steps of §5.2 on the shards ------------------------------------------------
    def _initial_candidate(self) -> None:
        """P₀ shard by shard (5.3), then p₀ (:meth:`CullingSolver._choose_first`); commit loop 0."""
        st = self.st
        for cnt, first in self._round("init", [(k, ()) for k in range(len(self.layout))]):
            st.feasible += cnt
            if st.first_feasible < 0 and first >= 0:  # shards in index order: the first is the smallest
                st.first_feasible = first
        st.init_pos = self.N
        self._base = (self.layout, 0)
        self._progress("init", self.N, self.N)
        self._choose_first(lambda d: self._round("is_alive", [(self._shard_of(d), (d,))])[0])
        self._commit()
        self._close_stats("init")

    def _workspace_search(self) -> None:
        """(5.4)/(5.16) split by pose ranges (:meth:`_search`), then (5.5)/(5.17) on the driver."""
        p, st = self.p, self.st
        inc = st.incumbent
        ws = self._search(st.candidate, inc.value, inc.index, p.study.search.truncate, p.study.search.block)
        self._kills = self._searched(*ws)
        self._progress("workspace", st.loop, st.loop)

    def _search(self, d: int, s_hat: float, inc: int, early: bool, block: int) -> tuple:
        """Design d's workspace search, as :meth:`Kernels.ws_search` returns it (same evaluations).

        Each block of ``block`` search positions is split over the actors; after it, the search
        stops if the bound so far proves d no better than ŝ (§5.5). Before the first incumbent
        nothing can stop it, so the whole workspace is one round.
        """
        M, K, gii = self.p.workspace.size, len(self.layout), self.p.is_gii
        lo, ilo, far, hi, ihi = WS_START
        ev = nu = nn = 0
        step = block if (early and inc >= 0) else M
        start = 0
        while start < M:
            end = min(M, start + step)
            n = min(K, end - start)
            cuts = [start + (end - start) * j // n for j in range(n + 1)]
            ext = (lo, ilo, far, hi, ihi)
            for part in self._round("search", [(j, (d, cuts[j], cuts[j + 1], block, ext)) for j in range(n)]):
                lo, ilo, far, hi, ihi = merge_extremes((lo, ilo, far, hi, ihi), part[:5], gii)
                ev, nu, nn = ev + part[5], nu + part[6], nn + part[7]
            start = end
            if early and start < M:
                if worse.py_func(early_value(self.p.index_kind, lo, hi), d, s_hat, inc):
                    return lo, ilo, hi, ihi, ev, nu, nn, False
        return lo, ilo, hi, ihi, ev, nu, nn, True

    def _design_sweep(self) -> None:
        """(5.6)–(5.8)/(5.18)–(5.20) shard by shard; p_{i+1} or (5.10)/(5.22); commit the loop."""
        st = self.st
        inc, tag = st.incumbent, st.loop + 1
        kills: list[list[int]] = [[] for _ in self.layout]
        for d in self._kills:
            kills[self._shard_of(d)].append(d)
        calls = [(k, (kills[k], st.x_a, st.x_b, inc.value, inc.index, tag)) for k in range(len(self.layout))]
        for part in self._round("sweep", calls):
            self._swept(*part)
        st.sweep.pos = self.N
        self._base, self._kills = (self.layout, tag), []
        self._close_loop()
        self._commit()
        self._close_stats(st.loop - 1)
        self._progress("sweep", self.N, self.N)
