"""The built-in autopilot flies on its SENSOR-based estimator: the loop closed in-process.

tests/missions/test_autopilot_circuit.py's 20 km pentagon (five 4 km legs, 1000 m above the
Albuquerque field, closed, then RTL and a loiter over home), flown by
sitl.autopilot.flight.loop.fly_mission: every reading of the seeded sensor suite goes to
the Estimator and the Autopilot flies its estimate at 250 Hz. Measured (seed 1):
see the comments at each figure; each flight takes 20-30 s of wall time.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from sitl.autopilot.flight.log import (
    C_ALPHA,
    C_ALT,
    C_ALT_CMD,
    C_ATT_ERR,
    C_CIRCLE,
    C_EAST,
    C_MODE,
    C_NORTH,
    C_POS_ERR,
    C_SEQ,
    C_T,
    C_TAS,
    C_TAS_CMD,
    C_XTRACK_TRUE,
)
from sitl.autopilot.flight.loop import FlightResult, fly_mission
from sitl.autopilot.flight.summary import summarize
from sitl.autopilot.mission.executor import Command, MissionItem
from sitl.autopilot.modes import Mode
from sitl.autopilot.params import params_for
from sitl.constants import STANDARD_GRAVITY_MPS2
from sitl.environment import atmosphere
from sitl.environment.conditions import Environment
from sitl.environment.wind import SteadyWind
from sitl.geodesy import LocalFrame
from sitl.profile.aircraft import load_aircraft
from sitl.sim.trim import TrimError, trim
from sitl.sim.world import WorldConfig

FIELD_ELEVATION_M = 1632.0  # Albuquerque Sunport (KABQ), 5355 ft
HOME = LocalFrame(35.0844, -106.6504, FIELD_ELEVATION_M)
ALT_REL_M = 1000.0
LEG_M = 4000.0
CIRCUMRADIUS_M = LEG_M / (2.0 * math.sin(math.pi / 5.0))
FLIGHT_S = 750.0
SEED = 1
SIDES = (1, 2, 3, 4, 5)  # the pentagon's sides (item 0 is the leg from the start)


def circuit(speed_mps: float | None = None) -> list[MissionItem]:
    """The closed pentagon and an RTL; a DO_CHANGE_SPEED first when ``speed_mps``."""
    corners = [
        HOME.to_geodetic(
            CIRCUMRADIUS_M * math.cos(2.0 * math.pi * k / 5.0),
            CIRCUMRADIUS_M * math.sin(2.0 * math.pi * k / 5.0),
        )
        for k in range(5)
    ]
    items = [MissionItem.waypoint(lat, lon, ALT_REL_M) for lat, lon in [*corners, corners[0]]]
    items.append(MissionItem(Command.NAV_RETURN_TO_LAUNCH))
    if speed_mps is not None:  # DO_CHANGE_SPEED: param1 0 airspeed, param2 speed
        items.insert(0, MissionItem(Command.DO_CHANGE_SPEED, param1=0.0, param2=speed_mps))
    return items


def fly(profile="c172", airspeed_mps=50.0, speed_cmd=None, use_truth=False, **world):
    """Trimmed 1000 m above the field at ``airspeed_mps``, heading north; the circuit."""
    aircraft = load_aircraft(profile)
    cruise = trim(
        aircraft,
        Environment(),
        alt_m=FIELD_ELEVATION_M + ALT_REL_M,
        airspeed_mps=airspeed_mps,
        lat_deg=HOME.lat_deg,
        lon_deg=HOME.lon_deg,
    )
    config = WorldConfig(
        aircraft=aircraft,
        environment=Environment(ground_alt_m=FIELD_ELEVATION_M),
        start=cruise.state,
        seed=SEED,
        **world,
    )
    return fly_mission(
        config,
        circuit(speed_cmd),
        use_truth=use_truth,
        duration_s=FLIGHT_S,
        home=HOME,
        initial_controls=cruise.controls,
    )


def circuit_end_s(result: FlightResult) -> float:
    """When the mission's RTL began (the circuit's end) [s]."""
    return next(e.time_s for e in result.events if e.kind == "mode" and "-> RTL" in e.message)


def rms(x) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def assert_circuit_flown(result: FlightResult, first_waypoint: int = 0) -> None:
    """Six waypoints reached in order within the acceptance radius; no misses, no crash."""
    s = result.summary
    seqs = list(range(first_waypoint, first_waypoint + 6))
    assert list(s.reached[:6]) == seqs
    radius = result.autopilot.params.acceptance_radius_m
    assert all(d <= radius for d in s.reached_distance_m[:6])
    assert not s.missed and not s.crashed and result.error is None


def assert_rtl_and_loiter_over_home(result: FlightResult, tolerance_m: float) -> None:
    """RTL after the circuit, then on the loiter circle about home for > 100 s."""
    log = result.log
    rtl = log[log[:, C_MODE] == Mode.RTL]
    on_circle = rtl[rtl[:, C_CIRCLE] == 1.0]
    assert len(on_circle) > 0
    settled = on_circle[on_circle[:, C_T] > on_circle[0, C_T] + 30.0]
    assert settled[-1, C_T] - settled[0, C_T] > 100.0
    radius = result.autopilot.params.loiter_radius_m
    ranges = np.hypot(settled[:, C_NORTH], settled[:, C_EAST])  # truth, from home
    assert np.abs(ranges - radius).max() < tolerance_m


@pytest.fixture(scope="module")
def on_sensors():
    return fly()


@pytest.fixture(scope="module")
def on_truth():
    return fly(use_truth=True)


def test_c172_flies_the_circuit_on_its_sensors(on_sensors):
    r = on_sensors
    s = r.summary
    print(f"\nc172 on sensors: wall {r.wall_s:.1f} s for {r.steps} steps")
    assert_circuit_flown(r)
    sides = [leg for leg in s.legs if leg.seq in SIDES]
    assert [leg.seq for leg in sides] == list(SIDES)  # every side captured
    for leg in sides:
        print(f"  side {leg.seq}: cross-track RMS {leg.rms_m:.2f} max {leg.max_m:.2f} m")
        assert leg.rms_m < 15.0  # measured 0.7-2.6 m (truth cross-track)
        assert leg.tracked_s > 40.0  # measured 58-65 s of the ~80 s leg
    # altitude and airspeed against the command, turns included (truth)
    assert s.alt_error_max_m < 15.0  # measured 5.2 m (RMS 1.3)
    assert s.airspeed_error_max_mps < 3.0  # measured 0.8 m/s (RMS 0.18)
    assert s.alpha_max_rad < load_aircraft("c172").stall.alpha  # measured 7.7 deg
    assert_rtl_and_loiter_over_home(r, tolerance_m=30.0)
    # the estimate against the truth during the circuit (start to RTL)
    circuit_rows = r.rows(1.0, circuit_end_s(r))
    attitude_deg = np.degrees(circuit_rows[:, C_ATT_ERR])
    print(f"  estimate: attitude RMS {rms(attitude_deg):.2f} max {attitude_deg.max():.2f} deg")
    print(f"  position RMS {rms(circuit_rows[:, C_POS_ERR]):.2f} m")
    assert rms(attitude_deg) < 2.0  # measured 1.49 deg (max 3.9)
    assert rms(circuit_rows[:, C_POS_ERR]) < 5.0  # measured 1.39 m


def test_c172_circuit_in_a_10_mps_crosswind_and_moderate_turbulence():
    r = fly(steady_wind=SteadyWind(10.0, 90.0), turbulence="moderate")
    s = r.summary
    print(f"\nc172 wind+turbulence: wall {r.wall_s:.1f} s")
    assert_circuit_flown(r)
    sides = [leg for leg in s.legs if leg.seq in SIDES]
    assert [leg.seq for leg in sides] == list(SIDES)
    rms_all = math.sqrt(
        sum(leg.rms_m**2 * leg.tracked_s for leg in sides) / sum(leg.tracked_s for leg in sides)
    )
    for leg in sides:
        print(f"  side {leg.seq}: cross-track RMS {leg.rms_m:.2f} max {leg.max_m:.2f} m")
    print(f"  sides together: RMS {rms_all:.2f} m")
    assert rms_all < 30.0  # measured 1.6 m (sides 0.8-2.2 m RMS, max 5.5 m)
    assert s.alpha_max_rad < load_aircraft("c172").stall.alpha  # measured 12.7 deg
    # not asserted, measured during the circuit: altitude within 59 m (RMS 22 m) and
    # airspeed within 7.7 m/s (RMS 2.7) of the command in the gusts; estimate
    # attitude 2.4 deg RMS, position 1.4 m RMS
    rows = r.rows(2.0, circuit_end_s(r))
    print(f"  altitude error max {np.abs(rows[:, C_ALT] - rows[:, C_ALT_CMD]).max():.1f} m")
    print(f"  airspeed error max {np.abs(rows[:, C_TAS] - rows[:, C_TAS_CMD]).max():.1f} m/s")
    print(f"  estimate attitude RMS {np.degrees(rms(rows[:, C_ATT_ERR])):.2f} deg")


def test_truth_and_sensors_fly_the_same_circuit(on_sensors, on_truth):
    a, b = on_sensors.summary, on_truth.summary
    print(f"\nc172 on truth: wall {on_truth.wall_s:.1f} s")
    assert a.reached == b.reached
    times_s = [e.time_s for e in on_sensors.events if e.kind == "reached"]
    times_t = [e.time_s for e in on_truth.events if e.kind == "reached"]
    print("  reach time differences [s]:", np.round(np.subtract(times_s, times_t), 2))
    assert np.abs(np.subtract(times_s, times_t)).max() < 2.0  # measured 0.54 s
    for leg_s, leg_t in zip(a.legs, b.legs, strict=True):
        assert leg_s.seq == leg_t.seq
        print(f"  leg {leg_s.seq}: RMS {leg_s.rms_m:.2f} (sensors) vs {leg_t.rms_m:.2f} m")
        assert abs(leg_s.rms_m - leg_t.rms_m) < 5.0
    # the two tracks point by point at the same times, through the circuit
    end = min(circuit_end_s(on_sensors), circuit_end_s(on_truth))
    s_rows, t_rows = on_sensors.rows(0.0, end), on_truth.rows(0.0, end)
    apart = np.hypot(s_rows[:, C_NORTH] - t_rows[:, C_NORTH], s_rows[:, C_EAST] - t_rows[:, C_EAST])
    print(f"  tracks apart: RMS {rms(apart):.1f} max {apart.max():.1f} m")
    assert apart.max() < 60.0  # measured 34 m (RMS 18): mostly the 0.5 s along the track


def test_the_same_seed_flies_the_same_flight_bit_for_bit():
    first, again = (
        fly_mission(
            WorldConfig(
                aircraft=load_aircraft("c172"),
                environment=Environment(ground_alt_m=FIELD_ELEVATION_M),
                start=trim(
                    load_aircraft("c172"),
                    Environment(),
                    alt_m=2632.0,
                    airspeed_mps=50.0,
                    lat_deg=HOME.lat_deg,
                    lon_deg=HOME.lon_deg,
                ).state,
                turbulence="light",
                seed=seed,
            ),
            circuit(),
            duration_s=20.0,
            home=HOME,
        )
        for seed in (7, 7)
    )
    assert np.array_equal(first.log, again.log, equal_nan=True)
    assert first.summary == again.summary
    other = fly_mission(replace(first.world.config, seed=8), circuit(), duration_s=20.0, home=HOME)
    assert not np.array_equal(first.log, other.log, equal_nan=True)


def test_summarize_reproduces_the_flight_summary(on_sensors):
    again = summarize(on_sensors.log, on_sensors.events)
    assert again == on_sensors.summary


def level_flight_tas_mps(profile: str, alt_msl_m: float) -> float:
    """The one true airspeed of level flight with lift C_L0 alone [m/s]."""
    aircraft = load_aircraft(profile)
    _, _, density = atmosphere.isa(alt_msl_m)
    weight = aircraft.mass.mass * STANDARD_GRAVITY_MPS2
    return math.sqrt(
        2.0 * weight / (density * aircraft.geometry.wing_area * aircraft.aerodynamics.lift_0)
    )


def side_figures(result: FlightResult, first_side_seq: int):
    """Per side: (overshoot = max |cross-track| [m], RMS over its last 30 s [m])."""
    out = {}
    log = result.log
    for seq in range(first_side_seq, first_side_seq + 5):
        rows = log[(log[:, C_SEQ] == seq) & (log[:, C_MODE] == Mode.AUTO)]
        tail = rows[rows[:, C_T] > rows[-1, C_T] - 30.0]
        out[seq] = (np.abs(rows[:, C_XTRACK_TRUE]).max(), rms(tail[:, C_XTRACK_TRUE]))
    return out


def test_book_c172_cannot_hold_its_44_mps_cruise_1000_m_above_a_high_field():
    """book-c172's lift C_L0 + 0.01 alpha hardly depends on alpha: level flight has one
    true airspeed per density, sqrt(2 W / (rho S C_L0)), 44 m/s at sea level and 50
    m/s at 2632 m MSL. Commanded its 44 m/s cruise at 2632 m, TECS trades height for
    the speed it can never reach: it sinks and stays near 48 m/s."""
    assert level_flight_tas_mps("book-c172", 0.0) == pytest.approx(44.0, abs=0.3)
    level = level_flight_tas_mps("book-c172", FIELD_ELEVATION_M + ALT_REL_M)
    assert level == pytest.approx(50.0, abs=0.3)  # 50.1
    aircraft = load_aircraft("book-c172")
    cruise = trim(aircraft, Environment(), alt_m=FIELD_ELEVATION_M + ALT_REL_M,
                  airspeed_mps=50.0, lat_deg=HOME.lat_deg, lon_deg=HOME.lon_deg)  # fmt: skip
    config = WorldConfig(aircraft=aircraft, environment=Environment(ground_alt_m=FIELD_ELEVATION_M),
                         start=cruise.state, seed=SEED)  # fmt: skip
    r = fly_mission(config, circuit(), duration_s=150.0, home=HOME,
                    initial_controls=cruise.controls)  # fmt: skip
    late = r.rows(100.0, 150.0)
    sink_mps = -np.polyfit(late[:, C_T], late[:, C_ALT], 1)[0]
    print(f"\nbook-c172 at 44 m/s: wall {r.wall_s:.1f} s; level TAS {level:.1f} m/s")
    print(f"  after 150 s: {late[-1, C_ALT]:.0f} m above home, sinking {sink_mps:.2f} m/s,")
    print(f"  TAS {late[:, C_TAS].mean():.1f} m/s, alpha {np.degrees(late[:, C_ALPHA].mean()):.1f}")
    assert late[-1, C_ALT] < ALT_REL_M - 200.0  # measured 703 m: 300 m lost in 150 s
    assert sink_mps > 1.0  # measured 1.55 m/s (a 750 s flight ends 1 m above the field)
    assert np.all(late[:, C_TAS] > 46.0)  # mean 49.3 m/s over 100-150 s: never the commanded 44
    # the speed error is not the autopilot's: the model cannot fly level at 44 m/s here
    with pytest.raises(TrimError, match="no steady flight"):
        trim(aircraft, Environment(), alt_m=FIELD_ELEVATION_M + ALT_REL_M, airspeed_mps=44.0)


@pytest.fixture(scope="module")
def book_at_level_speed():
    return fly("book-c172", speed_cmd=50.0)


def test_book_c172_flies_the_circuit_at_its_level_flight_speed(book_at_level_speed):
    """The mission sets the level-flight speed (DO_CHANGE_SPEED 50); the 20 deg bank
    limit of params_for("book-c172") holds the height in the turns."""
    params = params_for("book-c172")
    assert params.max_bank_rad == pytest.approx(math.radians(20.0))
    r = book_at_level_speed
    s = r.summary
    print(f"\nbook-c172 at 50 m/s: wall {r.wall_s:.1f} s")
    assert_circuit_flown(r, first_waypoint=1)  # item 0 is the DO_CHANGE_SPEED
    print(
        f"  altitude error max {s.alt_error_max_m:.1f} m, airspeed {s.airspeed_error_max_mps:.2f}"
    )
    assert s.alt_error_max_m < 15.0  # measured 12.6 m (RMS 4.3), turns included
    assert s.airspeed_error_max_mps < 3.0  # measured 2.1 m/s (RMS 0.8)
    # RTL: its 600 m loiter radius (WP_LOITER_RAD, set for 44 m/s) is inside the 700 m
    # turn of 50 m/s at 20 deg bank: the range from home swings 280-1470 m (measured)
    rtl = r.log[r.log[:, C_MODE] == Mode.RTL]
    late = rtl[rtl[:, C_T] > rtl[0, C_T] + 80.0]  # ~3.4 km home at 50 m/s first
    ranges = np.hypot(late[:, C_NORTH], late[:, C_EAST])
    print(f"  RTL range from home {ranges.min():.0f}..{ranges.max():.0f} m")
    assert len(late) > 0 and ranges.max() < 1600.0
    assert np.abs(late[:, C_ALT] - late[:, C_ALT_CMD]).max() < 15.0
    attitude = r.rows(1.0, circuit_end_s(r))[:, C_ATT_ERR]
    print(f"  estimate attitude RMS {np.degrees(rms(attitude)):.2f} deg")


def test_book_c172_tracks_the_legs_late_at_the_default_l1_period(book_at_level_speed):
    """At 20 deg bank and 50 m/s the book turns on a 700 m radius, V^2 / (g tan 20),
    against an L1 distance of 203 m (NAVL1_PERIOD 17 s): each 72 deg turn overshoots
    the next side by ~500 m (the first, 126 deg, by 1165 m) and the L1 intercept
    oscillates; the 5 m / 3 deg capture comes within the last seconds of a side or
    not at all. Measured figure it meets: RMS cross-track over the last 30 s of each
    side under 100 m (32-78 m)."""
    figures = side_figures(book_at_level_speed, first_side_seq=2)
    for seq, (overshoot, tail) in figures.items():
        print(f"  side {seq - 1}: overshoot {overshoot:.0f} m, last 30 s RMS {tail:.1f} m")
        assert overshoot < 1300.0
        assert tail < 100.0
    turn_radius = 50.0**2 / (STANDARD_GRAVITY_MPS2 * math.tan(math.radians(20.0)))
    assert turn_radius == pytest.approx(700.0, abs=5.0)


def test_book_c172_meets_the_figures_with_a_30_s_l1_period_and_an_800_m_loiter():
    """The same circuit with NAVL1_PERIOD 30 s (L1 distance 359 m) and WP_LOITER_RAD
    800 m (outside the 700 m turn): every side is captured and held within 15 m RMS
    after capture (measured 1.7-3.3 m), and the RTL loiter settles on its circle."""
    params = replace(params_for("book-c172"), l1_period_s=30.0, loiter_radius_m=800.0)
    aircraft = load_aircraft("book-c172")
    cruise = trim(aircraft, Environment(), alt_m=FIELD_ELEVATION_M + ALT_REL_M,
                  airspeed_mps=50.0, lat_deg=HOME.lat_deg, lon_deg=HOME.lon_deg)  # fmt: skip
    config = WorldConfig(aircraft=aircraft, environment=Environment(ground_alt_m=FIELD_ELEVATION_M),
                         start=cruise.state, seed=SEED)  # fmt: skip
    r = fly_mission(config, circuit(50.0), params=params, duration_s=FLIGHT_S, home=HOME,
                    initial_controls=cruise.controls)  # fmt: skip
    s = r.summary
    print(f"\nbook-c172, L1 30 s: wall {r.wall_s:.1f} s")
    assert_circuit_flown(r, first_waypoint=1)
    sides = [leg for leg in s.legs if leg.seq - 1 in SIDES]
    assert [leg.seq - 1 for leg in sides] == list(SIDES)
    for leg in sides:
        print(f"  side {leg.seq - 1}: captured {leg.tracked_s:.0f} s before the waypoint, "
              f"RMS {leg.rms_m:.2f} max {leg.max_m:.2f} m")  # fmt: skip
        assert leg.rms_m < 15.0
        assert leg.tracked_s > 10.0  # measured 12-21 s of the 80 s side
    assert s.alt_error_max_m < 15.0  # measured 11.7 m
    assert s.airspeed_error_max_mps < 3.0  # measured 1.9 m/s
    last_minute = r.rows(FLIGHT_S - 60.0)
    assert (last_minute[:, C_MODE] == Mode.RTL).all()
    ranges = np.hypot(last_minute[:, C_NORTH], last_minute[:, C_EAST])
    print(f"  RTL loiter, last 60 s: range {ranges.min():.0f}..{ranges.max():.0f} m")
    assert np.abs(ranges - 800.0).max() < 30.0  # measured 795-804 m
