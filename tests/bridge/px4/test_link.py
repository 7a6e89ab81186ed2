"""The PX4 simulator link: units, rates, lockstep, channel map, robustness.

``sitl fly --autopilot px4`` runs as a real subprocess on an ephemeral port, flown
by tests/support/px4_peer.py, which speaks PX4's side with pymavlink.
"""

import itertools
import math
import os
import re
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from px4_peer import PtyStream, Px4Peer
from tlog_end import recorded_until_s

from bridge.px4.hil_messages import UNKNOWN_U16, HilSensorFields, SensorLatch, hil_gps, hil_sensor
from bridge.px4.run import FlyRequest, build_world, speed_factor
from sitl.profile.actuators import (
    ActuatorFunction,
    ActuatorMap,
    NonFiniteControlsError,
    controls_from_channels,
)
from sitl.profile.aircraft import AircraftProfileError, load_aircraft, parse_profile
from sitl.sensors import AccelReading, BaroReading, GpsFixType, GpsReading, GyroReading

pytestmark = pytest.mark.process  # a `sitl fly --autopilot px4` process and a PX4 peer

FIELD_M = 1779.0
PROCESS_TIMEOUT_S = 120.0


def isa_pressure_hpa(alt_m: float) -> float:
    return 1013.25 * (1.0 - 0.0065 * alt_m / 288.15) ** 5.255877


def px4_outputs(roll: float = 0.0, pitch: float = 0.0, yaw: float = 0.0, thrust: float = 0.0):
    """What PX4 1030's allocation outputs for normalised roll/pitch/yaw torque commands.

    CA_SV_CS0_TRQ_R -0.5 (left aileron, ch 5), CS1 +0.5 (right, ch 6), CS2 TRQ_P 1
    (elevator, ch 7), CS3 TRQ_Y 1 (rudder, ch 2), motor on ch 4.
    """
    out = [0.0] * 16
    out[2], out[4], out[5], out[6], out[7] = yaw, thrust, -roll, roll, pitch
    return out


