"""sitl.cursor: the events new since the last look, and those due, each once."""

from dataclasses import dataclass

from sitl.cursor import EventCursor


@dataclass(frozen=True)
class Tick:
    time_s: float
    name: str


def test_new_events_are_handed_out_once_as_the_list_grows():
    events = [Tick(0.0, "a")]
    cursor: EventCursor[Tick] = EventCursor()
    assert [e.name for e in cursor.new(events)] == ["a"]
    assert not cursor.has_new(events) and list(cursor.new(events)) == []
    events += [Tick(1.0, "b"), Tick(1.0, "c")]
    assert cursor.has_new(events)
    assert [e.name for e in cursor.new(events)] == ["b", "c"]


def test_skipped_events_are_never_reported():
    events = [Tick(0.0, "old")]
    cursor: EventCursor[Tick] = EventCursor()
    cursor.skip(events)
    events.append(Tick(2.0, "fresh"))
    assert [e.name for e in cursor.new(events)] == ["fresh"]


def test_due_events_come_in_time_order_within_the_slack():
    faults = [Tick(1.0, "gps"), Tick(1.0, "mag"), Tick(3.0, "engine")]
    cursor: EventCursor[Tick] = EventCursor()
    assert list(cursor.due(faults, 0.5)) == []
    assert [f.name for f in cursor.due(faults, 1.0 - 1e-10, slack_s=1e-9)] == ["gps", "mag"]
    assert list(cursor.due(faults, 2.0)) == []
    assert [f.name for f in cursor.due(faults, 10.0)] == ["engine"]
    assert list(cursor.due(faults, 20.0)) == []
