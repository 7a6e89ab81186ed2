"""Replays of a recorded tlog: the physics check, and a stream to a ground station.

``check_replay``: rebuild the World from the recorded config and start state (no
sensors, no autopilot), fly the recorded controls step by step, inject the faults
that were injected while flying at their times, and compare the trajectory with the
recorded truth at every truth sample. The replayed values are rounded as the record
rounds them (float32 for LOCAL_POSITION_NED and the quaternion, degE7/mm where no
LOCAL_POSITION_NED was recorded), so an exact replay deviates by exactly 0.

``stream_to_gcs``: send the vehicle's recorded frames to a MAVLink URL (udpout:,
tcp:, ...) at N x the recorded pace; a recording without vehicle frames (a PX4
run) streams telemetry made from the truth (HEARTBEAT, GLOBAL_POSITION_INT,
ATTITUDE, VFR_HUD) so that a ground station still shows the flight.
"""

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from bridge.mavlink.dialect import mavlink, mavutil
from bridge.mavlink.url import LinkUrlError, parse_link_url
from bridge.recording.format import (
    US_PER_S,
    VEHICLE_SYSTEM_ID,
    aircraft_fingerprint,
    float32,
    time_us,
)
from bridge.recording.reader import Recording, TruthSamples
from bridge.run.pacer import Pacer
from bridge.vehicle.modes import identity_named
from bridge.vehicle.telemetry import Snapshot, attitude, global_position_int, heartbeat, vfr_hud
from sitl import frames
from sitl.autopilot.modes import Mode
from sitl.cursor import EventCursor
from sitl.geodesy import LocalFrame
from sitl.model.state import Controls
from sitl.profile.aircraft import AircraftProfile
from sitl.sim.faults import ScheduledFault
from sitl.sim.simulation import CrashError, NonFiniteStateError
from sitl.sim.world import World, WorldConfig

FAULT_TIME_SLACK_S = 1e-9  # sitl.sim.faults.FaultSchedule.due's


class ReplayError(ValueError):
    """A recording that cannot be replayed: says why."""


@dataclass(frozen=True)
class ReplayCheck:
    """Deviations of the replayed trajectory from the recorded truth (m, rad, s)."""

    steps: int  # physics steps replayed
    recorded_steps: int
    samples: int  # truth samples compared
    recorded_samples: int
    duration_s: float  # simulated time replayed
    max_position_m: float  # 3-D, NED
    rms_position_m: float
    max_ned_m: tuple[float, float, float]  # |north|, |east|, |down| maxima
    worst_time_s: float  # time of the largest position deviation
    max_attitude_rad: float  # rotation angle between the attitudes
    rms_attitude_rad: float
    ended: str | None  # why the replay stopped early (None: it flew every step)
    recording_crashed: bool  # the recording ends with a crash
    aircraft_changed: bool  # the profile's numbers differ from the recorded fingerprint
    millimetre_truth: bool  # LOCAL_POSITION_NED was recorded (else degE7/mm)

    def passed(self, tolerance_m: float) -> bool:
        """Every step and sample replayed (a recorded crash may end it) within tolerance_m."""
        if self.ended is None:
            flown = self.steps == self.recorded_steps and self.samples == self.recorded_samples
        else:  # only the recorded crash may end it, at the last recorded step
            flown = (
                self.recording_crashed
                and self.ended.startswith("CrashError")
                and self.steps == self.recorded_steps - 1
            )
        return flown and self.samples > 0 and self.max_position_m <= tolerance_m

    def lines(self, tolerance_m: float) -> list[str]:
        """The human report: what was replayed, the deviations, the verdict."""
        north, east, down = self.max_ned_m
        unit = "float32 m" if self.millimetre_truth else "degE7/mm"
        out = [
            f"replayed {self.steps}/{self.recorded_steps} steps, {self.duration_s:.3f} s; "
            f"compared {self.samples}/{self.recorded_samples} truth samples ({unit})",
            f"position deviation: max {self.max_position_m:.6f} m at t = "
            f"{self.worst_time_s:.3f} s, RMS {self.rms_position_m:.6f} m "
            f"(max north {north:.6f}, east {east:.6f}, down {down:.6f} m)",
            f"attitude deviation: max {math.degrees(self.max_attitude_rad):.6f} deg, "
            f"RMS {math.degrees(self.rms_attitude_rad):.6f} deg",
        ]
        if self.aircraft_changed:
            out.append("note: the aircraft profile's numbers differ from the recorded ones")
        if self.ended is not None:
            out.append(f"replay ended early: {self.ended}")
        verdict = "PASS" if self.passed(tolerance_m) else "FAIL"
        out.append(f"{verdict}: tolerance {tolerance_m:g} m")
        return out


def _quaternion_angle(a: np.ndarray, b: np.ndarray) -> float:
    """Rotation angle [rad] between unit quaternions (exactly 0 for equal ones)."""
    if float(np.dot(a, b)) < 0.0:
        b = -b
    chord = float(np.linalg.norm(a - b))
    return 4.0 * math.asin(min(1.0, 0.5 * chord))


