"""Shared parts of the fuzz tests (tests/fuzz/): how long they run, CRC-correct frames.

How long: a few seconds each in the normal suite, deterministic (hypothesis
derandomized, the frame fuzzer's generator seeded 0). ``SITL_FUZZ_EXAMPLES=N`` runs
N examples per property (and N frames per message id in the frame fuzzer) from a
random seed, printed on failure (hypothesis prints its own; the frame fuzzer's is in
its assertion messages and set again with ``SITL_FUZZ_SEED``)::

    SITL_FUZZ_EXAMPLES=20000 pytest tests/fuzz -p no:cacheprovider

Frames: ``FrameFuzzer`` builds MAVLink 2 frames of a dialect message with random
field values (the values a decoder can trip on made likely: NaN, infinities, the
integer types' bounds, float32's largest) and a checksum that is right, so the
frame gets past the parser to the handlers: a wrong CRC tests nothing past the
parser. The framing (trailing zeros stripped, CRC-16/MCRF4XX with the message's
CRC_EXTRA) is bridge.px4.hil_codec's ``MessageLayout.frame``, checked byte for byte
against pymavlink's in tests/bridge/px4/test_hil_codec.py.
"""

import math
import os
import random
import re
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from hypothesis import HealthCheck, settings

from bridge.mavlink.dialect import mavlink
from bridge.px4.hil_codec import MessageLayout

EXAMPLES_ENV = "SITL_FUZZ_EXAMPLES"
SEED_ENV = "SITL_FUZZ_SEED"
FLOAT32_MAX = 3.4028234663852886e38
MAX_PAYLOAD_BYTES = 255  # MAVLink 2's length byte


def examples(default: int) -> int:
    """Examples per property: ``SITL_FUZZ_EXAMPLES`` if set, else ``default``."""
    value = os.environ.get(EXAMPLES_ENV)
    return int(value) if value else default


def long_run() -> bool:
    """True when ``SITL_FUZZ_EXAMPLES`` asks for a longer, randomly seeded run."""
    return bool(os.environ.get(EXAMPLES_ENV))


def fuzz_settings(default_examples: int) -> settings:
    """Hypothesis settings: derandomized in the normal suite, random in a long run."""
    return settings(
        max_examples=examples(default_examples),
        deadline=None,
        derandomize=not long_run(),
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )


def seed() -> int:
    """The frame fuzzer's seed: ``SITL_FUZZ_SEED``, else random in a long run, else 0."""
    value = os.environ.get(SEED_ENV)
    if value:
        return int(value)
    return random.SystemRandom().randrange(2**32) if long_run() else 0


# struct codes of pymavlink's unpacker formats -> (min, max) of the integer types
INTEGER_BOUNDS = {
    "b": (-(2**7), 2**7 - 1),
    "B": (0, 2**8 - 1),
    "h": (-(2**15), 2**15 - 1),
    "H": (0, 2**16 - 1),
    "i": (-(2**31), 2**31 - 1),
    "I": (0, 2**32 - 1),
    "q": (-(2**63), 2**63 - 1),
    "Q": (0, 2**64 - 1),
}
FLOAT_EDGES = (
    0.0,
    -0.0,
    1.0,
    -1.0,
    math.nan,
    math.inf,
    -math.inf,
    FLOAT32_MAX,
    -FLOAT32_MAX,
    1e-45,  # float32's smallest subnormal
    1e7,
    -1e7,
)
FORMAT_TOKEN = re.compile(r"(\d*)([a-zA-Z])")  # count and struct code of one field
# How often [0, 1] a value is an edge (FLOAT_EDGES, the integer bounds), and how
# often a payload is cut short or runs long; the decades random floats span
FLOAT_EDGE_RATE = 0.5
INTEGER_EDGE_RATE = 0.4
CUT_RATE = 0.1
LONG_RATE = 0.05
FLOAT_DECADES = (-3.0, 38.0)  # up to float32's largest

