"""A 3-D browser viewer for the simulated haptic pen (thesis §8.5: virtual pencil, scalpel, excavator).

``isocull haptics view ENV`` serves a page on 127.0.0.1 (standard library only:
:class:`http.server.ThreadingHTTPServer`) that draws the pen, its virtual environment and the
reaction force, and lets the mouse act as the user's hand: the hand target follows the cursor in
the horizontal plane, the wheel (or W/S) moves it vertically, shift+move tilts the pen and a click
grabs/releases it. A background thread advances the simulation in real time, 10 ms (ten cycles of
the 1 kHz device/controller loop) at a time, under a lock shared with the request handlers.

``isocull haptics view ENV --html OUT [--record FILE]`` instead writes a *self-contained* HTML
replay of a recorded run (three.js, the viewer script and the frames inlined; it needs no server
and no network).

Routes: ``GET /`` the page, ``GET /static/NAME`` the vendored files, ``GET /state`` the JSON
snapshot, ``POST /hand`` ``{"centre": [x, y, z], "axis": [..] | null, "engaged": bool}``,
``POST /reset``. Units cm, s, N; the base frame's y axis is vertical (up).

The page uses three.js r170 (npm ``three@0.170.0``, ``build/three.module.min.js``, MIT licence in
``static/three.LICENSE``), vendored under ``static/``: the last release whose module build is one
file, which keeps the inlined replay simple.

:class:`KinematicSimulation` is a stand-in with the :class:`Simulation` interface (the pen follows
the hand target; a floor at y = −9 cm pushes back at 3 N/cm), used by the tests and as a fallback
while :mod:`isocull.haptics.loop` is not importable. The command line (``isocull haptics view``)
is :mod:`isocull.cli.haptics`.
"""

from __future__ import annotations

import json
import math
import threading
import time
import webbrowser
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any, Protocol, Sequence

import numpy as np


__all__ = ["THREE_VERSION", "KinematicSimulation", "Simulation", "ViewerServer", "check_record", "make_server",
           "parse_hand", "replay_html", "serve"]

THREE_VERSION = "0.170.0"  #: the vendored three.js (npm ``three@0.170.0``, r170)
STATIC_DIR = Path(__file__).with_name("static")
_STATIC_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
                 ".LICENSE": "text/plain; charset=utf-8", ".txt": "text/plain; charset=utf-8"}
_MAX_BODY = 64 * 1024
_CHUNK = 0.010  # s of simulated time per background step: 10 cycles of the 1 kHz loop
_BOOT_BEGIN, _BOOT_END = "<!--BOOT-->", "<!--/BOOT-->"

HOME = (0.0, 0.0, 20.0)  # pen centre at home (cm); the pen vertical, tips at y = ∓HALF_LENGTH
HALF_LENGTH = 7.0  # centre to tip (cm)
WORKSPACE = (6.0, 3.75, 3.75)  # the device's workspace for the centre: HOME ± these (cm)


class Simulation(Protocol):
    """What the viewer drives: the simulated device + controller + virtual environment."""

    env_name: str

    def set_hand(self, centre: Sequence[float], axis: Sequence[float] | None, engaged: bool) -> None:
        """The hand's target pose (a spring-damper drags the pen there while ``engaged``)."""

    def advance(self, seconds: float) -> None:
        """Run the 1 kHz device+controller loop for ``seconds`` of simulated time."""

    def snapshot(self) -> dict:
        """JSON-able state: t, t1, t2, centre, axis, f1, f2, f, scene."""

    def reset(self) -> None:
        """Back to home, time zero, environment as new."""


# ---------------------------------------------------------------------------------------------
# the kinematic stand-in
# ---------------------------------------------------------------------------------------------


