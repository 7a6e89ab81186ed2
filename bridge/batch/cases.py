"""A suite's cases and their names: derived from the swept settings, the same on every run.

``case_name("book-scenario", {"seed": 2, "wind": "8@270"})`` is
``book-scenario[seed=2,wind=8@270]``: the suite's name, then each matrix key with its
value in the matrix's order. Values are written as in the suite (strings as they are,
integers in decimal, floats by ``repr``: the shortest text that reads back to the same
float; a list joined with ``+``, the empty list ``none``; booleans ``true``/``false``).
"""

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

AIRCRAFT_PREFIX = "aircraft."  # a setting "aircraft.SECTION.FIELD": a profile override
EMPTY_LIST = "none"
LIST_JOIN = "+"


def value_text(value: Any) -> str:
    """One setting's value as it appears in a case name."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, list | tuple):
        return LIST_JOIN.join(value_text(v) for v in value) if value else EMPTY_LIST
    return str(value)


def case_name(suite: str, swept: Mapping[str, Any]) -> str:
    """The name of a suite's case with these swept values (module docstring)."""
    if not swept:
        return suite
    inner = ",".join(f"{key}={value_text(value)}" for key, value in swept.items())
    return f"{suite}[{inner}]"


@dataclass(frozen=True)
class Case:
    """One flight of a suite: its stable name, settings (as written) and expectations."""

    name: str
    suite: str
    settings: Mapping[str, Any]
    expect: Mapping[str, Any]
    base_dir: str  # the suite file's folder: relative paths of the settings start here
    swept: Mapping[str, Any] = field(default_factory=dict)  # the matrix values of this case

    def to_json(self) -> dict[str, Any]:
        """The case as JSON-ready data (what a worker receives)."""
        return {
            "name": self.name,
            "suite": self.suite,
            "settings": dict(self.settings),
            "expect": dict(self.expect),
            "base_dir": self.base_dir,
            "swept": dict(self.swept),
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> "Case":
        """The inverse of ``to_json``."""
        return cls(
            data["name"],
            data["suite"],
            data["settings"],
            data["expect"],
            data["base_dir"],
            data.get("swept", {}),
        )
