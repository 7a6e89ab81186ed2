"""Fly a mission in-process: World -> sensors -> Estimator -> Autopilot -> World.

``fly_mission(world_config, mission)`` is the closed loop, written once. The physics
runs at its rate (250 Hz, sitl.sim.simulation.SITL_DT_S); the autopilot at its loop rate
(``params.loop_rate_hz``, 50 Hz: ArduPlane's SCHED_LOOP_RATE), which must divide
the physics rate, every ``steps_per_update`` physics steps:

    the readings sampled at the end of the last update's interval
    -> Estimator.update (or Estimate.from_truth) -> Autopilot.update(estimate, dt)
    -> World.advance(controls, steps_per_update): the controls held, one batch

The sensors are sampled once per update interval, at its end: the IMU reading is
the interval's mean body rate and specific force (an integrating IMU: delta angle
and delta velocity over the interval; World.advance), and its configured rate is
lowered to the loop rate (``integrating_imu``) so that its white noise is that of
a mean over the interval; slower sensors give a reading when one is due.

Until the estimator has a GPS home and has settled (``settle_s``) the start
controls are held (an air start, trimmed). Every ``record_every`` physics steps one
row of truth, estimate, demands and controls goes into the loop's ``history``
(the C_* columns of ``sitl.autopilot.flight.log``; sitl.autopilot.flight.history):
the summary (``FlightSummary``, ``sitl.autopilot.flight.summary``) is measured from
every row as it comes, and only the last ``keep_rows`` rows stay in memory (a loop
may run until Ctrl-C); ``fly_mission``, whose caller sets the duration, keeps the
whole flight's rows in ``FlightResult.log``. The same seed gives
the same flight, bit for bit: nothing here reads a clock except the wall time it
reports.
"""

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from sitl.autopilot.autopilot import Autopilot
from sitl.autopilot.estimator import Estimate, Estimator, EstimatorConfig
from sitl.autopilot.flight.history import DEFAULT_KEEP_ROWS, FlightHistory, RowSink
from sitl.autopilot.flight.log import C_T, log_row
from sitl.autopilot.flight.start import default_home, default_start_controls
from sitl.autopilot.flight.summary import FlightSummary
from sitl.autopilot.mission.executor import MissionItem
from sitl.autopilot.modes import Mode
from sitl.autopilot.params import AutopilotParams, params_for
from sitl.autopilot.status import AutopilotEvent
from sitl.geodesy import LocalFrame
from sitl.model.outputs import O_ALPHA
from sitl.model.state import Controls
from sitl.model.truth import Truth
from sitl.sensors import Reading
from sitl.sim.simulation import CrashError, NonFiniteStateError
from sitl.sim.world import Event, World, WorldConfig

# Held start controls until the estimator has a home and this long [s] of data.
DEFAULT_SETTLE_S = 1.0


@dataclass
class FlightResult:
    """A flown mission: the autopilot, the world, the log (C_* columns) and figures.

    ``log``: the rows the loop kept (``fly_mission``: all of them); ``summary``: of
    every row.
    """

    autopilot: Autopilot
    world: World
    log: np.ndarray
    events: list[AutopilotEvent]
    world_events: list[Event]
    summary: FlightSummary
    wall_s: float
    steps: int
    error: str | None = None  # a crash or non-finite state that ended the flight
    params: AutopilotParams | None = field(default=None, repr=False)

    def rows(self, t0: float = -math.inf, t1: float = math.inf) -> np.ndarray:
        """The log rows with t0 <= time < t1."""
        t = self.log[:, C_T]
        return self.log[(t >= t0) & (t < t1)]


