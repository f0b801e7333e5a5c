"""The browser viewer (isocull.haptics.viewer): server routes, the self-contained replay, the CLI,
and the page itself in headless Chromium (Playwright's Python API with the system Chromium).

Browser tests need ``pip install 'playwright>=1.40'`` (the ``browser`` extra) and Debian's
``chromium`` package; without them they skip with the reason. ``ISOCULL_SCREENSHOT=1`` also
writes docs/figures/viewer-pencil.png.
"""

from __future__ import annotations

import argparse
import http.client
import json
import math
import os
import re
import shutil
import sys
import time
from pathlib import Path

import pytest
from browser import playwright_and_chromium

from isocull.haptics import viewer
from isocull.cli.haptics import main_view
from isocull.haptics.viewer import KinematicSimulation, ViewerServer, replay_html

ROOT = Path(__file__).resolve().parents[1]
FIGURE = ROOT / "docs" / "figures" / "viewer-pencil.png"
FLOOR = KinematicSimulation.FLOOR_Y


# ---- helpers ---------------------------------------------------------------------------------


def _request(srv: ViewerServer, method: str, path: str, body: bytes | None = None):
    conn = http.client.HTTPConnection("127.0.0.1", srv.port, timeout=10)
    try:
        headers = {"Content-Type": "application/json"} if body is not None else {}
        conn.request(method, path, body=body, headers=headers)
        r = conn.getresponse()
        return r.status, r.getheader("Content-Type") or "", r.read()
    finally:
        conn.close()


def _json(srv, method, path, obj=None, raw: bytes | None = None):
    body = raw if raw is not None else (json.dumps(obj).encode() if obj is not None else None)
    status, _, data = _request(srv, method, path, body)
    return status, json.loads(data)


