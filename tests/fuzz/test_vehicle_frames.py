"""The frame fuzzer: CRC-correct MAVLink 2 frames with random payloads, to a real vehicle.

For every message id the vehicle handles (bridge.vehicle: its own handlers, the
mission and parameter protocols, HEARTBEAT) and a few it does not, frames with
random field values and a right checksum (tests/support/fuzzing.py) go over
loopback UDP to a MavlinkVehicle flying in a thread (tests/support/vehicle_harness.py),
addressed to it most of the time, with real command ids, real parameter names and
the values a decoder trips on (NaN, infinities, the types' bounds). Afterwards the
vehicle is alive (its thread raised nothing), answers PING and sends HEARTBEATs, and
its physics state is finite; every frame sent is accounted for: received, or
counted malformed or of an unknown id; no handler failed (the vehicle catches and
counts a handler's ValueError, TypeError, ArithmeticError: a value no check
foresaw); and the test prints the counts of what was dropped (malformed, unknown,
not addressed to the vehicle, unsupported commands).

Random frames almost never make a whole mission upload, so a second fuzzer uploads
missions of random items (real commands, frames and positions most of the time, any
values the rest) in the protocol's order to a vehicle in AUTO.

Bounded in the normal suite: ``FRAMES_PER_ID`` frames per id and
``MISSION_UPLOADS`` uploads from seed 0 (a few seconds); ``SITL_FUZZ_EXAMPLES=N``
sends N per id and makes N uploads from a random seed (named in the assertion
messages; ``SITL_FUZZ_SEED`` replays it), see tests/support/fuzzing.py.
"""

import inspect
import math
import random
import re
import socket
import time
from collections.abc import Callable

import numpy as np
import pytest
from fuzzing import FrameFuzzer, examples, one_of, seed
from vehicle_harness import HOME, Gcs, VehicleHarness

from bridge.mavlink.dialect import mavlink
from bridge.vehicle import commands as vehicle_commands
from bridge.vehicle.inbound import Inbound
from bridge.vehicle.mission_items import GLOBAL_FRAMES, POSITION_COMMANDS
from bridge.vehicle.mission_protocol import MissionProtocol
from sitl.autopilot.mission.executor import Command, MissionItem
from sitl.autopilot.modes import Mode
from sitl.sim.simulation import NonFiniteStateError

pytestmark = pytest.mark.process  # sockets with a peer

FRAMES_PER_ID = 60
BATCH_FRAMES = 40  # frames sent before waiting for the vehicle to read them
READ_TIMEOUT_S = 30.0  # wall: the vehicle reads every 0.1 s of simulated time
PING_TRIES = 10
PING_TIMEOUT_S = 3.0  # wall, per PING
PARAMS_MESSAGES = ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET")
NOT_HANDLED = ("RADIO_STATUS", "RC_CHANNELS_OVERRIDE", "SET_POSITION_TARGET_LOCAL_NED")
HANDLED = sorted({"HEARTBEAT", *Inbound._HANDLERS, *MissionProtocol._HANDLERS, *PARAMS_MESSAGES})
# every MAV_CMD the vehicle's command module names, and every mission command
COMMANDS = sorted(
    {getattr(mavlink, n) for n in re.findall(r"MAV_CMD_\w+", inspect.getsource(vehicle_commands))}
    | {int(c) for c in Command}
)
MISSION = [MissionItem.waypoint(*HOME.to_geodetic(2000.0, 0.0), 300.0)] * 2


def message_id(name: str) -> int:
    """The dialect's id of message ``name``."""
    return int(getattr(mavlink, f"MAVLINK_MSG_ID_{name}"))


def wait_read(
    harness: VehicleHarness, accounted: Callable[[], int], target: int, seed_: int
) -> None:
    """Wait until the vehicle has accounted for ``target`` frames (or it died)."""
    deadline = time.monotonic() + READ_TIMEOUT_S
    while accounted() < target:
        assert harness.error is None, f"seed {seed_}: the vehicle died: {harness.error!r}"
        assert time.monotonic() < deadline, (
            f"seed {seed_}: {accounted()} of {target} frames accounted for in {READ_TIMEOUT_S} s"
        )
        time.sleep(0.01)


