"""The ground: a field at an elevation, the landing gear on it, touchdowns and crashes.

References: JSBSim's c172p at 2450 lb resting on the ground (the `jsbsim` pip package,
the same gear data as sitl/profile/data/c172.toml; figures below measured with it after
20 s of settling) and its full-throttle takeoff roll with a little nose-up elevator;
free-fall kinematics for the drops; the kinematic turn radius of a steered nose wheel.
"""

import contextlib
import math
import re
import tomllib
from dataclasses import replace

import numpy as np
import pytest

from sitl import frames
from sitl.environment import atmosphere
from sitl.environment.conditions import Environment
from sitl.model import contact, dynamics, gear, navigator
from sitl.model.layout import A_GEAR_BLOCK, A_MASS, E_EARTH, N_CONTROLS, X_ALT, X_LAT
from sitl.model.state import Controls, State
from sitl.profile.aircraft import PROFILE_DIR, AircraftProfileError, load_aircraft, parse_profile
from sitl.sim.resting import RestingStateError, resting_state
from sitl.sim.simulation import SITL_DT_S, CrashError, Simulation
from sitl.sim.trim import steady_engine, trim

KT_MPS = 1852.0 / 3600.0
FIELD_ALT_M = 1630.0  # a field at an elevation (about Albuquerque's)
FIELD_LAT_DEG, FIELD_LON_DEG = 35.04, -106.61

# JSBSim c172p at 2450 lb at rest on level ground (terrain 0 ft, 20 s settled)
JSBSIM_REST_PITCH_DEG = 1.8005
JSBSIM_REST_CG_HEIGHT_M = 1.2325  # position/h-agl-ft
JSBSIM_NOSE_COMPRESSION_M = 0.1017  # gear/unit[0]/compression-ft
JSBSIM_MAIN_COMPRESSION_M = 0.0520  # gear/unit[1,2]/compression-ft
# JSBSim c172p, full throttle from rest at sea level, elevator command -0.15 (nose up):
# all wheels off at 63.3 KCAS after 376 m, 20.2 s.
JSBSIM_LIFTOFF_KCAS = 63.3
JSBSIM_LIFTOFF_DISTANCE_M = 376.0

SAFE_SINK_MPS = 3.1  # the c172's heavy_sink_rate (14 CFR 23.723(b): 1.2 x 2.60 m/s)
CRASH_SINK_MPS = 4.65  # the c172's max_sink_rate (14 CFR 23.303: 1.5 x 3.1 m/s)


@pytest.fixture(scope="module")
def c172():
    return load_aircraft("c172")


def field(alt_m: float = FIELD_ALT_M, **kwargs) -> Environment:
    return Environment(ground_alt_m=alt_m, **kwargs)


def at_rest(aircraft, environment: Environment, heading_deg: float = 0.0) -> State:
    return resting_state(aircraft, environment, FIELD_LAT_DEG, FIELD_LON_DEG, heading_deg)


def fly(sim: Simulation, controls: Controls, duration_s: float, until=None):
    """Step one step at a time; the contact events the simulation recorded, as (time,
    event); stop when until(event) or at a crash (the simulation refuses to go on)."""
    events = []
    seen = len(sim.contact_events)
    for _ in range(round(duration_s / sim.config.dt_s)):
        with contextlib.suppress(CrashError):
            sim.step(controls)
        for time_s, event in sim.contact_events[seen + len(events) :]:
            events.append((time_s, event))
            if until is not None and until(event):
                return events
        if sim.crash is not None:
            break
    return events


def heights(sim: Simulation) -> np.ndarray:
    return contact.point_heights(sim.state_array, sim._a, sim._e)


def ground_speed(state: State) -> float:
    vn, ve, _ = state.velocity_ned_mps
    return math.hypot(vn, ve)


