"""Aircraft profiles: every shipped one loads; a bad one is refused naming the field."""

import math
import tomllib

import pytest

from sitl.model.layout import A_CL0, A_ELEVATOR_MAX_UP, A_MASS, A_OPT_DAMPING, N_AIRCRAFT
from sitl.profile.aircraft import (
    PROFILE_DIR,
    AircraftProfileError,
    list_aircraft,
    load_aircraft,
    parse_profile,
)


def book_document() -> dict:
    return tomllib.loads((PROFILE_DIR / "book-c172.toml").read_text())


def test_every_shipped_profile_loads_and_every_value_has_a_source():
    names = list_aircraft()
    assert {"book-c172", "c172"} <= set(names)
    for name in names:
        profile = load_aircraft(name)
        assert profile.name == name
        assert profile.pack().shape == (N_AIRCRAFT,)
        for key, source in profile.sources.items():
            assert source in profile.references, key


def test_book_profile_holds_the_books_values_in_si():
    book = load_aircraft("book-c172")
    a = book.pack()
    assert a[A_MASS] == 1111.0
    assert a[A_CL0] == 0.5674
    assert book.aerodynamics.pitch_alpha == -0.5
    assert book.aerodynamics.roll_phi == -0.001
    assert (book.damping.k_p, book.damping.k_q, book.damping.k_r) == (4.0, 1.0, 1.2)
    assert a[A_ELEVATOR_MAX_UP] == pytest.approx(math.radians(28.0))
    assert book.sources["mass.mass"] == "book"
    assert book.sources["geometry.span"] != "book"  # filled from published data, and says so


def test_options_switch_terms_in_the_packed_vector():
    from sitl.profile.aircraft import ModelOptions

    book = load_aircraft("book-c172")
    assert book.pack()[A_OPT_DAMPING] == 1.0
    assert book.pack(ModelOptions(damping=False))[A_OPT_DAMPING] == 0.0


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d["mass"].update(mass={"value": 1111, "unit": "lb", "source": "book"}),
         "mass.mass: unit 'lb' is not a mass"),
        (lambda d: d["mass"].pop("ixx"), "mass.ixx: missing"),
        (lambda d: d["mass"].update(mass={"value": -1.0, "unit": "kg", "source": "book"}),
         "mass.mass: must be > 0"),
        (lambda d: d["aerodynamics"].update(lift_0={"value": "x", "unit": "-", "source": "book"}),
         "aerodynamics.lift_0: value must be a finite number"),
        (lambda d: d["aerodynamics"].update(lift_0={"value": math.nan, "unit": "-",
                                                    "source": "book"}),
         "aerodynamics.lift_0: value must be a finite number"),
        (lambda d: d["aerodynamics"].update(lift_0={"value": 0.5, "unit": "-", "source": "x"}),
         "aerodynamics.lift_0: source 'x' is not in [sources]"),
        (lambda d: d["aerodynamics"].update(lift_zero={"value": 0.5, "unit": "-",
                                                       "source": "book"}),
         "aerodynamics.lift_zero: unknown field"),
        (lambda d: d["aerodynamics"].update(lift_0=0.5), "aerodynamics.lift_0: expected"),
        (lambda d: d.update(wings={}), "wings: unknown section"),
        (lambda d: d["controls"].update(rudder_max={"value": 95, "unit": "deg",
                                                    "source": "tcds"}),
         "controls.rudder_max: must be in [0, 90) deg"),
        (lambda d: d["mass"].update(ixz={"value": 5000, "unit": "kg*m^2", "source": "book"}),
         "mass.ixz: Ixx Izz - Ixz^2 must be > 0"),
    ],
)  # fmt: skip
def test_a_bad_profile_is_refused_naming_the_field(edit, message):
    document = book_document()
    edit(document)
    with pytest.raises(AircraftProfileError, match=r"book-c172\.toml: ") as raised:
        parse_profile("book-c172.toml", document)
    assert message in str(raised.value)


def test_units_are_converted_to_si():
    document = book_document()
    document["aerodynamics"]["pitch_alpha"] = {"value": -0.5 * math.pi / 180, "unit": "1/deg",
                                               "source": "book"}  # fmt: skip
    document["propulsion"]["power"] = {"value": 160.0, "unit": "hp", "source": "estimate"}
    profile = parse_profile("x.toml", document)
    assert profile.aerodynamics.pitch_alpha == pytest.approx(-0.5)
    assert profile.propulsion.power == pytest.approx(119_312.0, rel=1e-4)


def test_unknown_name_lists_the_known_ones():
    with pytest.raises(AircraftProfileError, match=r"known: .*book-c172"):
        load_aircraft("concorde")


def test_a_broken_file_names_itself(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("name = [unclosed\n")
    with pytest.raises(AircraftProfileError, match=r"broken\.toml"):
        load_aircraft(path)


def test_both_profiles_spell_out_the_px4_1030_channel_map_as_data():
    from sitl.profile.actuators import ActuatorMap

    for name in ("c172", "book-c172"):
        profile = load_aircraft(name)
        assert profile.sources["actuators.channels"] == "px4-1030"
        assert profile.actuators == ActuatorMap()  # the same as the code's default
        by_index = {c.index: (c.function, c.reversed) for c in profile.actuators.channels}
        assert by_index[5] == ("aileron_left", True)
        assert by_index[7] == ("elevator", False)
        assert by_index[4] == ("throttle", False)
