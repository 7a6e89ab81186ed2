"""bridge.ardupilot.run: the lockstep with ArduPilot's side played by tests/support/ardupilot_peer.

The runner serves in a thread of this process on an ephemeral loopback port; the
peer sends servo packets and parses the replies as SIM_JSON.cpp does.
"""

import io
import threading
from collections.abc import Iterator
from dataclasses import dataclass

import pytest
from ardupilot_peer import ArduPilotPeer, neutral

from bridge.ardupilot.codec import encode_servo_packet
from bridge.ardupilot.link import ArduPilotLink
from bridge.ardupilot.run import ArduPilotRequest, fly
from bridge.run.hooks import RunHooks
from bridge.run.stop import StopFlag
from sitl.profile.aircraft import load_aircraft
from sitl.sim.world import World

C172 = load_aircraft("c172")
DT_S = 0.004


@dataclass
class Served:
    link: ArduPilotLink
    out: io.StringIO
    worlds: list[World]
    status: list[int]


class _Hooks(RunHooks):
    def __init__(self) -> None:
        self.ready = threading.Event()
        self.link: ArduPilotLink | None = None
        self.worlds: list[World] = []

    def bound(self, link: ArduPilotLink) -> None:
        self.link = link
        self.ready.set()

    def after_step(self, world: World) -> bool:
        if not self.worlds or self.worlds[-1] is not world:
            self.worlds.append(world)
        return True


def serve(**kwargs: object) -> Iterator[Served]:
    request = ArduPilotRequest(aircraft=C172, port=0, **kwargs)  # type: ignore[arg-type]
    stop, out, hooks, status = StopFlag(), io.StringIO(), _Hooks(), []
    thread = threading.Thread(target=lambda: status.append(fly(request, out, stop, hooks)))
    thread.start()
    try:
        assert hooks.ready.wait(30.0)
        assert hooks.link is not None
        yield Served(hooks.link, out, hooks.worlds, status)
    finally:
        stop.signal = 15
        thread.join(30.0)
    assert status == [0], out.getvalue()


@pytest.fixture
def served() -> Iterator[Served]:
    yield from serve()


@pytest.fixture
def peer(served: Served) -> Iterator[ArduPilotPeer]:
    p = ArduPilotPeer(served.link.port)
    yield p
    p.close()


def test_each_new_frame_is_one_physics_step(served: Served, peer: ArduPilotPeer) -> None:
    peer.step(neutral())  # (a first step slower than 1 s, compiling, is resent: answered twice)
    while peer.receive(0.3) is not None:  # drop a second answer to a resent first frame
        pass
    stats = served.link.stats
    before = (stats.packets, stats.replies, stats.repeated)
    start_s = peer.log.states[-1]["timestamp"]
    times = [peer.step(neutral())["timestamp"] for _ in range(50)]
    assert times == pytest.approx([start_s + DT_S * (k + 1) for k in range(50)], abs=1e-12)
    assert start_s == pytest.approx(DT_S)
    assert (stats.packets - before[0], stats.replies - before[1]) == (50, 50)
    assert stats.repeated == before[2] and stats.missed == 0
    assert peer.log.unparsed == 0


def test_at_rest_the_accelerometer_reads_gravity(peer: ArduPilotPeer) -> None:
    state = peer.step(neutral())
    _, ay, az = state["imu.accel_body"]  # type: ignore[misc]
    # KAEG: g at 35 deg and 1.8 km, the c172 a little nose-up on its wheels
    assert az == pytest.approx(-9.79, abs=0.05)
    assert abs(ay) < 1e-6
    assert state["position"][2] == pytest.approx(-1.2, abs=0.3)  # type: ignore[index]  (CG above the field)


def test_throttle_pulses_drive_the_aircraft(peer: ArduPilotPeer) -> None:
    speeds = []
    for _ in range(2):  # 2 x 3 s at full throttle: the take-off roll speeds up
        for _ in range(750):
            state = peer.step(neutral(throttle_us=2000))
        v = state["velocity"]
        speeds.append((v[0] ** 2 + v[1] ** 2) ** 0.5)  # type: ignore[index]
    assert 0.5 < speeds[0] < speeds[1]
    assert speeds[1] > 2.0


