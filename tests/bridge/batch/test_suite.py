"""bridge.batch.suite and cases: the suite format, case names, the refusal of bad suites."""

from pathlib import Path

import pytest

from bridge.batch.cases import case_name
from bridge.batch.errors import SuiteError
from bridge.batch.flight import request_for
from bridge.batch.suite import load_suite

MISSIONS = Path(__file__).parents[3] / "missions"
MISSION = str(MISSIONS / "book-scenario.plan")


def write(tmp_path: Path, text: str, name: str = "study.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_matrix_makes_the_product_in_order_with_stable_names(tmp_path):
    suite = load_suite(
        write(
            tmp_path,
            f"""
name = "book-scenario"
[defaults]
mission = "{MISSION}"
duration_s = 30.0
[matrix]
seed = [0, 1]
wind = ["0@0", "8@270"]
fail = [[], ["gps-loss@120", "engine@300"]]
[expect]
outcome = "completed"
""",
        )
    )
    names = [c.name for c in suite.cases]
    assert len(names) == 8
    assert names[0] == "book-scenario[seed=0,wind=0@0,fail=none]"
    assert names[-1] == "book-scenario[seed=1,wind=8@270,fail=gps-loss@120+engine@300]"
    assert [c.name for c in load_suite(tmp_path / "study.toml").cases] == names
    case = suite.cases[-1]
    assert case.settings["duration_s"] == 30.0 and case.expect == {"outcome": "completed"}
    request = request_for(case)
    assert request.seed == 1 and request.wind.speed_mps == 8.0
    assert [f.name for f in request.faults] == ["gps-loss", "engine"]
    assert request.speed == float("inf") and request.duration_s == 30.0
    assert suite.swept == ("seed", "wind", "fail")


def test_cases_have_their_names_settings_and_expectations_over_the_suites(tmp_path):
    suite = load_suite(
        write(
            tmp_path,
            f"""
[defaults]
mission = "{MISSION}"
turbulence = "light"
[[case]]
name = "calm"
turbulence = "none"
[[case]]
name = "heavy"
"aircraft.mass.mass" = "1250 kg"
expect = {{ cross_track_max_m = 40.0 }}
[expect]
outcome = "completed"
cross_track_max_m = 20.0
""",
        )
    )
    calm, heavy = suite.cases
    assert (calm.name, heavy.name) == ("study[calm]", "study[heavy]")
    assert request_for(calm).turbulence is None
    assert request_for(heavy).turbulence == "light"
    assert request_for(heavy).aircraft.mass.mass == 1250.0
    assert heavy.expect == {"outcome": "completed", "cross_track_max_m": 40.0}


def test_a_suite_without_matrix_or_cases_is_one_case_named_as_the_suite(tmp_path):
    suite = load_suite(write(tmp_path, f'[defaults]\nmission = "{MISSION}"\n', "one.toml"))
    assert [c.name for c in suite.cases] == ["one"]
    assert request_for(suite.cases[0]).aircraft.name == "c172"


def test_case_names_write_values_as_the_suite_does():
    assert case_name("s", {}) == "s"
    assert case_name("s", {"x": 0.1, "t": True, "f": []}) == "s[x=0.1,t=true,f=none]"
    assert case_name("s", {"aircraft.mass.mass": "1000 kg"}) == "s[aircraft.mass.mass=1000 kg]"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[defaults]\nspeed = 2\n", r"defaults\.speed: unknown setting"),
        ("colour = 1\n", r"colour: unknown key"),
        ("[matrix]\nseed = 3\n", r"matrix\.seed: expected a non-empty list"),
        ("[matrix]\nseed = []\n", r"matrix\.seed: expected a non-empty list"),
        ("[expect]\ncross_track_max = 3\n", r"expect\.cross_track_max: unknown expectation"),
        ("[expect]\noutcome = 'landed'\n", r"expect\.outcome"),
        ("[expect]\ncross_track_max_m = 'far'\n", r"expect\.cross_track_max_m: expected a finite"),
        ("[[case]]\nseed = 1\n", r"case\[0\]\.name: every \[\[case\]\] needs a name"),
        ("[[case]]\nname = 'a'\n[[case]]\nname = 'a'\n", r"two cases named 'study\[a\]'"),
        ("[defaults]\nwind = '8@400'\n", r"study: wind: bad wind direction"),
        ("[defaults]\nfail = ['meteor@3']\n", r"fail: fault 'meteor@3': unknown"),
        ("[defaults]\nturbulence = 'wild'\n", r"turbulence: 'wild'"),
        ("[defaults]\nseed = -1\n", r"seed: expected an integer >= 0"),
        ("[defaults]\nautopilot = 'px4'\n", r"autopilot: a batch flies the built-in"),
        ("[defaults]\nmission = 'nowhere.plan'\n", r"nowhere\.plan.*no such file"),
        ("[matrix]\n'aircraft.mass.mass' = ['1 lb']\n", r"mass\.mass: unit 'lb' is not a mass"),
        ("[defaults]\n'aircraft.mass.wet' = '1 kg'\n", r"mass\.wet: unknown field"),
        ("[defaults\n", r"study\.toml: not TOML"),
    ],
)
def test_a_bad_suite_is_refused_with_its_field_named(tmp_path, text, message):
    with pytest.raises(SuiteError, match=message):
        load_suite(write(tmp_path, text))


def test_the_shipped_suites_and_golden_missions_load():
    folders = [MISSIONS / "suites", Path(__file__).parents[2] / "golden_missions"]
    paths = [p for folder in folders for p in sorted(folder.glob("*.toml"))]
    assert len(paths) >= 7
    for path in paths:
        assert load_suite(path).cases