def _wait(pred, timeout=5.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        v = pred()
        if v:
            return v
        time.sleep(0.02)
    return pred()


def _record(frames_n: int = 200, dt: float = 0.02) -> dict:
    """A recorded run of the kinematic stand-in: the lead goes down into the floor and draws a loop."""
    sim = KinematicSimulation("pencil")
    frames = []
    for k in range(frames_n):
        t = k * dt
        y = -1.0 - 2.75 * min(1.0, t / 1.2)
        sim.set_hand([4.0 * math.sin(1.6 * t), y, 20.0 + 3.0 * math.sin(2.3 * t)], [0.12 * math.sin(t), 1.0, 0.0], True)
        sim.advance(dt)
        frames.append(sim.snapshot())
    return {"env": "pencil", "period": 1e-3, "frame_dt": dt, "frames": frames}


@pytest.fixture
def server():
    srv = ViewerServer(KinematicSimulation("pencil"), 0).start()
    try:
        yield srv
    finally:
        srv.close()


# ---- the kinematic stand-in ------------------------------------------------------------------


def test_kinematic_simulation_follows_the_hand_and_the_floor_pushes_back():
    sim = KinematicSimulation("pencil")
    s = sim.snapshot()
    assert s["centre"] == [0.0, 0.0, 20.0] and s["t1"] == [0.0, -7.0, 20.0] and s["t2"] == [0.0, 7.0, 20.0]
    assert s["f"] == [0.0, 0.0, 0.0] and s["scene"]["box"]["lo"][1] == FLOOR
    sim.set_hand([1.0, -3.0, 21.0], None, False)  # released: the pen stays
    sim.advance(0.5)
    assert sim.snapshot()["centre"] == [0.0, 0.0, 20.0]
    sim.set_hand([1.0, -3.0, 21.0], None, True)
    sim.advance(0.5)
    s = sim.snapshot()
    assert s["centre"] == pytest.approx([1.0, -3.0, 21.0], abs=1e-6)
    depth = FLOOR - s["t1"][1]
    assert depth == pytest.approx(1.0, abs=1e-6)
    assert s["f1"] == pytest.approx([0.0, 3.0 * depth, 0.0]) and s["f"] == pytest.approx(s["f1"])
    assert s["f2"] == [0.0, 0.0, 0.0] and s["scene"]["marks"]
    sim.set_hand([0.0, -50.0, 20.0], [1.0, 0.1, 0.0], True)  # clamped to the workspace and 45° of tilt
    sim.advance(1.0)
    s = sim.snapshot()
    assert s["centre"][1] == pytest.approx(-3.75, abs=1e-6)
    assert math.degrees(math.acos(s["axis"][1])) == pytest.approx(45.0, abs=1e-3)
    json.dumps(s, allow_nan=False)
    sim.reset()
    assert sim.snapshot()["t"] == 0.0 and sim.snapshot()["scene"]["marks"] == []


# ---- the server ------------------------------------------------------------------------------


def test_get_state_and_static_files(server):
    status, snap = _json(server, "GET", "/state")
    assert status == 200
    for key in ("t", "t1", "t2", "centre", "axis", "f1", "f2", "f", "scene"):
        assert key in snap
    assert snap["env"] == "pencil" and "box" in snap["scene"]
    assert _wait(lambda: _json(server, "GET", "/state")[1]["t"] > 0.02), "the background loop does not advance"
    status, ctype, body = _request(server, "GET", "/")
    assert status == 200 and ctype.startswith("text/html") and b'id="force"' in body
    for name in ("viewer.js", "three.module.min.js"):
        status, ctype, body = _request(server, "GET", f"/static/{name}")
        assert status == 200 and ctype.startswith("text/javascript") and len(body) > 1000
    status, _, body = _request(server, "GET", "/static/three.LICENSE")
    assert status == 200 and b"MIT" in body


def test_unknown_paths_are_404(server):
    for method, path in [("GET", "/nope"), ("GET", "/static/nope.js"), ("GET", "/static/../viewer.py"),
                         ("GET", "/static/%2e%2e/viewer.py"), ("POST", "/state"), ("POST", "/nope")]:
        status, _, _ = _request(server, method, path, b"{}" if method == "POST" else None)
        assert status == 404, (method, path)


def test_post_hand_moves_the_pen_into_the_floor(server):
    status, _ = _json(server, "POST", "/hand", {"centre": [2.0, -3.5, 21.0], "axis": [0, 1, 0], "engaged": True})
    assert status == 200
    s = _wait(lambda: (lambda s: s if abs(s["centre"][1] + 3.5) < 0.01 else None)(_json(server, "GET", "/state")[1]))
    assert s, "the pen did not follow the hand"
    assert s["centre"][0] == pytest.approx(2.0, abs=0.01) and s["t1"][1] < FLOOR
    assert math.hypot(*s["f"]) == pytest.approx(3.0 * (FLOOR - s["t1"][1]), rel=1e-6) and s["f"][1] > 0
    status, s = _json(server, "POST", "/reset")
    assert status == 200 and s["centre"] == [0.0, 0.0, 20.0] and s["t"] < 0.1 and s["f"] == [0.0, 0.0, 0.0]


@pytest.mark.parametrize("raw", [b"{not json", b"[1, 2, 3]", b'{"axis": [0, 1, 0]}', b'{"centre": [1, 2]}',
                                 b'{"centre": [1, 2, "x"]}', b'{"centre": [0, 0, 20], "axis": [0, 0, 0]}',
                                 b'{"centre": [0, 0, 20], "engaged": "yes"}', b"\xff\xfe"])
def test_bad_hand_bodies_are_400(server, raw):
    status, body = _json(server, "POST", "/hand", raw=raw)
    assert status == 400 and body["error"]


def test_simulation_errors_are_reported_not_fatal():
    class Broken(KinematicSimulation):
        def advance(self, seconds):
            raise RuntimeError("boom")

    with ViewerServer(Broken("pencil"), 0).start() as srv:
        s = _wait(lambda: (lambda s: s if s["viewer"]["error"] else None)(_json(srv, "GET", "/state")[1]))
        assert s and "boom" in s["viewer"]["error"]


# ---- the self-contained replay ---------------------------------------------------------------


def _embedded_record(html: str) -> dict:
    m = re.search(r'<script type="application/json" id="isocull-record">(.*?)</script>', html, re.S)
    assert m, "no inlined record"
    return json.loads(m.group(1))


def test_replay_html_is_self_contained_and_embeds_the_frames():
    rec = _record(60)
    rec["frames"][3]["scene"]["note"] = "</script><!-- tricky"  # must not end the inlined block
    html = replay_html(rec)
    assert not re.search(r"""(?:src|href)\s*=\s*["']?\s*(?:https?:)?//""", html, re.I), "an external src/href"
    assert not re.search(r"""(?:\bfrom|\bimport)\s*\(?\s*["']https?://""", html), "an import from the network"
    assert not re.search(r"<script[^>]*\bsrc\s*=", html, re.I), "a script that is not inlined"
    assert html.count("<script") == 4  # three.js, viewer.js, the record, the boot module
    assert _embedded_record(html) == json.loads(json.dumps(rec))
    assert "export function start" in html and "isocull-three-src" in html


def test_replay_html_rejects_a_bad_record():
    for bad in ({}, {"frames": []}, {"frames": [{"t1": [0, 0]}]}, {"frames": [{"t1": [0, 0, 0], "t2": [0, 0, 0]}], "frame_dt": -1}):
        with pytest.raises(ValueError):
            replay_html(bad)


# ---- the command line ------------------------------------------------------------------------


def _args(**kw):
    base = dict(env="pencil", port=0, no_browser=True, record=None, html=None)
    base.update(kw)
    return argparse.Namespace(**base)


def test_cli_writes_the_replay(tmp_path, capsys):
    from isocull.cli.main import main

    rec_file, out = tmp_path / "run.json", tmp_path / "replay.html"
    rec_file.write_text(json.dumps(_record(30)))
    assert main(["haptics", "view", "pencil", "--record", str(rec_file), "--html", str(out)]) == 0
    assert _embedded_record(out.read_text())["frames"][-1]["t"] == pytest.approx(0.6)
    assert "30 frames" in capsys.readouterr().out


def test_cli_bad_input_names_the_option(tmp_path, capsys, monkeypatch):
    out = tmp_path / "r.html"
    missing = tmp_path / "missing.json"
    assert main_view(_args(record=str(missing), html=str(out))) == 2
    err = capsys.readouterr().err
    assert "--record" in err and str(missing) in err and "no such file" in err
    bad = tmp_path / "bad.json"
    bad.write_text("{oops")
    assert main_view(_args(record=str(bad), html=str(out))) == 2
    err = capsys.readouterr().err
    assert "--record" in err and str(bad) in err and "JSON" in err
    bad.write_text('{"frames": 3}')
    assert main_view(_args(record=str(bad), html=str(out))) == 2
    assert "not a recorded run" in capsys.readouterr().err
    good = tmp_path / "good.json"
    good.write_text(json.dumps(_record(5)))
    assert main_view(_args(record=str(good), html=str(tmp_path / "no" / "dir" / "r.html"))) == 2
    assert "--html" in capsys.readouterr().err
    assert main_view(_args(record=str(good))) == 2  # --record without --html
    assert "--record" in capsys.readouterr().err
    assert main_view(_args(port=70000)) == 2
    assert "--port" in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, "isocull.haptics.demo", None)  # the scripted demo not importable
    assert main_view(_args(html=str(out))) == 2
    err = capsys.readouterr().err
    assert "--html" in err and "record_demo" in err and not out.exists()


