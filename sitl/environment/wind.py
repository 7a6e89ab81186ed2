"""The wind: a steady wind, Dryden turbulence and discrete 1 - cosine gusts, composed.

Every wind here is the velocity of the air over the ground in NED [m/s], the direction
the air moves TO, as ``sitl.environment.conditions.Environment.wind_ned_mps``. Winds given by a
speed and a direction use the meteorological convention: the bearing it blows FROM
[deg, clockwise from true north], so "10@270" (10 m/s from the west) is (0, +10, 0).
Vertical components are given positive up (an updraft) and enter NED as -up.
"""

import bisect
import math
from dataclasses import dataclass

from sitl.constants import DEG
from sitl.environment.turbulence import TURBULENCE_INTENSITIES, DrydenTurbulence, gust_to_ned

FULL_CIRCLE_DEG = 360.0
WIND_TEXT_SEPARATOR = "@"  # "SPEED@FROM_DEG"

# The ranges of a steady wind, one per quantity, applied on every path that sets one
# (``sitl fly --wind``, ``--fail wind=...@T``, the MQTT "wind" command, the SIM_WIND_SPD
# and SIM_WIND_DIR parameters, a recording's settings) by ``check_wind``:
# - speed 0..60 m/s (117 kt; hurricane force, Beaufort 12, starts at 32.7 m/s): the
#   range of the MAVLink parameter SIM_WIND_SPD (sitl/autopilot/param_table.py);
# - the bearing it blows from, -360..360 deg true: once round either way, the range of
#   SIM_WIND_DIR;
# - the updraft (positive up) within +-60 m/s, the speed's bound.
WIND_SPEED_MIN_MPS = 0.0
WIND_SPEED_MAX_MPS = 60.0
WIND_FROM_MIN_DEG = -FULL_CIRCLE_DEG
WIND_FROM_MAX_DEG = FULL_CIRCLE_DEG
WIND_UP_MAX_MPS = WIND_SPEED_MAX_MPS


def check_wind(speed_mps: float, from_deg: float, up_mps: float = 0.0) -> None:
    """Refuse a steady wind outside the ranges above: ValueError naming the quantity.

    speed_mps: horizontal speed [m/s]; from_deg: bearing it blows from [deg true];
    up_mps: updraft [m/s, positive up]. NaN and infinity are outside every range.
    """
    if not WIND_SPEED_MIN_MPS <= speed_mps <= WIND_SPEED_MAX_MPS:
        raise ValueError(
            f"wind speed {speed_mps:g} m/s outside "
            f"[{WIND_SPEED_MIN_MPS:g}, {WIND_SPEED_MAX_MPS:g}] m/s"
        )
    if not WIND_FROM_MIN_DEG <= from_deg <= WIND_FROM_MAX_DEG:
        raise ValueError(
            f"wind direction {from_deg:g} deg outside "
            f"[{WIND_FROM_MIN_DEG:g}, {WIND_FROM_MAX_DEG:g}] deg"
        )
    if not abs(up_mps) <= WIND_UP_MAX_MPS:
        raise ValueError(f"updraft {up_mps:g} m/s outside +-{WIND_UP_MAX_MPS:g} m/s")


def steady_wind_ned(
    speed_mps: float, from_deg: float, up_mps: float = 0.0
) -> tuple[float, float, float]:
    """NED wind [m/s] of a horizontal speed [m/s] from a bearing [deg true] and an updraft [m/s]."""
    to_rad = from_deg * DEG + math.pi  # the air moves away from where it comes from
    return speed_mps * math.cos(to_rad), speed_mps * math.sin(to_rad), -up_mps


def _check_finite(name: str, value: float) -> None:
    """Refuse NaN and infinity."""
    if not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value}")


