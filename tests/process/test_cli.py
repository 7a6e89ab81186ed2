"""The ``sitl`` command line as scripts use it: a real process, its files and exit codes."""

import csv
import subprocess
import sys

import pytest

from sitl.sim.openloop import CSV_HEADER

BOOK_LEVEL = [
    "simulate", "--aircraft", "book-c172", "--integrator", "euler", "--dt", "0.1",
    "--atmosphere", "sea-level", "--navigator", "book", "--trim",
]  # fmt: skip


def sitl(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "bridge.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


def read_csv(path):
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.reader(handle))


def test_csv_has_the_exact_header_and_one_row_per_step(tmp_path):
    out = tmp_path / "run.csv"
    result = sitl(*BOOK_LEVEL, "--duration", "10", "--csv", str(out))
    assert result.returncode == 0, result.stderr
    rows = read_csv(out)
    assert tuple(rows[0]) == CSV_HEADER
    assert rows[0][:4] == ["t_s", "lat_deg", "lon_deg", "alt_m"]
    assert len(rows) == 1 + 1 + 100  # header, t = 0, 100 steps of 0.1 s
    last = dict(zip(rows[0], map(float, rows[-1]), strict=True))
    assert last["t_s"] == pytest.approx(10.0)
    assert last["alt_m"] == pytest.approx(1000.0, abs=0.01)
    assert last["north_m"] == pytest.approx(440.0, rel=1e-3)
    assert last["throttle"] == pytest.approx(0.768, abs=1e-3)


