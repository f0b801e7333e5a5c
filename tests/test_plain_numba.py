"""Plain-Numba mode (ISOCULL_PLAIN_NUMBA=1: Numba's public API only, isocull._numba.compat) gives the
default mode's results exactly: culling == exhaustive on random problems and a shipped study, every
Result field but the timings identical across the two modes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from test_cull_equals_exhaustive import MATRICES, random_study

HERE = Path(__file__).resolve().parent
# 2 × 2 problems (with and without a general task matrix) and a 6 × 6 one (its certificates and the general
# SVD path): each shape compiles anew in plain mode (≈ 40 s on 2 cores), so the set is kept to these
SEEDS = [s for s in range(40) if MATRICES[s % len(MATRICES)] == "m2"][:24] + [9]
STUDIES = ["table-4.1-row1"]

_SCRIPT = """
import json, sys
sys.path.insert(0, {here!r})
import synthetic  # registers the synthetic robot
from isocull._numba import compat
from test_plain_numba import solve_all
print(json.dumps({{"plain": compat.PLAIN, "why": compat.WHY, "results": solve_all()}}))
"""


def _clean(x):
    if isinstance(x, float) and x != x:
        return "nan"
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def solve_all() -> dict:
    """Culling and exhaustive results (no timings) of the problems of this test, in this process's mode."""
    from isocull.api import cull, exhaustive
    from isocull.studies import study_path
    from isocull.study import Problem, load_study, parse_study

    out = {}
    problems = {f"seed {s}": Problem.from_study(parse_study(random_study(s))) for s in SEEDS}
    problems |= {name: Problem.from_study(load_study(study_path(name))) for name in STUDIES}
    for name, p in problems.items():
        out[name] = {"cull": _clean(cull(p).to_dict(timings=False)),
                     "exhaustive": _clean(exhaustive(p).to_dict(timings=False))}
    return json.loads(json.dumps(out))


def test_plain_mode_gives_the_default_modes_results():
    """Every problem: plain mode's culling and exhaustive results equal the default mode's, field by field,
    and culling equals exhaustive search (design index and value) in plain mode as well."""
    env = {**os.environ, "ISOCULL_PLAIN_NUMBA": "1", "PYTHONPATH": os.pathsep.join([str(HERE), *sys.path])}
    r = subprocess.run([sys.executable, "-c", _SCRIPT.format(here=str(HERE))], env=env, capture_output=True,
                       text=True, timeout=1500)
    assert r.returncode == 0, r.stderr[-4000:]
    plain = json.loads(r.stdout.strip().splitlines()[-1])
    assert plain["plain"] is True and plain["why"] == "ISOCULL_PLAIN_NUMBA is set"
    default = solve_all()
    assert set(plain["results"]) == set(default)
    for name, res in default.items():
        assert plain["results"][name] == res, name
        c, e = res["cull"], res["exhaustive"]
        assert (c["design_index"], c["value"]) == (e["design_index"], e["value"]), name


def test_default_mode_uses_numbas_internals():
    """Without ISOCULL_PLAIN_NUMBA the tested Numba's internals load (else every run would be the slow mode)."""
    from isocull._numba import compat

    if os.environ.get("ISOCULL_PLAIN_NUMBA", "").strip() not in ("", "0"):
        pytest.skip("this run is in plain mode")
    assert compat.PLAIN is False, compat.WHY
