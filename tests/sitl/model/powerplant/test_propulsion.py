"""Propulsion: the c172's piston engine and propeller against JSBSim c172p, the throttle
lag, shaft speeds, engine failure, and the book's constant thrust unchanged."""

import copy
import math
import tomllib

import numpy as np
import pytest

from sitl.environment import atmosphere
from sitl.environment.conditions import Environment
from sitl.model import dynamics
from sitl.model.layout import (
    E_ENGINE_FAILED,
    N_CONTROLS,
    U_THROTTLE,
    X_ALT,
    X_POWER_SETTING,
    X_PROP_SPEED,
    X_U,
    X_W,
)
from sitl.model.powerplant import engine, propeller, propulsion
from sitl.model.powerplant.propulsion import PistonPropeller, ThrustCurve
from sitl.model.state import Controls, State
from sitl.profile.aircraft import PROFILE_DIR, AircraftProfileError, load_aircraft, parse_profile
from sitl.sim.simulation import Simulation
from sitl.sim.trim import steady_engine, steady_shaft_speed_radps, trim

C172 = load_aircraft("c172")
BOOK = load_aircraft("book-c172")
ISA = Environment()
RPM = 30.0 / math.pi  # rpm per rad/s


def level(airspeed_mps: float, alt_m: float) -> State:
    return State.level(airspeed_mps=airspeed_mps, alt_m=alt_m, lat_deg=0.0, lon_deg=0.0)


def steady_thrust(airspeed_mps, alt_m, throttle=1.0, environment=ISA, aircraft=C172):
    """(thrust [N], shaft speed [rpm]) with the engine steady, airframe level at alpha 0."""
    controls = Controls(throttle=throttle)
    state = steady_engine(aircraft, environment, level(airspeed_mps, alt_m), controls)
    _, _, rho = atmosphere.isa(alt_m)
    thrust, *_ = propulsion.shaft_loads(
        state.to_array(), controls.to_array(), aircraft.pack(), environment.pack(),
        airspeed_mps, rho,
    )  # fmt: skip
    return thrust, state.prop_speed_radps * RPM


def shaft_only(x, u, a, e, seconds, dt=0.002):
    """Integrate only the shaft speed and power setting (RK4), the airframe held still."""
    x = x.copy()
    airspeed = math.hypot(x[X_U], x[X_W])
    _, _, rho = atmosphere.isa(x[X_ALT])

    def rates(y):
        x[X_PROP_SPEED], x[X_POWER_SETTING] = y
        _, _, omega_dot, setting_dot = propulsion.propulsion_loads(x, u, a, e, airspeed, rho)
        return np.array([omega_dot, setting_dot])

    y = np.array([x[X_PROP_SPEED], x[X_POWER_SETTING]])
    for _ in range(round(seconds / dt)):
        k1 = rates(y)
        k2 = rates(y + 0.5 * dt * k1)
        k3 = rates(y + 0.5 * dt * k2)
        k4 = rates(y + dt * k3)
        y = y + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    x[X_PROP_SPEED], x[X_POWER_SETTING] = y
    return x


# --- Thrust against JSBSim's c172p ---------------------------------------------------
# At sea level JSBSim's full-rich mixture is its best-power mixture and our engine
# reproduces its power to 0.1%: thrust within 1% (measured: 0.05%). At 1000 m JSBSim's
# richer mixture makes 4-6% more power than the charge-density law
# (sitl.model.powerplant.engine), and
# its thrust is 2-6% higher at full throttle, 6% at the cruise throttle: within 8%.
JSBSIM_TOLERANCE = {0.0: 0.01, 1000.0: 0.08}


