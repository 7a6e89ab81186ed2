"""bridge.batch.expect: which expectations a summary misses, with the value measured."""

from bridge.batch.expect import failures

SUMMARY = {
    "outcome": "completed",
    "reason": "all items reached, loitering over home",
    "items_reached": [0, 1, 2, 3],
    "cross_track_max_m": 12.5,
    "touchdown_sink_mps": None,
}


def test_met_expectations_give_no_failure():
    expect = {
        "outcome": ["completed", "incomplete"],
        "items_reached": [0, 1],
        "cross_track_max_m": 12.5,
    }
    assert failures(expect, SUMMARY) == []


def test_each_missed_expectation_is_one_failure_with_its_value():
    expect = {
        "outcome": "crashed",
        "items_reached": [0, 2],
        "cross_track_max_m": 10.0,
        "touchdown_sink_mps": 2.0,
    }
    found = failures(expect, SUMMARY)
    assert [(f.field, f.expected, f.value) for f in found] == [
        ("outcome", "crashed", "completed"),
        ("items_reached", [0, 2], [0, 1, 2, 3]),
        ("cross_track_max_m", 10.0, 12.5),
        ("touchdown_sink_mps", 2.0, None),
    ]
    assert found[2].message == "cross_track_max_m = 12.5 > 10.0"
    assert found[3].message == "touchdown_sink_mps not measured"
