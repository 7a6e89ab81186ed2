"""The GPS-loss hold: heading and altitude held on the gyros while the GPS is lost.

The failsafe (failsafe.py) decides when the hold flies and what it holds (the
heading and the altitude at the loss); this module flies it. Without the GPS the
estimator's roll comes from the accelerometer, which a coordinated turn fools (it
reads "level" in a steady bank), and a wing leveller on it spirals. So the hold
keeps its own roll: the estimate's roll at the loss, then the gyros' Euler roll
rate integrated, pulled over GPS_HOLD_ROLL_TIME_S toward the bank of a coordinated
turn at the measured yaw rate, atan(V r / g) (a turn coordinator's reference); and
its own heading, a directional gyro (the estimator's magnetic heading is levelled
with its drifting attitude: slaving the gyro to it over 30 s turned the aircraft
10 deg off; measured). The demand is the bank of a turn at r_cmd (the heading error
turned out over HEADING_HOLD_TIME_CONSTANT_S, within GPS_HOLD_MAX_TURN_RATE_RADPS
and the take-off's bank limit), moved into the estimate's frame by the estimate's
roll less the hold's. (Feeding the yaw rate back directly rings: r lags the bank by
about a second; measured.)
"""

import math

from sitl.autopilot.control.attitude import MIN_CONTROL_AIRSPEED_MPS
from sitl.autopilot.control.takeoff import wrap_pi
from sitl.autopilot.estimator import Estimate
from sitl.constants import STANDARD_GRAVITY_MPS2
from sitl.frames import euler_rates
from sitl.limits import clip_python as clip

# The heading error is turned out over this time [s], at a turn rate within a
# standard-rate turn's 3 deg/s (the bank limit: takeoff_max_bank_rad).
HEADING_HOLD_TIME_CONSTANT_S = 10.0
GPS_HOLD_MAX_TURN_RATE_RADPS = math.radians(3.0)
# The hold's own roll (gyro-integrated) is pulled toward the coordinated turn's bank
# over this time [s]: long against the ~1 s lag of the yaw rate behind the bank,
# short against the drift of a bias-corrected gyro.
GPS_HOLD_ROLL_TIME_S = 10.0


class GpsLossHold:
    """The hold's own roll and heading (None: not holding; taken from the estimate)."""

    def __init__(self) -> None:
        """Not holding."""
        self.roll_rad: float | None = None  # the hold's gyro-integrated roll [rad]
        self.heading_rad: float | None = None  # its directional gyro [rad, from north]

    def reset(self) -> None:
        """Not holding any more: the next hold starts from the estimate."""
        self.roll_rad = self.heading_rad = None

    def bank_rad(
        self, heading_rad: float, estimate: Estimate, max_bank_rad: float, dt_s: float
    ) -> float:
        """The bank demand [rad, the estimate's frame] that holds ``heading_rad`` for ``dt_s``.

        Advances the hold's roll and heading by ``dt_s`` [s] (see the module docstring).
        """
        p_radps, q_radps, r_radps = estimate.rates_body_radps
        speed = max(estimate.airspeed_mps, MIN_CONTROL_AIRSPEED_MPS)
        g = STANDARD_GRAVITY_MPS2
        roll = estimate.roll_rad if self.roll_rad is None else self.roll_rad
        pitch = estimate.pitch_rad
        roll_rate = euler_rates(roll, pitch, p_radps, q_radps, r_radps)[0]
        turn_bank = math.atan(speed * r_radps / g)
        roll += roll_rate * dt_s + min(dt_s / GPS_HOLD_ROLL_TIME_S, 1.0) * (turn_bank - roll)
        self.roll_rad = roll
        # a directional gyro: the heading at the loss, then the Euler yaw rate integrated
        yaw = estimate.heading_rad if self.heading_rad is None else self.heading_rad
        yaw_rate = euler_rates(roll, pitch, p_radps, q_radps, r_radps)[2]
        self.heading_rad = yaw = wrap_pi(yaw + yaw_rate * dt_s)
        error = wrap_pi(heading_rad - yaw)
        rate_cmd = clip(
            error / HEADING_HOLD_TIME_CONSTANT_S,
            -GPS_HOLD_MAX_TURN_RATE_RADPS,
            GPS_HOLD_MAX_TURN_RATE_RADPS,
        )
        wanted = clip(math.atan(speed * rate_cmd / g), -max_bank_rad, max_bank_rad)
        return wanted + (estimate.roll_rad - roll)