def test_a_repeated_frame_is_answered_without_a_step(served: Served, peer: ArduPilotPeer) -> None:
    for _ in range(10):
        peer.step(neutral())
    peer.frame_count -= 1  # ArduPilot lost our answer: the same frame again
    again = peer.step(neutral(throttle_us=2000))
    assert again["timestamp"] == pytest.approx(10 * DT_S)
    assert served.link.stats.repeated == 1
    assert peer.step(neutral())["timestamp"] == pytest.approx(11 * DT_S)


def test_a_frame_gap_is_counted_and_stepped_once(served: Served, peer: ArduPilotPeer) -> None:
    peer.step(neutral())
    peer.frame_count += 5
    assert peer.step(neutral())["timestamp"] == pytest.approx(2 * DT_S)
    assert served.link.stats.missed == 5


def test_a_frame_count_going_down_resets_the_vehicle(served: Served, peer: ArduPilotPeer) -> None:
    for _ in range(300):
        last = peer.step(neutral(throttle_us=2000))
    assert last["timestamp"] == pytest.approx(1.2)
    peer.frame_count = 0  # ArduPilot restarted with the same socket
    first = peer.step(neutral())
    assert first["timestamp"] == pytest.approx(DT_S)
    assert first["position"] == pytest.approx(peer.log.states[0]["position"], abs=1e-3)
    assert served.link.stats.restarts == 1
    peer.step(neutral())  # (the runner's hook sees the world after it answered)
    assert len(served.worlds) == 2
    assert "ArduPilot restarted" in served.out.getvalue()


def test_one_autopilot_at_a_time_and_a_silent_one_is_replaced() -> None:
    for served in serve(takeover_s=0.5):
        first = ArduPilotPeer(served.link.port)
        second = ArduPilotPeer(served.link.port)
        try:
            for _ in range(5):
                first.step(neutral())
            second.send(neutral())
            assert second.receive(0.2) is None  # refused while the first one lives
            assert served.link.stats.refused >= 1
            assert first.step(neutral())["timestamp"] == pytest.approx(6 * DT_S)
            # the first goes quiet for longer than takeover_s: the second is the autopilot
            state = second.step(neutral(), timeout_s=5.0)
            assert state["timestamp"] == pytest.approx(DT_S)  # a new autopilot: reset
            assert served.link.stats.autopilots == 2
            assert served.link.stats.restarts == 1
        finally:
            first.close()
            second.close()


def test_bad_datagrams_are_counted_and_dropped(served: Served, peer: ArduPilotPeer) -> None:
    peer.step(neutral())
    peer.send_raw(b"hello")
    peer.send_raw(bytes(40))  # 40 bytes, magic 0
    peer.send_raw(encode_servo_packet(1, neutral())[:-1])
    assert peer.receive(0.3) is None
    stats = served.link.stats
    assert (stats.wrong_size, stats.wrong_magic) == (2, 1)
    assert peer.step(neutral())["timestamp"] == pytest.approx(2 * DT_S)


def test_pulses_out_of_range_are_refused_and_controls_held(
    served: Served, peer: ArduPilotPeer
) -> None:
    for _ in range(250):
        peer.step(neutral(throttle_us=2000))
    bad = list(neutral(throttle_us=2000))
    bad[2] = 65535
    state = peer.step(tuple(bad))
    assert state["timestamp"] == pytest.approx(251 * DT_S)  # stepped, with the held controls
    assert served.link.stats.rejected_pwm == 1
    assert "pulses out of range" in served.out.getvalue()


def test_32_output_packets_fly_the_same(served: Served) -> None:
    peer = ArduPilotPeer(served.link.port, channels=32)
    try:
        state = peer.step(neutral(32))
        assert state["timestamp"] == pytest.approx(DT_S)
    finally:
        peer.close()
