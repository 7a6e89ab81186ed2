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
row of truth, estimate, demands and controls goes into ``FlightResult.log``
(columns C_* below, built by ``log_row``); the summary (``FlightSummary``) is
measured from that log. The same seed gives the same flight, bit for bit: nothing
here reads a clock except the wall time it reports.
"""

import math
import time
from array import array
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np

from sitl import frames
from sitl.autopilot.autopilot import Autopilot, AutopilotEvent, AutopilotStatus, Mode
from sitl.autopilot.estimator import Estimate, Estimator, EstimatorConfig
from sitl.autopilot.mission.executor import MissionItem, NavKind, NavTarget
from sitl.autopilot.params import AutopilotParams, params_for
from sitl.compile.jit import kernel
from sitl.environment.conditions import Environment
from sitl.geodesy import LocalFrame
from sitl.model.outputs import O_ALPHA
from sitl.model.state import Controls
from sitl.model.truth import Truth
from sitl.profile.aircraft import AircraftProfile
from sitl.sim.simulation import CrashError, NonFiniteStateError
from sitl.sim.trim import trim
from sitl.sim.world import Event, World, WorldConfig

# Capture of a straight leg (as tests/test_autopilot_circuit.py): within this
# cross-track [m] and under this L1 angle [rad], i.e. on the track and along it.
CAPTURE_CROSS_TRACK_M = 5.0
CAPTURE_NU_RAD = math.radians(3.0)
# Held start controls until the estimator has a home and this long [s] of data.
DEFAULT_SETTLE_S = 1.0
# A start this close [m] above the ground and this slow [m/s] is at rest on the field.
ON_FIELD_HEIGHT_M = 3.0
AT_REST_SPEED_MPS = 1.0
# The altitude/airspeed figures skip this long [s] after the autopilot starts.
DEFAULT_HOLD_FROM_S = 1.0

# Columns of FlightResult.log. Altitudes above home [m], speeds [m/s], angles [rad],
# north/east of home [m] in the autopilot's frame; cross-track + right of the leg.
(
    C_T,  # simulated time [s]
    C_ACTIVE,  # 1 once the autopilot flies (0 while the start controls are held)
    C_MODE,  # autopilot Mode number
    C_SEQ,  # mission item of the target, -1 none
    C_LEG,  # 1 when the target is a straight leg
    C_XTRACK,  # the autopilot's cross-track (on its estimate) [m]; circle: r - R
    C_XTRACK_TRUE,  # the truth's cross-track of the same leg/circle [m]
    C_NU,  # L1 angle [rad]
    C_CIRCLE,  # 1 on a loiter circle (phase "circle")
    C_ALT,  # truth altitude above home
    C_ALT_EST,
    C_ALT_CMD,
    C_TAS,  # truth true airspeed
    C_TAS_EST,
    C_TAS_CMD,
    C_ALPHA,  # truth angle of attack
    C_NORTH,  # truth
    C_EAST,
    C_NORTH_EST,
    C_EAST_EST,
    C_ROLL,  # truth roll, pitch, heading
    C_PITCH,
    C_HEADING,
    C_ATT_ERR,  # estimate vs truth: rotation angle [rad]
    C_HEADING_ERR,  # [rad]
    C_POS_ERR,  # 3D [m]
    C_BANK_CMD,
    C_PITCH_CMD,
    C_AILERON,
    C_ELEVATOR,
    C_RUDDER,
    C_THROTTLE,
    C_GPS_OK,
) = range(33)
LOG_COLUMNS = 33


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


@dataclass
class FlightResult:
    """A flown mission: the autopilot, the world, the log (C_* columns) and figures."""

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
    tracked = np.concatenate([rows[:, C_XTRACK_TRUE] for rows in legs.values()] or [[]])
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


def default_home(config: WorldConfig) -> LocalFrame:
    """The start's latitude and longitude, at the ground's altitude (0 m without ground)."""
    ground = config.environment.ground_alt_m
    return LocalFrame(
        math.degrees(config.start.lat_rad),
        math.degrees(config.start.lon_rad),
        ground if ground is not None else 0.0,
    )


def _cross_track(
    kind: NavKind | None, target: NavTarget, north: float, east: float
) -> tuple[float, float]:
    """The truth's cross-track [m] of a LEG (+ right) or LOITER (r - R), and is-a-leg."""
    if kind is NavKind.LEG and target.start_ne_m is not None:
        sn, se = target.start_ne_m
        tn, te = target.target_ne_m
        dn, de = tn - sn, te - se
        length = math.hypot(dn, de)
        if length > 0.0:
            return (dn * (east - se) - de * (north - sn)) / length, 1.0
        return math.hypot(north - tn, east - te), 1.0
    if kind is NavKind.LOITER:
        cn, ce = target.target_ne_m
        return math.hypot(north - cn, east - ce) - target.radius_m, 0.0
    return math.nan, 0.0


