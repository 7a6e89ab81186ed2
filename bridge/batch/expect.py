"""Expectations: what a case's summary must show for the case to pass.

An ``[expect]`` table (at suite level, overridable per case) holds any of:

- ``outcome``: the summary's outcome (bridge.run.summary.Outcome), or a list of them;
- ``items_reached``: the mission items reached, in order (the summary's list must
  start with it);
- an upper bound on any of the figures in ``BOUNDS`` (SI units, as the summary names
  them): the case fails when the figure is above it, or was not measured (null).

``check_expect`` refuses an unknown key or a wrong type (a bad suite); ``failures``
compares a summary (``FlightReport.to_json()``) with the expectations and returns one
``Failure`` per expectation that did not hold, with the value measured.
"""

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

from bridge.batch.errors import SuiteError
from bridge.run.summary import Outcome

BOUNDS = (
    "cross_track_max_m",
    "cross_track_rms_m",
    "alt_error_max_m",
    "alt_error_rms_m",
    "airspeed_error_max_mps",
    "airspeed_error_rms_mps",
    "alpha_max_deg",
    "position_error_rms_m",
    "touchdown_sink_mps",
    "touchdown_offset_m",
    "stopped_within_m",
    "sim_time_s",
)
OUTCOMES = tuple(o.value for o in Outcome)


@dataclass(frozen=True)
class Failure:
    """An expectation that did not hold: its field, what was expected, what was measured."""

    field: str
    expected: Any
    value: Any
    message: str

    def to_json(self) -> dict[str, Any]:
        """JSON-ready data."""
        return asdict(self)


def check_expect(where: str, expect: Mapping[str, Any]) -> None:
    """Refuse an unknown expectation or a value of the wrong type (ValueError, named)."""
    for key, value in expect.items():
        if key == "outcome":
            values = value if isinstance(value, list) else [value]
            bad = [v for v in values if v not in OUTCOMES]
            if bad or not values:
                raise SuiteError(
                    f"{where}.outcome: {bad or value!r} (known: {', '.join(OUTCOMES)})"
                )
        elif key == "items_reached":
            if not isinstance(value, list) or not all(
                isinstance(i, int) and not isinstance(i, bool) for i in value
            ):
                raise SuiteError(f"{where}.items_reached: expected a list of item indexes")
        elif key in BOUNDS:
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not math.isfinite(value)
            ):
                raise SuiteError(f"{where}.{key}: expected a finite number (an upper bound)")
        else:
            known = ", ".join(("outcome", "items_reached", *BOUNDS))
            raise SuiteError(f"{where}.{key}: unknown expectation (known: {known})")


def failures(expect: Mapping[str, Any], summary: Mapping[str, Any]) -> list[Failure]:
    """The expectations ``summary`` (a FlightReport's JSON) does not meet, in order."""
    found: list[Failure] = []
    for key, expected in expect.items():
        if key == "outcome":
            allowed = expected if isinstance(expected, list) else [expected]
            value = summary.get("outcome")
            if value not in allowed:
                reason = summary.get("reason", "")
                found.append(Failure(key, expected, value, f"outcome {value} ({reason})"))
        elif key == "items_reached":
            value = list(summary.get("items_reached", []))
            if value[: len(expected)] != list(expected):
                found.append(Failure(key, expected, value, f"items reached {value}"))
        else:
            value = summary.get(key)
            if value is None:
                found.append(Failure(key, expected, None, f"{key} not measured"))
            elif value > expected:
                found.append(Failure(key, expected, value, f"{key} = {value:.6g} > {expected}"))
    return found
