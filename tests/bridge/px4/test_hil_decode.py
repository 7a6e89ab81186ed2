"""bridge.px4.hil_decode is the exact inverse of bridge.px4.hil_messages, through MAVLink frames.

Readings and truth come from a real seeded World in trimmed flight; each is encoded
as the simulator does (hil_messages -> pymavlink pack), parsed back as PX4's side
does and decoded. The only differences allowed are the wire's own quantisation:
float32 (relative 2^-24 per rounding), degE7, mm, cm/s, cdeg and milli-g.
Also: fields_updated selects the readings, and channels_from_controls inverts
controls_from_channels.
"""

import math
import os

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

from bridge.px4.hil_decode import HilState, decode, gps_reading, hil_state, sensor_readings
from bridge.px4.hil_messages import (
    HilSensorFields,
    SensorLatch,
    hil_gps,
    hil_sensor,
    hil_state_quaternion,
)
from bridge.px4.run import FlyRequest, build_world
from sitl.model.state import Controls
from sitl.profile.actuators import (
    ActuatorFunction,
    ActuatorMap,
    Channel,
    channels_from_controls,
    controls_from_channels,
)
from sitl.profile.aircraft import load_aircraft
from sitl.sensors import (
    AccelReading,
    AirspeedReading,
    BaroReading,
    GpsFixType,
    GpsReading,
    GyroReading,
    MagReading,
)

C172 = load_aircraft("c172")
FLOAT32_REL = 2.0**-24  # float32 rounding, relative
STEPS = 300  # 1.2 s at 250 Hz: every sensor reports (GPS at 10 Hz, baro 50 Hz)


def wire(message_encoded) -> object:
    """Pack one message as the simulator sends it and parse it back as PX4 does."""
    sender = mavlink.MAVLink(None, 1, 51)
    data = message_encoded.pack(sender)
    receiver = mavlink.MAVLink(None, 1, 1)
    (parsed,) = receiver.parse_buffer(data)
    return parsed


def encoder():
    return mavlink.MAVLink(None, 1, 51)


@pytest.fixture(scope="module")
def flight():
    """(time, readings, truth) of each of STEPS steps of a seeded air start."""
    world, controls = build_world(FlyRequest(aircraft=C172, air_start=True, seed=5))
    steps = []
    for _ in range(STEPS):
        readings = world.step(controls)
        steps.append((world.time_s, readings, world.simulation.truth()))
    return steps


def values(reading) -> tuple[float, ...]:
    """The measured numbers of a reading (SI)."""
    if isinstance(reading, AccelReading):
        return reading.specific_force_body_mps2
    if isinstance(reading, GyroReading):
        return reading.angular_rate_body_radps
    if isinstance(reading, MagReading):
        return reading.field_body_gauss
    if isinstance(reading, BaroReading):
        return (reading.pressure_pa, reading.temperature_k)
    return (reading.differential_pressure_pa,)


def close32(a: float, b: float) -> bool:
    return abs(a - b) <= 2.0 * FLOAT32_REL * max(abs(a), abs(b)) + 1e-30


def test_hil_sensor_gives_back_the_fresh_readings_in_order_to_float32(flight):
    latch = SensorLatch()
    mav = encoder()
    seen = {AccelReading: 0, GyroReading: 0, MagReading: 0, BaroReading: 0, AirspeedReading: 0}
    for now_s, readings, _ in flight:
        latch.update(readings)
        decoded = sensor_readings(wire(mav.hil_sensor_encode(**hil_sensor(now_s, latch))))
        expected = [r for r in readings if not isinstance(r, GpsReading)]
        assert [type(r) for r in decoded] == [type(r) for r in expected]
        for got, sent in zip(decoded, expected, strict=True):
            seen[type(got)] += 1
            assert abs(got.time_s - sent.time_s) < 0.5e-6  # time_usec: 1 us
            pairs = zip(values(got), values(sent), strict=True)
            for a, b in pairs:
                # hPa and deg C in float32, then back: two roundings at most
                assert abs(a - b) <= 4.0 * FLOAT32_REL * max(abs(a), abs(b), 300.0), (got, sent)
    # rates: IMU every step, mag 100 Hz, baro and airspeed 50 Hz over 1.2 s
    assert seen[AccelReading] == seen[GyroReading] == STEPS
    assert seen[MagReading] == pytest.approx(120, abs=2)
    assert seen[BaroReading] == seen[AirspeedReading] == pytest.approx(60, abs=2)


