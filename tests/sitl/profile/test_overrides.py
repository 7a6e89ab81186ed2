"""sitl.profile.overrides: a profile's numbers replaced by dotted path, validated as a file."""

import math

import pytest

from sitl.profile.aircraft import AircraftProfileError, load_aircraft
from sitl.profile.overrides import apply_overrides, load_aircraft_with, parse_quantity


def test_parse_quantity_reads_value_and_unit_and_a_bare_number_is_dimensionless():
    assert parse_quantity("x", "1000 kg") == (1000.0, "kg")
    assert parse_quantity("x", "-0.5 1/rad") == (-0.5, "1/rad")
    assert parse_quantity("x", "0.03") == (0.03, "-")
    assert parse_quantity("x", 2) == (2.0, "-")
    for bad in ("kg", "", "nan kg", True, [1]):
        with pytest.raises(AircraftProfileError, match="x:"):
            parse_quantity("x", bad)


def test_overrides_replace_numbers_in_si_and_leave_the_rest():
    base = load_aircraft("c172")
    changed = load_aircraft_with(
        "c172",
        {
            "mass.mass": "1000 kg",
            "aerodynamics.pitch_alpha": "-0.01 1/deg",
            "stall.alpha": "14 deg",
        },
    )
    assert changed.mass.mass == 1000.0
    assert changed.aerodynamics.pitch_alpha == pytest.approx(-0.01 * 180.0 / math.pi)
    assert changed.stall.alpha == pytest.approx(math.radians(14.0))
    assert changed.mass.ixx == base.mass.ixx
    assert changed.sources["mass.mass"] == "override"
    assert changed.references["override"] == "an override"
    assert load_aircraft_with("c172", {}) == base


def test_the_profile_document_is_not_changed_in_place():
    document = {
        "sources": {"a": "b"},
        "mass": {"mass": {"value": 1.0, "unit": "kg", "source": "a"}},
    }
    apply_overrides("o", document, {"mass.mass": "2 kg"}, "c")
    assert document["mass"]["mass"]["value"] == 1.0 and "override" not in document["sources"]


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"mass.mass": "1000 lb"}, r"mass\.mass: unit 'lb' is not a mass"),
        ({"mass.weight": "1000 kg"}, r"mass\.weight: unknown field"),
        ({"wings.span": "10 m"}, r"wings: unknown section"),
        ({"mass": "10 kg"}, r"mass: expected SECTION\.FIELD"),
        ({"name.x": "1 kg"}, r"name\.x: name is not a section"),
        ({"actuators.channels": "1"}, r"actuators\.channels: not a number of the profile"),
        ({"mass.mass": "-1 kg"}, r"mass\.mass: must be > 0"),
    ],
)
def test_a_wrong_path_or_unit_is_the_loaders_named_error(overrides, message):
    with pytest.raises(AircraftProfileError, match=message):
        load_aircraft_with("c172", overrides)