class KinematicSimulation:
    """Stand-in simulation: the pen follows the hand target; a floor at y = −9 cm pushes back.

    While ``engaged`` the pen's centre and axis approach the target with a 20 ms first-order lag
    (clamped to the device workspace, HOME ± (6, 3.75, 3.75) cm, and to 45° of tilt); released,
    the pen stays where it is. Each tip below the floor feels ``3 N/cm × depth`` upwards; the lead
    (bottom tip t1) leaves a mark on the floor while it touches it (pencil). No dynamics.
    """

    FLOOR_Y = -9.0
    STIFFNESS = 3.0  # N/cm
    TAU = 0.02  # s
    MAX_TILT = math.radians(45.0)
    MAX_MARKS = 4000

    def __init__(self, env_name: str = "pencil"):
        self.env_name = env_name
        self.reset()

    def reset(self) -> None:
        self.t = 0.0
        self.centre = np.array(HOME, dtype=float)
        self.axis = np.array([0.0, 1.0, 0.0])
        self.target_centre = self.centre.copy()
        self.target_axis = self.axis.copy()
        self.engaged = False
        self.marks: list[list[float]] = []

    def set_hand(self, centre, axis, engaged) -> None:
        c = np.asarray(centre, dtype=float).reshape(3)
        lo = np.array(HOME) - WORKSPACE
        hi = np.array(HOME) + WORKSPACE
        self.target_centre = np.clip(c, lo, hi)
        if axis is not None:
            a = np.asarray(axis, dtype=float).reshape(3)
            n = float(np.linalg.norm(a))
            if n > 1e-9:
                a = a / n
                if a[1] < 0:
                    a = -a
                tilt = math.acos(min(1.0, a[1]))
                if tilt > self.MAX_TILT:  # keep the direction, limit the tilt
                    h = math.hypot(a[0], a[2])
                    s = math.sin(self.MAX_TILT) / h
                    a = np.array([a[0] * s, math.cos(self.MAX_TILT), a[2] * s])
                self.target_axis = a
        self.engaged = bool(engaged)

    def tips(self) -> tuple[np.ndarray, np.ndarray]:
        return self.centre - HALF_LENGTH * self.axis, self.centre + HALF_LENGTH * self.axis

    def _forces(self) -> tuple[np.ndarray, np.ndarray]:
        out = []
        for tip in self.tips():
            depth = self.FLOOR_Y - tip[1]
            out.append(np.array([0.0, self.STIFFNESS * depth, 0.0]) if depth > 0 else np.zeros(3))
        return out[0], out[1]

    def advance(self, seconds: float) -> None:
        seconds = float(seconds)
        if not seconds > 0:
            return
        if self.engaged:
            k = 1.0 - math.exp(-seconds / self.TAU)
            self.centre = self.centre + k * (self.target_centre - self.centre)
            a = self.axis + k * (self.target_axis - self.axis)
            self.axis = a / np.linalg.norm(a)
        self.t += seconds
        t1, _ = self.tips()
        if t1[1] < self.FLOOR_Y:
            mark = [float(t1[0]), self.FLOOR_Y, float(t1[2])]
            if not self.marks or math.dist(mark, self.marks[-1]) > 0.05:
                self.marks.append(mark)
                del self.marks[: max(0, len(self.marks) - self.MAX_MARKS)]

    def scene(self) -> dict:
        return {"box": {"lo": [-8.0, self.FLOOR_Y, 12.0], "hi": [8.0, 12.0, 28.0]},
                "marks": [list(m) for m in self.marks], "kinematic": True}

    def snapshot(self) -> dict:
        t1, t2 = self.tips()
        f1, f2 = self._forces()
        return {"t": self.t, "t1": t1.tolist(), "t2": t2.tolist(), "centre": self.centre.tolist(),
                "axis": self.axis.tolist(), "f1": f1.tolist(), "f2": f2.tolist(), "f": (f1 + f2).tolist(),
                "engaged": self.engaged, "scene": self.scene()}


# ---------------------------------------------------------------------------------------------
# the server
# ---------------------------------------------------------------------------------------------


def _vector(body: dict, key: str, *, allow_none: bool) -> list[float] | None:
    v = body.get(key)
    if v is None:
        if allow_none:
            return None
        raise ValueError(f"{key!r} is required: [x, y, z] in cm")
    if not isinstance(v, list) or len(v) != 3 or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v):
        raise ValueError(f"{key!r} must be three finite numbers, got {v!r}")
    return [float(x) for x in v]


def parse_hand(raw: bytes) -> tuple[list[float], list[float] | None, bool]:
    """Validate a ``POST /hand`` body; raises ValueError with the reason."""
    try:
        body = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"body is not valid JSON: {exc}") from None
    if not isinstance(body, dict):
        raise ValueError("body must be a JSON object {centre, axis, engaged}")
    centre = _vector(body, "centre", allow_none=False)
    axis = _vector(body, "axis", allow_none=True)
    if axis is not None and math.hypot(*axis) < 1e-9:
        raise ValueError("'axis' must not be the zero vector")
    engaged = body.get("engaged", True)
    if not isinstance(engaged, bool):
        raise ValueError(f"'engaged' must be true or false, got {engaged!r}")
    return centre, axis, engaged