FieldPick = Callable[[random.Random], Any]


class FrameFuzzer:
    """Random CRC-correct MAVLink 2 frames of dialect messages (module docstring).

    ``picks`` chooses some fields' values by name (``target_system``, ``command``,
    ``param_id``...), each a function of the generator; a pick's value is used with
    probability ``pick_rate``, random values the rest.
    """

    def __init__(
        self,
        rng: random.Random,
        system: int = 255,
        component: int = 190,
        picks: Mapping[str, FieldPick] | None = None,
        pick_rate: float = 0.5,
    ) -> None:
        """Frames from ``system``/``component``, values from ``rng``."""
        self.rng = rng
        self.system = system
        self.component = component
        self.picks = dict(picks or {})
        self.pick_rate = pick_rate
        self.seq = 0
        self._layouts: dict[int, tuple[MessageLayout, list[tuple[str, int, str]]]] = {}

    def _layout(self, msgid: int) -> tuple[MessageLayout, list[tuple[str, int, str]]]:
        entry = self._layouts.get(msgid)
        if entry is None:
            cls = mavlink.mavlink_map[msgid]
            tokens = FORMAT_TOKEN.findall(cls.unpacker.format)
            fields = [
                (name, int(count or 1), code)
                for name, (count, code) in zip(cls.ordered_fieldnames, tokens, strict=True)
            ]
            entry = self._layouts[msgid] = (MessageLayout(cls), fields)
        return entry

    def _number(self, code: str) -> Any:
        rng = self.rng
        if code in "fd":
            if rng.random() < FLOAT_EDGE_RATE:
                return rng.choice(FLOAT_EDGES)
            return rng.uniform(-1.0, 1.0) * 10.0 ** rng.uniform(*FLOAT_DECADES)
        low, high = INTEGER_BOUNDS[code]
        if rng.random() < INTEGER_EDGE_RATE:
            return rng.choice((low, high, 0, 1, min(high, 2), max(low, -1)))
        return rng.randint(low, high)

    def values(self, msgid: int) -> list[Any]:
        """Random payload values of message ``msgid`` in wire order (arrays spread)."""
        _, fields = self._layout(msgid)
        rng = self.rng
        out: list[Any] = []
        for name, count, code in fields:
            pick = self.picks.get(name)
            if code == "s":
                if pick is not None and rng.random() < self.pick_rate:
                    out.append(bytes(pick(rng))[:count])
                else:
                    out.append(rng.randbytes(rng.randint(0, count)))
                continue
            for _ in range(count):
                if pick is not None and count == 1 and rng.random() < self.pick_rate:
                    out.append(pick(rng))
                else:
                    out.append(self._number(code))
        return out

    def payload(self, msgid: int) -> bytes:
        """A random payload: the packed values, sometimes cut short or run long.

        MAVLink 2 parsers put back the zeros a short payload lacks; a long one (up to
        the 255 bytes the length byte allows) carries bytes no field has.
        """
        layout, _ = self._layout(msgid)
        packed = layout.payload.pack(*self.values(msgid))
        roll = self.rng.random()
        if roll < CUT_RATE:
            return packed[: self.rng.randint(1, len(packed))]
        if roll < CUT_RATE + LONG_RATE:
            room = MAX_PAYLOAD_BYTES - len(packed)
            return packed + self.rng.randbytes(self.rng.randint(0, room))
        return packed

    def frame(self, msgid: int, payload: bytes | None = None) -> bytes:
        """One unsigned MAVLink 2 frame of ``msgid`` with a right checksum."""
        layout, _ = self._layout(msgid)
        if payload is None:
            payload = self.payload(msgid)
        frame = layout.frame(payload, self.seq, self.system, self.component)
        self.seq = (self.seq + 1) % 256
        return frame


def one_of(options: Sequence[Any]) -> FieldPick:
    """A pick among ``options``."""
    return lambda rng: rng.choice(options)
