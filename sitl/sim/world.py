"""The world: one aircraft, its air, its ground, its sensors and its failures.

``World.step`` is the step recipe around the physics, written once:

    faults due now -> wind now (steady + gusts + turbulence) -> physics step
    -> ground contact events -> faults due at the new time -> sensor readings then

``World.advance(controls, n)`` is the same recipe for a batch of n steps with the
controls held (the built-in autopilot's loop, sitl.autopilot.flight.loop): one compiled
call for the batch and the truth at its end (split at faults; one per step in
turbulence or gusts), the sensors sampled once at its end, the IMU reading the
interval's means.

Everything is on simulated time; pacing against the wall clock is the runner's.
A seed fixes every random draw: the same seed gives the same flight, bit for bit.
"""

import math
from dataclasses import dataclass, field, replace

import numpy as np

from sitl.environment.conditions import Environment
from sitl.environment.wind import SteadyWind, WindConfig, WindModel
from sitl.model.outputs import O_AIRSPEED
from sitl.model.state import Controls, State
from sitl.model.truth import Truth
from sitl.profile.aircraft import AircraftProfile
from sitl.sensors import Fault, FaultKind, Reading, SensorSuite, SensorSuiteConfig
from sitl.sim.faults import FaultSchedule, ScheduledFault
from sitl.sim.simulation import MotionInterval, Simulation, SimulationConfig

# Below this horizontal air speed [m/s] the track is undefined: use the heading.
MIN_TRACK_SPEED_MPS = 1.0
# A fault is due this early [s]: the slack of sitl.sim.faults.FaultSchedule.due.
FAULT_TIME_TOLERANCE_S = 1e-9


@dataclass(frozen=True)
class Event:
    """Something that happened at ``time_s`` [s]: kind, message and its numbers (SI)."""

    time_s: float
    kind: str  # "fault", "touchdown", "crash", ...
    message: str
    numbers: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class WorldConfig:
    """What the world is made of (all frozen; the World holds the changing state)."""

    aircraft: AircraftProfile
    environment: Environment
    start: State
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    steady_wind: SteadyWind = field(default_factory=SteadyWind)
    turbulence: str | None = None  # None, "light", "moderate" or "severe"
    faults: tuple[ScheduledFault, ...] = ()
    sensors: SensorSuiteConfig | None = field(default_factory=SensorSuiteConfig)
    seed: int = 0