def trimmed_air_start(
    items: Sequence[MissionItem],
    home: LocalFrame,
    aircraft: AircraftProfile,
    params: AutopilotParams,
    seed: int = 0,
    **world: Any,
) -> tuple[WorldConfig, Controls]:
    """(world, trim controls) of an air start at the first item's altitude above home.

    The aircraft trimmed at its cruise airspeed in ISA air over ``home``, heading to
    the first item; the ground flat at the home's elevation; ``world``: more
    WorldConfig fields.
    """
    first = items[0]
    north, east = home.to_ne(first.lat_deg, first.lon_deg)
    cruise = trim(
        aircraft,
        Environment(),
        alt_m=home.alt_msl_m + first.alt_m,
        airspeed_mps=params.cruise_airspeed_mps,
        lat_deg=home.lat_deg,
        lon_deg=home.lon_deg,
        heading_deg=math.degrees(math.atan2(east, north)) % 360.0,
    )
    config = WorldConfig(
        aircraft=aircraft,
        environment=Environment(ground_alt_m=home.alt_msl_m),
        start=cruise.state,
        seed=seed,
        **world,
    )
    return config, cruise.controls


def default_start_controls(config: WorldConfig, params: AutopilotParams) -> Controls:
    """What to hold before the autopilot flies: brakes on at rest on the field, else trim.

    At rest: the start within ON_FIELD_HEIGHT_M of the ground, slower than
    AT_REST_SPEED_MPS.
    """
    ground = config.environment.ground_alt_m
    start = config.start
    speed = math.sqrt(start.u_mps**2 + start.v_mps**2 + start.w_mps**2)
    if (
        ground is not None
        and start.alt_m - ground < ON_FIELD_HEIGHT_M
        and speed < AT_REST_SPEED_MPS
    ):
        return Controls(brake=1.0)
    return Controls(elevator=params.trim_elevator, throttle=params.trim_throttle)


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
    ) -> None:
        """See ``fly_mission`` for the arguments.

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
        self.readings: list = []
        self._home_ll = (self.home.lat_deg, self.home.lon_deg)
        self.estimate: Estimate = Estimate.from_truth(self.truth, self._home_ll)
        self._log = array("d")  # the rows, flat (8 bytes a number; C_* columns a row)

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
        self._log.fromlist(  # (a list's floats: twice as fast as extend)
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
        """The log so far: one row (C_* columns) per ``record_every`` steps."""
        return np.frombuffer(self._log).copy().reshape(-1, LOG_COLUMNS)

    def summary(self) -> FlightSummary:
        """The figures of the flight so far."""
        return summarize(self.log(), self.autopilot.events, crashed=self.error is not None)

    def result(self, wall_s: float = math.nan) -> FlightResult:
        """The flight so far as a FlightResult (``wall_s``: the runner's wall time [s])."""
        log = self.log()
        return FlightResult(
            autopilot=self.autopilot,
            world=self.world,
            log=log,
            events=self.autopilot.events,
            world_events=self.world.events,
            summary=summarize(log, self.autopilot.events, crashed=self.error is not None),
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


@kernel
def _truth_angles(
    q0: float, q1: float, q2: float, q3: float, heading_est_rad: float
) -> tuple[float, float, float, float]:
    """(roll, pitch, heading, heading error) [rad] of a body -> NED quaternion.

    ``frames.quaternion_to_euler`` and ``frames.wrap_pi(heading_est_rad - heading)``
    in one call (the log row's; the same compiled arithmetic, the same bits).
    """
    roll, pitch, heading = frames.quaternion_to_euler(q0, q1, q2, q3)
    return roll, pitch, heading, frames.wrap_pi(heading_est_rad - heading)


class TruthLike(Protocol):
    """What a log row reads of the truth (sitl.model.truth.Truth, bridge's HilState)."""

    @property
    def lat_deg(self) -> float: ...
    @property
    def lon_deg(self) -> float: ...
    @property
    def alt_msl_m(self) -> float: ...
    @property
    def quaternion(self) -> tuple[float, float, float, float]: ...
    @property
    def true_airspeed_mps(self) -> float: ...


def log_row(
    time_s: float,
    active: bool,
    status: AutopilotStatus | None,
    controls: Controls,
    home: LocalFrame | None,
    truth: TruthLike | None,
    estimate: Estimate | None,
    alpha_rad: float = math.nan,
) -> list[float]:
    """One log row (C_* columns): NaN for what is not known (no truth, estimate, home).

    ``status``: the autopilot's last (None while the start controls are held);
    ``alpha_rad``: the truth's angle of attack (NaN: not known).
    """
    nan = math.nan
    north = east = north_est = east_est = alt = alt_est = tas = tas_est = nan
    roll = pitch = heading = attitude_err = heading_err = pos_err = gps_ok = nan
    if home is not None:
        if truth is not None:
            qt = truth.quaternion
            north, east = home.to_ne(truth.lat_deg, truth.lon_deg)
            # (the Euler angles and the estimate's heading error: one kernel call)
            roll, pitch, heading, heading_off = _truth_angles(
                qt[0], qt[1], qt[2], qt[3], 0.0 if estimate is None else estimate.heading_rad
            )
            alt, tas = truth.alt_msl_m - home.alt_msl_m, truth.true_airspeed_mps
        if estimate is not None:
            north_est, east_est = home.to_ne(estimate.lat_deg, estimate.lon_deg)
            alt_est, tas_est = estimate.alt_msl_m - home.alt_msl_m, estimate.airspeed_mps
            gps_ok = float(estimate.gps_ok)
            if truth is not None:
                qe = estimate.quaternion
                dot = abs(qe[0] * qt[0] + qe[1] * qt[1] + qe[2] * qt[2] + qe[3] * qt[3])
                attitude_err = 2.0 * math.acos(min(1.0, dot))
                heading_err = heading_off  # (wrap_pi(estimate.heading_rad - heading))
                pos_err = math.dist((north_est, east_est, alt_est), (north, east, alt))
    mode = seq = leg = xtrack = xtrack_true = nu = circle = nan
    alt_cmd = tas_cmd = bank_cmd = pitch_cmd = nan
    if status is not None:
        mode = float(int(status.mode))
        target = status.target
        seq = -2.0 if target is None else (-1.0 if target.seq is None else float(target.seq))
        alt_cmd, tas_cmd = status.alt_cmd_rel_m, status.airspeed_cmd_mps
        bank_cmd, pitch_cmd = status.bank_cmd_rad, status.pitch_cmd_rad
        if status.guidance is not None and target is not None:
            g = status.guidance
            xtrack, nu, circle = g.cross_track_m, g.nu_rad, float(g.phase == "circle")
            if truth is not None:
                xtrack_true, leg = _cross_track(target.kind, target, north, east)
    return [
        time_s,
        float(active),
        mode,
        seq,
        leg,
        xtrack,
        xtrack_true,
        nu,
        circle,
        alt,
        alt_est,
        alt_cmd,
        tas,
        tas_est,
        tas_cmd,
        alpha_rad,
        north,
        east,
        north_est,
        east_est,
        roll,
        pitch,
        heading,
        attitude_err,
        heading_err,
        pos_err,
        bank_cmd,
        pitch_cmd,
        controls.aileron,
        controls.elevator,
        controls.rudder,
        controls.throttle,
        gps_ok,
    ]
