"""bridge.batch.results and junit: the result lines, their file, and the JUnit XML."""

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import xmlschema

from bridge.batch.junit import write_junit
from bridge.batch.results import ResultsWriter, deterministic, read_results

SCHEMA = xmlschema.XMLSchema(Path(__file__).with_name("junit.xsd"))


def line(name: str, status: str, **more) -> dict:
    summary = {"outcome": "completed", "reason": "all items reached", "wall_time_s": 1.5}
    return {
        "name": name,
        "suite": "s",
        "status": status,
        "failures": [],
        "summary": summary,
        "error": None,
        "wall_s": 2.0,
        **more,
    }


RESULTS = [
    line("s[seed=0]", "passed"),
    line(
        "s[seed=1]",
        "failed",
        failures=[{"field": "cross_track_max_m", "expected": 10.0, "value": 12.5, "message": "m"}],
    ),
    line("s[seed=2]", "error", summary=None, error="Traceback...\nTrimError: singular"),
]


def test_lines_are_written_flushed_and_read_back(tmp_path):
    writer = ResultsWriter(tmp_path, append=False)
    writer.write(RESULTS[0])
    assert read_results(writer.path) == [RESULTS[0]]  # (flushed: readable while open)
    writer.close()
    with pytest.raises(ValueError):  # NaN never written
        ResultsWriter(tmp_path, append=True).write(
            {"name": "x", "status": "passed", "v": float("nan")}
        )


def test_a_line_cut_by_a_kill_is_skipped_and_dropped_on_resume(tmp_path):
    path = tmp_path / "results.jsonl"
    path.write_text(json.dumps(RESULTS[0]) + "\n" + json.dumps(RESULTS[1])[:40])
    assert read_results(path) == [RESULTS[0]]
    writer = ResultsWriter(tmp_path, append=True)
    writer.write(RESULTS[2])
    writer.close()
    assert read_results(path) == [RESULTS[0], RESULTS[2]]
    path.write_text("{}\n" + json.dumps(RESULTS[0]) + "\n")
    with pytest.raises(ValueError, match=r"results\.jsonl:1: not a result line"):
        read_results(path)


def test_deterministic_leaves_out_the_timings():
    assert deterministic({"outcome": "x", "wall_time_s": 1, "cpu_time_s": 2, "speedup": 3}) == {
        "outcome": "x"
    }


def test_the_junit_xml_is_valid_and_carries_failures_and_errors(tmp_path):
    path = tmp_path / "junit.xml"
    write_junit(path, RESULTS)
    SCHEMA.validate(str(path))
    root = ET.parse(path).getroot()
    suite = root.find("testsuite")
    assert suite is not None
    assert (suite.get("tests"), suite.get("failures"), suite.get("errors")) == ("3", "1", "1")
    cases = {c.get("name"): c for c in suite.iter("testcase")}
    assert list(cases) == ["s[seed=0]", "s[seed=1]", "s[seed=2]"]
    assert cases["s[seed=0]"].find("failure") is None
    failure = cases["s[seed=1]"].find("failure")
    assert failure is not None and failure.get("type") == "cross_track_max_m"
    assert "expected 10.0, got 12.5" in (failure.text or "")
    error = cases["s[seed=2]"].find("error")
    assert error is not None and "TrimError" in (error.text or "")


def test_the_schema_refuses_what_ci_systems_would_not_read(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text('<testsuites><testsuite name="s"><testcase/></testsuite></testsuites>')
    assert not SCHEMA.is_valid(str(bad))