def raised(aircraft, environment, rest: State, clearance_m: float) -> State:
    """``rest`` lifted until its lowest wheel is ``clearance_m`` above the ground."""
    lowest = contact.point_heights(rest.to_array(), aircraft.pack(), environment.pack())[:3].min()
    return replace(rest, alt_m=rest.alt_m + clearance_m - lowest)


# --- The profile section ---------------------------------------------------------
def test_gear_section_parses_into_si_and_packs_into_its_block(c172):
    landing_gear = c172.gear
    assert landing_gear.present
    assert landing_gear.nose.steering_max == pytest.approx(math.radians(10.0))
    assert landing_gear.left.brake_friction == 0.78 and landing_gear.nose.brake_friction == 0.0
    assert landing_gear.structure_names == (
        "left_wingtip", "right_wingtip", "tail", "propeller_tip", "belly",
    )  # fmt: skip
    assert c172.sources["gear.nose.stiffness"] == "jsbsim"
    assert c172.sources["gear.max_sink_rate"] == "far23"
    a = c172.pack()
    nose = A_GEAR_BLOCK + gear.G_WHEELS + gear.WHEEL_NOSE * gear.WHEEL_SIZE
    right = A_GEAR_BLOCK + gear.G_WHEELS + gear.WHEEL_RIGHT * gear.WHEEL_SIZE
    assert a[A_GEAR_BLOCK + gear.G_PRESENT] == 1.0
    assert a[A_GEAR_BLOCK + gear.G_MAX_SINK_RATE] == CRASH_SINK_MPS
    assert a[A_GEAR_BLOCK + gear.G_HEAVY_SINK_RATE] == SAFE_SINK_MPS
    assert a[nose + gear.W_STIFFNESS] == 26269.0
    assert a[right + gear.W_Y] == 1.0922
    assert a[A_GEAR_BLOCK + gear.G_N_STRUCTURE] == 5
    # JSBSim c172p: a wheelbase of 1.65 m and a main track of 2.18 m
    assert landing_gear.nose.x - landing_gear.left.x == pytest.approx(1.651, abs=1e-3)
    assert landing_gear.right.y - landing_gear.left.y == pytest.approx(2.184, abs=1e-3)
    assert ("nose.stiffness", 26269.0) in landing_gear.rows()
    book = load_aircraft("book-c172")
    assert book.gear.present and book.sources["gear.nose.x"] == "jsbsim"


def c172_document() -> dict:
    return tomllib.loads((PROFILE_DIR / "c172.toml").read_text())


