"""``sitl fly --autopilot px4 --web --flightgear``: the page and FlightGear fed by the PX4 run.

A lockstep PX4 peer (tests/support/px4_peer.py: PX4's side of the simulator link,
armed, throttle on) flies the air-started c172 for a few seconds; the page shows the
run's time moving, mode PX4 and armed, and FlightGear's port receives FGNetFDM v24
packets (decoded with tests/bridge/flightgear/test_fdm.py's header decoder) whose
position is the page's.
"""

import math
import socket
import threading

import pytest
from fgfdm_decoder import decode
from px4_peer import Px4Peer
from web_page import PageErrors, SitlProcess, number, open_browser, readout, wait_until

sync_api = pytest.importorskip("playwright.sync_api")
FDM_BYTES = 408


def outputs(_time_usec: int) -> list[float]:
    out = [0.0] * 16
    out[4] = 0.7  # throttle (the c172's PX4 channel map, bridge/px4)
    return out


def test_the_px4_run_feeds_the_page_and_flightgear(tmp_path):
    fg = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    fg.bind(("127.0.0.1", 0))
    fg.settimeout(10.0)
    run = SitlProcess(
        "fly", "--autopilot", "px4", "--port", "0", "--air-start", "--speed", "2",
        "--duration", "30", "--lockstep-timeout", "5", "--web", "127.0.0.1:0",
        "--flightgear", f"127.0.0.1:{fg.getsockname()[1]}", cwd=tmp_path,
    )  # fmt: skip
    peer = None
    try:
        url = run.url()
        port = int(wait_until(lambda: _px4_port(run.output), 30, "PX4's port"))
        peer = Px4Peer(port, armed=True, outputs=outputs)
        peer.start()
        flying = threading.Thread(target=peer.run, kwargs={"sensors": 1_000_000}, daemon=True)
        flying.start()
        with sync_api.sync_playwright() as playwright:
            browser = open_browser(playwright, tmp_path / "profile")
            page = browser.new_page()
            errors = PageErrors(page)
            page.goto(url)
            wait_until(lambda: readout(page, "t_s") != "", 30, "a first frame")
            t0 = number(page, "t_s")
            wait_until(lambda: number(page, "t_s") > t0 + 2.0, 20, "the PX4 run's time going on")
            assert readout(page, "mode") == "PX4"
            assert readout(page, "armed") == "true"
            packet, _ = fg.recvfrom(2048)
            page_north, page_east = number(page, "north_m"), number(page, "east_m")
            browser.close()
        assert errors.errors == []
    finally:
        status = run.stop()
        if peer is not None:
            peer.close()
        fg.close()
    assert status == 0, "".join(run.output)
    assert len(packet) == FDM_BYTES
    fdm = decode(packet)
    assert fdm["version"] == 24
    assert 2079.0 - 50 < fdm["altitude"] < 2079.0 + 50  # 300 m above KAEG (1779 m)
    assert fdm["vcas"] * 1852.0 / 3600.0 == pytest.approx(44.0, abs=8.0)  # knots: ~44 m/s
    assert math.degrees(fdm["latitude"]) == pytest.approx(35.1452, abs=0.05)
    assert math.hypot(page_north, page_east) < 3000.0


def _px4_port(output: list[str]) -> int | None:
    for line in output:
        if "listening for PX4 on" in line:
            return int(line.rsplit(":", 1)[1])
    return None
