"""JSBSim's c172p flown through the manoeuvres of sitl.sim.manoeuvres, as a Response.

The aircraft is loaded as in jsbsim_reference (2450 lb, fuel frozen, terrain 1000 ft below
sea level), trimmed level by JSBSim's full trim (``do_trim(1)``: throttle, pitch trim,
aileron and rudder, so its propeller torque and p-factor are trimmed out) and flown at its
own 120 Hz. The manoeuvre's change is added to the trimmed command with JSBSim's signs: its
``fcs/elevator-cmd-norm`` and ``fcs/rudder-cmd-norm`` are the opposite of ours (+ elevator
is trailing edge down, + rudder trailing edge left), its aileron command the same.
Normalised commands mean the same travel in both models (elevator 28 deg up / 23 down,
rudder +-16 deg; JSBSim's left aileron -20/+15 deg, ours +-17.5 deg).
"""

import functools
import math

import jsbsim_reference as ref
import numpy as np

from sitl.sim.manoeuvres import Manoeuvre, Response

G_FTPS2 = 9.80665 / ref.FT_M
"""Standard gravity, ft/s^2 (JSBSim's weight is in lbf, its forces in lbf)."""
SIGNS = {"aileron": 1.0, "elevator": -1.0, "rudder": -1.0}
"""JSBSim's command for one of ours, per surface."""
COMMANDS = {
    "aileron": "fcs/aileron-cmd-norm",
    "elevator": "fcs/elevator-cmd-norm",
    "rudder": "fcs/rudder-cmd-norm",
}


@functools.cache
def fly(alt_m: float, airspeed_mps: float, manoeuvre: Manoeuvre, duration_s: float) -> Response:
    """Trim c172p level at ``airspeed_mps`` [m/s TAS], ``alt_m`` [m], fly ``manoeuvre`` for
    ``duration_s`` [s]; one sample per JSBSim step from t = 0."""
    with ref._quiet():
        fdm = ref._new_fdm(alt_m)
        fdm["ic/vt-fps"] = airspeed_mps / ref.FT_M
        fdm["ic/gamma-rad"] = 0.0
        fdm.run_ic()
        fdm.do_trim(1)
        command = COMMANDS[manoeuvre.surface]
        trimmed = fdm[command]
        weight_lbf = fdm["inertia/weight-lbs"]
        dt = fdm.get_delta_t()
        rows = []
        for k in range(round(duration_s / dt) + 1):
            t = k * dt
            fdm[command] = trimmed + SIGNS[manoeuvre.surface] * manoeuvre.input(t)
            if k > 0:
                fdm.run()
            rows.append(
                (t, fdm["velocities/p-rad_sec"], fdm["velocities/q-rad_sec"],
                 fdm["velocities/r-rad_sec"], fdm["aero/alpha-rad"], fdm["aero/beta-rad"],
                 fdm["attitude/phi-rad"], fdm["attitude/theta-rad"],
                 fdm["velocities/vt-fps"] * ref.FT_M,
                 -fdm["forces/fbz-total-lbs"] / weight_lbf)
            )  # fmt: skip
    columns = [np.array(c) for c in zip(*rows, strict=True)]
    if not np.all(np.isfinite(np.concatenate(columns))):
        raise RuntimeError(f"c172p departed in {manoeuvre}")
    return Response(*columns)


def slipstream_ratio(alt_m: float, airspeed_mps: float, throttle: float | None = None) -> float:
    """JSBSim's ``aero/function/qbar-induced-psf`` over ``aero/qbar-psf`` in a level trim
    (throttle None) or with the airframe held at the trim and the throttle set [-]."""
    with ref._quiet():
        fdm = ref._new_fdm(alt_m)
        fdm["ic/vt-fps"] = airspeed_mps / ref.FT_M
        fdm.run_ic()
        fdm.do_trim(1)
        if throttle is not None:
            fdm["fcs/throttle-cmd-norm"] = throttle
            ref._settle_engine(fdm)
        return float(fdm["aero/function/qbar-induced-psf"] / fdm["aero/qbar-psf"])


def degrees(angle_rad: float) -> float:
    """rad to deg."""
    return math.degrees(angle_rad)
