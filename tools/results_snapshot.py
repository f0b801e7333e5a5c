"""Every shipped study and example solved, as ``Result.to_dict(timings=False)``: one JSON object.

Used to show that a refactor changes no result (issue 24): run it on two checkouts (or in
plain-Numba mode, ``ISOCULL_PLAIN_NUMBA=1``) and compare the files with ``--compare``::

    python tools/results_snapshot.py > after.json
    PYTHONPATH=/path/to/old/src python tools/results_snapshot.py > before.json
    python tools/results_snapshot.py --compare before.json after.json

Each study runs with its own method (``solve``), culling studies also exhaustively where the
grid is small enough (the exhaustive optimum is part of what must not change).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _studies() -> list[Path]:
    import isocull

    pkg = Path(isocull.__file__).resolve().parent / "studies"
    return sorted(pkg.glob("*.toml")) + sorted((ROOT / "examples").glob("*.toml"))


def _front_door():
    """(load_study, solve, exhaustive) from the package's front door, old layout or new."""
    import isocull

    solve = getattr(isocull, "solve", None)
    exhaustive = getattr(isocull, "exhaustive", None)
    if solve is None or exhaustive is None:  # the layout before the front door exported them
        import importlib

        old = importlib.import_module("isocull.cull")

        solve, exhaustive = old.solve, old.exhaustive
    return isocull.load_study, solve, exhaustive


def _clean(x):
    if isinstance(x, float) and not math.isfinite(x):
        return repr(x)
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def snapshot(exhaustive_limit: float) -> dict:
    load_study, solve, exhaustive = _front_door()
    out = {}
    for path in _studies():
        t0 = time.perf_counter()
        study = load_study(path)
        res = solve(study)
        entry = {"solve": _clean(res.to_dict(timings=False))}
        if study.method == "culling" and res.N * res.M <= exhaustive_limit:
            from isocull.study import Problem

            entry["exhaustive"] = _clean(exhaustive(Problem.from_study(study)).to_dict(timings=False))
        out[path.name] = entry
        print(f"{path.name}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return out


def compare(a: dict, b: dict) -> int:
    bad = 0
    for name in sorted(set(a) | set(b)):
        if a.get(name) == b.get(name):
            print(f"identical  {name}")
        else:
            bad += 1
            print(f"DIFFERENT  {name}")
            for k in sorted(set(a.get(name, {})) | set(b.get(name, {}))):
                ra, rb = a.get(name, {}).get(k, {}), b.get(name, {}).get(k, {})
                for f in sorted(set(ra) | set(rb)):
                    if ra.get(f) != rb.get(f):
                        print(f"    {k}.{f}: {str(ra.get(f))[:100]}  !=  {str(rb.get(f))[:100]}")
    print(f"{len(set(a) | set(b)) - bad} identical, {bad} different")
    return 1 if bad else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--compare", nargs=2, metavar=("A", "B"), help="compare two snapshot files")
    ap.add_argument("--exhaustive-limit", type=float, default=2e8, help="pairs N·M up to which to also search exhaustively")
    args = ap.parse_args()
    if args.compare:
        a, b = (json.loads(Path(f).read_text()) for f in args.compare)
        return compare(a, b)
    json.dump(snapshot(args.exhaustive_limit), sys.stdout, indent=1, sort_keys=True)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