@pytest.mark.reference
@pytest.mark.parametrize("alt_m", [0.0, 1000.0])
def test_full_throttle_thrust_matches_jsbsim_and_falls_with_airspeed(alt_m):
    ref = pytest.importorskip("jsbsim_reference")
    speeds = (0.0, 20.0, 40.0, 50.0, 60.0, 70.0)
    ours = {v: steady_thrust(v, alt_m)[0] for v in speeds}
    for v in speeds:
        assert ours[v] == pytest.approx(ref.static_thrust_n(v, alt_m), rel=JSBSIM_TOLERANCE[alt_m])
    assert ours[0.0] > 1800.0  # ~2.1 kN static at sea level
    assert ours[70.0] < ours[60.0] < ours[50.0]  # past the RPM rise, thrust falls with speed
    assert ours[70.0] < 0.9 * ours[0.0]


@pytest.mark.reference
def test_part_throttle_thrust_at_the_cruise_trim_matches_jsbsim():
    ref = pytest.importorskip("jsbsim_reference")
    cruise = ref.trim_44mps_1000m()
    thrust, rpm = steady_thrust(44.0, 1000.0, cruise.throttle)
    assert thrust == pytest.approx(cruise.thrust_n, rel=JSBSIM_TOLERANCE[1000.0])  # -6%
    assert rpm == pytest.approx(cruise.engine_rpm, rel=0.05)


def test_static_thrust_at_sea_level_is_jsbsims_number():
    # the report's table (JSBSim c172p, eng_io320 + prop_75in2f): 2107 N at 2538 RPM
    thrust, rpm = steady_thrust(0.0, 0.0)
    assert thrust == pytest.approx(2107.0, rel=0.01)
    assert rpm == pytest.approx(2538.0, rel=0.01)


# --- The engine -----------------------------------------------------------------------
def test_full_throttle_power_lapses_like_gagg_ferrar():
    a = C172.pack()
    omega = C172.propulsion.engine.rated_speed

    def brake_power(alt_m: float) -> float:
        temperature, pressure, _ = atmosphere.isa(alt_m)
        return omega * engine.brake_torque_nm(a, 1.0, omega, pressure, pressure, temperature, False)

    assert brake_power(0.0) == pytest.approx(C172.propulsion.engine.max_power, rel=1e-9)
    for alt_m in (1000.0, 2000.0, 3000.0):
        sigma = atmosphere.isa(alt_m)[2] / atmosphere.isa(0.0)[2]
        gagg_ferrar = 1.132 * sigma - 0.132
        assert brake_power(alt_m) / brake_power(0.0) == pytest.approx(gagg_ferrar, abs=0.01)


def test_manifold_pressure_follows_the_throttle_and_jsbsims_two_points():
    a = C172.pack()
    e = C172.propulsion.engine
    assert engine.manifold_ratio(a, 1.0, e.rated_speed) == pytest.approx(e.manifold_ratio_full)
    assert engine.manifold_ratio(a, 0.0, e.idle_speed) == pytest.approx(e.manifold_ratio_closed)
    ratios = [engine.manifold_ratio(a, s, 2000.0 / RPM) for s in np.linspace(0.0, 1.0, 11)]
    assert np.all(np.diff(ratios) > 0.0)


def test_throttle_lag_reaches_63_percent_after_tau():
    cruise = trim(C172, ISA, alt_m=1000.0, airspeed_mps=44.0)
    tau = C172.propulsion.engine.throttle_time_constant
    assert tau == pytest.approx(1.0)
    sim = Simulation(C172, ISA, cruise.state)
    before = cruise.controls.throttle
    full = Controls(elevator=cruise.controls.elevator, throttle=1.0)
    sim.step(full, n=round(tau / sim.config.dt_s))
    reached = (sim.state.power_setting - before) / (1.0 - before)
    assert reached == pytest.approx(1.0 - math.exp(-1.0), abs=1e-6)
    # and the engine's torque at the shaft speed of the moment rose with it
    a = C172.pack()
    x = sim.state_array
    temperature, pressure, _ = atmosphere.isa(x[X_ALT])
    omega = x[X_PROP_SPEED]
    torque = [
        engine.brake_torque_nm(a, s, omega, pressure, pressure, temperature, False)
        for s in (before, x[X_POWER_SETTING], 1.0)
    ]
    assert torque[0] < torque[1] < torque[2]


