"""A short recorded flight for the recording, replay and report tests.

The built-in autopilot on truth flies the c172 trimmed at 44 m/s, 300 m above
Double Eagle II (KAEG), towards a waypoint 1.2 km north and on to one 1.2 km east
of it, RK4 at 250 Hz, light turbulence, seed 3; the test's recorder sees every step
(as the ``sitl fly`` runner calls it) and a few synthetic vehicle frames.
"""

from dataclasses import replace

from bridge.recording.recorder import TlogRecorder
from sitl.autopilot.flight.loop import FlightLoop
from sitl.autopilot.mission.executor import MissionItem
from sitl.environment.conditions import Environment
from sitl.environment.wind import SteadyWind
from sitl.geodesy import LocalFrame
from sitl.profile.aircraft import load_aircraft
from sitl.sim.trim import trim
from sitl.sim.world import WorldConfig

EPOCH_US = 1_767_225_600_000_000  # 2026-01-01T00:00:00Z
FIELD_M = 1779.0
HOME = LocalFrame(35.1452, -106.7953, FIELD_M)
HEIGHT_M = 300.0
LEG_M = 1200.0


def mission() -> list[MissionItem]:
    return [
        MissionItem.waypoint(*HOME.to_geodetic(LEG_M, 0.0), HEIGHT_M),
        MissionItem.waypoint(*HOME.to_geodetic(LEG_M, LEG_M), HEIGHT_M),
    ]


def flight_loop(aircraft=None, rounded=True, sensors=False) -> FlightLoop:
    """The loop; ``rounded``: controls flown as float32 (as the runner flies them)."""
    aircraft = aircraft or load_aircraft("c172")
    reference = load_aircraft("c172")
    cruise = trim(
        reference,
        Environment(),
        alt_m=FIELD_M + HEIGHT_M,
        airspeed_mps=44.0,
        lat_deg=HOME.lat_deg,
        lon_deg=HOME.lon_deg,
    )
    config = WorldConfig(
        aircraft=aircraft,
        environment=Environment(ground_alt_m=FIELD_M),
        start=cruise.state,
        steady_wind=SteadyWind(4.0, 300.0),
        turbulence="light",
        seed=3,
        **({} if sensors else {"sensors": None}),
    )
    return FlightLoop(
        config,
        mission(),
        use_truth=True,
        home=HOME,
        initial_controls=cruise.controls,
        float32_controls=rounded,
    )


def vehicle_heartbeat(mav, time_boot_ms: int) -> bytes:
    """A frame the vehicle sends (system 1, component 1)."""
    del time_boot_ms
    return mav.heartbeat_encode(1, 3, 0x81, 10, 4, 3).pack(mav)


def fly_recorded(
    path,
    duration_s=20.0,
    *,
    aircraft=None,
    rounded=True,
    truth_rate_hz=50.0,
    vehicle_frames=True,
    sensors=False,
):
    """Fly and record; returns (loop, recorder (closed), frames the vehicle sent)."""
    from pymavlink.dialects.v20 import common as mavlink

    loop = flight_loop(aircraft, rounded, sensors)
    recorder = TlogRecorder(path, loop, epoch_us=EPOCH_US, truth_rate_hz=truth_rate_hz)
    vehicle = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    gcs = mavlink.MAVLink(None, srcSystem=245, srcComponent=190)
    sent = []
    steps_per_s = round(1.0 / loop.dt_s)
    try:
        for k in range(round(duration_s / loop.dt_s)):
            assert loop.step(), loop.error
            recorder.after_step(loop)
            if vehicle_frames and k % steps_per_s == 0:  # 1 Hz, as the vehicle's heartbeat
                frame = vehicle_heartbeat(vehicle, k)
                recorder.record_frame(frame, outgoing=True)
                sent.append((loop.time_s, frame))
                ping = gcs.heartbeat_encode(6, 8, 0, 0, 4, 3).pack(gcs)
                recorder.record_frame(ping, outgoing=False)
    finally:
        recorder.close()
    return loop, recorder, sent


def heavier(factor: float):
    """The c172 with its mass times ``factor`` (still named c172)."""
    aircraft = load_aircraft("c172")
    return replace(aircraft, mass=replace(aircraft.mass, mass=aircraft.mass.mass * factor))
