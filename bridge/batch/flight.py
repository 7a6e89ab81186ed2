"""One case flown: its settings as a ``sitl fly`` request, the flight, the result line.

``request_for(case)`` turns a case's settings (bridge.batch.suite.SETTINGS) into the
``BuiltinRequest`` that ``sitl fly --autopilot builtin --speed max --no-mavlink`` with
the same options builds (bridge.run.builtin.request_from_args): the same request, so
the same flight, bit for bit. ValueError names a bad setting. The mission, the
aircraft (with its ``aircraft.*`` overrides, sitl.profile.overrides) and the sensor
config are read once per process and kept (``functools.lru_cache``): a worker flying
a thousand cases of one suite reads each file once.

``fly_case(data)`` flies one case (``Case.to_json()``, what a pool or Ray worker
receives) and returns its result line (bridge.batch.results): the settings, the full
summary, passed / failed with the failed expectations, wall and CPU time. An exception
of the simulator is an ``error`` result with its traceback, never a dead worker. A
flight stopped by a signal (Ctrl-C reaches the workers too) returns None: not a result.
"""

import functools
import io
import math
import os
import time
import traceback
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from bridge.batch.cases import AIRCRAFT_PREFIX, Case
from bridge.batch.expect import failures
from bridge.run.builtin import BuiltinRequest, MissionPlan, load_plan, run
from bridge.run.stop import StopFlag
from bridge.run.summary import Outcome
from sitl.autopilot.flight.loop import FlightLoop
from sitl.environment.turbulence import TURBULENCE_INTENSITIES
from sitl.environment.wind import SteadyWind, parse_wind
from sitl.profile.aircraft import AircraftProfile
from sitl.profile.overrides import load_aircraft_with
from sitl.sensors import SensorSuiteConfig, load_sensor_config
from sitl.sim.faults import ScheduledFault

NO_TURBULENCE = "none"
STARTS = {"auto": None, "air": False, "runway": True}  # BuiltinRequest.runway
CACHED_FILES = 64  # missions, profiles and sensor configs kept per process
# The ground track kept for the plots: a point per this much simulated time [s], to 0.1 m.
TRACK_EVERY_S = 2.0
TRACK_DECIMALS = 1

# Passed, failed (an expectation did not hold) or error (the simulator raised).
PASSED, FAILED, ERROR = "passed", "failed", "error"


def _path(base_dir: str, text: str) -> str:
    return str(Path(base_dir, text)) if not Path(text).is_absolute() else text


@functools.lru_cache(maxsize=CACHED_FILES)
def _mission(path: str) -> MissionPlan:
    return load_plan(path)


@functools.lru_cache(maxsize=CACHED_FILES)
def _aircraft(name: str, overrides: tuple[tuple[str, Any], ...], cited: str) -> AircraftProfile:
    return load_aircraft_with(name, dict(overrides), cited)


@functools.lru_cache(maxsize=CACHED_FILES)
def _sensors(path: str) -> SensorSuiteConfig:
    return load_sensor_config(path)


def _number(settings: Mapping[str, Any], key: str) -> float | None:
    value = settings.get(key)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"{key}: expected a finite number, got {value!r}")
    return float(value)