def test_shaft_speeds_are_sane():
    idle_static = steady_thrust(0.0, 0.0, throttle=0.0)
    assert 600.0 < idle_static[1] < 1000.0  # JSBSim idles at 767 RPM here
    assert 100.0 < idle_static[0] < 400.0  # and pushes a little
    cruise_full = steady_thrust(50.0, 1000.0)[1]
    assert 2700.0 < cruise_full < 2900.0  # the fixed-pitch propeller overspeeds (JSBSim 2868)
    cruise = trim(C172, ISA, alt_m=1000.0, airspeed_mps=44.0)
    assert 1900.0 < cruise.state.prop_speed_radps * RPM < 2400.0  # JSBSim 2142 RPM


def test_trim_solves_a_steady_shaft_with_the_power_setting_at_the_throttle():
    cruise = trim(C172, ISA, alt_m=1000.0, airspeed_mps=44.0)
    x, u = cruise.state.to_array(), cruise.controls.to_array()
    xdot = dynamics.derivatives(x, u, C172.pack(), ISA.pack())
    assert abs(xdot[X_PROP_SPEED]) < 1e-8
    assert xdot[X_POWER_SETTING] == 0.0
    assert cruise.state.power_setting == cruise.controls.throttle
    assert steady_shaft_speed_radps(x, u, C172.pack(), ISA.pack()) == pytest.approx(
        cruise.state.prop_speed_radps, rel=1e-9
    )


def test_a_start_that_is_not_trimmed_gets_a_running_engine():
    start = steady_engine(C172, ISA, level(44.0, 1000.0), Controls(throttle=0.5))
    assert start.power_setting == 0.5
    assert start.prop_speed_radps * RPM > 1000.0
    xdot = dynamics.derivatives(
        start.to_array(), Controls(throttle=0.5).to_array(), C172.pack(), ISA.pack()
    )
    assert abs(xdot[X_PROP_SPEED]) < 1e-6


# --- Engine failure -----------------------------------------------------------------
def test_engine_failure_cuts_the_thrust_and_the_propeller_windmills():
    failed = Environment(engine_failed=True)
    cruise = trim(C172, ISA, alt_m=1000.0, airspeed_mps=50.0)
    x, u = cruise.state.to_array(), cruise.controls.to_array()
    a, e = C172.pack(), failed.pack()
    assert e[E_ENGINE_FAILED] == 1.0
    # no engine power: the shaft only has its losses
    temperature, pressure, _ = atmosphere.isa(1000.0)
    omega = x[X_PROP_SPEED]
    assert engine.brake_torque_nm(a, 1.0, omega, pressure, pressure, temperature, True) < 0.0
    # the propeller runs down to a windmill and drags
    after = shaft_only(x, u, a, e, seconds=20.0)
    windmill = steady_shaft_speed_radps(x, u, a, e)
    assert 500.0 < windmill * RPM < 1500.0
    assert after[X_PROP_SPEED] == pytest.approx(windmill, rel=1e-3)
    _, _, rho = atmosphere.isa(1000.0)
    thrust, *_ = propulsion.shaft_loads(after, u, a, e, 50.0, rho)
    assert -300.0 < thrust < -50.0
    # the running engine made thrust in the same state
    assert propulsion.shaft_loads(x, u, a, ISA.pack(), 50.0, rho)[0] > 500.0


def test_a_propeller_that_stops_stays_stopped():
    failed = Environment(engine_failed=True)
    x = level(30.0, 1000.0).to_array()  # too slow to windmill against the friction
    u = Controls(throttle=0.0).to_array()
    assert steady_shaft_speed_radps(x, u, C172.pack(), failed.pack()) == 0.0
    x[X_PROP_SPEED] = 100.0
    after = shaft_only(x, u, C172.pack(), failed.pack(), seconds=30.0)
    assert 0.0 <= after[X_PROP_SPEED] < 1.0  # run down to rest, never backwards


