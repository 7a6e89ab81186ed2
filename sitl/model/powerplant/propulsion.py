"""Propulsion: throttle [0, 1] -> thrust along body x [N] and the engine's state rates.

The ``[propulsion]`` section of a profile chooses the model by what it holds:

* ``[propulsion.engine]`` and ``[propulsion.propeller]``: a piston engine
  (sitl.model.powerplant.engine) driving a fixed-pitch propeller
  (sitl.model.powerplant.propeller) on one shaft. The shaft speed
  omega = X_PROP_SPEED and the power setting s = X_POWER_SETTING are states:

      omega' = (Q_engine(s, omega) - Q_propeller(omega)) / I       [rad/s^2]
      s'     = (throttle - s) / tau                                [1/s]

  I the inertia of propeller and engine, tau the throttle lag. With the engine failed
  (E_ENGINE_FAILED) it makes no power: the propeller windmills against its losses
  and drags. The shaft does not turn backwards.
* ``static_thrust`` (and optionally ``power``): a thrust curve without states. Thrust
  available at full throttle blends a static thrust with a constant power through the
  propeller: T = eta P / sqrt(V^2 + V1^2), V1 = eta P / T_static, so that T(0) =
  T_static and T -> eta P / V in cruise. With no power given (the book) thrust is
  constant: throttle x T_static. The throttle maps to a thrust fraction throttle ** n
  (n = 1, linear, in the book's model). Power falls with altitude by the Gagg-Ferrar
  law P/P0 = 1.132 sigma - 0.132 (Gagg & Ferrar, NACA TR 483, 1934; as used by
  Gudmundsson, *General Aviation Aircraft Design*, 2014, sec. 7.2).
"""

import math
from dataclasses import dataclass, fields
from typing import Any, ClassVar, Self

import numpy as np

from sitl.compile.jit import kernel
from sitl.constants import ISA_SEA_LEVEL_DENSITY_KGPM3
from sitl.environment import atmosphere
from sitl.limits import clip
from sitl.model import layout
from sitl.model.layout import (
    A_ENGINE_BLOCK,
    A_POWER,
    A_PROP_EFFICIENCY,
    A_THROTTLE_EXPONENT,
    A_THRUST_STATIC,
    E_ATMOSPHERE,
    E_ENGINE_FAILED,
    U_THROTTLE,
    X_ALT,
    X_POWER_SETTING,
    X_PROP_SPEED,
)
from sitl.model.powerplant import engine, propeller
from sitl.model.powerplant.engine import PistonEngine
from sitl.model.powerplant.propeller import FixedPitchPropeller
from sitl.profile.schema import AircraftProfileError, ScalarSection, number

# Slot 0 of the engine block: which model the aircraft vector holds.
A_PROPULSION_MODEL = A_ENGINE_BLOCK
MODEL_THRUST_CURVE = 0.0  # static_thrust [, power]: no states (the book's model)
MODEL_PISTON_PROPELLER = 1.0  # the engine and the propeller on a shaft with states

GAGG_FERRAR_SLOPE = 1.132
GAGG_FERRAR_OFFSET = 0.132


class Propulsion:
    """The ``[propulsion]`` section: one of the models below, chosen by its content."""

    optional: ClassVar[bool] = False

    @classmethod
    def from_table(
        cls, origin: str, section: str, table: Any, references: set[str], provenance: dict[str, str]
    ) -> "Propulsion":
        """Parse the section as a piston engine and propeller, or as a thrust curve."""
        if not isinstance(table, dict):
            raise AircraftProfileError(f"{origin}: {section}: expected a table")
        if "engine" in table or "propeller" in table:
            return PistonPropeller.from_table(origin, section, table, references, provenance)
        return ThrustCurve.from_table(origin, section, table, references, provenance)

    def pack_into(self, a: np.ndarray) -> None:
        """Write the model's slots of the aircraft vector."""
        raise NotImplementedError

    def rows(self) -> list[tuple[str, float]]:
        """(field, SI value) pairs for display."""
        raise NotImplementedError

    @property
    def has_shaft(self) -> bool:
        """True when the model has the shaft-speed and power-setting states."""
        return False


