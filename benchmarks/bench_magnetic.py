"""Microseconds per call of the WMM2025 field at one point (the magnetometer's model).

One call is made first so that numba compiles the kernel (or loads it from its cache);
then the best of several rounds of calls is printed (the machines are shared and noisy).

    python benchmarks/bench_magnetic.py [--rounds 5] [--calls 200]
"""

import argparse
import math
import time

from sitl.environment.magnetic import field_ned_gauss

POINT = (35.1, -106.6, 1600.0, 2026.9)  # Albuquerque, 1600 m, late 2026


def best_call_us(rounds: int, calls: int) -> float:
    """The fastest round's mean time of one ``field_ned_gauss`` call [us]."""
    field_ned_gauss(*POINT)  # compile or load from the cache
    best_s = math.inf
    for _ in range(rounds):
        start = time.perf_counter()
        for _ in range(calls):
            field_ned_gauss(*POINT)
        best_s = min(best_s, (time.perf_counter() - start) / calls)
    return best_s * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--calls", type=int, default=200)
    args = parser.parse_args()
    us = best_call_us(args.rounds, args.calls)
    print(f"field_ned_gauss: {us:.2f} us per call (best of {args.rounds} x {args.calls})")


if __name__ == "__main__":
    main()