class World:
    """A running world; see the module docstring for the order of one step."""

    def __init__(self, config: WorldConfig) -> None:
        """Build the parts from the config (seeded from ``config.seed``)."""
        self.config = config
        environment = replace(config.environment, wind_ned_mps=config.steady_wind.ned_mps())
        self.simulation = Simulation(config.aircraft, environment, config.start, config.simulation)
        seeds = np.random.SeedSequence(config.seed).spawn(2)
        self.wind = WindModel(
            WindConfig(
                dt_s=config.simulation.dt_s,
                steady=config.steady_wind,
                turbulence=config.turbulence,
                seed=int(seeds[0].generate_state(1)[0]),
            )
        )
        self.sensors = (
            None if config.sensors is None else SensorSuite(replace(config.sensors, seed=seeds[1]))
        )
        self._faults = FaultSchedule(config.faults)
        self._next_fault_s = self._first_pending_s()
        self.events: list[Event] = []
        self._contacts_seen = 0
        # the IMU's interval of ``advance`` (one buffer, restarted after each sampling
        # and when a ``step`` came between)
        self._interval = self.simulation.start_interval()
        self._interval_sampled = False
        # the truth the sensors read at the last sampling ``advance`` (its IMU quantities
        # the interval's means); None again once a fault or a wind change acted
        self.sampled_truth: Truth | None = None
        # Without turbulence and gusts the wind changes only when a fault changes it
        # (World._apply): then it is set once, not every step.
        self._wind_is_steady = config.turbulence is None and not self.wind.config.gusts
        self._wind_set = False
        self._update_wind()

    def _first_pending_s(self) -> float:
        """Time [s] of the next scheduled fault (inf: none left)."""
        pending = self._faults.pending
        return pending[0].time_s if pending else math.inf

    @property
    def time_s(self) -> float:
        """Simulated time [s]."""
        return self.simulation.time_s

    def _update_wind(self) -> None:
        """Set the wind the next physics step flies in."""
        t = self.time_s
        if self.wind.config.turbulence is None:
            if self._wind_is_steady and self._wind_set:
                return  # the same wind as at the last step
            # steady wind and gusts depend on time only: no need to look at the state
            self.simulation.set_wind(self.wind.wind_ned_mps(t, 0.0, 0.0, 0.0))
            self._wind_set = True
            return
        alt, vn, ve = self.simulation.altitude_and_ground_velocity()  # (state's, cheaper)
        ground = self.simulation.environment.ground_alt_m
        alt_agl = alt - (ground if ground is not None else 0.0)
        # the turbulence is aligned with the air-relative track (the heading at rest)
        wn, we, _ = self.wind.steady_ned_mps(t)
        track_n, track_e = vn - wn, ve - we
        heading = (
            math.atan2(track_e, track_n)
            if math.hypot(track_n, track_e) > MIN_TRACK_SPEED_MPS
            else self.simulation.state.euler_rad[2]
        )
        airspeed = float(self.simulation.outputs()[O_AIRSPEED])
        self.simulation.set_wind(self.wind.wind_ned_mps(t, alt_agl, airspeed, heading))

    def inject(self, fault: ScheduledFault) -> None:
        """Carry out ``fault`` now, whatever its time (a ground station's or MQTT command)."""
        self._apply(fault)

    def set_wind(self, speed_mps: float, from_deg: float) -> None:
        """Change the steady wind now (ramped as a scheduled wind change): [m/s], [deg true]."""
        self._apply(ScheduledFault("wind", self.time_s, (speed_mps, from_deg)))

    def _apply(self, fault: ScheduledFault) -> None:
        """Carry out one fault and record it as an event."""
        self._wind_set = False  # (a new environment or steady wind: set the wind again)
        self.sampled_truth = None
        env = self.simulation.environment
        if fault.name in ("engine", "engine-restore"):
            failed = fault.name == "engine"
            self.simulation.set_environment(replace(env, engine_failed=failed))
        elif fault.name == "wind":
            speed, from_deg = fault.value
            self.wind.set_steady(self.time_s, SteadyWind(speed, from_deg))
        elif self.sensors is not None:
            self._apply_to_sensor(fault)
        self.events.append(Event(self.time_s, "fault", f"fault {fault.name} injected"))

    def _apply_to_sensor(self, fault: ScheduledFault) -> None:
        """A sensor fault (gps-loss, gps-restore, SENSOR-stuck|bias|noise|restore)."""
        assert self.sensors is not None
        now = self.time_s
        if fault.name == "gps-loss":
            self.sensors.inject("gps", Fault.gps_loss(start_s=now))
            return
        if fault.name == "gps-restore":
            self.sensors.clear_faults("gps", FaultKind.GPS_LOSS)
            return
        sensor, _, effect = fault.name.partition("-")
        if effect == "restore":
            self.sensors.clear_faults(sensor)
        elif effect == "stuck":
            self.sensors.inject(sensor, Fault.stuck(start_s=now))
        elif effect == "bias":
            self.sensors.inject(sensor, Fault.biased(fault.value[0], start_s=now))
        elif effect == "noise":
            self.sensors.inject(sensor, Fault.noisy(fault.value[0], start_s=now))

    def _collect_contacts(self) -> None:
        """Record the ground contacts of the last step (touchdown, liftoff, crash)."""
        contacts = self.simulation.contact_events
        for time_s, contact in contacts[self._contacts_seen :]:
            self.events.append(Event(time_s, contact.kind, contact.message, contact.numbers()))
        self._contacts_seen = len(contacts)

    def step(self, controls: Controls) -> list[Reading]:
        """One step of the recipe (module docstring) holding ``controls``.

        Returns the sensor readings due at the new time (empty without sensors).
        Raises the simulation's errors (sitl.sim.simulation: CrashError, NonFiniteStateError,
        InvalidControlsError); a crash is in ``events`` before it is raised.
        """
        simulation = self.simulation
        if simulation.time_s + FAULT_TIME_TOLERANCE_S >= self._next_fault_s:
            self._apply_due()
        if not (self._wind_is_steady and self._wind_set):
            self._update_wind()
        sensors = self.sensors
        truth: Truth | None = None
        try:
            if (
                sensors is not None
                and (simulation.steps + 1) * simulation.config.dt_s + FAULT_TIME_TOLERANCE_S
                < self._next_fault_s
            ):
                # no fault due at the new time: the step and its truth in one compiled call
                truth = simulation.step_truth(controls)
            else:
                simulation.step(controls)
        finally:
            if len(simulation.contact_events) != self._contacts_seen:
                self._collect_contacts()
        if truth is not None and sensors is not None:
            return sensors.sample(truth)
        # faults due at the new time act on its readings and from the next step on
        if simulation.time_s + FAULT_TIME_TOLERANCE_S >= self._next_fault_s:
            self._apply_due()
        if sensors is None:
            return []
        return sensors.sample(simulation.truth())

    def advance(self, controls: Controls, n: int, sample: bool = True) -> list[Reading]:
        """``n`` physics steps holding ``controls``, in as few compiled calls as it can.

        The recipe of ``step`` for a batch: faults due act at the step they are due
        (the batch is split there, and between steps wind changes take effect as in
        ``step``); a steady wind (no turbulence, no gusts) is set once, while
        turbulence and gusts are updated every step (one compiled call per step);
        ground contacts are recorded with their step's time and a crash or a
        non-finite state raises as in ``step`` (the state of its step kept).

        ``sample``: the sensor readings due at the new time are returned (else none,
        and nothing is sampled): the IMU's stand for the whole interval since the
        last sampling ``advance`` (or since the last ``step``), as an integrating
        IMU's output does: mean body rate and mean specific force (delta angle and
        delta velocity over the interval, sitl.sim.simulation.MotionInterval); the
        other sensors read the truth at the new time and give a reading when one is
        due (at most one per sampling: a sensor faster than the sampling is
        decimated). ``step`` is unchanged by this and reads the sensors every step.
        """
        if n < 1:
            raise ValueError(f"advance needs n >= 1 steps, got {n}")
        simulation = self.simulation
        interval = self._interval
        if interval.start_steps + interval.steps != simulation.steps or self._interval_sampled:
            interval.restart(simulation.steps)
            self._interval_sampled = False
        sensors = self.sensors if sample else None
        if self._wind_is_steady and self._wind_set and self._next_fault_s == math.inf:
            # nothing due and the wind set: the batch (and its truth) in one compiled call
            try:
                if sensors is None:
                    simulation.step(controls, n, interval)
                else:
                    truth = simulation.step_truth(controls, n, interval)
            finally:
                if len(simulation.contact_events) != self._contacts_seen:
                    self._collect_contacts()
        else:
            self._advance_in_chunks(controls, n, interval)
            if sensors is not None:
                truth = simulation.interval_truth(interval)
        if sensors is None:
            return []
        self.sampled_truth = truth
        self._interval_sampled = True
        return sensors.sample(truth)

    def _advance_in_chunks(self, controls: Controls, n: int, interval: MotionInterval) -> None:
        """``advance``'s steps split at faults, one call per step in turbulence or gusts."""
        simulation = self.simulation
        dt = simulation.config.dt_s
        remaining = n
        while remaining > 0:
            if simulation.time_s + FAULT_TIME_TOLERANCE_S >= self._next_fault_s:
                self._apply_due()
            self._update_wind()
            chunk = remaining if self._wind_is_steady else 1
            if self._next_fault_s < math.inf:
                # stop at the step whose end reaches the next fault (``step``'s check)
                due = self._fault_step(dt)
                chunk = min(chunk, max(1, due - simulation.steps))
            try:
                simulation.step(controls, chunk, interval)
            finally:
                if len(simulation.contact_events) != self._contacts_seen:
                    self._collect_contacts()
            remaining -= chunk
            if simulation.time_s + FAULT_TIME_TOLERANCE_S >= self._next_fault_s:
                self._apply_due()

    def _fault_step(self, dt: float) -> int:
        """The first step count whose time reaches the next fault (``step``'s test)."""
        limit = self._next_fault_s - FAULT_TIME_TOLERANCE_S
        due = math.ceil(limit / dt)
        while due > 0 and (due - 1) * dt >= limit:  # (the rounding of the division)
            due -= 1
        return due

    def _apply_due(self) -> None:
        """Carry out the scheduled faults due now."""
        for fault in self._faults.due(self.time_s):
            self._apply(fault)
        self._next_fault_s = self._first_pending_s()
