"""The ground: a flat field at an elevation, and the landing gear that touches it.

A tricycle gear of three wheels (nose, left main, right main) and a set of structure
points (wing tips, tail, propeller tip, belly) that must never touch. Every point is a
fixed position r = (x, y, z) in body FRD from the CG [m]; C is the body -> NED DCM.
For each wheel, in this order:

    height         h = alt - (C r)_D - ground_alt                      [m], + above
    compression    d = -h,   rate d' = (C (v + omega x r))_D             [m, m/s]
    normal force   N = max(0, k d + c d' + k_b max(0, d - travel))  while d > 0, else 0
                   [N], along NED up; k_b = BOTTOMED_STIFFNESS_FACTOR k: past its travel
                   the strut is bottomed and only the stiff tyre gives
    wheel heading  body x turned by the steering angle delta = rudder * steering_max
                   about body z (+ rudder steers right), projected on the ground
    friction       F_along = -(mu_roll + brake mu_brake) N tanh(v_along / V_S)
                   F_side  = -mu_side N tanh(v_side / V_S)
                   v_along, v_side: the contact point's ground velocity along and
                   across the wheel heading [m/s]

The normal force is a spring and a damper that only push (JSBSim's FGLGear works the
same way); the friction is Coulomb friction smoothed by tanh over V_S, so that it is
a continuous function of the state that the RK4 step can integrate. The forces go to
body axes through C^T and give the moments r x F about the CG. The structure points
carry no force: touching the ground with one is a crash (``contact_check``), and what
happens after a crash is the caller's business.

The profile section ``[gear]`` holds the touchdown limit, the three wheels
``[gear.nose]``, ``[gear.left]``, ``[gear.right]`` and the structure points
``[gear.structure.NAME]``. It packs into the gear block of the aircraft vector
(sitl.model.layout A_GEAR_BLOCK) at the offsets G_* named here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any, ClassVar, Self

import numpy as np

from sitl import frames
from sitl.compile.jit import kernel
from sitl.environment.conditions import Environment
from sitl.model import navigator
from sitl.model.layout import (
    A_GEAR_BLOCK,
    A_MASS,
    E_EARTH,
    E_GROUND_ALT,
    GEAR_BLOCK_SIZE,
    N_CONTROLS,
    N_STATE,
    NO_GROUND_ALT_M,
    U_BRAKE,
    U_RUDDER,
    X_ALT,
    X_LAT,
    X_LON,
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
from sitl.model.state import State
from sitl.profile.schema import AircraftProfileError, ScalarSection, number, parse_number

if TYPE_CHECKING:
    from sitl.profile.aircraft import AircraftProfile

# --- The smoothing of Coulomb friction --------------------------------------------
# tanh(v / V_S) reaches 76% of the Coulomb force at V_S. Its slope mu N / V_S makes a
# fast, damped mode of eigenvalue about -mu g (1 + m z^2 / I_xx) / V_S: for a C172
# (mu 0.8, contact 1.3 m below the CG) about -15 / V_S [1/s]. At V_S = 0.05 m/s that is
# -290 1/s, |lambda dt| = 1.2 at the SITL step of 4 ms, inside RK4's real-axis stability
# limit of 2.79 with a margin of 2.4. A parked aircraft then settles to rest within a
# time constant m V_S / (mu N) (0.25 s on rolling friction alone); under a steady push F
# below mu N it creeps at V_S atanh(F / (mu N)) (e.g. 1.5 mm/s for 200 N of idle thrust
# against full brakes). A step above about 8 ms (or forward Euler) needs a larger V_S.
FRICTION_SPEED_SCALE_MPS = 0.05

# Stiffness of a bottomed strut over its strut spring [-]. Past its travel the strut
# sits on its stop and only the tyre gives. A sitl-bridge estimate: a tyre that gives
# about 25 mm under the C172 nose wheel's 2.7 kN static load is ~110 kN/m, 4 x JSBSim's
# 26 kN/m nose spring, and the stop is stiffer still; 10 x keeps a bottomed strut from
# sinking on and leaves the mode at 21 rad/s (omega dt = 0.08 at the SITL step).
BOTTOMED_STIFFNESS_FACTOR = 10.0

# Below this horizontal length of the wheel's heading vector the wheel points straight
# up or down (the aircraft on its nose or tail): no along/across direction exists, and
# the friction is taken along north (any direction serves; the state is a crash).
_MIN_HEADING_NORM = 1e-9

# --- Offsets in the gear block (absolute slot = A_GEAR_BLOCK + offset) ------------
G_PRESENT = 0  # 1.0: the profile has a gear; 0.0: no gear, no ground contact
G_MAX_SINK_RATE = 1  # touchdown sink rate above which the gear fails (crash) [m/s]
G_N_STRUCTURE = 2  # number of structure points packed [-]
G_WHEELS = 3  # first wheel; each wheel has WHEEL_SIZE slots:
W_X = 0  # contact point, body FRD from the CG [m] (the uncompressed tyre bottom)
W_Y = 1
W_Z = 2
W_STIFFNESS = 3  # spring k [N/m]
W_DAMPING = 4  # damper c [N s/m]
W_ROLLING_FRICTION = 5  # mu_roll along the wheel [-]
W_SIDE_FRICTION = 6  # mu_side across the wheel (cornering, saturated) [-]
W_BRAKE_FRICTION = 7  # mu_brake added along the wheel at brake = 1 [-]
W_STEERING_MAX = 8  # steering angle for rudder +1 [rad], + steers right
W_TRAVEL = 9  # compression at which the strut bottoms [m]; 0: no stop
WHEEL_SIZE = 10
WHEEL_NOSE = 0
WHEEL_LEFT = 1
WHEEL_RIGHT = 2
N_WHEELS = 3
WHEEL_NAMES = ("nose", "left", "right")
G_STRUCTURE = G_WHEELS + N_WHEELS * WHEEL_SIZE  # first structure point, x, y, z [m]
POINT_SIZE = 3
MAX_STRUCTURE_POINTS = 10
# touchdown sink rate above which a landing is heavy (not a crash) [m/s]
G_HEAVY_SINK_RATE = G_STRUCTURE + MAX_STRUCTURE_POINTS * POINT_SIZE
assert G_STRUCTURE + MAX_STRUCTURE_POINTS * POINT_SIZE <= GEAR_BLOCK_SIZE

# Friction coefficients beyond this are no tyre on any runway (dry rubber on
# concrete peaks near 1; the bound only catches typing errors).
MAX_FRICTION_COEFFICIENT = 2.0


# --- The profile section ---------------------------------------------------------
@dataclass(frozen=True)
class Wheel(ScalarSection):
    """One wheel: contact point in body FRD from the CG [m], spring, damper, friction.

    Friction coefficients are of the normal force: rolling (along, always), brake
    (along, added at brake = 1; 0 for an unbraked wheel), side (across: cornering).
    ``steering_max`` [rad] is the steering angle at rudder +1 (+ steers right).
    ``travel`` [m] is the compression (strut stroke and tyre) at which the strut
    bottoms and only the much stiffer tyre is left; 0 means no stop (a spring leg).
    """

    x: float = number("length")
    y: float = number("length")
    z: float = number("length")
    stiffness: float = number("stiffness")
    damping: float = number("damping")
    rolling_friction: float = number("coefficient")
    side_friction: float = number("coefficient")
    brake_friction: float = number("coefficient", 0.0)
    steering_max: float = number("angle", 0.0)
    travel: float = number("length", 0.0)

    def validate(self, where: str) -> None:
        """Contact below the CG, k > 0, c >= 0, friction in range, steering < 90 deg."""
        if self.z <= 0.0:
            raise AircraftProfileError(f"{where}.z: the wheel must be below the CG (z > 0)")
        if self.stiffness <= 0.0:
            raise AircraftProfileError(f"{where}.stiffness: must be > 0, got {self.stiffness}")
        if self.damping < 0.0:
            raise AircraftProfileError(f"{where}.damping: must be >= 0, got {self.damping}")
        for name in ("rolling_friction", "side_friction", "brake_friction"):
            value = getattr(self, name)
            if not 0.0 <= value <= MAX_FRICTION_COEFFICIENT:
                raise AircraftProfileError(
                    f"{where}.{name}: must be in [0, {MAX_FRICTION_COEFFICIENT}], got {value}"
                )
        if not 0.0 <= self.steering_max < math.pi / 2:
            raise AircraftProfileError(f"{where}.steering_max: must be in [0, 90) deg")
        if self.travel < 0.0:
            raise AircraftProfileError(f"{where}.travel: must be >= 0 (0: no stop)")

    def pack_at(self, a: np.ndarray, slot: int) -> None:
        """Write the wheel into ``a`` (the gear block) from ``slot`` on, in W_* order."""
        values = (self.x, self.y, self.z, self.stiffness, self.damping,
                  self.rolling_friction, self.side_friction, self.brake_friction,
                  self.steering_max, self.travel)  # fmt: skip
        a[slot : slot + WHEEL_SIZE] = values


@dataclass(frozen=True)
class ContactPoint(ScalarSection):
    """A structure point that must never touch the ground: body FRD from the CG [m]."""

    x: float = number("length")
    y: float = number("length")
    z: float = number("length")


def _sub_table(origin: str, where: str, value: Any) -> dict[str, Any]:
    """``value`` if it is a TOML table, else an error naming ``where``."""
    if not isinstance(value, dict):
        raise AircraftProfileError(f"{origin}: {where}: expected a table")
    return value


@dataclass(frozen=True)
class LandingGear(ScalarSection):
    """The landing gear section of a profile (optional: no gear, no ground contact).

    ``heavy_sink_rate`` [m/s] is the touchdown descent rate of a wheel above which the
    landing is reported as heavy (the gear may be damaged: inspect it);
    ``max_sink_rate`` [m/s] the one above which the gear fails: ``contact_check``
    reports a crash. ``structure`` names the points that must never touch, in
    packing order.
    """

    optional: ClassVar[bool] = True

    nose: Wheel | None = None
    left: Wheel | None = None
    right: Wheel | None = None
    structure: tuple[tuple[str, ContactPoint], ...] = ()
    heavy_sink_rate: float = 0.0
    max_sink_rate: float = 0.0

    @property
    def present(self) -> bool:
        """True when the aircraft has wheels (and so touches the ground)."""
        return self.nose is not None

    @property
    def wheels(self) -> tuple[Wheel, ...]:
        """The wheels in packing order (nose, left, right); empty without a gear."""
        if self.nose is None or self.left is None or self.right is None:
            return ()
        return (self.nose, self.left, self.right)

    @property
    def structure_names(self) -> tuple[str, ...]:
        """Names of the structure points in packing order."""
        return tuple(name for name, _ in self.structure)

    @classmethod
    def from_table(
        cls, origin: str, section: str, table: Any, references: set[str], provenance: dict[str, str]
    ) -> Self:
        """Parse ``[gear]``: the sink-rate limits, the nose/left/right wheels, structure."""
        table = _sub_table(origin, section, table)
        if not table:
            return cls()
        known = {"heavy_sink_rate", "max_sink_rate", *WHEEL_NAMES, "structure"}
        unknown = sorted(set(table) - known)
        if unknown:
            raise AircraftProfileError(f"{origin}: {section}.{unknown[0]}: unknown field")
        limits: dict[str, float] = {}
        for name in ("heavy_sink_rate", "max_sink_rate"):
            if name not in table:
                raise AircraftProfileError(f"{origin}: {section}.{name}: missing (required)")
            limits[name] = parse_number(
                f"{origin}: {section}.{name}", table[name], "speed", references
            )
            provenance[f"{section}.{name}"] = table[name]["source"]
        wheels: dict[str, Wheel] = {}
        for name in WHEEL_NAMES:
            if name not in table:
                raise AircraftProfileError(
                    f"{origin}: {section}.{name}: missing (a tricycle gear needs "
                    "[gear.nose], [gear.left] and [gear.right])"
                )
            sub = _sub_table(origin, f"{section}.{name}", table[name])
            wheels[name] = Wheel.from_table(
                origin, f"{section}.{name}", sub, references, provenance
            )
        points: list[tuple[str, ContactPoint]] = []
        structure = _sub_table(origin, f"{section}.structure", table.get("structure", {}))
        if len(structure) > MAX_STRUCTURE_POINTS:
            raise AircraftProfileError(
                f"{origin}: {section}.structure: at most {MAX_STRUCTURE_POINTS} points"
            )
        for name, point in structure.items():
            where = f"{section}.structure.{name}"
            sub = _sub_table(origin, where, point)
            parsed = ContactPoint.from_table(origin, where, sub, references, provenance)
            points.append((name, parsed))
        gear = cls(
            nose=wheels["nose"],
            left=wheels["left"],
            right=wheels["right"],
            structure=tuple(points),
            **limits,
        )
        gear.validate(f"{origin}: {section}")
        return gear

    def validate(self, where: str) -> None:
        """A tricycle around the CG (nose ahead, mains behind and either side), limit > 0."""
        if not self.present:
            return
        if not 0.0 < self.heavy_sink_rate <= self.max_sink_rate:
            raise AircraftProfileError(f"{where}.heavy_sink_rate: must be > 0 and <= max_sink_rate")
        nose, left, right = self.wheels
        if nose.x <= 0.0:
            raise AircraftProfileError(f"{where}.nose.x: the nose wheel must be ahead of the CG")
        for name, wheel in (("left", left), ("right", right)):
            if wheel.x >= 0.0:
                raise AircraftProfileError(f"{where}.{name}.x: a main wheel must be behind the CG")
        if left.y >= 0.0:
            raise AircraftProfileError(f"{where}.left.y: the left wheel must be at y < 0")
        if right.y <= 0.0:
            raise AircraftProfileError(f"{where}.right.y: the right wheel must be at y > 0")

    def pack_into(self, a: np.ndarray) -> None:
        """Write the gear block of the aircraft vector (G_* offsets)."""
        block = a[A_GEAR_BLOCK : A_GEAR_BLOCK + GEAR_BLOCK_SIZE]
        block[:] = 0.0
        if not self.present:
            return
        block[G_PRESENT] = 1.0
        block[G_MAX_SINK_RATE] = self.max_sink_rate
        block[G_HEAVY_SINK_RATE] = self.heavy_sink_rate
        block[G_N_STRUCTURE] = float(len(self.structure))
        for i, wheel in enumerate(self.wheels):
            wheel.pack_at(block, G_WHEELS + i * WHEEL_SIZE)
        for i, (_, point) in enumerate(self.structure):
            slot = G_STRUCTURE + i * POINT_SIZE
            block[slot : slot + POINT_SIZE] = (point.x, point.y, point.z)

    def rows(self) -> list[tuple[str, float]]:
        """(field, SI value) pairs for display, e.g. ("nose.stiffness", 26269.0)."""
        if not self.present:
            return []
        out: list[tuple[str, float]] = [
            ("heavy_sink_rate", self.heavy_sink_rate),
            ("max_sink_rate", self.max_sink_rate),
        ]
        for name, wheel in zip(WHEEL_NAMES, self.wheels, strict=True):
            out += [(f"{name}.{f.name}", float(getattr(wheel, f.name))) for f in fields(wheel)]
        for name, point in self.structure:
            out += [(f"structure.{name}.{k}", v) for k, v in point.rows()]
        return out


# --- The wheel forces -------------------------------------------------------------
@kernel
def _wheel_loads(
    x: np.ndarray,
    u: np.ndarray,
    a: np.ndarray,
    slot: int,
    dcm: tuple[float, float, float, float, float, float, float, float, float],
    ground_alt_m: float,
) -> tuple[float, float, float, float, float, float, float]:
    """One wheel's (F_x, F_y, F_z) [N] body FRD, (L, M, N) [N m] about the CG, normal N [N]."""
    c11, c12, c13, c21, c22, c23, c31, c32, c33 = dcm
    rx, ry, rz = a[slot + W_X], a[slot + W_Y], a[slot + W_Z]
    compression = ground_alt_m - x[X_ALT] + c31 * rx + c32 * ry + c33 * rz
    if compression <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    # velocity of the contact point over the ground: v + omega x r, to NED
    p, q, r = x[X_P], x[X_Q], x[X_R]
    vx = x[X_U] + q * rz - r * ry
    vy = x[X_V] + r * rx - p * rz
    vz = x[X_W] + p * ry - q * rx
    vn = c11 * vx + c12 * vy + c13 * vz
    ve = c21 * vx + c22 * vy + c23 * vz
    vd = c31 * vx + c32 * vy + c33 * vz
    stiffness = a[slot + W_STIFFNESS]
    normal = stiffness * compression + a[slot + W_DAMPING] * vd
    travel = a[slot + W_TRAVEL]
    if 0.0 < travel < compression:  # bottomed: the tyre alone takes the rest
        normal += BOTTOMED_STIFFNESS_FACTOR * stiffness * (compression - travel)
    if normal <= 0.0:  # the damper may slow the extension but never pull the wheel down
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    # the wheel's heading on the ground plane (unit vector hn, he; across: -he, hn)
    steering = u[U_RUDDER] * a[slot + W_STEERING_MAX]
    if steering != 0.0:
        cos_s, sin_s = math.cos(steering), math.sin(steering)
        hn, he = c11 * cos_s + c12 * sin_s, c21 * cos_s + c22 * sin_s
    else:
        hn, he = c11, c21
    norm = math.hypot(hn, he)
    if norm > _MIN_HEADING_NORM:
        hn, he = hn / norm, he / norm
    else:
        hn, he = 1.0, 0.0
    v_along = vn * hn + ve * he
    v_side = ve * hn - vn * he
    mu_along = a[slot + W_ROLLING_FRICTION] + u[U_BRAKE] * a[slot + W_BRAKE_FRICTION]
    f_along = -mu_along * normal * math.tanh(v_along / FRICTION_SPEED_SCALE_MPS)
    f_side = -a[slot + W_SIDE_FRICTION] * normal * math.tanh(v_side / FRICTION_SPEED_SCALE_MPS)
    fn = f_along * hn - f_side * he
    fe = f_along * he + f_side * hn
    fd = -normal
    # to body axes (C^T) and the moment r x F about the CG
    fx = c11 * fn + c21 * fe + c31 * fd
    fy = c12 * fn + c22 * fe + c32 * fd
    fz = c13 * fn + c23 * fe + c33 * fd
    return fx, fy, fz, ry * fz - rz * fy, rz * fx - rx * fz, rx * fy - ry * fx, normal


