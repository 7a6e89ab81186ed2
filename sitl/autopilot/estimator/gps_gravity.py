"""Gravity from the GPS: the accelerometer's reference in accelerated flight.

Over a sliding window of the last fixes, the change of GPS velocity minus the integral
of the specific force rotated into NED (both on the GPS's delayed time line) is
gravity, whatever the aircraft does (the method of ArduPilot's AP_AHRS_DCM, "drift
correction"): in a steady 30 deg turn this removes the 0.58 g centripetal acceleration
that would otherwise tilt the vertical by the bank. (Compensating with omega x v from
the gyro instead couples the yaw-bias estimate into roll by V/g = 5 s and, through the
magnetometer's dip, made the loop unstable.)

``ForceHistory`` keeps the running integral at every IMU step (``record_force``, a
kernel called by the gyro step), ``GpsGravity`` the window of fixes and the latest
gravity it gave.
"""

from collections import deque

import numpy as np

from sitl.autopilot.estimator.config import MAX_IMU_STEP_S, EstimatorConfig
from sitl.autopilot.estimator.geometry import ZERO, Vector
from sitl.compile.jit import kernel

# How long [s] the specific-force integral is kept: window + latency, with margin.
FORCE_HISTORY_S = 2.0
# Rows the specific-force history starts with (2 s at 250 Hz take ~500); it grows.
FORCE_HISTORY_ROWS = 1024


class ForceHistory:
    """(time [s], integral of the NED specific force [m/s]) rows, oldest first.

    ``rows[start:end]`` hold them (columns t, north, east, down; ``span`` = start,
    end); ``record_force`` appends and drops rows older than FORCE_HISTORY_S (keeping
    at least two), moving them to the front when the end is reached; ``grow`` doubles
    the room.
    """

    __slots__ = ("rows", "span")

    def __init__(self, rows: int = FORCE_HISTORY_ROWS) -> None:
        """An empty history with room for ``rows`` rows."""
        self.rows = np.zeros((rows, 4))
        self.span = np.zeros(2, dtype=np.int64)  # start, end

    def grow(self) -> None:
        """Twice the rows, the kept ones moved to the front."""
        start, end = self.span.tolist()
        rows = np.zeros((2 * len(self.rows), 4))
        rows[: end - start] = self.rows[start:end]
        self.rows = rows
        self.span[:] = (0, end - start)


@kernel
def record_force(
    rows: np.ndarray, span: np.ndarray, time_s: float, f_ned: Vector, dt: float
) -> None:
    """Append the integral [m/s] advanced by the specific force ``f_ned`` [m/s^2] over dt [s].

    The row of ``time_s`` [s] goes after the last (the kept rows moved to the front
    when the end of ``rows`` is reached); rows older than FORCE_HISTORY_S are dropped,
    two at least kept. The caller makes sure a row is free (``ForceHistory.grow``).
    """
    start, end = span[0], span[1]
    fn, fe, fd = f_ned
    sn = se = sd = 0.0
    if end > start:
        sn, se, sd = rows[end - 1, 1], rows[end - 1, 2], rows[end - 1, 3]
    if end == rows.shape[0]:  # move the kept rows to the front (grow keeps room)
        kept = end - start
        for k in range(kept):
            for j in range(4):
                rows[k, j] = rows[start + k, j]
        start, end = 0, kept
    rows[end, 0] = time_s
    rows[end, 1] = sn + fn * dt
    rows[end, 2] = se + fe * dt
    rows[end, 3] = sd + fd * dt
    end += 1
    horizon = time_s - FORCE_HISTORY_S
    while end - start > 2 and rows[start, 0] < horizon:
        start += 1
    span[0], span[1] = start, end


@kernel
def history_at(
    rows: np.ndarray, span: np.ndarray, time_s: float
) -> tuple[bool, float, float, float]:
    """(found, the specific-force integral [m/s] at the IMU sample nearest ``time_s`` [s]).

    ``rows[span[0]:span[1]]`` as ``ForceHistory`` keeps them. Not found: no rows, or
    the oldest later than ``time_s`` by more than an IMU step (MAX_IMU_STEP_S).
    """
    start, end = span[0], span[1]
    if end == start or rows[start, 0] > time_s + MAX_IMU_STEP_S:
        return False, 0.0, 0.0, 0.0
    low, high = start, end  # bisect_left: the first row at or after time_s
    while low < high:
        middle = (low + high) // 2
        if rows[middle, 0] < time_s:
            low = middle + 1
        else:
            high = middle
    i = end - 1 if end - 1 < low else low
    if i > start and abs(rows[i - 1, 0] - time_s) < abs(rows[i, 0] - time_s):
        i -= 1
    return True, rows[i, 1], rows[i, 2], rows[i, 3]


@kernel
def gps_gravity(
    rows: np.ndarray, span: np.ndarray, t0: float, t1: float, v0: Vector, v1: Vector
) -> tuple[bool, Vector]:
    """(found, gravity NED [m/s^2]) of GPS velocities v0 at t0 and v1 at t1 [s, m/s].

    The change of velocity less the change of the specific-force integral
    (``history_at`` at t0 and t1), over t1 - t0. Not found: either look-up found no row.
    """
    found0, x0, x1, x2 = history_at(rows, span, t0)
    found1, y0, y1, y2 = history_at(rows, span, t1)
    if not (found0 and found1):
        return False, ZERO
    dt = t1 - t0
    return True, (
        ((v1[0] - v0[0]) - (y0 - x0)) / dt,
        ((v1[1] - v0[1]) - (y1 - x1)) / dt,
        ((v1[2] - v0[2]) - (y2 - x2)) / dt,
    )


class GpsGravity:
    """Gravity, NED [m/s^2], from the GPS velocities over a window and the force history."""

    def __init__(self, config: EstimatorConfig) -> None:
        """No fixes, no gravity yet; an empty force history."""
        self.config = config
        self.history = ForceHistory()
        # (time the fix was true [s], GPS velocity NED [m/s]) over the window
        self._velocities: deque[tuple[float, Vector]] = deque()
        self.gravity_ned: Vector | None = None  # the latest gravity [m/s^2] ...
        self.time_s = 0.0  # ... and the time [s] of the fix that gave it

    def clear(self) -> None:
        """Forget the fixes (the fix is lost); the latest gravity ages out by itself."""
        self._velocities.clear()

    def update(self, fix_time_s: float, velocity: Vector) -> None:
        """Take the velocity [m/s, NED] of a fix reported at ``fix_time_s`` [s].

        The fix was true its latency earlier; gravity is the change of velocity from
        the oldest fix in the window to this one, less the force integral's change
        (``gps_gravity``), once the window is half full.
        """
        c = self.config
        valid_time = fix_time_s - c.gps_latency_s  # when the fix was true
        velocities = self._velocities
        velocities.append((valid_time, velocity))
        while len(velocities) > 2 and (
            velocities[1][0] <= valid_time - c.gps_acceleration_window_s + 1e-9
        ):
            velocities.popleft()
        (t0, v0), (t1, v1) = velocities[0], velocities[-1]
        if not c.gps_acceleration_compensation or t1 - t0 < 0.5 * c.gps_acceleration_window_s:
            return
        history = self.history
        found, gravity = gps_gravity(history.rows, history.span, t0, t1, v0, v1)
        if not found:
            return
        self.gravity_ned = gravity
        self.time_s = fix_time_s