def test_inputs_take_effect_at_their_time(tmp_path):
    out = tmp_path / "run.csv"
    result = sitl(
        *BOOK_LEVEL, "--duration", "3", "--input", "rudder=0.2@1", "--input", "rudder=0@2",
        "--csv", str(out),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    rows = read_csv(out)
    col = rows[0].index("rudder")
    by_time = {round(float(r[0]), 1): float(r[col]) for r in rows[1:]}
    assert by_time[0.9] == 0.0  # the row at t holds the controls of the step that led to it
    assert by_time[1.1] == pytest.approx(0.2)
    assert by_time[2.1] == 0.0


def test_summary_without_csv():
    result = sitl(*BOOK_LEVEL, "--duration", "5")
    assert result.returncode == 0, result.stderr
    assert "altitude [m]" in result.stdout
    assert "throttle 0.768" in result.stdout


def test_departure_ends_with_a_clear_message_and_keeps_rows(tmp_path):
    out = tmp_path / "run.csv"
    result = sitl(
        *BOOK_LEVEL, "--no-damping", "--duration", "60", "--input", "rudder=0.2@1",
        "--csv", str(out),
    )  # fmt: skip
    assert result.returncode == 1
    assert "non-finite at t = " in result.stderr
    rows = read_csv(out)
    assert 50 < len(rows) < 600  # the rows written before the departure are all there
    assert all(v not in ("nan", "inf") for v in rows[-1])


@pytest.mark.parametrize(
    "args",
    [
        ["simulate", "--aircraft", "no-such-plane", "--duration", "1"],
        ["simulate", "--aircraft", "book-c172"],
        ["simulate", "--aircraft", "book-c172", "--duration", "-1"],
        ["simulate", "--aircraft", "book-c172", "--duration", "1", "--input", "flaps=1"],
        ["simulate", "--aircraft", "book-c172", "--duration", "1", "--input", "rudder=2"],
        ["simulate", "--aircraft", "book-c172", "--duration", "1", "--integrator", "rk2"],
        ["simulate", "--aircraft", "book-c172", "--duration", "1", "--dt", "0"],
        ["simulate", "--aircraft", "book-c172", "--duration", "1", "--lat", "91"],
        ["simulate", "--aircraft", "book-c172", "--duration", "1", "--airspeed", "44", "--trim",
         "--altitude", "3000"],
        ["fly-to-the-moon"],
    ],
)  # fmt: skip
def test_bad_arguments_give_one_line_and_status_2(args):
    result = sitl(*args)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert "error" in lines[0]


def test_aircraft_list_and_show():
    listed = sitl("aircraft", "list")
    assert listed.returncode == 0
    assert "book-c172" in listed.stdout.split()
    assert "c172" in listed.stdout.split()
    shown = sitl("aircraft", "show", "book-c172")
    assert shown.returncode == 0
    assert "aerodynamics.lift_0" in shown.stdout
    assert "0.5674" in shown.stdout
    assert "Motes" in shown.stdout


def test_runway_takeoff_with_wind_turbulence_sensors_and_a_failure(tmp_path):
    # elevator 0.2: in the full-throttle slipstream 0.3 over-rotates into the tail
    out, sensors = tmp_path / "run.csv", tmp_path / "sensors.csv"
    result = sitl(
        "simulate", "--aircraft", "c172", "--duration", "50", "--runway", "--altitude", "1779",
        "--lat", "35.1452", "--lon", "-106.7953", "--heading", "40", "--wind", "5@40",
        "--turbulence", "light", "--input", "throttle=1@1", "--input", "elevator=0.2@1",
        "--fail", "gps-loss@30", "--seed", "3", "--csv", str(out), "--sensors", str(sensors),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "liftoff" in result.stdout
    assert "fault gps-loss injected" in result.stdout
    rows = read_csv(out)
    first = dict(zip(rows[0], map(float, rows[1]), strict=True))
    last = dict(zip(rows[0], map(float, rows[-1]), strict=True))
    assert first["alt_m"] == pytest.approx(1779.0 + 1.23, abs=0.05)  # on the gear
    assert last["alt_m"] > first["alt_m"] + 20.0  # airborne
    sensor_rows = read_csv(sensors)
    assert sensor_rows[0] == ["t_s", "sensor", "quantity", "value"]
    kinds = {r[1] for r in sensor_rows[1:]}
    assert {"AccelReading", "GyroReading", "MagReading", "BaroReading", "GpsReading"} <= kinds
    fix = [r for r in sensor_rows if r[1] == "GpsReading" and r[2] == "fix_type"]
    assert fix[0][3] != fix[-1][3]  # the fix was lost at 30 s


def test_same_seed_same_sensors_other_seed_other_sensors(tmp_path):
    def sensors_of(seed: str, name: str) -> bytes:
        path = tmp_path / name
        result = sitl(
            "simulate", "--aircraft", "c172", "--duration", "2", "--trim", "--seed", seed,
            "--turbulence", "moderate", "--sensors", str(path),
        )  # fmt: skip
        assert result.returncode == 0, result.stderr
        return path.read_bytes()

    assert sensors_of("5", "a.csv") == sensors_of("5", "b.csv")
    assert sensors_of("5", "a.csv") != sensors_of("6", "c.csv")


@pytest.mark.parametrize(
    "args",
    [
        ["--wind", "10"],
        ["--wind", "fast@west"],
        ["--turbulence", "hurricane"],
        ["--fail", "wings@3"],
        ["--seed", "-1"],
        ["--runway", "--integrator", "euler"],
    ],
)
def test_bad_environment_arguments_give_one_line_and_status_2(args):
    result = sitl("simulate", "--aircraft", "c172", "--duration", "1", *args)
    assert result.returncode == 2, result.stderr
    assert len(result.stderr.strip().splitlines()) == 1, result.stderr


def test_a_crash_ends_the_run_with_status_1(tmp_path):
    out = tmp_path / "run.csv"
    result = sitl(
        "simulate", "--aircraft", "c172", "--duration", "60", "--trim", "--altitude", "100",
        "--field-elevation", "0", "--input", "elevator=-1@1", "--csv", str(out),
    )  # fmt: skip
    assert result.returncode == 1
    assert "crash at t = " in result.stderr
    assert len(read_csv(out)) > 250  # the rows before the crash are kept


def test_a_sensor_config_sets_rates_and_a_bad_one_is_refused(tmp_path):
    config, log = tmp_path / "sensors.toml", tmp_path / "log.csv"
    config.write_text("[gps]\nrate_hz = 5\n[airspeed]\nenabled = false\n")
    args = ["simulate", "--aircraft", "c172", "--duration", "2", "--trim", "--sensors", str(log)]
    result = sitl(*args, "--sensor-config", str(config))
    assert result.returncode == 0, result.stderr
    rows = read_csv(log)
    assert sum(1 for r in rows if r[1] == "GpsReading" and r[2] == "fix_type") in (10, 11)
    assert not any(r[1] == "AirspeedReading" for r in rows)
    config.write_text("[gps]\nrate = 5\n")
    bad = sitl(*args, "--sensor-config", str(config))
    assert bad.returncode == 2
    assert "sensors.toml" in bad.stderr and "rate" in bad.stderr
    missing = sitl(*args, "--sensor-config", str(tmp_path / "nope.toml"))
    assert missing.returncode == 2 and "nope.toml" in missing.stderr