@kernel
def gear_loads(
    x: np.ndarray, u: np.ndarray, a: np.ndarray, e: np.ndarray
) -> tuple[float, float, float, float, float, float]:
    """Forces [N] in body FRD and moments [N m] about the CG from the wheels on the ground.

    Zero without a gear (a[G_PRESENT] = 0) or without ground (E_GROUND_ALT at
    NO_GROUND_ALT_M). Uses the rudder (nose-wheel steering) and the brake of u.
    """
    ground = e[E_GROUND_ALT]
    if a[A_GEAR_BLOCK + G_PRESENT] == 0.0 or ground <= NO_GROUND_ALT_M:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    dcm = frames.quaternion_to_dcm(x[X_Q0], x[X_Q1], x[X_Q2], x[X_Q3])
    fx = fy = fz = roll_m = pitch_m = yaw_m = 0.0
    for i in range(N_WHEELS):
        wx, wy, wz, wl, wm, wn, _ = _wheel_loads(
            x, u, a, A_GEAR_BLOCK + G_WHEELS + i * WHEEL_SIZE, dcm, ground
        )
        fx += wx
        fy += wy
        fz += wz
        roll_m += wl
        pitch_m += wm
        yaw_m += wn
    return fx, fy, fz, roll_m, pitch_m, yaw_m


