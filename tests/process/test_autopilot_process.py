"""The built-in autopilot as a separate process over the HIL link flies as it does in-process.

Two real processes: ``sitl fly --autopilot px4 --air-start --speed max --port 0`` (the
simulator, a lockstep TCP server) and ``sitl autopilot --connect tcp:127.0.0.1:PORT``
(the built-in autopilot speaking PX4's side of the link). They fly a closed triangle
of three 2 km legs 300 m above KAEG (a mission file), 150 s of simulated time
(37,500 lockstep steps), seed 3. The same circuit is flown in-process by
sitl.autopilot.flight.loop.fly_mission with the same world (bridge.px4.run.build_world: the
same aircraft, start, sensors and seed), meanwhile, reading the sensors at every step
as the HIL link carries them (``sample_every_step``); both autopilots update at their
loop rate (50 Hz) with the estimator taking every reading.

What differs between the two, and by how much (seed 3, measured on this circuit):

- the wire: HIL_SENSOR in float32 (relative 6e-8), HIL_GPS in degE7 (1.1 cm), mm and
  cm/s, HIL_STATE_QUATERNION likewise, HIL_ACTUATOR_CONTROLS in float32 (the
  elevator differs by ~3e-4 from step to step: the estimator's float32 inputs);
- lockstep adds NO step of latency once it runs: the simulator waits for the answer
  to the HIL_SENSOR it has just sent before it steps, the in-process order (sensors
  at t -> controls -> step to t + dt);
- the start: until the autopilot's first answer arrives the simulator free-runs on
  its own start controls (the air start's trim: elevator 0.102, throttle 0.748), for
  as many steps as that answer takes in wall time. With the profile's trim held in
  the client (0.01, 0.77) instead, an in-process replica of N free-run steps moved a
  180 s flight by: N = 1: 0.26 m, 4 ms at the waypoints; N = 25: 1.1 m, 12 ms;
  N = 100: 2.1 m, 1.0 m vertically, 40 ms; this test's flight so, on a machine at
  load 9, came 120 ms late to a waypoint. So both hold the simulator's trim here (``--air-start``,
  and ``initial_controls`` in-process) for the first 3 s (``--settle 3``): any
  free-run shorter than 750 steps then flies the very same controls.

Measured (five runs, before the autopilot ran at its 50 Hz loop rate): the two flights
stay within 0.04 m of each other for the 120 s of the three legs; the waypoint events
come 0, 0 and 0 or 4 ms (one step) later in the separate process; when the RTL turn
after the last one starts a step later the aircraft are 1.10 m apart (0.78 m along,
0.77 m across) 12 s into it, at the end (0.65 m when it does not); 0.013-0.027 m
vertically at most. At the 50 Hz loop rate with 10 Hz navigation (one run): the
waypoint events at the same times, at most 0.15 m apart horizontally and 0.02 m
vertically, cross-track RMS 1.2139 against 1.2129 m, altitude-error RMS 1.8822
against 1.8825 m.
Two separate-process runs differ from each other by 1e-11 in the first log row and
1e-5 (the largest in any log column) after 40 s: whether the simulator's first one or
two free-run steps fly its float64 trim or the float32 one sent back. The
tolerances: reach times 0.2 s (two navigation periods at 10 Hz: the last waypoint is
reached grazing its acceptance circle, at 99.8 m of 100 m, where the distance hardly
changes, so the centimetres between the flights move the crossing to a later
navigation in one of them, measured 0.1 s in one run of six and 0.2 s in one of
eight; the RTL turn after it starts later with it, so from there on the two tracks
are compared as paths: 0.03 m apart without a shift, 16.7 m after one of 0.1 s, and
21.7 m apart at the end; allowed: 5 m plus 5 x the distance flown in the shift),
cross-track RMS 0.1 m, altitude-error RMS 0.2 m, the trajectories 5 m horizontally
and 2 m vertically at every logged instant: the N = 100 figures of an unmatched
start with a margin, x5 to x100 the measured differences.

The simulator runs with a 5 s lockstep timeout: the test machine may be loaded (up
to 8 processes on 2 cores) and a timeout would let the simulator run ahead; the test
then also asserts that none happened.
"""

