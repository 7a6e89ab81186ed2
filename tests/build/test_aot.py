"""The AOT-compiled kernels (sitl.aot, sitl.compile.jit): the same bits as the JIT, without numba.

The module is built once per test session into a temporary directory (about 30-80 s
on this machine), unless the one in sitl/_aot was built from exactly these sources
(as on CI, where ``pip install -e .`` has just built it): then that one is used.
Each check runs in a child process, the mode chosen by its environment: AOT
(``SITL_AOT_DIR``, with ``SITL_AOT_CHECK=1``: every call checked against the types
it was compiled for) or JIT (``SITL_AOT=0``).
"""

import importlib.machinery
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from sitl.compile import jit

ROOT = Path(__file__).resolve().parents[2]
BUILD_TIMEOUT_S = 900.0  # wall: a cold build on a busy 2-core machine
RUN_TIMEOUT_S = 300.0

# A seeded 20 s flight of the main job's mission on the sensors, in light turbulence,
# through a GPS loss: the log's bytes, the mode and whether numba was imported.
FLIGHT = """
import hashlib, json, math, sys
import numpy as np
from sitl.compile import jit
from sitl.profile.aircraft import load_aircraft
from sitl.autopilot.flight.loop import fly_mission
from sitl.autopilot.mission.files import load_mission
from sitl.autopilot.params import params_for
from sitl.environment.conditions import Environment
from sitl.sim.faults import ScheduledFault
from sitl.sim.trim import trim
from sitl.sim.world import WorldConfig

mission = load_mission("missions/book-scenario.plan")
home = mission.local_frame()
aircraft = load_aircraft("c172")
first = mission.items[0]
north, east = home.to_ne(first.lat_deg, first.lon_deg)
cruise = trim(aircraft, Environment(), alt_m=home.alt_msl_m + first.alt_m,
              airspeed_mps=params_for("c172").cruise_airspeed_mps, lat_deg=home.lat_deg,
              lon_deg=home.lon_deg, heading_deg=math.degrees(math.atan2(east, north)) % 360.0)
faults = tuple(ScheduledFault.parse(f) for f in ("gps-loss@8", "gps-restore@12", "baro-bias=5@10"))
config = WorldConfig(aircraft=aircraft, environment=Environment(ground_alt_m=home.alt_msl_m),
                     start=cruise.state, seed=3, turbulence="light", faults=faults)
result = fly_mission(config, mission.items, duration_s=20.0, home=home,
                     initial_controls=cruise.controls)
log = np.ascontiguousarray(result.log, dtype=np.float64)
print(json.dumps({"mode": jit.MODE, "numba": "numba" in sys.modules, "rows": len(log),
                  "plain": jit.PLAIN_CALLS,
                  "log": hashlib.sha256(log.tobytes()).hexdigest(),
                  "final": [float(v).hex() for v in log[-1]]}))
"""

