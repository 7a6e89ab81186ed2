"""The flight log as it is kept: bounded memory whatever the length, the same figures.

FlightHistory keeps a bounded window of rows and folds every row into FlightFigures'
running sums (issue 13, defect 7: the whole log used to stay in memory and was
copied into arrays for the summary). Checked against the array computation the
summary used to be (``reference_summary``, kept here as the reference): the same
figures to within 1e-12 relative however the rows are split into blocks; the
memory a loop holds does not grow with the steps it flies; every row reaches the
sink (the .npy file) once, in order.
"""

import math
import tracemalloc
from dataclasses import asdict

import numpy as np
import pytest

from sitl.autopilot.flight.history import DEFAULT_KEEP_ROWS, FOLD_ROWS, FlightHistory, NpyLogWriter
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
    LOG_COLUMNS,
)
from sitl.autopilot.flight.loop import FlightLoop
from sitl.autopilot.flight.summary import (
    CAPTURE_CROSS_TRACK_M,
    CAPTURE_NU_RAD,
    ExactSum,
    FlightFigures,
    FlightSummary,
    LegFigures,
    summarize,
)
from sitl.autopilot.mission.executor import MissionItem
from sitl.autopilot.modes import Mode
from sitl.autopilot.status import AutopilotEvent
from sitl.environment.conditions import Environment
from sitl.environment.wind import SteadyWind
from sitl.geodesy import LocalFrame
from sitl.profile.aircraft import load_aircraft
from sitl.sim.simulation import SITL_DT_S
from sitl.sim.trim import trim
from sitl.sim.world import WorldConfig

HOME = LocalFrame(35.1452, -106.7953, 1779.0)  # KAEG
RELATIVE = 1e-12  # exact sums against numpy's pairwise mean: the last bits only


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else math.nan


def _max_abs(x: np.ndarray) -> float:
    return float(np.max(np.abs(x))) if len(x) else math.nan


def reference_summary(log: np.ndarray, events, hold_from_s: float = 1.0) -> FlightSummary:
    """The summary as the whole-log array computation (before issue 13) gave it."""
    legs = {}
    auto = log[(log[:, C_MODE] == Mode.AUTO) & (log[:, C_LEG] == 1.0)]
    for seq in sorted({int(s) for s in auto[:, C_SEQ] if s >= 0}):
        leg = auto[auto[:, C_SEQ] == seq]
        captured = (np.abs(leg[:, C_XTRACK]) < CAPTURE_CROSS_TRACK_M) & (
            np.abs(leg[:, C_NU]) < CAPTURE_NU_RAD
        )
        if captured.any():
            legs[seq] = leg[int(np.argmax(captured)) :]
    all_leg_seqs = sorted(
        {int(s) for s in log[(log[:, C_LEG] == 1.0) & (log[:, C_SEQ] >= 0), C_SEQ]}
    )
    tracked = np.concatenate([r[:, C_XTRACK_TRUE] for r in legs.values()] or [np.zeros(0)])
    active = log[log[:, C_ACTIVE] == 1.0]
    start = active[0, C_T] if len(active) else math.inf
    held = log[(log[:, C_ACTIVE] == 1.0) & (log[:, C_T] >= start + hold_from_s)]
    held = held[held[:, C_SEQ] != -2]
    alt_err = held[:, C_ALT] - held[:, C_ALT_CMD]
    speed_err = held[:, C_TAS] - held[:, C_TAS_CMD]
    reached = [e for e in events if e.kind == "reached"]
    return FlightSummary(
        reached=tuple(int(e.seq) for e in reached if e.seq is not None),
        reached_distance_m=tuple(float(e.numbers.get("distance_m", math.nan)) for e in reached),
        missed=tuple(
            -1 if e.seq is None else int(e.seq) for e in events if e.kind in ("passed", "warning")
        ),
        legs=tuple(
            LegFigures(
                seq=seq,
                captured_at_s=float(r[0, C_T]),
                tracked_s=float(r[-1, C_T] - r[0, C_T]),
                rms_m=_rms(r[:, C_XTRACK_TRUE]),
                max_m=_max_abs(r[:, C_XTRACK_TRUE]),
                rms_estimated_m=_rms(r[:, C_XTRACK]),
            )
            for seq, r in legs.items()
        ),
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
        crashed=False,
    )


def reference_distance_m(log: np.ndarray) -> float:
    ne = log[:, [C_NORTH, C_EAST]]
    ne = ne[np.isfinite(ne).all(axis=1)]
    return float(np.sum(np.hypot(*np.diff(ne, axis=0).T))) if len(ne) >= 2 else 0.0


