"""Mission files from outside: a value or MissionFileError, never a traceback.

Issue 13 defect 11 (a .plan with a 400-digit integer, a .plan nested 2,000 deep) and
hypothesis properties over mutated .plan and QGC WPL 110 texts (settings:
tests/support/fuzz_settings.py).
"""

import contextlib
import json
from pathlib import Path

import pytest
from fuzz_settings import FUZZ
from hypothesis import given
from hypothesis import strategies as st

from sitl.autopilot.mission.files import load_mission
from sitl.autopilot.mission.mission_file import MissionFileError
from sitl.autopilot.mission.plan import parse_plan
from sitl.autopilot.mission.wpl import parse_waypoints

MISSIONS = Path(__file__).parents[4] / "missions"
PLAN_TEXT = (MISSIONS / "survey.plan").read_text()
PLAN = json.loads(PLAN_TEXT)
WPL_TEXT = "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t35.0\t-106.0\t1779.0\t1\n" + (
    "1\t0\t3\t16\t0\t0\t0\t0\t35.1\t-106.1\t300.0\t1\n"
)


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        (PLAN_TEXT.replace('"version": 1', '"version": 1' + "0" * 400, 1), "float range"),
        ("[" * 2000 + "]" * 2000, "nested too deeply"),
        ('{"fileType": "Plan", "x": ' + "[" * 2000 + "]" * 2000 + "}", "nested too deeply"),
    ],
)
def test_plans_that_gave_tracebacks_give_one_error(tmp_path, text, reason):
    path = tmp_path / "bad.plan"
    path.write_text(text)
    with pytest.raises(MissionFileError, match=reason):
        load_mission(path)


def _plan(text: str) -> None:
    with contextlib.suppress(MissionFileError):
        parse_plan(text, "fuzz.plan")


def _wpl(text: str) -> None:
    with contextlib.suppress(MissionFileError):
        parse_waypoints(text, "fuzz.waypoints")


NUMBERS = (
    st.integers(min_value=-(10**400), max_value=10**400)
    | st.floats()
    | st.none()
    | st.booleans()
    | st.text(max_size=8)
    | st.lists(st.integers(), max_size=3)
)


def _paths(value, prefix=()):
    """Every path into a JSON value (dict keys and list indexes)."""
    yield prefix
    if isinstance(value, dict):
        for key, item in value.items():
            yield from _paths(item, (*prefix, key))
    elif isinstance(value, list):
        for index, item in enumerate(value):
            yield from _paths(item, (*prefix, index))


PLAN_PATHS = [p for p in _paths(PLAN) if p]


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(PLAN_PATHS), NUMBERS), min_size=1, max_size=4))
def test_fuzz_plan_fields(changes):
    plan = json.loads(PLAN_TEXT)
    for path, value in changes:
        target = plan
        try:
            for key in path[:-1]:
                target = target[key]
            target[path[-1]] = value
        except (KeyError, IndexError, TypeError):
            continue
    _plan(json.dumps(plan))


@FUZZ
@given(st.integers(min_value=0, max_value=len(PLAN_TEXT)), st.text(max_size=20), st.integers(0, 20))
def test_fuzz_plan_text(at, insert, cut):
    _plan(PLAN_TEXT[:at] + insert + PLAN_TEXT[at + cut :])


@FUZZ
@given(st.integers(min_value=0, max_value=len(WPL_TEXT)), st.text(max_size=30), st.integers(0, 10))
def test_fuzz_wpl_text(at, insert, cut):
    _wpl(WPL_TEXT[:at] + insert + WPL_TEXT[at + cut :])


@FUZZ
@given(
    st.lists(
        st.lists(
            st.sampled_from(["0", "1", "3", "16", "177", "-1", "nan", "inf", "9" * 400, "1e400"])
            | st.text(max_size=6),
            min_size=0,
            max_size=13,
        ),
        max_size=4,
    )
)
def test_fuzz_wpl_rows(rows):
    _wpl("QGC WPL 110\n" + "\n".join("\t".join(row) for row in rows) + "\n")