def _entry(value: float, unit: str, source: str = "jsbsim") -> dict:
    return {"value": value, "unit": unit, "source": source}


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda g: g.pop("nose"), "gear.nose: missing"),
        (lambda g: g.pop("max_sink_rate"), "gear.max_sink_rate: missing"),
        (lambda g: g["nose"].update(stiffness=_entry(1800, "lbf/ft")),
         "gear.nose.stiffness: unit 'lbf/ft' is not a stiffness"),
        (lambda g: g["left"].update(stiffness=_entry(-1.0, "N/m")),
         "gear.left.stiffness: must be > 0"),
        (lambda g: g["left"].update(damping=_entry(-1.0, "N*s/m")),
         "gear.left.damping: must be >= 0"),
        (lambda g: g["right"].update(side_friction=_entry(5.0, "-")),
         "gear.right.side_friction: must be in [0, 2.0]"),
        (lambda g: g["nose"].update(steering_max=_entry(120.0, "deg")),
         "gear.nose.steering_max: must be in [0, 90) deg"),
        (lambda g: g["nose"].update(spring=_entry(1.0, "N/m")), "gear.nose.spring: unknown field"),
        (lambda g: g.update(tail_wheel={}), "gear.tail_wheel: unknown field"),
        (lambda g: g["nose"].update(z=_entry(-1.0, "m")), "gear.nose.z: the wheel must be below"),
        (lambda g: g["left"].update(x=_entry(0.5, "m")), "gear.left.x: a main wheel must be"),
        (lambda g: g["nose"].update(x=_entry(-0.5, "m")), "gear.nose.x: the nose wheel must be"),
        (lambda g: g["right"].update(y=_entry(-1.0, "m")), "gear.right.y: the right wheel must be"),
        (lambda g: g.update(heavy_sink_rate=_entry(0.0, "m/s", "far23")),
         "gear.heavy_sink_rate: must be > 0 and <= max_sink_rate"),
        (lambda g: g.update(max_sink_rate=_entry(2.0, "m/s", "far23")),
         "gear.heavy_sink_rate: must be > 0 and <= max_sink_rate"),
        (lambda g: g["structure"]["tail"].update(z=_entry(1.0, "ft")),
         "gear.structure.tail.z: unit 'ft' is not a length"),
        (lambda g: g["structure"]["tail"].update(z=_entry(1.0, "m", "nobody")),
         "gear.structure.tail.z: source 'nobody' is not in [sources]"),
        (lambda g: g["structure"].update({f"p{i}": g["structure"]["tail"] for i in range(10)}),
         "gear.structure: at most 10 points"),
        (lambda g: g.update(nose=3.0), "gear.nose: expected a table"),
    ],
)  # fmt: skip
def test_a_bad_gear_is_refused_naming_the_field(edit, message):
    document = c172_document()
    edit(document["gear"])
    with pytest.raises(AircraftProfileError, match=re.escape(f"c172.toml: {message}")):
        parse_profile("c172.toml", document)


def test_no_gear_or_no_ground_means_no_force(c172):
    rest = at_rest(c172, field())
    x, u = rest.to_array(), np.zeros(N_CONTROLS)
    buried = rest.to_array()
    buried[X_ALT] -= 0.5  # half a metre into the field
    document = c172_document()
    document.pop("gear")
    gearless = parse_profile("c172.toml", document)
    assert not gearless.gear.present
    assert gear.gear_loads(buried, u, gearless.pack(), field().pack()) == (0.0,) * 6
    assert gear.gear_loads(x, u, c172.pack(), Environment().pack()) == (0.0,) * 6
    assert np.all(np.isinf(contact.point_heights(x, c172.pack(), Environment().pack())))
    assert contact.check_contact(buried, buried, c172.pack(), Environment().pack()) is None
    with pytest.raises(RestingStateError, match="ground_alt_m"):
        resting_state(c172, Environment())
    with pytest.raises(RestingStateError, match=r"no \[gear\]"):
        resting_state(gearless, field())


# --- At rest ---------------------------------------------------------------------
def test_at_rest_the_wheels_carry_the_weight_as_jsbsim_c172p_does(c172):
    environment = field(0.0)
    rest = at_rest(c172, environment, heading_deg=75.0)
    a, e = c172.pack(), environment.pack()
    x = rest.to_array()
    roll, pitch, heading = rest.euler_rad
    assert roll == pytest.approx(0.0, abs=1e-9)
    assert math.degrees(heading) == pytest.approx(75.0)
    assert math.degrees(pitch) == pytest.approx(JSBSIM_REST_PITCH_DEG, abs=0.05)
    assert rest.alt_m == pytest.approx(JSBSIM_REST_CG_HEIGHT_M, abs=2e-3)
    h = contact.point_heights(x, a, e)
    assert -h[0] == pytest.approx(JSBSIM_NOSE_COMPRESSION_M, rel=0.02)  # static deflection
    assert -h[1] == pytest.approx(JSBSIM_MAIN_COMPRESSION_M, rel=0.02)
    assert h[1] == pytest.approx(h[2], abs=1e-12)
    assert np.all(h[3:] > 0.1)  # every structure point clear: the propeller tip by 14 cm
    # the weight, shared in the ratio of the horizontal lever arms about the CG
    normals = gear.wheel_normal_forces(x, np.zeros(N_CONTROLS), a, e)
    weight = a[A_MASS] * navigator.gravity_mps2(int(e[E_EARTH]), x[X_LAT], rest.alt_m)
    assert normals.sum() == pytest.approx(weight, rel=1e-9)
    landing_gear = c172.gear

    def arm(w):
        return w.x * math.cos(pitch) + w.z * math.sin(pitch)

    nose_share = -arm(landing_gear.left) / (arm(landing_gear.nose) - arm(landing_gear.left))
    assert normals[0] / weight == pytest.approx(nose_share, rel=1e-6)
    assert nose_share == pytest.approx(0.245, abs=0.005)  # JSBSim: 24.6%


