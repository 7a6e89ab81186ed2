"""argparse types the ``sitl`` commands share."""

import argparse


def positive_int(text: str) -> int:
    """An integer of 1 or more (argparse type: a clear error otherwise)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value
