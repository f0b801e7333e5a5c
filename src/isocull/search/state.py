"""The culling solver's state (thesis §5.2) apart from the per-design arrays: what a checkpoint holds.

:class:`SolverState` is the driver's side of a run, whatever executor holds the three arrays over
design indices (σ_min upper bounds, σ_max lower bounds, alive flags): the phase of the loop
init → workspace ⇄ sweep → done, the incumbent p̂ and ŝ (5.5)/(5.17), the candidate p_i, the
poses x̲_i, x̃_i of the sweep (5.4), the removals of the loop's workspace search, the sweep's
progress (5.6)–(5.8) and the per-loop rows (Table 5.8). It is written as JSON beside the arrays
(:meth:`SolverState.to_json`), its ``VERSION`` guarding the format.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, ClassVar

from isocull.errors import CheckpointError

__all__ = ["Incumbent", "PendingLoop", "SolverState", "SweepProgress", "better"]


def better(value: float, index: int, than: float, than_index: int) -> bool:
    """Whether bound ``value`` of design ``index`` beats ``than`` of ``than_index`` in the choice of p_{i+1}.

    (5.8)/(5.20): the larger bound wins, ties go to the smaller design index, and any design beats
    none (``than_index`` < 0). The rule is a total order, so parts of a sweep (chunks, shards)
    combine in any order to the same p_{i+1}.
    """
    return index >= 0 and (value > than or (value == than and index < than_index) or than_index < 0)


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
    """A candidate's workspace search (5.4)/(5.16), waiting for the design sweep of its loop.

    ``kills`` are the designs the search removes from P_i ((5.5)/(5.17): the beaten candidate, or
    the old incumbent); the executor removes them as its sweep reaches them, so a checkpoint taken
    between the search and the end of the sweep resumes exactly.
    """

    loop: int
    candidate: int
    candidate_value: float
    complete: bool
    present: int
    kills: list[int]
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
    """Everything but the per-design arrays; checkpointed as JSON (``VERSION`` guards the format).

    Format 3 holds the workspace search's removals in :attr:`PendingLoop.kills` (format 2: their count).
    """

    VERSION: ClassVar[int] = 3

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
        """The state as a JSON-ready dict, with its format ``version``."""
        return {"version": self.VERSION, **asdict(self)}

    @classmethod
    def from_json(cls, d: dict[str, Any], where: str) -> "SolverState":
        """The state of :meth:`to_json`'s dict ``d``, read from ``where`` (named in errors).

        Raises:
            CheckpointError: ``d`` was written in another format (another isocull version).
        """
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