def test_specific_force_at_rest_is_minus_gravity(c172):
    environment = field()
    rest = at_rest(c172, environment)
    x, a, e = rest.to_array(), c172.pack(), environment.pack()
    fx, fy, fz = dynamics.specific_force_mps2(x, np.zeros(N_CONTROLS), a, e)
    g = navigator.gravity_mps2(int(e[E_EARTH]), x[X_LAT], rest.alt_m)
    c = frames.quaternion_to_dcm(*rest.quaternion)
    ned = (c[0] * fx + c[1] * fy + c[2] * fz, c[3] * fx + c[4] * fy + c[5] * fz,
           c[6] * fx + c[7] * fy + c[8] * fz)  # fmt: skip
    np.testing.assert_allclose(ned, (0.0, 0.0, -g), atol=1e-3)
    # in body axes the 1.8 deg nose-up rest pitch tilts it: (g sin theta, 0, -g cos theta)
    _, pitch, _ = rest.euler_rad
    np.testing.assert_allclose(
        (fx, fy, fz), (g * math.sin(pitch), 0.0, -g * math.cos(pitch)), atol=1e-3
    )


def test_parked_for_60_s_stays_put(c172):
    environment = field(engine_failed=True)  # parked: engine off, no brakes
    rest = at_rest(c172, environment, heading_deg=200.0)
    sim = Simulation(c172, environment, rest)
    fastest = 0.0
    for _ in range(60):
        sim.step(Controls(), n=round(1.0 / SITL_DT_S))
        fastest = max(fastest, math.hypot(*sim.state.velocity_ned_mps))
    state = sim.state
    assert sim.time_s == pytest.approx(60.0)
    assert math.hypot(state.north_m, state.east_m) < 0.03
    assert abs(state.alt_m - rest.alt_m) < 1e-4
    assert fastest < 1e-3
    assert math.degrees(state.euler_rad[2]) == pytest.approx(-160.0, abs=1e-3)


def test_braked_at_idle_it_stays_below_a_centimetre_per_second(c172):
    # idle thrust (~200 N at 790 RPM) against full brakes: the smoothed friction creeps
    # at V_S atanh(T / (mu N)), about 1.5 mm/s
    environment = field()
    idling = steady_engine(c172, environment, at_rest(c172, environment), Controls())
    assert idling.prop_speed_radps > 0.0
    sim = Simulation(c172, environment, idling)
    fastest = 0.0
    for _ in range(60):
        sim.step(Controls(brake=1.0), n=round(1.0 / SITL_DT_S))
        fastest = max(fastest, math.hypot(*sim.state.velocity_ned_mps))
    assert fastest < 0.01


