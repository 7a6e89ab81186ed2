"""Fixed-pitch propeller: thrust and absorbed torque from C_T(J) and C_P(J) tables.

With n = omega / (2 pi) the shaft speed [rev/s], D the diameter [m], V the true airspeed
[m/s] (taken along the shaft: cos(alpha) cos(beta) > 0.99 in normal flight) and rho
the air density [kg/m^3]:

    advance ratio   J = V / (n D)
    thrust          T = C_T(J) k_T rho n^2 D^4                     [N], along body x
    torque          Q = C_P(J) k_P rho n^2 D^5 / (2 pi)            [N m], P = Q omega
    tip Mach        M = sqrt((pi n D)^2 + V^2) / a,  a the speed of sound
    k_T, k_P        1 below M_onset, linear to the profile's factors at M_full, held
                    beyond (compressibility at the blade tips)

These are the propeller equations of JSBSim (FGPropeller::Calculate and
::GetPowerRequired; McCormick, Aerodynamics, Aeronautics and Flight Mechanics, 1979,
ch. 6). The tables are interpolated linearly on evenly spaced advance ratios and held
at their ends, as JSBSim's tables are. A negative C_P is a windmill: the air turns the
propeller and the propeller turns the engine. A stopped propeller (n -> 0) has J -> oo
and so no thrust or torque (JSBSim's does the same; the drag of stopped blades is not
modelled).
"""

import math
from dataclasses import dataclass, field, fields
from typing import Any, Self

import numpy as np

from sitl.compile.jit import kernel
from sitl.limits import clip
from sitl.model.layout import A_ENGINE_BLOCK, ENGINE_BLOCK_SIZE
from sitl.model.powerplant.engine import ENGINE_SLOTS, ENGINE_SLOTS_START
from sitl.profile.schema import AircraftProfileError, ScalarSection, number, parse_number

# Below this shaft speed [rev/s] the advance ratio is taken at this speed: J stays finite
# for a stopped propeller (JSBSim FGPropeller::Calculate uses the same 0.01 rev/s).
MIN_REVS_FOR_ADVANCE_RATIO = 0.01

# Breakpoints closer to even spacing than this (relative to the step) count as even.
EVEN_SPACING_TOLERANCE = 1e-6

# --- Offsets of the propeller's slots (absolute = PROPELLER_SLOTS_START + offset) --
PROPELLER_SLOTS_START = ENGINE_SLOTS_START + ENGINE_SLOTS
P_DIAMETER = 0  # D [m]
P_INERTIA = 1  # shaft inertia, propeller and engine [kg m^2]
P_J_START = 2  # first advance ratio of the tables [-]
P_J_STEP = 3  # spacing of the advance ratios [-]
P_N_POINTS = 4  # number of advance ratios [-]
P_MACH_ONSET = 5  # tip Mach below which k_T = k_P = 1 [-]
P_MACH_FULL = 6  # tip Mach at which the factors reach their full value [-]
P_MACH_THRUST_FACTOR = 7  # k_T at and beyond M_full [-]
P_MACH_POWER_FACTOR = 8  # k_P at and beyond M_full [-]
P_TABLES = 9  # C_T at the N advance ratios, then C_P at the same ones
PROPELLER_SLOTS = A_ENGINE_BLOCK + ENGINE_BLOCK_SIZE - PROPELLER_SLOTS_START
MAX_TABLE_POINTS = (PROPELLER_SLOTS - P_TABLES) // 2


@dataclass(frozen=True)
class Table:
    """A tabulated function y(x): breakpoints x (increasing) and values y, SI units."""

    x: tuple[float, ...] = ()
    y: tuple[float, ...] = ()

    def __call__(self, x: float) -> float:
        """Linear interpolation, held at the ends."""
        return float(np.interp(x, self.x, self.y))


def parse_table(where: str, entry: Any, argument: str, references: set[str]) -> Table:
    """A ``{ ARGUMENT = [...], value = [...], unit = "-", source }`` entry (dimensionless)."""
    if not isinstance(entry, dict):
        raise AircraftProfileError(f"{where}: expected {{ {argument}, value, unit, source }}")
    x = entry.get(argument)
    y = entry.get("value")
    if not isinstance(x, list) or not isinstance(y, list):
        raise AircraftProfileError(f"{where}: {argument!r} and 'value' must be lists")
    scalar = {k: v for k, v in entry.items() if k != argument}
    scalar["value"] = 1.0
    parse_number(where, scalar, "coefficient", references)  # unit, source and keys
    numbers = [*x, *y]
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in numbers)
    if not numeric or not np.all(np.isfinite(numbers)):
        raise AircraftProfileError(f"{where}: every {argument} and value must be a finite number")
    if len(x) != len(y) or len(x) < 2:
        raise AircraftProfileError(f"{where}: needs as many values as {argument}s (>= 2)")
    if np.any(np.diff(x) <= 0.0):
        raise AircraftProfileError(f"{where}: {argument} must increase")
    return Table(tuple(float(v) for v in x), tuple(float(v) for v in y))


