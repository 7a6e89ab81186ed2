"""The machinery of aircraft profile files: numbers with units and sources.

Every number in a profile is an inline table ``{ value, unit, source[, note] }``.
A section of a profile is a frozen dataclass whose fields are declared with
``number(dimension, default, slot)``: the loader checks the unit against the
dimension, converts to SI, checks the source names an entry of [sources], and packs
the value into its slot of the aircraft vector (sitl.model.layout). Each model module
owns its section (the propulsion section lives in sitl/model/powerplant/propulsion.py, the landing
gear in sitl/profile/gear.py); sitl/profile/aircraft.py composes them.
"""

import math
from dataclasses import field, fields
from typing import Any, ClassVar, Self

import numpy as np

HORSEPOWER_W = 745.699872  # mechanical horsepower (550 ft lbf/s) in watts

# dimension -> {unit spelling: factor to SI}
UNITS: dict[str, dict[str, float]] = {
    "mass": {"kg": 1.0},
    "length": {"m": 1.0},
    "area": {"m^2": 1.0},
    "inertia": {"kg*m^2": 1.0},
    "angle": {"rad": 1.0, "deg": math.pi / 180.0},
    "per_angle": {"1/rad": 1.0, "1/deg": 180.0 / math.pi},
    "coefficient": {"-": 1.0},
    "rate": {"1/s": 1.0},
    "time": {"s": 1.0},
    "speed": {"m/s": 1.0},
    "force": {"N": 1.0},
    "power": {"W": 1.0, "hp": HORSEPOWER_W},
    "stiffness": {"N/m": 1.0},
    "damping": {"N*s/m": 1.0},
    "angular_speed": {"rad/s": 1.0, "rpm": 2.0 * math.pi / 60.0},
}


class AircraftProfileError(ValueError):
    """A profile file that cannot be used; the message names the file and the field."""


def number(dimension: str, default: float | None = None, slot: int | None = None) -> Any:
    """A profile field of a dimension, with an optional default and its packed slot."""
    if dimension not in UNITS:
        raise ValueError(f"unknown dimension {dimension!r}")
    metadata = {"dimension": dimension, "slot": slot, "required": default is None}
    return field(default=0.0 if default is None else default, metadata=metadata)


def parse_number(where: str, entry: Any, dimension: str, references: set[str]) -> float:
    """SI value of one ``{value, unit, source}`` entry; ``where`` names it in errors."""
    if not isinstance(entry, dict):
        raise AircraftProfileError(f"{where}: expected {{ value, unit, source }}, got {entry!r}")
    unknown = set(entry) - {"value", "unit", "source", "note"}
    if unknown:
        raise AircraftProfileError(f"{where}: unknown keys {sorted(unknown)}")
    for key in ("value", "unit", "source"):
        if key not in entry:
            raise AircraftProfileError(f"{where}: missing {key!r}")
    value = entry["value"]
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise AircraftProfileError(f"{where}: value must be a finite number, got {value!r}")
    units = UNITS[dimension]
    if entry["unit"] not in units:
        raise AircraftProfileError(
            f"{where}: unit {entry['unit']!r} is not a {dimension} (use one of {sorted(units)})"
        )
    if entry["source"] not in references:
        raise AircraftProfileError(
            f"{where}: source {entry['source']!r} is not in [sources] ({sorted(references)})"
        )
    return float(value) * units[entry["unit"]]


def array_section(
    where: str,
    section: str,
    table: Any,
    key: str,
    references: set[str],
    provenance: dict[str, str],
) -> list[Any] | None:
    """The array of tables ``key`` of ``section`` (None: not given: the default).

    ``where``: the section's place for errors (the file and the section).

    The section may hold only ``key`` and a ``source`` (a name of ``[sources]``, recorded
    in ``provenance`` as the array's). AircraftProfileError naming the field otherwise.
    """
    if not isinstance(table, dict):
        raise AircraftProfileError(f"{where}: expected a table")
    unknown = set(table) - {key, "source"}
    if unknown:
        raise AircraftProfileError(f"{where}.{sorted(unknown)[0]}: unknown field")
    if key not in table:
        return None
    if "source" in table:
        if table["source"] not in references:
            raise AircraftProfileError(f"{where}.source: not in [sources]")
        provenance[f"{section}.{key}"] = table["source"]
    raw = table[key]
    if not isinstance(raw, list):
        raise AircraftProfileError(f"{where}.{key}: expected an array of tables")
    return raw


class ScalarSection:
    """Mixin for a profile section made of ``number`` fields (a frozen dataclass).

    Subclasses may override ``validate`` to refuse physically meaningless values.
    """

    optional: ClassVar[bool] = False  # may the whole section be left out?

    @classmethod
    def from_table(
        cls, origin: str, section: str, table: Any, references: set[str], provenance: dict[str, str]
    ) -> Self:
        """Parse a TOML table; ``provenance`` collects "section.field" -> source key."""
        where = f"{origin}: {section}"
        if not isinstance(table, dict):
            raise AircraftProfileError(f"{where}: expected a table")
        known = {f.name: f for f in fields(cls)}  # type: ignore[arg-type]
        unknown = set(table) - set(known)
        if unknown:
            raise AircraftProfileError(f"{where}.{sorted(unknown)[0]}: unknown field")
        values: dict[str, float] = {}
        for name, f in known.items():
            if name not in table:
                if f.metadata["required"]:
                    raise AircraftProfileError(f"{where}.{name}: missing (required)")
                continue
            values[name] = parse_number(
                f"{where}.{name}", table[name], f.metadata["dimension"], references
            )
            provenance[f"{section}.{name}"] = table[name]["source"]
        section_value = cls(**values)
        section_value.validate(f"{origin}: {section}")
        return section_value

    def validate(self, where: str) -> None:
        """Refuse values that make the model meaningless (AircraftProfileError)."""

    def pack_into(self, a: np.ndarray) -> None:
        """Write every field into its slot of the aircraft vector."""
        for f in fields(self):  # type: ignore[arg-type]
            if f.metadata.get("slot") is not None:
                a[f.metadata["slot"]] = getattr(self, f.name)

    def rows(self) -> list[tuple[str, float]]:
        """(field, SI value) pairs for display."""
        return [(f.name, float(getattr(self, f.name))) for f in fields(self)]  # type: ignore[arg-type]
