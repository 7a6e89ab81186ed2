"""A profile with some of its numbers replaced: design studies over an aircraft.

An override names a number of a profile file by its dotted path, the file's own
section and field names (``mass.mass``, ``aerodynamics.pitch_alpha``,
``propulsion.engine.power_max``), and gives its value with a unit as one string:
``"1000 kg"``, ``"-0.5 1/rad"``, ``"0.03 -"`` (the unit ``-`` of a coefficient may be
left out: ``"0.03"``). The profile's document is read, the entries replaced by
``{ value, unit, source }`` tables citing the override, and the result is validated
by the profile loader itself (sitl.profile.aircraft.parse_profile): the unit against
the field's dimension, the field against its section, the physics checks. So a
wrong unit or an unknown field is the same named AircraftProfileError as in a file.
"""

import copy
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from sitl.profile.aircraft import (
    AircraftProfile,
    AircraftProfileError,
    parse_profile,
    read_profile_document,
)

OVERRIDE_SOURCE = "override"  # the [sources] key the replaced numbers cite
DIMENSIONLESS_UNIT = "-"  # sitl.profile.schema.UNITS["coefficient"]


def parse_quantity(where: str, text: object) -> tuple[float, str]:
    """``"VALUE UNIT"`` (or a bare number: unit ``-``) -> (value, unit); ``where`` names it."""
    if isinstance(text, bool):
        raise AircraftProfileError(f"{where}: expected 'VALUE UNIT', got {text!r}")
    if isinstance(text, int | float):
        value, unit = float(text), DIMENSIONLESS_UNIT
    elif isinstance(text, str):
        parts = text.split(maxsplit=1)
        if not parts:
            raise AircraftProfileError(f"{where}: expected 'VALUE UNIT', got an empty string")
        try:
            value = float(parts[0])
        except ValueError:
            raise AircraftProfileError(
                f"{where}: expected 'VALUE UNIT' (e.g. '1000 kg'), got {text!r}"
            ) from None
        unit = parts[1].strip() if len(parts) > 1 else DIMENSIONLESS_UNIT
    else:
        raise AircraftProfileError(f"{where}: expected 'VALUE UNIT', got {text!r}")
    if not math.isfinite(value):
        raise AircraftProfileError(f"{where}: value must be a finite number, got {text!r}")
    return value, unit


def apply_overrides(
    origin: str, document: Mapping[str, Any], overrides: Mapping[str, object], cited: str
) -> dict[str, Any]:
    """A copy of a profile document with ``overrides`` (dotted path -> quantity) set.

    ``cited`` is what the override's source entry says (e.g. the suite file and case).
    The path must lead through tables to a number entry, or to a field of a section
    the file leaves out (the loader then checks that the field exists).
    """
    result = copy.deepcopy(dict(document))
    if not overrides:
        return result
    sources = result.get("sources")
    if isinstance(sources, dict):
        sources[OVERRIDE_SOURCE] = cited
    for path, text in overrides.items():
        where = f"{origin}: {path}"
        keys = path.split(".")
        if len(keys) < 2 or not all(keys):
            raise AircraftProfileError(f"{where}: expected SECTION.FIELD (e.g. mass.mass)")
        value, unit = parse_quantity(where, text)
        table: Any = result
        for key in keys[:-1]:
            table = table.setdefault(key, {})
            if not isinstance(table, dict):
                raise AircraftProfileError(f"{where}: {key} is not a section")
        existing = table.get(keys[-1])
        if existing is not None and not (isinstance(existing, dict) and "value" in existing):
            raise AircraftProfileError(f"{where}: not a number of the profile")
        table[keys[-1]] = {"value": value, "unit": unit, "source": OVERRIDE_SOURCE}
    return result


def load_aircraft_with(
    name_or_path: str | Path, overrides: Mapping[str, object], cited: str = "an override"
) -> AircraftProfile:
    """A profile (shipped name or file path) with ``overrides`` applied and validated."""
    name, document = read_profile_document(name_or_path)
    origin = f"{name} with overrides" if overrides else name
    return parse_profile(origin, apply_overrides(origin, document, overrides, cited))
