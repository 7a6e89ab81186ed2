"""The in-process loop's fused fast paths give the bits of the readable steps they replace.

The log row's _truth_angles (quaternion_to_euler and wrap_pi in one call) against the
calls it stands for, on seeded random inputs.
Equality is to the bit (float.hex), not within a tolerance. The flights themselves
(same seed, same log to the bit) are checked by
tests/sitl/autopilot/flight/test_flight_rates.py and the golden tlog
(tests/bridge/recording/test_replay.py).
"""

import math
import random

from sitl import frames
from sitl.autopilot.flight.log import _truth_angles

SEED = 3
N_CASES = 3000  # per test: a second or so each


def bits(values) -> list[str]:
    """Every float of a (nested) tuple as its hex: equal lists are equal bits."""
    out = []
    for v in values:
        if isinstance(v, tuple):
            out.extend(bits(v))
        elif v is None or isinstance(v, bool):
            out.append(repr(v))
        else:
            out.append(float(v).hex())
    return out


def random_quaternion(rng: random.Random) -> tuple[float, float, float, float]:
    q = [rng.gauss(0.0, 1.0) for _ in range(4)]
    if rng.random() < 0.1:  # near the vertical: pitch close to +-90 deg
        q = [1.0, 0.0, rng.choice((1.0, -1.0)) * (1.0 + rng.gauss(0.0, 1e-9)), 0.0]
    size = math.sqrt(sum(x * x for x in q))
    return tuple(x / size for x in q)  # type: ignore[return-value]


def test_truth_angles_are_quaternion_to_euler_and_wrap_pi_to_the_bit():
    rng = random.Random(SEED)
    for _ in range(N_CASES):
        q = random_quaternion(rng)
        heading_est = rng.uniform(-4.0, 4.0)
        roll, pitch, heading = frames.quaternion_to_euler(*q)
        expected = (roll, pitch, heading, frames.wrap_pi(heading_est - heading))
        assert bits(_truth_angles(*q, heading_est)) == bits(expected)
