"""The ``--web`` page in a real browser (Debian's chromium, Playwright) against live runs.

A ``sitl fly`` of a square mission near KAEG (air start, --speed 10, recorded) serves
the page on an ephemeral port: the readouts (``data-telemetry``) change as the flight
goes and agree with the simulator's truth as the tlog recorded it at the frame's own
time; with --web-controls a click on RTL changes the vehicle's mode (the recording says
why: "web page"); frames come at 10-30 Hz of wall time at 10 x real time; with
``?tiles=URL`` the page asks a local tile server for the tiles about home. Then
``sitl replay FILE.tlog --web`` plays the recording: a seek moves the time and the
position to the recorded ones. Screenshots of the 2D and 3D views go to out/web/
(tests/support/web_page.py). No JavaScript error in the console, ever.
"""

import math
import time
from pathlib import Path

import numpy as np
import pytest
from web_page import (
    ARTEFACTS,
    PageErrors,
    SitlProcess,
    number,
    open_browser,
    readout,
    readouts,
    wait_until,
)

from bridge.recording.reader import load_recording
from sitl.autopilot.mission.executor import Command, MissionItem
from sitl.autopilot.mission.files import save_mission
from sitl.autopilot.mission.mission_file import MissionFile
from sitl.geodesy import LocalFrame

sync_api = pytest.importorskip("playwright.sync_api")  # (the test extra installs it)

HOME = LocalFrame(35.1452, -106.7953, 1779.0)
SIDE_M = 1500.0
KEYS = ("t_s", "alt_m", "north_m", "east_m", "heading_deg", "tas_mps")
# The page shows the truth at its frame's time; the tlog holds it every 20 ms (50 Hz):
# interpolated between two samples at 50 m/s the position is within centimetres.
POSITION_TOLERANCE_M = 0.5
HEADING_TOLERANCE_DEG = 0.5
AIRSPEED_TOLERANCE_MPS = 0.1
ROOT = Path(__file__).parents[2]
PUSH_WINDOW_S = 2.0  # wall seconds over which the page counts its frames


def waypoint(north_m: float, east_m: float, alt_m: float) -> MissionItem:
    lat, lon = HOME.to_geodetic(north_m, east_m)
    return MissionItem.waypoint(round(lat, 7), round(lon, 7), alt_m)


