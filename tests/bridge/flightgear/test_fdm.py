"""The FGNetFDM v24 packet against FlightGear's own struct, decoded from its field list.

The decoder (tests/support/fgfdm_decoder.py) is written from FlightGear's
src/Network/net_fdm.hxx field by field; it shares nothing with bridge.flightgear.fdm.
"""

import math

import pytest
from fgfdm_decoder import FT, KT, decode

from bridge.flightgear.fdm import SIZE, FdmInput, pack
from sitl import frames


def sample(**changes) -> FdmInput:
    values = dict(
        lat_deg=35.1452,
        lon_deg=-106.7953,
        alt_msl_m=2079.5,
        agl_m=300.5,
        quaternion=frames.euler_to_quaternion(math.radians(20), math.radians(5), math.radians(70)),
        rates_body_radps=(0.1, -0.02, 0.05),
        velocity_ned_mps=(15.0, 45.0, -2.0),
        wind_ned_mps=(-3.0, 0.0, 0.0),
        cas_mps=44.0,
        specific_force_body_mps2=(0.5, 0.1, -9.9),
        aileron=0.2,
        elevator=-0.1,
        rudder=0.05,
        prop_speed_radps=250.0,
        engine_running=True,
        unix_time_s=1_767_225_600,
    )
    values.update(changes)
    return FdmInput(**values)


def test_the_header_struct_is_408_bytes_and_the_packet_fills_it():
    assert decode(bytes(SIZE))["_size"] == 408
    assert len(pack(sample())) == 408 == SIZE


def test_each_field_in_its_place_and_unit():
    d = decode(pack(sample()))
    assert d["version"] == 24
    assert math.degrees(d["latitude"]) == pytest.approx(35.1452, abs=1e-12)
    assert math.degrees(d["longitude"]) == pytest.approx(-106.7953, abs=1e-12)
    assert d["altitude"] == 2079.5  # metres MSL
    assert d["agl"] == pytest.approx(300.5)
    assert math.degrees(d["phi"]) == pytest.approx(20.0, abs=1e-4)
    assert math.degrees(d["theta"]) == pytest.approx(5.0, abs=1e-4)
    assert math.degrees(d["psi"]) == pytest.approx(70.0, abs=1e-4)
    # Euler angle rates of p, q, r at roll 20, pitch 5 deg (as FlightGear's native_fdm.cxx)
    phi, theta, (p, q, r) = math.radians(20), math.radians(5), (0.1, -0.02, 0.05)
    psidot = (q * math.sin(phi) + r * math.cos(phi)) / math.cos(theta)
    assert d["psidot"] == pytest.approx(psidot, rel=1e-6)
    assert d["thetadot"] == pytest.approx(q * math.cos(phi) - r * math.sin(phi), rel=1e-6)
    assert d["phidot"] == pytest.approx(p + psidot * math.sin(theta), rel=1e-6)
    assert d["vcas"] == pytest.approx(44.0 / KT, rel=1e-6)  # knots
    assert d["climb_rate"] == pytest.approx(2.0 / FT, rel=1e-6)  # ft/s, up
    assert (d["v_north"], d["v_east"], d["v_down"]) == pytest.approx(
        (15.0 / FT, 45.0 / FT, -2.0 / FT), rel=1e-6
    )
    assert d["A_Z_pilot"] == pytest.approx(-9.9 / FT, rel=1e-6)  # ft/s^2, body
    assert d["num_engines"] == 1 and d["eng_state"][0] == 2  # running
    assert d["rpm"][0] == pytest.approx(250.0 * 60 / (2 * math.pi), rel=1e-6)
    assert d["num_wheels"] == 3 and d["wow"] == [0, 0, 0]  # airborne
    assert d["gear_pos"] == [1.0, 1.0, 1.0]
    assert d["cur_time"] == 1_767_225_600 and d["warp"] == 0
    assert d["elevator"] == pytest.approx(-0.1)
    assert d["left_aileron"] == pytest.approx(0.2) and d["right_aileron"] == pytest.approx(-0.2)
    assert d["rudder"] == pytest.approx(0.05)
    assert d["visibility"] > 0.0


def test_the_air_relative_velocity_gives_alpha_and_the_body_wind_velocity():
    # level, heading north, 40 m/s over the ground into a 10 m/s headwind: 50 m/s of air
    q = frames.euler_to_quaternion(0.0, math.radians(4.0), 0.0)
    d = decode(pack(sample(quaternion=q, velocity_ned_mps=(40.0, 0.0, 0.0),
                           wind_ned_mps=(-10.0, 0.0, 0.0))))  # fmt: skip
    assert math.degrees(d["alpha"]) == pytest.approx(4.0, abs=1e-4)
    assert d["beta"] == pytest.approx(0.0, abs=1e-6)
    speed = math.sqrt(sum(d[k] ** 2 for k in ("v_wind_body_north", "v_wind_body_east",
                                              "v_wind_body_down")))  # fmt: skip
    assert speed * FT == pytest.approx(50.0, rel=1e-6)


def test_on_the_ground_the_wheels_carry_weight_and_a_failed_engine_is_off():
    d = decode(pack(sample(agl_m=1.2, engine_running=False)))
    assert d["wow"] == [1, 1, 1]
    assert d["eng_state"][0] == 0


def test_pymavlinks_fgfdm_reads_the_same_values():
    from pymavlink.fgFDM import fgFDM

    reader = fgFDM()
    reader.parse(pack(sample()))
    assert reader.get("version") == 24
    assert reader.get("latitude", units="degrees") == pytest.approx(35.1452, abs=1e-9)
    assert reader.get("altitude", units="meters") == pytest.approx(2079.5)
    assert reader.get("psi", units="degrees") == pytest.approx(70.0, abs=1e-4)
    assert reader.get("vcas") == pytest.approx(44.0 / KT, rel=1e-6)  # (raw: knots)
    assert reader.get("rpm", 0) == pytest.approx(250.0 * 60 / (2 * math.pi), rel=1e-6)
