"""``sitl report``: plots, a KML track and a summary of a recorded flight.

From the recorded truth (bridge/recording/recorder.py) and the simulator's controls, or, in a
tlog without them (any vehicle's, e.g. recorded by QGC), from the vehicle's own
GLOBAL_POSITION_INT, ATTITUDE and VFR_HUD:

    ground_track.png   north/east of the start [m] with the mission's waypoints
    altitude.png       altitude MSL [m] against time
    airspeed.png       true airspeed [m/s] against time
    attitude.png       roll, pitch, heading [deg] against time
    controls.png       aileron, elevator, rudder [-1, 1] and throttle [0, 1]
    track.kml          the track (absolute altitude) and the waypoints, for Google Earth
    summary.json       the figures (make_summary)

Plots use matplotlib's Agg renderer through ``matplotlib.figure.Figure`` (no pyplot
state, no display).
"""

import json
import math
import shlex
from dataclasses import replace
from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape

import numpy as np
from matplotlib.figure import Figure

from bridge.recording.format import CONTROL_CHANNELS
from bridge.recording.reader import Recording, telemetry_truth
from sitl import frames
from sitl.geodesy import LocalFrame

PLOT_DPI = 100
PLOT_SIZE_IN = (10.0, 6.0)
MAX_KML_POINTS = 5000  # Google Earth draws long LineStrings slowly
SECONDS_PER_MINUTE = 60.0
SOURCE_TRUTH = "simulator truth"
SOURCE_TELEMETRY = "vehicle telemetry"
PLOTS = ("ground_track.png", "altitude.png", "airspeed.png", "attitude.png", "controls.png")


class ReportError(ValueError):
    """A recording with nothing to report: says what is missing."""


def _home(recording: Recording) -> LocalFrame:
    """The mission's home, else the first truth sample's position."""
    if recording.missions:
        home = recording.missions[-1]["home"]
        return LocalFrame(home["lat_deg"], home["lon_deg"], home.get("alt_msl_m", 0.0))
    truth = recording.truth
    return LocalFrame(float(truth.lat_deg[0]), float(truth.lon_deg[0]), 0.0)


def _north_east(recording: Recording, home: LocalFrame) -> tuple[np.ndarray, np.ndarray]:
    """North and east of ``home`` [m] of every truth sample."""
    truth = recording.truth
    ne = [home.to_ne(a, b) for a, b in zip(truth.lat_deg, truth.lon_deg, strict=True)]
    north, east = np.array(ne, dtype=float).reshape(-1, 2).T
    return north, east


def _euler_deg(recording: Recording) -> np.ndarray:
    """(n, 3) roll, pitch, heading [deg] of the truth's quaternions (heading 0..360)."""
    euler = np.array([frames.quaternion_to_euler(*q) for q in recording.truth.quaternion])
    euler = np.degrees(euler.reshape(-1, 3))
    euler[:, 2] %= 360.0
    return euler


def reported(recording: Recording) -> tuple[Recording, str]:
    """The recording with the truth to report on, and where that truth comes from.

    sitl's recorded truth ("simulator truth"); without it, the vehicle's own
    telemetry ("vehicle telemetry": any tlog of a vehicle, e.g. QGC's); ReportError
    when there is neither.
    """
    if len(recording.truth):
        return recording, SOURCE_TRUTH
    telemetry = telemetry_truth(recording)
    if len(telemetry) == 0:
        raise ReportError(
            f"{recording.path}: no recorded truth (sitl's HIL_STATE_QUATERNION) and no "
            "vehicle telemetry (GLOBAL_POSITION_INT) to report on"
        )
    return replace(recording, truth=telemetry), SOURCE_TELEMETRY


def make_summary(recording: Recording) -> dict[str, Any]:
    """The figures of a recorded flight (SI units, degrees where named _deg)."""
    return _summary(*reported(recording))


