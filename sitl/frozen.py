"""Frozen dataclass values built by storing each field directly.

A frozen dataclass refuses attribute assignment, so the ``__init__`` that dataclasses
writes stores each field through ``object.__setattr__``. The functions here generate
(as dataclasses and namedtuple generate their own code) a function that stores each
field directly instead: with its slot's descriptor in a slotted class, in the
instance's ``__dict__`` otherwise.

- ``constructor(cls)``: a function that creates a ``cls`` from its fields, the
  ``make`` of ``make(*values) == cls(*values)`` (for values built at every step:
  the sensors' readings, the truth, the autopilot's controls);
- ``direct_init``: a class decorator that gives the class an ``__init__`` storing
  the fields so (``sitl.model.state.Controls``, which many callers build).

Both take the fields by position or by name, with the dataclass's defaults, and give
the object that the dataclass's own ``__init__`` gives (equal, with the same hash,
repr and pickle). The class must be a frozen dataclass without ``__post_init__``,
``init=False`` fields or default factories. A neutral module that imports nothing
of sitl, so that every package can use it.
"""

import dataclasses
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T")


def _generated(cls: type, name: str, create: bool) -> Callable[..., Any]:
    """``name(<fields>)`` creating a ``cls`` (``create``), else ``name(self, <fields>)``.

    Either stores each field of ``cls`` directly in the instance ``self``.
    """
    params = getattr(cls, "__dataclass_params__", None)
    if params is None or not params.frozen or hasattr(cls, "__post_init__"):
        raise TypeError(f"{cls.__name__} is not a frozen dataclass without __post_init__")
    slotted = "__slots__" in cls.__dict__
    namespace: dict[str, Any] = {"_new": object.__new__, "_cls": cls}
    parameters = [] if create else ["self"]
    lines = ["    self = _new(_cls)"] if create else []
    if not slotted:
        lines.append("    _fields = self.__dict__")
    for field in dataclasses.fields(cls):
        if not field.init or field.default_factory is not dataclasses.MISSING:
            raise TypeError(f"{cls.__name__}.{field.name}: init=False or a default factory")
        if field.default is dataclasses.MISSING:
            parameters.append(field.name)
        else:
            namespace[f"_default_{field.name}"] = field.default
            parameters.append(f"{field.name}=_default_{field.name}")
        if slotted:
            namespace[f"_set_{field.name}"] = cls.__dict__[field.name].__set__
            lines.append(f"    _set_{field.name}(self, {field.name})")
        else:
            lines.append(f"    _fields[{field.name!r}] = {field.name}")
    lines.append("    return self" if create else "    return None")
    source = f"def {name}({', '.join(parameters)}):\n" + "\n".join(lines) + "\n"
    exec(source, namespace)  # our own source, from the dataclass's field names
    function: Callable[..., Any] = namespace[name]
    return function


def constructor(cls: type[T]) -> Callable[..., T]:
    """A function that creates a ``cls`` from its fields: ``make(*values) == cls(*values)``."""
    make = _generated(cls, "make", create=True)
    make.__qualname__ = f"constructor({cls.__name__})"
    make.__doc__ = f"A {cls.__name__} of the fields given, as {cls.__name__}(...) builds it."
    return make


def direct_init(cls: type[T]) -> type[T]:
    """``cls`` with an ``__init__`` that stores the fields directly (the same signature)."""
    init = _generated(cls, "__init__", create=False)
    init.__qualname__ = f"{cls.__qualname__}.__init__"
    init.__doc__ = f"Store the fields of a {cls.__name__}."
    setattr(cls, "__init__", init)  # noqa: B010  (mypy refuses assigning a method)
    return cls
