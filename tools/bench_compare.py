"""The bench's ratios of two checkouts, measured alternately in one run on this machine (issue 24).

    python tools/bench_compare.py OLD_SRC NEW_SRC [--rounds 2] [--json out.json]

OLD_SRC / NEW_SRC are ``src`` folders (e.g. of a ``git worktree`` of the commit before a change and of
this checkout). Each round runs, for each checkout in turn, a fresh interpreter with that checkout first
on ``PYTHONPATH`` measuring the bench rows the issue names: the kernels' speed against numpy (the ratio
measured in that process), Table 5.5 with and without certificates (their ratio), Table 7.2, and the
start-up figures (a second process; a first run on an empty cache, 2 × 2 and 6 × 6). The best of the
rounds is kept per figure; the table shows new / old for each.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

_CHILD = r"""
import importlib, json
try:
    b = importlib.import_module("isocull.bench.suite")
except ImportError:
    b = importlib.import_module("isocull.bench")
out = {"kernels": {r["matrix"]: r["ratio"] for r in b.bench_kernels(repeats=10)}}
st = {r["id"]: r for r in b.bench_studies(("table-5.5", "table-5.5:certificates=false", "table-7.2"))}
out["table-5.5 wall_s"] = st["table-5.5"]["wall_s"]
out["table-5.5 exact wall_s"] = st["table-5.5:certificates=false"]["wall_s"]
out["table-7.2 wall_s"] = st["table-7.2"]["wall_s"]
out["certificates ratio (table-5.5)"] = b.bench_certificate_study()["ratio"]
s = b.bench_startup(repeats=2, cold=True)
out["startup second_process_s"] = s["second_process_s"]
out["startup empty_cache_s (2x2)"] = s["empty_cache_s"]
out["startup empty_cache_s (6x6)"] = b.bench_startup_6x6()["empty_cache_s"]
print(json.dumps(out))
"""

LOWER_IS_BETTER = ("wall_s", "_s (", "second_process_s")


def _measure(src: str) -> dict:
    env = {**os.environ, "PYTHONPATH": src}
    r = subprocess.run([sys.executable, "-c", _CHILD], env=env, capture_output=True, text=True, timeout=3000)
    if r.returncode != 0:
        raise SystemExit(f"{src}: {r.stderr[-3000:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def _flat(d: dict) -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out |= {f"kernels {kk} ratio": vv for kk, vv in v.items()}
        else:
            out[k] = v
    return out


def _best(rows: list[dict]) -> dict:
    keys = rows[0].keys()
    lower = {k: any(s in k for s in LOWER_IS_BETTER) for k in keys}
    return {k: (min if lower[k] else max)(r[k] for r in rows) for k in keys}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--json")
    a = ap.parse_args()
    runs = {"old": [], "new": []}
    for i in range(a.rounds):
        for label, src in (("old", a.old), ("new", a.new)):
            runs[label].append(_flat(_measure(src)))
            print(f"round {i + 1} {label}: {json.dumps(runs[label][-1])}", file=sys.stderr, flush=True)
    old, new = _best(runs["old"]), _best(runs["new"])
    print(f"{'figure':38s} {'old':>10s} {'new':>10s} {'new/old':>8s}")
    for k in old:
        print(f"{k:38s} {old[k]:10.4g} {new[k]:10.4g} {new[k] / old[k]:8.3f}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"old": old, "new": new, "runs": runs}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
