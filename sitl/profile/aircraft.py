"""Aircraft profiles: one TOML file per aircraft under sitl/profile/data/, validated on load.

Every number in a profile is an inline table with its value, unit and source:

    [mass]
    mass = { value = 1111.0, unit = "kg", source = "book" }

The unit is checked against the field's dimension and converted to SI (degrees to
radians, per-degree to per-radian, horsepower to watts); the source must name an
entry of the file's [sources] table. Any problem raises AircraftProfileError naming
the file and the field.
"""

import math
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from sitl.model import layout
from sitl.model.powerplant.propulsion import Propulsion
from sitl.profile.actuators import ActuatorMap
from sitl.profile.gear import LandingGear
from sitl.profile.schema import AircraftProfileError, ScalarSection
from sitl.profile.schema import number as _number
from sitl.profile.servos import ServoMap

__all__ = ["AircraftProfile", "AircraftProfileError", "ModelOptions", "list_aircraft",
           "load_aircraft", "parse_profile", "read_profile_document"]  # fmt: skip

PROFILE_DIR = Path(__file__).with_name("data")


@dataclass(frozen=True)
class Geometry(ScalarSection):
    """Reference geometry: wing area S [m^2], span b [m], mean chord c-bar [m].

    Where the loads act, from the CG in body FRD [m] (0: at the CG, the book): the
    aerodynamic reference point (the coefficients' moments are about it) and the
    thrust line's height (+ below the CG).
    """

    wing_area: float = _number("area", slot=layout.A_WING_AREA)
    span: float = _number("length", slot=layout.A_SPAN)
    mean_chord: float = _number("length", slot=layout.A_CHORD)
    aero_reference_x: float = _number("length", 0.0, layout.A_AERO_REF_X)
    aero_reference_z: float = _number("length", 0.0, layout.A_AERO_REF_Z)
    thrust_line_z: float = _number("length", 0.0, layout.A_THRUST_Z)


@dataclass(frozen=True)
class MassProperties(ScalarSection):
    """Mass [kg] and inertia about body axes through the CG [kg m^2]."""

    mass: float = _number("mass", slot=layout.A_MASS)
    ixx: float = _number("inertia", slot=layout.A_IXX)
    iyy: float = _number("inertia", slot=layout.A_IYY)
    izz: float = _number("inertia", slot=layout.A_IZZ)
    ixz: float = _number("inertia", slot=layout.A_IXZ)