def test_cli_live_falls_back_to_the_kinematic_stand_in(monkeypatch, capsys):
    seen = {}
    monkeypatch.setitem(sys.modules, "isocull.haptics.sim.session", None)
    monkeypatch.setattr(viewer, "serve", lambda sim, port, open_browser: seen.update(sim=sim, port=port, ob=open_browser))
    assert main_view(_args(port=0)) == 0
    assert isinstance(seen["sim"], KinematicSimulation) and seen["ob"] is False and seen["port"] == 0
    assert "kinematic stand-in" in capsys.readouterr().err


# ---- in the browser --------------------------------------------------------------------------



@pytest.fixture(scope="module")
def browser():
    sync_playwright, exe = playwright_and_chromium()
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, headless=True,
                              args=["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-sandbox"])
        try:
            yield b
        finally:
            b.close()


class _Page:
    """A page with its console errors and uncaught exceptions collected."""

    def __init__(self, browser):
        self.page = browser.new_page(viewport={"width": 1100, "height": 700})
        self.errors: list[str] = []
        self.page.on("console", lambda m: self.errors.append(f"console.{m.type}: {m.text}") if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(f"pageerror: {e}"))

    def force(self) -> float:
        text = self.page.inner_text("#force")
        m = re.search(r"[-+]?\d+(?:\.\d+)?", text)
        assert m, f"#force has no number: {text!r}"
        return float(m.group(0))


