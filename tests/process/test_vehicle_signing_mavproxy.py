"""MAVProxy signs with the passphrase our vehicle was started with (docs/PROTOCOL.md 3).

Two real processes on loopback: ``sitl fly --signing-key FILE`` in the air and
``mavproxy.py`` listening for it. Before MAVProxy has the key it hears the vehicle
(a receiver without a key does not check signatures) but its ``mode FBWA`` is
refused; after ``signing key PASSPHRASE`` its ``mode RTL`` is obeyed. The vehicle
prints every mode change, so once RTL is in its output the refused FBWA, sent
before it on the same link, would be there too had it been obeyed.
"""

import pytest
from clients.mavproxy_process import MAVPROXY, MavProxy
from clients.vehicle_process import SitlVehicle, free_udp_port

pytestmark = pytest.mark.skipif(MAVPROXY is None, reason="pip install MAVProxy (the test extra)")

PASSPHRASE = "sitl-bridge-signing-test"  # MAVProxy takes one word
CONNECT_TIMEOUT_S = 60.0  # wall: against hangs
STEP_TIMEOUT_S = 20.0


def test_mavproxy_is_obeyed_only_once_it_signs(tmp_path):
    key_file = tmp_path / "signing.key"
    key_file.write_text(PASSPHRASE + "\n")
    port = free_udp_port()
    proxy = MavProxy(port, tmp_path)
    try:
        with SitlVehicle(
            [
                *("--speed", "1", "--seed", "0", "--sdk", "none"),
                *("--gcs", f"udpout:127.0.0.1:{port}", "--signing-key", str(key_file)),
            ]
        ) as vehicle:
            vehicle.wait_for(r"\(signed\)", STEP_TIMEOUT_S, since=0)
            proxy.wait_for(r"online system 1", CONNECT_TIMEOUT_S)
            proxy.wait_for(r"Mode LOITER", STEP_TIMEOUT_S)
            proxy.send("mode FBWA")  # unsigned: dropped by the vehicle
            proxy.command(f"signing key {PASSPHRASE}", r"Setup signing key")
            proxy.send("mode RTL")
            vehicle.wait_for(r"-> RTL \(commanded\)", STEP_TIMEOUT_S)
            proxy.wait_for(r"Mode RTL", STEP_TIMEOUT_S)
            output = vehicle.output()
    finally:
        proxy.quit()
    assert "FBWA" not in output, output
    saved = int((tmp_path / "signing.key.timestamp").read_text())
    assert saved > 0
