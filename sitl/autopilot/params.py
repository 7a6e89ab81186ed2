"""The built-in autopilot's gains and limits: one frozen set per aircraft profile.

Every field carries its unit in its name or its comment. Surface outputs are the
normalised controls of ``sitl.model.state.Controls`` (aileron, elevator, rudder in [-1, 1],
the book's signs; throttle in [0, 1]), so a gain such as ``roll_kp`` is "aileron per
radian of roll error". The names follow ArduPlane's parameters where one exists
(RLL2SRV_*, PTCH2SRV_*, YAW2SRV_*, TECS_*, NAVL1_*, WP_RADIUS, WP_LOITER_RAD,
LIM_ROLL_CD, LIM_PITCH_*, THR_MIN/MAX, ALT_HOLD_RTL, SCHED_LOOP_RATE); the values are
ours, tuned in the simulator on the profile named (tests/missions/test_autopilot_circuit.py
flies them).
"""

import math
from dataclasses import dataclass, fields, replace

# ArduPlane's rates (ArduPlane/Plane.cpp, Plane::scheduler_tasks; AP_Scheduler.cpp):
# the main loop runs at SCHED_LOOP_RATE, 50 Hz for planes (SCHEDULER_DEFAULT_LOOP_RATE,
# 400 Hz only for copters): ahrs_update, stabilize (the attitude loops) and set_servos
# are its FAST_TASKs, update_speed_height (TECS's 50 Hz part) runs at 50 Hz, and
# navigate (the mission and L1) and update_alt (TECS's pitch and throttle demands) at
# 10 Hz. Ours: attitude and the whole TECS step at the loop rate, navigation (mission
# executor, L1, failsafe checks) at ARDUPLANE_NAVIGATE_RATE_HZ.
ARDUPLANE_SCHED_LOOP_RATE_HZ = 50.0  # SCHED_LOOP_RATE default (plane)
ARDUPLANE_NAVIGATE_RATE_HZ = 10.0  # SCHED_TASK(navigate, 10, ...)

# ArduPlane's defaults, where a value is taken from it (ArduPlane 4.x parameter list).
ARDUPLANE_NAVL1_PERIOD_S = 17.0  # NAVL1_PERIOD
ARDUPLANE_NAVL1_DAMPING = 0.75  # NAVL1_DAMPING
ARDUPLANE_TECS_TIME_CONST_S = 5.0  # TECS_TIME_CONST
ARDUPLANE_TECS_SPDWEIGHT = 1.0  # TECS_SPDWEIGHT: balanced height and speed