def request_for(case: Case) -> BuiltinRequest:
    """The ``sitl fly`` request of a case (module docstring); ValueError names a setting."""
    s = case.settings
    if s.get("autopilot", "builtin") != "builtin":
        raise ValueError(f"autopilot: a batch flies the built-in autopilot, not {s['autopilot']!r}")
    mission = None
    if s.get("mission") is not None:
        if not isinstance(s["mission"], str):
            raise ValueError("mission: expected a file name")
        mission = _mission(_path(case.base_dir, s["mission"]))
    aircraft_name = s.get("aircraft", "c172")
    if not isinstance(aircraft_name, str):
        raise ValueError("aircraft: expected a profile name or a .toml file")
    if aircraft_name.endswith(".toml"):
        aircraft_name = _path(case.base_dir, aircraft_name)
    overrides = tuple(
        (key.removeprefix(AIRCRAFT_PREFIX), value)
        for key, value in sorted(s.items())
        if key.startswith(AIRCRAFT_PREFIX)
    )
    aircraft = _aircraft(aircraft_name, overrides, f"suite {case.suite}")
    duration = _number(s, "duration_s")
    if duration is not None and duration <= 0.0:
        raise ValueError(f"duration_s: must be > 0 s, got {duration}")
    seed = s.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed: expected an integer >= 0, got {seed!r}")
    wind = SteadyWind()
    if s.get("wind") is not None:
        try:
            wind = parse_wind(str(s["wind"]))
        except ValueError as error:
            raise ValueError(f"wind: {error}") from None
    turbulence = s.get("turbulence", NO_TURBULENCE)
    if turbulence != NO_TURBULENCE and turbulence not in TURBULENCE_INTENSITIES:
        known = ", ".join((NO_TURBULENCE, *TURBULENCE_INTENSITIES))
        raise ValueError(f"turbulence: {turbulence!r} (known: {known})")
    fail = s.get("fail", [])
    if not isinstance(fail, list) or not all(isinstance(f, str) for f in fail):
        raise ValueError("fail: expected a list of 'NAME[=VALUE]@T'")
    try:
        faults = tuple(ScheduledFault.parse(f) for f in fail)
    except ValueError as error:
        raise ValueError(f"fail: {error}") from None
    start = s.get("start", "auto")
    if start not in STARTS:
        raise ValueError(f"start: {start!r} (known: {', '.join(STARTS)})")
    truth = s.get("truth", False)
    if not isinstance(truth, bool):
        raise ValueError("truth: expected true or false")
    sensors = None
    if s.get("sensors") is not None:
        sensors = _sensors(_path(case.base_dir, str(s["sensors"])))
    return BuiltinRequest(
        aircraft=aircraft,
        mission=mission,
        speed=math.inf,
        duration_s=duration,
        seed=seed,
        wind=wind,
        turbulence=None if turbulence == NO_TURBULENCE else turbulence,
        faults=faults,
        use_truth=truth,
        runway=STARTS[start],
        heading_deg=_number(s, "heading_deg"),
        progress=False,
        sensors=sensors,
    )


class TrackRecorder:
    """A runner service (bridge.run.service) keeping the ground track every TRACK_EVERY_S.

    It only reads the loop, so the flight is the same with it or without it.
    """

    def __init__(self) -> None:
        """No points yet."""
        self.points: list[tuple[float, float]] = []
        self._next_s = 0.0

    def after_step(self, loop: FlightLoop) -> None:
        """Keep the CG's north/east of home [m] when a point is due."""
        if loop.time_s + 1e-9 < self._next_s:
            return
        self._next_s += TRACK_EVERY_S
        truth = loop.truth
        north, east = loop.home.to_ne(truth.lat_deg, truth.lon_deg)
        self.points.append((round(north, TRACK_DECIMALS), round(east, TRACK_DECIMALS)))

    def close(self) -> None:
        """Nothing to release."""


def error_line(case: Mapping[str, Any], error: str) -> dict[str, Any]:
    """The result line of a case that gave no flight (its worker lost): an error."""
    return {
        "name": case["name"],
        "suite": case["suite"],
        "settings": dict(case["settings"]),
        "swept": dict(case.get("swept", {})),
        "base_dir": case.get("base_dir"),
        "status": ERROR,
        "failures": [],
        "summary": None,
        "error": error,
        "wall_s": None,
        "cpu_s": None,
    }


def fly_case(data: Mapping[str, Any]) -> dict[str, Any] | None:
    """Fly one case (``Case.to_json()``); its result line, or None if a signal stopped it."""
    case = Case.from_json(data)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    line: dict[str, Any] = {
        "name": case.name,
        "suite": case.suite,
        "settings": dict(case.settings),
        "swept": dict(case.swept),
        "base_dir": case.base_dir,
        "pid": os.getpid(),
    }
    stop = StopFlag()
    track = TrackRecorder()
    try:
        report = run(request_for(case), lambda _: [track], out=io.StringIO(), stop=stop)
    except Exception:  # the simulator's bug, or a bad file: an error result, not a dead batch
        line.update(status=ERROR, failures=[], summary=None, error=traceback.format_exc())
    else:
        if stop or report.outcome == Outcome.INTERRUPTED.value:
            return None
        summary = report.to_json()
        failed = failures(case.expect, summary)
        line.update(
            status=FAILED if failed else PASSED,
            failures=[f.to_json() for f in failed],
            summary=summary,
            error=None,
            track_ne_m=track.points,
        )
    line["wall_s"] = time.perf_counter() - wall0
    line["cpu_s"] = time.process_time() - cpu0
    return line
