"""Piston engine: brake torque from the power setting, the shaft speed and the air.

A normally aspirated four-stroke engine at a fixed (best-power) mixture. The structure
is JSBSim's piston model (FGPiston, D. Luff and R. Jensen), with one change: the power
comes from the air the engine breathes, not from the fuel it is given (see below).
s is the power setting [0, 1] (the throttle after its lag), omega the shaft speed
[rad/s], p, T, rho the ambient air [Pa, K, kg/m^3], V the true airspeed [m/s]:

    manifold pressure   MAP = mu p_t,   mu = 1 / (1 + omega (z_a + z_t (1 - s)^2))
        p_t = p + rho V^2 / 2 is the ram (total) pressure at the intake. The air box
        and the throttle plate are flow impedances in series with the engine's own,
        which falls as 1 / omega (JSBSim FGPiston::doMAP). z_a and z_t follow from two
        manifold pressures at standard sea-level pressure and no ram: MAP_full at full
        throttle and rated speed, MAP_closed at a closed throttle and idle speed.
    volumetric eff.     eta_v = (g - 1) / g + (r_c - p / MAP) / (g (r_c - 1))
        the residual gas that a manifold pressure below the exhaust pressure leaves
        in the cylinder; g = 1.3 (C. F. Taylor, The Internal-Combustion Engine in
        Theory and Practice, vol. 1, eq. 6-10; the form and g as in JSBSim).
    indicated torque    Q_i = k_i (MAP / p0) eta_v (T0 / T)
        proportional to the mass of charge per cycle (ideal gas at ambient T).
    losses              Q_loss = Q_fr (phi + (1 - phi) omega / omega_r) + (p - MAP) V_d / (4 pi)
        friction mean effective pressure linear in the piston speed (J. L. Lumley,
        Engines: An Introduction, 1999, fig. 4.4, as in JSBSim FGPiston::doEnginePower),
        Q_fr the friction torque at rated speed omega_r, and the pumping work of the
        intake stroke against the exhaust at ambient pressure (V_d the displacement).
    brake torque        Q = Q_i - Q_loss                                     [N m]

k_i is set so that the brake power at full throttle, rated speed, standard sea level
and rest is the profile's max_power. Altitude lapse: at a fixed manifold-pressure ratio
the indicated torque goes with MAP / T, i.e. with the density ratio sigma, and the
losses do not, so the brake power at full throttle falls as (1 + f) sigma - f, f the
losses over the brake power: the form of Gagg and Ferrar's law (NACA TR 483, 1934,
1.132 sigma - 0.132; Gudmundsson, General Aviation Aircraft Design, 2014, sec. 7.2).

JSBSim takes the power from the fuel flow instead, and its full-rich mixture meters the
fuel for sea-level pressure: with altitude the mixture grows richer and the extra fuel
makes extra power until its mixture-efficiency table falls off. At full throttle and
2600 RPM its IO-320 so loses only 4% at 1000 m (this law: 11%, Gagg-Ferrar: 10.5%), but
25% at 2000 m (here 21%, Gagg-Ferrar 20%), and makes no power by 2800 m. At sea level,
where its full-rich mixture is the best-power one, the two models agree to 0.1%.

The engine fires above 0.8 x idle speed (JSBSim FGPiston::doEngineStartup) and not at
all when failed: then only its losses remain, and a windmilling propeller turns it
against them.
"""

import math
from dataclasses import dataclass

import numpy as np

from sitl.compile.jit import kernel
from sitl.constants import ISA_SEA_LEVEL_PRESSURE_PA, ISA_SEA_LEVEL_TEMPERATURE_K
from sitl.model.layout import A_ENGINE_BLOCK
from sitl.profile.schema import AircraftProfileError, ScalarSection, number

# The ratio of specific heats of the cylinder charge in Taylor's volumetric-efficiency
# correction (Taylor vol. 1, eq. 6-10; JSBSim FGPiston::doAirFlow uses the same 1.3).
CHARGE_HEAT_CAPACITY_RATIO = 1.3

# The engine fires (the magnetos light the charge) above this fraction of the idle
# speed and stalls below it (JSBSim FGPiston::doEngineStartup: 0.8 x IdleRPM).
FIRING_SPEED_FRACTION = 0.8

# Below this shaft speed [rad/s] the loss torque tapers linearly to zero: friction
# that holds a stopped shaft at rest instead of turning it backwards (a regularised
# Coulomb friction; 1 rad/s is 10 rpm, far below any running or windmilling speed).
LOSS_TAPER_SPEED_RADPS = 1.0