def test_the_propeller_never_makes_energy():
    # as a propeller T V <= P; as a windmill the shaft gets at most the drag's power
    a = C172.pack()
    rho, sound = 1.225, 340.3
    omega = 2000.0 / RPM
    for v in np.linspace(0.5, 130.0, 200):
        thrust, torque = propeller.thrust_torque(a, omega, v, rho, sound)
        shaft_power = torque * omega
        if thrust > 0.0:
            assert thrust * v <= shaft_power
        elif shaft_power < 0.0:
            assert -shaft_power <= -thrust * v


# --- The book's constant thrust -----------------------------------------------------
def test_the_book_keeps_its_constant_thrust_and_no_engine_states():
    assert isinstance(BOOK.propulsion, ThrustCurve)
    assert not propulsion.has_shaft(BOOK.pack())
    a, e = BOOK.pack(), Environment.book().pack()
    u = np.zeros(N_CONTROLS)
    for throttle in (0.0, 0.3, 1.0):
        u[U_THROTTLE] = throttle
        for airspeed in (0.0, 44.0, 90.0):
            x = level(airspeed, 1000.0).to_array()
            x[X_PROP_SPEED] = 123.0  # ignored
            loads = propulsion.propulsion_loads(x, u, a, e, airspeed, 1.225)
            assert loads == (throttle * 3000.0, 0.0, 0.0, 0.0)
    e[E_ENGINE_FAILED] = 1.0
    assert propulsion.propulsion_loads(x, u, a, e, 44.0, 1.225) == (0.0, 0.0, 0.0, 0.0)
    start = steady_engine(BOOK, Environment.book(), level(44.0, 1000.0), Controls(throttle=0.8))
    assert start.prop_speed_radps == 0.0


# --- The profile section ------------------------------------------------------------
def c172_document() -> dict:
    return tomllib.loads((PROFILE_DIR / "c172.toml").read_text(encoding="utf-8"))


def test_the_c172_profile_is_an_engine_and_a_propeller():
    assert isinstance(C172.propulsion, PistonPropeller)
    assert C172.propulsion.has_shaft
    assert C172.sources["propulsion.propeller.thrust_coefficient"] == "jsbsim"
    names = dict(C172.propulsion.rows())
    assert names["engine.rated_speed"] == pytest.approx(2700.0 / RPM)
    assert names["propeller.thrust_coefficient[J=0]"] == 0.073


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d["propulsion"].pop("propeller"), "propulsion.propeller: missing"),
        (lambda d: d["propulsion"].update(static_thrust={"value": 1.0, "unit": "N",
                                                         "source": "jsbsim"}),
         "propulsion.static_thrust: not a field of an engine and propeller"),
        (lambda d: d["propulsion"]["propeller"]["power_coefficient"]["advance_ratio"].__setitem__(
            1, 0.15), "must have the advance ratios of thrust_coefficient"),
        (lambda d: [d["propulsion"]["propeller"][k]["advance_ratio"].__setitem__(1, 0.15)
                    for k in ("thrust_coefficient", "power_coefficient")],
         "J must be evenly spaced"),
        (lambda d: d["propulsion"]["propeller"]["thrust_coefficient"]["value"].pop(),
         "needs as many values"),
        (lambda d: d["propulsion"]["engine"]["idle_speed"].update(value=3000.0),
         "rated_speed: must be above idle_speed"),
        (lambda d: d["propulsion"]["engine"]["manifold_ratio_full"].update(value=1.2),
         "no supercharging"),
        (lambda d: d["propulsion"]["engine"]["throttle_time_constant"].update(value=0.0),
         "throttle_time_constant: must be > 0"),
        (lambda d: d["propulsion"]["engine"]["bore"].update(unit="in"), "is not a length"),
    ],
)  # fmt: skip
def test_a_bad_propulsion_section_is_refused_naming_the_field(edit, message):
    document = copy.deepcopy(c172_document())
    edit(document)
    with pytest.raises(AircraftProfileError, match=r"c172\.toml: ") as raised:
        parse_profile("c172.toml", document)
    assert message in str(raised.value)
