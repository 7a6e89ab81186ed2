"""The compiled core and the same code run as plain Python agree to the last bit or so."""

import json
import os
import subprocess
import sys

import numpy as np

PROGRAM = """
import json, numpy as np
from sitl.profile.aircraft import load_aircraft
from sitl.environment.conditions import Environment
from sitl.sim.simulation import Simulation, SimulationConfig
from sitl.model.state import Controls, State
sim = Simulation(load_aircraft("book-c172"), Environment(wind_ned_mps=(2.0, -3.0, 0.5)),
                 State.level(airspeed_mps=50.0, alt_m=1500.0, lat_deg=35.0, lon_deg=-106.6,
                             heading_deg=30.0, alpha_rad=0.05),
                 SimulationConfig(integrator="rk4"))
controls = Controls(aileron=0.1, elevator=0.2, rudder=-0.1, throttle=0.8)
for _ in range(50):
    sim.step(controls)
print(json.dumps(sim.state_array.tolist()))
"""


def run(disable_jit: bool) -> np.ndarray:
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1" if disable_jit else "0"}
    out = subprocess.run(
        [sys.executable, "-c", PROGRAM], env=env, capture_output=True, text=True, check=True
    )
    return np.array(json.loads(out.stdout))


def test_compiled_and_interpreted_agree():
    compiled, interpreted = run(False), run(True)
    np.testing.assert_allclose(compiled, interpreted, rtol=1e-12, atol=1e-12)


def test_same_inputs_same_flight_bit_for_bit():
    assert run(False).tobytes() == run(False).tobytes()


def test_plain_python_mode_needs_no_numba():
    program = (
        "import json, sys\n"
        "from sitl import frames\nfrom sitl.compile import jit\n"
        "print(json.dumps({'mode': jit.MODE, 'numba': 'numba' in sys.modules,"
        " 'plain': type(frames.wrap_pi).__name__}))"
    )
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run(
        [sys.executable, "-c", program], env=env, capture_output=True, text=True, check=True
    )
    assert json.loads(out.stdout) == {"mode": "python", "numba": False, "plain": "function"}


def test_the_digest_follows_every_source_and_the_cache_numba_s_version(tmp_path, monkeypatch):
    from importlib import metadata

    from sitl.compile import jit

    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "b.py").write_text("y = 2\n")
    monkeypatch.setattr(jit, "_PACKAGE_DIR", tmp_path)
    first = jit.source_digest()
    assert len(first) == 16 and first == jit.source_digest()
    (tmp_path / "sub" / "b.py").write_text("y = 3\n")
    second = jit.source_digest()
    assert second != first
    (tmp_path / "sub" / "b.py").rename(tmp_path / "b.py")  # same text, another path
    assert jit.source_digest() != second
    assert jit.aot_module_name() == "k_" + jit.source_digest()
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    cache = jit._cache_dir()
    assert cache.parent == tmp_path / "cache" / "sitl-bridge"
    assert cache.name.startswith("numba-") and jit._numba_version() == metadata.version("numba")


def test_export_names_are_module_qualified():
    from sitl.autopilot.estimator import geometry
    from sitl.compile import jit
    from sitl.sim import simulation

    assert jit.export_name(simulation.Simulation.step) == "sitl__sim__simulation__Simulation__step"
    assert "sitl__sim__simulation__checked_advance" in jit.KERNELS
    cross = jit.KERNELS["sitl__autopilot__estimator__geometry__cross"]  # the Python function
    assert jit.export_name(cross) == "sitl__autopilot__estimator__geometry__cross"
    assert cross.__module__ == geometry.__name__