def test_a_group_counts_only_with_all_its_bits_set():
    mav = encoder()
    latch = SensorLatch(accel_mps2=(0.1, 0.2, -9.8), gyro_radps=(0.01, 0.02, 0.03))
    fields = hil_sensor(1.0, latch)
    for bits, kinds in (
        (0, []),
        (int(HilSensorFields.ACCEL), [AccelReading]),
        (0x3, []),  # two of the three accel bits
        (int(HilSensorFields.ACCEL | HilSensorFields.GYRO), [AccelReading, GyroReading]),
        (0x1800, []),  # BARO without bit 9
        (0x1FFF, [AccelReading, GyroReading, MagReading, BaroReading, AirspeedReading]),
        (0x1FFF | int(HilSensorFields.RESET), [AccelReading, GyroReading, MagReading,
                                               BaroReading, AirspeedReading]),
    ):  # fmt: skip
        message = wire(mav.hil_sensor_encode(**{**fields, "fields_updated": bits}))
        assert [type(r) for r in sensor_readings(message)] == kinds, hex(bits)
    (accel,) = sensor_readings(
        wire(mav.hil_sensor_encode(**{**fields, "fields_updated": int(HilSensorFields.ACCEL)}))
    )
    assert accel.time_s == 1.0
    assert accel.specific_force_body_mps2 == pytest.approx((0.1, 0.2, -9.8), rel=1e-7)


def test_hil_gps_gives_back_the_fix_to_its_integer_units(flight):
    mav = encoder()
    fixes = [(t, r) for t, readings, _ in flight for r in readings if isinstance(r, GpsReading)]
    assert len(fixes) == pytest.approx(12, abs=1)  # 10 Hz
    for now_s, sent in fixes:
        got = gps_reading(wire(mav.hil_gps_encode(**hil_gps(now_s, sent))))
        assert got.time_s == pytest.approx(now_s, abs=0.5e-6)
        assert got.fix_type is GpsFixType.FIX_3D
        assert got.satellites_visible == sent.satellites_visible
        assert abs(got.lat_deg - sent.lat_deg) <= 0.5e-7 + 1e-12  # degE7
        assert abs(got.lon_deg - sent.lon_deg) <= 0.5e-7 + 1e-12
        assert abs(got.alt_msl_m - sent.alt_msl_m) <= 0.5e-3 + 1e-9  # mm
        for a, b in zip(got.velocity_ned_mps, sent.velocity_ned_mps, strict=True):
            assert abs(a - b) <= 0.005 + 1e-9  # cm/s
        assert abs(got.ground_speed_mps - sent.ground_speed_mps) <= 0.005 + 1e-9
        assert abs(got.eph_m - sent.eph_m) <= 0.005 + 1e-9  # cm
        assert abs(got.epv_m - sent.epv_m) <= 0.005 + 1e-9
        assert sent.course_over_ground_deg is not None
        assert abs(got.course_over_ground_deg - sent.course_over_ground_deg) <= 0.005 + 1e-9
        assert math.isnan(got.speed_accuracy_mps)  # not on the wire


def test_hil_gps_unknowns_and_fix_types():
    mav = encoder()
    base = {
        "time_usec": 2_000_000, "fix_type": 3, "lat": 351452000, "lon": -1067953000,
        "alt": 1779000, "eph": 65535, "epv": 65535, "vel": 65535, "vn": 300, "ve": -400,
        "vd": 10, "cog": 65535, "satellites_visible": 10, "id": 0, "yaw": 0,
    }  # fmt: skip
    got = gps_reading(wire(mav.hil_gps_encode(**base)))
    assert got.course_over_ground_deg is None
    assert math.isnan(got.eph_m) and math.isnan(got.epv_m)
    assert got.ground_speed_mps == pytest.approx(5.0)  # hypot(3, -4) when vel is unknown
    assert (got.lat_deg, got.lon_deg, got.alt_msl_m) == (35.1452, -106.7953, 1779.0)
    for wire_fix, fix in ((0, GpsFixType.NO_GPS), (1, GpsFixType.NO_FIX), (2, GpsFixType.FIX_2D),
                          (3, GpsFixType.FIX_3D), (6, GpsFixType.FIX_3D)):  # fmt: skip
        message = wire(mav.hil_gps_encode(**{**base, "fix_type": wire_fix}))
        assert gps_reading(message).fix_type is fix