def steps_per_update(params: AutopilotParams, dt_s: float) -> int:
    """Physics steps per autopilot update: the physics rate over ``params.loop_rate_hz``.

    ValueError unless the loop rate divides the physics rate (1 / ``dt_s`` [s]).
    """
    ratio = 1.0 / (dt_s * params.loop_rate_hz)
    n = round(ratio)
    if n < 1 or abs(ratio - n) > RATE_RATIO_TOLERANCE * ratio:
        raise ValueError(
            f"the autopilot's loop rate {params.loop_rate_hz:g} Hz (SCHED_LOOP_RATE) must "
            f"divide the physics rate {1.0 / dt_s:g} Hz"
        )
    return n


def integrating_imu(config: WorldConfig, rate_hz: float) -> WorldConfig:
    """``config`` with its accelerometer and gyroscope read at most at ``rate_hz`` [Hz].

    Read once per update interval, the IMU gives the interval's mean (World.advance);
    its per-reading white noise is then that of ``rate_hz`` (noise density x
    sqrt(rate), sitl.sensors.noise.white_sigma_from_density), as a real IMU's
    output at that rate. An IMU configured slower than that stays as it is.
    """
    sensors = config.sensors
    if sensors is None:
        return config
    changes = {}
    for name in ("accelerometer", "gyroscope"):
        imu = getattr(sensors, name)
        if imu is not None and imu.rate_hz > rate_hz:
            changes[name] = replace(imu, rate_hz=rate_hz)
    return replace(config, sensors=replace(sensors, **changes)) if changes else config


# The loop rate divides the physics rate within this fraction (float steps).
RATE_RATIO_TOLERANCE = 1e-6


