"""bridge.mavlink.units: one rounding and saturation rule for every integer field."""

import math

import pytest

from bridge.mavlink.units import (
    INT16_MAX,
    INT16_MIN,
    INT32_MAX,
    INT32_MIN,
    UINT16_MAX_KNOWN,
    UINT16_UNKNOWN,
    int16,
    int32,
    uint16_or_unknown,
)


@pytest.mark.parametrize(
    ("value", "expected"),
    [(0.0, 0), (1.5, 2), (2.5, 2), (-1.5, -2), (32767.4, 32767), (32767.5, INT16_MAX),
     (1e9, INT16_MAX), (-32768.6, INT16_MIN), (-1e9, INT16_MIN)],
)  # fmt: skip
def test_int16_rounds_half_to_even_and_saturates(value, expected):
    assert int16(value) == expected


def test_int32_saturates():
    assert int32(1.0e7 * 45.123456789) == 451234568
    assert int32(1e12) == INT32_MAX
    assert int32(-1e12) == INT32_MIN


@pytest.mark.parametrize("convert", [int16, int32])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_signed_fields_carry_zero_for_non_finite_values(convert, value):
    assert convert(value) == 0


@pytest.mark.parametrize(
    ("value", "expected"),
    [(None, UINT16_UNKNOWN), (math.nan, UINT16_UNKNOWN), (math.inf, UINT16_UNKNOWN),
     (-math.inf, UINT16_UNKNOWN), (-3.0, 0), (123.5, 124), (65534.4, UINT16_MAX_KNOWN),
     (1e9, UINT16_MAX_KNOWN)],
)  # fmt: skip
def test_uint16_keeps_65535_for_unknown(value, expected):
    assert uint16_or_unknown(value) == expected
