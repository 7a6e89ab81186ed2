"""bridge.run.pacer: when a simulated time is due on the wall clock, and the re-anchoring."""

import math

import pytest

from bridge.run.pacer import Pacer


def test_a_later_time_is_due_at_its_share_of_the_speed():
    pacer = Pacer(4.0)
    pacer.start(10.0)
    assert pacer.due(12.0) == pytest.approx(pacer.wall0 + 0.5)


def test_far_behind_it_re_anchors_instead_of_catching_up():
    pacer = Pacer(1.0, max_lag_s=0.25)
    pacer.start(0.0)
    pacer.wall0 -= 10.0  # as if the process had stalled for 10 s
    due = pacer.due(1.0)
    assert pacer.sim0 == 1.0 and due == pacer.wall0  # the stalled time is not made up
    slept: list[float] = []
    pacer.wait(1.0, slept.append)
    assert slept == []  # due now: nothing to wait for


def test_an_unbounded_lag_keeps_the_pace_of_the_record():
    pacer = Pacer(1.0, max_lag_s=math.inf)
    pacer.start(0.0)
    pacer.wall0 -= 10.0
    assert pacer.due(1.0) == pytest.approx(pacer.wall0 + 1.0)
    assert pacer.sim0 == 0.0


def test_ahead_it_sleeps_once_through_the_given_call():
    pacer = Pacer(1.0)
    pacer.start(0.0)
    slept: list[float] = []
    pacer.wait(100.0, slept.append)
    assert len(slept) == 1 and 99.0 < slept[0] <= 100.0


def test_max_speed_never_waits_and_a_bad_speed_is_refused():
    slept: list[float] = []
    Pacer(math.inf).wait(1e9, slept.append)
    assert slept == []
    with pytest.raises(ValueError, match="speed"):
        Pacer(0.0)


def test_now_is_the_simulated_time_due_at_the_wall_clock():
    pacer = Pacer(10.0)
    pacer.start(100.0)
    pacer.wall0 -= 2.0  # two wall seconds ago
    assert pacer.now() == pytest.approx(120.0, abs=0.1)
    assert Pacer(math.inf).now() == 0.0  # unpaced: the anchor


def test_a_wall_ticker_is_due_once_per_period(monkeypatch):
    from bridge.run import pacer as pacer_module
    from bridge.run.pacer import WallTicker

    clock = [1000.0]
    monkeypatch.setattr(pacer_module.time, "monotonic", lambda: clock[0])
    ticker = WallTicker(20.0)
    assert ticker.due()  # at once
    assert not ticker.due()
    clock[0] += 0.049
    assert not ticker.due()
    clock[0] += 0.002
    assert ticker.due() and not ticker.due()
    clock[0] += 10.0  # a stall: one tick, then the period from now (no burst)
    assert ticker.due() and not ticker.due()
    clock[0] += 0.051
    assert ticker.due()
    with pytest.raises(ValueError, match="rate"):
        WallTicker(0.0)