@dataclass(frozen=True)
class SteadyWind:
    """A steady wind: horizontal speed [m/s], bearing it blows FROM [deg true], updraft [m/s]."""

    speed_mps: float = 0.0
    from_deg: float = 0.0
    up_mps: float = 0.0

    def __post_init__(self) -> None:
        """Refuse values outside the wind's ranges (``check_wind``), NaN and infinity."""
        check_wind(self.speed_mps, self.from_deg, self.up_mps)

    def ned_mps(self) -> tuple[float, float, float]:
        """The wind as the velocity of the air in NED [m/s]."""
        return steady_wind_ned(self.speed_mps, self.from_deg, self.up_mps)


def parse_wind(text: str) -> SteadyWind:
    """A steady wind from the command-line form "SPEED@FROM_DEG" (m/s, deg true).

    "10@270" is 10 m/s from the west. The speed and the direction must be within the
    wind's ranges (``check_wind``); anything else raises ValueError naming the expected
    form.
    """
    form = f"expected SPEED@FROM_DEG (m/s @ deg true, e.g. 10@270), got {text!r}"
    parts = text.strip().split(WIND_TEXT_SEPARATOR)
    if len(parts) != 2:
        raise ValueError(f"bad wind: {form}")
    try:
        speed_mps, from_deg = float(parts[0]), float(parts[1])
    except ValueError:
        raise ValueError(f"bad wind: {form}") from None
    try:
        check_wind(speed_mps, WIND_FROM_MIN_DEG)
    except ValueError as error:
        raise ValueError(f"bad wind speed {parts[0].strip()!r}: {error}; {form}") from None
    try:
        check_wind(WIND_SPEED_MIN_MPS, from_deg)
    except ValueError as error:
        raise ValueError(f"bad wind direction {parts[1].strip()!r}: {error}; {form}") from None
    return SteadyWind(speed_mps=speed_mps, from_deg=from_deg)


def one_minus_cosine(
    t_s: float, start_s: float, half_duration_s: float, hold_s: float = 0.0
) -> float:
    """The 1 - cosine gust profile in [0, 1] at a time [s].

    0 before start_s; (1 - cos(π τ / d)) / 2 rising over d = half_duration_s (τ = t -
    start_s); 1 for hold_s; falling the same way over the next d; 0 after. hold_s = 0
    is the full 1 - cosine of total length 2 d; hold_s = inf is the rise-and-stay ramp.
    """
    tau = t_s - start_s
    if tau <= 0.0:
        return 0.0
    if tau < half_duration_s:
        return 0.5 * (1.0 - math.cos(math.pi * tau / half_duration_s))
    tau -= hold_s
    if tau <= half_duration_s:
        return 1.0
    if tau < 2.0 * half_duration_s:
        return 0.5 * (1.0 - math.cos(math.pi * tau / half_duration_s))
    return 0.0