class ViewerServer:
    """The viewer's HTTP server and real-time stepping thread around one simulation.

    ``start()`` runs both in daemon threads (for tests and embedding); :func:`serve` blocks.
    ``url`` is ``http://127.0.0.1:PORT/``. Use as a context manager or call ``close()``.
    """

    def __init__(self, sim: Simulation, port: int = 8765, *, chunk: float = _CHUNK):
        self.sim = sim
        self.lock = threading.Lock()
        self.chunk = float(chunk)
        self.error: str | None = None
        self.realtime = 1.0  # simulated / wall time over the last second
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        handler = type("_BoundHandler", (_Handler,), {"app": self})
        self.httpd = ThreadingHTTPServer(("127.0.0.1", int(port)), handler)
        self.httpd.daemon_threads = True
        self.port = self.httpd.server_address[1]
        self.url = f"http://127.0.0.1:{self.port}/"

    # -- the stepping loop ----------------------------------------------------------------
    def _run_sim(self) -> None:
        nxt = time.monotonic()
        window_t, window_sim = nxt, 0.0
        while not self._stop.is_set():
            nxt += self.chunk
            if self.error is None:
                try:
                    with self.lock:
                        self.sim.advance(self.chunk)
                    window_sim += self.chunk
                except Exception as exc:  # keep serving; the page shows it
                    self.error = f"simulation stopped: {type(exc).__name__}: {exc}"
            now = time.monotonic()
            if now - window_t >= 1.0:
                self.realtime, window_t, window_sim = window_sim / (now - window_t), now, 0.0
            if now - nxt > 0.1:  # fell behind (a slow simulation): drop the debt, don't race
                nxt = now
            self._stop.wait(max(0.0, nxt - now))

    def state(self) -> dict:
        with self.lock:
            snap = dict(self.sim.snapshot())
        snap.setdefault("env", getattr(self.sim, "env_name", ""))
        snap["viewer"] = {"realtime": round(self.realtime, 3), "error": self.error, "period": self.chunk}
        return snap

    def start(self) -> "ViewerServer":
        for target in (self._run_sim, self.httpd.serve_forever):
            th = threading.Thread(target=target, daemon=True, name=f"isocull-viewer-{target.__name__}")
            th.start()
            self._threads.append(th)
        return self

    def close(self) -> None:
        self._stop.set()
        if any(t.name.endswith("serve_forever") for t in self._threads):
            self.httpd.shutdown()
        for th in self._threads:
            th.join(timeout=5)
        self._threads.clear()
        self.httpd.server_close()

    def __enter__(self) -> "ViewerServer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class _Handler(BaseHTTPRequestHandler):
    app: ViewerServer
    server_version = "isocull-viewer"

    def log_message(self, format: str, *args: Any) -> None:  # quiet
        pass

    def _send(self, status: int, body: bytes, ctype: str) -> None:
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _json(self, status: int, obj: Any) -> None:
        self._send(status, json.dumps(obj, allow_nan=False).encode(), "application/json")

    def _not_found(self) -> None:
        self._json(HTTPStatus.NOT_FOUND, {"error": f"no such path: {self.path}"})

    def do_GET(self) -> None:
        path = self.path.split("?", 1)[0]
        if path in ("/", "/index.html"):
            self._send(HTTPStatus.OK, (STATIC_DIR / "index.html").read_bytes(), _STATIC_TYPES[".html"])
        elif path == "/state":
            try:
                self._json(HTTPStatus.OK, self.app.state())
            except ValueError as exc:  # a NaN in the snapshot
                self._json(HTTPStatus.INTERNAL_SERVER_ERROR, {"error": str(exc)})
        elif path.startswith("/static/"):
            name = path[len("/static/"):]
            f = STATIC_DIR / name
            if "/" in name or "\\" in name or name.startswith(".") or not f.is_file():
                return self._not_found()
            ctype = _STATIC_TYPES.get(f.suffix, "application/octet-stream")
            self._send(HTTPStatus.OK, f.read_bytes(), ctype)
        else:
            self._not_found()

    do_HEAD = do_GET

    def do_POST(self) -> None:
        path = self.path.split("?", 1)[0]
        if path not in ("/hand", "/reset"):
            return self._not_found()
        try:
            n = int(self.headers.get("Content-Length") or 0)
        except ValueError:
            return self._json(HTTPStatus.BAD_REQUEST, {"error": "bad Content-Length"})
        if n > _MAX_BODY:
            return self._json(HTTPStatus.REQUEST_ENTITY_TOO_LARGE, {"error": f"body over {_MAX_BODY} bytes"})
        raw = self.rfile.read(n) if n > 0 else b""
        if path == "/reset":
            with self.app.lock:
                self.app.sim.reset()
            self.app.error = None
            return self._json(HTTPStatus.OK, self.app.state())
        try:
            centre, axis, engaged = parse_hand(raw)
        except ValueError as exc:
            return self._json(HTTPStatus.BAD_REQUEST, {"error": str(exc)})
        with self.app.lock:
            self.app.sim.set_hand(centre, axis, engaged)
        self._json(HTTPStatus.OK, self.app.state())