@kernel
def wheel_normal_forces(x: np.ndarray, u: np.ndarray, a: np.ndarray, e: np.ndarray) -> np.ndarray:
    """The normal force [N] on each wheel (nose, left, right); zeros off the ground."""
    out = np.zeros(N_WHEELS)
    ground = e[E_GROUND_ALT]
    if a[A_GEAR_BLOCK + G_PRESENT] == 0.0 or ground <= NO_GROUND_ALT_M:
        return out
    dcm = frames.quaternion_to_dcm(x[X_Q0], x[X_Q1], x[X_Q2], x[X_Q3])
    for i in range(N_WHEELS):
        out[i] = _wheel_loads(x, u, a, A_GEAR_BLOCK + G_WHEELS + i * WHEEL_SIZE, dcm, ground)[6]
    return out


# --- Contact events ---------------------------------------------------------------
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
    _, _, _, _, _, _, c31, c32, c33 = frames.quaternion_to_dcm(x[X_Q0], x[X_Q1], x[X_Q2], x[X_Q3])
    for i in range(N_WHEELS + n_structure):
        if i < N_WHEELS:
            slot = A_GEAR_BLOCK + G_WHEELS + i * WHEEL_SIZE
        else:
            slot = A_GEAR_BLOCK + G_STRUCTURE + (i - N_WHEELS) * POINT_SIZE
        down = c31 * a[slot] + c32 * a[slot + 1] + c33 * a[slot + 2]
        out[i] = x[X_ALT] - down - ground
    return out