import json
import math
import os
import queue
import re
import subprocess
import sys
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

from bridge.cli.main import main as sitl_main
from bridge.px4.autopilot_client import ClientConfig, HilAutopilot, HilStep
from bridge.px4.hil_decode import gps_reading, hil_state, sensor_readings
from bridge.px4.hil_messages import SensorLatch, hil_gps, hil_sensor, hil_state_quaternion
from bridge.px4.run import HOME_ELEVATION_M, HOME_LAT_DEG, HOME_LON_DEG, FlyRequest, build_world
from sitl.autopilot.flight.log import C_ALT, C_EAST, C_NORTH, C_T
from sitl.autopilot.flight.loop import FlightResult, fly_mission
from sitl.autopilot.mission.builders import circuit
from sitl.autopilot.mission.files import load_mission, save_mission
from sitl.autopilot.mission.mission_file import MissionFile
from sitl.autopilot.params import params_for
from sitl.geodesy import LocalFrame
from sitl.profile.actuators import controls_from_channels
from sitl.profile.aircraft import load_aircraft
from sitl.sensors import GpsReading

AIRCRAFT = "c172"
SEED = 3
LEG_M = 2000.0
ALT_REL_M = 300.0
FLIGHT_S = 150.0
DT_S = 0.004
SETTLE_S = 3.0  # the start controls held in both (module docstring)
STEPS = round(FLIGHT_S / DT_S)
HOME = LocalFrame(HOME_LAT_DEG, HOME_LON_DEG, HOME_ELEVATION_M)  # the simulator's default
LOCKSTEP_TIMEOUT_S = "5"
START_TIMEOUT_S = 120.0  # hang guards only (imports on a loaded machine)
RUN_TIMEOUT_S = 900.0

# Tolerances between the two flights (module docstring)
# two navigation periods at 10 Hz (module docstring), with the times' rounding
REACH_TIME_TOL_S = 0.2 + 1e-9
CROSS_TRACK_RMS_TOL_M = 0.1
ALT_ERROR_RMS_TOL_M = 0.2
ALT_ERROR_MAX_TOL_M = 0.5
AIRSPEED_ERROR_RMS_TOL_MPS = 0.1
POSITION_TOL_M = 5.0
# After the last waypoint, reached a navigation later in one flight: the RTL turn
# starts that much further on (50 m/s x the shift) and the tracks part by up to this
# many times that (measured 16.7 m after a 0.1 s shift: x3.3), besides POSITION_TOL_M
CRUISE_MPS = 50.0
RTL_SHIFT_GROWTH = 5.0
ALTITUDE_TOL_M = 2.0
# On truth, 20 s: the first step (held trim in the client, the autopilot in-process)
# and the wire's quantisation; measured 0.01-0.02 m
TRUTH_POSITION_TOL_M = 0.5
TRUTH_ALTITUDE_TOL_M = 0.5
# The issue's own figures, which both flights must meet
CROSS_TRACK_RMS_MAX_M = 15.0
ALT_ERROR_MAX_M = 15.0

SUMMARY_LINE = re.compile(
    r"^sitl autopilot: simulator disconnected at t = (?P<t>[0-9.]+) s; reached (?P<n>\d+) of "
    r"(?P<total>\d+) mission items \((?P<items>[0-9, ]+|none)\); (?P<steps>\d+) steps in "
    r"(?P<wall>[0-9.]+) s$"
)


def sitl_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "bridge.cli", *args]