# --- Touchdowns and crashes ------------------------------------------------------
def test_a_safe_drop_touches_down_and_settles_at_the_static_deflection(c172):
    # 0.25 m of free fall: 2.2 m/s at touchdown, below the 3.1 m/s limit, so a
    # plain touchdown (a 1 m drop is 4.4 m/s: heavy, next test)
    environment = field(300.0)
    rest = at_rest(c172, environment)
    sim = Simulation(c172, environment, raised(c172, environment, rest, 0.25))
    events = fly(sim, Controls(), 6.0)
    g = navigator.gravity_mps2(1, math.radians(FIELD_LAT_DEG), 300.0)
    free_fall = math.sqrt(2.0 * g * 0.25)
    kinds = [event.kind for _, event in events]
    assert set(kinds) == {"touchdown"}  # no crash, and no wheel ever leaves again
    first_time, first = events[0]
    assert first.point == "nose"  # the nose wheel hangs lowest (longest static deflection)
    assert first.sink_rate_mps == pytest.approx(free_fall, abs=g * SITL_DT_S)
    assert first_time == pytest.approx(free_fall / g, abs=2 * SITL_DT_S)
    assert first.sink_rate_mps < SAFE_SINK_MPS
    assert first.ground_speed_mps < 1e-3
    # then the mains, together (one event per step names the faster of them)
    assert [event.point for _, event in events][1:] in (["left"], ["right"])
    state = sim.state
    assert abs(state.velocity_ned_mps[2]) < 1e-3
    assert state.alt_m == pytest.approx(rest.alt_m, abs=1e-3)  # static deflection again
    assert state.euler_rad[1] == pytest.approx(rest.euler_rad[1], abs=1e-4)


def test_the_settling_after_a_drop_never_bounces_back_up(c172):
    # JSBSim's c172p dampers are strongly overdamped (main gear zeta ~2): after the
    # touchdown the CG sinks into its rest height from above and never rises again
    environment = field(300.0)
    rest = at_rest(c172, environment)
    sim = Simulation(c172, environment, raised(c172, environment, rest, 0.25))
    fly(sim, Controls(), 0.3, until=lambda event: event.kind == "touchdown")
    offsets, settled_at = [], None
    for _ in range(200):
        sim.step(Controls(), n=5)
        offsets.append(sim.state.alt_m - rest.alt_m)
        assert sim.state.velocity_ned_mps[2] > -1e-4  # never moving up: no bounce
        if settled_at is None and abs(offsets[-1]) < 1e-3:
            settled_at = sim.time_s
    rebound = max(offset - min(offsets[: i + 1]) for i, offset in enumerate(offsets))
    assert rebound < 1e-4  # [m]
    assert settled_at < 1.5  # within 1 mm of the static deflection in 1.1 s
    assert abs(offsets[-1]) < 1e-4


def test_a_drop_from_1_m_settles_on_the_gear_as_a_heavy_touchdown(c172):
    # 4.4 m/s at touchdown: beyond the 3.1 m/s reserve-energy rate (reported heavy),
    # within the 4.65 m/s at which the gear breaks
    environment = field(300.0)
    rest = at_rest(c172, environment)
    sim = Simulation(c172, environment, raised(c172, environment, rest, 1.0))
    events = fly(sim, Controls(), 6.0)
    assert sim.crash is None
    causes = [event.cause for _, event in events]
    assert causes[0] == "heavy touchdown"
    assert set(causes) <= {"heavy touchdown", "touchdown"}
    assert SAFE_SINK_MPS < events[0][1].sink_rate_mps < CRASH_SINK_MPS
    state = sim.state
    assert abs(state.velocity_ned_mps[2]) < 1e-3  # settled
    assert state.alt_m == pytest.approx(rest.alt_m, abs=1e-3)  # at the static deflection


@pytest.mark.parametrize("clearance_m", [1.5, 5.0])
def test_a_hard_drop_is_a_crash_with_its_sink_rate(c172, clearance_m):
    # 1.5 m: 5.4 m/s; 5 m: 9.9 m/s at touchdown; both beyond the 4.65 m/s limit
    environment = field(300.0)
    rest = at_rest(c172, environment)
    sim = Simulation(c172, environment, raised(c172, environment, rest, clearance_m))
    events = fly(sim, Controls(), 3.0, until=lambda event: event.crash)
    _, crash = events[-1]
    assert [event.kind for _, event in events] == ["crash"]
    assert crash.cause == "hard landing" and crash.point == "nose"
    g = navigator.gravity_mps2(1, math.radians(FIELD_LAT_DEG), 300.0)
    # the nose wheel's own descent: the pitching moment of the vertical airflow (C_m at
    # alpha 90 deg) pitches the nose down in the fall, 4% faster after 5 m
    assert crash.sink_rate_mps == pytest.approx(math.sqrt(2.0 * g * clearance_m), rel=0.05)
    assert crash.sink_rate_mps > CRASH_SINK_MPS
    assert crash.numbers()["sink_rate_mps"] == crash.sink_rate_mps
    assert "hard landing: nose at" in crash.message