def test_hil_state_quaternion_gives_back_the_truth(flight):
    mav = encoder()
    for _, _, truth in flight[::25]:
        state = hil_state(wire(mav.hil_state_quaternion_encode(**hil_state_quaternion(truth))))
        assert isinstance(state, HilState)
        assert state.time_s == pytest.approx(truth.time_s, abs=0.5e-6)
        assert state.quaternion == pytest.approx(truth.quaternion, abs=1e-7)
        for a, b in zip(state.angular_rate_body_radps, truth.angular_rate_body_radps, strict=True):
            assert close32(a, b)
        assert abs(state.lat_deg - truth.lat_deg) <= 0.5e-7 + 1e-12
        assert abs(state.lon_deg - truth.lon_deg) <= 0.5e-7 + 1e-12
        assert abs(state.alt_msl_m - truth.alt_msl_m) <= 0.5e-3 + 1e-9
        for a, b in zip(state.velocity_ned_mps, truth.velocity_ned_mps, strict=True):
            assert abs(a - b) <= 0.005 + 1e-9
        assert abs(state.true_airspeed_mps - truth.true_airspeed_mps) <= 0.005 + 1e-9
        # equivalent airspeed: below the true airspeed at 2 km (sqrt(rho / rho0) ~ 0.9)
        assert 0.85 * truth.true_airspeed_mps < state.indicated_airspeed_mps
        assert state.indicated_airspeed_mps < truth.true_airspeed_mps
        milli_g = 9.80665e-3
        for a, b in zip(
            state.specific_force_body_mps2, truth.specific_force_body_mps2, strict=True
        ):
            assert abs(a - b) <= 0.5 * milli_g + 1e-9


def test_decode_dispatches_on_the_message_type(flight):
    mav = encoder()
    now_s, readings, truth = flight[-1]
    latch = SensorLatch()
    latch.update(readings)
    sensor = list(decode(wire(mav.hil_sensor_encode(**hil_sensor(now_s, latch)))))
    assert all(not isinstance(r, HilState) for r in sensor) and sensor
    (state,) = decode(wire(mav.hil_state_quaternion_encode(**hil_state_quaternion(truth))))
    assert isinstance(state, HilState)
    heartbeat = wire(mav.heartbeat_encode(1, 12, 0, 0, 3))
    assert list(decode(heartbeat)) == []


def test_a_null_quaternion_is_refused_naming_the_field(flight):
    from bridge.px4.hil_decode import HilDecodeError

    mav = encoder()
    fields = {**hil_state_quaternion(flight[0][2]), "attitude_quaternion": [0.0, 0.0, 0.0, 0.0]}
    with pytest.raises(HilDecodeError, match="attitude_quaternion"):
        hil_state(wire(mav.hil_state_quaternion_encode(**fields)))


# --- the channel map's inverse


@pytest.mark.parametrize(
    "controls",
    [
        Controls(),
        Controls(aileron=0.3, elevator=-0.2, rudder=0.1, throttle=0.75),
        Controls(aileron=-1.0, elevator=1.0, rudder=-1.0, throttle=1.0),
    ],
)
def test_channels_from_controls_inverts_the_px4_1030_map(controls):
    actuator_map = C172.actuators
    channels = channels_from_controls(actuator_map, controls)
    assert len(channels) == 16
    # PX4 1030: rudder 2, throttle 4, left aileron 5 (reversed), right 6, elevator 7
    assert channels[2] == controls.rudder and channels[4] == controls.throttle
    assert channels[5] == -controls.aileron and channels[6] == controls.aileron
    assert channels[7] == controls.elevator
    assert [channels[k] for k in (0, 1, 3, 8, *range(9, 16))] == [0.0] * 11  # flaps, unused
    assert controls_from_channels(actuator_map, channels) == controls


