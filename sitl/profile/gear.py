"""The landing gear section ``[gear]`` of an aircraft profile.

It holds the touchdown limits (``heavy_sink_rate``, ``max_sink_rate``), the three
wheels ``[gear.nose]``, ``[gear.left]``, ``[gear.right]`` and the structure points
``[gear.structure.NAME]``, and packs into the gear block of the aircraft vector at
the offsets of ``sitl.model.gear`` (whose kernels compute the wheels' loads).
"""

import math
from dataclasses import dataclass, fields
from typing import Any, ClassVar, Self

import numpy as np

from sitl.model.gear import (
    G_HEAVY_SINK_RATE,
    G_MAX_SINK_RATE,
    G_N_STRUCTURE,
    G_PRESENT,
    G_STRUCTURE,
    G_WHEELS,
    MAX_STRUCTURE_POINTS,
    POINT_SIZE,
    WHEEL_NAMES,
    WHEEL_SIZE,
)
from sitl.model.layout import A_GEAR_BLOCK, GEAR_BLOCK_SIZE
from sitl.profile.schema import AircraftProfileError, ScalarSection, number, parse_number

# Friction coefficients beyond this are no tyre on any runway (dry rubber on
# concrete peaks near 1; the bound only catches typing errors).
MAX_FRICTION_COEFFICIENT = 2.0


@dataclass(frozen=True)
class Wheel(ScalarSection):
    """One wheel: contact point in body FRD from the CG [m], spring, damper, friction.

    Friction coefficients are of the normal force: rolling (along, always), brake
    (along, added at brake = 1; 0 for an unbraked wheel), side (across: cornering).
    ``steering_max`` [rad] is the steering angle at rudder +1 (+ steers right).
    ``travel`` [m] is the compression (strut stroke and tyre) at which the strut
    bottoms and only the much stiffer tyre is left; 0 means no stop (a spring leg).
    """

    x: float = number("length")
    y: float = number("length")
    z: float = number("length")
    stiffness: float = number("stiffness")
    damping: float = number("damping")
    rolling_friction: float = number("coefficient")
    side_friction: float = number("coefficient")
    brake_friction: float = number("coefficient", 0.0)
    steering_max: float = number("angle", 0.0)
    travel: float = number("length", 0.0)

    def validate(self, where: str) -> None:
        """Contact below the CG, k > 0, c >= 0, friction in range, steering < 90 deg."""
        if self.z <= 0.0:
            raise AircraftProfileError(f"{where}.z: the wheel must be below the CG (z > 0)")
        if self.stiffness <= 0.0:
            raise AircraftProfileError(f"{where}.stiffness: must be > 0, got {self.stiffness}")
        if self.damping < 0.0:
            raise AircraftProfileError(f"{where}.damping: must be >= 0, got {self.damping}")
        for name in ("rolling_friction", "side_friction", "brake_friction"):
            value = getattr(self, name)
            if not 0.0 <= value <= MAX_FRICTION_COEFFICIENT:
                raise AircraftProfileError(
                    f"{where}.{name}: must be in [0, {MAX_FRICTION_COEFFICIENT}], got {value}"
                )
        if not 0.0 <= self.steering_max < math.pi / 2:
            raise AircraftProfileError(f"{where}.steering_max: must be in [0, 90) deg")
        if self.travel < 0.0:
            raise AircraftProfileError(f"{where}.travel: must be >= 0 (0: no stop)")

    def pack_at(self, a: np.ndarray, slot: int) -> None:
        """Write the wheel into ``a`` (the gear block) from ``slot`` on, in W_* order."""
        values = (self.x, self.y, self.z, self.stiffness, self.damping,
                  self.rolling_friction, self.side_friction, self.brake_friction,
                  self.steering_max, self.travel)  # fmt: skip
        a[slot : slot + WHEEL_SIZE] = values


@dataclass(frozen=True)
class ContactPoint(ScalarSection):
    """A structure point that must never touch the ground: body FRD from the CG [m]."""

    x: float = number("length")
    y: float = number("length")
    z: float = number("length")


def _sub_table(origin: str, where: str, value: Any) -> dict[str, Any]:
    """``value`` if it is a TOML table, else an error naming ``where``."""
    if not isinstance(value, dict):
        raise AircraftProfileError(f"{origin}: {where}: expected a table")
    return value


