"""bridge.run.launched: a launched autopilot's cross-track, the truth's on each captured leg."""

import io
import math
from types import SimpleNamespace

import pytest
from rich.console import Console

from bridge.run.launched import Launched, LaunchedFlight
from sitl.autopilot.flight.summary import CAPTURE_CROSS_TRACK_M
from sitl.autopilot.mission.executor import Command, MissionItem
from sitl.geodesy import LocalFrame

HOME = LocalFrame(35.0, -106.0, 1800.0)
EAST = (0.0, 50.0, 0.0)  # flying east [m/s, NED]


def _flight() -> LaunchedFlight:
    """Take-off 1 km north, then waypoints 1 km north and 3 km / 6 km east: the leg 1 -> 2."""
    at = [HOME.to_geodetic(1000.0, e) for e in (0.0, 3000.0, 6000.0)]
    items = (
        MissionItem(Command.NAV_TAKEOFF, *at[0], 150.0),
        MissionItem.waypoint(*at[1], 300.0),
        MissionItem.waypoint(*at[2], 300.0),
    )
    launched = Launched("fake", HOME, items)
    return LaunchedFlight(launched, lambda link: None, Console(file=io.StringIO()))  # type: ignore[arg-type,return-value]


def _driver(seq: int, reached: list[int]) -> SimpleNamespace:
    return SimpleNamespace(state=SimpleNamespace(current_seq=seq, reached=reached), seq_offset=0)


def test_the_legs_run_from_the_item_before_but_not_from_the_take_off() -> None:
    flight = _flight()
    assert sorted(flight.legs) == [2]
    start, end = flight.legs[2]
    assert start == pytest.approx((1000.0, 3000.0), abs=0.01)
    assert end == pytest.approx((1000.0, 6000.0), abs=0.01)


def test_a_leg_counts_from_its_capture_until_its_end_is_reached() -> None:
    flight = _flight()
    driver = _driver(2, [0, 1])
    flight._track_leg((1000.0 + 2 * CAPTURE_CROSS_TRACK_M, 3100.0), EAST, driver)  # type: ignore[arg-type]
    assert flight.cross_track.count == 0  # not captured: too far off the line
    flight._track_leg((1000.0, 3200.0), (5.0, 50.0, 0.0), driver)  # type: ignore[arg-type]
    assert flight.cross_track.count == 0  # on it but heading 5.7 deg off it
    flight._track_leg((1001.0, 3300.0), EAST, driver)  # type: ignore[arg-type]
    flight._track_leg((997.0, 3400.0), (10.0, 50.0, 0.0), driver)  # type: ignore[arg-type]
    assert flight.cross_track.count == 2  # captured: from then on, whatever the heading
    assert flight.cross_track.max == pytest.approx(3.0, abs=1e-6)  # 3 m left of the leg
    assert flight.cross_track.rms == pytest.approx(math.sqrt((1 + 9) / 2), abs=1e-6)
    flight._track_leg((1000.0, 6100.0), EAST, _driver(2, [0, 1, 2]))  # type: ignore[arg-type]
    assert flight.cross_track.count == 2  # its end reached: a turn or a loiter, not the leg


def test_nothing_counts_before_the_take_off_is_reached() -> None:
    flight = _flight()
    flight._track_leg((1000.0, 3300.0), EAST, _driver(2, []))  # type: ignore[arg-type]
    assert flight.cross_track.count == 0
