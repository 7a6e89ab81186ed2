"""Build the shipped mission files (missions/*.plan, *.waypoints) from their geometry.

    python missions/build_missions.py [OUT_DIR]     (default: this directory)

The files are data, committed; this script says where every number comes from, and
tests/sitl/autopilot/mission/test_files.py checks that it reproduces them byte for byte. Positions
are placed in a local north/east frame around each home (``LocalFrame``: flat earth,
WGS-84 radii) and rounded to 1e-7 deg (about 1 cm). Altitudes are above the home [m];
the simulator's ground is a flat field at the home's elevation.
"""

import math
import sys
from pathlib import Path

from sitl.autopilot.mission.executor import Command, MissionItem
from sitl.autopilot.mission.mission_file import MissionFile
from sitl.autopilot.mission.plan import write_plan
from sitl.autopilot.mission.wpl import write_waypoints
from sitl.geodesy import LocalFrame

DEG_DIGITS = 7  # 1e-7 deg: about 1.1 cm of latitude

# --- book-scenario: the book's autonomous-control scenario (issue 5's acceptance circuit)
# Air start 1000 m above Albuquerque (the Sunport's field elevation, KABQ 5355 ft = 1632 m,
# at the city centre 35.0844 N, 106.6504 W), the home of tests/missions/test_autopilot_circuit.py.
BOOK_HOME = (35.0844, -106.6504, 1632.0)
BOOK_ALT_M = 1000.0
BOOK_LEG_M = 4000.0  # a regular pentagon of 4 km sides: 20 km round
BOOK_CORNERS = 5
BOOK_CRUISE_MPS = 50.0  # the c172's trimmed airspeed in the circuit test

# --- kaeg-runway-circuit: Double Eagle II (KAEG), runway 04/22
# FAA 5010 data (via Wikipedia): field elevation 5837 ft = 1779 m, runway 04/22 2255 m
# (7398 ft). The airport reference point 35.1452 N, 106.7953 W and the runway heading
# 40 deg (true, as the project's `--runway --heading 40` uses) are the project's; the
# threshold coordinates were not found, so the runway is placed with its midpoint at the
# reference point: threshold 04 is 1127.5 m from it on 220 deg (an approximation).
KAEG_ARP = (35.1452, -106.7953)
KAEG_ELEVATION_M = 1779.0
KAEG_RUNWAY_HEADING_DEG = 40.0
KAEG_RUNWAY_LENGTH_M = 2255.0
# FAA aiming-point markings start 1000 ft (305 m) past the threshold: aim for 300 m.
KAEG_TOUCHDOWN_M = 300.0
KAEG_TAKEOFF_PITCH_DEG = 10.0
KAEG_TAKEOFF_ALT_M = 150.0
KAEG_PATTERN_ALT_M = 300.0
KAEG_PATTERN_OFFSET_M = 2000.0  # downwind 2 km left of the runway (left traffic)
KAEG_UPWIND_M = 4000.0  # crosswind turn 4 km past the threshold
KAEG_FINAL_M = 4000.0  # final approach fix 4 km before the threshold
KAEG_GLIDE_SLOPE_DEG = 3.0
KAEG_CRUISE_MPS = 45.0

# --- survey: a lawnmower over the open mesa west of Double Eagle II
# Six 3 km north-south lines 500 m apart, 400 m above the ground, the first 2 km west
# of the field, flown alternately north and south at 40 m/s (a C172's 30 deg-bank turn
# radius at 40 m/s is v^2/(g tan 30) = 283 m, so the 500 m turn between lines is
# nearly a plain 180).
SURVEY_HOME = (KAEG_ARP[0], KAEG_ARP[1], KAEG_ELEVATION_M)
SURVEY_LINES = 6
SURVEY_LINE_M = 3000.0
SURVEY_SPACING_M = 500.0
SURVEY_FIRST_LINE_EAST_M = -2000.0
SURVEY_ALT_M = 400.0
SURVEY_SPEED_MPS = 40.0


def _geodetic(frame: LocalFrame, north_m: float, east_m: float) -> tuple[float, float]:
    lat, lon = frame.to_geodetic(north_m, east_m)
    return round(lat, DEG_DIGITS), round(lon, DEG_DIGITS)


def _wp(frame: LocalFrame, north_m: float, east_m: float, alt_m: float) -> MissionItem:
    return MissionItem.waypoint(*_geodetic(frame, north_m, east_m), alt_m)