@dataclass(frozen=True)
class AutopilotParams:
    """Gains and limits of the built-in autopilot (SI units, normalised surfaces)."""

    profile: str
    # --- roll: bank [rad] -> aileron (RLL2SRV_P/I/D, RLL2SRV_IMAX)
    roll_kp: float  # aileron per rad of bank error
    roll_ki: float  # aileron per rad*s of bank error
    roll_kd: float  # aileron per rad/s of roll rate (damping)
    roll_integrator_max: float  # |aileron| the integrator may hold
    # --- pitch: pitch [rad] -> elevator, with pitch-rate damping (PTCH2SRV_*)
    pitch_kp: float  # elevator per rad of pitch error
    pitch_ki: float  # elevator per rad*s of pitch error
    pitch_kd: float  # elevator per rad/s of pitch rate (damping)
    pitch_integrator_max: float  # |elevator| the integrator may hold
    pitch_turn_ff: float  # elevator per unit of extra load factor 1/cos(bank) - 1 (PTCH2SRV_RLL)
    trim_elevator: float  # elevator of straight level cruise (the integrator's start)
    # --- rudder: yaw damper and turn coordination (YAW2SRV_DAMP, YAW2SRV_RLL)
    yaw_damper_kd: float  # rudder per rad/s of yaw rate beyond the coordinated rate
    rudder_aileron_ff: float  # rudder per unit aileron (cancels adverse yaw)
    # --- limits (LIM_ROLL_CD, LIM_PITCH_MAX/MIN, THR_MIN/MAX)
    max_bank_rad: float
    pitch_max_rad: float
    pitch_min_rad: float
    throttle_min: float
    throttle_max: float
    trim_throttle: float  # throttle of straight level cruise (TRIM_THROTTLE)
    # --- TECS: total energy -> throttle, energy balance -> pitch (TECS_*)
    tecs_height_time_constant_s: float  # height error -> climb rate demand (TECS_TIME_CONST)
    tecs_speed_time_constant_s: float  # airspeed error -> acceleration demand
    tecs_max_climb_rate_mps: float  # TECS_CLMB_MAX
    tecs_max_sink_rate_mps: float  # TECS_SINK_MAX
    tecs_max_accel_mps2: float  # |airspeed rate| demand limit
    tecs_speed_weight: float  # 0 height only .. 2 speed only in the pitch loop (TECS_SPDWEIGHT)
    tecs_throttle_ff: float  # throttle per W/kg of demanded total energy rate
    tecs_throttle_kp: float  # throttle per W/kg of total energy rate error
    tecs_throttle_ki: float  # throttle per J/kg of total energy rate error integrated
    tecs_turn_throttle_ff: float  # throttle per unit of 1/cos^2(bank) - 1 (TECS_RLL2THR)
    tecs_pitch_damping: float  # weight of the energy balance rate error (TECS_PTCH_DAMP)
    tecs_pitch_ki: float  # 1/s on the balance rate error in the pitch integrator (TECS_INTEG_GAIN)
    tecs_speed_filter_radps: float  # natural frequency of the airspeed-rate filter
    # --- L1 guidance (NAVL1_PERIOD, NAVL1_DAMPING)
    l1_period_s: float
    l1_damping: float
    # --- speeds and mission geometry (TRIM_ARSPD_CM, ARSPD_FBW_MIN/MAX, WP_RADIUS, ...)
    cruise_airspeed_mps: float  # true airspeed commanded by default
    min_airspeed_mps: float  # below it TECS gives speed priority
    max_airspeed_mps: float
    acceptance_radius_m: float  # a waypoint is reached within this distance
    loiter_radius_m: float  # default loiter circle radius
    rtl_alt_rel_m: float | None  # RTL altitude above home; None: hold the current (ALT_HOLD_RTL -1)
    # --- runway take-off (TKOFF_*): speeds are calibrated airspeeds (the stall is one)
    gear_height_m: float = 1.2  # CG above the ground when resting on the wheels [m]
    takeoff_rotate_cas_mps: float = 32.3  # rotate at this CAS (TKOFF_ROTATE_SPD): 1.1 x stall
    takeoff_pitch_rad: float = math.radians(10.0)  # NAV_TAKEOFF param1 default (TKOFF_LVL_PITCH)
    takeoff_pitch_rate_radps: float = math.radians(3.0)  # rotation: pitch demand rate limit
    takeoff_roll_elevator: float = 0.0  # elevator on the ground roll before rotating [-1, 1]
    takeoff_max_bank_rad: float = math.radians(10.0)  # bank limit in the take-off climb
    takeoff_min_cas_mps: float = 35.0  # the climb lowers the nose below this CAS
    # --- steering on the runway: rudder (nose wheel and rudder) on a runway line
    ground_steer_kp: float = 3.0  # rudder per rad of heading error
    ground_steer_kd: float = 1.0  # rudder per rad/s of yaw rate
    ground_lookahead_m: float = 30.0  # heading demand atan(cross-track / lookahead) [m]
    # --- landing (LAND_*, TECS_LAND_*): glide slope, flare, rollout
    land_glide_slope_rad: float = math.radians(4.0)  # approach path angle
    land_approach_cas_mps: float = 38.0  # approach CAS (TECS_LAND_ARSPD): 1.3 x stall
    land_flare_height_m: float = 6.0  # flare below this wheel height (LAND_FLARE_ALT) [m]
    land_flare_sink_mps: float = 0.4  # sink rate aimed at in the flare (TECS_LAND_SINK)
    land_flare_pitch_max_rad: float = math.radians(10.0)  # pitch limit in the flare
    land_max_bank_rad: float = math.radians(10.0)  # bank limit below twice the flare height
    land_touchdown_height_m: float = 0.3  # wheels this low [m] count as touched down
    land_brake: float = 1.0  # wheel brakes in the rollout [0, 1]
    land_brake_delay_s: float = 2.0  # brakes this long after touchdown (nose wheel down) [s]
    land_stopped_speed_mps: float = 0.5  # ground speed [m/s] below which the rollout is done
    # --- failsafes (FS_GCS_ENABL, FS_LONG_TIMEOUT, FENCE_RADIUS, FENCE_ALT_MIN)
    fs_gcs_enable: int = 0  # ground-station heartbeat loss: 0 continue, 1 RTL
    fs_gcs_timeout_s: float = 20.0  # heartbeat silence before the GCS failsafe [s]
    min_alt_rel_m: float = 0.0  # altitude floor above home in AUTO/RTL/LOITER/GUIDED; 0: off
    min_alt_margin_m: float = 10.0  # climb this far above the floor before going on [m]
    fence_radius_m: float = 0.0  # geofence circle about home; 0: off (FENCE_RADIUS)
    # --- rates (SCHED_LOOP_RATE; ArduPlane's navigate task): attitude and TECS run at
    # loop_rate_hz (a divisor of the physics rate: sitl.autopilot.flight.loop), navigation
    # (mission, L1, failsafe checks) at nav_rate_hz; controls are held in between
    loop_rate_hz: float = ARDUPLANE_SCHED_LOOP_RATE_HZ  # [Hz]
    nav_rate_hz: float = ARDUPLANE_NAVIGATE_RATE_HZ  # [Hz]

    def __post_init__(self) -> None:
        """Refuse limits that cannot hold (ValueError)."""
        problems = [
            f"{f.name} is not a finite number"
            for f in fields(self)
            if isinstance(getattr(self, f.name), float) and not math.isfinite(getattr(self, f.name))
        ]
        if not 0.0 < self.max_bank_rad < math.radians(80.0):
            problems.append("max_bank_rad outside (0, 80 deg)")
        if not self.pitch_min_rad < 0.0 < self.pitch_max_rad:
            problems.append("pitch limits must straddle 0")
        if not 0.0 <= self.throttle_min < self.throttle_max <= 1.0:
            problems.append("throttle limits outside 0 <= min < max <= 1")
        if not 0.0 <= self.tecs_speed_weight <= 2.0:
            problems.append("tecs_speed_weight outside [0, 2]")
        if not 0.0 < self.min_airspeed_mps < self.cruise_airspeed_mps < self.max_airspeed_mps:
            problems.append("airspeeds must be min < cruise < max")
        if self.l1_period_s <= 0.0 or self.l1_damping <= 0.0:
            problems.append("L1 period and damping must be positive")
        if self.acceptance_radius_m <= 0.0 or self.loiter_radius_m <= 0.0:
            problems.append("acceptance and loiter radii must be positive")
        problems.extend(self._ground_problems())
        if problems:
            raise ValueError(f"autopilot params {self.profile!r}: " + "; ".join(problems))

    def airspeed_refusal(self, speed_mps: float) -> str | None:
        """Why a commanded airspeed [m/s] is refused (None: it may be flown).

        The one check of DO_CHANGE_SPEED, as a command and as a mission item: within
        ``min_airspeed_mps``..``max_airspeed_mps``.
        """
        if not self.min_airspeed_mps <= speed_mps <= self.max_airspeed_mps:
            return (
                f"speed {speed_mps:g} m/s outside "
                f"{self.min_airspeed_mps:g}..{self.max_airspeed_mps:g} m/s"
            )
        return None

    def _ground_problems(self) -> list[str]:
        """The take-off, landing and failsafe fields that cannot hold."""
        problems = []
        if self.gear_height_m < 0.0:
            problems.append("gear_height_m must be >= 0")
        if self.takeoff_rotate_cas_mps <= 0.0 or self.takeoff_min_cas_mps <= 0.0:
            problems.append("takeoff_rotate_cas_mps and takeoff_min_cas_mps must be positive")
        if not 0.0 < self.takeoff_pitch_rad <= self.pitch_max_rad:
            problems.append("takeoff_pitch_rad outside (0, pitch_max_rad]")
        if self.takeoff_pitch_rate_radps <= 0.0:
            problems.append("takeoff_pitch_rate_radps must be positive")
        if not -1.0 <= self.takeoff_roll_elevator <= 1.0:
            problems.append("takeoff_roll_elevator outside [-1, 1]")
        for name in ("takeoff_max_bank_rad", "land_max_bank_rad"):
            if not 0.0 < getattr(self, name) <= self.max_bank_rad:
                problems.append(f"{name} outside (0, max_bank_rad]")
        if self.ground_steer_kp < 0.0 or self.ground_steer_kd < 0.0:
            problems.append("ground steering gains must be >= 0")
        if self.ground_lookahead_m <= 0.0:
            problems.append("ground_lookahead_m must be positive")
        if not 0.0 < self.land_glide_slope_rad < math.radians(15.0):
            problems.append("land_glide_slope_rad outside (0, 15 deg)")
        if self.land_approach_cas_mps <= 0.0:
            problems.append("land_approach_cas_mps must be positive")
        if self.land_flare_height_m <= self.land_touchdown_height_m:
            problems.append("land_flare_height_m must exceed land_touchdown_height_m")
        if self.land_touchdown_height_m <= 0.0 or self.land_flare_sink_mps <= 0.0:
            problems.append("land_touchdown_height_m and land_flare_sink_mps must be positive")
        if not 0.0 < self.land_flare_pitch_max_rad <= self.pitch_max_rad:
            problems.append("land_flare_pitch_max_rad outside (0, pitch_max_rad]")
        if not 0.0 <= self.land_brake <= 1.0:
            problems.append("land_brake outside [0, 1]")
        if self.land_brake_delay_s < 0.0 or self.land_stopped_speed_mps <= 0.0:
            problems.append("land_brake_delay_s must be >= 0 and land_stopped_speed_mps > 0")
        if self.fs_gcs_enable not in (0, 1):
            problems.append("fs_gcs_enable must be 0 (continue) or 1 (RTL)")
        if self.fs_gcs_timeout_s <= 0.0:
            problems.append("fs_gcs_timeout_s must be positive")
        if self.min_alt_rel_m < 0.0 or self.min_alt_margin_m < 0.0:
            problems.append("min_alt_rel_m and min_alt_margin_m must be >= 0 (0: off)")
        if not 0.0 < self.nav_rate_hz <= self.loop_rate_hz:
            problems.append("rates must be 0 < nav_rate_hz <= loop_rate_hz")
        if self.fence_radius_m < 0.0:
            problems.append("fence_radius_m must be >= 0 (0: off)")
        elif 0.0 < self.fence_radius_m <= self.loiter_radius_m + self.acceptance_radius_m:
            problems.append(
                "fence_radius_m must exceed the RTL loiter (loiter + acceptance radius)"
            )
        return problems