@kernel
def _point_sink_rate(x: np.ndarray, a: np.ndarray, slot: int) -> float:
    """Descent rate [m/s] (NED down) of the body point at a[slot : slot + 3]."""
    rx, ry, rz = a[slot], a[slot + 1], a[slot + 2]
    _, _, _, _, _, _, c31, c32, c33 = frames.quaternion_to_dcm(x[X_Q0], x[X_Q1], x[X_Q2], x[X_Q3])
    p, q, r = x[X_P], x[X_Q], x[X_R]
    vx = x[X_U] + q * rz - r * ry
    vy = x[X_V] + r * rx - p * rz
    vz = x[X_W] + p * ry - q * rx
    sink: float = c31 * vx + c32 * vy + c33 * vz
    return sink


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
    c11, c12, c13, c21, c22, c23, _, _, _ = frames.quaternion_to_dcm(
        x[X_Q0], x[X_Q1], x[X_Q2], x[X_Q3]
    )
    vn = c11 * x[X_U] + c12 * x[X_V] + c13 * x[X_W]
    ve = c21 * x[X_U] + c22 * x[X_V] + c23 * x[X_W]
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


# --- At rest on the field ---------------------------------------------------------
REST_MAX_ITERATIONS = 50
REST_TOLERANCE = 1e-10  # on the residual force and moments, over the weight [-, m]
REST_FD_STEP = 1e-7  # finite-difference step on altitude [m] and angles [rad]