@pytest.mark.parametrize(("bank_deg", "tip"), [(60.0, "right_wingtip"), (-60.0, "left_wingtip")])
def test_a_wingtip_on_the_ground_in_a_60_deg_bank_is_a_crash(c172, bank_deg, tip):
    environment = field()
    rest = at_rest(c172, environment)
    _, pitch, heading = rest.euler_rad
    banked = replace(
        rest, quaternion=frames.euler_to_quaternion(math.radians(bank_deg), pitch, heading)
    )
    a, e = c172.pack(), environment.pack()
    assert contact.check_contact(rest.to_array(), rest.to_array(), a, e, c172.gear) is None
    event = contact.check_contact(rest.to_array(), banked.to_array(), a, e, c172.gear)
    assert event.crash and event.cause == "structure strike" and event.point == tip
    assert event.height_m < 0.0
    assert math.degrees(event.roll_rad) == pytest.approx(bank_deg)
    # the crash is found between steps of a simulation as well: roll it over on the ground
    sim = Simulation(c172, environment, replace(rest, p_radps=math.copysign(3.0, bank_deg)))
    events = fly(sim, Controls(), 2.0, until=lambda event: event.crash)
    assert events[-1][1].point == tip
    assert 15.0 < abs(math.degrees(events[-1][1].roll_rad)) < 60.0


# --- Rolling on the ground -------------------------------------------------------
def rolling(aircraft, environment, speed_mps: float) -> State:
    rest = at_rest(aircraft, environment)
    pitch = rest.euler_rad[1]
    return replace(rest, u_mps=speed_mps * math.cos(pitch), w_mps=speed_mps * math.sin(pitch))


def test_rolling_friction_slows_an_unbraked_aircraft_at_mu_g(c172):
    environment = field(0.0, engine_failed=True)
    sim = Simulation(c172, environment, rolling(c172, environment, 10.0))
    events = fly(sim, Controls(), 5.0)
    assert events == []
    deceleration = (10.0 - ground_speed(sim.state)) / 5.0
    # mu_roll 0.02 of the weight, plus a little aerodynamic drag at 10 m/s
    assert deceleration == pytest.approx(0.02 * 9.8, rel=0.15)


def test_brakes_stop_a_rolling_aircraft_and_hold_it(c172):
    environment = field(0.0)
    sim = Simulation(c172, environment, rolling(c172, environment, 10.0))
    stopped_at = None
    while sim.time_s < 6.0:
        events = fly(sim, Controls(brake=1.0), SITL_DT_S)
        assert not [event for _, event in events if event.crash]  # no propeller strike
        if stopped_at is None and ground_speed(sim.state) < 0.01:
            stopped_at = (sim.time_s, sim.state.north_m)
    time_s, distance_m = stopped_at
    # braked mains (mu 0.8 of their share of the weight) stop it in 2.8 s, 14 m
    assert 1.5 < time_s < 4.0
    assert 10.0**2 / (2 * 0.8 * 9.8) < distance_m < 20.0
    for _ in range(10):
        sim.step(Controls(brake=1.0), n=250)
        assert ground_speed(sim.state) < 0.01
    assert sim.state.north_m - distance_m < 0.05


