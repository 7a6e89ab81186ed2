"""Cheap constructors of frozen, slotted dataclasses (the values built at every step).

A frozen dataclass's own ``__init__`` calls ``object.__setattr__`` once per field
(~0.3 us for two fields, ~1.5 us for twelve, ~4 us for the fifteen of
sitl.model.truth.Truth); the constructor made here sets the slots through their
descriptors: the same object (equal, same hash and repr) in about half the time or
less. Used for the sensors' readings (sitl.sensors) and the truth (sitl.model.truth).
A neutral module, so that both can import it without an import cycle.
"""

from collections.abc import Callable
from dataclasses import fields
from typing import Any, TypeVar

R = TypeVar("R")


def reading_factory(cls: type[R]) -> Callable[..., R]:
    """A constructor of the frozen, slotted dataclass ``cls``: ``make(*values) == cls(*values)``.

    Arguments by position or by field name, all of them (no defaults); ``cls`` must
    have no ``__post_init__``. (Generated source, as dataclasses and namedtuple
    generate theirs.)
    """
    if "__slots__" not in cls.__dict__ or hasattr(cls, "__post_init__"):
        raise TypeError(f"{cls.__name__} is not a slotted dataclass without __post_init__")
    names = [f.name for f in fields(cls)]  # type: ignore[arg-type]
    namespace: dict[str, Any] = {"_new": object.__new__, "_cls": cls}
    namespace.update({f"_set_{name}": cls.__dict__[name].__set__ for name in names})
    body = "".join(f"    _set_{name}(_reading, {name})\n" for name in names)
    source = (
        f"def make({', '.join(names)}):\n    _reading = _new(_cls)\n{body}    return _reading\n"
    )
    exec(source, namespace)  # our own source, from the dataclass's field names
    make: Callable[..., R] = namespace["make"]
    make.__qualname__ = f"reading_factory({cls.__name__})"
    make.__doc__ = f"A {cls.__name__} of the fields given, as {cls.__name__}(...) builds it."
    return make
