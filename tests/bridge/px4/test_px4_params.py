"""The PX4 parameter overlays (missions/px4/<profile>.params): one per shipped profile,
in QGC's parameter-file format, with the airspeeds in order and the same set of names."""

import math
from pathlib import Path

import pytest

from sitl.profile.aircraft import list_aircraft

PARAMS_DIR = Path(__file__).resolve().parents[3] / "missions" / "px4"
MAV_PARAM_TYPE_INT32 = 6
MAV_PARAM_TYPE_REAL32 = 9
PX4_PARAM_NAME_MAX = 16  # param_id is char[16]


def read_params(path: Path) -> dict[str, float]:
    """Name -> value of a QGC parameter file; AssertionError naming the line if malformed."""
    values = {}
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip() or line.startswith("#"):
            continue
        fields = line.split("\t")
        assert len(fields) == 5, f"{path.name}:{number}: expected 5 tab-separated fields"
        system, component, name, value, kind = fields
        assert (system, component) == ("1", "1"), f"{path.name}:{number}: vehicle 1, component 1"
        assert 0 < len(name) <= PX4_PARAM_NAME_MAX, f"{path.name}:{number}: name {name!r}"
        assert name == name.upper(), f"{path.name}:{number}: name {name!r} not upper case"
        assert name not in values, f"{path.name}:{number}: {name} twice"
        assert int(kind) in (MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32), f"{path.name}:{number}"
        if int(kind) == MAV_PARAM_TYPE_INT32:
            assert value.lstrip("-").isdigit(), f"{path.name}:{number}: INT32 {value!r}"
        number_value = float(value)
        assert math.isfinite(number_value), f"{path.name}:{number}: {value!r}"
        values[name] = number_value
    return values


@pytest.mark.parametrize("profile", list_aircraft())
def test_every_profile_has_an_overlay_with_ordered_airspeeds(profile: str) -> None:
    params = read_params(PARAMS_DIR / f"{profile}.params")
    speeds = [params[f"FW_AIRSPD_{k}"] for k in ("STALL", "MIN", "TRIM", "MAX")]
    assert speeds == sorted(speeds) and len(set(speeds)) == 4
    assert params["RWTO_ROT_AIRSPD"] >= params["FW_AIRSPD_STALL"]
    assert 0.0 < params["FW_THR_TRIM"] < params["FW_THR_MAX"] <= 1.0
    assert params["FW_P_LIM_MIN"] < 0.0 < params["FW_P_LIM_MAX"]


def test_overlays_set_the_same_parameters() -> None:
    names = {path.stem: set(read_params(path)) for path in PARAMS_DIR.glob("*.params")}
    assert names["c172"] == names["book-c172"]


def test_book_overlay_flies_the_book_speed() -> None:
    """The book's model lifts C_L0 = 0.5674 at any alpha (C_Lalpha 0.01/rad): it flies at
    one equivalent airspeed, 44 m/s, so PX4 must not rotate before it on the runway."""
    params = read_params(PARAMS_DIR / "book-c172.params")
    assert params["FW_AIRSPD_TRIM"] == 44.0
    assert params["RWTO_ROT_AIRSPD"] >= params["FW_AIRSPD_TRIM"]