def test_channels_from_controls_with_scale_clips_and_drops_the_brake():
    f = ActuatorFunction
    actuator_map = ActuatorMap(
        (Channel(0, f.ELEVATOR, scale=0.5), Channel(1, f.THROTTLE), Channel(2, f.AILERON_RIGHT))
    )
    controls = Controls(aileron=0.2, elevator=0.3, throttle=0.4, brake=1.0)
    channels = channels_from_controls(actuator_map, controls)
    assert channels[:3] == [pytest.approx(0.6), 0.4, 0.2]
    assert controls_from_channels(actuator_map, channels) == Controls(
        aileron=0.2, elevator=pytest.approx(0.3), throttle=0.4
    )
    assert channels_from_controls(actuator_map, Controls(elevator=0.8))[0] == 1.0  # clipped


# --- the fast reader against pymavlink's parser


def stream_of_frames(flight) -> bytes:
    """What a simulator and its peer may put on the wire: HIL frames and others."""
    mav = encoder()
    latch = SensorLatch()
    chunks = []
    for k, (now_s, readings, truth) in enumerate(flight[:60]):
        latch.update(readings)
        chunks.append(mav.hil_sensor_encode(**hil_sensor(now_s, latch)).pack(mav))
        for r in readings:
            if isinstance(r, GpsReading):
                chunks.append(mav.hil_gps_encode(**hil_gps(now_s, r)).pack(mav))
        chunks.append(mav.hil_state_quaternion_encode(**hil_state_quaternion(truth)).pack(mav))
        if k == 3:
            chunks.append(mav.command_ack_encode(511, 0, 0, 0, 1, 1).pack(mav))
        if k == 7:
            chunks.append(b"\x01\x02garbage\x03")
        if k == 11:  # a HIL_SENSOR with a broken checksum
            bad = bytearray(mav.hil_sensor_encode(**hil_sensor(now_s, latch)).pack(mav))
            bad[-1] ^= 0xFF
            chunks.append(bytes(bad))
        if k == 13:
            chunks.append(mav.heartbeat_encode(1, 12, 0, 0, 3).pack(mav))
    return b"".join(chunks)


def as_dict(message) -> dict:
    if hasattr(message, "_asdict"):
        return {k: v for k, v in message._asdict().items()}
    return {k: v for k, v in message.to_dict().items() if k != "mavpackettype"}


def test_the_reader_gives_what_pymavlink_gives_whatever_the_chunking(flight):
    from bridge.px4.hil_decode import HilFrameReader

    data = stream_of_frames(flight)
    expected = mavlink.MAVLink(None, 1, 1)
    expected.robust_parsing = True
    want = [(m.get_type(), as_dict(m)) for m in expected.parse_buffer(data)]
    kinds = {kind for kind, _ in want}
    assert {"HIL_SENSOR", "HIL_GPS", "HIL_STATE_QUATERNION", "COMMAND_ACK", "HEARTBEAT"} <= kinds
    assert "BAD_DATA" in kinds
    for chunk in (1, 7, 64, 1000, len(data)):
        receiver = mavlink.MAVLink(None, 1, 1)
        receiver.robust_parsing = True
        reader = HilFrameReader(receiver)
        got = []
        for k in range(0, len(data), chunk):
            got.extend(reader.read(data[k : k + chunk]))
        assert reader.pending == 0
        good = [(m.get_type(), as_dict(m)) for m in got if m.get_type() != "BAD_DATA"]
        assert good == [w for w in want if w[0] != "BAD_DATA"], chunk
        assert any(m.get_type() == "BAD_DATA" for m in got)  # the garbage and the bad CRC


def test_the_reader_keeps_a_frame_cut_in_two_until_it_is_whole(flight):
    from bridge.px4.hil_decode import HilFrameReader

    data = stream_of_frames(flight[:1])
    reader = HilFrameReader(mavlink.MAVLink(None, 1, 1))
    assert reader.read(data[:20]) == []
    assert reader.pending == 20
    messages = reader.read(data[20:])
    assert messages[0].get_type() == "HIL_SENSOR"
    assert reader.pending == 0
    decoded = sensor_readings(messages[0])
    assert decoded and decoded[0].time_s == pytest.approx(flight[0][0], abs=1e-6)


def test_x25_crc_is_pymavlinks():
    from pymavlink.generator.mavcrc import x25crc

    from bridge.px4.hil_codec import x25_crc  # (the one checksum of the bridge)

    for data in (b"", b"\x00", b"123456789", bytes(range(256)) * 3):
        assert x25_crc(data) == x25crc(data).crc
    assert x25_crc(b"123456789") == 0x6F91  # CRC-16/MCRF4XX check value
