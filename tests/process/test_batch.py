"""``sitl batch`` as users run it: the command, its pool of workers, its files.

Short flights of the book's scenario (a few seconds of simulated time each): a suite
with a matrix, a case that must fail (an expectation that cannot hold), a case that
raises (an engine too weak to trim: TrimError in the simulator), the results, the
JUnit XML parsed back and validated, the same case flown by ``sitl fly`` bit for bit,
an interrupted batch resumed, and a worker that dies.
"""

import json
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import xmlschema
from batch_flyers import LOST_EXIT_CODE, die_on_lost

from bridge.batch.engine import BatchOptions, run_batch
from bridge.batch.results import deterministic, read_results
from bridge.batch.suite import load_suite

ROOT = Path(__file__).parents[2]
MISSION = str(ROOT / "missions" / "book-scenario.plan")
SCHEMA = xmlschema.XMLSchema(ROOT / "tests" / "bridge" / "batch" / "junit.xsd")
SITL = [sys.executable, "-m", "bridge.cli"]
# A guard against a hang [s of wall time], not a speed test.
TIMEOUT_S = 120.0
POLL_S = 0.01

SUITE = f"""
name = "short"
[defaults]
mission = "{MISSION}"
duration_s = 4.0
[matrix]
seed = [0, 1, 2]
wind = ["6@270"]
[[case]]
name = "must-fail"
expect = {{ sim_time_s = 1.0 }}
[[case]]
name = "raises"
"aircraft.propulsion.engine.max_power" = "1 W"
[expect]
outcome = "timeout"
alpha_max_deg = 15.0
"""


def suite_file(tmp_path: Path, text: str = SUITE) -> Path:
    path = tmp_path / "short.toml"
    path.write_text(text)
    return path


def sitl(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*SITL, *args], capture_output=True, text=True, timeout=TIMEOUT_S, cwd=ROOT
    )


def test_a_batch_writes_results_junit_table_and_plots(tmp_path):
    out = tmp_path / "out"
    done = sitl("batch", str(suite_file(tmp_path)), "--workers", "2", "--out", str(out))
    assert done.returncode == 1, done.stdout + done.stderr  # a case failed, one raised
    lines = {line["name"]: line for line in read_results(out / "results.jsonl")}
    assert sorted(lines) == sorted(
        ["short[seed=0,wind=6@270]", "short[seed=1,wind=6@270]", "short[seed=2,wind=6@270]",
         "short[must-fail]", "short[raises]"]
    )  # fmt: skip
    assert [lines[f"short[seed={i},wind=6@270]"]["status"] for i in range(3)] == ["passed"] * 3
    failed = lines["short[must-fail]"]
    assert failed["status"] == "failed"
    assert [(f["field"], f["value"]) for f in failed["failures"]] == [("sim_time_s", 4.0)]
    raised = lines["short[raises]"]
    assert raised["status"] == "error" and "TrimError" in raised["error"]
    assert len({line["pid"] for line in lines.values()}) <= 2  # the workers were reused
    assert "5 cases, 3 passed, 1 failed, 1 errors" in done.stdout
    assert "short[must-fail]: sim_time_s = 4 > 1.0" in done.stdout  # the table names it
    SCHEMA.validate(str(out / "junit.xml"))
    suite = ET.parse(out / "junit.xml").getroot().find("testsuite")
    assert suite is not None and suite.get("name") == "short"
    assert (suite.get("tests"), suite.get("failures"), suite.get("errors")) == ("5", "1", "1")
    for png in ("tracks.png", "figures.png"):
        assert (out / png).stat().st_size > 0
    # the same case from `sitl fly`, bit for bit
    summary = tmp_path / "fly.json"
    fly = sitl(
        "fly", "--mission", MISSION, "--duration", "4", "--seed", "1", "--wind", "6@270",
        "--speed", "max", "--no-mavlink", "--summary", str(summary),
    )  # fmt: skip
    assert fly.returncode == 3, fly.stdout + fly.stderr  # timeout: 4 s is not a mission
    flown = json.loads(summary.read_text())
    assert deterministic(flown) == deterministic(lines["short[seed=1,wind=6@270]"]["summary"])