class Lines:
    """A process's stdout, line by line, read by a thread (waits have timeouts)."""

    def __init__(self, process: subprocess.Popen[str]) -> None:
        self.lines: list[str] = []
        self._queue: queue.Queue[str | None] = queue.Queue()
        assert process.stdout is not None
        stream = process.stdout

        def pump() -> None:
            for line in stream:
                self._queue.put(line.rstrip("\n"))
            self._queue.put(None)

        self._thread = threading.Thread(target=pump, daemon=True)
        self._thread.start()

    def wait_for(self, pattern: str, timeout_s: float) -> re.Match[str]:
        regex = re.compile(pattern)
        while True:
            line = self._queue.get(timeout=timeout_s)
            if line is None:
                raise AssertionError(f"output ended before {pattern!r}: {self.lines}")
            self.lines.append(line)
            if match := regex.search(line):
                return match

    def rest(self, timeout_s: float) -> list[str]:
        self._thread.join(timeout_s)
        while not self._queue.empty():
            line = self._queue.get_nowait()
            if line is not None:
                self.lines.append(line)
        return self.lines


@dataclass
class TwoProcessRun:
    sim_lines: list[str]
    sim_rc: int
    client_stdout: str
    client_stderr: str
    client_rc: int
    summary: dict
    log: np.ndarray


