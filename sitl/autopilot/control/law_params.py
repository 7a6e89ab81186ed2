"""The params the compiled control laws read, as one float array (``law_params``).

The kernels of sitl.autopilot.control.attitude and .tecs take the autopilot's params
as this array (their argument ``P``) and index it with the ``P_*`` constants, one
per name of ``LAW_PARAMS`` in the same order.
"""

from typing import Any

import numpy as np

from sitl.autopilot.params import AutopilotParams

# The fields of AutopilotParams in the array, in its order (P_* below: their indices).
LAW_PARAMS = (
    "tecs_speed_filter_radps",
    "tecs_height_time_constant_s",
    "tecs_max_sink_rate_mps",
    "tecs_max_climb_rate_mps",
    "min_airspeed_mps",
    "max_airspeed_mps",
    "tecs_speed_time_constant_s",
    "tecs_max_accel_mps2",
    "throttle_min",
    "throttle_max",
    "trim_throttle",
    "tecs_throttle_ff",
    "tecs_throttle_kp",
    "tecs_turn_throttle_ff",
    "tecs_throttle_ki",
    "tecs_speed_weight",
    "tecs_pitch_damping",
    "pitch_min_rad",
    "pitch_max_rad",
    "tecs_pitch_ki",
    "roll_kp",
    "roll_kd",
    "roll_ki",
    "roll_integrator_max",
    "trim_elevator",
    "pitch_kp",
    "pitch_kd",
    "pitch_turn_ff",
    "pitch_ki",
    "pitch_integrator_max",
    "yaw_damper_kd",
    "rudder_aileron_ff",
)
(
    P_SPEED_FILTER,
    P_HEIGHT_TC,
    P_MAX_SINK,
    P_MAX_CLIMB,
    P_MIN_AIRSPEED,
    P_MAX_AIRSPEED,
    P_SPEED_TC,
    P_MAX_ACCEL,
    P_THROTTLE_MIN,
    P_THROTTLE_MAX,
    P_TRIM_THROTTLE,
    P_THROTTLE_FF,
    P_THROTTLE_KP,
    P_TURN_THROTTLE_FF,
    P_THROTTLE_KI,
    P_SPEED_WEIGHT,
    P_PITCH_DAMPING,
    P_PITCH_MIN,
    P_PITCH_MAX,
    P_TECS_PITCH_KI,
    P_ROLL_KP,
    P_ROLL_KD,
    P_ROLL_KI,
    P_ROLL_INTEGRATOR_MAX,
    P_TRIM_ELEVATOR,
    P_PITCH_KP,
    P_PITCH_KD,
    P_PITCH_TURN_FF,
    P_PITCH_KI,
    P_PITCH_INTEGRATOR_MAX,
    P_YAW_DAMPER_KD,
    P_RUDDER_AILERON_FF,
) = range(len(LAW_PARAMS))

# The params last turned into an array, and that array: one entry, replaced when the
# params are another object (AutopilotParams is frozen, so the same object has the
# same values).
_last: list[Any] = [None, None]


def law_params(params: AutopilotParams) -> np.ndarray:
    """The ``LAW_PARAMS`` fields of ``params`` as a float64 array (not to be written to).

    Called again with the same object, it returns the same array.
    """
    if _last[0] is not params:
        _last[1] = np.array([float(getattr(params, name)) for name in LAW_PARAMS])
        _last[0] = params
    array: np.ndarray = _last[1]
    return array
