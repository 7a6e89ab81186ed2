"""Sanity windows for the JSBSim c172p reference figures (tests/support/jsbsim_reference.py).

These pin the reference itself, so that a JSBSim upgrade (or a change to the c172p files it
ships) that moves the figures shows up here before it silently moves the comparison with our
own Cessna model.
"""

import math

import pytest

pytest.importorskip("jsbsim")

import jsbsim_reference as ref

KT = ref.KT_MPS


def test_trim_44mps_1000m_in_window() -> None:
    t = ref.trim_44mps_1000m()
    assert t.tas_mps == pytest.approx(44.0, abs=1e-6)
    assert t.alt_msl_m == pytest.approx(1000.0, abs=1e-3)
    assert abs(t.climb_rate_mps) < 1e-3
    assert 0.6 < t.throttle < 0.8
    assert 3.0 < math.degrees(t.alpha_rad) < 5.0
    assert -5.0 < math.degrees(t.elevator_rad) < 2.0
    # Level, small alpha: thrust balances drag, lift carries the weight.
    assert t.thrust_n == pytest.approx(t.drag_n, rel=0.01)
    weight_n = ref.GROSS_WEIGHT_LB * ref.LB_KG * 9.80665
    assert t.lift_n + t.thrust_n * math.sin(t.alpha_rad) == pytest.approx(weight_n, rel=0.01)


def test_newton_trim_agrees_with_jsbsim_trim() -> None:
    jsb = ref.trim_44mps_1000m()
    own = ref.trim_level_newton(44.0, 1000.0)
    assert own.throttle == pytest.approx(jsb.throttle, abs=1e-3)
    assert own.alpha_rad == pytest.approx(jsb.alpha_rad, abs=1e-4)
    assert own.elevator_rad == pytest.approx(jsb.elevator_rad, abs=1e-3)
    assert own.thrust_n == pytest.approx(jsb.thrust_n, rel=1e-3)


def test_stall_speed_1000m_in_window() -> None:
    s = ref.stall_speed_1000m()
    assert 50.0 < s.tas_kt < 65.0
    assert s.alpha_rad == pytest.approx(ref.ALPHA_CL_MAX_RAD, abs=1e-9)
    assert 1.2 < s.cl < 1.5
    assert 0.0 < s.throttle < 1.0
    assert abs(s.trim.climb_rate_mps) < 1e-3


def test_stall_speed_is_where_jsbsim_trim_stops_converging() -> None:
    assert ref.lowest_trimmable_tas_mps() == pytest.approx(
        ref.stall_speed_1000m().tas_mps, abs=0.05
    )


@pytest.mark.parametrize("alt_msl_m", [0.0, 1000.0])
def test_max_level_speed_in_window(alt_msl_m: float) -> None:
    v = ref.max_level_speed(alt_msl_m)
    assert 115.0 < v.tas_kt < 145.0
    assert v.throttle == pytest.approx(1.0)
    assert abs(v.climb_rate_mps) < 1e-3
    assert v.thrust_n == pytest.approx(v.drag_n, rel=0.01)
    # Faster than the part-throttle cruise and than the stall.
    assert v.tas_mps > ref.trim_44mps_1000m().tas_mps > ref.stall_speed_1000m().tas_mps


@pytest.mark.parametrize("alt_msl_m", [0.0, 1000.0])
def test_climb_75kcas_in_window(alt_msl_m: float) -> None:
    c = ref.climb_full_throttle(ref.CLIMB_CAS_KT, alt_msl_m)
    assert c.cas_mps == pytest.approx(75.0 * KT, abs=1e-3)
    assert c.throttle == pytest.approx(1.0)
    assert 600.0 < c.climb_rate_fpm < 1000.0
    assert c.climb_rate_mps == pytest.approx(c.tas_mps * math.sin(c.gamma_rad), rel=1e-3)


def test_climb_is_better_at_sea_level() -> None:
    assert ref.climb_75kcas_sea_level().climb_rate_mps > ref.climb_75kcas_1000m().climb_rate_mps


@pytest.mark.parametrize(
    "case",
    [ref.max_level_speed_1000m, ref.max_level_speed_sea_level, ref.climb_75kcas_1000m],
)
def test_full_throttle_states_hold_in_free_flight(case) -> None:
    # The frozen-state Newton trim must give an equilibrium of the running simulation.
    start = case()
    end = ref.free_flight(start, 1.0)
    assert end.tas_mps == pytest.approx(start.tas_mps, abs=0.02)
    assert end.alt_msl_m - start.alt_msl_m == pytest.approx(start.climb_rate_mps, abs=0.02)
    assert end.engine_rpm == pytest.approx(start.engine_rpm, abs=1.0)


def test_full_throttle_thrust_is_sane() -> None:
    static_sl_n = ref.static_thrust_n(0.0, 0.0)
    assert 1800.0 < static_sl_n < 2400.0
    assert ref.static_thrust_n(0.0, 1000.0) < static_sl_n
    assert ref.static_thrust_n(70.0, 0.0) < ref.static_thrust_n(50.0, 0.0)


def test_results_are_deterministic() -> None:
    assert ref.max_level_speed.__wrapped__(1000.0) == ref.max_level_speed_1000m()
    assert ref.stall_speed.__wrapped__(ref.STALL_ALT_M) == ref.stall_speed_1000m()
    assert ref.trim_level.__wrapped__(44.0, 1000.0) == ref.trim_44mps_1000m()


def test_step_time_is_measured() -> None:
    assert 0.0 < ref.step_time_us(2000) < 1000.0
