"""sitl.sensors.delay: the latency line gives the newest item old enough, as a scan would."""

from collections import deque

import numpy as np
import pytest

from sitl.sensors.delay import DelayLine


def test_delay_line_returns_the_newest_item_old_enough():
    line: DelayLine[str] = DelayLine()
    for k, item in enumerate("abcde"):
        line.push(0.1 * k, item)
    assert line.at(-1.0) == "a"
    assert line.at(0.25) == "c"
    assert line.at(0.3) == "d"
    assert len(line) == 2


def test_delay_line_search_is_the_scan_of_the_whole_line():
    line: DelayLine[int] = DelayLine()
    scan: deque[tuple[float, int]] = deque()
    rng = np.random.default_rng(6)
    t = 0.0
    for k in range(2000):
        t += float(rng.choice([0.0, 0.001, 0.004]))  # repeated stamps too
        line.push(t, k)
        scan.append((t, k))
        if k % 3 == 0:
            ask = t - float(rng.choice([0.0, 0.002, 0.05, 1.0]))
            while len(scan) > 1 and scan[1][0] <= ask + 1e-9:
                scan.popleft()
            assert line.at(ask) == scan[0][1] and len(line) == len(scan)
    with pytest.raises(LookupError):
        DelayLine().at(0.0)
