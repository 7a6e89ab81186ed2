"""Our c172 against JSBSim's c172p at the same weight (2450 lb), side by side.

Both figures are computed in this run: JSBSim's by tests/support/jsbsim_reference.py, ours by
sitl.sim.performance with the same definitions. Each must agree within 10%.
"""

import math

import pytest

pytest.importorskip("jsbsim")

import jsbsim_reference as ref

from sitl.constants import KNOT_MPS
from sitl.environment.conditions import Environment
from sitl.profile.aircraft import load_aircraft
from sitl.sim import performance
from sitl.sim.trim import trim

TOLERANCE = 0.10
C172 = load_aircraft("c172")
ISA = Environment(atmosphere="isa", earth="wgs84")


def test_same_weight():
    assert C172.mass.mass == pytest.approx(ref.GROSS_WEIGHT_LB * ref.LB_KG, rel=1e-3)


def test_trim_at_44_mps_1000_m():
    theirs = ref.trim_44mps_1000m()
    ours = trim(C172, ISA, alt_m=1000.0, airspeed_mps=44.0)
    assert ours.controls.throttle == pytest.approx(theirs.throttle, rel=TOLERANCE)
    assert ours.alpha_rad == pytest.approx(theirs.alpha_rad, rel=TOLERANCE)
    assert math.degrees(ours.alpha_rad) == pytest.approx(3.9, abs=0.5)


def test_one_g_stall_speed():
    theirs = ref.stall_speed_1000m()
    ours = performance.stall(C172, ISA, 1000.0)
    assert ours.airspeed_mps == pytest.approx(theirs.tas_mps, rel=TOLERANCE)
    assert ours.airspeed_mps / KNOT_MPS == pytest.approx(58.8, rel=TOLERANCE)


@pytest.mark.parametrize("alt_m", [0.0, 1000.0])
def test_max_level_speed_at_full_throttle(alt_m):
    theirs = ref.max_level_speed(alt_m)
    ours = performance.max_level_speed(C172, ISA, alt_m)
    assert ours.airspeed_mps == pytest.approx(theirs.tas_mps, rel=TOLERANCE)
    # the issue's ~127-137 KTAS, within the same 10%
    assert 127.0 * (1 - TOLERANCE) < ours.airspeed_mps / KNOT_MPS < 137.0 * (1 + TOLERANCE)


@pytest.mark.parametrize("alt_m", [0.0, 1000.0])
def test_climb_rate_at_full_throttle_75_kcas(alt_m):
    theirs = ref.climb_full_throttle(ref.CLIMB_CAS_KT, alt_m)
    ours = performance.climb(C172, ISA, alt_m, 75.0 * KNOT_MPS)
    assert ours.airspeed_mps == pytest.approx(theirs.tas_mps, rel=1e-3)  # the same 75 KCAS
    assert ours.climb_rate_mps == pytest.approx(theirs.climb_rate_mps, rel=TOLERANCE)


def test_stall_breaks_the_lift():
    # past the stall angle the lift falls: the profile has a real stall, unlike the book's
    alpha_max = performance.alpha_of_max_lift_rad(C172)
    assert math.degrees(alpha_max) == pytest.approx(13.8, abs=1.5)
    with pytest.raises(performance.TrimError):
        trim(C172, ISA, alt_m=1000.0, airspeed_mps=0.85 * ref.stall_speed_1000m().tas_mps)
