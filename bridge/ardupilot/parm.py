"""The profiles' ArduPlane parameter files: ``missions/ardupilot/<profile>.parm``.

ArduPilot's defaults-file format (AP_Param's reader, the one ``--defaults`` takes):
one ``NAME VALUE`` per line (a comma may stand for the space), ``#`` starts a comment.
"""

from pathlib import Path

PARAMS_DIR = Path(__file__).resolve().parents[2] / "missions" / "ardupilot"
AP_MAX_NAME_SIZE = 16  # AP_Param.h: the longest parameter name


def params_file(profile: str) -> Path:
    """The profile's ArduPlane parameter file (ValueError if the repository has none)."""
    path = PARAMS_DIR / f"{profile}.parm"
    if not path.is_file():
        raise ValueError(f"no ArduPlane parameters for {profile!r} ({path} missing)")
    return path


def read_parm(path: Path) -> dict[str, float]:
    """The values of a defaults file by name (ValueError: a malformed line, a name twice)."""
    values: dict[str, float] = {}
    for number, raw in enumerate(path.read_text().splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        fields = line.replace(",", " ").split()
        if len(fields) != 2:
            raise ValueError(f"{path}:{number}: not NAME VALUE: {raw!r}")
        name, value = fields
        if name in values:
            raise ValueError(f"{path}:{number}: {name} twice")
        if name != name.upper() or len(name) > AP_MAX_NAME_SIZE:
            raise ValueError(f"{path}:{number}: {name!r} is no ArduPilot parameter name")
        try:
            values[name] = float(value)
        except ValueError:
            raise ValueError(f"{path}:{number}: {name}: {value!r} is no number") from None
    return values