@pytest.fixture(scope="module")
def mission_path(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("mission") / "triangle.waypoints"
    items = tuple(circuit(HOME, leg_m=LEG_M, alt_rel_m=ALT_REL_M))
    save_mission(path, MissionFile(items, home=(HOME.lat_deg, HOME.lon_deg, HOME.alt_msl_m)))
    return path


@pytest.fixture(scope="module")
def flights(mission_path, tmp_path_factory) -> tuple[TwoProcessRun, FlightResult]:
    """The two-process flight and, flown meanwhile, the in-process one."""
    out = tmp_path_factory.mktemp("client")
    sim = subprocess.Popen(
        sitl_command(
            "fly", "--autopilot", "px4", "--aircraft", AIRCRAFT, "--air-start",
            "--speed", "max", "--port", "0", "--duration", str(FLIGHT_S),
            "--seed", str(SEED), "--lockstep-timeout", LOCKSTEP_TIMEOUT_S,
        ),
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    try:
        sim_out = Lines(sim)
        port = int(sim_out.wait_for(r"listening for PX4 on 127\.0\.0\.1:(\d+)", START_TIMEOUT_S)[1])
        client = subprocess.Popen(
            sitl_command(
                "autopilot", "--connect", f"tcp:127.0.0.1:{port}", "--aircraft", AIRCRAFT,
                "--mission", str(mission_path), "--seed", str(SEED),
                "--air-start", "--settle", str(SETTLE_S),
                "--summary", str(out / "summary.json"), "--log", str(out / "log.npy"),
            ),
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        try:
            inprocess = fly_in_process(mission_path)
            client_stdout, client_stderr = client.communicate(timeout=RUN_TIMEOUT_S)
        finally:
            if client.poll() is None:
                client.kill()
        sim_rc = sim.wait(timeout=START_TIMEOUT_S)
        sim_lines = sim_out.rest(START_TIMEOUT_S)
    finally:
        if sim.poll() is None:
            sim.kill()
    shown = "\n".join(["simulator:", *sim_lines, "autopilot:", client_stdout, client_stderr])
    assert client.returncode == 0 and sim_rc == 0, shown
    run = TwoProcessRun(
        sim_lines=sim_lines,
        sim_rc=sim_rc,
        client_stdout=client_stdout,
        client_stderr=client_stderr,
        client_rc=client.returncode,
        summary=json.loads((out / "summary.json").read_text(encoding="utf-8")),
        log=np.load(out / "log.npy"),
    )
    return run, inprocess


def fly_in_process(mission_path: Path) -> FlightResult:
    """The same circuit, world, start, sensors and seed, flown by fly_mission."""
    mission = load_mission(mission_path)
    world, trim = build_world(
        FlyRequest(aircraft=load_aircraft(AIRCRAFT), air_start=True, seed=SEED)
    )
    return fly_mission(
        world.config, mission.items, duration_s=FLIGHT_S, home=mission.local_frame(),
        initial_controls=trim, settle_s=SETTLE_S, sample_every_step=True,
    )  # fmt: skip


def sim_stats(lines: list[str]) -> dict[str, int]:
    (line,) = [x for x in lines if x.startswith("sitl: stats ")]
    return {k: int(v) for k, v in (p.split("=") for p in line.split()[2:])}


def test_the_client_ends_with_one_summary_line_when_the_simulator_leaves(flights):
    run, _ = flights
    assert run.client_rc == 0 and run.sim_rc == 0
    lines = run.client_stdout.strip().splitlines()
    assert lines[0].startswith("sitl autopilot: connecting to tcp:127.0.0.1:")
    match = SUMMARY_LINE.match(lines[-1])
    assert match, lines[-1]
    assert float(match["t"]) == pytest.approx(FLIGHT_S)
    assert (match["n"], match["total"], match["items"]) == ("3", "3", "0, 1, 2")
    assert int(match["steps"]) == STEPS
    assert run.summary["ended"] == "simulator disconnected"
    assert run.summary["steps"] == STEPS
    print(f"two-process lockstep: {run.summary['steps_per_s']:.0f} steps/s")


def test_every_sensor_is_answered_once_in_lockstep_without_a_timeout(flights):
    run, _ = flights
    stats = sim_stats(run.sim_lines)
    client = run.summary["stats"]
    assert stats["hil_sensor_sent"] == client["hil_sensor"] == STEPS
    assert stats["actuator_controls"] == client["answers"] == STEPS
    assert stats["lockstep_timeouts"] == 0
    assert stats["malformed"] == stats["foreign"] == stats["rejected_controls"] == 0
    assert stats["heartbeats"] == 1 and stats["commands"] == 1
    assert client["malformed"] == client["foreign"] == 0
    assert run.summary["acks"] == [
        [mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAV_RESULT_ACCEPTED]
    ]
    # a state with every step from the one that followed the request's reading (how many
    # steps went before it depends on when the client's request came in)
    first = client["first_state_step"]
    assert 1 < first < STEPS
    assert stats["hil_state_sent"] == client["hil_state"] == STEPS - first + 1
    assert client["hil_gps"] == stats["hil_gps_sent"] == pytest.approx(FLIGHT_S * 10, abs=2)
    assert any("duration reached at t = 150.000 s" in line for line in run.sim_lines)


def reach_events(events) -> list[tuple[int, float, float]]:
    return [(e["seq"], e["time_s"], e["distance_m"]) for e in events if e["kind"] == "reached"]


def test_every_waypoint_is_reached_in_both_at_the_same_time(flights):
    run, inprocess = flights
    radius = params_for(AIRCRAFT).acceptance_radius_m
    separate = reach_events(run.summary["events"])
    local = [
        (e.seq, e.time_s, e.numbers["distance_m"]) for e in inprocess.events if e.kind == "reached"
    ]
    assert [s for s, _, _ in separate] == [s for s, _, _ in local] == [0, 1, 2]
    for (_, t_sep, d_sep), (_, t_in, d_in) in zip(separate, local, strict=True):
        assert d_sep <= radius and d_in <= radius
        assert abs(t_sep - t_in) <= REACH_TIME_TOL_S, (t_sep, t_in)
    print("reach times, separate - in-process [s]:",
          [round(a[1] - b[1], 3) for a, b in zip(separate, local, strict=True)])  # fmt: skip
    assert tuple(run.summary["summary"]["reached"]) == inprocess.summary.reached
    assert run.summary["summary"]["missed"] == [] and inprocess.summary.missed == ()


def test_cross_track_altitude_and_airspeed_figures_agree(flights):
    run, inprocess = flights
    sep, loc = run.summary["summary"], inprocess.summary
    for figure in (sep["cross_track_rms_m"], loc.cross_track_rms_m):
        assert figure < CROSS_TRACK_RMS_MAX_M
    for figure in (sep["alt_error_max_m"], loc.alt_error_max_m):
        assert figure < ALT_ERROR_MAX_M
    assert abs(sep["cross_track_rms_m"] - loc.cross_track_rms_m) <= CROSS_TRACK_RMS_TOL_M
    assert [leg["seq"] for leg in sep["legs"]] == [leg.seq for leg in loc.legs] == [0, 1, 2]
    for leg_sep, leg_loc in zip(sep["legs"], loc.legs, strict=True):
        assert abs(leg_sep["rms_m"] - leg_loc.rms_m) <= CROSS_TRACK_RMS_TOL_M
    assert abs(sep["alt_error_rms_m"] - loc.alt_error_rms_m) <= ALT_ERROR_RMS_TOL_M
    assert abs(sep["alt_error_max_m"] - loc.alt_error_max_m) <= ALT_ERROR_MAX_TOL_M
    assert (
        abs(sep["airspeed_error_rms_mps"] - loc.airspeed_error_rms_mps)
        <= AIRSPEED_ERROR_RMS_TOL_MPS
    )
    print(
        f"cross-track RMS {sep['cross_track_rms_m']:.4f} vs {loc.cross_track_rms_m:.4f} m; "
        f"altitude error RMS {sep['alt_error_rms_m']:.4f} vs {loc.alt_error_rms_m:.4f} m"
    )


def test_the_trajectories_agree_all_the_way_and_at_the_end(flights):
    run, inprocess = flights
    sep, loc = run.log, inprocess.log
    rows = {round(t * 1e3): i for i, t in enumerate(loc[:, C_T])}
    pairs = np.array([(rows[round(t * 1e3)], j) for j, t in enumerate(sep[:, C_T])
                      if round(t * 1e3) in rows])  # fmt: skip
    assert len(pairs) >= len(loc) - 2  # every 10th step of both, t = 0 only in-process
    # the RTL turn starts at the navigation after the last waypoint: reached a
    # navigation period or two later in one flight (measured: 0, 0.1 or 0.2 s), the
    # turn starts a few metres further on; from there on the two are compared as
    # paths: each logged point of one within the tolerance of the other's path
    last_sep = reach_events(run.summary["events"])[-1][1]
    last_loc = [e.time_s for e in inprocess.events if e.kind == "reached"][-1]
    shift = last_sep - last_loc
    assert abs(shift) <= REACH_TIME_TOL_S
    i, j = pairs.T
    legs = loc[i, C_T] <= min(last_sep, last_loc)
    i, j = i[legs], j[legs]
    horizontal = np.hypot(loc[i, C_NORTH] - sep[j, C_NORTH], loc[i, C_EAST] - sep[j, C_EAST])
    vertical = np.abs(loc[i, C_ALT] - sep[j, C_ALT])
    rtl_loc = loc[loc[:, C_T] > min(last_sep, last_loc)]
    rtl_sep = sep[sep[:, C_T] > min(last_sep, last_loc)]
    rtl_sep = rtl_sep[rtl_sep[:, C_T] <= loc[-1, C_T] + min(shift, 0.0)]  # (both flew it)
    off_path = path_distances(rtl_sep, rtl_loc)
    assert horizontal.max() <= POSITION_TOL_M
    assert vertical.max() <= ALTITUDE_TOL_M
    rtl_tol_m = POSITION_TOL_M + RTL_SHIFT_GROWTH * CRUISE_MPS * abs(shift)
    assert off_path.max() <= rtl_tol_m
    final = run.summary["final"]["truth"]
    assert final["time_s"] == pytest.approx(FLIGHT_S)
    end = inprocess.world.simulation.truth()
    north, east = HOME.to_ne(end.lat_deg, end.lon_deg)
    apart = math.hypot(final["north_m"] - north, final["east_m"] - east)
    assert apart <= rtl_tol_m
    assert abs(final["alt_msl_m"] - end.alt_msl_m) <= ALTITUDE_TOL_M
    print(
        f"apart at most {horizontal.max():.3f} m horizontally, {vertical.max():.3f} m "
        f"vertically; after the last waypoint (reached {shift:+.3f} s apart) at most "
        f"{off_path.max():.2f} m off the other's path; at the end {apart:.2f} m apart"
    )


def path_distances(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Horizontal distance [m] of each log row of ``points`` from the polyline ``path``."""
    p = points[:, [C_NORTH, C_EAST]]
    a, b = path[:-1, [C_NORTH, C_EAST]], path[1:, [C_NORTH, C_EAST]]
    ab = b - a
    length2 = np.maximum(np.sum(ab * ab, axis=1), 1e-12)
    ap = p[:, None, :] - a[None, :, :]
    u = np.clip(np.sum(ap * ab[None], axis=2) / length2, 0.0, 1.0)
    nearest = a[None] + u[..., None] * ab[None]
    return np.min(np.hypot(*(p[:, None, :] - nearest).transpose(2, 0, 1)), axis=1)


# --- the truth path and the CLI's refusals, without a second process


def test_on_truth_the_client_flies_as_in_process_through_the_wire_codec(mission_path):
    """HilAutopilot on truth, fed by real encoded and parsed frames; against fly_mission."""
    duration_s = 20.0
    mission = load_mission(mission_path)
    aircraft = load_aircraft(AIRCRAFT)
    world, _ = build_world(FlyRequest(aircraft=aircraft, air_start=True, seed=SEED))
    reference = fly_mission(
        world.config, mission.items, use_truth=True, duration_s=duration_s,
        home=mission.local_frame(),
    )  # fmt: skip
    pilot = HilAutopilot(
        ClientConfig(aircraft, mission.items, home=mission.local_frame(), use_truth=True)
    )
    sender, receiver = mavlink.MAVLink(None, 1, 51), mavlink.MAVLink(None, 1, 1)
    latch = SensorLatch()
    # step 0 as in-process: the truth at t = 0 (the simulator sends none before a step)
    controls = pilot.held
    for _ in range(round(duration_s / DT_S)):
        readings = world.step(controls)
        latch.update(readings)
        data = sender.hil_sensor_encode(**hil_sensor(world.time_s, latch)).pack(sender)
        for r in readings:
            if isinstance(r, GpsReading):
                data += sender.hil_gps_encode(**hil_gps(world.time_s, r)).pack(sender)
        truth = world.simulation.truth()
        data += sender.hil_state_quaternion_encode(**hil_state_quaternion(truth)).pack(sender)
        messages = receiver.parse_buffer(data)
        step = HilStep(
            messages[0].time_usec,
            sensor_readings(messages[0]) + [gps_reading(m) for m in messages[1:-1]],
            hil_state(messages[-1]),
        )
        channels, armed = pilot.step(step)
        assert armed
        controls = controls_from_channels(aircraft.actuators, channels)
    end = world.simulation.truth()
    ref_end = reference.world.simulation.truth()
    north, east = HOME.to_ne(end.lat_deg, end.lon_deg)
    ref_north, ref_east = HOME.to_ne(ref_end.lat_deg, ref_end.lon_deg)
    # in-process flies on truth from t = 0, the client from its first state at t = dt
    apart_m = math.hypot(north - ref_north, east - ref_east)
    print(f"on truth, after {duration_s:g} s: {apart_m:.4f} m and "
          f"{end.alt_msl_m - ref_end.alt_msl_m:+.4f} m apart")  # fmt: skip
    assert apart_m <= TRUTH_POSITION_TOL_M
    assert abs(end.alt_msl_m - ref_end.alt_msl_m) <= TRUTH_ALTITUDE_TOL_M
    assert pilot.active and pilot.autopilot is not None
    assert pilot.autopilot.status.mode == reference.autopilot.status.mode
    assert pilot.log()[:, C_T][-1] == pytest.approx(duration_s)


def test_the_cli_settles_as_long_as_the_in_process_runner():
    from bridge.cli import autopilot as autopilot_cli
    from sitl.autopilot.flight import loop as flight

    assert autopilot_cli.DEFAULT_SETTLE_S == flight.DEFAULT_SETTLE_S


def test_no_simulator_in_time_is_exit_1_naming_the_address(capsys):
    import socket

    with socket.socket() as holder:  # a port that is bound but never listens
        holder.bind(("127.0.0.1", 0))
        port = holder.getsockname()[1]
        status = sitl_main(
            ["autopilot", "--connect", f"tcp:127.0.0.1:{port}", "--connect-timeout", "0.3"]
        )
    assert status == 1
    assert f"no simulator accepted tcp:127.0.0.1:{port} within 0.3 s" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--connect", "udp:127.0.0.1:4560"], "--connect must be tcp:HOST:PORT"),
        (["--connect", "tcp:127.0.0.1:99999"], "port must be 1..65535"),
        (["--connect", "tcp:127.0.0.1:4560", "--home", "35,-106"], "--home must be LAT,LON,ALT"),
        (["--connect", "tcp:127.0.0.1:4560", "--home", "95,0,0"], "out of range"),
        (["--connect", "tcp:127.0.0.1:4560", "--aircraft", "nope"], "nope"),
    ],
)
def test_bad_arguments_are_exit_2_naming_the_argument(args, message, capsys):
    assert sitl_main(["autopilot", *args]) == 2
    assert message in capsys.readouterr().err


def test_a_bad_mission_file_is_exit_2_naming_the_file(tmp_path, capsys):
    bad = tmp_path / "bad.waypoints"
    bad.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\tx\t0\t0\t1\n", encoding="utf-8")
    assert sitl_main(["autopilot", "--connect", "tcp:127.0.0.1:4560", "--mission", str(bad)]) == 2
    assert "bad.waypoints" in capsys.readouterr().err


def test_the_client_answers_each_sensor_once_echoing_its_time(mission_path):
    """HilClient on a socket pair: the simulator's end written and read by the test."""
    import socket

    from bridge.px4.autopilot_client import HilClient, air_start_controls

    aircraft = load_aircraft(AIRCRAFT)
    mission = load_mission(mission_path)
    hold = air_start_controls(aircraft, mission.local_frame())
    pilot = HilAutopilot(
        ClientConfig(aircraft, mission.items, home=mission.local_frame(), hold=hold)
    )
    sim_end, client_end = socket.socketpair()
    client = HilClient(client_end, pilot)
    ended: list[str] = []
    thread = threading.Thread(target=lambda: ended.append(client.run(idle_timeout_s=30.0)))
    client.start()
    thread.start()
    world, controls = build_world(FlyRequest(aircraft=aircraft, air_start=True, seed=SEED))
    sender, receiver = mavlink.MAVLink(None, 1, 51), mavlink.MAVLink(None, 1, 1)
    latch = SensorLatch()
    answers = []
    try:
        for k in range(30):
            readings = world.step(controls)
            latch.update(readings)
            data = sender.hil_sensor_encode(**hil_sensor(world.time_s, latch)).pack(sender)
            if k == 5:  # a state that is no rotation: counted, dropped, still answered
                bad = {**hil_state_quaternion(world.simulation.truth())}
                bad["attitude_quaternion"] = [0.0, 0.0, 0.0, 0.0]
                data += sender.hil_state_quaternion_encode(**bad).pack(sender)
            elif k % 2 == 0:  # with a state (the step's last message) or without one
                truth = world.simulation.truth()
                data += sender.hil_state_quaternion_encode(**hil_state_quaternion(truth)).pack(
                    sender
                )
            sim_end.sendall(data)
            while True:  # lockstep: the answer to this sensor before the next step
                sim_end.settimeout(30.0)
                got = [m for m in receiver.parse_buffer(sim_end.recv(4096)) or []
                       if m.get_type() == "HIL_ACTUATOR_CONTROLS"]  # fmt: skip
                answers.extend(got)
                if got:
                    break
            controls = controls_from_channels(aircraft.actuators, answers[-1].controls)
    finally:
        sim_end.close()
        thread.join(30.0)
        client_end.close()
    assert ended == ["simulator disconnected"]
    assert [a.time_usec for a in answers] == [4000 * (k + 1) for k in range(30)]
    assert {(a.mode, a.flags) for a in answers} == {(128, 0)}
    # still settling: the simulator's own air-start trim, to float32
    assert controls.elevator == pytest.approx(hold.elevator, rel=1e-6)
    assert controls.throttle == pytest.approx(hold.throttle, rel=1e-6)
    assert client.stats.hil_sensor == client.stats.answers == 30
    assert client.stats.hil_state == 15 + 1 and client.stats.malformed == 1  # (the bad one)
