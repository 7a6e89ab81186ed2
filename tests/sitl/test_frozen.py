"""sitl.frozen builds the objects the frozen dataclasses' own __init__ builds."""

import pickle
from dataclasses import FrozenInstanceError, astuple, dataclass, field, fields, replace

import numpy as np
import pytest

from sitl import frozen
from sitl.model.state import Controls
from sitl.sensors import AccelReading
from sitl.sensors.gps import GpsReading


@dataclass(frozen=True)
class DataclassControls:
    """Controls as the frozen dataclass's own __init__ builds them (the reference)."""

    aileron: float = 0.0
    elevator: float = 0.0
    rudder: float = 0.0
    throttle: float = 0.0
    brake: float = 0.0


def test_controls_build_as_the_frozen_dataclass_does():
    assert [(f.name, f.default) for f in fields(Controls)] == [
        (f.name, f.default) for f in fields(DataclassControls)
    ]
    make = frozen.constructor(Controls)
    for args, kwargs in [((), {}), ((0.1, -0.2, 0.3, 0.4), {}), ((), {"brake": 1, "rudder": -1.0})]:
        ref = DataclassControls(*args, **kwargs)
        for mine in (Controls(*args, **kwargs), make(*args, **kwargs)):
            assert type(mine) is Controls
            assert astuple(mine) == astuple(ref)
            assert [type(v) for v in astuple(mine)] == [type(v) for v in astuple(ref)]
            assert list(vars(mine).items()) == list(vars(ref).items())
            assert repr(mine) == repr(ref).replace("DataclassControls", "Controls")
            assert hash(mine) == hash(ref)
            assert mine == Controls(*astuple(ref)) and mine != ref  # (another class)
            assert pickle.loads(pickle.dumps(mine)) == mine
    c = Controls(0.1, throttle=0.7)
    assert replace(c, brake=0.5) == Controls(0.1, 0.0, 0.0, 0.7, 0.5)
    assert c.float32() == Controls(*(float(np.float32(v)) for v in astuple(c)))
    with pytest.raises(FrozenInstanceError):
        c.aileron = 0.5  # type: ignore[misc]
    with pytest.raises(TypeError):
        Controls(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # type: ignore[call-arg]


def test_a_constructor_builds_the_slotted_dataclass_itself():
    make = frozen.constructor(AccelReading)
    built, made = AccelReading(1.5, (1.0, 2.0, 3.0)), make(1.5, (1.0, 2.0, 3.0))
    assert type(made) is AccelReading and made == built and hash(made) == hash(built)
    assert repr(made) == repr(built) and astuple(made) == (1.5, (1.0, 2.0, 3.0))
    assert pickle.loads(pickle.dumps(made)) == built
    with pytest.raises(FrozenInstanceError):
        made.time_s = 2.0  # type: ignore[misc]
    names = [f.name for f in fields(GpsReading)]
    gps = GpsReading(*range(len(names)))  # type: ignore[arg-type]
    make_gps = frozen.constructor(GpsReading)
    by_name = {name: k for k, name in enumerate(names)}
    assert make_gps(*range(len(names))) == gps == make_gps(**by_name)
    with pytest.raises(TypeError):
        make_gps(1.0)  # every field without a default, as the dataclass wants them


def test_direct_init_keeps_the_signature_and_defaults_of_a_slotted_class():
    @frozen.direct_init
    @dataclass(frozen=True, slots=True)
    class Pair:
        first: float
        second: float = 2.0

    assert Pair(1.0) == Pair(first=1.0, second=2.0)
    assert repr(Pair(1.0, 3.0)).endswith("Pair(first=1.0, second=3.0)")
    assert astuple(Pair(second=4.0, first=1.0)) == (1.0, 4.0)
    with pytest.raises(TypeError):
        Pair()  # type: ignore[call-arg]
    with pytest.raises(FrozenInstanceError):
        Pair(1.0).first = 2.0  # type: ignore[misc]


def test_classes_it_cannot_build_are_refused():
    @dataclass
    class Mutable:
        value: float

    @dataclass(frozen=True)
    class Checked:
        value: float

        def __post_init__(self) -> None:
            pass

    @dataclass(frozen=True)
    class Factory:
        values: list[float] = field(default_factory=list)

    for cls in (Mutable, Checked, Factory, tuple):
        with pytest.raises(TypeError):
            frozen.constructor(cls)
        with pytest.raises(TypeError):
            frozen.direct_init(cls)