@pytest.fixture(scope="module")
def mission(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("web") / "square.plan"
    items = (
        waypoint(SIDE_M, 0.0, 300.0),
        waypoint(SIDE_M, SIDE_M, 300.0),
        MissionItem(Command.NAV_LOITER_UNLIM, *HOME.to_geodetic(0.0, SIDE_M), 300.0),
    )
    save_mission(path, MissionFile(items=items, home=(HOME.lat_deg, HOME.lon_deg, HOME.alt_msl_m)))
    return path


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    with sync_api.sync_playwright() as playwright:
        context = open_browser(playwright, tmp_path_factory.mktemp("chromium-profile"))
        yield context
        context.close()


TILE_PNG = bytes.fromhex(  # a 1 x 1 grey PNG
    "89504e470d0a1a0a0000000d4948445200000001000000010800000000"
    "3a7e9b550000000a49444154789c63680000008200816f6d9f2b0000000049454e44ae426082"
)


TILES_ASKED = 81  # the page's 9 x 9 tiles about home (web/src/view2d.ts)


def slippy_tile(lat_deg: float, lon_deg: float, z: int) -> tuple[int, int]:
    """The tile x, y at zoom z holding a point (OSM's slippy-map scheme, written here anew)."""
    n = 2**z
    lat = math.radians(lat_deg)
    x = (lon_deg + 180.0) / 360.0 * n
    y = (1.0 - math.asinh(math.tan(lat)) / math.pi) / 2.0 * n
    return int(x), int(y)


def tile_requests(browser, url: str) -> list[tuple[int, int, int]]:
    """The tiles a page with ?tiles=URL asks a local tile server for (z, x, y)."""
    import http.server
    import threading
    import urllib.parse

    asked: list[tuple[int, int, int]] = []

    class Tiles(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            z, x, y = self.path.strip("/").removesuffix(".png").split("/")
            asked.append((int(z), int(x), int(y)))
            self.send_response(200)
            self.send_header("Content-Type", "image/png")
            self.end_headers()
            self.wfile.write(TILE_PNG)

        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Tiles)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        template = f"http://127.0.0.1:{server.server_port}/{{z}}/{{x}}/{{y}}.png"
        page = browser.new_page()
        page.goto(url + "?tiles=" + urllib.parse.quote(template, safe=""))
        wait_until(lambda: len(asked) >= TILES_ASKED, 20, "tiles asked for")
        page.close()
    finally:
        server.shutdown()
        server.server_close()
    return list(asked)


def truth_at(recording, t_s: float) -> dict[str, float]:
    """The recorded truth at ``t_s`` [s], interpolated (north/east of HOME, alt above it)."""
    truth = recording.truth
    lat = np.interp(t_s, truth.time_s, truth.lat_deg)
    lon = np.interp(t_s, truth.time_s, truth.lon_deg)
    north, east = HOME.to_ne(float(lat), float(lon))
    return {
        "alt_m": float(np.interp(t_s, truth.time_s, truth.alt_m)) - HOME.alt_msl_m,
        "north_m": north,
        "east_m": east,
        "tas_mps": float(np.interp(t_s, truth.time_s, truth.true_airspeed_mps)),
    }


def heading_at(recording, t_s: float) -> float:
    from sitl import frames

    i = int(np.searchsorted(recording.truth.time_s, t_s))
    return math.degrees(frames.quaternion_to_euler(*recording.truth.quaternion[i])[2]) % 360.0


@pytest.fixture(scope="module")
def live_flight(mission, browser, tmp_path_factory):
    """The page of a live flight: samples of its readouts, its mode change, the tlog."""
    out = tmp_path_factory.mktemp("live")
    tlog = out / "flight.tlog"
    run = SitlProcess(
        "fly", "--mission", str(mission), "--no-mavlink", "--speed", "10", "--duration", "400",
        "--wind", "6@250", "--record", str(tlog), "--web", "127.0.0.1:0", "--web-controls", cwd=out,
    )  # fmt: skip
    try:
        url = run.url()
        page = browser.new_page()
        errors = PageErrors(page)
        page.goto(url)
        wait_until(lambda: readout(page, "t_s") != "", 30, "a first frame on the page")
        samples = []
        for _ in range(4):
            last = samples[-1]["t_s"] if samples else 0.0
            wait_until(lambda last=last: number(page, "t_s") > last + 9.0, 20, "time going on")
            samples.append(readouts(page, KEYS))
        frames = page.get_attribute("#status", "data-frames")
        wall0 = time.monotonic()
        wait_until(lambda: time.monotonic() - wall0 >= PUSH_WINDOW_S, PUSH_WINDOW_S + 1, "a wait")
        frames_per_s = (int(page.get_attribute("#status", "data-frames")) - int(frames)) / (
            time.monotonic() - wall0
        )
        tiles = tile_requests(browser, url)
        mode_before = readout(page, "mode")
        page.click('[data-mode="RTL"]')
        wait_until(lambda: readout(page, "mode") == "RTL", 10, "the mode RTL on the page")
        wait_until(lambda: page.locator("#events li").count() >= 3, 10, "events in the log")
        events = page.locator("#events").inner_text()
        ARTEFACTS.mkdir(parents=True, exist_ok=True)
        page.locator("#map-panel").screenshot(path=ARTEFACTS / "live-2d.png")
        page.locator("#view3d-panel").screenshot(path=ARTEFACTS / "live-3d.png")
        page.screenshot(path=ARTEFACTS / "live-page.png")
        page.click('[data-camera="orbit"]')
        wait_until(lambda: "active" in (page.get_attribute('[data-camera="orbit"]', "class") or ""),
                   5, "the orbit camera")  # fmt: skip
        page.locator("#view3d-panel").screenshot(path=ARTEFACTS / "live-3d-orbit.png")
        page.close()
    finally:
        status = run.stop()
    return {
        "tiles": tiles,
        "frames_per_s": frames_per_s,
        "samples": samples,
        "mode_before": mode_before,
        "events": events,
        "errors": errors.errors,
        "recording": load_recording(tlog),
        "status": status,
        "output": "".join(run.output),
        "tlog": tlog,
    }


def test_the_readouts_follow_the_flight(live_flight):
    samples = live_flight["samples"]
    times = [s["t_s"] for s in samples]
    assert times == sorted(times) and times[-1] - times[0] >= 27.0
    positions = {(round(s["north_m"]), round(s["east_m"])) for s in samples}
    assert len(positions) == len(samples)  # it moves
    assert all(250.0 < s["alt_m"] < 350.0 for s in samples)


def test_a_tile_url_fetches_the_tiles_around_home(live_flight):
    zooms = {z for z, _, _ in live_flight["tiles"]}
    assert len(zooms) == 1 and 10 <= zooms.pop() <= 16  # the zoom of a few km across
    z = live_flight["tiles"][0][0]
    home_x, home_y = slippy_tile(HOME.lat_deg, HOME.lon_deg, z)
    assert any((x, y) == (home_x, home_y) for _, x, y in live_flight["tiles"])


def test_frames_come_at_the_pages_wall_rate_at_ten_times_real_time(live_flight):
    # 20 Hz of wall time (bridge.web.service.PAGE_RATE_HZ), not 10 x 20 Hz: the 10-30
    assert 10.0 <= live_flight["frames_per_s"] <= 30.0


def test_the_readouts_agree_with_the_recorded_truth(live_flight):
    recording = live_flight["recording"]
    for sample in live_flight["samples"]:
        truth = truth_at(recording, sample["t_s"])
        for key in ("alt_m", "north_m", "east_m"):
            assert sample[key] == pytest.approx(truth[key], abs=POSITION_TOLERANCE_M), key
        assert sample["tas_mps"] == pytest.approx(truth["tas_mps"], abs=AIRSPEED_TOLERANCE_MPS)
        heading = heading_at(recording, sample["t_s"])
        error = (sample["heading_deg"] - heading + 180.0) % 360.0 - 180.0
        assert abs(error) < HEADING_TOLERANCE_DEG


def test_a_mode_button_changes_the_vehicle_mode(live_flight):
    assert live_flight["mode_before"] == "AUTO"
    modes = [e for e in live_flight["recording"].events if e.get("kind") == "mode"]
    assert any("RTL (web page)" in e["message"] for e in modes), modes
    assert "RTL (web page)" in live_flight["events"]


def test_no_javascript_error_on_the_live_page(live_flight):
    assert live_flight["errors"] == []
    assert live_flight["status"] in (0, 130), live_flight["output"]
    assert (ARTEFACTS / "live-2d.png").stat().st_size > 5_000
    assert (ARTEFACTS / "live-3d.png").stat().st_size > 5_000
    assert (ARTEFACTS / "live-3d-orbit.png").stat().st_size > 5_000


def seek(page, t_s: float) -> None:
    page.evaluate(
        "t => { const s = document.querySelector('[data-control=\"seek\"]');"
        " s.value = String(t); s.dispatchEvent(new Event('change')); }",
        t_s,
    )


@pytest.fixture(scope="module")
def playback(live_flight, browser, tmp_path_factory):
    """The live flight's tlog played in the page: what a seek, pause and speed show."""
    recording = live_flight["recording"]
    run = SitlProcess(
        "replay",
        str(live_flight["tlog"]),
        "--web",
        "127.0.0.1:0",
        cwd=tmp_path_factory.mktemp("replay"),
    )
    try:
        page = browser.new_page()
        errors = PageErrors(page)
        page.goto(run.url())
        wait_until(lambda: readout(page, "t_s") != "", 30, "a first playback frame")
        assert page.locator("#playback").is_visible()
        assert page.locator("#controls").is_hidden()  # a playback commands no vehicle
        page.click('[data-control="play"]')  # it plays from the start: pause
        wait_until(
            lambda: page.get_attribute('[data-control="play"]', "data-playing") == "false",
            10,
            "paused",
        )
        seeks = []
        for target in (0.6 * recording.duration_s, 0.2 * recording.duration_s):
            seek(page, target)
            wait_until(lambda t=target: abs(number(page, "t_s") - t) < 0.05, 10, f"seek {target}")
            seeks.append((target, readouts(page, KEYS)))
        ARTEFACTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=ARTEFACTS / "playback-page.png")
        page.select_option('[data-control="speed"]', "10")
        page.click('[data-control="play"]')
        t0 = number(page, "t_s")
        wait_until(lambda: number(page, "t_s") > t0 + 10.0, 10, "playing at 10x")
        page.close()
    finally:
        status = run.stop()
    return {"seeks": seeks, "errors": errors.errors, "status": status, "output": run.output}


def test_a_seek_moves_the_time_and_the_position_to_the_recorded_ones(playback, live_flight):
    recording = live_flight["recording"]
    (t1, first), (t2, second) = playback["seeks"]
    for target, shown in ((t1, first), (t2, second)):
        assert shown["t_s"] == pytest.approx(target, abs=0.05)
        truth = truth_at(recording, shown["t_s"])  # (the sample itself: exact)
        for key in ("alt_m", "north_m", "east_m"):
            assert shown[key] == pytest.approx(truth[key], abs=0.01), key
    assert (
        math.hypot(first["north_m"] - second["north_m"], first["east_m"] - second["east_m"]) > 200
    )


def test_no_javascript_error_in_the_playback(playback):
    assert playback["errors"] == []
    assert playback["status"] == 0, playback["output"]
