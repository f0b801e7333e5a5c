"""Command line for the haptic pen (chapters 6 and 8): ``isocull device …`` and ``isocull haptics …``.

Registered by :mod:`isocull.cli.main`; each command imports its module lazily (MuJoCo and the
controller compile only when used). Exit codes as in :mod:`isocull.cli.main`: 0 success, 1 a check
that fails (an unstable contact run, a datasheet row that neither matches nor is explained),
2 bad input.
"""

from __future__ import annotations

import argparse

__all__ = ["add_parsers", "dispatch"]

ENVIRONMENTS = ("pencil", "scalpel", "excavator")


def add_parsers(sub: argparse._SubParsersAction) -> None:
    """Add the ``device`` and ``haptics`` command groups to the top-level subparsers."""
    dev = sub.add_parser("device", help="the haptic pen as a device: its Table 8.1 datasheet")
    dsub = dev.add_subparsers(dest="device_cmd", required=True, parser_class=type(dev))
    ds = dsub.add_parser("datasheet", help="Table 8.1 for a 5-DOF Twin-Pantograph design, beside the thesis's")
    src = ds.add_mutually_exclusive_group()
    src.add_argument("--design", metavar="FILE", help="JSON design (l1, l2, l3, l6, l8, Q1, l4, …); default Table 7.6's optimum")
    src.add_argument("--study-result", metavar="FILE", help="an `isocull run … --json` result whose optimum is the design")
    ds.add_argument("--json", action="store_true")

    hap = sub.add_parser("haptics", help="the simulated haptic pen: hard contact (§8.6) and virtual environments (§8.5)")
    hsub = hap.add_subparsers(dest="haptics_cmd", required=True, parser_class=type(hap))
    co = hsub.add_parser("corner", help="§8.6 hard-contact stability test in the stiff box's corner (Figs 8.10, 8.11)")
    co.add_argument("--plots", metavar="DIR", help="write fig-8.10.png and fig-8.11.png here")
    co.add_argument("--json", action="store_true")
    co.add_argument("--gains", choices=["thesis", "too-stiff", "both"], default="both",
                    help="gain set(s) to run: the thesis's, a deliberately too stiff one, or both (default)")
    de = hsub.add_parser("demo", help="a scripted run of a virtual environment through the simulated pen")
    de.add_argument("env", choices=ENVIRONMENTS)
    de.add_argument("--plots", metavar="DIR", help="write the run's traces as a figure here")
    de.add_argument("--json", action="store_true")
    de.add_argument("--record", metavar="FILE", help="save the recorded run (JSON) for `haptics view --html`")
    vw = hsub.add_parser("view", help="a 3-D viewer in the browser: the pen follows the mouse through the simulated device")
    vw.add_argument("env", choices=ENVIRONMENTS)
    vw.add_argument("--port", type=int, default=8765, help="local port (default 8765; 0 picks a free one)")
    vw.add_argument("--no-browser", action="store_true", help="do not open a browser window")
    vw.add_argument("--record", metavar="FILE", help="with --html: a recorded run (from `haptics demo --record`); "
                                                      "without it the scripted demo is run first")
    vw.add_argument("--html", metavar="OUT", help="write a self-contained HTML replay instead of serving")


def dispatch(args: argparse.Namespace) -> int:
    """Run a ``device`` or ``haptics`` command; returns the exit code."""
    if args.cmd == "device":
        from isocull.haptics.datasheet import main_datasheet

        return main_datasheet(args)
    if args.haptics_cmd == "corner":
        from isocull.haptics.corner import main_corner

        return main_corner(args)
    if args.haptics_cmd == "demo":
        from isocull.haptics.demo import main_demo

        return main_demo(args)
    from isocull.haptics.viewer import main_view

    return main_view(args)
