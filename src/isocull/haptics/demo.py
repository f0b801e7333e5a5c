"""Scripted runs of §8.5's virtual environments through the simulated pen (``isocull haptics demo ENV``).

Each environment's demonstration path (:func:`isocull.haptics.environments.demo_script`) drives
the hand of a :class:`~isocull.haptics.session.Simulation` — the MuJoCo pen under the 1 kHz
controller — and the run is summarised by the environment's own state (marks left and erased,
button clicks, cuts, tissue depth, soil, dumps), traced per tick for a figure, and optionally
recorded (frames every 20 ms) for the self-contained HTML replay of ``isocull haptics view ENV
--record FILE --html OUT``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any, Callable

import numpy as np

__all__ = ["PROBES", "main_demo", "record_demo", "run_demo"]

FRAME_DT = 0.02  # s between replay frames


def _live(trail) -> int:
    return int(len(trail.points()))


#: per environment: label → probe(env) traced every tick
PROBES: dict[str, dict[str, Callable[[Any], float]]] = {
    "pencil": {"marks (points)": lambda e: _live(e.state.marks),
               "button depth (cm)": lambda e: e.state.button.depth,
               "lead depth, floor (cm)": lambda e: e.state.lead_depth[1]},
    "scalpel": {"cut marks (points)": lambda e: _live(e.state.cuts),
                "tissue depth (cm)": lambda e: e.state.tissue_depth,
                "button depth (cm)": lambda e: e.state.button.depth},
    "excavator": {"soil in bucket (m³)": lambda e: e.state.soil,
                  "teeth depth (cm)": lambda e: e.state.depth,
                  "bucket angle (°)": lambda e: float(np.degrees(e.state.bucket_angle))},
}


def _summary(name: str, env, traces: dict[str, np.ndarray]) -> dict[str, Any]:
    s = env.state
    if name == "pencil":
        m = traces["marks (points)"]
        live = np.flatnonzero(m > 0)
        before_reset = int(m[live[-1]]) if live.size else 0
        return {"peak_marks": int(m.max()), "erased_before_reset": int(m.max()) - before_reset,
                "marks_before_reset": before_reset, "marks_at_end": int(m[-1]), "button_clicks": int(s.button.clicks),
                "resets": int(s.resets)}
    if name == "scalpel":
        c = traces["cut marks (points)"]
        return {"peak_cut_marks": int(c.max()), "cut_marks_at_end": int(c[-1]),
                "peak_tissue_depth_cm": float(traces["tissue depth (cm)"].max()), "resets": int(s.resets)}
    soil = traces["soil in bucket (m³)"]
    return {"peak_soil_m3": float(soil.max()), "soil_at_end_m3": float(soil[-1]), "entries": int(s.entries),
            "dumps": int(s.dumps), "mounds": len(s.mounds)}


def run_demo(name: str, *, frames: bool = False) -> dict[str, Any]:
    """Run ``name``'s scripted demonstration; returns the record's arrays, the probe traces, a
    summary of the environment's state and (``frames``) the replay frames."""
    from isocull.haptics.environments import demo_script
    from isocull.haptics.session import Simulation

    script = demo_script(name)
    # a firmer grip on the pen's tilt than the default, so the scripted bucket really tips past
    # the excavator's dump angle against its damping (§8.5.3)
    sim = Simulation(name, record=True, hand_rot_stiffness=120.0, hand_rot_damping=1.0)
    c0, a0 = script(0.0)
    sim.reset(c0, a0)
    probes = PROBES[name]
    traces: dict[str, list[float]] = {k: [] for k in probes}
    out_frames: list[dict[str, Any]] = []
    every = int(round(FRAME_DT / sim.device.period))
    n = int(round(script.duration / sim.device.period))
    sim.script, sim.keep = script, True
    try:
        for k in range(n):
            sim.tick()
            for label, fn in probes.items():
                traces[label].append(float(fn(sim.env)))
            if frames and k % every == 0:
                out_frames.append(sim.snapshot())
    finally:
        sim.script = None
    rec = sim.record.arrays()
    tr = {k: np.array(v) for k, v in traces.items()}
    result = {"env": name, "duration_s": float(script.duration), "record": rec, "traces": tr,
              "summary": _summary(name, sim.env, tr), "faults": int(np.count_nonzero(rec["fault"])),
              "peak_force_N": {"bottom": float(np.linalg.norm(rec["f1"], axis=1).max()),
                               "top": float(np.linalg.norm(rec["f2"], axis=1).max())}}
    if frames:
        result["frames"] = out_frames
    return result


def record_demo(name: str) -> dict[str, Any]:
    """The replay record of ``name``'s demonstration: ``{"env", "period", "frame_dt", "frames"}``."""
    r = run_demo(name, frames=True)
    return {"env": name, "period": 1e-3, "frame_dt": FRAME_DT, "frames": r["frames"]}


def main_demo(args) -> int:
    """``isocull haptics demo ENV [--plots DIR] [--json] [--record FILE]``."""
    r = run_demo(args.env, frames=bool(args.record))
    report = {"env": r["env"], "duration_s": r["duration_s"], "summary": r["summary"], "faults": r["faults"],
              "peak_force_N": r["peak_force_N"]}
    if args.plots:
        from isocull.viz.haptics import environment_figure

        t = r["record"]["t"]
        extra = {k: (t, v) for k, v in r["traces"].items()}
        report["plot"] = environment_figure(args.env, r["record"], extra, Path(args.plots) / f"haptics-{args.env}.png")
    if args.record:
        rec = {"env": args.env, "period": 1e-3, "frame_dt": FRAME_DT, "frames": r["frames"]}
        try:
            Path(args.record).write_text(json.dumps(rec))
        except OSError as e:
            print(f"error: --record = {args.record!r}: {e}", file=sys.stderr)
            return 2
        report["record"] = args.record
    if args.json:
        print(json.dumps(report, default=float))
    else:
        print(f"{args.env}: {r['duration_s']:.1f} s scripted run through the simulated pen")
        for k, v in r["summary"].items():
            print(f"  {k}: {v}")
        print(f"  peak reaction force: bottom {r['peak_force_N']['bottom']:.2f} N, top {r['peak_force_N']['top']:.2f} N; "
              f"controller faults: {r['faults']}")
        for k in ("plot", "record"):
            if k in report:
                print(f"wrote {report[k]}")
    return 0 if r["faults"] == 0 else 1