class FlightLoop:
    """One flight: the recipe of the module docstring, stepped by its runner.

    ``step()`` advances one physics step (the autopilot updates at the steps that are
    multiples of ``steps_per_update``, the controls are held in between);
    ``step_update()`` advances to the next update (or log row) in one World call,
    the same flight bit for bit. Both return False once the flight ended.

    The runner owns the clock: ``fly_mission`` steps it with ``step_update`` as fast
    as it can; the ``sitl fly`` runner paces it and lets its services (MAVLink
    vehicle, recorder, MQTT) look at it after every step. Attributes a service reads:
    ``world``, ``autopilot``, ``estimator`` (None on truth), ``estimate`` of the
    last update (the time the controls were computed for), ``truth`` (now),
    ``controls`` being flown, ``readings`` sampled by the last step (empty between
    samplings; with ``sample_every_step`` those of every step since the last
    update), ``active``, ``steps`` (physics steps) and ``error`` (a crash or
    non-finite state ended the flight). Commands a service gives go to
    ``autopilot`` (modes, arming, missions) and ``world`` (``inject``,
    ``set_wind``); they act from the next update on.
    """

    def __init__(
        self,
        world_config: WorldConfig,
        mission: Sequence[MissionItem],
        params: AutopilotParams | None = None,
        use_truth: bool = False,
        *,
        home: LocalFrame | None = None,
        initial_controls: Controls | None = None,
        estimator_config: EstimatorConfig | None = None,
        record_every: int = 10,
        settle_s: float = DEFAULT_SETTLE_S,
        mode: Mode = Mode.AUTO,
        float32_controls: bool = False,
        sample_every_step: bool = False,
        keep_rows: int = DEFAULT_KEEP_ROWS,
        log_sink: RowSink | None = None,
    ) -> None:
        """See ``fly_mission`` for the arguments.

        ``keep_rows``: the log rows kept in memory (the last ones; ``log()``);
        ``log_sink(block)`` gets every row (FlightHistory), e.g. NpyLogWriter.write.

        ``float32_controls``: fly the controls rounded to float32, as they would come
        over MAVLink (a recorded flight then replays exactly). The loop rate is read
        here (a later change of ``params.loop_rate_hz`` needs a new loop, as
        ArduPlane's SCHED_LOOP_RATE needs a reboot).
        """
        if params is None:
            params = params_for(world_config.aircraft.name)
        if not use_truth and world_config.sensors is None:
            raise ValueError("flying on the sensors needs a world with sensors (sensors=None)")
        if record_every < 1:
            raise ValueError(f"record_every must be >= 1, got {record_every}")
        self.dt_s = world_config.simulation.dt_s
        self.steps_per_update = steps_per_update(params, self.dt_s)
        self.update_dt_s = self.steps_per_update * self.dt_s  # the autopilot's period [s]
        self.params = params
        self.home = home if home is not None else default_home(world_config)
        self.held = initial_controls or default_start_controls(world_config, params)
        self.float32_controls = float32_controls
        if float32_controls:
            self.held = self.held.float32()
        self.sample_every_step = sample_every_step
        self.world = World(
            world_config
            if sample_every_step
            else integrating_imu(world_config, params.loop_rate_hz)
        )
        self.estimator = None if use_truth else Estimator(estimator_config)
        self.autopilot = Autopilot(params, mission, self.home, mode=mode)
        self.record_every = record_every
        self.settle_s = settle_s
        self.controls = self.held
        self.active = False
        self.error: str | None = None
        self.steps = 0
        self.readings: list[Reading] = []
        self._home_ll = (self.home.lat_deg, self.home.lon_deg)
        self.estimate: Estimate = Estimate.from_truth(self.truth, self._home_ll)
        self.history = FlightHistory(keep_rows, log_sink)

    @property
    def time_s(self) -> float:
        """Simulated time [s] of the world."""
        return self.world.time_s

    @property
    def truth(self) -> Truth:
        """The world's truth now (built once per state, when asked for)."""
        return self.world.simulation.truth()

    @property
    def ended(self) -> bool:
        """True once a crash or a non-finite state ended the flight."""
        return self.error is not None

    def step(self) -> bool:
        """One physics step (an autopilot update first when one is due); False once ended."""
        return self._advance(1)

    def step_update(self, max_steps: int | None = None) -> bool:
        """To the next autopilot update or log row (at most ``max_steps``); False once ended.

        One World call for the whole stretch: the flight is that of as many ``step()``
        calls, bit for bit.
        """
        n, every, steps = self.steps_per_update, self.record_every, self.steps
        k = min(n - steps % n, every - steps % every)
        if max_steps is not None:
            k = max(1, min(k, max_steps))
        return self._advance(k)

    def _advance(self, k: int) -> bool:
        """Update if due, record if due, then ``k`` physics steps (within one interval)."""
        if self.error is not None:
            return False
        steps, n = self.steps, self.steps_per_update
        if steps % n == 0:
            self._update()
        if steps % self.record_every == 0:
            self._record()
        self.steps = steps + k
        try:
            if self.sample_every_step:  # (World.step's readings, all of the interval)
                readings = [] if steps % n == 0 else self.readings
                for _ in range(k):
                    readings += self.world.step(self.controls)
                self.readings = readings
            else:
                self.readings = self.world.advance(self.controls, k, sample=self.steps % n == 0)
        except (CrashError, NonFiniteStateError) as exc:
            self.error = f"{type(exc).__name__}: {exc}"
            return False
        return True

    def _update(self) -> None:
        """Estimate now, and let the autopilot decide (once it is active)."""
        estimator = self.estimator
        if estimator is None:
            estimate = Estimate.from_truth(self.truth, self._home_ll)
            self.active = True
        else:
            estimator.update(*self.readings)
            estimate = estimator.estimate()
            if not self.active:
                self.active = estimator.home is not None and self.time_s >= self.settle_s
        self.estimate = estimate
        if self.active:
            controls = self.autopilot.update(estimate, self.update_dt_s)
            self.controls = controls.float32() if self.float32_controls else controls

    def _record(self) -> None:
        # the sensors' truth of this very state, if there is one, saves building another
        # (the row reads position, attitude and airspeed, not the IMU's quantities)
        world = self.world
        simulation = world.simulation
        truth = world.sampled_truth
        if truth is None or truth.time_s != world.time_s:
            truth = simulation.truth()
        active = self.active
        self.history.append(
            log_row(
                truth.time_s,
                active,
                self.autopilot.status if active else None,
                self.controls,
                self.home,
                truth,
                self.estimate,
                simulation.outputs().item(O_ALPHA),
            )
        )

    def log(self) -> np.ndarray:
        """The kept log rows (C_* columns; one per ``record_every`` steps).

        The last ``keep_rows`` rows or a few more (FlightHistory).
        """
        return self.history.rows()

    def summary(self) -> FlightSummary:
        """The figures of the flight so far (every row)."""
        return self.history.summary(self.autopilot.events, crashed=self.error is not None)

    def result(self, wall_s: float = math.nan) -> FlightResult:
        """The flight so far as a FlightResult (``wall_s``: the runner's wall time [s])."""
        return FlightResult(
            autopilot=self.autopilot,
            world=self.world,
            log=self.log(),
            events=self.autopilot.events,
            world_events=self.world.events,
            summary=self.summary(),
            wall_s=wall_s,
            steps=self.steps,
            error=self.error,
            params=self.params,
        )