# c172: the JSBSim-matched Cessna 172 (sitl/profile/data/c172.toml) at 50 m/s TAS. Trim
# values from sitl.sim.trim at 50 m/s, 2600 m MSL, ISA (elevator 0.022, throttle 0.776:
# kept at 0.77, ArduPlane's TRIM_THROTTLE is a whole percent).
# The load factor feed-forward is the TurnPilot's of tests/sitl/sim/test_world.py (0.45).
# roll_kp 2.4 (2.0 before issue 17): with JSBSim's dihedral (the side force 0.63 m above
# the CG) and C_lr(alpha) the spiral converges and the bank holds less by itself; 2.4
# brings the cross-track RMS of every golden suite and shipped mission below its figure
# before (2.8 does better still in the air but lands the crosswind test at 2.07 m/s of
# sink against its 2.0 bound).
# Then a coordinate search over the other gains on the five golden missions
# (tests/golden_missions, each figure against its value before issue 17): pitch_kp 1.6
# (2.0) and pitch_kd 0.6 (0.5) for the elevator now ~27% stronger in the slipstream;
# yaw_damper_kd 0.6 (1.0) for the stronger rudder; tecs_speed_time_constant_s 3.0 (5.0),
# tecs_throttle_kp 0.0005 (0.003) and tecs_max_climb_rate_mps 3.8 (4.0) so the speed holds
# in the full-throttle climbs. Measured, before issue 17 -> now: square-calm airspeed
# error max 1.30 -> 1.09 m/s, RMS 0.48 -> 0.41 (1.68 and 0.60 with the old pitch and TECS
# gains); cross-track max of the runway circuits 3.8-4.9 -> 2.4-4.2 m; every cross-track
# RMS lower. Worse: the altitude RMS, +4.6-6.0% in the runway circuits, +13% square-calm,
# +7% square-wind, nearly all in the climbs, where the throttle is full: flown with these
# gains, the model before issue 17 climbs the square's 50 m in 21.2 s, the new one in
# 24.8 s (physics: 1.96 against 2.44 m/s 15-40 m below the target). The gains' own part,
# from the old model flown with them: +2.6% square-calm, +3.7% square-wind, +0.4-1.2% in
# the circuits (speed before height in the climbs and turns).
C172_PARAMS = AutopilotParams(
    profile="c172",
    roll_kp=2.4,
    roll_ki=0.2,
    roll_kd=0.5,
    roll_integrator_max=0.2,
    pitch_kp=1.6,
    pitch_ki=0.5,
    pitch_kd=0.6,
    pitch_integrator_max=0.4,
    pitch_turn_ff=0.45,
    trim_elevator=0.022,
    yaw_damper_kd=0.6,
    rudder_aileron_ff=0.13,  # Cnda / Cndr with the travels: 0.0053*17.5 / (0.043*16)
    max_bank_rad=math.radians(40.0),
    pitch_max_rad=math.radians(15.0),
    pitch_min_rad=math.radians(-15.0),
    throttle_min=0.0,
    throttle_max=1.0,
    trim_throttle=0.77,
    tecs_height_time_constant_s=ARDUPLANE_TECS_TIME_CONST_S,
    tecs_speed_time_constant_s=3.0,  # (ArduPlane's 5 s: the speed sagged in full-throttle climbs)
    tecs_max_climb_rate_mps=3.8,  # the c172's climb at full throttle, 50 m/s, 1950 m: 3.70 m/s
    tecs_max_sink_rate_mps=5.0,
    tecs_max_accel_mps2=1.0,
    tecs_speed_weight=ARDUPLANE_TECS_SPDWEIGHT,
    tecs_throttle_ff=0.007,  # 0.23 throttle above trim climbs ~3.3 m/s: 0.23 / (3.3 g)
    tecs_throttle_kp=0.0005,
    tecs_throttle_ki=0.003,
    tecs_turn_throttle_ff=0.3,
    tecs_pitch_damping=0.5,
    tecs_pitch_ki=0.3,
    tecs_speed_filter_radps=2.0,
    l1_period_s=ARDUPLANE_NAVL1_PERIOD_S,
    l1_damping=ARDUPLANE_NAVL1_DAMPING,
    cruise_airspeed_mps=50.0,
    min_airspeed_mps=35.0,  # clean stall ~26 m/s TAS at 2600 m: 1.35 margin
    max_airspeed_mps=65.0,
    acceptance_radius_m=100.0,
    loiter_radius_m=500.0,
    rtl_alt_rel_m=None,
)

