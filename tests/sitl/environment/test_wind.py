"""The wind: steady wind directions, the CLI form, 1 - cosine gusts and the composition."""

import math

import numpy as np
import pytest

from sitl.environment.turbulence import DrydenTurbulence, gust_to_ned
from sitl.environment.wind import (
    DiscreteGust,
    SteadyWind,
    WindConfig,
    WindModel,
    one_minus_cosine,
    parse_wind,
    steady_wind_ned,
)

DT_S = 0.004
ABS = 1e-12


# --- steady wind ------------------------------------------------------------------


@pytest.mark.parametrize(
    ("from_deg", "ned"),
    [
        (270.0, (0.0, 10.0, 0.0)),  # from the west: the air moves east
        (0.0, (-10.0, 0.0, 0.0)),  # from the north: the air moves south
        (90.0, (0.0, -10.0, 0.0)),
        (180.0, (10.0, 0.0, 0.0)),
        (360.0, (-10.0, 0.0, 0.0)),
        (45.0, (-10.0 / math.sqrt(2.0), -10.0 / math.sqrt(2.0), 0.0)),
    ],
)
def test_steady_wind_blows_away_from_its_direction(from_deg, ned):
    assert steady_wind_ned(10.0, from_deg) == pytest.approx(ned, abs=ABS)
    assert SteadyWind(10.0, from_deg).ned_mps() == pytest.approx(ned, abs=ABS)


def test_vertical_component_is_positive_up():
    assert SteadyWind(0.0, 0.0, up_mps=2.0).ned_mps() == pytest.approx((0.0, 0.0, -2.0))
    assert SteadyWind(5.0, 270.0, up_mps=-1.5).ned_mps() == pytest.approx((0, 5.0, 1.5), abs=ABS)


def test_steady_wind_refuses_bad_values():
    with pytest.raises(ValueError, match="speed"):
        SteadyWind(-1.0, 0.0)
    for bad in (math.nan, math.inf, 1e308):
        with pytest.raises(ValueError, match="wind speed"):
            SteadyWind(bad, 0.0)
        with pytest.raises(ValueError, match="wind direction"):
            SteadyWind(1.0, bad)
        with pytest.raises(ValueError, match="updraft"):
            SteadyWind(1.0, 0.0, bad)


def test_parse_wind():
    assert parse_wind("10@270") == SteadyWind(10.0, 270.0)
    assert parse_wind(" 5.5 @ 45 ") == SteadyWind(5.5, 45.0)
    assert parse_wind("0@0").ned_mps() == (0.0, 0.0, 0.0)
    assert parse_wind("10@270").ned_mps() == pytest.approx((0.0, 10.0, 0.0), abs=ABS)


@pytest.mark.parametrize(
    "text", ["", "10", "10@", "@270", "ten@270", "10@west", "10@270@1", "10,270", "10 270"]
)
def test_parse_wind_refuses_malformed_text(text):
    with pytest.raises(ValueError, match="SPEED@FROM_DEG"):
        parse_wind(text)


@pytest.mark.parametrize(
    ("text", "what"),
    [
        ("-1@90", "speed"),
        ("nan@90", "speed"),
        ("inf@90", "speed"),
        ("60.01@90", "speed"),
        ("1e308@0", "speed"),
        ("10@361", "direction"),
        ("10@-361", "direction"),
        ("10@nan", "direction"),
    ],
)
def test_parse_wind_refuses_out_of_range_numbers(text, what):
    with pytest.raises(ValueError, match=f"bad wind {what}"):
        parse_wind(text)


# --- the 1 - cosine gust ----------------------------------------------------------


def test_one_minus_cosine_shape():
    t0, d, amplitude = 2.0, 1.5, 7.0
    gust = DiscreteGust(t0, d, amplitude, (0.0, 0.0, -1.0))  # an updraft
    assert gust.shape(-10.0) == gust.shape(t0 - 1e-9) == gust.shape(t0) == 0.0
    assert gust.shape(t0 + d) == 1.0
    assert gust.ned_mps(t0 + d) == (0.0, 0.0, -amplitude)
    assert gust.shape(t0 + 0.5 * d) == pytest.approx(0.5)
    assert gust.shape(t0 + 1.5 * d) == pytest.approx(0.5)
    assert gust.shape(t0 + 2.0 * d) == pytest.approx(0.0, abs=ABS)
    assert gust.shape(t0 + 2.0 * d + 1e-9) == gust.shape(100.0) == 0.0
    # symmetric about the peak
    for tau in np.linspace(0.0, d, 17):
        assert gust.shape(t0 + d - tau) == pytest.approx(gust.shape(t0 + d + tau), abs=ABS)


