"""Why book-c172 cannot meet every circuit figure: its own coefficients, in numbers.

R. A. Motes' Cessna model lifts with C_L = C_L0 + C_Lalpha alpha, C_L0 = 0.5674 and
C_Lalpha = 0.01 per rad (a real C172: about 5 per rad; our c172 profile 5.33). Lift
then hardly depends on the angle of attack: level flight has ONE true airspeed per
air density, V = sqrt(2 W / (rho S C_L0)), whatever the pitch, and

1. the book's 44 m/s cruise (sea level) cannot be flown 1000 m above Albuquerque
   (2632 m MSL), where level flight is 50.1 m/s: TECS trades height for the speed it
   can never reach (tests/missions/test_autopilot_sensors.py measures 1.55 m/s of sink);
2. a level turn needs load factor 1/cos(bank), which the book can only get from
   speed, V / sqrt(cos bank): 3.2% more at 20 deg, 14% more at 40 deg, so the
   autopilot's bank limit is 20 deg for it (the c172 needs 2 deg more alpha at 40 deg);
3. at 20 deg and 50 m/s it turns on a 700 m radius against an L1 distance of 203 m
   (NAVL1_PERIOD 17 s): the turns overshoot; with a 30 s period (358 m) and a loiter
   radius of 800 m (outside the 700 m turn) the circuit's figures are met.

This script computes those numbers from the profiles, checks the trimmable speeds
with sitl.sim.trim (the measured band), optionally flies both aircraft for 150 s at
their commanded speeds (--fly), optionally flies book-c172 round the KAEG runway
circuit (--runway: it lifts off at its level speed whatever the pitch, and its flare
cannot reduce the sink: lift does not grow with alpha), prints a table and writes a
four-panel plot:

    python benchmarks/book_c172_figures.py OUT.png [--fly] [--runway]

The PNG goes where OUT.png says (never into the repository).
"""

import argparse
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from rich.console import Console
from rich.progress import Progress
from rich.table import Table

from sitl.autopilot.control.guidance import l1_distance_m
from sitl.autopilot.params import params_for
from sitl.constants import STANDARD_GRAVITY_MPS2
from sitl.environment import atmosphere
from sitl.environment.conditions import Environment
from sitl.profile.aircraft import AircraftProfile, load_aircraft
from sitl.sim.trim import TrimError, trim

ALBUQUERQUE_CIRCUIT_MSL_M = 2632.0  # 1000 m above the 1632 m KABQ field (issue 5)
BOOK_CRUISE_MPS = 44.0  # the book's cruise, sea level
CIRCUIT_SPEED_MPS = 50.0  # the speed both fly the circuit at
ALTITUDES_M = np.linspace(0.0, 4000.0, 41)
BANKS_DEG = np.linspace(0.0, 45.0, 46)
TRIM_SPEEDS_MPS = (44.0, 47.0, 49.0, 50.0, 51.0, 53.0, 56.0)
TRIM_ALTITUDES_M = (0.0, ALBUQUERQUE_CIRCUIT_MSL_M)
FLY_S = 150.0
RUNWAY_FLY_S = 700.0


def level_tas_mps(aircraft: AircraftProfile, alt_m: float, lift_coefficient: float) -> float:
    """True airspeed [m/s] of level flight at ``alt_m`` [m] with this lift coefficient."""
    _, _, density = atmosphere.isa(alt_m)
    weight = aircraft.mass.mass * STANDARD_GRAVITY_MPS2
    return math.sqrt(2.0 * weight / (density * aircraft.geometry.wing_area * lift_coefficient))


def lift_coefficient(aircraft: AircraftProfile, alpha_rad: float) -> float:
    """The linear lift coefficient C_L0 + C_Lalpha alpha (no stall, no elevator) [-]."""
    aero = aircraft.aerodynamics
    return aero.lift_0 + aero.lift_alpha * alpha_rad


def trimmable(aircraft: AircraftProfile, alt_m: float, speed_mps: float) -> bool:
    """Whether sitl.sim.trim finds steady level flight at this TAS and altitude."""
    try:
        trim(aircraft, Environment(), alt_m=alt_m, airspeed_mps=speed_mps)
    except TrimError:
        return False
    return True