def fly_mission(
    world_config: WorldConfig,
    mission: Sequence[MissionItem],
    params: AutopilotParams | None = None,
    use_truth: bool = False,
    duration_s: float = 600.0,
    progress: Callable[[float], None] | None = None,
    *,
    home: LocalFrame | None = None,
    initial_controls: Controls | None = None,
    estimator_config: EstimatorConfig | None = None,
    record_every: int = 10,
    settle_s: float = DEFAULT_SETTLE_S,
    mode: Mode = Mode.AUTO,
    sample_every_step: bool = False,
) -> FlightResult:
    """Fly ``mission`` for ``duration_s`` [s] of simulated time (module docstring).

    ``params`` None: ``params_for(world_config.aircraft.name)``. ``use_truth``: the
    autopilot flies on ``Estimate.from_truth`` (the sensors still run if configured);
    otherwise the world must have sensors. ``home`` None: ``default_home``.
    ``initial_controls``: held until the estimator is ready (None:
    ``default_start_controls``: brakes at rest on the field, else the params' trim
    throttle and elevator). ``progress(time_s)`` is called every simulated second.
    ``record_every``: one log row per so many steps (10: 25 Hz at 250 Hz).
    A crash or a non-finite state ends the flight early (``FlightResult.error``).
    ``FlightResult.log`` holds every row of the flight (8 bytes x LOG_COLUMNS a row,
    ``duration_s`` bounds them); a flight without an end is a FlightLoop, which keeps
    a window of rows.
    ``sample_every_step``: the sensors are read at every physics step (World.step,
    the IMU at its configured rate) and the estimator takes every reading, the
    autopilot still at its loop rate: what the autopilot sees over the PX4 HIL link
    (bridge.px4.autopilot_client); slower than the default (one World call and one
    sampling per update, the IMU integrating over the interval).
    """
    loop = FlightLoop(
        world_config,
        mission,
        params,
        use_truth,
        home=home,
        initial_controls=initial_controls,
        estimator_config=estimator_config,
        record_every=record_every,
        settle_s=settle_s,
        mode=mode,
        sample_every_step=sample_every_step,
        keep_rows=_rows_in(duration_s, world_config.simulation.dt_s, record_every),
    )
    n_steps = round(duration_s / loop.dt_s)
    steps_per_s = max(1, round(1.0 / loop.dt_s))
    next_progress = 0 if progress is not None else n_steps
    start_wall = time.perf_counter()
    while loop.steps < n_steps:
        if progress is not None and loop.steps >= next_progress:
            progress(loop.time_s)
            next_progress += steps_per_s
        if not loop.step_update(min(n_steps, next_progress) - loop.steps):
            break
    return loop.result(wall_s=time.perf_counter() - start_wall)


def _rows_in(duration_s: float, dt_s: float, record_every: int) -> int:
    """Log rows of a flight of ``duration_s`` [s] (one per ``record_every`` steps of ``dt_s``)."""
    return round(duration_s / dt_s) // record_every + 1