# The main kernels called directly from Python: every result as hex floats.
KERNELS = """
import json, sys
import numpy as np
from sitl.model import dynamics
from sitl.model import contact, gear
from sitl.sim.resting import resting_state
from sitl.model import integrators
from sitl.compile import jit
from sitl.environment import magnetic
from sitl.sim import simulation
from sitl.model import truth
from sitl.profile.aircraft import load_aircraft
from sitl.environment.conditions import Environment
from sitl.model.state import Controls, State
from sitl.sim.trim import steady_engine
from sitl.environment.turbulence import DrydenTurbulence

def flat(value):
    if isinstance(value, (tuple, list, np.ndarray)):
        return [v for item in value for v in flat(item)]
    return [float(value).hex()]

out = {}
aircraft = load_aircraft("c172")
air = Environment(wind_ned_mps=(2.0, -3.0, 0.5))
sim = simulation.Simulation(aircraft, air, State.level(airspeed_mps=50.0, alt_m=1500.0,
    lat_deg=35.0, lon_deg=-106.6, heading_deg=30.0, alpha_rad=0.05), simulation.SimulationConfig())
x, a, e = sim.state_array.copy(), aircraft.pack(), air.pack()
u = Controls(aileron=0.1, elevator=0.2, rudder=-0.1, throttle=0.8).to_array()
out["derivatives"] = flat(dynamics.derivatives(x, u, a, e))
y, before, clipped = x.copy(), np.zeros_like(x), np.zeros(len(u))
steps, code = simulation.checked_advance(integrators.INTEGRATOR_RK4, y, before, u, clipped,
    a, e, 0.004, 250, np.zeros(truth.N_SUMS), False, False, -np.inf)
out["checked_advance"] = flat((y, before, clipped, steps, code))
out["truth_fields"] = flat(truth.truth_fields(y, u, a, e))
field = Environment(ground_alt_m=1779.0)
rest = resting_state(aircraft, field, 35.1452, -106.7953, 40.0)
start = steady_engine(aircraft, field, rest, Controls()).to_array()
fe, brake = field.pack(), Controls(throttle=1.0, brake=0.5, rudder=0.3).to_array()
out["gear_loads"] = flat(gear.gear_loads(start, brake, a, fe))
out["wheel_normal_forces"] = flat(gear.wheel_normal_forces(start, brake, a, fe))
roll = simulation.advance(integrators.INTEGRATOR_RK4, start, brake, a, fe, 0.004)
out["contact_check"] = flat(contact.contact_check(start, roll, a, fe))
gusts = DrydenTurbulence("severe", 7, 0.004)
out["dryden"] = flat([gusts.step(150.0, 45.0) for _ in range(400)])
out["field_ned_nt"] = flat(magnetic.field_ned_nt(35.08, -106.65, 1632.0, 2026.9))
print(json.dumps({"mode": jit.MODE, "numba": "numba" in sys.modules, "out": out,
                  "plain": jit.PLAIN_CALLS}))
"""