@dataclass(frozen=True)
class DiscreteGust:
    """A discrete 1 - cosine gust (MIL-F-8785C sec. 3.7, "discrete gust model").

    v(t) = A / 2 (1 - cos(π (t - t0) / d)) along a fixed NED direction: it rises from 0 at
    t0 = ``start_s`` to the amplitude A = ``amplitude_mps`` at t0 + d (d =
    ``half_duration_s``, the spec's gust length d_m flown at the airspeed), holds A for
    ``hold_s`` (default 0), and falls back to 0 at t0 + 2 d + hold_s, the full wave. The
    spec's own shape rises over d_m and stays; that is ``hold_s = math.inf``.
    ``direction_ned`` is any non-zero NED vector (the way the air moves), kept normalised.
    """

    start_s: float
    half_duration_s: float
    amplitude_mps: float
    direction_ned: tuple[float, float, float]
    hold_s: float = 0.0

    def __post_init__(self) -> None:
        """Check the numbers and normalise the direction."""
        _check_finite("start_s", self.start_s)
        _check_finite("amplitude_mps", self.amplitude_mps)
        if not (math.isfinite(self.half_duration_s) and self.half_duration_s > 0.0):
            raise ValueError(f"half_duration_s must be > 0 s, got {self.half_duration_s}")
        if not self.hold_s >= 0.0:
            raise ValueError(f"hold_s must be >= 0 s, got {self.hold_s}")
        if len(self.direction_ned) != 3:
            raise ValueError(f"direction_ned must have 3 components, got {self.direction_ned}")
        norm = math.sqrt(sum(c * c for c in self.direction_ned))
        if not (math.isfinite(norm) and norm > 0.0):
            raise ValueError(
                f"direction_ned must be a finite non-zero vector, got {self.direction_ned}"
            )
        unit = tuple(float(c) / norm for c in self.direction_ned)
        object.__setattr__(self, "direction_ned", unit)

    @classmethod
    def from_length(
        cls,
        start_s: float,
        half_length_m: float,
        airspeed_mps: float,
        amplitude_mps: float,
        direction_ned: tuple[float, float, float],
        hold_s: float = 0.0,
    ) -> "DiscreteGust":
        """A gust of the spec's length d_m [m], flown through at a constant airspeed [m/s]."""
        if not (math.isfinite(airspeed_mps) and airspeed_mps > 0.0):
            raise ValueError(f"airspeed_mps must be > 0 m/s, got {airspeed_mps}")
        return cls(start_s, half_length_m / airspeed_mps, amplitude_mps, direction_ned, hold_s)

    @classmethod
    def from_wind(
        cls,
        start_s: float,
        half_duration_s: float,
        speed_mps: float,
        from_deg: float,
        up_mps: float = 0.0,
        hold_s: float = 0.0,
    ) -> "DiscreteGust":
        """A gust peaking at a horizontal wind from a bearing [deg true] plus an updraft [m/s]."""
        peak = SteadyWind(speed_mps, from_deg, up_mps).ned_mps()
        amplitude = math.sqrt(sum(c * c for c in peak))
        return cls(start_s, half_duration_s, amplitude, peak, hold_s)

    def shape(self, t_s: float) -> float:
        """The profile in [0, 1] at a time [s]."""
        return one_minus_cosine(t_s, self.start_s, self.half_duration_s, self.hold_s)

    def ned_mps(self, t_s: float) -> tuple[float, float, float]:
        """The gust's air velocity in NED [m/s] at a time [s]."""
        v = self.amplitude_mps * self.shape(t_s)
        n, e, d = self.direction_ned
        return v * n, v * e, v * d


@dataclass(frozen=True)
class WindConfig:
    """The wind's settings.

    steady: the initial steady wind; turbulence: None or "light" | "moderate" | "severe"
    (Dryden, ``sitl.environment.turbulence``); seed: integer >= 0 for the turbulence
    noise; dt_s: the step [s] the simulation calls ``WindModel.wind_ned_mps`` at;
    gusts: discrete gusts.
    """

    dt_s: float
    steady: SteadyWind = SteadyWind()
    turbulence: str | None = None
    seed: int = 0
    gusts: tuple[DiscreteGust, ...] = ()

    def __post_init__(self) -> None:
        """Refuse an unknown intensity and a bad step."""
        if self.turbulence is not None and self.turbulence not in TURBULENCE_INTENSITIES:
            raise ValueError(
                f"unknown turbulence intensity {self.turbulence!r} "
                f"(known: {', '.join(TURBULENCE_INTENSITIES)}, or None)"
            )
        if not (math.isfinite(self.dt_s) and self.dt_s > 0.0):
            raise ValueError(f"dt_s must be a positive number of seconds, got {self.dt_s}")


@dataclass(frozen=True)
class _SteadyChange:
    """From start_s on, blend to ``steady`` over ramp_s seconds (1 - cosine)."""

    start_s: float
    ramp_s: float
    steady: SteadyWind