@dataclass(frozen=True)
class Aerodynamics(ScalarSection):
    """Non-dimensional coefficients (per rad for angle terms, SI angles in rad).

    drag/lift/pitch/side/roll/yaw are the book's C_D, C_L, C_m, C_Y, C_l, C_n; the
    suffix is what multiplies: alpha, beta, ih (tail incidence), the surface
    deflections, q/p/r (non-dimensional rates), phi (the book's dihedral feedback),
    alpha_dot (per unit alpha' c / 2V), ``_magnitude`` (per rad of the angle's
    magnitude: drag either way). Beyond the book (0 by default): ``_alpha`` terms vary
    a rate derivative linearly with alpha over [0, rate_alpha_max] (held outside);
    ``tail_slipstream`` is the share of the propeller slipstream's dynamic pressure on
    the elevator's and rudder's moments; ``wind_axes`` 1 rotates drag, side force and
    lift to the body by alpha and beta.
    """

    incidence: float = _number("angle", 0.0, layout.A_INCIDENCE)
    drag_0: float = _number("coefficient", slot=layout.A_CD0)
    drag_alpha: float = _number("per_angle", slot=layout.A_CD_ALPHA)
    drag_ih: float = _number("per_angle", 0.0, layout.A_CD_IH)
    drag_elevator: float = _number("per_angle", slot=layout.A_CD_ELEVATOR)
    drag_induced: float = _number("coefficient", 0.0, layout.A_CD_INDUCED)
    drag_elevator_magnitude: float = _number("per_angle", 0.0, layout.A_CD_ELEVATOR_MAGNITUDE)
    drag_beta_magnitude: float = _number("per_angle", 0.0, layout.A_CD_BETA_MAGNITUDE)
    lift_0: float = _number("coefficient", slot=layout.A_CL0)
    lift_alpha: float = _number("per_angle", slot=layout.A_CL_ALPHA)
    lift_ih: float = _number("per_angle", 0.0, layout.A_CL_IH)
    lift_elevator: float = _number("per_angle", slot=layout.A_CL_ELEVATOR)
    lift_q: float = _number("coefficient", 0.0, layout.A_CL_Q)
    lift_alpha_dot: float = _number("coefficient", 0.0, layout.A_CL_ALPHA_DOT)
    pitch_0: float = _number("coefficient", slot=layout.A_CM0)
    pitch_alpha: float = _number("per_angle", slot=layout.A_CM_ALPHA)
    pitch_ih: float = _number("per_angle", 0.0, layout.A_CM_IH)
    pitch_elevator: float = _number("per_angle", slot=layout.A_CM_ELEVATOR)
    pitch_q: float = _number("coefficient", 0.0, layout.A_CM_Q)
    pitch_alpha_dot: float = _number("coefficient", 0.0, layout.A_CM_ALPHA_DOT)
    side_beta: float = _number("per_angle", slot=layout.A_CY_BETA)
    side_aileron: float = _number("per_angle", slot=layout.A_CY_AILERON)
    side_rudder: float = _number("per_angle", slot=layout.A_CY_RUDDER)
    side_p: float = _number("coefficient", 0.0, layout.A_CY_P)
    side_p_alpha: float = _number("per_angle", 0.0, layout.A_CY_P_ALPHA)
    side_r: float = _number("coefficient", 0.0, layout.A_CY_R)
    side_r_alpha: float = _number("per_angle", 0.0, layout.A_CY_R_ALPHA)
    roll_beta: float = _number("per_angle", slot=layout.A_CROLL_BETA)
    roll_aileron: float = _number("per_angle", slot=layout.A_CROLL_AILERON)
    roll_rudder: float = _number("per_angle", slot=layout.A_CROLL_RUDDER)
    roll_p: float = _number("coefficient", 0.0, layout.A_CROLL_P)
    roll_r: float = _number("coefficient", 0.0, layout.A_CROLL_R)
    roll_r_alpha: float = _number("per_angle", 0.0, layout.A_CROLL_R_ALPHA)
    rate_alpha_max: float = _number("angle", 0.0, layout.A_RATE_ALPHA_MAX)
    tail_slipstream: float = _number("coefficient", 0.0, layout.A_TAIL_SLIPSTREAM)
    wind_axes: float = _number("coefficient", 0.0, layout.A_WIND_AXES)

    def validate(self, where: str) -> None:
        """``wind_axes`` is a switch: 0 or 1."""
        if self.wind_axes not in (0.0, 1.0):
            raise AircraftProfileError(f"{where}.wind_axes: 0 (the book's) or 1")

    roll_phi: float = _number("per_angle", 0.0, layout.A_CROLL_PHI)
    yaw_beta: float = _number("per_angle", slot=layout.A_CN_BETA)
    yaw_aileron: float = _number("per_angle", slot=layout.A_CN_AILERON)
    yaw_rudder: float = _number("per_angle", slot=layout.A_CN_RUDDER)
    yaw_p: float = _number("coefficient", 0.0, layout.A_CN_P)
    yaw_r: float = _number("coefficient", 0.0, layout.A_CN_R)


@dataclass(frozen=True)
class Stall(ScalarSection):
    """Stall: angle of attack [rad] where the lift breaks, and the blend rate M [1/rad].

    An angle of 0 means no stall model (the book's linear lift at every alpha).
    """

    optional = True

    alpha: float = _number("angle", 0.0, layout.A_STALL_ALPHA)
    sharpness: float = _number("per_angle", 50.0, layout.A_STALL_SHARPNESS)


@dataclass(frozen=True)
class Damping(ScalarSection):
    """The book's rate feedback: P' -= k_p P etc. [1/s]."""

    optional = True

    k_p: float = _number("rate", 0.0, layout.A_DAMP_P)
    k_q: float = _number("rate", 0.0, layout.A_DAMP_Q)
    k_r: float = _number("rate", 0.0, layout.A_DAMP_R)


@dataclass(frozen=True)
class ControlLimits(ScalarSection):
    """Surface travel [rad] for a normalised command of +-1 (elevator: up = nose up)."""

    aileron_max: float = _number("angle", slot=layout.A_AILERON_MAX)
    elevator_max_up: float = _number("angle", slot=layout.A_ELEVATOR_MAX_UP)
    elevator_max_down: float = _number("angle", slot=layout.A_ELEVATOR_MAX_DOWN)
    rudder_max: float = _number("angle", slot=layout.A_RUDDER_MAX)


@dataclass(frozen=True)
class ModelOptions:
    """Switches of the book's model terms; all on by default."""

    high_alpha: bool = True  # the high-angle-of-attack rotation of lift and drag
    dihedral: bool = True  # the dihedral roll feedback C_ldi phi
    damping: bool = True  # the k_P, k_Q, k_R feedback and the rate derivatives


# (each with ``optional`` and ``from_table``)
_SECTIONS: dict[str, type[ScalarSection | Propulsion | ActuatorMap | ServoMap]] = {
    "geometry": Geometry,
    "mass": MassProperties,
    "aerodynamics": Aerodynamics,
    "stall": Stall,
    "damping": Damping,
    "controls": ControlLimits,
    "propulsion": Propulsion,
    "gear": LandingGear,
    "actuators": ActuatorMap,
    "servos": ServoMap,
}


