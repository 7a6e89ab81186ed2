"""Sensor readings to CSV: one row per scalar, so every sensor fits one header.

    t_s,sensor,quantity,value
    0.004,AccelReading,specific_force_body_mps2[0],0.312

Vector fields are numbered ([0], [1], [2]: body x, y, z or north, east, down, as the
reading's field name says); enums write their name, None an empty value.
"""

import csv
from dataclasses import fields
from enum import Enum
from typing import IO, Any

CSV_HEADER = ("t_s", "sensor", "quantity", "value")


def flatten(reading: Any) -> list[tuple[str, Any]]:
    """(quantity, value) pairs of a reading dataclass, ``time_s`` left out."""
    pairs: list[tuple[str, Any]] = []
    for f in fields(reading):
        if f.name == "time_s":
            continue
        value = getattr(reading, f.name)
        if isinstance(value, tuple):
            pairs += [(f"{f.name}[{i}]", v) for i, v in enumerate(value)]
        elif isinstance(value, Enum):
            pairs.append((f.name, value.name))
        else:
            pairs.append((f.name, "" if value is None else value))
    return pairs


class SensorCsvWriter:
    """Writes every reading it is given, in order, to an open text file."""

    def __init__(self, handle: IO[str]) -> None:
        """Write the header to ``handle`` (opened with newline="")."""
        self._writer = csv.writer(handle)
        self._writer.writerow(CSV_HEADER)
        self.rows = 0

    def write(self, readings: list[Any]) -> None:
        """One row per scalar of each reading."""
        for reading in readings:
            name = type(reading).__name__
            for quantity, value in flatten(reading):
                self._writer.writerow((repr(reading.time_s), name, quantity, value))
                self.rows += 1