class RestingStateError(ValueError):
    """No rest on the gear exists (no gear, no ground) or none was found."""


def resting_state(
    aircraft: AircraftProfile,
    environment: Environment,
    lat_deg: float = 0.0,
    lon_deg: float = 0.0,
    heading_deg: float = 0.0,
) -> State:
    """The aircraft at rest on its wheels on the field, heading ``heading_deg`` [deg].

    Solves altitude, roll and pitch so that the wheels' normal forces carry the
    weight with no moment about the CG (Newton's method on the model's own
    gear_loads, no velocity, no controls): deterministic, and the state the
    simulation holds still. The engine states stay 0 (engine stopped).
    """
    if environment.ground_alt_m is None:
        raise RestingStateError("resting_state needs an environment with ground_alt_m")
    if not aircraft.gear.present:
        raise RestingStateError(f"{aircraft.name} has no [gear] section")
    a = aircraft.pack()
    e = environment.pack()
    u = np.zeros(N_CONTROLS)
    lat, lon, psi = math.radians(lat_deg), math.radians(lon_deg), math.radians(heading_deg)
    weight_n = a[A_MASS] * navigator.gravity_mps2(int(e[E_EARTH]), lat, environment.ground_alt_m)

    def build(z: np.ndarray) -> np.ndarray:
        x = np.zeros(N_STATE)
        x[X_Q0 : X_Q3 + 1] = frames.euler_to_quaternion(z[1], z[2], psi)
        x[X_ALT] = z[0]
        x[X_LAT], x[X_LON] = lat, lon
        return x

    def residual(z: np.ndarray) -> np.ndarray:
        x = build(z)
        fx, fy, fz, roll_m, pitch_m, yaw_m = gear_loads(x, u, a, e)
        c11, c12, c13, c21, c22, c23, c31, c32, c33 = frames.quaternion_to_dcm(
            x[X_Q0], x[X_Q1], x[X_Q2], x[X_Q3]
        )
        g = navigator.gravity_mps2(int(e[E_EARTH]), lat, z[0])
        down = c31 * fx + c32 * fy + c33 * fz + a[A_MASS] * g
        north = c11 * roll_m + c12 * pitch_m + c13 * yaw_m
        east = c21 * roll_m + c22 * pitch_m + c23 * yaw_m
        normalized: np.ndarray = np.array([down, north, east]) / weight_n
        return normalized

    wheels = aircraft.gear.wheels
    stiffness = sum(w.stiffness for w in wheels)
    z = np.array(
        [environment.ground_alt_m + min(w.z for w in wheels) - weight_n / stiffness, 0.0, 0.0]
    )
    for _ in range(REST_MAX_ITERATIONS):
        r = residual(z)
        if np.max(np.abs(r)) < REST_TOLERANCE:
            break
        jacobian = np.empty((3, 3))
        for j in range(3):
            dz = np.zeros(3)
            dz[j] = REST_FD_STEP
            jacobian[:, j] = (residual(z + dz) - r) / REST_FD_STEP
        try:
            z = z - np.linalg.solve(jacobian, r)
        except np.linalg.LinAlgError as error:
            raise RestingStateError(f"{aircraft.name}: no rest on the gear found") from error
    else:
        raise RestingStateError(f"{aircraft.name}: the rest on the gear did not converge")
    x = build(z)
    if np.any(wheel_normal_forces(x, u, a, e) <= 0.0):
        raise RestingStateError(f"{aircraft.name}: at rest a wheel carries no load")
    return State.from_array(x)
