"""The stick modes: MANUAL, STABILIZE and FBWA flown from the pilot's sticks.

ArduPlane's meanings (ArduPlane/mode_manual.cpp, mode_stabilize.cpp, mode_fbwa.cpp):
MANUAL passes the sticks to the surfaces; STABILIZE holds the wings level and the
nose on the horizon with the sticks added on top; FBWA makes the roll stick a bank
demand (to ``max_bank_rad``) and the pitch stick a pitch demand (to
``pitch_max_rad`` up, ``pitch_min_rad`` down), flown by the attitude loops.
"""

from sitl.autopilot.control.attitude import AttitudeState, attitude_step
from sitl.autopilot.estimator import Estimate
from sitl.autopilot.modes import Mode, PilotInput
from sitl.autopilot.params import AutopilotParams
from sitl.limits import clip_python as clip
from sitl.model.state import Controls


def stick_controls(
    mode: Mode,
    stick: PilotInput,
    estimate: Estimate,
    attitude: AttitudeState,
    params: AutopilotParams,
    dt_s: float,
) -> tuple[Controls, float, float, AttitudeState]:
    """(controls, bank demand [rad], pitch demand [rad], attitude loops' new state).

    ``mode`` one of ``STICK_MODES``; with no throttle on the stick, the trim throttle.
    MANUAL reports the estimate's roll and pitch as its demands, STABILIZE level.
    """
    p = params
    throttle = p.trim_throttle if stick.throttle is None else stick.throttle
    if mode is Mode.MANUAL:
        controls = Controls(
            aileron=stick.roll, elevator=stick.pitch, rudder=stick.yaw, throttle=throttle
        )
        return controls, estimate.roll_rad, estimate.pitch_rad, attitude
    if mode is Mode.FBWA:
        bank = stick.roll * p.max_bank_rad
        pitch = stick.pitch * (p.pitch_max_rad if stick.pitch > 0.0 else -p.pitch_min_rad)
        controls, attitude = attitude_step(bank, pitch, throttle, estimate, attitude, p, dt_s)
        return controls, bank, pitch, attitude
    # STABILIZE: wings level and the nose on the horizon, the sticks added on top
    level, attitude = attitude_step(0.0, 0.0, throttle, estimate, attitude, p, dt_s)
    controls = Controls(
        aileron=clip(level.aileron + stick.roll, -1.0, 1.0),
        elevator=clip(level.elevator + stick.pitch, -1.0, 1.0),
        rudder=clip(level.rudder + stick.yaw, -1.0, 1.0),
        throttle=level.throttle,
    )
    return controls, 0.0, 0.0, attitude
