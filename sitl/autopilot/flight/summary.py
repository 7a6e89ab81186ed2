"""The figures of a flight, measured from its log: tracking, altitude, airspeed, estimator.

``summarize(log, events)`` gives a ``FlightSummary`` (SI units; NaN where there was
nothing to measure): the mission items reached, the straight legs after capture
(true and estimated cross-track), the altitude and airspeed errors against the
autopilot's commands, the largest angle of attack, and the estimator's attitude,
heading and position errors against the truth.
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
    C_HEADING_ERR,
    C_LEG,
    C_MODE,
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


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else math.nan


def _max_abs(x: np.ndarray) -> float:
    return float(np.max(np.abs(x))) if len(x) else math.nan


def legs_after_capture(log: np.ndarray) -> dict[int, np.ndarray]:
    """Per straight-leg item: its AUTO rows from capture to the waypoint.

    Capture: CAPTURE_* on the autopilot's own cross-track and L1 angle; a leg never
    captured is absent.
    """
    legs = {}
    auto = log[(log[:, C_MODE] == Mode.AUTO) & (log[:, C_LEG] == 1.0)]
    for seq in sorted({int(s) for s in auto[:, C_SEQ] if s >= 0}):
        leg = auto[auto[:, C_SEQ] == seq]
        captured = (np.abs(leg[:, C_XTRACK]) < CAPTURE_CROSS_TRACK_M) & (
            np.abs(leg[:, C_NU]) < CAPTURE_NU_RAD
        )
        if captured.any():
            legs[seq] = leg[int(np.argmax(captured)) :]
    return legs


def summarize(
    log: np.ndarray,
    events: Sequence[AutopilotEvent],
    crashed: bool = False,
    hold_from_s: float = DEFAULT_HOLD_FROM_S,
    t_range: tuple[float, float] = (-math.inf, math.inf),
) -> FlightSummary:
    """The figures of a log (FlightSummary).

    The leg, altitude and airspeed figures within ``t_range`` [s] only; the
    estimator's over the whole active flight.
    """
    t0, t1 = t_range
    window = log[(log[:, C_T] >= t0) & (log[:, C_T] < t1)]
    legs = legs_after_capture(window)
    all_leg_seqs = sorted(
        {int(s) for s in window[(window[:, C_LEG] == 1.0) & (window[:, C_SEQ] >= 0), C_SEQ]}
    )
    figures = tuple(
        LegFigures(
            seq=seq,
            captured_at_s=float(rows[0, C_T]),
            tracked_s=float(rows[-1, C_T] - rows[0, C_T]),
            rms_m=_rms(rows[:, C_XTRACK_TRUE]),
            max_m=_max_abs(rows[:, C_XTRACK_TRUE]),
            rms_estimated_m=_rms(rows[:, C_XTRACK]),
        )
        for seq, rows in legs.items()
    )
    tracked = np.concatenate([rows[:, C_XTRACK_TRUE] for rows in legs.values()] or [np.zeros(0)])
    active = log[log[:, C_ACTIVE] == 1.0]
    start = active[0, C_T] if len(active) else math.inf
    held = window[(window[:, C_ACTIVE] == 1.0) & (window[:, C_T] >= start + hold_from_s)]
    held = held[held[:, C_SEQ] != -2]  # (every row with a target; stick modes carry -2)
    alt_err = held[:, C_ALT] - held[:, C_ALT_CMD]
    speed_err = held[:, C_TAS] - held[:, C_TAS_CMD]
    reached = [e for e in events if e.kind == "reached"]
    return FlightSummary(
        reached=tuple(int(e.seq) for e in reached if e.seq is not None),
        reached_distance_m=tuple(float(e.numbers.get("distance_m", math.nan)) for e in reached),
        missed=tuple(
            -1 if e.seq is None else int(e.seq) for e in events if e.kind in ("passed", "warning")
        ),
        legs=figures,
        uncaptured_legs=tuple(s for s in all_leg_seqs if s not in legs),
        cross_track_rms_m=_rms(tracked),
        cross_track_max_m=_max_abs(tracked),
        alt_error_max_m=_max_abs(alt_err),
        alt_error_rms_m=_rms(alt_err),
        airspeed_error_max_mps=_max_abs(speed_err),
        airspeed_error_rms_mps=_rms(speed_err),
        alpha_max_rad=float(np.max(log[:, C_ALPHA])) if len(log) else math.nan,
        attitude_error_rms_rad=_rms(active[:, C_ATT_ERR]),
        attitude_error_max_rad=_max_abs(active[:, C_ATT_ERR]),
        heading_error_rms_rad=_rms(active[:, C_HEADING_ERR]),
        position_error_rms_m=_rms(active[:, C_POS_ERR]),
        position_error_max_m=_max_abs(active[:, C_POS_ERR]),
        modes=tuple(e.message for e in events if e.kind == "mode"),
        crashed=crashed,
    )