class WindModel:
    """Steady wind + Dryden turbulence + discrete gusts, deterministic for a seed.

    The turbulence is a sequence at the fixed step ``config.dt_s``: a call at time t_s
    uses sample k = round(t_s / dt_s), advancing the filters to it (calls at the same
    step give the same value; time must not go backwards). The steady wind can be
    changed at a time (``set_steady``, the "wind change" failure).
    """

    def __init__(self, config: WindConfig) -> None:
        """Start at t = 0 with the configured steady wind and a freshly seeded turbulence."""
        self.config = config
        self._changes: list[_SteadyChange] = [_SteadyChange(-math.inf, 0.0, config.steady)]
        self._turbulence = (
            None
            if config.turbulence is None
            else DrydenTurbulence(config.turbulence, config.seed, config.dt_s)
        )
        self._turbulence_step = 0

    def set_steady(self, t_s: float, steady: SteadyWind, ramp_s: float = 0.0) -> None:
        """From t_s [s] on the steady wind is ``steady``, reached over ramp_s [s] (0: a step).

        The ramp is a 1 - cosine blend from the steady wind there was at t_s.
        """
        _check_finite("t_s", t_s)
        if not (math.isfinite(ramp_s) and ramp_s >= 0.0):
            raise ValueError(f"ramp_s must be >= 0 s, got {ramp_s}")
        change = _SteadyChange(t_s, ramp_s, steady)
        starts = [c.start_s for c in self._changes]
        self._changes.insert(bisect.bisect_right(starts, t_s), change)

    def _steady_at(self, index: int, t_s: float) -> tuple[float, float, float]:
        """The steady wind [NED m/s] at t_s, by change ``index`` and the ones before it."""
        change = self._changes[index]
        target = change.steady.ned_mps()
        if index == 0 or t_s >= change.start_s + change.ramp_s:
            return target
        before = self._steady_at(index - 1, change.start_s)
        f = one_minus_cosine(t_s, change.start_s, change.ramp_s, math.inf)
        return tuple(b + f * (a - b) for a, b in zip(target, before, strict=True))  # type: ignore[return-value]

    def steady_ned_mps(self, t_s: float) -> tuple[float, float, float]:
        """The steady wind in NED [m/s] at a time [s]."""
        starts = [c.start_s for c in self._changes]
        return self._steady_at(bisect.bisect_right(starts, t_s) - 1, t_s)

    def gust_ned_mps(self, t_s: float) -> tuple[float, float, float]:
        """The sum of the discrete gusts in NED [m/s] at a time [s]."""
        n = e = d = 0.0
        for gust in self.config.gusts:
            gn, ge, gd = gust.ned_mps(t_s)
            n, e, d = n + gn, e + ge, d + gd
        return n, e, d

    def turbulence_ned_mps(
        self, t_s: float, alt_agl_m: float, airspeed_mps: float, heading_rad: float
    ) -> tuple[float, float, float]:
        """The Dryden turbulence in NED [m/s] at step round(t_s / dt_s) (0 when off)."""
        if self._turbulence is None:
            return 0.0, 0.0, 0.0
        k = round(t_s / self.config.dt_s)
        if k < self._turbulence_step:
            raise ValueError(
                f"time went back: t = {t_s} s is step {k}, the turbulence is at step "
                f"{self._turbulence_step}"
            )
        for _ in range(k - self._turbulence_step):
            self._turbulence.step(alt_agl_m, airspeed_mps)
        self._turbulence_step = k
        u, v, w = self._turbulence.current(alt_agl_m)
        return gust_to_ned(u, v, w, heading_rad)

    def wind_ned_mps(
        self, t_s: float, alt_agl_m: float, airspeed_mps: float, heading_rad: float
    ) -> tuple[float, float, float]:
        """The total wind, the velocity of the air in NED [m/s], at a time [s].

        alt_agl_m: height above ground [m]; airspeed_mps: true airspeed [m/s];
        heading_rad: bearing of the horizontal air-relative velocity, clockwise from
        true north [rad] (the heading when there is no sideslip), which orients the
        turbulence's u (along it) and v (to its right).
        """
        sn, se, sd = self.steady_ned_mps(t_s)
        gn, ge, gd = self.gust_ned_mps(t_s)
        tn, te, td = self.turbulence_ned_mps(t_s, alt_agl_m, airspeed_mps, heading_rad)
        return sn + gn + tn, se + ge + te, sd + gd + td