@dataclass(frozen=True)
class AircraftProfile:
    """A validated aircraft, SI units.

    ``sources`` maps "section.field" to a key of ``references`` (key -> citation).
    """

    name: str
    description: str
    geometry: Geometry
    mass: MassProperties
    aerodynamics: Aerodynamics
    stall: Stall
    damping: Damping
    controls: ControlLimits
    propulsion: Propulsion
    gear: LandingGear
    actuators: ActuatorMap = field(default_factory=ActuatorMap)
    servos: ServoMap = field(default_factory=ServoMap)  # ArduPilot's outputs
    sources: dict[str, str] = field(default_factory=dict, compare=False)
    references: dict[str, str] = field(default_factory=dict, compare=False)

    def pack(self, options: ModelOptions | None = None) -> np.ndarray:
        """The aircraft vector (sitl.model.layout A_*) for the compiled core."""
        options = options or ModelOptions()
        a = np.zeros(layout.N_AIRCRAFT)
        for section_name in _SECTIONS:
            getattr(self, section_name).pack_into(a)
        a[layout.A_OPT_HIGH_ALPHA] = float(options.high_alpha)
        a[layout.A_OPT_DIHEDRAL] = float(options.dihedral)
        a[layout.A_OPT_DAMPING] = float(options.damping)
        return a


def _check_physics(origin: str, p: AircraftProfile) -> None:
    """Refuse values that would make the equations meaningless."""
    positive = {
        "geometry.wing_area": p.geometry.wing_area,
        "geometry.span": p.geometry.span,
        "geometry.mean_chord": p.geometry.mean_chord,
        "mass.mass": p.mass.mass,
        "mass.ixx": p.mass.ixx,
        "mass.iyy": p.mass.iyy,
        "mass.izz": p.mass.izz,
    }
    for name, value in positive.items():
        if value <= 0.0:
            raise AircraftProfileError(f"{origin}: {name}: must be > 0, got {value}")
    if p.mass.ixx * p.mass.izz <= p.mass.ixz**2:
        raise AircraftProfileError(f"{origin}: mass.ixz: Ixx Izz - Ixz^2 must be > 0")
    for f in fields(ControlLimits):
        value = getattr(p.controls, f.name)
        if not 0.0 <= value < math.pi / 2:
            raise AircraftProfileError(f"{origin}: controls.{f.name}: must be in [0, 90) deg")
    if p.stall.alpha < 0.0 or p.stall.sharpness <= 0.0:
        raise AircraftProfileError(f"{origin}: stall: alpha must be >= 0, sharpness > 0")


def parse_profile(origin: str, document: dict[str, Any]) -> AircraftProfile:
    """A profile from a parsed TOML document; ``origin`` names it in errors."""
    known_top = {"name", "description", "sources", *_SECTIONS}
    for key in document:
        if key not in known_top:
            raise AircraftProfileError(f"{origin}: {key}: unknown section or key")
    for key in ("name", "description", "sources"):
        if key not in document:
            raise AircraftProfileError(f"{origin}: {key}: missing (required)")
    raw_sources = document["sources"]
    if not isinstance(raw_sources, dict) or not all(
        isinstance(v, str) for v in raw_sources.values()
    ):
        raise AircraftProfileError(f"{origin}: sources: must be a table of strings")
    source_keys = set(raw_sources)
    provenance: dict[str, str] = {}
    sections: dict[str, Any] = {}
    for name, cls in _SECTIONS.items():
        if name not in document and not cls.optional:
            raise AircraftProfileError(f"{origin}: [{name}]: missing section")
        table = document.get(name, {})
        sections[name] = cls.from_table(origin, name, table, source_keys, provenance)
    profile = AircraftProfile(
        name=str(document["name"]),
        description=str(document["description"]),
        sources=provenance,
        references=dict(raw_sources),
        **sections,
    )
    _check_physics(origin, profile)
    return profile


def list_aircraft() -> list[str]:
    """Names of the profiles shipped under sitl/profile/data/."""
    return sorted(p.stem for p in PROFILE_DIR.glob("*.toml"))


def read_profile_document(name_or_path: str | Path) -> tuple[str, dict[str, Any]]:
    """A shipped profile's (by name) or any profile file's (by path) parsed TOML.

    Returns the file's name (for errors) and the document; AircraftProfileError if
    there is no such profile or it is not TOML.
    """
    path = Path(name_or_path)
    if path.suffix != ".toml":
        path = PROFILE_DIR / f"{name_or_path}.toml"
        if not path.is_file():
            known = ", ".join(list_aircraft())
            raise AircraftProfileError(f"unknown aircraft {name_or_path!r} (known: {known})")
    try:
        document = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as error:
        raise AircraftProfileError(f"{path.name}: {error}") from error
    return path.name, document


def load_aircraft(name_or_path: str | Path) -> AircraftProfile:
    """Load a shipped profile by name (e.g. "c172") or any profile file by path."""
    origin, document = read_profile_document(name_or_path)
    return parse_profile(origin, document)