@dataclass(frozen=True)
class ThrustCurve(ScalarSection, Propulsion):
    """Full-throttle thrust: static [N], shaft power [W] (0: constant thrust), efficiency.

    ``throttle_exponent`` n shapes the throttle: thrust fraction = throttle ** n.
    """

    static_thrust: float = number("force", slot=layout.A_THRUST_STATIC)
    power: float = number("power", 0.0, layout.A_POWER)
    propeller_efficiency: float = number("coefficient", 0.8, layout.A_PROP_EFFICIENCY)
    throttle_exponent: float = number("coefficient", 1.0, layout.A_THROTTLE_EXPONENT)

    def validate(self, where: str) -> None:
        """Thrust and power >= 0, efficiency in (0, 1], exponent in [0.5, 4]."""
        if self.static_thrust < 0.0 or self.power < 0.0:
            raise AircraftProfileError(f"{where}: thrust and power must be >= 0")
        if not 0.5 <= self.throttle_exponent <= 4.0:
            raise AircraftProfileError(f"{where}.throttle_exponent: must be in [0.5, 4]")
        if not 0.0 < self.propeller_efficiency <= 1.0:
            raise AircraftProfileError(f"{where}.propeller_efficiency: must be in (0, 1]")

    def pack_into(self, a: np.ndarray) -> None:
        """Write the thrust-curve slots (A_THRUST_STATIC ...) and the model switch."""
        ScalarSection.pack_into(self, a)
        a[A_PROPULSION_MODEL] = MODEL_THRUST_CURVE


@dataclass(frozen=True)
class PistonPropeller(Propulsion):
    """A piston engine (``[propulsion.engine]``) and a fixed-pitch propeller on one shaft."""

    engine: PistonEngine
    propeller: FixedPitchPropeller

    @classmethod
    def from_table(
        cls, origin: str, section: str, table: Any, references: set[str], provenance: dict[str, str]
    ) -> Self:
        """Parse ``[propulsion.engine]`` and ``[propulsion.propeller]``; nothing else."""
        others = sorted(set(table) - {"engine", "propeller"})
        if others:
            raise AircraftProfileError(
                f"{origin}: {section}.{others[0]}: not a field of an engine and propeller "
                "model (a thrust curve has no [propulsion.engine] or [propulsion.propeller])"
            )
        for part in ("engine", "propeller"):
            if part not in table:
                raise AircraftProfileError(
                    f"{origin}: {section}.{part}: missing ([propulsion.engine] and "
                    "[propulsion.propeller] go together)"
                )
        return cls(
            engine=PistonEngine.from_table(
                origin, f"{section}.engine", table["engine"], references, provenance
            ),
            propeller=FixedPitchPropeller.from_table(
                origin, f"{section}.propeller", table["propeller"], references, provenance
            ),
        )

    def pack_into(self, a: np.ndarray) -> None:
        """Write the engine block: the model switch, the engine's and the propeller's slots."""
        a[A_PROPULSION_MODEL] = MODEL_PISTON_PROPELLER
        self.engine.pack_into(a)
        self.propeller.pack_into(a)

    def rows(self) -> list[tuple[str, float]]:
        """(field, SI value) pairs for display, e.g. ("engine.max_power", 161444.0)."""
        return [
            (f"engine.{f.name}", float(getattr(self.engine, f.name))) for f in fields(self.engine)
        ] + [(f"propeller.{name}", value) for name, value in self.propeller.rows()]

    @property
    def has_shaft(self) -> bool:
        """True: the shaft speed and power setting are states."""
        return True


def has_shaft(a: np.ndarray) -> bool:
    """True when the packed aircraft has the shaft-speed and power-setting states."""
    return bool(a[A_PROPULSION_MODEL] == MODEL_PISTON_PROPELLER)


