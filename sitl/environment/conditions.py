"""The world around the aircraft: atmosphere model, Earth model and wind."""

from dataclasses import dataclass

import numpy as np

from sitl.environment.atmosphere import ATMOSPHERE_MODELS
from sitl.model.layout import (
    E_ATMOSPHERE,
    E_EARTH,
    E_ENGINE_FAILED,
    E_GROUND_ALT,
    E_WIND_D,
    E_WIND_E,
    E_WIND_N,
    N_ENVIRONMENT,
    NO_GROUND_ALT_M,
)
from sitl.model.navigator import EARTH_MODELS


@dataclass(frozen=True)
class Environment:
    """Atmosphere ("isa" | "sea-level"), Earth ("wgs84" | "book"), wind and ground.

    The wind is the velocity of the air over the ground in NED [m/s] (the direction
    it blows TO; a wind "from the west" has a positive east component). The ground
    is a flat field at ``ground_alt_m`` [m MSL]; None means no ground (air start).
    ``engine_failed`` is the failure injection's switch: no engine power.
    """

    atmosphere: str = "isa"
    earth: str = "wgs84"
    wind_ned_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ground_alt_m: float | None = None
    engine_failed: bool = False

    def __post_init__(self) -> None:
        """Refuse unknown model names."""
        if self.atmosphere not in ATMOSPHERE_MODELS:
            raise ValueError(
                f"unknown atmosphere {self.atmosphere!r} (known: {', '.join(ATMOSPHERE_MODELS)})"
            )
        if self.earth not in EARTH_MODELS:
            raise ValueError(f"unknown Earth model {self.earth!r} (known: book, wgs84)")

    @classmethod
    def book(cls) -> "Environment":
        """The book's world: constant sea-level air over a sphere of 6360 km, g = 9.81."""
        return cls(atmosphere="sea-level", earth="book")

    def pack(self) -> np.ndarray:
        """The environment vector (sitl.model.layout E_*)."""
        e = np.zeros(N_ENVIRONMENT)
        e[E_ATMOSPHERE] = ATMOSPHERE_MODELS[self.atmosphere]
        e[E_EARTH] = EARTH_MODELS[self.earth]
        e[E_WIND_N], e[E_WIND_E], e[E_WIND_D] = self.wind_ned_mps
        e[E_GROUND_ALT] = NO_GROUND_ALT_M if self.ground_alt_m is None else self.ground_alt_m
        e[E_ENGINE_FAILED] = float(self.engine_failed)
        return e