def _screenshot(page, tmp_path: Path, name: str, figure: bool = False) -> Path:
    shot = tmp_path / name
    page.screenshot(path=str(shot))
    assert shot.stat().st_size > 10_000
    if figure and os.environ.get("ISOCULL_SCREENSHOT"):
        FIGURE.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(shot, FIGURE)
    return shot


def test_browser_replay_plays_from_a_file(browser, tmp_path):
    rec = _record(200)
    for fr in rec["frames"][1::2]:  # a frame without a scene shows the one before it
        del fr["scene"]
    html = tmp_path / "replay.html"
    html.write_text(replay_html(rec), encoding="utf-8")
    pg = _Page(browser)
    try:
        page = pg.page
        page.goto(html.as_uri())
        page.wait_for_function("window.isocull && window.isocull.ready", timeout=30_000)
        assert page.evaluate("window.isocull.mode") == "replay"
        assert page.evaluate("window.isocull.frameCount") == 200
        assert page.evaluate("window.isocull.webgl"), "no WebGL in headless Chromium"
        page.evaluate("window.isocull.seek(199)")
        page.wait_for_timeout(300)
        expected = math.hypot(*rec["frames"][199]["f"])
        assert expected > 1.0
        assert pg.force() == pytest.approx(expected, abs=2e-3)
        assert page.evaluate("window.isocull.lastSnapshot.scene.marks.length") == len(rec["frames"][198]["scene"]["marks"]) > 0
        # scrub back to the start: no contact yet
        page.evaluate("(() => { const s = document.getElementById('scrub'); s.value = '0';"
                      " s.dispatchEvent(new Event('input')); })()")
        assert pg.force() == 0.0
        page.click("#play")  # plays from frame 0
        page.wait_for_function("window.isocull.lastSnapshot.t > 0.2", timeout=10_000)
        page.click("#play")  # pause
        page.evaluate("window.isocull.seek(150)")
        _screenshot(page, tmp_path, "viewer-replay.png")
        assert pg.errors == []
    finally:
        pg.page.close()