def _summary(recording: Recording, source: str) -> dict[str, Any]:
    """make_summary of a recording with its truth to report on (``reported``)."""
    truth = recording.truth
    home = _home(recording)
    north, east = _north_east(recording, home)
    alt = truth.alt_m
    steps_ne = np.hypot(np.diff(north), np.diff(east))
    distance = float(np.sum(np.hypot(steps_ne, np.diff(alt))))
    euler = _euler_deg(recording)
    duration = recording.duration_s
    waypoints = []
    for seq, lat, lon, alt_rel in recording.waypoints():
        wn, we = home.to_ne(lat, lon)
        ranges = np.hypot(north - wn, east - we)
        closest = int(np.argmin(ranges))
        waypoints.append(
            {
                "seq": seq,
                "lat_deg": lat,
                "lon_deg": lon,
                "alt_rel_m": alt_rel,
                "closest_m": float(ranges[closest]),
                "closest_at_s": float(truth.time_s[closest]),
            }
        )
    config = recording.config or {}
    minutes = duration / SECONDS_PER_MINUTE if duration > 0.0 else math.nan
    return {
        "file": str(recording.path),
        "source": source,
        "size_bytes": recording.size_bytes,
        "bytes_per_sim_minute": recording.size_bytes / minutes if minutes > 0 else None,
        "records": recording.records,
        "message_counts": dict(sorted(recording.message_counts.items())),
        "aircraft": config.get("aircraft"),
        "seed": config.get("seed"),
        "epoch_us": recording.epoch_us,
        "duration_s": duration,
        "physics_steps": len(recording.controls),
        "truth_samples": len(truth),
        "distance_m": distance,
        "start": {
            "lat_deg": float(truth.lat_deg[0]),
            "lon_deg": float(truth.lon_deg[0]),
            "alt_msl_m": float(alt[0]),
        },
        "end": {
            "lat_deg": float(truth.lat_deg[-1]),
            "lon_deg": float(truth.lon_deg[-1]),
            "alt_msl_m": float(alt[-1]),
            "north_m": float(north[-1]),
            "east_m": float(east[-1]),
        },
        "alt_msl_m": {"min": float(alt.min()), "max": float(alt.max())},
        "true_airspeed_mps": {
            "min": _finite_or_none(np.nanmin(truth.true_airspeed_mps)),
            "mean": _finite_or_none(np.nanmean(truth.true_airspeed_mps)),
            "max": _finite_or_none(np.nanmax(truth.true_airspeed_mps)),
        },
        "roll_deg_max_abs": _finite_or_none(np.nanmax(np.abs(euler[:, 0]))),
        "pitch_deg": {
            "min": _finite_or_none(np.nanmin(euler[:, 1])),
            "max": _finite_or_none(np.nanmax(euler[:, 1])),
        },
        "waypoints": waypoints,
        "events": [
            {"t_s": e.get("t_s"), "kind": e.get("kind"), "message": e.get("message")}
            for e in recording.events
        ],
        "crashed": any(e.get("kind") == "crash" for e in recording.events),
    }


def _finite_or_none(x: float) -> float | None:
    """A JSON-safe number (None for NaN: nothing was recorded)."""
    return float(x) if math.isfinite(x) else None


def _figure() -> Figure:
    return Figure(figsize=PLOT_SIZE_IN, dpi=PLOT_DPI, layout="constrained")


def _time_plot(path: Path, t: np.ndarray, series: dict[str, np.ndarray], ylabel: str) -> None:
    fig = _figure()
    ax = fig.add_subplot()
    for label, values in series.items():
        ax.plot(t, values, label=label, linewidth=1.0)
    ax.set_xlabel("simulated time [s]")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if len(series) > 1:
        ax.legend()
    fig.savefig(path)


