"""JSON from outside (mission plans, sensor configurations, broker commands), read safely.

``json.loads`` lets two inputs escape as errors that are not ``ValueError``: an integer
too large for a float (it parses, then ``float()`` raises ``OverflowError`` wherever the
number is used) and brackets nested deeper than the interpreter's recursion limit
(``RecursionError``). ``loads`` turns both into ``JsonInputError`` (a ``ValueError``), so
a reader of untrusted JSON has one error to catch. A neutral module that imports
nothing of sitl, so that every package (and bridge/) can use it.
"""

import json
import sys
from collections.abc import Callable
from typing import Any

# The largest magnitude a JSON integer may have: the largest finite float (IEEE 754
# binary64), since every reader uses its numbers as floats.
MAX_JSON_INT = int(sys.float_info.max)


class JsonInputError(ValueError):
    """JSON that cannot be read: not JSON, nested too deeply, or a number out of range."""


def _parse_int(text: str) -> int:
    """A JSON integer, refused when no float can hold it."""
    value = int(text)
    if abs(value) > MAX_JSON_INT:
        raise JsonInputError(f"integer of {len(text.lstrip('-'))} digits is beyond float range")
    return value


def loads(text: str | bytes, parse_constant: Callable[[str], Any] | None = None) -> Any:
    """The value of the JSON ``text``; JsonInputError saying why it cannot be read.

    ``parse_constant`` as ``json.loads`` (NaN, Infinity, -Infinity); None keeps them.
    A ``json.JSONDecodeError`` is passed on as it is (a ValueError with the position).
    """
    try:
        return json.loads(text, parse_int=_parse_int, parse_constant=parse_constant)
    except RecursionError:
        raise JsonInputError("nested too deeply (arrays or objects within each other)") from None
    except UnicodeDecodeError as error:
        raise JsonInputError(f"not UTF-8 text: {error}") from None


def shown(value: Any, limit: int = 40, as_json: bool = False) -> str:
    """The start of ``value``'s repr (or JSON text), for an error message (never raises)."""
    try:
        return (json.dumps(value) if as_json else repr(value))[:limit]
    except (RecursionError, ValueError, TypeError):
        return f"a {type(value).__name__} that cannot be shown"