def check_replay(
    recording: Recording,
    aircraft: AircraftProfile | None = None,
    *,
    configure: Callable[[WorldConfig], WorldConfig] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> ReplayCheck:
    """Re-run the recorded flight's physics and measure its deviation (module docstring).

    ``aircraft`` None: the profile of the recorded name. ``configure`` may change the
    rebuilt WorldConfig (tests perturb the physics with it). ``progress(done,
    total)`` is called every 1000 steps. ReplayError: nothing to replay.
    """
    config = recording.world_config(aircraft)
    if configure is not None:
        config = configure(config)
    n_steps = len(recording.controls)
    truth = recording.truth
    if n_steps == 0 or len(truth) == 0:
        raise ReplayError(f"{recording.path}: no recorded controls or truth to replay")
    fingerprint = recording.config.get("aircraft_sha256") if recording.config else None
    changed = fingerprint != aircraft_fingerprint(config.aircraft, config.simulation.options)
    world = World(config)
    simulation = world.simulation
    dt_s = config.simulation.dt_s
    start_alt = config.start.alt_m
    home = LocalFrame(math.degrees(config.start.lat_rad), math.degrees(config.start.lon_rad))
    millimetre = bool(np.isfinite(truth.north_m).all())
    sample_at = {time_us(t): i for i, t in enumerate(truth.time_s)}
    recorded_ned = np.column_stack((truth.north_m, truth.east_m, truth.down_m))
    if not millimetre:  # the geodetic truth, through the same conversion as the replay's
        recorded_ned = np.array(
            [
                (*home.to_ne(lat, lon), start_alt - alt)
                for lat, lon, alt in zip(truth.lat_deg, truth.lon_deg, truth.alt_m, strict=True)
            ]
        ).reshape(-1, 3)
    faults = recording.injected_faults()
    crashed = any(e.get("kind") == "crash" for e in recording.events)
    deviations: list[tuple[float, float, float, float, float]] = []  # t, dn, de, dd, angle

    def compare() -> None:
        i = sample_at.get(time_us(simulation.time_s))
        if i is None:
            return
        state = simulation.state
        if millimetre:
            replayed = (
                float32(state.north_m),
                float32(state.east_m),
                float32(start_alt - state.alt_m),
            )
        else:
            lat = round(math.degrees(state.lat_rad) * 1e7) * 1e-7
            lon = round(math.degrees(state.lon_rad) * 1e7) * 1e-7
            alt = round(state.alt_m * 1e3) * 1e-3
            replayed = (*home.to_ne(lat, lon), start_alt - alt)
        dn, de, dd = (r - c for r, c in zip(replayed, recorded_ned[i], strict=True))
        q = np.array([float32(c) for c in state.quaternion])
        angle = _quaternion_angle(truth.quaternion[i], q)
        deviations.append((simulation.time_s, dn, de, dd, angle))

    compare()
    ended = None
    steps = 0
    fault_cursor: EventCursor[ScheduledFault] = EventCursor()
    for k in range(n_steps):
        recorded_us = time_us(recording.controls_time_s[k])
        if recorded_us != time_us(simulation.time_s):
            ended = (
                f"recorded step {k} starts at t = {recorded_us / US_PER_S:.6f} s but the "
                f"replay is at t = {simulation.time_s:.6f} s (steps missing from the record)"
            )
            break
        for fault in fault_cursor.due(faults, simulation.time_s, FAULT_TIME_SLACK_S):
            world.inject(fault)
        try:
            world.step(Controls(*recording.controls[k]))
        except CrashError as error:  # the state is the crash's: compare it too
            ended = f"CrashError: {error}"
            compare()
            break
        except NonFiniteStateError as error:
            ended = f"NonFiniteStateError: {error}"
            break
        steps += 1
        compare()
        if progress is not None and steps % 1000 == 0:
            progress(steps, n_steps)
    if progress is not None:
        progress(steps, n_steps)
    d = np.array(deviations, dtype=float).reshape(-1, 5)
    position = np.linalg.norm(d[:, 1:4], axis=1)
    worst = int(np.argmax(position)) if len(position) else 0
    return ReplayCheck(
        steps=steps,
        recorded_steps=n_steps,
        samples=len(d),
        recorded_samples=len(truth),
        duration_s=steps * dt_s,
        max_position_m=float(position.max()) if len(d) else math.nan,
        rms_position_m=float(np.sqrt(np.mean(position**2))) if len(d) else math.nan,
        max_ned_m=tuple(float(x) for x in np.abs(d[:, 1:4]).max(axis=0))
        if len(d)
        else (math.nan,) * 3,  # type: ignore[arg-type]
        worst_time_s=float(d[worst, 0]) if len(d) else math.nan,
        max_attitude_rad=float(d[:, 4].max()) if len(d) else math.nan,
        rms_attitude_rad=float(np.sqrt(np.mean(d[:, 4] ** 2))) if len(d) else math.nan,
        ended=ended,
        recording_crashed=crashed,
        aircraft_changed=changed,
        millimetre_truth=millimetre,
    )


# -- streaming to a ground station -------------------------------------------------------

GCS_SCHEMES = ("udpout", "udp", "udpin", "udpbcast", "tcp", "tcpin")
HEARTBEAT_INTERVAL_US = US_PER_S  # 1 Hz (docs/PROTOCOL.md section 2)


def parse_gcs_url(url: str) -> str:
    """Check a ground-station URL (SCHEME:HOST:PORT, bridge.mavlink.url); ValueError if bad."""
    try:
        parse_link_url(url, GCS_SCHEMES)
    except LinkUrlError as error:
        raise ValueError(
            f"bad ground-station URL {url!r}: {error} (e.g. udpout:127.0.0.1:14550)"
        ) from None
    return url


def synthesized_frames(recording: Recording) -> Iterator[tuple[int, bytes]]:
    """Vehicle telemetry made from the recorded truth: (us since epoch, frame).

    The live vehicle's builders (bridge.vehicle.telemetry) on a snapshot of each
    truth sample: HEARTBEAT at 1 Hz (ArduPlane, AUTO, armed), GLOBAL_POSITION_INT
    (height above the field), ATTITUDE and VFR_HUD at each sample, from system 1,
    component 1. The truth has the true airspeed only, and no throttle (0).
    """
    mav = mavlink.MAVLink(None, srcSystem=VEHICLE_SYSTEM_ID, srcComponent=1)
    truth = recording.truth
    epoch = recording.epoch_us
    ground = 0.0
    if recording.config is not None:
        ground = recording.config["environment"].get("ground_alt_m") or 0.0
    identity = identity_named("ardupilot")
    next_heartbeat = 0
    for i in range(len(truth)):
        t_us = time_us(truth.time_s[i])
        stamp = epoch + t_us
        if t_us >= next_heartbeat:
            beat = heartbeat(identity, Mode.AUTO, True, mavlink.MAV_STATE_ACTIVE)
            yield stamp, beat.pack(mav)
            next_heartbeat = t_us + HEARTBEAT_INTERVAL_US
        s = _truth_snapshot(truth, i, t_us // 1000)
        yield stamp, global_position_int(s, ground).pack(mav)
        yield stamp, attitude(s).pack(mav)
        yield stamp, vfr_hud(s).pack(mav)


def _truth_snapshot(truth: TruthSamples, i: int, time_boot_ms: int) -> Snapshot:
    """The truth sample ``i`` as a telemetry snapshot (true airspeed, no throttle)."""
    w, x, y, z = (float(c) for c in truth.quaternion[i])
    roll, pitch, yaw = frames.quaternion_to_euler(w, x, y, z)
    p, q, r = (float(c) for c in truth.rates_radps[i])
    vn, ve, vd = (float(c) for c in truth.velocity_ned_mps[i])
    return Snapshot(
        time_boot_ms=time_boot_ms,
        lat_deg=float(truth.lat_deg[i]),
        lon_deg=float(truth.lon_deg[i]),
        alt_msl_m=float(truth.alt_m[i]),
        velocity_ned_mps=(vn, ve, vd),
        roll_rad=roll,
        pitch_rad=pitch,
        heading_rad=yaw,
        rates_body_radps=(p, q, r),
        quaternion=(w, x, y, z),
        airspeed_mps=float(truth.true_airspeed_mps[i]),
        throttle=0.0,
    )


def gcs_frames(recording: Recording) -> tuple[str, list[tuple[int, bytes]]]:
    """("recorded" | "synthesized", the frames a ground station is sent)."""
    if recording.vehicle_frames:
        return "recorded", list(recording.vehicle_frames)
    return "synthesized", list(synthesized_frames(recording))


def stream_to_gcs(
    recording: Recording,
    url: str,
    speed: float = 1.0,
    progress: Callable[[int, int], None] | None = None,
) -> int:
    """Send the ground station's frames to ``url`` at ``speed`` x the recorded pace.

    ``speed`` math.inf: as fast as possible. Returns the number of frames sent. The
    stream keeps the recorded pace: frames late after a stall go out at once.
    """
    pacer = Pacer(speed, max_lag_s=math.inf, min_sleep_s=0.0)  # (ValueError: speed <= 0)
    parse_gcs_url(url)
    _, to_send = gcs_frames(recording)
    if not to_send:
        raise ReplayError(f"{recording.path}: nothing to stream (no vehicle frames, no truth)")
    connection = mavutil().mavlink_connection(url, source_system=VEHICLE_SYSTEM_ID)
    try:
        first = to_send[0][0]
        pacer.start(0.0)
        for n, (stamp, frame) in enumerate(to_send, 1):
            pacer.wait((stamp - first) / US_PER_S)  # [s] since the first frame
            connection.write(frame)
            if progress is not None and (n % 500 == 0 or n == len(to_send)):
                progress(n, len(to_send))
    finally:
        connection.close()
    return len(to_send)