def run(program: str, env: dict[str, str]) -> dict:
    """``program`` in a child process at the repository's root; its JSON line."""
    full = {**os.environ, **env}
    full.pop("NUMBA_DISABLE_JIT", None)
    done = subprocess.run(
        [sys.executable, "-c", program],
        env=full,
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT_S,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="session")
def aot_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A directory holding the AOT module of these sources (built here if need be)."""
    if jit.find_aot_module(jit.AOT_DIR, jit.aot_module_name()) is not None:
        return jit.AOT_DIR
    directory = tmp_path_factory.mktemp("aot")
    done = subprocess.run(
        [sys.executable, "-m", "sitl.aot", "build", "--output-dir", str(directory), "--quiet"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=BUILD_TIMEOUT_S,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    return directory


def aot_env(directory: Path) -> dict[str, str]:
    return {"SITL_AOT_DIR": str(directory), "SITL_AOT_CHECK": "1"}


JIT_ENV = {"SITL_AOT": "0"}


def test_a_seeded_flight_is_bit_identical_and_numba_is_never_imported(aot_dir):
    compiled, jitted = run(FLIGHT, aot_env(aot_dir)), run(FLIGHT, JIT_ENV)
    assert compiled["mode"] == "aot" and jitted["mode"] == "jit"
    assert compiled["numba"] is False  # not even imported: the point of the AOT module
    assert compiled["plain"] == {}  # no kernel ran as plain Python
    assert compiled["rows"] == jitted["rows"] == 500  # 20 s at 25 Hz
    assert compiled["final"] == jitted["final"]
    assert compiled["log"] == jitted["log"]


def test_the_main_kernels_called_from_python_give_the_jit_s_bits(aot_dir):
    compiled, jitted = run(KERNELS, aot_env(aot_dir)), run(KERNELS, JIT_ENV)
    assert compiled["mode"] == "aot" and not compiled["numba"] and compiled["plain"] == {}
    assert compiled["out"].keys() == jitted["out"].keys()
    for name, values in jitted["out"].items():
        assert compiled["out"][name] == values, name
    assert compiled["out"]["checked_advance"][-2:] == ["0x1.f400000000000p+7", "0x0.0p+0"]


def test_every_kernel_has_an_export_but_those_python_never_calls(aot_dir):
    path = jit.find_aot_module(aot_dir, jit.aot_module_name())
    manifest = json.loads(path.with_name(jit.aot_module_name() + ".json").read_text())
    assert manifest["import_errors"] == {}  # every sitl module imports in the build
    # euler and rk4 take the derivative function: only advance calls them, compiled.
    # Any other kernel left out is one the flights never call from Python (the
    # flight and kernel tests above: no plain-Python calls): the workload's to extend.
    function_argument = {"sitl__model__integrators__euler", "sitl__model__integrators__rk4"}
    assert function_argument <= set(manifest["left_out"])
    assert len(manifest["left_out"]) <= len(function_argument) + 1, manifest["left_out"]
    assert "sitl__sim__simulation__checked_advance" in manifest["exports"]
    assert manifest["exports"]["sitl__frames__wrap_pi"] == ["float"]
    assert len(manifest["exports"]) >= 60
    # a kernel left out runs as plain Python, the others are the module's exports
    listing = run(
        "import json, sys, sitl.sim.simulation, sitl.autopilot.estimator\n"
        "from sitl.compile import jit\n"
        "kinds = {n: type(getattr(sys.modules[f.__module__], f.__name__)).__name__"
        " for n, f in jit.KERNELS.items()}\n"
        "print(json.dumps({'missing': jit.MISSING_EXPORTS, 'numba': 'numba' in sys.modules,"
        " 'kinds': kinds}))",
        {"SITL_AOT_DIR": str(aot_dir)},
    )
    assert set(listing["missing"]) == set(manifest["left_out"]) & set(listing["kinds"])
    kinds = listing["kinds"]
    assert kinds["sitl__model__integrators__rk4"] == "function"
    assert kinds["sitl__model__dynamics__derivatives"] == "builtin_function_or_method"
    assert (
        kinds["sitl__autopilot__estimator__attitude__mahony_step"] == "builtin_function_or_method"
    )
    assert not listing["numba"]


def test_an_argument_of_another_type_than_compiled_is_refused_in_check_mode(aot_dir):
    program = (
        "import json, numpy as np\n"
        "from sitl import frames\nfrom sitl.model import dynamics\n"
        "errors = []\n"
        "for call in (lambda: frames.wrap_pi(3), lambda: dynamics.derivatives("
        "np.zeros(30, dtype=np.int64), np.zeros(5), np.zeros(5), np.zeros(5)),"
        " lambda: dynamics.derivatives(np.zeros((2, 2)), np.zeros(5), np.zeros(5), np.zeros(5))):\n"
        "    try:\n"
        "        call()\n"
        "    except TypeError as error:\n"
        "        errors.append(str(error))\n"
        "print(json.dumps({'errors': errors, 'ok': frames.wrap_pi(7.0)}))"
    )
    out = run(program, aot_env(aot_dir))
    assert out["errors"] == [
        "sitl__frames__wrap_pi: argument 0 is int, compiled for float",
        "sitl__model__dynamics__derivatives: argument 0 is int64, ndim 1, "
        "compiled for array:float64:1",
        "sitl__model__dynamics__derivatives: argument 0 is float64, ndim 2, "
        "compiled for array:float64:1",
    ]
    assert out["ok"] == pytest.approx(7.0 - 2.0 * 3.141592653589793, abs=1e-15)


MODE_PROBE = (
    "import json, sys, sitl.sim.simulation\nfrom sitl.compile import jit\n"
    "print(json.dumps({'mode': jit.MODE, 'numba': 'numba' in sys.modules}))"
)


def test_a_module_of_other_sources_is_never_loaded(aot_dir, tmp_path):
    module = jit.find_aot_module(aot_dir, jit.aot_module_name())
    stale = tmp_path / module.name.replace(jit.aot_module_name(), "k_0123456789abcdef")
    shutil.copy(module, stale)
    assert run(MODE_PROBE, {"SITL_AOT_DIR": str(tmp_path)}) == {"mode": "jit", "numba": True}


def test_no_module_means_the_jit_and_a_broken_one_is_named(tmp_path):
    assert run(MODE_PROBE, {"SITL_AOT_DIR": str(tmp_path)}) == {"mode": "jit", "numba": True}
    suffix = importlib.machinery.EXTENSION_SUFFIXES[0]
    (tmp_path / (jit.aot_module_name() + suffix)).write_bytes(b"not an ELF file")
    done = subprocess.run(
        [sys.executable, "-c", MODE_PROBE],
        env={**os.environ, "SITL_AOT_DIR": str(tmp_path)},
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT_S,
        check=True,
    )
    assert json.loads(done.stdout)["mode"] == "jit"
    assert "does not load" in done.stderr


def test_sitl_aot_0_and_numba_disable_jit_choose_the_other_modes(aot_dir):
    assert run(MODE_PROBE, {**aot_env(aot_dir), "SITL_AOT": "0"})["mode"] == "jit"
    done = subprocess.run(
        [sys.executable, "-c", MODE_PROBE],
        env={**os.environ, **aot_env(aot_dir), "NUMBA_DISABLE_JIT": "1"},
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT_S,
        check=True,
    )
    assert json.loads(done.stdout) == {"mode": "python", "numba": False}


def test_a_kernel_added_after_the_build_runs_as_plain_python_with_a_debug_log(aot_dir):
    program = (
        "import json, logging, sys\n"
        "logging.basicConfig(level=logging.DEBUG)\n"
        "from sitl.compile import jit\n"
        "def twice(x: float) -> float:\n"
        "    return 2.0 * x\n"
        "kernel = jit.kernel(twice)\n"
        "print(json.dumps({'mode': jit.MODE, 'same': kernel is twice, 'value': kernel(1.5),"
        " 'missing': jit.MISSING_EXPORTS, 'numba': 'numba' in sys.modules}))"
    )
    done = subprocess.run(
        [sys.executable, "-c", program],
        env={**os.environ, "SITL_AOT_DIR": str(aot_dir)},
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT_S,
        check=True,
    )
    out = json.loads(done.stdout)
    assert out == {
        "mode": "aot",
        "same": True,
        "value": 3.0,
        "missing": ["__main____twice"],
        "numba": False,
    }
    assert "no AOT export for __main____twice: it runs as plain Python" in done.stderr


def test_signatures_unify_to_one_per_kernel():
    from numba.core import types

    from sitl.compile import build

    literal = types.literal
    assert build._unified_arguments([(literal(1), types.float64), (literal(3), types.float64)]) == (
        types.int64,
        types.float64,
    )
    assert build._unified_arguments([(types.int64,), (types.float64,)]) == (types.float64,)
    c_array, a_array = types.float64[::1], types.float64[:]
    assert build._unified_arguments([(c_array,), (a_array,)]) == (a_array,)
    assert build._unified_arguments([(c_array,), (types.float64,)]) is None
    assert build._unified_arguments([(types.float64,), (types.float64, types.float64)]) is None

    def scalars(a: float, n: int, flag: bool) -> float:
        return a

    def with_array(x: "np.ndarray") -> float:  # noqa: F821
        return 0.0

    assert build._from_hints(scalars) == (types.float64, types.int64, types.boolean)
    assert build._from_hints(with_array) is None
    assert build._any_layout((c_array, types.float64)) == (a_array, types.float64)
    assert build.argument_spec(types.float64[:, ::1]) == "array:float64:2"
    assert build.argument_spec(types.UniTuple(types.float64, 3)) == "tuple"