def test_one_minus_cosine_is_smooth():
    t0, d, amplitude = 1.0, 0.8, 5.0
    gust = DiscreteGust(t0, d, amplitude, (1.0, 0.0, 0.0))
    h = 1e-4
    t = np.arange(0.0, t0 + 2.0 * d + 1.0, h)
    v = np.array([gust.ned_mps(s)[0] for s in t])
    slope = np.diff(v) / h
    max_slope = math.pi * amplitude / (2.0 * d)  # the analytic steepest slope
    assert np.abs(slope).max() == pytest.approx(max_slope, rel=1e-3)  # no jump
    # the slope itself is continuous (no kink at start, peak or end): its steps stay
    # at the size of the curvature, A (pi / d)^2 / 2 * h
    max_curvature = amplitude * (math.pi / d) ** 2 / 2.0
    assert np.abs(np.diff(slope)).max() < 1.01 * max_curvature * h
    assert v.min() >= 0.0 and v.max() == pytest.approx(amplitude, rel=1e-6)


def test_gust_hold_and_rise_and_stay():
    held = DiscreteGust(0.0, 1.0, 3.0, (0.0, 1.0, 0.0), hold_s=2.0)
    assert [held.shape(t) for t in (1.0, 2.0, 3.0)] == [1.0, 1.0, 1.0]
    assert held.shape(3.5) == pytest.approx(0.5)
    assert held.shape(4.0) == pytest.approx(0.0, abs=ABS)
    ramp = DiscreteGust(0.0, 1.0, 3.0, (0.0, 1.0, 0.0), hold_s=math.inf)  # MIL-F-8785C's
    assert ramp.shape(0.5) == pytest.approx(0.5)
    assert ramp.shape(1.0) == ramp.shape(1e6) == 1.0


def test_gust_direction_is_normalised():
    gust = DiscreteGust(0.0, 1.0, 10.0, (3.0, 4.0, 0.0))
    assert gust.direction_ned == pytest.approx((0.6, 0.8, 0.0))
    assert gust.ned_mps(1.0) == pytest.approx((6.0, 8.0, 0.0))


def test_gust_constructors():
    by_length = DiscreteGust.from_length(1.0, 30.0, 50.0, 4.0, (0.0, 0.0, 1.0))
    assert by_length.half_duration_s == pytest.approx(0.6)  # d_m / V
    from_west = DiscreteGust.from_wind(0.0, 1.0, speed_mps=3.0, from_deg=270.0, up_mps=4.0)
    assert from_west.amplitude_mps == pytest.approx(5.0)
    assert from_west.ned_mps(1.0) == pytest.approx((0.0, 3.0, -4.0), abs=ABS)