class Sim:
    def __init__(self, *args: str) -> None:
        cmd = [sys.executable, "-m", "bridge.cli", "fly", "--autopilot", "px4", "--port", "0"]
        env = {k: v for k, v in os.environ.items() if k != "PX4_SIM_SPEED_FACTOR"}
        self.proc = subprocess.Popen(
            [*cmd, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
        )
        assert self.proc.stdout is not None
        first = self.proc.stdout.readline()
        match = re.search(r"listening for PX4 on 127\.0\.0\.1:(\d+)", first)
        assert match, first
        self.port = int(match.group(1))

    def finish(self) -> tuple[int, str]:
        status, out, err = self.finish_apart()
        return status, out + err

    def finish_apart(self) -> tuple[int, str, str]:
        """Wait for the end: status, stdout, stderr."""
        out, err = self.proc.communicate(timeout=PROCESS_TIMEOUT_S)
        return self.proc.returncode, out, err

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate()


def stats(output: str) -> dict[str, int]:
    line = next(x for x in output.splitlines() if x.startswith("sitl: stats"))
    return {k: int(v) for k, v in re.findall(r"(\w+)=(\d+)", line)}


def last_controls(output: str) -> dict[str, float]:
    line = next(x for x in output.splitlines() if "last controls" in x)
    return {k: float(v) for k, v in re.findall(r"(aileron|elevator|rudder|throttle)=(\S+)", line)}


@pytest.fixture
def sim_factory():
    sims: list[Sim] = []

    def make(*args: str) -> Sim:
        sims.append(Sim(*args))
        return sims[-1]

    yield make
    for s in sims:
        s.kill()


def test_rates_units_and_lockstep_at_rest(sim_factory):
    sim = sim_factory("--speed", "max", "--duration", "2", "--lockstep-timeout", "5")
    peer = Px4Peer(sim.port, armed=True)
    peer.start()
    log = peer.run(sensors=10_000)  # until the simulator ends the run
    peer.close()
    status, output = sim.finish()
    assert status == 0, output
    assert "duration reached" in output

    t = log.sensor_time_usec
    assert t[0] > 0
    assert all(b > a for a, b in itertools.pairwise(t))
    assert len(t) == 500
    second = [k for k, us in enumerate(t) if 1_000_000 < us <= 2_000_000]
    assert len(second) == 250  # 250 Hz of simulated time
    flags = [log.sensor_fields[k] for k in second]
    imu = HilSensorFields.ACCEL | HilSensorFields.GYRO
    assert all(f & imu == imu for f in flags)
    assert sum(f & HilSensorFields.BARO == HilSensorFields.BARO for f in flags) == 50
    assert sum(f & HilSensorFields.MAG == HilSensorFields.MAG for f in flags) == 100
    assert sum(f & HilSensorFields.DIFF_PRESS == HilSensorFields.DIFF_PRESS for f in flags) == 50
    assert sum(1_000_000 < g.time_usec <= 2_000_000 for g in log.gps) == 10  # 10 Hz
    gps = log.gps[-1]
    assert gps.fix_type == 3 and gps.satellites_visible >= 6
    assert gps.eph < 300 and gps.epv < 500  # cm
    assert abs(gps.lat * 1e-7 - 35.1452) < 1e-4 and abs(gps.alt * 1e-3 - FIELD_M) < 10

    # PX4 asked for HIL_STATE_QUATERNION every 5000 us: 200 Hz once asked
    states = [s.time_usec for s in log.states]
    assert states and all(b - a >= 4000 for a, b in itertools.pairwise(states))
    span_s = (states[-1] - states[0]) * 1e-6
    assert abs((len(states) - 1) / span_s - 200.0) < 5.0
    assert log.acks and log.acks[0].command == 511 and log.acks[0].result == 0

    # at rest on the runway: units of PX4 (m/s^2, hPa, deg C, gauss)
    rest = log.sensors[-50:]
    zacc = sum(m.zacc for m in rest) / len(rest)
    assert abs(zacc + 9.81) < 0.2
    pressure = sum(m.abs_pressure for m in rest) / len(rest)
    assert abs(pressure - isa_pressure_hpa(FIELD_M)) < 1.0
    assert abs(rest[-1].temperature - (15.0 - 0.0065 * FIELD_M)) < 1.0
    assert 0.2 < math.hypot(rest[-1].xmag, rest[-1].ymag, rest[-1].zmag) < 0.7

    # lockstep: from the first answer on, each HIL_SENSOR came after the previous answer
    assert all(lag == 1 for lag in log.lag_at_sensor[10:])
    counters = stats(output)
    assert counters["lockstep_timeouts"] == 0
    assert counters["hil_sensor_sent"] == counters["actuator_controls"] == 500
    assert counters["malformed"] == counters["foreign"] == 0


def test_channel_map_moves_the_right_controls(sim_factory):
    sim = sim_factory("--speed", "max", "--duration", "1", "--lockstep-timeout", "5")
    commanded = px4_outputs(roll=0.3, pitch=0.5, yaw=0.2, thrust=0.8)
    peer = Px4Peer(sim.port, armed=True, outputs=lambda k: commanded)
    peer.start()
    peer.run(sensors=10_000)
    peer.close()
    status, output = sim.finish()
    assert status == 0, output
    c = last_controls(output)
    assert c == {"aileron": 0.3, "elevator": 0.5, "rudder": 0.2, "throttle": 0.8}


def test_disarmed_outputs_are_zero_controls(sim_factory):
    sim = sim_factory("--speed", "max", "--duration", "0.5")
    peer = Px4Peer(sim.port, armed=False)
    peer.start()
    peer.run(sensors=10_000)
    peer.close()
    status, output = sim.finish()
    assert status == 0, output
    assert last_controls(output)["throttle"] == 0.0


def test_disconnect_ends_the_run_cleanly(sim_factory):
    sim = sim_factory("--speed", "max")
    peer = Px4Peer(sim.port, armed=True)
    peer.start()
    peer.run(sensors=100)
    peer.close()
    status, output = sim.finish()
    assert status == 0, output
    assert "PX4 disconnected" in output and "run ended" in output


def test_a_peer_that_stops_reading_is_disconnected_within_the_send_timeout(sim_factory):
    # At --speed max, once PX4 has answered (disarmed: no lockstep wait) the simulator
    # sends as fast as it steps; a peer that stops reading fills the kernel's buffers
    # in a second or two, then the send timeout (1 s) disconnects it. (A blocking send
    # without one froze the simulator for ever: this test then timed out.)
    sim = sim_factory("--speed", "max")
    peer = Px4Peer(sim.port, armed=False)
    peer.start()
    peer.run(sensors=5)  # then never read again, the connection left open
    try:
        status, out, err = sim.finish_apart()
    finally:
        peer.close()
    assert status == 0, out + err
    assert "sitl: warning:" in err and "send timeout" in err, err
    assert "PX4 disconnected" in out and "run ended" in out
    assert stats(out)["send_timeouts"] == 1


def test_the_link_drops_a_client_that_does_not_drain_within_its_send_timeout():
    from bridge.px4.hil_messages import hil_sensor_values
    from bridge.px4.link import Px4DisconnectedError, Px4Link, Px4SendTimeoutError

    link = Px4Link("127.0.0.1", 0, send_timeout_s=0.2)
    client = socket.socket()
    client.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # (fills sooner)
    try:
        client.connect(("127.0.0.1", link.port))
        assert link.accept(PROCESS_TIMEOUT_S)
        latch = SensorLatch()
        latch.update([AccelReading(0.004, (0.0, 0.0, -9.81))])
        sent = 0
        with pytest.raises(Px4SendTimeoutError, match="send timeout"):
            while sent < 10_000_000:  # (a bound: the buffers take a few hundred kB)
                link.send_hil_sensor(hil_sensor_values(0.004, latch))
                link.flush()
                sent += 1
        assert not link.connected and link.stats.send_timeouts == 1
        with pytest.raises(Px4DisconnectedError):
            link.poll()
    finally:
        client.close()
        link.close()


def _serve_until_closed(peer: Px4Peer) -> None:
    while peer.pump():
        pass


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_a_signal_ends_the_run_with_its_stats_and_the_whole_recording(
    sim_factory, tmp_path, signum
):
    # PX4 flies in lockstep at real time; the simulator is signalled after 2 s: it
    # stops after the step, closes the link, flushes the tlog and prints its stats
    # (exit 0). The recording reads to the end and reaches the last sensor PX4 saw
    # before the signal (the allowance: 0.5 s lost at most). Before, SIGTERM
    # killed it with no stats and the buffered seconds of the tlog lost, and Ctrl-C
    # was a traceback.
    record = tmp_path / "px4.tlog"
    sim = sim_factory("--speed", "1", "--record", str(record), "--lockstep-timeout", "5")
    peer = Px4Peer(sim.port, armed=True)
    peer.start()
    peer.run(sensors=500)
    seen_s = peer.log.sensor_time_usec[-1] / 1e6
    sim.proc.send_signal(signum)
    _serve_until_closed(peer)
    peer.close()
    status, out, err = sim.finish_apart()
    assert status == 0, out + err
    assert "Traceback" not in err, err
    assert "run ended" in out
    assert stats(out)["hil_sensor_sent"] >= 500
    assert recorded_until_s(record) >= seen_s - 0.5


def test_a_signal_before_px4_connects_ends_the_run_with_its_stats(sim_factory, tmp_path):
    record = tmp_path / "nobody.tlog"
    sim = sim_factory("--record", str(record))
    assert sim.proc.stdout is not None
    while "recording to" not in sim.proc.stdout.readline():
        pass
    sim.proc.send_signal(signal.SIGTERM)
    status, out, err = sim.finish_apart()
    assert status == 0, out + err
    assert "SIGTERM before PX4 connected" in out
    assert stats(out)["hil_sensor_sent"] == 0


def test_a_second_connection_is_refused(sim_factory):
    sim = sim_factory("--speed", "1", "--lockstep-timeout", "5")
    peer = Px4Peer(sim.port, armed=True)
    peer.start()
    peer.run(sensors=10)
    intruder = socket.create_connection(("127.0.0.1", sim.port), timeout=30.0)
    intruder.settimeout(0.05)
    closed = False
    for _ in range(600):  # keep the first peer served while waiting for the refusal
        peer.run(sensors=len(peer.log.sensor_time_usec) + 1)
        try:
            closed = intruder.recv(1) == b""
        except TimeoutError:
            continue
        except ConnectionResetError:
            closed = True
        if closed:
            break
    intruder.close()
    assert closed
    peer.run(sensors=len(peer.log.sensor_time_usec) + 5)  # the first one still flies
    peer.close()
    status, output = sim.finish()
    assert status == 0, output
    assert stats(output)["refused_connections"] == 1


def test_malformed_and_foreign_frames_are_counted_and_dropped(sim_factory):
    # 20 s (5000 steps): the simulator free-runs until the first answer, so a short run
    # could end before the bad frames are sent
    sim = sim_factory("--speed", "max", "--duration", "20", "--lockstep-timeout", "5")
    peer = Px4Peer(sim.port, armed=True)
    peer.start()
    peer.run(sensors=20)
    peer.mav.attitude_send(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # nothing the link uses
    bad = bytearray(peer.mav.heartbeat_encode(1, 12, 0, 0, 3).pack(peer.mav))
    bad[-1] ^= 0xFF  # broken checksum
    peer.send_raw(bytes(bad))
    peer.send_raw(b"garbage, not MAVLink" * 3)
    log = peer.run(sensors=10_000)
    peer.close()
    status, output = sim.finish()
    assert status == 0, output
    assert len(log.sensor_time_usec) == 5000
    counters = stats(output)
    assert counters["malformed"] >= 1
    assert counters["foreign"] >= 1


def test_nan_controls_are_rejected_and_reported(sim_factory):
    def outputs(k: int) -> list[float]:
        out = px4_outputs(pitch=0.25, thrust=0.5)
        if 100 <= k < 110:
            out[7] = math.nan
        return out

    sim = sim_factory("--speed", "max", "--duration", "1", "--lockstep-timeout", "5")
    peer = Px4Peer(sim.port, armed=True, outputs=outputs)
    peer.start()
    peer.run(sensors=10_000)
    peer.close()
    status, output = sim.finish()
    assert status == 0, output
    assert stats(output)["rejected_controls"] == 10
    assert "controls refused" in output
    assert last_controls(output)["elevator"] == 0.25


HOLD_TIMEOUT_S = 0.4  # --lockstep-timeout of the backlog tests
BRIEF_HOLD_S = 0.1  # an answer this late is still waited for (0.3 s to spare)
LATE_S = 0.96  # 2.4 timeouts: PX4 stalled for two steps (0.16 s either side of the edges)
HELD, CHECKED = 60, 160  # the sensor (0-based) held long, the one held briefly later


def _held_run(sim_factory, hold, stamped=True, timeout_s=HOLD_TIMEOUT_S):
    sim = sim_factory("--speed", "max", "--duration", "1", "--lockstep-timeout", str(timeout_s))
    peer = Px4Peer(sim.port, armed=True, hold=hold, stamped=stamped)
    peer.start()
    log = peer.run(sensors=10_000)
    peer.close()
    status, output = sim.finish()
    assert status == 0, output
    assert len(log.sensor_time_usec) == 250
    return log, stats(output)


@pytest.mark.parametrize("stamped", [True, False], ids=["stamped", "counted"])
def test_a_late_answer_leaves_no_lag_after_a_lockstep_timeout(sim_factory, stamped):
    # sensor 60's answer comes 2.4 timeouts late: the simulator goes on one step a
    # timeout meanwhile (2), then catches up; by sensor 160 it must be back in step:
    # waiting for the held answer to 160 instead of running on the answer to 159 or
    # 158 (steps behind for the rest of the run). Stamped answers (PX4's) say which
    # sensor they answer; others are counted and the backlog shrinks by one a step.
    log, counters = _held_run(sim_factory, {HELD: LATE_S, CHECKED: BRIEF_HOLD_S}.get, stamped)
    assert log.sent_during_hold[HELD]  # it gave up waiting and went on
    assert counters["lockstep_timeouts"] == 2
    assert not log.sent_during_hold[CHECKED]  # in step again
    assert counters["hil_sensor_sent"] == counters["actuator_controls"] == 250


def test_a_missing_stamped_answer_costs_its_own_timeout(sim_factory):
    # sensor 60 is never answered (PX4 answers two sensors at once at times)
    log, counters = _held_run(sim_factory, {HELD: math.inf, CHECKED: BRIEF_HOLD_S}.get)
    assert counters["lockstep_timeouts"] == 1
    assert not log.sent_during_hold[CHECKED]
    assert counters["actuator_controls"] == counters["hil_sensor_sent"] - 1 == 249


def test_a_missing_counted_answer_costs_a_few_timeouts_not_one_a_step(sim_factory):
    # counted, a missing answer cannot be told from a late one: the waits that try to
    # catch up on it time out, then shrinking pauses 1, 2, 4, ... steps: timeouts at
    # sensors 61, 62, 64, 67, 72, 81, 98, 131, 196 (1-based) of 250
    timeout_s = 0.2
    hold = {HELD: math.inf, CHECKED: 0.3 * timeout_s}.get
    log, counters = _held_run(sim_factory, hold, stamped=False, timeout_s=timeout_s)
    assert counters["lockstep_timeouts"] == 9
    assert not log.sent_during_hold[CHECKED]  # in step between the tries
    assert counters["actuator_controls"] == counters["hil_sensor_sent"] - 1 == 249


def test_hitl_over_a_serial_pty():
    master, slave = os.openpty()
    device = os.ttyname(slave)
    cmd = [sys.executable, "-m", "bridge.cli", "fly", "--autopilot", "px4"]
    args = ["--device", f"{device}:921600", "--speed", "max", "--duration", "1"]
    proc = subprocess.Popen(
        [*cmd, *args, "--lockstep-timeout", "5"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        assert proc.stdout is not None
        first = proc.stdout.readline()
        assert f"serial HITL on {device} at 921600 baud" in first, first
        os.close(slave)  # the simulator holds it now: its close ends our reads
        peer = Px4Peer(
            None, armed=True, outputs=lambda k: px4_outputs(pitch=0.4), stream=PtyStream(master)
        )
        peer.start()
        log = peer.run(sensors=10_000)
        out, _ = proc.communicate(timeout=PROCESS_TIMEOUT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    os.close(master)
    assert proc.returncode == 0, out
    assert len(log.sensor_time_usec) == 250
    assert all(lag == 1 for lag in log.lag_at_sensor[10:])
    assert last_controls(out)["elevator"] == 0.4
    assert stats(out)["lockstep_timeouts"] == 0


# -- pure parts -----------------------------------------------------------------------


def test_px4_positive_commands_give_the_books_positive_motions():
    """PX4's + roll/pitch/yaw commands must roll right, pitch up, yaw right in the model."""
    aircraft = load_aircraft("c172")
    for command, rate in (("roll", 0), ("pitch", 1), ("yaw", 2)):
        world, trim_controls = build_world(FlyRequest(aircraft=aircraft, air_start=True))
        start = world.simulation.truth().angular_rate_body_radps[rate]
        moved = controls_from_channels(aircraft.actuators, px4_outputs(**{command: 0.3}))
        controls = type(moved)(
            aileron=trim_controls.aileron + moved.aileron,
            elevator=trim_controls.elevator + moved.elevator,
            rudder=trim_controls.rudder + moved.rudder,
            throttle=trim_controls.throttle,
        )
        for _ in range(50):
            world.step(controls)
        assert world.simulation.truth().angular_rate_body_radps[rate] - start > 0.01, command


def test_default_map_is_px4_airframe_1030_for_both_profiles():
    for name in ("c172", "book-c172"):
        m = load_aircraft(name).actuators
        by_index = {c.index: (c.function, c.reversed) for c in m.channels}
        f = ActuatorFunction
        assert by_index == {
            2: (f.RUDDER, False),
            3: (f.FLAP_LEFT, False),
            4: (f.THROTTLE, False),
            5: (f.AILERON_LEFT, True),
            6: (f.AILERON_RIGHT, False),
            7: (f.ELEVATOR, False),
            8: (f.FLAP_RIGHT, True),
        }


def test_controls_from_channels_clips_and_refuses_non_finite():
    m = ActuatorMap()
    out = px4_outputs(roll=3.0, pitch=-2.0, thrust=1.5)
    c = controls_from_channels(m, out)
    assert (c.aileron, c.elevator, c.throttle) == (1.0, -1.0, 1.0)
    out[4] = -0.5
    assert controls_from_channels(m, out).throttle == 0.0
    for bad in (math.nan, math.inf, -math.inf):
        out = px4_outputs()
        out[5] = bad
        with pytest.raises(NonFiniteControlsError):
            controls_from_channels(m, out)
    out = px4_outputs()
    out[9] = math.nan  # an unmapped channel is not looked at
    controls_from_channels(m, out)


def _profile_with(actuators: object) -> dict:
    import tomllib

    text = (Path(__file__).parents[3] / "sitl" / "profile" / "data" / "c172.toml").read_text()
    document = tomllib.loads(text)
    document["actuators"] = actuators
    return document


def test_actuators_section_parses_and_is_validated():
    document = _profile_with(
        {"channels": [{"index": 0, "function": "elevator", "scale": 0.5, "reversed": True}]}
    )
    m = parse_profile("x.toml", document).actuators
    assert controls_from_channels(m, [0.4] + [0.0] * 15).elevator == pytest.approx(-0.2)
    for bad in (
        {"channels": [{"index": 16, "function": "elevator"}]},
        {"channels": [{"index": 0, "function": "flaperon"}]},
        {"channels": [{"index": 0, "function": "rudder"}, {"index": 0, "function": "elevator"}]},
        {"channels": [{"index": 0, "function": "rudder"}, {"index": 1, "function": "rudder"}]},
        {"channels": [{"index": 0, "function": "rudder", "reversed": 1}]},
        {"mixer": []},
    ):
        with pytest.raises(AircraftProfileError):
            parse_profile("x.toml", _profile_with(bad))


def test_hil_sensor_flags_only_fresh_groups_and_uses_px4_units():
    latch = SensorLatch()
    latch.update(
        [
            AccelReading(0.004, (0.0, 0.0, -9.81)),
            GyroReading(0.004, (0.1, 0.0, 0.0)),
            BaroReading(0.004, 81_700.0, 276.6),
        ]
    )
    fields = hil_sensor(0.004, latch)
    assert fields["time_usec"] == 4000
    expected = HilSensorFields.ACCEL | HilSensorFields.GYRO | HilSensorFields.BARO
    assert fields["fields_updated"] == expected == 0x1A3F
    assert fields["abs_pressure"] == pytest.approx(817.0)
    assert fields["temperature"] == pytest.approx(3.45)
    latch.update([AccelReading(0.008, (0.0, 0.0, -9.8))])
    assert hil_sensor(0.008, latch)["fields_updated"] == HilSensorFields.ACCEL
    assert hil_sensor(0.008, latch)["abs_pressure"] == pytest.approx(817.0)  # last value held


def test_hil_gps_units():
    reading = GpsReading(
        time_s=1.0,
        fix_type=GpsFixType.FIX_3D,
        satellites_visible=10,
        lat_deg=35.1452,
        lon_deg=-106.7953,
        alt_msl_m=1780.5,
        velocity_ned_mps=(1.0, -2.0, 0.5),
        ground_speed_mps=math.hypot(1.0, 2.0),
        course_over_ground_deg=None,
        eph_m=1.2,
        epv_m=2.5,
        speed_accuracy_mps=0.1,
    )
    g = hil_gps(1.0, reading)
    assert (g["lat"], g["lon"], g["alt"]) == (351452000, -1067953000, 1780500)
    assert (g["eph"], g["epv"]) == (120, 250)
    assert (g["vn"], g["ve"], g["vd"], g["vel"]) == (100, -200, 50, 224)
    assert g["cog"] == UNKNOWN_U16 and g["fix_type"] == 3
    assert hil_gps(1.0, replace_cog(reading, 359.996))["cog"] == 0


def replace_cog(reading: GpsReading, cog: float) -> GpsReading:
    from dataclasses import replace

    return replace(reading, course_over_ground_deg=cog)


def test_speed_factor(monkeypatch):
    monkeypatch.delenv("PX4_SIM_SPEED_FACTOR", raising=False)
    assert speed_factor(None) == 1.0
    assert speed_factor("max") == math.inf
    assert speed_factor("4") == 4.0
    monkeypatch.setenv("PX4_SIM_SPEED_FACTOR", "10")
    assert speed_factor(None) == 10.0
    assert speed_factor("2") == 2.0
    with pytest.raises(ValueError):
        speed_factor("0")


def test_simulate_does_not_import_pymavlink():
    code = (
        "import sys, bridge.cli.main; bridge.cli.main.main(['aircraft', 'list']);"
        " print('pymavlink' in str(sorted(sys.modules)))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "False"


def test_a_signing_link_sends_its_hil_messages_through_pymavlink():
    from pymavlink.dialects.v20 import common as mavlink

    from bridge.px4.hil_messages import hil_sensor_values
    from bridge.px4.link import Px4Link

    key = bytes(range(32))
    link = Px4Link("127.0.0.1", 0)
    try:
        link.mav.signing.secret_key = key
        link.mav.signing.sign_outgoing = True
        latch = SensorLatch()
        latch.update([AccelReading(0.004, (0.0, 0.0, -9.81))])
        link.send_hil_sensor(hil_sensor_values(0.004, latch))
        (frame,) = link._sink.frames
    finally:
        link.close()
    assert frame[2] & mavlink.MAVLINK_IFLAG_SIGNED
    reader = mavlink.MAVLink(None, 9, 9)
    reader.signing.secret_key = key
    (message,) = reader.parse_buffer(frame)
    assert message.get_type() == "HIL_SENSOR"
    assert (message.time_usec, message.fields_updated) == (4000, HilSensorFields.ACCEL)
    assert message.zacc == pytest.approx(-9.81)
