"""The streams' schedules: R per simulated second and at most R per wall second.

Pure: the schedules are driven with simulated and wall times written down here, as
the runner's pacer (bridge.run.pacer) can give them. At real time (the wall clock
within the pacer's lag of the simulated one) the wall clock holds nothing back, so
the frames are those of the simulated schedule alone; faster than real time a
stream gets its rate per wall second.
"""

import math

import pytest

from bridge.run.pacer import MAX_LAG_S, MIN_SLEEP_S
from bridge.vehicle.streams import (
    DEFAULT_RATES_HZ,
    LOOK_WALL_S,
    TICK_S,
    WALL_BURST_S,
    PeerStreams,
    WallGate,
)
from bridge.vehicle.telemetry import S as M

ATTITUDE = M.MAVLINK_MSG_ID_ATTITUDE
SIM_S = 60.0  # simulated seconds of each schedule
UPDATE_S = 0.02  # the built-in autopilot's loop (50 Hz): after_step's calls


def schedule(wall_of_sim, sim_s: float = SIM_S) -> list[tuple[float, int]]:
    """(simulated time, message id) of every frame of one peer's default streams."""
    streams = PeerStreams()
    sent = []
    for k in range(round(sim_s / UPDATE_S)):
        now = k * UPDATE_S
        sent += [(now, m) for m in streams.due(now, wall_of_sim(now))]
    return sent


def sim_only(now: float) -> float:
    """A wall clock so slow that only the simulated schedule counts (the reference)."""
    return now * 1.0e6


def paced_at_real_time(now: float) -> float:
    """The wall clock at real time, the pacer's worst case, once a second: behind by up
    to MAX_LAG_S (a slow stretch), then caught up flat out (the wall clock standing
    while the simulation runs), and ahead by MIN_SLEEP_S throughout."""
    phase = math.fmod(now, 1.0)
    catch_up_from = 1.0 - MAX_LAG_S
    if phase < catch_up_from:
        behind = MAX_LAG_S * phase / catch_up_from
    else:
        behind = MAX_LAG_S - (phase - catch_up_from)
    return now + behind - MIN_SLEEP_S


def test_the_burst_allowance_covers_the_pacers_lag():
    # at real time the simulated clock gains at most MAX_LAG_S + MIN_SLEEP_S (and an
    # update) on the wall clock: the lent frames must cover it
    assert WALL_BURST_S > MAX_LAG_S + MIN_SLEEP_S + UPDATE_S
    assert LOOK_WALL_S < TICK_S  # at real time the looks at the links are never held


def test_at_real_time_the_stream_is_the_simulated_schedule():
    reference = schedule(sim_only)
    assert schedule(paced_at_real_time) == reference
    assert schedule(lambda now: now) == reference  # exactly real time
    attitude = [t for t, m in reference if m == ATTITUDE]
    assert len(attitude) == pytest.approx(SIM_S * DEFAULT_RATES_HZ[ATTITUDE], abs=1)


@pytest.mark.parametrize("speed", [2.0, 10.0, 250.0, 1.0e4])
def test_faster_than_real_time_a_stream_gets_its_rate_per_wall_second(speed):
    sent = schedule(lambda now: now / speed)
    wall_s = SIM_S / speed
    for msg_id, hz in DEFAULT_RATES_HZ.items():
        count = sum(1 for _, m in sent if m == msg_id)
        # at most the rate per wall second and the lent burst (one more at the start)
        assert count <= hz * (wall_s + WALL_BURST_S) + 2, (msg_id, count)
        # at least the rate per wall second (or every frame there is, when fewer)
        assert count >= min(hz * wall_s, hz * SIM_S) - 1, (msg_id, count)


def test_slower_than_real_time_the_rate_is_per_simulated_second():
    assert schedule(lambda now: 3.0 * now) == schedule(sim_only)


def test_the_wall_gate_lends_a_burst_then_holds_to_the_rate():
    gate = WallGate(burst_s=1.0)
    let_through = sum(gate.allow(7, 0.1, 0.0) for _ in range(100))
    assert let_through == 11  # one now, ten lent
    assert not gate.allow(7, 0.1, 0.05)
    assert gate.allow(7, 0.1, 0.1)
    assert gate.allow(8, 0.1, 0.1)  # keys are independent