def write_plots(recording: Recording, out_dir: Path) -> list[Path]:
    """The five PNGs of the module docstring in ``out_dir``; their paths."""
    truth = recording.truth
    home = _home(recording)
    north, east = _north_east(recording, home)
    paths = [out_dir / name for name in PLOTS]
    track, altitude, airspeed, attitude, controls = paths

    fig = _figure()
    ax = fig.add_subplot()
    ax.plot(east, north, linewidth=1.2, label="track (truth)")
    ax.plot(east[:1], north[:1], "go", label="start")
    ax.plot(east[-1:], north[-1:], "rs", label="end")
    waypoints = recording.waypoints()
    if waypoints:
        wne = np.array([home.to_ne(lat, lon) for _, lat, lon, _ in waypoints])
        ax.plot(wne[:, 1], wne[:, 0], "k^--", linewidth=0.6, label="mission waypoints")
        labels: dict[tuple[float, float], list[str]] = {}  # a closed circuit: "0, 5"
        for (seq, *_), (wn, we) in zip(waypoints, wne, strict=True):
            labels.setdefault((round(wn, 1), round(we, 1)), []).append(str(seq))
        for (wn, we), seqs in labels.items():
            ax.annotate(", ".join(seqs), (we, wn), textcoords="offset points", xytext=(4, 4))
    ax.set_xlabel("east of home [m]")
    ax.set_ylabel("north of home [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.savefig(track)

    _time_plot(altitude, truth.time_s, {"altitude MSL": truth.alt_m}, "altitude MSL [m]")
    _time_plot(airspeed, truth.time_s, {"TAS": truth.true_airspeed_mps}, "true airspeed [m/s]")

    euler = _euler_deg(recording)
    finite = np.isfinite(euler[:, 2])  # heading unwrapped: no jumps at north
    euler[finite, 2] = np.degrees(np.unwrap(np.radians(euler[finite, 2])))
    fig = _figure()
    for i, name in enumerate(("roll", "pitch", "heading (unwrapped)")):
        ax = fig.add_subplot(3, 1, i + 1)
        ax.plot(truth.time_s, euler[:, i], linewidth=1.0)
        ax.set_ylabel(f"{name} [deg]")
        ax.grid(True, alpha=0.3)
    ax.set_xlabel("simulated time [s]")
    fig.savefig(attitude)

    fig = _figure()
    t = recording.controls_time_s
    surfaces = fig.add_subplot(2, 1, 1)
    if len(t) == 0:
        surfaces.set_title("no simulator controls in this recording")
    for i, name in enumerate(CONTROL_CHANNELS[:3]):
        surfaces.plot(t, recording.controls[:, i], label=name, linewidth=1.0)
    surfaces.set_ylabel("surface [-1, 1]")
    surfaces.grid(True, alpha=0.3)
    surfaces.legend()
    throttle = fig.add_subplot(2, 1, 2, sharex=surfaces)
    throttle.plot(t, recording.controls[:, CONTROL_CHANNELS.index("throttle")], "C3")
    throttle.set_ylabel("throttle [0, 1]")
    throttle.set_xlabel("simulated time [s]")
    throttle.grid(True, alpha=0.3)
    fig.savefig(controls)
    return paths


def kml_text(recording: Recording) -> str:
    """A KML document: the track (absolute altitude) and the waypoints as placemarks."""
    truth = recording.truth
    step = max(1, math.ceil(len(truth) / MAX_KML_POINTS))
    coords = " ".join(
        f"{lon:.7f},{lat:.7f},{alt:.2f}"
        for lat, lon, alt in zip(
            truth.lat_deg[::step], truth.lon_deg[::step], truth.alt_m[::step], strict=True
        )
    )
    home = _home(recording)
    marks = "".join(
        f"<Placemark><name>waypoint {seq}</name><Point><altitudeMode>absolute</altitudeMode>"
        f"<coordinates>{lon:.7f},{lat:.7f},{home.alt_msl_m + alt:.2f}</coordinates>"
        f"</Point></Placemark>"
        for seq, lat, lon, alt in recording.waypoints()
    )
    name = escape(recording.path.name)
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<kml xmlns="http://www.opengis.net/kml/2.2"><Document>'
        f"<name>{name}</name>"
        '<Style id="track"><LineStyle><color>ff0000ff</color><width>2</width></LineStyle>'
        "</Style>"
        f"<Placemark><name>track</name><styleUrl>#track</styleUrl><LineString>"
        f"<altitudeMode>absolute</altitudeMode><coordinates>{coords}</coordinates>"
        f"</LineString></Placemark>{marks}</Document></kml>\n"
    )


def write_report(recording: Recording, out_dir: str | Path) -> list[Path]:
    """Plots, track.kml and summary.json in ``out_dir`` (created); the files written."""
    out = Path(out_dir)
    recording, source = reported(recording)  # first: refuses one with nothing to show
    summary = _summary(recording, source)
    out.mkdir(parents=True, exist_ok=True)
    written = write_plots(recording, out)
    kml = out / "track.kml"
    kml.write_text(kml_text(recording), encoding="utf-8")
    summary_path = out / "summary.json"
    summary_path.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    page = out / WEB_PAGE_SCRIPT
    page.write_text(web_page_script(recording.path), encoding="utf-8")
    page.chmod(0o755)
    return [*written, kml, summary_path, page]


WEB_PAGE_SCRIPT = "web_page.sh"
DEFAULT_WEB_ADDRESS = "127.0.0.1:8080"


def web_page_script(tlog: Path) -> str:
    """A shell script that opens the flight in the page (sitl replay --web; [HOST:]PORT $1)."""
    path = shlex.quote(str(Path(tlog).resolve()))
    return (
        "#!/bin/sh\n"
        "# This flight in the browser page (bridge/web/playback.py): play, pause, speed, seek.\n"
        f"# Then open http://{DEFAULT_WEB_ADDRESS}/ (or the [HOST:]PORT given as $1).\n"
        f'exec sitl replay {path} --web "${{1:-{DEFAULT_WEB_ADDRESS}}}"\n'
    )
