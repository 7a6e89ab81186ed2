"""The layouts of the flat float64 arrays that the compiled core works on.

The physics kernels take plain arrays (numba compiles them to tight machine code);
this module names every slot once. People use the typed views around them
(``sitl.model.state.State``, ``sitl.profile.aircraft.AircraftProfile``,
``sitl.environment.conditions``).
"""

# --- State x: what the integrator advances -------------------------------------
X_U = 0  # body-x velocity relative to the Earth [m/s]
X_V = 1  # body-y velocity [m/s]
X_W = 2  # body-z velocity [m/s]
X_P = 3  # roll rate, body x [rad/s]
X_Q = 4  # pitch rate, body y [rad/s]
X_R = 5  # yaw rate, body z [rad/s]
X_Q0 = 6  # attitude quaternion body -> NED, scalar part
X_Q1 = 7
X_Q2 = 8
X_Q3 = 9
X_NORTH = 10  # distance flown north of the start over the ground [m]
X_EAST = 11  # distance flown east of the start [m]
X_LAT = 12  # geodetic latitude [rad]
X_LON = 13  # longitude [rad]
X_ALT = 14  # altitude above the Earth model's surface (MSL) [m]
X_PROP_SPEED = 15  # propeller shaft speed [rad/s] (engine models with a propeller)
X_POWER_SETTING = 16  # engine power setting after the throttle lag [0, 1]
N_STATE = 17

# --- Controls u: normalised, positive = the book's positive deflection -----------
U_AILERON = 0  # [-1, 1], + rolls right
U_ELEVATOR = 1  # [-1, 1], + pitches nose up (trailing edge up)
U_RUDDER = 2  # [-1, 1], + yaws nose right
U_THROTTLE = 3  # [0, 1]
U_BRAKE = 4  # wheel brakes, both sides [0, 1]
N_CONTROLS = 5
CONTROL_NAMES = ("aileron", "elevator", "rudder", "throttle", "brake")

# --- Environment e: what the world supplies --------------------------------------
E_ATMOSPHERE = 0  # sitl.environment.atmosphere.ATMOSPHERE_* code
E_EARTH = 1  # sitl.model.navigator.EARTH_* code (navigator and gravity)
E_WIND_N = 2  # wind velocity, the direction the air moves to, NED [m/s]
E_WIND_E = 3
E_WIND_D = 4
E_GROUND_ALT = 5  # elevation of the (flat) ground under the aircraft, MSL [m]
E_ENGINE_FAILED = 6  # 1.0: the engine makes no power (failure injection)
N_ENVIRONMENT = 7
NO_GROUND_ALT_M = -1.0e6  # E_GROUND_ALT when there is no ground to touch (air start)

