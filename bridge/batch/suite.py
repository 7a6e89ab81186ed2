"""A scenario suite: a TOML file of cases, each one deterministic ``sitl fly`` flight.

    name = "book-scenario"            # optional: the file's stem by default
    description = "..."               # optional
    [defaults]                        # every case's settings (SETTINGS below)
    mission = "../book-scenario.plan" # relative to the suite file
    duration_s = 900.0
    [matrix]                          # lists: their Cartesian product makes the cases
    seed = [0, 1, 2]
    wind = ["0@0", "8@270"]
    "aircraft.mass.mass" = ["1000 kg", "1250 kg"]   # a profile number, dotted path + unit
    [[case]]                          # explicit cases: a name and their own settings
    name = "gusty"
    wind = "12@40"
    expect = { cross_track_max_m = 60.0 }
    [expect]                          # every case's expectations (bridge.batch.expect)
    outcome = "completed"
    [extra]                           # kept, not read: other tools' settings

Without ``[matrix]`` and ``[[case]]`` the suite is one case (the defaults), named as
the suite. A matrix case's name is the suite's with its matrix values in the matrix's
order (``book-scenario[seed=2,wind=8@270]``: bridge.batch.names), stable across runs.
Every case is checked when the suite loads (bridge.batch.case.request_for builds its
request: the mission file, the aircraft with its overrides, the wind, the faults), so
a bad suite is refused before a flight, with the file and the field named
(``SuiteError``).
"""

import itertools
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bridge.batch.cases import AIRCRAFT_PREFIX, Case, case_name
from bridge.batch.errors import SuiteError
from bridge.batch.expect import check_expect
from bridge.batch.flight import request_for

# The settings a case may have (as ``sitl fly``'s options; bridge.batch.case reads them).
SETTINGS = (
    "mission",  # a .plan or WPL 110 file, relative to the suite file
    "aircraft",  # a profile name or a .toml path (relative to the suite file)
    "autopilot",  # "builtin" (the only one a batch flies in-process)
    "start",  # "auto" (the mission decides), "air" or "runway"
    "duration_s",  # simulated seconds
    "seed",  # the seed of every random draw
    "wind",  # "SPEED@FROM_DEG"
    "turbulence",  # "none", "light", "moderate", "severe"
    "fail",  # ["NAME[=VALUE]@T", ...]
    "sensors",  # a sensor config file (TOML or JSON), relative to the suite file
    "truth",  # the autopilot flies on ground truth
    "heading_deg",  # start heading [deg true] (default: from the mission)
)
TOP_KEYS = {"name", "description", "defaults", "matrix", "case", "expect", "extra"}
DEFAULT_SETTINGS: dict[str, Any] = {
    "aircraft": "c172",
    "autopilot": "builtin",
    "start": "auto",
    "seed": 0,
    "turbulence": "none",
    "fail": [],
    "truth": False,
}


@dataclass(frozen=True)
class Suite:
    """A loaded suite: its name, file and cases in their order."""

    name: str
    path: str
    description: str
    cases: tuple[Case, ...]
    extra: Mapping[str, Any] = field(default_factory=dict)

    @property
    def swept(self) -> tuple[str, ...]:
        """The matrix keys, in order (what the table groups by and the plots sweep)."""
        keys: dict[str, None] = {}
        for case in self.cases:
            keys.update(dict.fromkeys(case.swept))
        return tuple(keys)


def _check_keys(where: str, table: Mapping[str, Any], allowed: Sequence[str]) -> None:
    for key in table:
        if key not in allowed and not key.startswith(AIRCRAFT_PREFIX):
            raise SuiteError(f"{where}.{key}: unknown setting (known: {', '.join(allowed)})")


def _table(where: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise SuiteError(f"{where}: expected a table")
    return value


def load_suite(path: str | Path) -> Suite:
    """Read and check a suite file (module docstring); SuiteError names a bad field."""
    path = Path(path)
    try:
        document = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise SuiteError(f"{path}: cannot read: {error.strerror or error}") from error
    except tomllib.TOMLDecodeError as error:
        raise SuiteError(f"{path.name}: not TOML: {error}") from error
    return parse_suite(path, document)


def parse_suite(path: Path, document: Mapping[str, Any]) -> Suite:
    """A suite from its parsed TOML (``path`` names it and anchors relative paths)."""
    origin = path.name
    for key in document:
        if key not in TOP_KEYS:
            raise SuiteError(f"{origin}: {key}: unknown key (known: {', '.join(sorted(TOP_KEYS))})")
    name = document.get("name", path.stem)
    if not isinstance(name, str) or not name:
        raise SuiteError(f"{origin}: name: expected a non-empty string")
    defaults = _table(f"{origin}: [defaults]", document.get("defaults", {}))
    _check_keys(f"{origin}: defaults", defaults, SETTINGS)
    matrix = _table(f"{origin}: [matrix]", document.get("matrix", {}))
    _check_keys(f"{origin}: matrix", matrix, SETTINGS)
    for key, values in matrix.items():
        if not isinstance(values, list) or not values:
            raise SuiteError(f"{origin}: matrix.{key}: expected a non-empty list of values")
    expect = _table(f"{origin}: [expect]", document.get("expect", {}))
    check_expect(f"{origin}: expect", expect)
    base = {**DEFAULT_SETTINGS, **defaults}
    base_dir = str(path.parent.resolve())
    cases: list[Case] = []
    if matrix:
        keys = list(matrix)
        for values in itertools.product(*(matrix[k] for k in keys)):
            swept = dict(zip(keys, values, strict=True))
            cases.append(
                Case(case_name(name, swept), name, {**base, **swept}, expect, base_dir, swept)
            )
    explicit = document.get("case", [])
    if not isinstance(explicit, list):
        raise SuiteError(f"{origin}: case: expected [[case]] tables")
    for i, raw in enumerate(explicit):
        where = f"{origin}: case[{i}]"
        table = dict(_table(where, raw))
        case_label = table.pop("name", None)
        if not isinstance(case_label, str) or not case_label:
            raise SuiteError(f"{where}.name: every [[case]] needs a name (a non-empty string)")
        own_expect = _table(f"{where}.expect", table.pop("expect", {}))
        check_expect(f"{where}.expect", own_expect)
        _check_keys(where, table, SETTINGS)
        full = f"{name}[{case_label}]"
        cases.append(Case(full, name, {**base, **table}, {**expect, **own_expect}, base_dir))
    if not matrix and not explicit:
        cases.append(Case(name, name, base, expect, base_dir))
    seen: set[str] = set()
    for case in cases:
        if case.name in seen:
            raise SuiteError(f"{origin}: two cases named {case.name!r}")
        seen.add(case.name)
    suite = Suite(
        name=name,
        path=str(path),
        description=str(document.get("description", "")),
        cases=tuple(cases),
        extra=_table(f"{origin}: [extra]", document.get("extra", {})),
    )
    _check_cases(origin, suite)
    return suite


def _check_cases(origin: str, suite: Suite) -> None:
    """Build every case's request once (cached by what it reads): a bad one is named."""
    for case in suite.cases:
        try:
            request_for(case)
        except ValueError as error:  # (AircraftProfileError, MissionFileError are ValueErrors)
            raise SuiteError(f"{origin}: {case.name}: {error}") from error
