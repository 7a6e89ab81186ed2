"""junit.xml: one testcase per case, for CI systems (Jenkins, GitLab, GitHub).

The structure is the one Jenkins' xunit plugin validates JUnit reports against
(junit-10.xsd) and GitLab reads: ``<testsuites>`` with one ``<testsuite>`` per suite
(name, tests, failures, errors, skipped, time), each case a ``<testcase name=...
classname=SUITE time=...>`` holding a ``<failure>`` per expectation that failed
(message: the field and the value measured; type: the field) or one ``<error>`` with
the traceback, and ``<system-out>`` with the outcome line. tests/bridge/batch/junit.xsd
checks it.
"""

import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from bridge.batch.flight import ERROR, FAILED

TIME_DECIMALS = 3


def _seconds(value: Any) -> str:
    return f"{float(value or 0.0):.{TIME_DECIMALS}f}"


def junit_tree(results: Sequence[Mapping[str, Any]], name: str = "sitl batch") -> ET.Element:
    """The JUnit document of result lines (bridge.batch.results), suites in order."""
    by_suite: dict[str, list[Mapping[str, Any]]] = {}
    for line in results:
        by_suite.setdefault(str(line.get("suite", name)), []).append(line)
    root = ET.Element("testsuites", name=name)
    totals = {"tests": 0, "failures": 0, "errors": 0}
    total_time = 0.0
    for suite, lines in by_suite.items():
        failed = sum(1 for line in lines if line["status"] == FAILED)
        errors = sum(1 for line in lines if line["status"] == ERROR)
        time_s = sum(float(line.get("wall_s") or 0.0) for line in lines)
        element = ET.SubElement(
            root,
            "testsuite",
            name=suite,
            tests=str(len(lines)),
            failures=str(failed),
            errors=str(errors),
            skipped="0",
            time=_seconds(time_s),
        )
        for line in lines:
            case = ET.SubElement(
                element,
                "testcase",
                name=line["name"],
                classname=suite,
                time=_seconds(line.get("wall_s")),
            )
            if line["status"] == ERROR:
                error = ET.SubElement(case, "error", message="the simulator raised", type="error")
                error.text = str(line.get("error") or "")
            for failure in line.get("failures", []):
                ET.SubElement(
                    case,
                    "failure",
                    message=f"{failure['message']} (expected {failure['expected']})",
                    type=str(failure["field"]),
                ).text = (
                    f"{failure['field']}: expected {failure['expected']}, got {failure['value']}"
                )
            summary = line.get("summary")
            if summary is not None:
                ET.SubElement(
                    case, "system-out"
                ).text = f"{summary['outcome']}: {summary['reason']}"
        totals["tests"] += len(lines)
        totals["failures"] += failed
        totals["errors"] += errors
        total_time += time_s
    for key, value in totals.items():
        root.set(key, str(value))
    root.set("time", _seconds(total_time))
    return root


def write_junit(path: str | Path, results: Sequence[Mapping[str, Any]]) -> None:
    """Write the JUnit XML of ``results`` to ``path`` (UTF-8, with the XML declaration)."""
    tree = ET.ElementTree(junit_tree(results))
    ET.indent(tree)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    tree.write(path, encoding="utf-8", xml_declaration=True)