@kernel
def thrust_n(a: np.ndarray, throttle: float, airspeed_mps: float, rho: float) -> float:
    """Thrust [N] of the thrust curve for a throttle in [0, 1], true airspeed, density."""
    fraction = throttle ** a[A_THROTTLE_EXPONENT] if throttle > 0.0 else 0.0
    power = a[A_POWER]
    if power <= 0.0:
        scaled_static: float = fraction * a[A_THRUST_STATIC]
        return scaled_static
    sigma = rho / ISA_SEA_LEVEL_DENSITY_KGPM3
    lapse = max(GAGG_FERRAR_SLOPE * sigma - GAGG_FERRAR_OFFSET, 0.0)
    thrust_power = a[A_PROP_EFFICIENCY] * power * lapse  # [W]
    static = a[A_THRUST_STATIC] * lapse
    if static <= 0.0:
        return 0.0
    v1 = thrust_power / static
    thrust: float = fraction * thrust_power / math.sqrt(airspeed_mps * airspeed_mps + v1 * v1)
    return thrust


@kernel
def shaft_loads(
    x: np.ndarray, u: np.ndarray, a: np.ndarray, e: np.ndarray, airspeed_mps: float, rho: float
) -> tuple[float, float, float, float]:
    """Thrust [N], engine torque, propeller torque [N m] and s' [1/s] of the shaft model."""
    temperature, pressure, _ = atmosphere.air(int(e[E_ATMOSPHERE]), x[X_ALT])
    total_pressure = pressure + 0.5 * rho * airspeed_mps * airspeed_mps
    setting = clip(x[X_POWER_SETTING], 0.0, 1.0)
    omega = x[X_PROP_SPEED]
    q_engine = engine.brake_torque_nm(
        a, setting, omega, pressure, total_pressure, temperature, e[E_ENGINE_FAILED] != 0.0
    )
    thrust, q_propeller = propeller.thrust_torque(
        a, omega, airspeed_mps, rho, atmosphere.speed_of_sound_mps(temperature)
    )
    throttle = clip(u[U_THROTTLE], 0.0, 1.0)
    return thrust, q_engine, q_propeller, engine.power_setting_rate(a, throttle, x[X_POWER_SETTING])


@kernel
def propulsion_loads(
    x: np.ndarray, u: np.ndarray, a: np.ndarray, e: np.ndarray, airspeed_mps: float, rho: float
) -> tuple[float, float, float, float]:
    """Loads and state rates of the propulsion at state x under controls u.

    Returns (thrust along body x [N], torque about body x [N m],
    X_PROP_SPEED' [rad/s^2], X_POWER_SETTING' [1/s]). airspeed: true airspeed [m/s];
    rho: air density [kg/m^3]. The torque is 0: the engine's reaction torque would
    roll the aircraft out of a wings-level trim that solves no aileron.
    """
    if a[A_PROPULSION_MODEL] == MODEL_PISTON_PROPELLER:
        thrust, q_engine, q_propeller, setting_dot = shaft_loads(x, u, a, e, airspeed_mps, rho)
        omega_dot = (q_engine - q_propeller) / propeller.shaft_inertia(a)
        if x[X_PROP_SPEED] <= 0.0 and omega_dot < 0.0:
            omega_dot = 0.0  # the shaft does not turn backwards
        return thrust, 0.0, omega_dot, setting_dot
    if e[E_ENGINE_FAILED] != 0.0:
        return 0.0, 0.0, 0.0, 0.0
    return thrust_n(a, u[U_THROTTLE], airspeed_mps, rho), 0.0, 0.0, 0.0


@kernel
def induced_velocity_mps(a: np.ndarray, thrust_n: float, axial_mps: float, rho: float) -> float:
    """The propeller's induced velocity at its disc [m/s].

    sitl.model.powerplant.propeller.induced_velocity_mps; 0 for the thrust curve, which
    has no propeller.
    """
    if a[A_PROPULSION_MODEL] != MODEL_PISTON_PROPELLER or rho <= 0.0:
        return 0.0
    return propeller.induced_velocity_mps(a, thrust_n, axial_mps, rho)