def test_crc_correct_random_frames_of_every_handled_id_leave_the_vehicle_flying():
    seed_ = seed()
    rng = random.Random(seed_)
    with VehicleHarness(speed=4.0, mission=MISSION) as harness:
        gcs = Gcs(harness.port)
        gcs.wait("HEARTBEAT")
        vehicle = harness.vehicle
        assert vehicle.params is not None
        names = [s.name.encode("ascii") for s in vehicle.params.table.specs]
        fuzzer = FrameFuzzer(
            rng,
            picks={
                "target_system": one_of((vehicle.sysid, 0)),
                "target_component": one_of((vehicle.compid, 0)),
                "command": one_of(COMMANDS),
                "param_id": one_of(names),
                "message_id": one_of(sorted(mavlink.mavlink_map)),
            },
        )
        ids = [message_id(n) for n in (*HANDLED, *NOT_HANDLED)]
        frames = [fuzzer.frame(i) for i in ids for _ in range(examples(FRAMES_PER_ID))]
        rng.shuffle(frames)
        stats = vehicle.stats

        def accounted() -> int:
            return stats.received + stats.malformed + stats.unknown_ids

        socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(3)]
        try:
            start = accounted()
            for k, frame in enumerate(frames):
                rng.choice(socks).sendto(frame, ("127.0.0.1", harness.port))
                if k % BATCH_FRAMES == BATCH_FRAMES - 1:
                    wait_read(harness, accounted, start + k + 1, seed_)
            wait_read(harness, accounted, start + len(frames), seed_)
        finally:
            for sock in socks:
                sock.close()
        print(
            f"seed {seed_}: {len(frames)} frames of {len(ids)} ids: received "
            f"{stats.received}, malformed {stats.malformed}, unknown ids {stats.unknown_ids}, "
            f"not for us {stats.not_for_us}, unsupported commands {stats.unsupported}, "
            f"handling errors {stats.errors} (last: {vehicle.last_error})"
        )
        assert accounted() - start == len(frames), f"seed {seed_}"
        assert harness.error is None, f"seed {seed_}: {harness.error!r}"
        # a handler that raised (caught, counted, said in a STATUSTEXT) met a value no
        # check foresaw: each is a check to write
        assert stats.errors == 0, f"seed {seed_}: {stats.errors} failed, last {vehicle.last_error}"
        state = harness.loop.world.simulation.state_array
        assert np.all(np.isfinite(state)), f"seed {seed_}: physics state {state}"
        # a crash is a flight the fuzz flew (it may disarm, dive, cut the throttle)
        assert harness.loop.error is None or not harness.loop.error.startswith(
            NonFiniteStateError.__name__
        ), f"seed {seed_}: {harness.loop.error}"
        # the fuzz asks for floods of telemetry that may fill the station's UDP buffer
        # and lose datagrams: ping as a client does, again until answered
        for ping_seq in range(PING_TRIES):
            gcs.mav.ping_send(int(time.time() * 1e6), ping_seq, 0, 0)
            try:
                gcs.wait("PING", lambda m, s=ping_seq: m.seq == s, timeout_s=PING_TIMEOUT_S)
                break
            except AssertionError:
                continue
        else:
            raise AssertionError(f"seed {seed_}: no answer to {PING_TRIES} PINGs after the fuzz")
        gcs.wait("HEARTBEAT", timeout_s=PING_TIMEOUT_S)
        print(f"seed {seed_}: after the fuzz: {harness.loop.error or 'flying'}")
        gcs.close()


MISSION_UPLOADS = 24
UPLOAD_ITEMS = 3
PICK_RATE = 0.9  # mostly real commands, frames and positions: else all is refused


def test_random_missions_uploaded_in_protocol_order_are_refused_or_flown_finite():
    """Uploads of random items (real commands and frames, any values) in protocol order.

    Each ends in a MISSION_ACK; an accepted mission has every position in range and
    finite (bridge.vehicle.mission_protocol's checks), and flying it (in AUTO, from
    the upload on) leaves the physics finite.
    """
    seed_ = seed()
    rng = random.Random(seed_)
    north, east = HOME.to_geodetic(2000.0, 0.0), HOME.to_geodetic(0.0, 2000.0)
    lats, lons = (north[0], east[0], -90.0, 90.0), (north[1], east[1], -180.0, 180.0)
    common = {
        "command": one_of([int(c) for c in Command]),
        "frame": one_of(sorted(GLOBAL_FRAMES | {mavlink.MAV_FRAME_MISSION})),
        "current": one_of((0,)),
        "z": one_of((300.0, 0.0, -50.0, 1e5)),  # (the out-of-range ones: the random values)
    }
    fuzzers = {  # positions mostly near home (else nearly every item is refused)
        message_id("MISSION_ITEM_INT"): FrameFuzzer(
            rng,
            picks={
                **common,
                "x": one_of([round(v * 1e7) for v in lats]),
                "y": one_of([round(v * 1e7) for v in lons]),
            },
            pick_rate=PICK_RATE,
        ),
        message_id("MISSION_ITEM"): FrameFuzzer(
            rng, picks={**common, "x": one_of(lats), "y": one_of(lons)}, pick_rate=PICK_RATE
        ),
    }
    kinds = sorted(fuzzers)
    accepted = 0
    with VehicleHarness(speed=4.0, mission=MISSION, mode=Mode.AUTO) as harness:
        gcs = Gcs(harness.port)
        gcs.wait("HEARTBEAT")
        for _ in range(examples(MISSION_UPLOADS)):
            kind = rng.choice(kinds)
            gcs.mav.mission_count_send(1, 1, rng.randint(1, UPLOAD_ITEMS), 0)
            while True:
                reply = gcs.wait(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"])
                if reply.get_type() == "MISSION_ACK":
                    break
                values = fuzzers[kind].values(kind)
                cls = mavlink.mavlink_map[kind]
                message = cls(**dict(zip(cls.ordered_fieldnames, values, strict=False)))
                # addressed to the vehicle, in this upload: what the protocol needs
                message.seq, message.mission_type = reply.seq, 0
                message.target_system, message.target_component = 1, 1
                gcs.mav.send(message)
            if reply.type == mavlink.MAV_MISSION_ACCEPTED:
                accepted += 1
                for item in harness.loop.autopilot.mission_items:
                    if item.command in POSITION_COMMANDS:
                        position = (item.lat_deg, item.lon_deg, item.alt_m)
                        assert all(map(math.isfinite, position)), f"seed {seed_}: {item}"
                        assert abs(item.lat_deg) <= 90 and abs(item.lon_deg) <= 180, item
            assert harness.error is None, f"seed {seed_}: {harness.error!r}"
        gcs.collect("HEARTBEAT", 2.0)  # (fly what was accepted for a while)
        state = harness.loop.world.simulation.state_array
        assert np.all(np.isfinite(state)), f"seed {seed_}: physics state {state}"
        print(f"seed {seed_}: {accepted} of {examples(MISSION_UPLOADS)} random missions accepted")
        gcs.close()
