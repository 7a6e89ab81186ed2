"""Our c172's modes and control powers against JSBSim's c172p, side by side (issue 17).

Both models are trimmed level (ISA, still air) at 50 m/s TAS, 1000 m and at 35 m/s, sea
level, flown through the same manoeuvres (the same normalised inputs added to each one's
trim) and measured by the same code (sitl.sim.mode_fit): JSBSim's by
tests/support/jsbsim_dynamics.py, ours by sitl.sim.manoeuvres. Each figure within 10%;
the spiral of the same sign and its time to half or double within 30%.

The roll rate: the mean of right and left within 10%, and ours symmetric. The real
Cessna 172's ailerons are differential (TCDS 3A12: 20 deg up, 15 deg down), but in a roll
both move at once, one up and one down, so the rolling moment is the same either way:
17.5 deg of mean travel. JSBSim's c172p reads only the left aileron (-20/+15 deg) in its
ClDa, CYda and Cnda, so it rolls right on 15 deg and left on 20: a 24% asymmetry of its
model, not of the aircraft (checked here too, so that a change of JSBSim shows).
"""

import functools

import pytest

pytest.importorskip("jsbsim")

import jsbsim_dynamics as jd

from sitl.environment import atmosphere
from sitl.environment.conditions import Environment
from sitl.model.layout import X_U
from sitl.model.powerplant import propulsion
from sitl.profile.aircraft import load_aircraft
from sitl.sim import manoeuvres, mode_fit
from sitl.sim.mode_fit import Figures
from sitl.sim.trim import trim

TOLERANCE = 0.10
SPIRAL_TOLERANCE = 0.30
CONDITIONS = [(50.0, 1000.0), (35.0, 0.0)]  # (TAS [m/s], altitude [m])
IDS = ["50mps-1000m", "35mps-sea-level"]
JSBSIM_AILERON_RATIO = 15.0 / 20.0  # its right roll on 15 deg, the left on 20
C172 = load_aircraft("c172")


@functools.cache
def figures(model: str, tas_mps: float, alt_m: float) -> Figures:
    """The figures of "jsbsim" or "c172" at a condition (computed once per session)."""
    if model == "jsbsim":
        return mode_fit.measure(lambda m, d: jd.fly(alt_m, tas_mps, m, d))
    return mode_fit.measure(lambda m, d: manoeuvres.fly(C172, alt_m, tas_mps, m, d))


def both(condition: tuple[float, float]) -> tuple[Figures, Figures]:
    """(JSBSim's, ours) at a condition."""
    return figures("jsbsim", *condition), figures("c172", *condition)


@pytest.mark.parametrize("condition", CONDITIONS, ids=IDS)
def test_phugoid(condition):
    theirs, ours = both(condition)
    assert ours.phugoid.period_s == pytest.approx(theirs.phugoid.period_s, rel=TOLERANCE)
    assert ours.phugoid.damping_ratio == pytest.approx(theirs.phugoid.damping_ratio, rel=TOLERANCE)


@pytest.mark.parametrize("condition", CONDITIONS, ids=IDS)
def test_short_period_frequency(condition):
    theirs, ours = both(condition)
    assert ours.short_period.natural_frequency_radps == pytest.approx(
        theirs.short_period.natural_frequency_radps, rel=TOLERANCE
    )


@pytest.mark.parametrize("condition", CONDITIONS, ids=IDS)
def test_short_period_damping(condition):
    theirs, ours = both(condition)
    assert ours.short_period.damping_ratio == pytest.approx(
        theirs.short_period.damping_ratio, rel=TOLERANCE
    )


@pytest.mark.parametrize("condition", CONDITIONS, ids=IDS)
def test_pitch_rate_per_unit_elevator(condition):
    theirs, ours = both(condition)
    assert ours.pitch_rate_per_unit_degps == pytest.approx(
        theirs.pitch_rate_per_unit_degps, rel=TOLERANCE
    )


@pytest.mark.parametrize("condition", CONDITIONS, ids=IDS)
def test_load_factor_per_unit_elevator(condition):
    theirs, ours = both(condition)
    assert ours.load_factor_per_unit == pytest.approx(theirs.load_factor_per_unit, rel=TOLERANCE)


@pytest.mark.parametrize("condition", CONDITIONS, ids=IDS)
def test_dutch_roll(condition):
    theirs, ours = both(condition)
    assert ours.dutch_roll.period_s == pytest.approx(theirs.dutch_roll.period_s, rel=TOLERANCE)
    assert ours.dutch_roll.damping_ratio == pytest.approx(
        theirs.dutch_roll.damping_ratio, rel=TOLERANCE
    )


@pytest.mark.parametrize("condition", CONDITIONS, ids=IDS)
def test_sideslip_per_unit_rudder(condition):
    theirs, ours = both(condition)
    assert ours.sideslip_per_unit_deg == pytest.approx(theirs.sideslip_per_unit_deg, rel=TOLERANCE)


@pytest.mark.parametrize("condition", CONDITIONS, ids=IDS)
def test_roll_mode_time_constant(condition):
    theirs, ours = both(condition)
    assert ours.roll_time_constant_s == pytest.approx(theirs.roll_time_constant_s, rel=TOLERANCE)


@pytest.mark.parametrize("condition", CONDITIONS, ids=IDS)
def test_roll_rate_per_unit_aileron(condition):
    theirs, ours = both(condition)
    assert ours.roll_rate_mean_per_unit_degps == pytest.approx(
        theirs.roll_rate_mean_per_unit_degps, rel=TOLERANCE
    )
    # ours symmetric, as the aircraft; JSBSim's in the ratio of its left aileron's travel
    assert ours.roll_rate_right_per_unit_degps == pytest.approx(
        ours.roll_rate_left_per_unit_degps, rel=0.01
    )
    assert theirs.roll_rate_right_per_unit_degps / theirs.roll_rate_left_per_unit_degps == (
        pytest.approx(JSBSIM_AILERON_RATIO, rel=0.05)
    )


@pytest.mark.parametrize("condition", CONDITIONS, ids=IDS)
def test_spiral(condition):
    theirs, ours = both(condition)
    assert (ours.spiral_rate_1ps > 0.0) == (theirs.spiral_rate_1ps > 0.0)
    assert ours.spiral_time_s == pytest.approx(theirs.spiral_time_s, rel=SPIRAL_TOLERANCE)


@pytest.mark.parametrize("condition", CONDITIONS, ids=IDS)
def test_tail_dynamic_pressure_in_the_slipstream(condition):
    # ours: (u + 2 v_i)^2 / V^2 at our trim; JSBSim's qbar-induced-psf / qbar-psf at its own
    tas, alt = condition
    environment = Environment(atmosphere="isa", earth="wgs84")
    start = trim(C172, environment, alt_m=alt, airspeed_mps=tas)
    x, u, a = start.state.to_array(), start.controls.to_array(), C172.pack()
    _, _, rho = atmosphere.isa(alt)
    thrust, *_ = propulsion.propulsion_loads(x, u, a, environment.pack(), tas, rho)
    induced = propulsion.induced_velocity_mps(a, thrust, x[X_U], rho)
    ours = ((x[X_U] + 2.0 * induced) / tas) ** 2
    assert ours == pytest.approx(jd.slipstream_ratio(alt, tas), rel=0.05)
    assert ours > 1.2  # a quarter more elevator and rudder power than the free stream's
