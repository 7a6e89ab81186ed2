"""``sitl fly --autopilot ardupilot --web --flightgear``: the page and FlightGear fed by the
ArduPilot run.

The ArduPilot peer (tests/support/ardupilot_peer.py: ArduPilot's side of the JSON link)
flies the air-started c172 at cruise throttle; the page shows the run's time moving and
the mode ArduPilot (the JSON link carries no mode), and FlightGear's port receives
FGNetFDM v24 packets (tests/support/fgfdm_decoder.py, from net_fdm.hxx's field list)
whose position is near the page's.
"""

import math
import re
import socket
import threading

import pytest
from ardupilot_peer import ArduPilotPeer, neutral
from fgfdm_decoder import decode
from web_page import PageErrors, SitlProcess, number, open_browser, readout, wait_until

sync_api = pytest.importorskip("playwright.sync_api")
FDM_BYTES = 408
PORT_LINE = re.compile(r"servo packets on UDP 127\.0\.0\.1:(\d+)")
CRUISE_THROTTLE_US = 1750  # SERVO3 of missions/ardupilot/c172.parm: 1000-2000 us


def test_the_ardupilot_run_feeds_the_page_and_flightgear(tmp_path):
    fg = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    fg.bind(("127.0.0.1", 0))
    fg.settimeout(10.0)
    run = SitlProcess(
        "fly", "--autopilot", "ardupilot", "--port", "0", "--air-start", "--speed", "2",
        "--duration", "30", "--web", "127.0.0.1:0",
        "--flightgear", f"127.0.0.1:{fg.getsockname()[1]}", cwd=tmp_path,
    )  # fmt: skip
    flying = threading.Event()
    peer = None
    try:
        url = run.url()
        port = int(wait_until(lambda: _port(run.output), 30, "the JSON link's port"))
        peer = ArduPilotPeer(port)
        pwm = neutral(throttle_us=CRUISE_THROTTLE_US)

        def fly() -> None:
            while not flying.is_set():
                try:
                    peer.step(pwm)
                except (TimeoutError, OSError):
                    return

        stepper = threading.Thread(target=fly, daemon=True)
        stepper.start()
        with sync_api.sync_playwright() as playwright:
            browser = open_browser(playwright, tmp_path / "profile")
            page = browser.new_page()
            errors = PageErrors(page)
            page.goto(url)
            wait_until(lambda: readout(page, "t_s") != "", 30, "a first frame")
            t0 = number(page, "t_s")
            wait_until(lambda: number(page, "t_s") > t0 + 2.0, 20, "the ArduPilot run's time")
            assert readout(page, "mode") == "ArduPilot"
            packet, _ = fg.recvfrom(2048)
            page_north, page_east = number(page, "north_m"), number(page, "east_m")
            browser.close()
        assert errors.errors == []
    finally:
        flying.set()
        status = run.stop()
        if peer is not None:
            peer.close()
        fg.close()
    assert status == 0, "".join(run.output)
    assert len(packet) == FDM_BYTES
    fdm = decode(packet)
    assert fdm["version"] == 24
    assert math.degrees(fdm["latitude"]) == pytest.approx(35.1452, abs=0.05)  # near KAEG
    assert math.hypot(page_north, page_east) < 3000.0


def _port(output: list[str]) -> int | None:
    for line in output:
        if (match := PORT_LINE.search(line)) is not None:
            return int(match.group(1))
    return None
