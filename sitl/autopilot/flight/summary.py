"""The figures of a flight, measured from its log: tracking, altitude, airspeed, estimator.

``FlightFigures`` takes the log's rows block by block, in time order (``add``), and
keeps running sums only: its state does not grow with the flight (one entry per
mission leg). ``summary(events)`` gives a ``FlightSummary`` at any time (SI units; NaN
where there was nothing to measure): the mission items reached, the straight legs
after capture (true and estimated cross-track), the altitude and airspeed errors
against the autopilot's commands, the largest angle of attack, and the estimator's
attitude, heading and position errors against the truth. ``summarize(log, events)``
is the same on a whole log at once.

The RMS figures sum their squares exactly (``ExactSum``: the figure does not depend on
the flight's length or how its rows were split into blocks); a NaN in a measured
quantity makes its figure NaN, as numpy's mean and max would.
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sitl.autopilot.flight.log import (
    C_ACTIVE,
    C_ALPHA,
    C_ALT,
    C_ALT_CMD,
    C_ATT_ERR,
    C_EAST,
    C_HEADING_ERR,
    C_LEG,
    C_MODE,
    C_NORTH,
    C_NU,
    C_POS_ERR,
    C_SEQ,
    C_T,
    C_TAS,
    C_TAS_CMD,
    C_XTRACK,
    C_XTRACK_TRUE,
)
from sitl.autopilot.modes import Mode
from sitl.autopilot.status import AutopilotEvent

# Capture of a straight leg (as tests/missions/test_autopilot_circuit.py): within this
# cross-track [m] and under this L1 angle [rad], i.e. on the track and along it.
CAPTURE_CROSS_TRACK_M = 5.0


CAPTURE_NU_RAD = math.radians(3.0)


# The altitude/airspeed figures skip this long [s] after the autopilot starts.
DEFAULT_HOLD_FROM_S = 1.0

# C_SEQ of a row without a target (stick modes; sitl.autopilot.flight.log.log_row).
NO_TARGET_SEQ = -2.0


@dataclass(frozen=True)
class LegFigures:
    """One straight leg after capture: true and estimated cross-track [m], length [s]."""

    seq: int
    captured_at_s: float
    tracked_s: float
    rms_m: float
    max_m: float
    rms_estimated_m: float


@dataclass(frozen=True)
class FlightSummary:
    """The figures of a flight (SI); NaN where there was nothing to measure."""

    reached: tuple[int, ...]  # mission items reached, in order
    reached_distance_m: tuple[float, ...]  # their distances at the reach event
    missed: tuple[int, ...]  # "passed" items and warnings (seq -1 without one)
    legs: tuple[LegFigures, ...]  # LEG targets captured, in order
    uncaptured_legs: tuple[int, ...]
    cross_track_rms_m: float  # all legs after capture together (truth)
    cross_track_max_m: float
    alt_error_max_m: float  # |truth - command| with a target, after hold_from_s
    alt_error_rms_m: float
    airspeed_error_max_mps: float
    airspeed_error_rms_mps: float
    alpha_max_rad: float
    attitude_error_rms_rad: float  # estimate vs truth while the autopilot flies
    attitude_error_max_rad: float
    heading_error_rms_rad: float
    position_error_rms_m: float
    position_error_max_m: float
    modes: tuple[str, ...]  # the mode-change messages
    crashed: bool


def _nan_max(a: float, b: float) -> float:
    """The larger of two values, NaN if either is NaN (numpy's max)."""
    if a != a or b != b:
        return math.nan
    return a if a >= b else b


class ExactSum:
    """A running sum of floats, kept to far better than a float's precision.

    Kept as two floats, hi + lo: the correctly rounded sum (``math.fsum``) of the
    state and the values added, and the correctly rounded residual. Each ``add`` is
    within 2^-106 of the exact sum (relative), so that a million adds stay within
    2^-86, far below a float's 2^-53: ``value`` is the correctly rounded sum of all
    the values (as one ``math.fsum`` of them) whatever their number and however they
    were split among ``add`` calls, unless the exact sum lies that close to a
    rounding boundary. Non-finite values: inf or NaN, as float addition gives.
    """

    def __init__(self) -> None:
        """The empty sum (0)."""
        self.hi = 0.0
        self.lo = 0.0

    def add(self, values: Sequence[float]) -> None:
        """Add ``values`` (any sequence of floats)."""
        terms = [self.hi, self.lo, *values]
        try:
            hi = math.fsum(terms)
        except (ValueError, OverflowError):  # (inf - inf, or a finite overflow)
            hi = sum(terms)  # (float addition: inf or NaN, as it gives)
        if not math.isfinite(hi):
            self.hi, self.lo = hi, 0.0
            return
        terms.append(-hi)
        self.hi, self.lo = hi, math.fsum(terms)

    @property
    def value(self) -> float:
        """The sum, rounded to a float."""
        return self.hi + self.lo


class SquareSums:
    """Running RMS and largest magnitude of a quantity (the rows added so far)."""

    def __init__(self) -> None:
        """Nothing measured yet (NaN figures)."""
        self.count = 0
        self.squares = ExactSum()
        self.max_abs = -math.inf

    def add(self, x: np.ndarray) -> None:
        """Add the values ``x`` (1-D array, any length)."""
        if len(x):
            self.count += len(x)
            self.squares.add(np.square(x).tolist())
            self.max_abs = _nan_max(self.max_abs, float(np.max(np.abs(x))))

    @property
    def rms(self) -> float:
        """sqrt(mean of the squares); NaN with no value."""
        return math.sqrt(self.squares.value / self.count) if self.count else math.nan

    @property
    def max(self) -> float:
        """The largest |x|; NaN with no value."""
        return self.max_abs if self.count else math.nan


class _Leg:
    """One captured straight leg's running figures."""

    def __init__(self, captured_at_s: float) -> None:
        self.captured_at_s = captured_at_s
        self.last_s = captured_at_s
        self.true = SquareSums()
        self.estimated = SquareSums()

    def figures(self, seq: int) -> LegFigures:
        return LegFigures(
            seq=seq,
            captured_at_s=self.captured_at_s,
            tracked_s=self.last_s - self.captured_at_s,
            rms_m=self.true.rms,
            max_m=self.true.max,
            rms_estimated_m=self.estimated.rms,
        )


class FlightFigures:
    """The running figures of a log, fed its rows in time order (module docstring).

    The leg, altitude and airspeed figures within ``t_range`` [s] only, the altitude
    and airspeed ones from ``hold_from_s`` [s] after the autopilot starts; the
    estimator's and the largest angle of attack over the whole (active) flight.
    A straight leg counts from its capture (CAPTURE_* on the autopilot's own
    cross-track and L1 angle, AUTO rows) on: every later AUTO row on it, to the
    waypoint; a leg never captured counts nowhere. ``distance_flown_m``: the ground
    distance along the logged truth track (north/east of home, rows with both finite).
    """

    def __init__(
        self,
        hold_from_s: float = DEFAULT_HOLD_FROM_S,
        t_range: tuple[float, float] = (-math.inf, math.inf),
    ) -> None:
        """No rows yet."""
        self.hold_from_s = hold_from_s
        self.t_range = t_range
        self.rows = 0
        self._start_s = math.inf  # the first active row's time [s]
        self._legs: dict[int, _Leg] = {}  # captured
        self._leg_seqs: set[int] = set()  # every straight leg in t_range
        self._tracked = SquareSums()  # true cross-track, every leg after capture
        self._alt = SquareSums()
        self._speed = SquareSums()
        self._attitude = SquareSums()
        self._heading = SquareSums()
        self._position = SquareSums()
        self._alpha_max = -math.inf
        self._last_ne: tuple[float, float] | None = None  # the last finite track point
        self._distance = ExactSum()

    def add(self, log: np.ndarray) -> None:
        """Add the next rows (an (n, LOG_COLUMNS) block, after the rows added before)."""
        if not len(log):
            return
        self.rows += len(log)
        self._alpha_max = _nan_max(self._alpha_max, float(np.max(log[:, C_ALPHA])))
        active = log[log[:, C_ACTIVE] == 1.0]
        if len(active) and self._start_s == math.inf:
            self._start_s = float(active[0, C_T])
        self._attitude.add(active[:, C_ATT_ERR])
        self._heading.add(active[:, C_HEADING_ERR])
        self._position.add(active[:, C_POS_ERR])
        t0, t1 = self.t_range
        window = log[(log[:, C_T] >= t0) & (log[:, C_T] < t1)]
        self._add_legs(window)
        held = window[
            (window[:, C_ACTIVE] == 1.0)
            & (window[:, C_T] >= self._start_s + self.hold_from_s)
            & (window[:, C_SEQ] != NO_TARGET_SEQ)  # (every row with a target)
        ]
        self._alt.add(held[:, C_ALT] - held[:, C_ALT_CMD])
        self._speed.add(held[:, C_TAS] - held[:, C_TAS_CMD])
        self._add_track(log)

    def _add_legs(self, window: np.ndarray) -> None:
        legs = window[(window[:, C_LEG] == 1.0) & (window[:, C_SEQ] >= 0)]
        self._leg_seqs.update(int(s) for s in np.unique(legs[:, C_SEQ]))
        auto = legs[legs[:, C_MODE] == Mode.AUTO]
        for seq in (int(s) for s in np.unique(auto[:, C_SEQ])):
            rows = auto[auto[:, C_SEQ] == seq]
            leg = self._legs.get(seq)
            if leg is None:
                captured = (np.abs(rows[:, C_XTRACK]) < CAPTURE_CROSS_TRACK_M) & (
                    np.abs(rows[:, C_NU]) < CAPTURE_NU_RAD
                )
                if not captured.any():
                    continue
                rows = rows[int(np.argmax(captured)) :]
                leg = self._legs[seq] = _Leg(float(rows[0, C_T]))
            leg.last_s = float(rows[-1, C_T])
            leg.true.add(rows[:, C_XTRACK_TRUE])
            leg.estimated.add(rows[:, C_XTRACK])
            self._tracked.add(rows[:, C_XTRACK_TRUE])

    def _add_track(self, log: np.ndarray) -> None:
        ne = log[:, [C_NORTH, C_EAST]]
        ne = ne[np.isfinite(ne).all(axis=1)]
        if not len(ne):
            return
        if self._last_ne is not None:
            ne = np.vstack((self._last_ne, ne))
        self._distance.add(np.hypot(*np.diff(ne, axis=0).T).tolist())
        self._last_ne = (float(ne[-1, 0]), float(ne[-1, 1]))

    @property
    def distance_flown_m(self) -> float:
        """Ground distance [m] along the logged truth track (0 with under two points)."""
        return self._distance.value

    def summary(self, events: Sequence[AutopilotEvent], crashed: bool = False) -> FlightSummary:
        """The FlightSummary of the rows so far and the autopilot's ``events``."""
        reached = [e for e in events if e.kind == "reached"]
        legs = sorted(self._legs.items())
        return FlightSummary(
            reached=tuple(int(e.seq) for e in reached if e.seq is not None),
            reached_distance_m=tuple(float(e.numbers.get("distance_m", math.nan)) for e in reached),
            missed=tuple(
                -1 if e.seq is None else int(e.seq)
                for e in events
                if e.kind in ("passed", "warning")
            ),
            legs=tuple(leg.figures(seq) for seq, leg in legs),
            uncaptured_legs=tuple(s for s in sorted(self._leg_seqs) if s not in self._legs),
            cross_track_rms_m=self._tracked.rms,
            cross_track_max_m=self._tracked.max,
            alt_error_max_m=self._alt.max,
            alt_error_rms_m=self._alt.rms,
            airspeed_error_max_mps=self._speed.max,
            airspeed_error_rms_mps=self._speed.rms,
            alpha_max_rad=self._alpha_max if self.rows else math.nan,
            attitude_error_rms_rad=self._attitude.rms,
            attitude_error_max_rad=self._attitude.max,
            heading_error_rms_rad=self._heading.rms,
            position_error_rms_m=self._position.rms,
            position_error_max_m=self._position.max,
            modes=tuple(e.message for e in events if e.kind == "mode"),
            crashed=crashed,
        )


def summarize(
    log: np.ndarray,
    events: Sequence[AutopilotEvent],
    crashed: bool = False,
    hold_from_s: float = DEFAULT_HOLD_FROM_S,
    t_range: tuple[float, float] = (-math.inf, math.inf),
) -> FlightSummary:
    """The figures of a whole log (FlightFigures fed it in one block)."""
    figures = FlightFigures(hold_from_s, t_range)
    figures.add(log)
    return figures.summary(events, crashed)