# book-c172: R. A. Motes' model (sitl/profile/data/book-c172.toml), which trims at 44 m/s
# with alpha 0 at sea level and whose lift hardly changes with alpha (C_Lalpha 0.01):
# the same structure with the book's cruise speed; the gains are scaled to its
# weaker elevator (C_mde 0.2 against the c172's 0.55 per unit travel) and its strong
# artificial rate damping (k_P 4, k_Q 1, k_R 1.2 1/s). With lift nearly independent of
# alpha, a bank needs speed rather than pitch to hold height, so the bank limit is
# low. Measured on a 3 km square at 1000 m (sea-level book air): all waypoints
# reached, altitude within 9 m and airspeed within 1.7 m/s through the turns; not
# flown by the circuit test.
BOOK_C172_PARAMS = replace(
    C172_PARAMS,
    profile="book-c172",
    # the c172's values before issue 17 retuned them: the book's flight unchanged
    roll_kp=2.0,
    roll_kd=0.2,
    pitch_kp=4.0,
    pitch_ki=1.0,
    pitch_kd=0.5,
    pitch_integrator_max=0.5,
    pitch_turn_ff=0.5,
    trim_elevator=0.0,
    yaw_damper_kd=1.0,
    rudder_aileron_ff=0.0,  # the book's C_nda is 0: no adverse yaw
    max_bank_rad=math.radians(20.0),  # steeper turns lose height: lift grows with V^2 only
    tecs_max_climb_rate_mps=3.0,
    tecs_max_sink_rate_mps=4.0,
    tecs_speed_time_constant_s=ARDUPLANE_TECS_TIME_CONST_S,
    tecs_throttle_kp=0.003,
    cruise_airspeed_mps=44.0,
    max_airspeed_mps=60.0,
    loiter_radius_m=600.0,  # 44 m/s at 20 deg bank turns on a 542 m radius
)

PARAMS_BY_PROFILE = {p.profile: p for p in (C172_PARAMS, BOOK_C172_PARAMS)}


def params_for(profile: str) -> AutopilotParams:
    """The default gains and limits of an aircraft profile by name (KeyError if none)."""
    try:
        return PARAMS_BY_PROFILE[profile]
    except KeyError:
        known = ", ".join(PARAMS_BY_PROFILE)
        raise KeyError(f"no autopilot params for {profile!r} (known: {known})") from None