def test_browser_live_viewer_pen_into_the_floor(browser, server, tmp_path):
    pg = _Page(browser)
    try:
        page = pg.page
        page.goto(server.url)
        page.wait_for_function("window.isocull && window.isocull.ready", timeout=30_000)
        assert page.evaluate("window.isocull.mode") == "live" and pg.force() == 0.0
        # the mouse: move over the canvas, click to grab, move, wheel down
        page.mouse.move(550, 420)
        page.mouse.click(550, 420)
        assert page.evaluate("window.isocull.hand.engaged") is True
        page.mouse.move(700, 470, steps=5)
        page.mouse.wheel(0, 150)
        page.wait_for_timeout(300)
        hand = page.evaluate("window.isocull.hand.centre")
        assert hand[0] > 0.5 and hand[1] < -1.0, hand
        assert _wait(lambda: _json(server, "GET", "/state")[1]["centre"][0] > 0.5), "the mouse did not move the pen"
        page.keyboard.press("s")  # down 0.25 cm
        assert page.evaluate("window.isocull.hand.centre[1]") == pytest.approx(hand[1] - 0.25)
        page.keyboard.down("Shift")  # shift + move tilts the pen
        page.mouse.move(760, 430, steps=4)
        page.keyboard.up("Shift")
        axis = page.evaluate("window.isocull.hand.axis")
        assert axis[1] < 0.999 and math.hypot(*axis) == pytest.approx(1.0)
        # the API: press the lead into the floor and draw a small loop
        for k in range(16):
            a = 2 * math.pi * k / 15
            y = -3.0 - 0.7 * math.sin(a / 2)  # lead 1 to 1.7 cm deep: 3 to 5 N
            page.evaluate(f"window.isocull.setHand([{2.5 * math.cos(a)}, {y}, {20 + 2.0 * math.sin(a)}], [0.15, 1, 0.1], true)")
            page.wait_for_timeout(60)
        page.wait_for_function("parseFloat(document.getElementById('force').textContent) > 1", timeout=10_000)
        page.wait_for_timeout(300)
        f = pg.force()
        snap = page.evaluate("window.isocull.lastSnapshot")
        assert f > 1.0 and snap["t1"][1] < FLOOR and snap["scene"]["marks"]
        assert f == pytest.approx(math.hypot(*snap["f"]), abs=0.5)  # the status line shows the net force
        _screenshot(page, tmp_path, "viewer-pencil.png", figure=True)
        page.click("#reset")
        page.wait_for_function("parseFloat(document.getElementById('force').textContent) === 0", timeout=10_000)
        assert page.evaluate("window.isocull.hand.engaged") is False
        assert pg.errors == []
    finally:
        pg.page.close()


def test_browser_live_viewer_on_the_simulated_pen(browser, tmp_path):
    """The real loop behind the page (MuJoCo pen, 1 kHz controller, §8.5.1 pencil): the hand pressed
    1 cm below the floor through the page's API gives a reaction force of about Kp_v × depth on the
    page's force readout, marks appear, and the page logs no errors. Screenshot saved (and, with
    ISOCULL_SCREENSHOT set, docs/figures/viewer-pencil-live.png)."""
    from isocull.haptics.sim.session import Simulation

    srv = ViewerServer(Simulation("pencil"), 0).start()
    pg = _Page(browser)
    try:
        page = pg.page
        page.goto(srv.url)
        page.wait_for_function("window.isocull && window.isocull.ready", timeout=30_000)
        for k in range(12):  # lower the pen onto the floor and write a short stroke
            page.evaluate(f"window.isocull.setHand([{0.2 * k}, {-1.0 - 0.2 * k}, 20.0], [0, 1, 0], true)")
            page.wait_for_timeout(80)
        page.wait_for_function("parseFloat(document.getElementById('force').textContent) > 0.5", timeout=15_000)
        page.wait_for_timeout(500)
        snap = page.evaluate("window.isocull.lastSnapshot")
        assert snap["t1"][1] < -9.0 and pg.force() > 0.5
        assert page.evaluate("window.isocull.lastSnapshot.scene.marks.length") > 0
        shot = _screenshot(page, tmp_path, "viewer-pencil-live.png")
        if os.environ.get("ISOCULL_SCREENSHOT"):
            shutil.copyfile(shot, FIGURE.with_name("viewer-pencil-live.png"))
        assert pg.errors == []
    finally:
        pg.page.close()
        srv.close()