def test_a_bad_suite_is_exit_status_2_with_its_field_named(tmp_path):
    done = sitl("batch", str(suite_file(tmp_path, SUITE.replace("4.0", "-4.0"))))
    assert done.returncode == 2
    assert "short.toml: short[seed=0,wind=6@270]: duration_s: must be > 0 s" in done.stderr


def test_ctrl_c_keeps_the_finished_cases_and_resume_flies_the_rest(tmp_path):
    seeds = list(range(8))
    text = f'[defaults]\nmission = "{MISSION}"\nduration_s = 150.0\n[matrix]\nseed = {seeds}\n'
    out = tmp_path / "out"
    batch = subprocess.Popen(
        [*SITL, "batch", str(suite_file(tmp_path, text)), "--workers", "1", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=ROOT,
    )
    results = out / "results.jsonl"
    deadline = time.monotonic() + TIMEOUT_S
    try:
        while not (results.is_file() and results.read_text().count("\n") >= 1):
            assert batch.poll() is None and time.monotonic() < deadline
            time.sleep(POLL_S)
        batch.send_signal(signal.SIGINT)
        printed, _ = batch.communicate(timeout=TIMEOUT_S)
    finally:
        batch.kill()
        batch.wait()
    assert batch.returncode == 130, printed
    assert "interrupted" in printed
    kept = [line["name"] for line in read_results(results)]
    assert 1 <= len(kept) < 8
    resumed = sitl("batch", "--resume", str(out), "--workers", "2")
    assert resumed.returncode == 0, resumed.stdout + resumed.stderr
    assert f"{len(kept)} cases already in" in resumed.stdout
    names = [line["name"] for line in read_results(results)]
    assert names[: len(kept)] == kept
    assert sorted(names) == sorted(f"short[seed={i}]" for i in range(8))


def test_a_worker_that_dies_or_is_stopped_is_flown_again_then_reported_as_an_error(tmp_path):
    text = SUITE.replace('name = "raises"', 'name = "lost"').replace("must-fail", "stopped")
    cases = [c for c in load_suite(suite_file(tmp_path, text)).cases if "seed=2" not in c.name]
    outcome = run_batch(
        cases, BatchOptions(out_dir=str(tmp_path / "o"), workers=2, plots=False), fly=die_on_lost
    )
    by_name = {line["name"]: line for line in outcome.results}
    assert len(by_name) == 4 and outcome.exit_status == 1
    lost = by_name["short[lost]"]
    assert lost["status"] == "error"
    assert lost["error"] == f"worker lost 2 times (last exit code {LOST_EXIT_CODE})"
    stopped = by_name["short[stopped]"]
    assert stopped["status"] == "error" and stopped["error"] == "stopped by a signal 2 times"
    assert by_name["short[seed=0,wind=6@270]"]["status"] == "passed"
    assert os.getpid() not in {line.get("pid") for line in outcome.results}


def test_filter_and_fail_fast_choose_and_stop(tmp_path):
    suite = str(suite_file(tmp_path))
    chosen = sitl("batch", suite, "--filter", "seed=1", "--out", str(tmp_path / "f"), "--no-plots")
    assert chosen.returncode == 0, chosen.stdout + chosen.stderr
    assert [ln["name"] for ln in read_results(tmp_path / "f" / "results.jsonl")] == [
        "short[seed=1,wind=6@270]"
    ]
    fast = sitl("batch", suite, "--workers", "1", "--fail-fast", "--out", str(tmp_path / "x"))
    assert fast.returncode == 1
    assert "--fail-fast: short[must-fail] failed" in fast.stdout
    names = [ln["name"] for ln in read_results(tmp_path / "x" / "results.jsonl")]
    assert names[-1] == "short[must-fail]" and "short[raises]" not in names