def book_scenario() -> MissionFile:
    """The closed pentagon at 1000 m above Albuquerque, then RTL (loiter over home)."""
    home = LocalFrame(*BOOK_HOME)
    radius = BOOK_LEG_M / (2.0 * math.sin(math.pi / BOOK_CORNERS))
    corners = [
        _wp(
            home,
            radius * math.cos(2.0 * math.pi * k / BOOK_CORNERS),
            radius * math.sin(2.0 * math.pi * k / BOOK_CORNERS),
            BOOK_ALT_M,
        )
        for k in range(BOOK_CORNERS)
    ]
    items = (*corners, corners[0], MissionItem(Command.NAV_RETURN_TO_LAUNCH))
    return MissionFile(items, BOOK_HOME, BOOK_CRUISE_MPS)


def kaeg_threshold() -> tuple[float, float]:
    """Runway 04's threshold (lat, lon [deg]): half the runway before the ARP."""
    arp = LocalFrame(KAEG_ARP[0], KAEG_ARP[1], KAEG_ELEVATION_M)
    heading = math.radians(KAEG_RUNWAY_HEADING_DEG)
    back = -KAEG_RUNWAY_LENGTH_M / 2.0
    return _geodetic(arp, back * math.cos(heading), back * math.sin(heading))


def kaeg_runway_circuit() -> MissionFile:
    """Take-off from runway 04, a left-hand circuit at 300 m, final from 4 km, land."""
    lat, lon = kaeg_threshold()
    home = LocalFrame(lat, lon, KAEG_ELEVATION_M)
    heading = math.radians(KAEG_RUNWAY_HEADING_DEG)
    along = (math.cos(heading), math.sin(heading))  # north, east of a metre along 04
    left = (along[1], -along[0])  # a metre to the left of the runway direction

    def at(s_m: float, d_m: float) -> tuple[float, float]:
        """North, east of s along the runway from the threshold and d to its left."""
        return s_m * along[0] + d_m * left[0], s_m * along[1] + d_m * left[1]

    final_alt = round(
        (KAEG_FINAL_M + KAEG_TOUCHDOWN_M) * math.tan(math.radians(KAEG_GLIDE_SLOPE_DEG)), 1
    )
    # the take-off item's position, the runway's far end, gives its course (PX4 reads it so)
    takeoff = MissionItem(
        Command.NAV_TAKEOFF,
        *_geodetic(home, *at(KAEG_RUNWAY_LENGTH_M, 0.0)),
        KAEG_TAKEOFF_ALT_M,
        param1=KAEG_TAKEOFF_PITCH_DEG,
    )
    pattern = KAEG_PATTERN_ALT_M
    items = (
        takeoff,
        _wp(home, *at(KAEG_UPWIND_M, 0.0), pattern),  # upwind
        _wp(home, *at(KAEG_UPWIND_M, KAEG_PATTERN_OFFSET_M), pattern),  # crosswind
        _wp(home, *at(0.0, KAEG_PATTERN_OFFSET_M), pattern),  # downwind, abeam the threshold
        _wp(home, *at(-KAEG_FINAL_M, KAEG_PATTERN_OFFSET_M), pattern),  # base turn
        _wp(home, *at(-KAEG_FINAL_M, 0.0), final_alt),  # final approach fix
        MissionItem(Command.NAV_LAND, *_geodetic(home, *at(KAEG_TOUCHDOWN_M, 0.0)), 0.0),
    )
    return MissionFile(items, (lat, lon, KAEG_ELEVATION_M), KAEG_CRUISE_MPS)


def survey() -> MissionFile:
    """DO_CHANGE_SPEED, six survey lines as plain waypoints (no QGC ComplexItem), RTL."""
    home = LocalFrame(*SURVEY_HOME)
    items = [MissionItem(Command.DO_CHANGE_SPEED, param1=0.0, param2=SURVEY_SPEED_MPS, param3=-1)]
    for line in range(SURVEY_LINES):
        east = SURVEY_FIRST_LINE_EAST_M - line * SURVEY_SPACING_M
        ends = (-SURVEY_LINE_M / 2.0, SURVEY_LINE_M / 2.0)
        for north in ends if line % 2 == 0 else ends[::-1]:
            items.append(_wp(home, north, east, SURVEY_ALT_M))
    items.append(MissionItem(Command.NAV_RETURN_TO_LAUNCH))
    return MissionFile(tuple(items), SURVEY_HOME, SURVEY_SPEED_MPS)


# file stem -> (builder, also a .waypoints twin)
MISSIONS = {
    "book-scenario": (book_scenario, True),
    "kaeg-runway-circuit": (kaeg_runway_circuit, True),
    "survey": (survey, False),
}


def build(out_dir: Path) -> list[Path]:
    """Write every mission into ``out_dir``; the paths written."""
    written = []
    for stem, (builder, twin) in MISSIONS.items():
        mission = builder()
        write_plan(out_dir / f"{stem}.plan", mission)
        written.append(out_dir / f"{stem}.plan")
        if twin:
            write_waypoints(out_dir / f"{stem}.waypoints", mission)
            written.append(out_dir / f"{stem}.waypoints")
    return written


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parent
    for path in build(target):
        print(path)