# --- Aircraft a: the profile and the model switches, SI units ----------------------
A_MASS = 0  # [kg]
A_IXX = 1  # [kg m^2]
A_IYY = 2
A_IZZ = 3
A_IXZ = 4
A_WING_AREA = 5  # S [m^2]
A_SPAN = 6  # b [m]
A_CHORD = 7  # mean aerodynamic chord c-bar [m]
A_INCIDENCE = 8  # iH, horizontal tail incidence [rad]
# drag coefficient terms (per rad where an angle multiplies)
A_CD0 = 9
A_CD_ALPHA = 10
A_CD_IH = 11
A_CD_ELEVATOR = 12
A_CD_INDUCED = 13  # k in C_D += k C_L^2 [-]
# lift
A_CL0 = 14
A_CL_ALPHA = 15
A_CL_IH = 16
A_CL_ELEVATOR = 17
A_CL_Q = 18  # per unit q c / (2V)
A_STALL_ALPHA = 19  # [rad]; 0 disables the stall model
A_STALL_SHARPNESS = 20  # blending rate M of the stall sigmoid [1/rad]
# pitching moment
A_CM0 = 21
A_CM_ALPHA = 22
A_CM_IH = 23
A_CM_ELEVATOR = 24
A_CM_Q = 25  # per unit q c / (2V)
# side force
A_CY_BETA = 26
A_CY_AILERON = 27
A_CY_RUDDER = 28
# rolling moment
A_CROLL_BETA = 29
A_CROLL_AILERON = 30
A_CROLL_RUDDER = 31
A_CROLL_P = 32  # per unit p b / (2V)
A_CROLL_R = 33  # per unit r b / (2V)
A_CROLL_PHI = 34  # the book's dihedral roll feedback, per rad of roll angle
# yawing moment
A_CN_BETA = 35
A_CN_AILERON = 36
A_CN_RUDDER = 37
A_CN_P = 38
A_CN_R = 39
# the book's rate feedback damping [1/s]
A_DAMP_P = 40
A_DAMP_Q = 41
A_DAMP_R = 42
# control surface travel for a normalised command of +-1 [rad]
A_AILERON_MAX = 43
A_ELEVATOR_MAX_UP = 44  # nose-up travel (trailing edge up), for +1
A_ELEVATOR_MAX_DOWN = 45  # nose-down travel, for -1
A_RUDDER_MAX = 46
# propulsion
A_THRUST_STATIC = 47  # full-throttle thrust at rest, sea level [N]
A_POWER = 48  # full-throttle shaft power at sea level [W]; 0: constant thrust
A_PROP_EFFICIENCY = 49  # propulsive efficiency at cruise [-]
A_THROTTLE_EXPONENT = 50  # thrust fraction = throttle ** n (1: linear, the book) [-]
# model switches (1.0 on, 0.0 off)
A_OPT_HIGH_ALPHA = 51  # the book's high-angle-of-attack force rotation
A_OPT_DIHEDRAL = 52  # the book's dihedral roll feedback term
A_OPT_DAMPING = 53  # rate damping: the book's k terms and the rate derivatives
# beyond the book (all 0 in book-c172): where the loads act, rate terms that vary with
# alpha, the propeller's slipstream on the tail
A_AERO_REF_X = 54  # aerodynamic reference point from the CG, body x (forward) [m]
A_AERO_REF_Z = 55  # aerodynamic reference point from the CG, body z (down) [m]
A_THRUST_Z = 56  # the thrust line from the CG, body z (down) [m]
A_RATE_ALPHA_MAX = 57  # the alpha-dependent rate terms vary over alpha in [0, this] [rad]
A_CROLL_R_ALPHA = 58  # d C_lr / d alpha [1/rad], per unit r b / (2V)
A_CY_P = 59  # per unit p b / (2V), at alpha 0
A_CY_P_ALPHA = 60  # d C_Yp / d alpha [1/rad]
A_CY_R = 61  # per unit r b / (2V), at alpha 0
A_CY_R_ALPHA = 62  # d C_Yr / d alpha [1/rad]
A_TAIL_SLIPSTREAM = 63  # share of the slipstream's dynamic pressure on elevator and rudder [-]
A_CL_ALPHA_DOT = 64  # per unit alpha' c / (2V)
A_CM_ALPHA_DOT = 65  # per unit alpha' c / (2V)
A_CD_ELEVATOR_MAGNITUDE = 66  # C_D per rad of |elevator| [1/rad]
A_CD_BETA_MAGNITUDE = 67  # C_D per rad of |beta| [1/rad]
A_WIND_AXES = 68  # 1: drag, side force and lift rotated to body axes by alpha and beta
# blocks owned by one model each; the model names its slots as offsets in the block
A_GEAR_BLOCK = 69  # sitl.model.gear: wheels, structure contact points, touchdown limits
GEAR_BLOCK_SIZE = 64
A_ENGINE_BLOCK = (
    A_GEAR_BLOCK + GEAR_BLOCK_SIZE
)  # sitl.model.powerplant.propulsion: engine and propeller
ENGINE_BLOCK_SIZE = 64
N_AIRCRAFT = A_ENGINE_BLOCK + ENGINE_BLOCK_SIZE
