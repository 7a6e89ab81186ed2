"""sitl.limits: the one clip, compiled and as Python, min(max(value, low), high) to the bit."""

import math
import random

import pytest

from sitl.limits import clip, clip_python


def same_bits(a: float, b: float) -> bool:
    """Equal as IEEE doubles (value and sign of zero), or both NaN."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


@pytest.mark.parametrize("clip", [clip, clip_python], ids=["kernel", "python"])
def test_clip_limits_passes_nan_and_keeps_the_sign_of_zero(clip):
    assert clip(2.0, -1.0, 1.0) == 1.0 and clip(-2.0, -1.0, 1.0) == -1.0
    assert clip(0.25, -1.0, 1.0) == 0.25 and clip(5.0, 0.0, math.inf) == 5.0
    assert math.isnan(clip(math.nan, -1.0, 1.0))
    assert same_bits(clip(-0.0, 0.0, 1.0), -0.0)  # equal to the limit: not replaced
    assert same_bits(clip(0.0, -1.0, -0.0), 0.0)
    assert clip(1.0, 2.0, 0.5) == 0.5  # crossed limits: the upper one wins


def test_clip_is_min_of_max_to_the_bit():
    # the hand-written min(max(value, low), high) it replaced, NaN and zeros included
    rng = random.Random(11)
    special = (math.nan, -0.0, 0.0, 1.0, -1.0, math.inf, -math.inf)

    def pick() -> float:
        return special[rng.randrange(len(special))] if rng.random() < 0.3 else rng.gauss(0, 2)

    for _ in range(3000):
        value, low, high = pick(), pick(), pick()
        want = min(max(value, low), high)
        assert same_bits(clip(value, low, high), want), (value, low, high)
        assert same_bits(clip_python(value, low, high), want), (value, low, high)