def make_server(sim: Simulation, port: int = 0) -> ViewerServer:
    """A :class:`ViewerServer` bound to 127.0.0.1:``port`` (0: a free one), not yet started."""
    return ViewerServer(sim, port)


def serve(sim: Simulation, port: int = 8765, open_browser: bool = True) -> None:
    """Serve the live viewer for ``sim`` on http://127.0.0.1:PORT/ until Ctrl-C."""
    with ViewerServer(sim, port) as srv:
        srv.start()
        print(f"isocull viewer ({getattr(sim, 'env_name', '?')}): {srv.url}  (Ctrl-C to stop)", flush=True)
        if open_browser:
            webbrowser.open(srv.url)
        try:
            while True:
                time.sleep(0.5)
        except KeyboardInterrupt:
            print("stopped", flush=True)


# ---------------------------------------------------------------------------------------------
# the self-contained replay
# ---------------------------------------------------------------------------------------------


def check_record(record: Any) -> None:
    """Check a recorded run's shape ``{env, period, frame_dt, frames: [{t1, t2, …}, …]}``; raises ValueError."""
    if not isinstance(record, dict):
        raise ValueError("a record is a JSON object {env, period, frame_dt, frames}")
    frames = record.get("frames")
    if not isinstance(frames, list) or not frames:
        raise ValueError("'frames' must be a non-empty list of snapshots")
    for i, fr in enumerate(frames):
        if not isinstance(fr, dict):
            raise ValueError(f"frames[{i}] is not an object")
        for key in ("t1", "t2"):
            v = fr.get(key)
            if not isinstance(v, list) or len(v) != 3:
                raise ValueError(f"frames[{i}].{key} must be [x, y, z]")
    dt = record.get("frame_dt")
    if dt is not None and not (isinstance(dt, (int, float)) and dt > 0):
        raise ValueError(f"'frame_dt' must be a positive number, got {dt!r}")


def _inline_safe(text: str, what: str) -> str:
    if "</script" in text.lower():
        raise ValueError(f"{what} contains '</script' and cannot be inlined")
    return text


def replay_html(record: dict) -> str:
    """A self-contained HTML page that plays ``record`` (three.js, viewer.js and frames inlined).

    ``record`` is ``{"env", "period", "frame_dt", "frames": [snapshot, ...]}`` as written by
    ``isocull haptics demo ENV --record FILE``. The page needs neither a server nor the network.
    """
    check_record(record)
    page = (STATIC_DIR / "index.html").read_text(encoding="utf-8")
    three = _inline_safe((STATIC_DIR / "three.module.min.js").read_text(encoding="utf-8"), "three.js")
    viewer = _inline_safe((STATIC_DIR / "viewer.js").read_text(encoding="utf-8"), "viewer.js")
    data = json.dumps(record, separators=(",", ":"), allow_nan=False)
    data = data.replace("</", "<\\/").replace("<!--", "<\\u0021--")  # still valid JSON
    boot = (
        '<script type="text/plain" id="isocull-three-src">' + three + "</script>\n"
        '<script type="text/plain" id="isocull-viewer-src">' + viewer + "</script>\n"
        '<script type="application/json" id="isocull-record">' + data + "</script>\n"
        '<script type="module">\n'
        "const text = (id) => document.getElementById(id).textContent;\n"
        "const load = (id) => import(URL.createObjectURL(new Blob([text(id)], {type: 'text/javascript'})));\n"
        "const THREE = await load('isocull-three-src');\n"
        "const viewer = await load('isocull-viewer-src');\n"
        "viewer.start(THREE, {mode: 'replay', record: JSON.parse(text('isocull-record'))});\n"
        "</script>"
    )
    title = f"isocull · {record.get('env', 'replay')} replay"
    page = page.replace("<title>isocull haptic pen</title>", f"<title>{_html_escape(title)}</title>")
    i, j = page.index(_BOOT_BEGIN), page.index(_BOOT_END) + len(_BOOT_END)
    return page[:i] + boot + page[j:]


def _html_escape(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