@dataclass(frozen=True)
class LandingGear(ScalarSection):
    """The landing gear section of a profile (optional: no gear, no ground contact).

    ``heavy_sink_rate`` [m/s] is the touchdown descent rate of a wheel above which the
    landing is reported as heavy (the gear may be damaged: inspect it);
    ``max_sink_rate`` [m/s] the one above which the gear fails: ``sitl.model.contact``
    reports a crash. ``structure`` names the points that must never touch, in
    packing order.
    """

    optional: ClassVar[bool] = True

    nose: Wheel | None = None
    left: Wheel | None = None
    right: Wheel | None = None
    structure: tuple[tuple[str, ContactPoint], ...] = ()
    heavy_sink_rate: float = 0.0
    max_sink_rate: float = 0.0

    @property
    def present(self) -> bool:
        """True when the aircraft has wheels (and so touches the ground)."""
        return self.nose is not None

    @property
    def wheels(self) -> tuple[Wheel, ...]:
        """The wheels in packing order (nose, left, right); empty without a gear."""
        if self.nose is None or self.left is None or self.right is None:
            return ()
        return (self.nose, self.left, self.right)

    @property
    def structure_names(self) -> tuple[str, ...]:
        """Names of the structure points in packing order."""
        return tuple(name for name, _ in self.structure)

    @classmethod
    def from_table(
        cls, origin: str, section: str, table: Any, references: set[str], provenance: dict[str, str]
    ) -> Self:
        """Parse ``[gear]``: the sink-rate limits, the nose/left/right wheels, structure."""
        table = _sub_table(origin, section, table)
        if not table:
            return cls()
        known = {"heavy_sink_rate", "max_sink_rate", *WHEEL_NAMES, "structure"}
        unknown = sorted(set(table) - known)
        if unknown:
            raise AircraftProfileError(f"{origin}: {section}.{unknown[0]}: unknown field")
        limits: dict[str, float] = {}
        for name in ("heavy_sink_rate", "max_sink_rate"):
            if name not in table:
                raise AircraftProfileError(f"{origin}: {section}.{name}: missing (required)")
            limits[name] = parse_number(
                f"{origin}: {section}.{name}", table[name], "speed", references
            )
            provenance[f"{section}.{name}"] = table[name]["source"]
        wheels: dict[str, Wheel] = {}
        for name in WHEEL_NAMES:
            if name not in table:
                raise AircraftProfileError(
                    f"{origin}: {section}.{name}: missing (a tricycle gear needs "
                    "[gear.nose], [gear.left] and [gear.right])"
                )
            sub = _sub_table(origin, f"{section}.{name}", table[name])
            wheels[name] = Wheel.from_table(
                origin, f"{section}.{name}", sub, references, provenance
            )
        points: list[tuple[str, ContactPoint]] = []
        structure = _sub_table(origin, f"{section}.structure", table.get("structure", {}))
        if len(structure) > MAX_STRUCTURE_POINTS:
            raise AircraftProfileError(
                f"{origin}: {section}.structure: at most {MAX_STRUCTURE_POINTS} points"
            )
        for name, point in structure.items():
            where = f"{section}.structure.{name}"
            sub = _sub_table(origin, where, point)
            parsed = ContactPoint.from_table(origin, where, sub, references, provenance)
            points.append((name, parsed))
        gear = cls(
            nose=wheels["nose"],
            left=wheels["left"],
            right=wheels["right"],
            structure=tuple(points),
            **limits,
        )
        gear.validate(f"{origin}: {section}")
        return gear

    def validate(self, where: str) -> None:
        """A tricycle around the CG (nose ahead, mains behind and either side), limit > 0."""
        if not self.present:
            return
        if not 0.0 < self.heavy_sink_rate <= self.max_sink_rate:
            raise AircraftProfileError(f"{where}.heavy_sink_rate: must be > 0 and <= max_sink_rate")
        nose, left, right = self.wheels
        if nose.x <= 0.0:
            raise AircraftProfileError(f"{where}.nose.x: the nose wheel must be ahead of the CG")
        for name, wheel in (("left", left), ("right", right)):
            if wheel.x >= 0.0:
                raise AircraftProfileError(f"{where}.{name}.x: a main wheel must be behind the CG")
        if left.y >= 0.0:
            raise AircraftProfileError(f"{where}.left.y: the left wheel must be at y < 0")
        if right.y <= 0.0:
            raise AircraftProfileError(f"{where}.right.y: the right wheel must be at y > 0")

    def pack_into(self, a: np.ndarray) -> None:
        """Write the gear block of the aircraft vector (G_* offsets)."""
        block = a[A_GEAR_BLOCK : A_GEAR_BLOCK + GEAR_BLOCK_SIZE]
        block[:] = 0.0
        if not self.present:
            return
        block[G_PRESENT] = 1.0
        block[G_MAX_SINK_RATE] = self.max_sink_rate
        block[G_HEAVY_SINK_RATE] = self.heavy_sink_rate
        block[G_N_STRUCTURE] = float(len(self.structure))
        for i, wheel in enumerate(self.wheels):
            wheel.pack_at(block, G_WHEELS + i * WHEEL_SIZE)
        for i, (_, point) in enumerate(self.structure):
            slot = G_STRUCTURE + i * POINT_SIZE
            block[slot : slot + POINT_SIZE] = (point.x, point.y, point.z)

    def rows(self) -> list[tuple[str, float]]:
        """(field, SI value) pairs for display, e.g. ("nose.stiffness", 26269.0)."""
        if not self.present:
            return []
        out: list[tuple[str, float]] = [
            ("heavy_sink_rate", self.heavy_sink_rate),
            ("max_sink_rate", self.max_sink_rate),
        ]
        for name, wheel in zip(WHEEL_NAMES, self.wheels, strict=True):
            out += [(f"{name}.{f.name}", float(getattr(wheel, f.name))) for f in fields(wheel)]
        for name, point in self.structure:
            out += [(f"structure.{name}.{k}", v) for k, v in point.rows()]
        return out
