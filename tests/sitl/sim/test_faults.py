"""Failure injection specs: parsing and scheduling."""

import pytest

from sitl.sim.faults import FaultSchedule, ScheduledFault


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("gps-loss@30", ScheduledFault("gps-loss", 30.0)),
        ("engine@12.5", ScheduledFault("engine", 12.5)),
        ("wind=15/270@40", ScheduledFault("wind", 40.0, (15.0, 270.0))),
        ("accel-bias=0.5@10", ScheduledFault("accel-bias", 10.0, (0.5,))),
        ("baro-noise=3@0", ScheduledFault("baro-noise", 0.0, (3.0,))),
        ("mag-stuck@5", ScheduledFault("mag-stuck", 5.0)),
        ("gyro-restore@9", ScheduledFault("gyro-restore", 9.0)),
    ],
)
def test_parse(text, expected):
    assert ScheduledFault.parse(text) == expected


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("gps-loss", "expected NAME"),
        ("wings-fall-off@3", "unknown 'wings-fall-off'"),
        ("engine@soon", "must be numbers"),
        ("engine@-1", "T must be >= 0"),
        ("engine=3@1", "takes no value"),
        ("accel-bias@1", "needs a value"),
        ("wind=15@1", "SPEED/FROM_DEG"),
        ("baro-noise=-2@1", "noise factor"),
        ("gps-loss@nan", "T must be >= 0"),
    ],
)
def test_bad_specs_are_refused_with_the_reason(text, reason):
    with pytest.raises(ValueError, match=reason):
        ScheduledFault.parse(text)


def test_schedule_hands_out_each_fault_once_in_time_order():
    schedule = FaultSchedule(
        [
            ScheduledFault("engine", 20.0),
            ScheduledFault("gps-loss", 5.0),
            ScheduledFault("gps-restore", 9.0),
        ]
    )
    assert schedule.due(1.0) == []
    assert [f.name for f in schedule.due(10.0)] == ["gps-loss", "gps-restore"]
    assert schedule.due(10.0) == []
    assert [f.name for f in schedule.due(20.0)] == ["engine"]
    assert schedule.pending == ()