# A four-stroke engine draws its displacement once every two revolutions, so a mean
# effective pressure mep gives the torque mep V_d / (4 pi) [N m] (the definition of
# mep, P = mep V_d N / n_R with n_R = 2: Heywood, Internal Combustion Engine
# Fundamentals, 1988, ch. 2).
RADIANS_PER_INTAKE = 4.0 * math.pi

# --- Offsets of the engine's slots (absolute slot = ENGINE_SLOTS_START + offset) ----
ENGINE_SLOTS_START = A_ENGINE_BLOCK + 1  # slot 0 of the block is the propulsion model
E_RATED_SPEED = 0  # omega_r [rad/s]
E_FIRING_SPEED = 1  # below it the engine does not fire [rad/s]
E_AIRBOX_IMPEDANCE = 2  # z_a [s/rad]
E_THROTTLE_IMPEDANCE = 3  # z_t at a closed throttle [s/rad]
E_INDICATED_TORQUE = 4  # k_i: indicated torque at MAP = p0, T = T0, eta_v = 1 [N m]
E_COMPRESSION_RATIO = 5  # r_c [-]
E_FRICTION_TORQUE = 6  # Q_fr at rated speed [N m]
E_FRICTION_STATIC_FRACTION = 7  # phi [-]
E_SWEPT_VOLUME_PER_RAD = 8  # V_d / (4 pi) [m^3/rad]
E_THROTTLE_TIME_CONSTANT = 9  # tau of the throttle lag [s]
ENGINE_SLOTS = 11  # (one spare)


@dataclass(frozen=True)
class PistonEngine(ScalarSection):
    """The ``[propulsion.engine]`` section: a normally aspirated piston engine.

    max_power: brake power [W] at full throttle, rated speed, standard sea level, rest.
    manifold_ratio_full / _closed: manifold pressure over the standard sea-level
    pressure at full throttle and rated speed / closed throttle and idle speed [-].
    friction_power: friction power at rated speed [W]; friction_static_fraction: the
    part of the friction mean effective pressure that does not grow with speed [-].
    cylinders, bore, stroke [m]: the displacement, for the pumping work.
    throttle_time_constant: tau of the first-order lag of the power setting [s].
    """

    max_power: float = number("power")
    rated_speed: float = number("angular_speed")
    idle_speed: float = number("angular_speed")
    manifold_ratio_full: float = number("coefficient")
    manifold_ratio_closed: float = number("coefficient")
    compression_ratio: float = number("coefficient")
    cylinders: float = number("coefficient")
    bore: float = number("length")
    stroke: float = number("length")
    friction_power: float = number("power")
    friction_static_fraction: float = number("coefficient")
    throttle_time_constant: float = number("time")

    @property
    def displacement_m3(self) -> float:
        """Swept volume of all cylinders [m^3]."""
        return self.cylinders * math.pi / 4.0 * self.bore**2 * self.stroke

    def validate(self, where: str) -> None:
        """Positive sizes and speeds, idle below rated, 0 < closed < full <= 1, a torque."""
        positive = ("max_power", "idle_speed", "cylinders", "bore", "stroke",
                    "throttle_time_constant")  # fmt: skip
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise AircraftProfileError(f"{where}.{name}: must be > 0")
        if not self.idle_speed < self.rated_speed:
            raise AircraftProfileError(f"{where}.rated_speed: must be above idle_speed")
        if not 0.0 < self.manifold_ratio_closed < self.manifold_ratio_full <= 1.0:
            raise AircraftProfileError(
                f"{where}.manifold_ratio_full: need 0 < manifold_ratio_closed < "
                "manifold_ratio_full <= 1 (no supercharging)"
            )
        if self.impedances()[1] <= 0.0:
            raise AircraftProfileError(
                f"{where}.manifold_ratio_closed: too high for a throttle that closes "
                "(the air box alone would pull the manifold lower at idle speed)"
            )
        if self.compression_ratio <= 1.0:
            raise AircraftProfileError(f"{where}.compression_ratio: must be > 1")
        if self.friction_power < 0.0 or not 0.0 <= self.friction_static_fraction <= 1.0:
            raise AircraftProfileError(
                f"{where}.friction_power: must be >= 0, friction_static_fraction in [0, 1]"
            )
        if self.indicated_torque_nm() <= 0.0:
            raise AircraftProfileError(f"{where}.max_power: no indicated torque makes it")

    def impedances(self) -> tuple[float, float]:
        """(z_a, z_t) [s/rad] of the manifold-pressure law (module docstring)."""
        airbox = (1.0 / self.manifold_ratio_full - 1.0) / self.rated_speed
        throttle = (1.0 / self.manifold_ratio_closed - 1.0) / self.idle_speed - airbox
        return airbox, throttle

    def indicated_torque_nm(self) -> float:
        """k_i [N m]: what makes max_power at full throttle, rated speed, sea level, rest."""
        airbox, _ = self.impedances()
        mu = 1.0 / (1.0 + self.rated_speed * airbox)
        eta_v = volumetric_efficiency(self.compression_ratio, 1.0 / mu)
        swept = self.displacement_m3 / RADIANS_PER_INTAKE
        losses = self.friction_power / self.rated_speed + (1.0 - mu) * (
            ISA_SEA_LEVEL_PRESSURE_PA * swept
        )
        return (self.max_power / self.rated_speed + losses) / (mu * eta_v)

    def pack_into(self, a: np.ndarray) -> None:
        """Write the engine's slots (E_* offsets) of the aircraft vector."""
        airbox, throttle = self.impedances()
        s = a[ENGINE_SLOTS_START : ENGINE_SLOTS_START + ENGINE_SLOTS]
        s[:] = 0.0
        s[E_RATED_SPEED] = self.rated_speed
        s[E_FIRING_SPEED] = FIRING_SPEED_FRACTION * self.idle_speed
        s[E_AIRBOX_IMPEDANCE] = airbox
        s[E_THROTTLE_IMPEDANCE] = throttle
        s[E_INDICATED_TORQUE] = self.indicated_torque_nm()
        s[E_COMPRESSION_RATIO] = self.compression_ratio
        s[E_FRICTION_TORQUE] = self.friction_power / self.rated_speed
        s[E_FRICTION_STATIC_FRACTION] = self.friction_static_fraction
        s[E_SWEPT_VOLUME_PER_RAD] = self.displacement_m3 / RADIANS_PER_INTAKE
        s[E_THROTTLE_TIME_CONSTANT] = self.throttle_time_constant