def _table_rows(name: str, table: Table) -> list[tuple[str, float]]:
    """One (name[J=x], y) display row per breakpoint of a C_T(J) or C_P(J) table."""
    return [(f"{name}[J={x:g}]", y) for x, y in zip(table.x, table.y, strict=True)]


@dataclass(frozen=True)
class FixedPitchPropeller(ScalarSection):
    """The ``[propulsion.propeller]`` section: a fixed-pitch propeller on the shaft.

    diameter [m]; inertia: the rotating shaft, propeller and engine [kg m^2];
    thrust_coefficient, power_coefficient: C_T(J), C_P(J) on evenly spaced J;
    tip_mach_onset, tip_mach_full, tip_thrust_factor, tip_power_factor: the tip Mach
    correction (module docstring).
    """

    diameter: float = number("length")
    inertia: float = number("inertia")
    thrust_coefficient: Table = field(default=Table(), metadata={"table": "advance_ratio"})
    power_coefficient: Table = field(default=Table(), metadata={"table": "advance_ratio"})
    tip_mach_onset: float = number("coefficient")
    tip_mach_full: float = number("coefficient")
    tip_thrust_factor: float = number("coefficient")
    tip_power_factor: float = number("coefficient")

    @classmethod
    def from_table(
        cls, origin: str, section: str, table: Any, references: set[str], provenance: dict[str, str]
    ) -> Self:
        """Parse the section: numbers as every section, the two tables by parse_table."""
        where = f"{origin}: {section}"
        if not isinstance(table, dict):
            raise AircraftProfileError(f"{where}: expected a table")
        known = {f.name: f for f in fields(cls)}
        unknown = sorted(set(table) - set(known))
        if unknown:
            raise AircraftProfileError(f"{where}.{unknown[0]}: unknown field")
        values: dict[str, Any] = {}
        for name, f in known.items():
            if name not in table:
                raise AircraftProfileError(f"{where}.{name}: missing (required)")
            if "table" in f.metadata:
                parsed = parse_table(
                    f"{where}.{name}", table[name], f.metadata["table"], references
                )
                values[name] = parsed
                for row, _ in _table_rows(name, parsed):
                    provenance[f"{section}.{row}"] = table[name]["source"]
            else:
                values[name] = parse_number(
                    f"{where}.{name}", table[name], f.metadata["dimension"], references
                )
            provenance[f"{section}.{name}"] = table[name]["source"]
        propeller = cls(**values)
        propeller.validate(where)
        return propeller

    def validate(self, where: str) -> None:
        """Positive size and inertia; both tables on the same, evenly spaced J; Mach order."""
        if self.diameter <= 0.0 or self.inertia <= 0.0:
            raise AircraftProfileError(f"{where}: diameter and inertia must be > 0")
        thrust, power = self.thrust_coefficient, self.power_coefficient
        if thrust.x != power.x:
            raise AircraftProfileError(
                f"{where}.power_coefficient: must have the advance ratios of thrust_coefficient"
            )
        steps = np.diff(thrust.x)
        if np.ptp(steps) > EVEN_SPACING_TOLERANCE * steps[0]:
            raise AircraftProfileError(f"{where}.thrust_coefficient: J must be evenly spaced")
        if len(thrust.x) > MAX_TABLE_POINTS:
            raise AircraftProfileError(
                f"{where}.thrust_coefficient: at most {MAX_TABLE_POINTS} advance ratios"
            )
        if power(0.0) <= 0.0:
            raise AircraftProfileError(f"{where}.power_coefficient: must be > 0 at J = 0")
        if not 0.0 < self.tip_mach_onset < self.tip_mach_full:
            raise AircraftProfileError(f"{where}: need 0 < tip_mach_onset < tip_mach_full")
        if self.tip_thrust_factor < 0.0 or self.tip_power_factor <= 0.0:
            raise AircraftProfileError(f"{where}: tip factors must be >= 0 (power: > 0)")

    def pack_into(self, a: np.ndarray) -> None:
        """Write the propeller's slots (P_* offsets) of the aircraft vector."""
        s = a[PROPELLER_SLOTS_START : PROPELLER_SLOTS_START + PROPELLER_SLOTS]
        s[:] = 0.0
        n = len(self.thrust_coefficient.x)
        s[P_DIAMETER], s[P_INERTIA] = self.diameter, self.inertia
        s[P_J_START] = self.thrust_coefficient.x[0]
        s[P_J_STEP] = (self.thrust_coefficient.x[-1] - self.thrust_coefficient.x[0]) / (n - 1)
        s[P_N_POINTS] = float(n)
        s[P_MACH_ONSET], s[P_MACH_FULL] = self.tip_mach_onset, self.tip_mach_full
        s[P_MACH_THRUST_FACTOR] = self.tip_thrust_factor
        s[P_MACH_POWER_FACTOR] = self.tip_power_factor
        s[P_TABLES : P_TABLES + n] = self.thrust_coefficient.y
        s[P_TABLES + n : P_TABLES + 2 * n] = self.power_coefficient.y

    def rows(self) -> list[tuple[str, float]]:
        """(field, SI value) pairs for display; a table gives one row per breakpoint."""
        out: list[tuple[str, float]] = []
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, Table):
                out += _table_rows(f.name, value)
            else:
                out.append((f.name, float(value)))
        return out


