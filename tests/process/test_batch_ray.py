"""``sitl batch --ray``: the same cases as tasks on a real embedded Ray (``ray.init(num_cpus=2)``).

The ``ray`` marker: ``pytest -m "not ray"`` leaves these out (Ray's start costs seconds).
The results are those of the local pool bit for bit; a task whose worker process dies
is retried once by Ray and then reported as an error, never dropped.
"""

import os
from pathlib import Path

import pytest
from batch_flyers import die_on_lost

from bridge.batch.engine import BatchOptions, run_batch
from bridge.batch.results import deterministic
from bridge.batch.suite import load_suite

ray = pytest.importorskip("ray")  # the test extra installs it: CI runs these

pytestmark = pytest.mark.ray

ROOT = Path(__file__).parents[2]
MISSION = str(ROOT / "missions" / "book-scenario.plan")
SUITE = f"""
name = "rayed"
[defaults]
mission = "{MISSION}"
duration_s = 4.0
[matrix]
seed = [0, 1, 2]
turbulence = ["none", "light"]
[expect]
outcome = "timeout"
"""


@pytest.fixture(scope="module")
def embedded_ray():
    """An embedded Ray of two CPUs whose workers import the repository and tests/support."""
    path = os.pathsep.join([str(ROOT), str(ROOT / "tests" / "support")])
    ray.init(
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        runtime_env={"env_vars": {"PYTHONPATH": path}},
    )
    yield
    ray.shutdown()


def test_ray_results_are_the_pools_bit_for_bit_and_a_lost_task_is_an_error(embedded_ray, tmp_path):
    (tmp_path / "rayed.toml").write_text(SUITE + '[[case]]\nname = "lost"\n')
    cases = load_suite(tmp_path / "rayed.toml").cases
    flown = [c for c in cases if c.name != "rayed[lost]"]
    pool = run_batch(flown, BatchOptions(out_dir=str(tmp_path / "pool"), workers=2, plots=False))
    rayed = run_batch(
        cases,
        BatchOptions(out_dir=str(tmp_path / "ray"), workers=2, ray="local", plots=False),
        fly=die_on_lost,
    )
    by_pool = {line["name"]: line for line in pool.results}
    by_ray = {line["name"]: line for line in rayed.results}
    assert sorted(by_ray) == sorted(c.name for c in cases)
    for name, line in by_pool.items():
        assert line["status"] == "passed"
        assert deterministic(by_ray[name]["summary"]) == deterministic(line["summary"]), name
        assert by_ray[name]["track_ne_m"] == line["track_ne_m"]
    lost = by_ray["rayed[lost]"]
    assert lost["status"] == "error" and "Ray task failed after 1 retry" in lost["error"]
    assert rayed.exit_status == 1 and pool.exit_status == 0
    assert ray.is_initialized()  # a Ray the batch did not start is left running