@kernel
def volumetric_efficiency(compression_ratio: float, pressure_ratio: float) -> float:
    """Taylor's correction eta_v [-] for exhaust over manifold pressure (clipped at r_c)."""
    g = CHARGE_HEAT_CAPACITY_RATIO
    ratio = min(pressure_ratio, compression_ratio)
    return (g - 1.0) / g + (compression_ratio - ratio) / (g * (compression_ratio - 1.0))


@kernel
def manifold_ratio(a: np.ndarray, setting: float, omega_radps: float) -> float:
    """Mu = MAP / p_t [-] at a power setting [0, 1] and shaft speed [rad/s]."""
    base = ENGINE_SLOTS_START
    closed = 1.0 - setting
    impedance = a[base + E_AIRBOX_IMPEDANCE] + a[base + E_THROTTLE_IMPEDANCE] * closed * closed
    mu: float = 1.0 / (1.0 + max(omega_radps, 0.0) * impedance)
    return mu


@kernel
def brake_torque_nm(
    a: np.ndarray,
    setting: float,
    omega_radps: float,
    pressure_pa: float,
    total_pressure_pa: float,
    temperature_k: float,
    failed: bool,
) -> float:
    """Brake torque [N m] on the shaft: indicated (when firing) minus the losses.

    setting: power setting [0, 1]; omega: shaft speed [rad/s]; ambient static and
    ram pressure [Pa] and temperature [K]; failed: the engine makes no power.
    """
    base = ENGINE_SLOTS_START
    omega = max(omega_radps, 0.0)
    manifold = manifold_ratio(a, setting, omega) * total_pressure_pa
    indicated = 0.0
    if not failed and omega > a[base + E_FIRING_SPEED]:
        eta_v = volumetric_efficiency(a[base + E_COMPRESSION_RATIO], pressure_pa / manifold)
        charge = manifold / ISA_SEA_LEVEL_PRESSURE_PA * ISA_SEA_LEVEL_TEMPERATURE_K / temperature_k
        indicated = a[base + E_INDICATED_TORQUE] * charge * eta_v
    static = a[base + E_FRICTION_STATIC_FRACTION]
    friction = a[base + E_FRICTION_TORQUE] * (
        static + (1.0 - static) * omega / a[base + E_RATED_SPEED]
    )
    pumping = (pressure_pa - manifold) * a[base + E_SWEPT_VOLUME_PER_RAD]
    taper = min(omega / LOSS_TAPER_SPEED_RADPS, 1.0)
    torque: float = indicated - (friction + pumping) * taper
    return torque


@kernel
def power_setting_rate(a: np.ndarray, throttle: float, setting: float) -> float:
    """X_POWER_SETTING' [1/s]: the first-order lag (throttle - setting) / tau."""
    rate: float = (throttle - setting) / a[ENGINE_SLOTS_START + E_THROTTLE_TIME_CONSTANT]
    return rate
