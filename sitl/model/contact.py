"""Ground contact events: touchdown, liftoff and crash, from two states of a step.

The wheels' contact points and the structure points (wing tips, tail, propeller tip,
belly) are fixed body FRD positions from the CG [m] in the gear block (offsets of
``sitl.model.gear``). A wheel is on the ground while its uncompressed contact point
is below the field; a structure point at or below the field is a crash, as is a
wheel that touches down faster than the gear's ``max_sink_rate``.
"""

import math
from dataclasses import dataclass

import numpy as np

from sitl import frames
from sitl.compile.jit import kernel
from sitl.model.gear import (
    G_HEAVY_SINK_RATE,
    G_MAX_SINK_RATE,
    G_N_STRUCTURE,
    G_PRESENT,
    G_STRUCTURE,
    G_WHEELS,
    N_WHEELS,
    POINT_SIZE,
    WHEEL_NAMES,
    WHEEL_SIZE,
)
from sitl.model.layout import (
    A_GEAR_BLOCK,
    E_GROUND_ALT,
    NO_GROUND_ALT_M,
    X_ALT,
    X_P,
    X_Q,
    X_Q0,
    X_Q1,
    X_Q2,
    X_Q3,
    X_R,
    X_U,
    X_V,
    X_W,
)
from sitl.profile.gear import LandingGear

CONTACT_NONE = 0
CONTACT_TOUCHDOWN = 1  # a wheel newly on the ground, within the sink-rate limit
CONTACT_LIFTOFF = 2  # the last wheel left the ground
CONTACT_HARD_LANDING = 3  # crash: a wheel touched down faster than max_sink_rate
CONTACT_STRUCTURE_STRIKE = 4  # crash: a structure point at or below the ground
CONTACT_HEAVY_TOUCHDOWN = 5  # a touchdown faster than heavy_sink_rate, within max_sink_rate