@pytest.mark.parametrize("rudder", [1.0, -1.0])
def test_the_nose_wheel_steers_with_the_rudder(c172, rudder):
    environment = field(0.0)
    sim = Simulation(c172, environment, rolling(c172, environment, 5.0))
    assert fly(sim, Controls(rudder=rudder), 3.0) == []
    state = sim.state
    landing_gear = c172.gear
    # a kinematic turn about a point abeam the main axle: R = wheelbase / tan(steering)
    radius = (landing_gear.nose.x - landing_gear.left.x) / math.tan(landing_gear.nose.steering_max)
    assert math.copysign(1.0, state.r_radps) == rudder  # + rudder turns right
    assert ground_speed(state) / abs(state.r_radps) == pytest.approx(radius, rel=0.03)
    assert math.degrees(state.euler_rad[2]) * rudder > 60.0  # about 70 deg in 3 s


# --- Takeoff and landing ---------------------------------------------------------
def calibrated_kt(sim: Simulation) -> float:
    temperature, pressure, _ = atmosphere.isa(sim.state.alt_m)
    tas = math.hypot(*sim.state.velocity_ned_mps)  # still air
    impact = atmosphere.impact_pressure_pa(tas, temperature, pressure)
    return atmosphere.calibrated_airspeed_mps(impact) / KT_MPS


def test_full_throttle_takeoff_roll_lifts_off_at_a_plausible_speed(c172):
    # JSBSim c172p: 63 KCAS after 376 m. The propulsion model is being replaced, so the
    # bounds are physical (C172 rotation near 55 KIAS), not this model's exact numbers.
    environment = field(0.0)
    idling = steady_engine(c172, environment, at_rest(c172, environment), Controls())
    sim = Simulation(c172, environment, idling)
    # 0.2 of elevator (5.6 deg up): in the full-throttle slipstream (1.5 x the free
    # stream's dynamic pressure on the tail, as JSBSim's) 0.3 over-rotates into the tail
    controls = Controls(throttle=1.0, elevator=0.2)
    events = fly(sim, controls, 60.0, until=lambda event: event.kind != "touchdown")
    _, liftoff = events[-1]
    assert liftoff.kind == "liftoff"
    speed_kt = calibrated_kt(sim)
    distance_m = math.hypot(sim.state.north_m, sim.state.east_m)
    assert 45.0 < speed_kt < 70.0  # measured 66 KCAS
    assert 150.0 < distance_m < 600.0  # measured 410 m in 24.8 s
    assert 0.0 < math.degrees(liftoff.pitch_rad) < 10.0  # rotated, the tail still clear
    assert abs(sim.state.east_m) < 0.01  # straight down the runway (north)
    # and it climbs away without touching again
    later = fly(sim, controls, 8.0)
    assert later == []
    assert sim.state.alt_m > 10.0


def test_a_glide_lands_touches_down_softly_and_brakes_to_a_stop(c172):
    environment = field(0.0)
    glide = trim(c172, Environment(), alt_m=100.0, airspeed_mps=33.0, gamma_rad=math.radians(-3))
    sim = Simulation(c172, environment, raised(c172, environment, glide.state, 1.0))
    # the first second: the mains, then the nose (held longer at the glide's throttle and
    # elevator, the slipstream on the tail lifts it off again)
    events = fly(sim, glide.controls, 1.0)
    touchdowns = [event for _, event in events]
    assert touchdowns and all(event.kind == "touchdown" for event in touchdowns)
    first = touchdowns[0]
    assert first.point in ("left", "right")  # on the mains first, nose up
    assert first.sink_rate_mps == pytest.approx(33.0 * math.sin(math.radians(3.0)), rel=0.15)
    assert first.ground_speed_mps == pytest.approx(33.0, rel=0.02)
    assert first.message.startswith(f"touchdown: {first.point} at ")
    fly(sim, Controls(brake=1.0), 40.0)
    assert ground_speed(sim.state) < 0.01