def fly_level(profile: str, speed_cmd_mps: float, progress: Progress) -> np.ndarray:
    """Fly ``FLY_S`` [s] straight at 1000 m above KABQ commanding ``speed_cmd_mps``.

    Rows: time [s], altitude above home [m], TAS [m/s] (truth, 1 Hz).
    """
    from sitl.autopilot.flight.log import C_ALT, C_T, C_TAS
    from sitl.autopilot.flight.loop import fly_mission
    from sitl.autopilot.mission.executor import Command, MissionItem
    from sitl.geodesy import LocalFrame

    aircraft = load_aircraft(profile)
    home = LocalFrame(35.0844, -106.6504, ALBUQUERQUE_CIRCUIT_MSL_M - 1000.0)
    start_speed = level_tas_mps(aircraft, ALBUQUERQUE_CIRCUIT_MSL_M, aircraft.aerodynamics.lift_0)
    start_speed = CIRCUIT_SPEED_MPS if profile == "c172" else start_speed
    cruise = trim(aircraft, Environment(), alt_m=ALBUQUERQUE_CIRCUIT_MSL_M,
                  airspeed_mps=round(start_speed, 1), lat_deg=home.lat_deg,
                  lon_deg=home.lon_deg)  # fmt: skip
    from sitl.sim.world import WorldConfig

    lat, lon = home.to_geodetic(20_000.0, 0.0)
    mission = [
        MissionItem(Command.DO_CHANGE_SPEED, param1=0.0, param2=speed_cmd_mps),
        MissionItem.waypoint(lat, lon, 1000.0),
    ]
    config = WorldConfig(aircraft=aircraft, environment=Environment(ground_alt_m=home.alt_msl_m),
                         start=cruise.state, seed=1)  # fmt: skip
    task = progress.add_task(f"{profile} at {speed_cmd_mps:.0f} m/s", total=FLY_S)
    result = fly_mission(
        config, mission, duration_s=FLY_S, home=home, initial_controls=cruise.controls,
        progress=lambda t: progress.update(task, completed=t),
    )  # fmt: skip
    progress.update(task, completed=FLY_S)
    log = result.log
    return log[::25][:, [C_T, C_ALT, C_TAS]]


