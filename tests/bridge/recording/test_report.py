"""``sitl report FILE.tlog -o DIR``: plots, KML and summary.json of a recorded flight."""

import json
import struct
import xml.etree.ElementTree as ET

import pytest
from recorded_flight import EPOCH_US, LEG_M, fly_recorded

from bridge.cli.main import main
from bridge.recording.reader import load_recording
from bridge.recording.recorder import TlogRecorder
from bridge.recording.report import PLOTS, ReportError, make_summary

DURATION_S = 30.0
KML = "{http://www.opengis.net/kml/2.2}"


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    path = tmp_path_factory.mktemp("report") / "flight.tlog"
    fly_recorded(path, DURATION_S, truth_rate_hz=25.0)
    return path


@pytest.fixture(scope="module")
def report(flight, tmp_path_factory):
    out = tmp_path_factory.mktemp("out") / "report"
    assert main(["report", str(flight), "-o", str(out)]) == 0
    return out


def png_size(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])  # IHDR width, height


def test_sitl_report_writes_plots_kml_and_summary(report):
    out = report
    names = {*PLOTS, "track.kml", "summary.json", "web_page.sh"}
    assert {p.name for p in out.iterdir()} == names
    script = (out / "web_page.sh").read_text()
    assert "sitl replay " in script and "--web" in script and script.startswith("#!/bin/sh")
    for name in PLOTS:
        assert png_size(out / name) == (1000, 600)  # 10 x 6 in at 100 dpi
        assert (out / name).stat().st_size > 10_000  # something drawn
    summary = json.loads((out / "summary.json").read_text())
    assert summary["duration_s"] == pytest.approx(DURATION_S)
    assert summary["physics_steps"] == 7500 and summary["truth_samples"] == 751
    assert summary["aircraft"] == "c172" and summary["epoch_us"] == EPOCH_US
    # 44-50 m/s for 30 s in a 4 m/s wind: 1.2-1.45 km flown; the first waypoint reached
    assert 1200.0 < summary["distance_m"] < 1450.0
    assert 42.0 < summary["true_airspeed_mps"]["mean"] < 55.0  # trim 44, cruise ~49
    first, second = summary["waypoints"]
    assert first["closest_m"] < 100.0  # the autopilot's acceptance radius
    assert second["closest_m"] > 500.0  # still on the way there
    assert any(e["kind"] == "reached" for e in summary["events"])
    assert summary["bytes_per_sim_minute"] == pytest.approx(summary["size_bytes"] * 2.0)
    assert not summary["crashed"]


def test_the_kml_track_is_the_truth(flight, report):
    root = ET.parse(report / "track.kml").getroot()
    line = root.find(f".//{KML}LineString/{KML}coordinates")
    points = [tuple(map(float, p.split(","))) for p in line.text.split()]
    truth = load_recording(flight).truth
    assert len(points) == len(truth) == 751
    lon, lat, alt = points[-1]
    assert (lat, lon) == pytest.approx((truth.lat_deg[-1], truth.lon_deg[-1]), abs=1e-7)
    assert alt == pytest.approx(truth.alt_m[-1], abs=0.01)
    waypoints = root.findall(f".//{KML}Point/{KML}coordinates")
    assert len(waypoints) == 2
    _, wlat, walt = (float(v) for v in waypoints[0].text.split(","))
    assert walt == pytest.approx(1779.0 + 300.0)
    assert wlat > truth.lat_deg[0] + 0.9 * LEG_M / 111_000.0


def test_a_recording_without_truth_has_no_report(tmp_path, capsys):
    from recorded_flight import flight_loop

    path = tmp_path / "empty.tlog"
    TlogRecorder(path, flight_loop().world.config, epoch_us=EPOCH_US).close()
    with pytest.raises(ReportError, match=r"no recorded truth .* and no vehicle telemetry"):
        make_summary(load_recording(path))
    assert main(["report", str(path), "-o", str(tmp_path / "out")]) == 2
    assert "no recorded truth" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()  # nothing written


def test_a_tlog_of_vehicle_telemetry_only_is_reported_from_it(flight, report, tmp_path):
    """Any vehicle's tlog (no simulator truth): GLOBAL_POSITION_INT, ATTITUDE, VFR_HUD."""
    from bridge.recording.replay import synthesized_frames
    from bridge.recording.tlog import TlogWriter

    path = tmp_path / "telemetry.tlog"
    with TlogWriter(path) as writer:
        for stamp, frame in synthesized_frames(load_recording(flight)):
            writer.write(frame, stamp)
    out = tmp_path / "telemetry"
    assert main(["report", str(path), "-o", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    truth_summary = json.loads((report / "summary.json").read_text())
    assert summary["source"] == "vehicle telemetry"
    assert truth_summary["source"] == "simulator truth"
    assert summary["truth_samples"] == 751 and summary["physics_steps"] == 0
    assert summary["distance_m"] == pytest.approx(truth_summary["distance_m"], rel=1e-3)
    assert summary["roll_deg_max_abs"] == pytest.approx(truth_summary["roll_deg_max_abs"], abs=0.1)
    for name in PLOTS:
        assert png_size(out / name) == (1000, 600)
