"""Where a mission flight starts: the home, an air start trimmed on course, the held controls."""

import math
from collections.abc import Sequence
from typing import Any

from sitl.autopilot.mission.executor import MissionItem
from sitl.autopilot.params import AutopilotParams
from sitl.environment.conditions import Environment
from sitl.geodesy import LocalFrame
from sitl.model.state import Controls
from sitl.profile.aircraft import AircraftProfile
from sitl.sim.trim import trim
from sitl.sim.world import WorldConfig

# A start this close [m] above the ground and this slow [m/s] is at rest on the field.
ON_FIELD_HEIGHT_M = 3.0


AT_REST_SPEED_MPS = 1.0


def default_home(config: WorldConfig) -> LocalFrame:
    """The start's latitude and longitude, at the ground's altitude (0 m without ground)."""
    ground = config.environment.ground_alt_m
    return LocalFrame(
        math.degrees(config.start.lat_rad),
        math.degrees(config.start.lon_rad),
        ground if ground is not None else 0.0,
    )


def trimmed_air_start(
    items: Sequence[MissionItem],
    home: LocalFrame,
    aircraft: AircraftProfile,
    params: AutopilotParams,
    seed: int = 0,
    **world: Any,
) -> tuple[WorldConfig, Controls]:
    """(world, trim controls) of an air start at the first item's altitude above home.

    The aircraft trimmed at its cruise airspeed in ISA air over ``home``, heading to
    the first item; the ground flat at the home's elevation; ``world``: more
    WorldConfig fields.
    """
    first = items[0]
    north, east = home.to_ne(first.lat_deg, first.lon_deg)
    cruise = trim(
        aircraft,
        Environment(),
        alt_m=home.alt_msl_m + first.alt_m,
        airspeed_mps=params.cruise_airspeed_mps,
        lat_deg=home.lat_deg,
        lon_deg=home.lon_deg,
        heading_deg=math.degrees(math.atan2(east, north)) % 360.0,
    )
    config = WorldConfig(
        aircraft=aircraft,
        environment=Environment(ground_alt_m=home.alt_msl_m),
        start=cruise.state,
        seed=seed,
        **world,
    )
    return config, cruise.controls


def default_start_controls(config: WorldConfig, params: AutopilotParams) -> Controls:
    """What to hold before the autopilot flies: brakes on at rest on the field, else trim.

    At rest: the start within ON_FIELD_HEIGHT_M of the ground, slower than
    AT_REST_SPEED_MPS.
    """
    ground = config.environment.ground_alt_m
    start = config.start
    speed = math.sqrt(start.u_mps**2 + start.v_mps**2 + start.w_mps**2)
    if (
        ground is not None
        and start.alt_m - ground < ON_FIELD_HEIGHT_M
        and speed < AT_REST_SPEED_MPS
    ):
        return Controls(brake=1.0)
    return Controls(elevator=params.trim_elevator, throttle=params.trim_throttle)