def fly_runway(progress: Progress) -> tuple[list, list]:
    """book-c172 flies missions/kaeg-runway-circuit.plan on truth from rest on the runway.

    Its take-off and landing speeds set to its level-flight CAS (the one it can fly:
    sqrt(2 W / (rho0 S C_L0)) = 44 m/s) and its cruise to the level TAS of the
    circuit's altitude. Returns the autopilot's take-off/landing events and the
    world's ground contacts.
    """
    from dataclasses import replace

    from sitl.autopilot.flight.loop import FlightLoop
    from sitl.autopilot.mission.files import load_mission
    from sitl.geodesy import LocalFrame
    from sitl.model.state import Controls
    from sitl.sim.resting import resting_state
    from sitl.sim.trim import steady_engine
    from sitl.sim.world import WorldConfig

    plan = Path(__file__).resolve().parent.parent / "missions" / "kaeg-runway-circuit.plan"
    mission = load_mission(plan)
    assert mission.home is not None
    home = LocalFrame(*mission.home)
    book = load_aircraft("book-c172")
    environment = Environment(ground_alt_m=home.alt_msl_m)
    rest = resting_state(book, environment, home.lat_deg, home.lon_deg, 40.0)
    rest = steady_engine(book, environment, rest, Controls())
    level_cas = level_tas_mps(book, 0.0, book.aerodynamics.lift_0)
    cruise = level_tas_mps(book, home.alt_msl_m + 300.0, book.aerodynamics.lift_0)
    params = replace(
        params_for("book-c172"),
        takeoff_rotate_cas_mps=level_cas,
        takeoff_min_cas_mps=level_cas,
        land_approach_cas_mps=level_cas,
        cruise_airspeed_mps=cruise,
        gear_height_m=rest.alt_m - home.alt_msl_m,
    )
    config = WorldConfig(aircraft=book, environment=environment, start=rest, seed=1)
    loop = FlightLoop(config, mission.items, params, use_truth=True, home=home)
    task = progress.add_task("book-c172 runway circuit", total=RUNWAY_FLY_S)
    while loop.time_s < RUNWAY_FLY_S and loop.step():
        if loop.steps % 250 == 0:
            progress.update(task, completed=loop.time_s)
        if not loop.autopilot.armed:
            break
    progress.update(task, completed=RUNWAY_FLY_S)
    events = [e for e in loop.autopilot.events if e.kind in ("takeoff", "landing")]
    return events, list(loop.world.events)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="PNG file to write")
    parser.add_argument("--fly", action="store_true", help="also fly 150 s at each speed")
    parser.add_argument(
        "--runway", action="store_true", help="also fly the KAEG runway circuit (700 s)"
    )
    args = parser.parse_args(argv)
    if args.out.suffix.lower() != ".png":
        parser.error(f"{args.out}: the plot is a .png file")
    if not args.out.parent.is_dir():
        parser.error(f"{args.out.parent}: no such directory")
    console = Console()
    book, c172 = load_aircraft("book-c172"), load_aircraft("c172")
    g = STANDARD_GRAVITY_MPS2

    # 1. the lift curves and the level-flight speeds
    alphas = np.radians(np.linspace(-5.0, 15.0, 81))
    book_level = [level_tas_mps(book, h, book.aerodynamics.lift_0) for h in ALTITUDES_M]
    c172_stall_cl = 1.37  # c172 profile: the Beard-McLain blend's C_L max (13 deg)
    c172_min = [level_tas_mps(c172, h, c172_stall_cl) for h in ALTITUDES_M]
    book_circuit = level_tas_mps(book, ALBUQUERQUE_CIRCUIT_MSL_M, book.aerodynamics.lift_0)
    book_sea = level_tas_mps(book, 0.0, book.aerodynamics.lift_0)
    # the whole band alpha -10..+15 deg changes the book's level speed by this fraction
    cl_span = [lift_coefficient(book, math.radians(a)) for a in (-10.0, 15.0)]
    band = math.sqrt(cl_span[1] / cl_span[0])

    # 2. measured: which speeds sitl.sim.trim can fly level
    measured: dict[str, list[tuple[float, float, bool]]] = {"book-c172": [], "c172": []}
    with Progress(console=console, transient=True) as progress:
        task = progress.add_task("trim sweep", total=2 * len(TRIM_SPEEDS_MPS) * 2)
        for name, aircraft in (("book-c172", book), ("c172", c172)):
            for alt in TRIM_ALTITUDES_M:
                for speed in TRIM_SPEEDS_MPS:
                    measured[name].append((alt, speed, trimmable(aircraft, alt, speed)))
                    progress.advance(task)
        flights = {}
        if args.fly:
            for profile, speed in (("book-c172", BOOK_CRUISE_MPS), ("book-c172", 50.0),
                                   ("c172", BOOK_CRUISE_MPS)):  # fmt: skip
                flights[(profile, speed)] = fly_level(profile, speed, progress)
        runway = fly_runway(progress) if args.runway else None

    # 3. turns: the speed a level turn needs, and its radius against L1
    banks = np.radians(BANKS_DEG)
    turn_speed = book_circuit / np.sqrt(np.cos(banks))
    c172_alpha_extra = np.degrees(
        0.60 * (1.0 / np.cos(banks) - 1.0) / c172.aerodynamics.lift_alpha
    )  # from the c172's cruise C_L ~0.60 at 50 m/s, 2632 m
    radius = CIRCUIT_SPEED_MPS**2 / (g * np.tan(np.maximum(banks, math.radians(1.0))))
    params = params_for("book-c172")
    l1_17 = l1_distance_m(CIRCUIT_SPEED_MPS, params.l1_period_s, params.l1_damping)
    l1_30 = l1_distance_m(CIRCUIT_SPEED_MPS, 30.0, params.l1_damping)
    r20 = CIRCUIT_SPEED_MPS**2 / (g * math.tan(math.radians(20.0)))

    table = Table(title="book-c172 against the circuit figures")
    table.add_column("figure")
    table.add_column("value", justify="right")
    rows = [
        ("C_Lalpha book / c172 [1/rad]",
         f"{book.aerodynamics.lift_alpha:.2f} / {c172.aerodynamics.lift_alpha:.2f}"),
        ("book level TAS, sea level [m/s]", f"{book_sea:.1f}"),
        ("book level TAS, 2632 m MSL [m/s]", f"{book_circuit:.1f}"),
        ("book level TAS change, alpha -10..+15 deg", f"{100.0 * (band - 1.0):.2f}%"),
        ("c172 stall TAS, 2632 m MSL [m/s]",
         f"{level_tas_mps(c172, ALBUQUERQUE_CIRCUIT_MSL_M, c172_stall_cl):.1f}"),
        ("book speed for a level turn at 20 / 40 deg [m/s]",
         f"{book_circuit / math.sqrt(math.cos(math.radians(20))):.1f} / "
         f"{book_circuit / math.sqrt(math.cos(math.radians(40))):.1f}"),
        ("c172 extra alpha for a level 40 deg turn [deg]", f"{c172_alpha_extra[40]:.1f}"),
        ("turn radius at 50 m/s, 20 deg bank [m]", f"{r20:.0f}"),
        ("L1 distance at 50 m/s, period 17 s / 30 s [m]", f"{l1_17:.0f} / {l1_30:.0f}"),
    ]  # fmt: skip
    tried = ", ".join(f"{v:.0f}" for v in TRIM_SPEEDS_MPS)
    for name in measured:
        for alt in TRIM_ALTITUDES_M:
            level = [f"{v:.0f}" for a, v, ok in measured[name] if a == alt and ok]
            rows.append((f"{name} trims level at {alt:.0f} m (of {tried}) [m/s]",
                         ", ".join(level) or "none"))  # fmt: skip
    for (profile, speed), log in flights.items():
        late = log[log[:, 0] >= FLY_S - 50.0]
        sink = -np.polyfit(late[:, 0], late[:, 1], 1)[0]
        rows.append((f"flown {profile}, {speed:.0f} m/s commanded: sink, TAS",
                     f"{sink:.2f} m/s, {late[:, 2].mean():.1f} m/s"))  # fmt: skip
    if runway is not None:
        pilot_events, contacts = runway
        for e in contacts:
            rows.append((f"runway circuit {e.time_s:.1f} s", e.message))
        for e in pilot_events:
            if e.kind == "landing" and "sink_mps" in e.numbers:
                rows.append((f"runway circuit {e.time_s:.1f} s {e.message}",
                             f"sink {e.numbers['sink_mps']:.2f} m/s"))  # fmt: skip
    for name, value in rows:
        table.add_row(name, value)
    console.print(table)

    fig, axes = plt.subplots(2, 2, figsize=(12, 9))
    ax = axes[0, 0]
    ax.plot(np.degrees(alphas), [lift_coefficient(book, a) for a in alphas], label="book-c172")
    ax.plot(np.degrees(alphas), [lift_coefficient(c172, a) for a in alphas],
            label="c172 (linear part)")  # fmt: skip
    ax.axhline(c172_stall_cl, color="grey", ls=":", label="c172 C_L max")
    ax.set(xlabel="angle of attack [deg]", ylabel="C_L [-]", title="lift curves")
    ax.legend()
    ax = axes[0, 1]
    ax.plot(book_level, ALTITUDES_M, label="book-c172: the one level speed (C_L0)")
    ax.plot(c172_min, ALTITUDES_M, label="c172: stall (C_L max): any speed above flies")
    for name, marker in (("book-c172", "o"), ("c172", "s")):
        for alt, speed, ok in measured[name]:
            ax.plot(speed, alt + (40.0 if name == "c172" else 0.0), marker,
                    color="g" if ok else "r", mfc="none" if name == "c172" else "g" if ok else "r",
                    ms=6)  # fmt: skip
    ax.axvline(BOOK_CRUISE_MPS, color="grey", ls="--", label="the book's 44 m/s cruise")
    ax.axhline(ALBUQUERQUE_CIRCUIT_MSL_M, color="grey", ls=":", label="circuit altitude")
    ax.set(xlabel="true airspeed [m/s]", ylabel="altitude MSL [m]",
           title="level flight (markers: sitl.sim.trim, green level, red none;\n"
           "filled book-c172, open c172)")  # fmt: skip
    ax.legend(fontsize=8)
    ax = axes[1, 0]
    ax.plot(BANKS_DEG, turn_speed, label="book-c172: TAS a level turn needs (2632 m)")
    ax.axhline(CIRCUIT_SPEED_MPS, color="grey", ls="--", label="50 m/s commanded")
    ax.axvline(math.degrees(params.max_bank_rad), color="k", ls=":", label="book bank limit")
    ax2 = ax.twinx()
    ax2.plot(BANKS_DEG, c172_alpha_extra, color="tab:orange", label="c172: extra alpha [deg]")
    ax2.set_ylabel("c172 extra alpha for the turn [deg]")
    ax.set(xlabel="bank [deg]", ylabel="TAS [m/s]", title="a level turn: speed or alpha")
    ax.legend(loc="upper left", fontsize=8)
    ax2.legend(loc="lower right", fontsize=8)
    ax = axes[1, 1]
    if flights:
        for (profile, speed), log in flights.items():
            ax.plot(log[:, 0], log[:, 1], label=f"{profile}, {speed:.0f} m/s commanded")
        ax.set(xlabel="time [s]", ylabel="altitude above home [m] (1000 commanded)",
               title="flown straight, 1000 m above KABQ")  # fmt: skip
    else:
        ax.semilogy(BANKS_DEG[1:], radius[1:], label="turn radius at 50 m/s")
        ax.axhline(l1_17, color="r", ls="--", label=f"L1 distance, 17 s ({l1_17:.0f} m)")
        ax.axhline(l1_30, color="g", ls="--", label=f"L1 distance, 30 s ({l1_30:.0f} m)")
        ax.axhline(params.loiter_radius_m, color="grey", ls=":", label="book loiter radius")
        ax.set(xlabel="bank [deg]", ylabel="radius [m]", title="turns against L1")
    ax.legend(fontsize=8)
    fig.suptitle("book-c172: lift that hardly depends on alpha (C_Lalpha 0.01 /rad)")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    console.print(f"plot written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