@kernel
def _lookup(a: np.ndarray, first: int, j: float) -> float:
    """Table value at advance ratio j: linear between even breakpoints, held at the ends."""
    base = PROPELLER_SLOTS_START
    n = int(a[base + P_N_POINTS])
    f = (j - a[base + P_J_START]) / a[base + P_J_STEP]
    if f <= 0.0:
        first_value: float = a[first]
        return first_value
    if f >= n - 1:
        last_value: float = a[first + n - 1]
        return last_value
    i = int(f)
    w = f - i
    value: float = a[first + i] + w * (a[first + i + 1] - a[first + i])
    return value


@kernel
def thrust_torque(
    a: np.ndarray, omega_radps: float, airspeed_mps: float, rho: float, sound_mps: float
) -> tuple[float, float]:
    """(thrust [N] along the shaft, torque [N m] the propeller takes from the shaft).

    omega: shaft speed [rad/s]; airspeed: true airspeed [m/s]; rho [kg/m^3]; sound:
    the speed of sound [m/s]. A negative torque drives the shaft (windmilling).
    """
    base = PROPELLER_SLOTS_START
    d = a[base + P_DIAMETER]
    revs = max(omega_radps, 0.0) / (2.0 * math.pi)
    j = airspeed_mps / (max(revs, MIN_REVS_FOR_ADVANCE_RATIO) * d)
    n = int(a[base + P_N_POINTS])
    ct = _lookup(a, base + P_TABLES, j)
    cp = _lookup(a, base + P_TABLES + n, j)
    tip_speed = math.pi * revs * d
    mach = math.sqrt(tip_speed * tip_speed + airspeed_mps * airspeed_mps) / sound_mps
    onset = a[base + P_MACH_ONSET]
    ramp = clip((mach - onset) / (a[base + P_MACH_FULL] - onset), 0.0, 1.0)
    ct *= 1.0 + ramp * (a[base + P_MACH_THRUST_FACTOR] - 1.0)
    cp *= 1.0 + ramp * (a[base + P_MACH_POWER_FACTOR] - 1.0)
    q = rho * revs * revs * d**4
    return ct * q, cp * q * d / (2.0 * math.pi)


@kernel
def induced_velocity_mps(a: np.ndarray, thrust_n: float, axial_mps: float, rho: float) -> float:
    """The velocity the propeller adds to the air at its disc [m/s], momentum theory.

    v_i = (-V + sqrt(V^2 + 2 T / (rho A))) / 2 with V the axial air speed [m/s], T the
    thrust [N], A the disc area (JSBSim FGPropeller's prop-induced-velocity_fps); the
    far wake moves at V + 2 v_i. 0 where the thrust would reverse the flow.
    """
    d = a[PROPELLER_SLOTS_START + P_DIAMETER]
    disc = 0.25 * math.pi * d * d
    square = axial_mps * axial_mps + 2.0 * thrust_n / (rho * disc)
    if square <= 0.0:
        return 0.0
    return 0.5 * (math.sqrt(square) - axial_mps)


@kernel
def shaft_inertia(a: np.ndarray) -> float:
    """Inertia of the rotating shaft, propeller and engine [kg m^2]."""
    inertia: float = a[PROPELLER_SLOTS_START + P_INERTIA]
    return inertia