@kernel
def point_heights(x: np.ndarray, a: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Height above the ground [m] of the wheels' contact points, then the structure points.

    N_WHEELS + a[G_N_STRUCTURE] values (uncompressed contact points: a wheel on the
    ground has a negative height, minus its compression); +inf without ground.
    """
    n_structure = int(a[A_GEAR_BLOCK + G_N_STRUCTURE])
    out = np.full(N_WHEELS + n_structure, np.inf)
    ground = e[E_GROUND_ALT]
    if a[A_GEAR_BLOCK + G_PRESENT] == 0.0 or ground <= NO_GROUND_ALT_M:
        return out
    c = frames.quaternion_to_dcm(x[X_Q0], x[X_Q1], x[X_Q2], x[X_Q3])
    for i in range(N_WHEELS + n_structure):
        if i < N_WHEELS:
            slot = A_GEAR_BLOCK + G_WHEELS + i * WHEEL_SIZE
        else:
            slot = A_GEAR_BLOCK + G_STRUCTURE + (i - N_WHEELS) * POINT_SIZE
        _, _, down = frames.body_to_ned(c, a[slot], a[slot + 1], a[slot + 2])
        out[i] = x[X_ALT] - down - ground
    return out


@kernel
def _point_sink_rate(x: np.ndarray, a: np.ndarray, slot: int) -> float:
    """Descent rate [m/s] (NED down) of the body point at a[slot : slot + 3]."""
    rx, ry, rz = a[slot], a[slot + 1], a[slot + 2]
    c = frames.quaternion_to_dcm(x[X_Q0], x[X_Q1], x[X_Q2], x[X_Q3])
    p, q, r = x[X_P], x[X_Q], x[X_R]
    vx = x[X_U] + q * rz - r * ry
    vy = x[X_V] + r * rx - p * rz
    vz = x[X_W] + p * ry - q * rx
    _, _, vd = frames.body_to_ned(c, vx, vy, vz)
    return vd


@kernel
def contact_check(
    x_prev: np.ndarray, x: np.ndarray, a: np.ndarray, e: np.ndarray
) -> tuple[int, int, float, float]:
    """The contact event of the step x_prev -> x: (CONTACT_* code, point, sink rate, height).

    In order of severity, the first that applies:
    - CONTACT_STRUCTURE_STRIKE: a structure point at or below the ground at x (its
      index among the structure points, its descent rate [m/s] and height [m] at x);
    - CONTACT_HARD_LANDING: a wheel newly in contact whose contact point descended
      faster than a[G_MAX_SINK_RATE] at x_prev (just before it touched);
    - CONTACT_HEAVY_TOUCHDOWN: one faster than a[G_HEAVY_SINK_RATE] (not a crash);
    - CONTACT_TOUCHDOWN: a wheel newly in contact within the limit;
    - CONTACT_LIFTOFF: no wheel in contact at x, one was at x_prev;
    - CONTACT_NONE (point -1).
    For the wheel events the point is the wheel (WHEEL_*): the one that touched
    fastest, or the last to leave; the height is its height at x [m].
    """
    n_structure = int(a[A_GEAR_BLOCK + G_N_STRUCTURE])
    if a[A_GEAR_BLOCK + G_PRESENT] == 0.0 or e[E_GROUND_ALT] <= NO_GROUND_ALT_M:
        return CONTACT_NONE, -1, 0.0, 0.0
    now = point_heights(x, a, e)
    before = point_heights(x_prev, a, e)
    # the lowest structure point below the ground
    lowest, lowest_height = -1, 0.0
    for j in range(n_structure):
        if now[N_WHEELS + j] <= lowest_height:
            lowest, lowest_height = j, now[N_WHEELS + j]
    if lowest >= 0:
        slot = A_GEAR_BLOCK + G_STRUCTURE + lowest * POINT_SIZE
        return CONTACT_STRUCTURE_STRIKE, lowest, _point_sink_rate(x, a, slot), lowest_height
    touched, touched_sink = -1, -np.inf
    was_down, is_down, last_up = False, False, -1
    for i in range(N_WHEELS):
        slot = A_GEAR_BLOCK + G_WHEELS + i * WHEEL_SIZE
        was_down = was_down or before[i] < 0.0
        is_down = is_down or now[i] < 0.0
        if before[i] < 0.0 and now[i] >= 0.0:
            last_up = i
        if now[i] < 0.0 and before[i] >= 0.0:
            sink = _point_sink_rate(x_prev, a, slot)
            if sink > touched_sink:
                touched, touched_sink = i, sink
    if touched >= 0:
        code = CONTACT_TOUCHDOWN
        if touched_sink > a[A_GEAR_BLOCK + G_MAX_SINK_RATE]:
            code = CONTACT_HARD_LANDING
        elif touched_sink > a[A_GEAR_BLOCK + G_HEAVY_SINK_RATE]:
            code = CONTACT_HEAVY_TOUCHDOWN
        return code, touched, touched_sink, now[touched]
    if was_down and not is_down:
        slot = A_GEAR_BLOCK + G_WHEELS + last_up * WHEEL_SIZE
        return CONTACT_LIFTOFF, last_up, _point_sink_rate(x, a, slot), now[last_up]
    return CONTACT_NONE, -1, 0.0, 0.0


_CAUSES = {
    CONTACT_TOUCHDOWN: ("touchdown", "touchdown"),
    CONTACT_HEAVY_TOUCHDOWN: ("touchdown", "heavy touchdown"),
    CONTACT_LIFTOFF: ("liftoff", "liftoff"),
    CONTACT_HARD_LANDING: ("crash", "hard landing"),
    CONTACT_STRUCTURE_STRIKE: ("crash", "structure strike"),
}


@dataclass(frozen=True)
class ContactEvent:
    """A ground contact event of one step; the time is the caller's.

    kind: "touchdown", "liftoff" or "crash"; cause: "touchdown", "liftoff",
    "hard landing" (sink rate beyond the limit) or "structure strike". point: the
    wheel or structure point. sink_rate_mps: its descent rate (+ down) just before
    touching (wheels) or at the strike; ground_speed_mps: the CG's horizontal speed;
    roll/pitch [rad] at the end of the step; height_m: the point's height above the
    ground (negative: below, by the tyre compression or the structure's penetration).
    """

    kind: str
    cause: str
    point: str
    sink_rate_mps: float
    ground_speed_mps: float
    roll_rad: float
    pitch_rad: float
    height_m: float

    @property
    def crash(self) -> bool:
        """True for a hard landing or a structure strike: the aircraft is destroyed."""
        return self.kind == "crash"

    @property
    def message(self) -> str:
        """One line for a log: what, where and the numbers."""
        return (
            f"{self.cause}: {self.point} at {self.sink_rate_mps:.2f} m/s sink, "
            f"{self.ground_speed_mps:.1f} m/s ground speed, "
            f"roll {math.degrees(self.roll_rad):.1f} deg, "
            f"pitch {math.degrees(self.pitch_rad):.1f} deg"
        )

    def numbers(self) -> dict[str, float]:
        """The event's numbers by name, SI units."""
        return {
            "sink_rate_mps": self.sink_rate_mps,
            "ground_speed_mps": self.ground_speed_mps,
            "roll_rad": self.roll_rad,
            "pitch_rad": self.pitch_rad,
            "height_m": self.height_m,
        }


def check_contact(
    x_prev: np.ndarray,
    x: np.ndarray,
    a: np.ndarray,
    e: np.ndarray,
    gear: LandingGear | None = None,
) -> ContactEvent | None:
    """The contact event of the step from state x_prev to x (``contact_check``), or None.

    ``gear`` (the profile's section) names the points; without it they are numbered.
    """
    code, index, sink, height = contact_check(x_prev, x, a, e)
    if code == CONTACT_NONE:
        return None
    kind, cause = _CAUSES[code]
    if code == CONTACT_STRUCTURE_STRIKE:
        names = gear.structure_names if gear is not None else ()
        point = names[index] if index < len(names) else f"structure {index}"
    else:
        point = WHEEL_NAMES[index]
    roll, pitch, _ = frames.quaternion_to_euler(x[X_Q0], x[X_Q1], x[X_Q2], x[X_Q3])
    c = frames.quaternion_to_dcm(x[X_Q0], x[X_Q1], x[X_Q2], x[X_Q3])
    vn, ve, _ = frames.body_to_ned(c, x[X_U], x[X_V], x[X_W])
    return ContactEvent(
        kind=kind,
        cause=cause,
        point=point,
        sink_rate_mps=float(sink),
        ground_speed_mps=math.hypot(vn, ve),
        roll_rad=roll,
        pitch_rad=pitch,
        height_m=float(height),
    )
