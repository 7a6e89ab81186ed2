"""Telemetry per wall second: at --speed max a station gets about the rate it asked for.

A real pymavlink ground station on the vehicle's ephemeral port counts the ATTITUDE
frames it receives per wall second (bridge.vehicle.streams: a rate is R per
simulated second and at most R per wall second). At max speed the simulation runs
hundreds of times faster than the wall clock; the station must still get about its
rate, not hundreds of times more. At real time nothing changes: every frame of the
simulated schedule arrives, one every interval of simulated time. No timing limits
on our speed: the bounds are frame counts, taken against both clocks.
"""

import itertools
import math
import time

from vehicle_harness import Gcs, VehicleHarness

from bridge.vehicle.streams import DEFAULT_RATES_HZ, WALL_BURST_S
from bridge.vehicle.telemetry import S as M

ATTITUDE = M.MAVLINK_MSG_ID_ATTITUDE
ASKED_HZ = 20.0  # what the station asks for with SET_MESSAGE_INTERVAL
WINDOW_S = 3.0  # wall seconds counted
UPDATE_MS = 20  # the built-in autopilot's update (50 Hz): frames go out on updates
TOLERANCE = 1.25  # frames received in bunches by a loaded machine's scheduler


def window_of(gcs: Gcs, seconds: float) -> tuple[list[int], float]:
    """time_boot_ms of every ATTITUDE received over ``seconds`` of wall time; the wall
    seconds it took."""
    start = time.monotonic()
    frames = gcs.collect("ATTITUDE", seconds)
    return [m.time_boot_ms for m in frames], time.monotonic() - start


def test_at_max_speed_a_station_gets_its_rate_per_wall_second():
    with VehicleHarness(speed=math.inf) as harness:
        gcs = Gcs(harness.port)
        gcs.wait("ATTITUDE")
        ack = gcs.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, ATTITUDE, 1.0e6 / ASKED_HZ)
        assert ack.result == M.MAV_RESULT_ACCEPTED
        gcs.collect("ATTITUDE", WALL_BURST_S + 0.5)  # the lent burst spent
        stamps, wall_s = window_of(gcs, WINDOW_S)
        gcs.close()
    assert stamps, "no ATTITUDE at all"
    sim_s = (stamps[-1] - stamps[0]) / 1000.0
    # not hundreds of times more than asked per wall second (it was thousands)
    assert len(stamps) <= ASKED_HZ * wall_s * TOLERANCE + 2, (len(stamps), wall_s, sim_s)
    # and at least about the rate asked for: per wall second, or per simulated second
    # when the machine is so loaded that the simulation runs slower than real time
    assert len(stamps) >= ASKED_HZ * min(wall_s, sim_s) / TOLERANCE - 2, (len(stamps), sim_s)


def test_at_real_time_every_frame_of_the_simulated_schedule_arrives():
    with VehicleHarness(speed=1.0) as harness:
        gcs = Gcs(harness.port)
        gcs.wait("ATTITUDE")
        stamps, _ = window_of(gcs, WINDOW_S)
        gcs.close()
    interval_ms = 1000.0 / DEFAULT_RATES_HZ[ATTITUDE]
    gaps = [b - a for a, b in itertools.pairwise(stamps)]
    assert len(gaps) >= WINDOW_S * DEFAULT_RATES_HZ[ATTITUDE] / 2, len(gaps)
    # one every interval of simulated time (on the update at or after it): none
    # held back, none skipped, none extra
    assert all(abs(gap - interval_ms) <= UPDATE_MS + 1 for gap in gaps), gaps
    assert abs(sum(gaps) - interval_ms * len(gaps)) <= UPDATE_MS + 1, gaps