def assert_close(got, want, path="summary"):
    """Equal structures; floats to RELATIVE (NaN where NaN)."""
    if isinstance(want, dict):
        assert got.keys() == want.keys(), path
        for k in want:
            assert_close(got[k], want[k], f"{path}.{k}")
    elif isinstance(want, (list, tuple)):
        assert len(got) == len(want), path
        for i, (g, w) in enumerate(zip(got, want, strict=True)):
            assert_close(g, w, f"{path}[{i}]")
    elif isinstance(want, float):
        if math.isnan(want):
            assert math.isnan(got), path
        else:
            assert got == pytest.approx(want, rel=RELATIVE, abs=0.0), path
    else:
        assert got == want, path


def synthetic_log(n: int, seed: int, nan_every: int = 0) -> np.ndarray:
    """Rows that exercise every branch of the figures: modes, legs revisited, NaNs."""
    rng = np.random.default_rng(seed)
    log = rng.normal(0.0, 3.0, (n, LOG_COLUMNS))
    log[:, C_T] = np.arange(n) * 0.04
    log[:, C_ACTIVE] = (log[:, C_T] >= 2.0).astype(float)
    segment = np.arange(n) // 97  # targets change every 97 rows, legs come back
    log[:, C_SEQ] = (segment % 7) - 2.0  # -2 (no target), -1, 0..4
    log[:, C_LEG] = (segment % 3 != 2).astype(float)
    log[:, C_MODE] = np.where(segment % 5 == 4, float(Mode.RTL), float(Mode.AUTO))
    log[:, C_NU] = rng.normal(0.0, 0.05, n)
    log[:, C_XTRACK] = log[:, C_XTRACK] * np.exp(-((np.arange(n) % 97) / 30.0)) * 3.0
    log[:, C_NORTH] = np.cumsum(rng.normal(0.0, 2.0, n))
    log[:, C_EAST] = np.cumsum(rng.normal(0.0, 2.0, n))
    if nan_every:
        log[::nan_every, C_NORTH] = math.nan  # (no truth in a row: skipped by the track)
        log[nan_every // 2 :: nan_every, C_POS_ERR] = math.nan
    return log


EVENTS = [
    AutopilotEvent(1.0, "mode", "mode AUTO (start)"),
    AutopilotEvent(5.0, "reached", "waypoint 0 reached", 0, {"distance_m": 90.0}),
    AutopilotEvent(6.0, "passed", "waypoint 1 passed", 1),
]


@pytest.mark.parametrize("block", [1, 7, 97, FOLD_ROWS, 10_000])
@pytest.mark.parametrize("nan_every", [0, 13])
def test_running_figures_are_the_array_figures_however_the_rows_are_split(block, nan_every):
    log = synthetic_log(6000, seed=block, nan_every=nan_every)
    figures = FlightFigures()
    for i in range(0, len(log), block):
        figures.add(log[i : i + block])
    summary = figures.summary(EVENTS)
    want = reference_summary(log, EVENTS)
    assert len(summary.legs) >= 3 and summary.uncaptured_legs == want.uncaptured_legs
    assert_close(asdict(summary), asdict(want))
    assert figures.distance_flown_m == pytest.approx(reference_distance_m(log), rel=RELATIVE)
    assert_close(asdict(summarize(log, EVENTS)), asdict(want))


def test_the_figures_of_nothing_are_nan_and_a_nan_quantity_gives_nan():
    empty = summarize(np.zeros((0, LOG_COLUMNS)), [])
    assert math.isnan(empty.alpha_max_rad) and math.isnan(empty.cross_track_rms_m)
    assert empty.legs == () and FlightFigures().distance_flown_m == 0.0
    log = synthetic_log(500, seed=1)
    log[300, C_ALPHA] = math.nan  # (a PX4 client's rows carry no angle of attack)
    figures = FlightFigures()
    figures.add(log[:200])
    figures.add(log[200:])
    assert math.isnan(figures.summary([]).alpha_max_rad)


def test_an_exact_sum_does_not_depend_on_the_order_or_the_length():
    values = np.random.default_rng(3).lognormal(0.0, 4.0, 100_000).tolist()
    one, parts = ExactSum(), ExactSum()
    one.add(values)
    for i in range(0, len(values), 333):
        parts.add(values[::-1][i : i + 333])
    assert one.value == parts.value == math.fsum(values)
    big = ExactSum()
    big.add([1e308, 1e308])  # (overflow: inf, as float addition)
    assert big.value == math.inf
    big.add([-math.inf])
    assert math.isnan(big.value)


def test_a_history_holds_a_bounded_window_however_many_rows_it_takes():
    history = FlightHistory()
    row = list(synthetic_log(1, seed=0)[0])
    for i in range(3 * (DEFAULT_KEEP_ROWS + FOLD_ROWS)):
        row[C_T] = i * 0.04
        history.append(row)
        assert history.kept <= DEFAULT_KEEP_ROWS + FOLD_ROWS
    rows = history.rows()
    assert history.count == 3 * (DEFAULT_KEEP_ROWS + FOLD_ROWS)
    assert len(rows) >= DEFAULT_KEEP_ROWS  # the most recent, in order, none missing
    assert rows[-1, C_T] == (history.count - 1) * 0.04
    assert np.allclose(np.diff(rows[:, C_T]), 0.04)
    history.flush()
    assert history.figures.rows == history.count  # every row measured, once


def test_a_history_does_not_grow_in_memory_with_the_rows():
    history = FlightHistory(keep_rows=2000)
    rows = synthetic_log(4 * FOLD_ROWS, seed=2).tolist()

    def feed(times: int) -> None:
        for _ in range(times):
            for row in rows:
                history.append(row)

    feed(2)  # past the window: from here on the memory is what it will stay
    tracemalloc.start()
    try:
        feed(1)
        before = tracemalloc.get_traced_memory()[0]
        feed(8)  # 32k rows more: 8.6 MB if they stayed
        grown = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    assert grown < 64_000  # bytes: a few legs' and floats' worth, no rows


def air_config(wind_mps: float = 0.0) -> WorldConfig:
    """The C172 trimmed at 50 m/s, 300 m over HOME (as test_flight_rates)."""
    c172 = load_aircraft("c172")
    cruise = trim(
        c172,
        Environment(),
        alt_m=HOME.alt_msl_m + 300.0,
        airspeed_mps=50.0,
        lat_deg=HOME.lat_deg,
        lon_deg=HOME.lon_deg,
    )
    return WorldConfig(
        aircraft=c172,
        environment=Environment(ground_alt_m=HOME.alt_msl_m),
        start=cruise.state,
        seed=5,
        steady_wind=SteadyWind(speed_mps=wind_mps),
    )


def square() -> list[MissionItem]:
    """A 1.5 km square from HOME, 300 m up (the first leg is captured within 40 s)."""
    return [
        MissionItem.waypoint(*HOME.to_geodetic(n, e), 300.0)
        for n, e in ((300.0, 0.0), (1500.0, 1500.0), (0.0, 1500.0))
    ]


def test_a_loop_keeps_its_window_streams_every_row_and_measures_all_of_them(tmp_path):
    blocks: list[np.ndarray] = []
    config = air_config(wind_mps=5.0)
    loop = FlightLoop(
        config, square(), home=HOME, record_every=1, keep_rows=100, log_sink=blocks.append
    )
    steps = round(40.0 / SITL_DT_S)  # 10,000 rows: past several folds
    while loop.steps < steps:
        assert loop.step_update(steps - loop.steps)
        assert len(loop.log()) <= 100 + FOLD_ROWS
    summary = loop.summary()  # (folds the last rows: the sink has them all)
    log = np.concatenate(blocks)
    assert len(log) == steps and np.allclose(np.diff(log[:, C_T]), SITL_DT_S)
    kept = loop.log()
    assert kept.tobytes() == log[-len(kept) :].tobytes()
    want = reference_summary(log, loop.autopilot.events)
    assert_close(asdict(summary), asdict(want))
    assert loop.history.distance_flown_m == pytest.approx(reference_distance_m(log), rel=RELATIVE)
    path = tmp_path / "log.npy"
    with NpyLogWriter(path) as writer:
        for block in blocks:
            writer.write(block)
    assert np.load(path).tobytes() == log.tobytes()


def test_a_loop_does_not_grow_in_memory_with_the_steps():
    loop = FlightLoop(air_config(), square(), home=HOME, record_every=1, keep_rows=100)
    per_second = round(1.0 / SITL_DT_S)
    while loop.steps < 8 * per_second:  # past the window and a fold
        loop.step_update()
    tracemalloc.start()
    try:
        while loop.steps < 12 * per_second:
            loop.step_update()
        before = tracemalloc.get_traced_memory()[0]
        while loop.steps < 24 * per_second:  # 3,000 rows more: 790 kB if they stayed
            loop.step_update()
        grown = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    assert grown < 100_000  # bytes


def test_distance_flown_sums_the_logged_track():
    log = np.full((4, LOG_COLUMNS), np.nan)
    log[:, C_NORTH] = [0.0, 3.0, 3.0, np.nan]
    log[:, C_EAST] = [0.0, 4.0, 10.0, np.nan]
    figures = FlightFigures()
    figures.add(log)
    assert figures.distance_flown_m == pytest.approx(11.0)