def test_gust_refuses_bad_values():
    with pytest.raises(ValueError, match="half_duration_s"):
        DiscreteGust(0.0, 0.0, 1.0, (1.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="hold_s"):
        DiscreteGust(0.0, 1.0, 1.0, (1.0, 0.0, 0.0), hold_s=-1.0)
    with pytest.raises(ValueError, match="direction_ned"):
        DiscreteGust(0.0, 1.0, 1.0, (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="direction_ned"):
        DiscreteGust(0.0, 1.0, 1.0, (1.0, 0.0))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="airspeed"):
        DiscreteGust.from_length(0.0, 30.0, 0.0, 1.0, (1.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="direction_ned"):
        DiscreteGust.from_wind(0.0, 1.0, 0.0, 90.0)


def test_one_minus_cosine_function():
    assert one_minus_cosine(0.25, 0.0, 0.5) == pytest.approx(0.5)
    assert one_minus_cosine(0.5, 0.0, 0.5) == 1.0
    assert one_minus_cosine(1.0, 0.0, 0.5) == pytest.approx(0.0, abs=ABS)


# --- the composed model ----------------------------------------------------------------


def test_steady_only():
    model = WindModel(WindConfig(dt_s=DT_S, steady=SteadyWind(10.0, 270.0, 1.0)))
    for t in (0.0, 1.0, 100.0):
        assert model.wind_ned_mps(t, 300.0, 50.0, 0.3) == pytest.approx((0, 10, -1), abs=ABS)


def test_set_steady_steps_at_its_time():
    model = WindModel(WindConfig(dt_s=DT_S, steady=SteadyWind(10.0, 270.0)))
    model.set_steady(5.0, SteadyWind(4.0, 0.0))
    assert model.wind_ned_mps(4.996, 300.0, 50.0, 0.0) == pytest.approx((0, 10, 0), abs=ABS)
    assert model.wind_ned_mps(5.0, 300.0, 50.0, 0.0) == pytest.approx((-4, 0, 0), abs=ABS)
    assert model.wind_ned_mps(60.0, 300.0, 50.0, 0.0) == pytest.approx((-4, 0, 0), abs=ABS)


def test_set_steady_ramps_from_the_wind_before():
    model = WindModel(WindConfig(dt_s=DT_S, steady=SteadyWind(10.0, 270.0)))
    model.set_steady(10.0, SteadyWind(0.0, 0.0, up_mps=2.0), ramp_s=4.0)
    model.set_steady(2.0, SteadyWind(6.0, 270.0))  # inserted earlier: the ramp starts at 6
    assert model.steady_ned_mps(1.0) == pytest.approx((0.0, 10.0, 0.0), abs=ABS)
    assert model.steady_ned_mps(9.0) == pytest.approx((0.0, 6.0, 0.0), abs=ABS)
    assert model.steady_ned_mps(12.0) == pytest.approx((0.0, 3.0, -1.0), abs=ABS)  # halfway
    assert model.steady_ned_mps(14.0) == pytest.approx((0.0, 0.0, -2.0), abs=ABS)
    with pytest.raises(ValueError, match="ramp_s"):
        model.set_steady(3.0, SteadyWind(), ramp_s=-1.0)


def test_gusts_add_to_the_steady_wind():
    gusts = (
        DiscreteGust(1.0, 0.5, 3.0, (0.0, 0.0, -1.0)),
        DiscreteGust(1.2, 0.5, 2.0, (1.0, 0.0, 0.0)),
    )
    model = WindModel(WindConfig(dt_s=DT_S, steady=SteadyWind(10.0, 270.0), gusts=gusts))
    assert model.wind_ned_mps(0.5, 300.0, 50.0, 0.0) == pytest.approx((0, 10, 0), abs=ABS)
    assert model.wind_ned_mps(1.5, 300.0, 50.0, 0.0) == pytest.approx(
        (2.0 * gusts[1].shape(1.5), 10.0, -3.0), abs=ABS
    )
    assert model.wind_ned_mps(3.0, 300.0, 50.0, 0.0) == pytest.approx((0, 10, 0), abs=ABS)


def test_turbulence_is_the_dryden_sequence_rotated_by_heading():
    config = WindConfig(dt_s=DT_S, steady=SteadyWind(5.0, 180.0), turbulence="moderate", seed=9)
    model = WindModel(config)
    reference = DrydenTurbulence("moderate", 9, DT_S)
    heading = math.radians(120.0)
    steady = np.array(SteadyWind(5.0, 180.0).ned_mps())
    expected = [gust_to_ned(*reference.current(200.0), heading)]
    expected += [gust_to_ned(*reference.step(200.0, 45.0), heading) for _ in range(99)]
    got = [model.wind_ned_mps(k * DT_S, 200.0, 45.0, heading) for k in range(100)]
    np.testing.assert_allclose(np.array(got) - steady, expected, rtol=0, atol=1e-12)
    assert np.std(np.array(got)[:, 2]) > 0.0


def test_turbulence_deterministic_and_idempotent_within_a_step():
    def flight(seed: int) -> np.ndarray:
        model = WindModel(WindConfig(dt_s=DT_S, turbulence="light", seed=seed))
        return np.array([model.wind_ned_mps(k * DT_S, 100.0, 40.0, 0.0) for k in range(500)])

    assert flight(1).tobytes() == flight(1).tobytes()
    assert np.all(flight(1) != flight(2))
    model = WindModel(WindConfig(dt_s=DT_S, turbulence="light", seed=1))
    first = model.wind_ned_mps(0.4, 100.0, 40.0, 0.0)
    assert model.wind_ned_mps(0.4, 100.0, 40.0, 0.0) == first
    assert model.wind_ned_mps(0.4 + 0.1 * DT_S, 100.0, 40.0, 0.0) == first  # same step
    assert model.wind_ned_mps(0.4 + DT_S, 100.0, 40.0, 0.0) != first
    with pytest.raises(ValueError, match="time went back"):
        model.wind_ned_mps(0.2, 100.0, 40.0, 0.0)


def test_config_refuses_bad_values():
    with pytest.raises(ValueError, match="intensity"):
        WindConfig(dt_s=DT_S, turbulence="gale")
    with pytest.raises(ValueError, match="dt_s"):
        WindConfig(dt_s=0.0)
