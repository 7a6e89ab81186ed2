"""``sitl fly --autopilot ardupilot`` as a real process, flown by tests/support/ardupilot_peer.

The peer speaks ArduPilot's side over loopback UDP on an ephemeral port (servo
packets of 40 bytes, replies parsed as SIM_JSON.cpp does); the simulator is the
command a user types.
"""

import re
import signal
import subprocess
import sys

import pytest
from ardupilot_peer import ArduPilotPeer, neutral
from tlog_end import recorded_until_s

PROCESS_TIMEOUT_S = 120.0  # (a guard against a hang, not a speed test)
DT_S = 0.004


class Sim:
    def __init__(self, *args: str) -> None:
        cmd = [sys.executable, "-m", "bridge.cli", "fly", "--autopilot", "ardupilot"]
        self.proc = subprocess.Popen(
            [*cmd, "--port", "0", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        assert self.proc.stdout is not None
        first = self.proc.stdout.readline()
        match = re.search(r"servo packets on UDP 127\.0\.0\.1:(\d+)", first)
        assert match, first + self.proc.stderr.read()  # type: ignore[union-attr]
        self.port = int(match.group(1))

    def finish(self) -> tuple[int, str, str]:
        out, err = self.proc.communicate(timeout=PROCESS_TIMEOUT_S)
        return self.proc.returncode, out, err

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate()


def stats(output: str) -> dict[str, int]:
    line = next(x for x in output.splitlines() if x.startswith("sitl: stats"))
    return {k: int(v) for k, v in re.findall(r"(\w+)=(\d+)", line)}


@pytest.fixture
def sim_factory():
    sims: list[Sim] = []

    def make(*args: str) -> Sim:
        sims.append(Sim(*args))
        return sims[-1]

    yield make
    for s in sims:
        s.kill()


def test_a_session_lockstep_to_its_duration_then_a_clean_exit(sim_factory, tmp_path) -> None:
    record = tmp_path / "ardupilot.tlog"
    sim = sim_factory("--duration", "2", "--record", str(record))
    peer = ArduPilotPeer(sim.port)
    try:
        times = [peer.step(neutral(throttle_us=1800))["timestamp"] for _ in range(500)]
    finally:
        peer.close()
    assert times[-1] == pytest.approx(2.0)
    status, out, err = sim.finish()
    assert status == 0, out + err
    assert "duration reached at t = 2.000 s" in out
    counts = stats(out)
    assert counts["replies"] == counts["packets"] >= 500
    assert counts["wrong_size"] == counts["refused"] == 0
    assert "throttle=0.8000" in out  # the last pulses' controls: (1800 - 1000) / 1000
    assert recorded_until_s(record) == pytest.approx(2.0 - DT_S)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_ends_the_run_with_its_stats(sim_factory, signum) -> None:
    sim = sim_factory()
    peer = ArduPilotPeer(sim.port)
    try:
        for _ in range(100):
            peer.step(neutral())
        sim.proc.send_signal(signum)
        status, out, err = sim.finish()
    finally:
        peer.close()
    assert status == 0, out + err
    assert "Traceback" not in err
    assert "run ended" in out
    assert stats(out)["packets"] >= 100


def test_options_of_other_autopilots_are_refused() -> None:
    for option in (["--device", "/dev/null"], ["--lockstep-timeout", "1"], ["--wind", "5@270"]):
        done = subprocess.run(
            [sys.executable, "-m", "bridge.cli", "fly", "--autopilot", "ardupilot", *option],
            capture_output=True,
            text=True,
            timeout=PROCESS_TIMEOUT_S,
        )
        assert done.returncode == 2, done.stdout + done.stderr
        assert "not with --autopilot ardupilot" in done.stderr
