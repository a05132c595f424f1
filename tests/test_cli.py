"""Tests of the command-line tool and the lap plots."""

from __future__ import annotations

import contextlib
import io
import json
import re
import subprocess
import sys
from importlib import resources
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import hybridlap
from hybridlap import cli, plotting, units
from hybridlap.exceptions import TrackError

pytestmark = pytest.mark.filterwarnings("error")

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
PLOTS = ["speed.png", "track_map.png", "gear_rpm.png", "fuel_map.png", "braking_split.png"]
KERS_PLOTS = ["state_of_charge.png"]
POWER_UNIT_PLOTS = ["energy_strategy.png", "energy_balance.png"]   # under fia-2014 and fia-2026
KERS_CHANNEL_COLUMNS = ["kers_force_n", "kers_power_w", "kers_mode", "kers_clipped", "mguh_power_w",
                        "store_energy_j", "state_of_charge"]
KERS_KEYS = ["kers", "rules", "plan", "kers_released_kj", "kers_recovered_kj",
             "lap_time_no_kers_s", "kers_gain_s", "lap_time_without_kers_hardware_s",
             "net_gain_s", "fuel_used_no_kers_kg", "soc_start", "soc_end", "charge_sustaining"]
CHANNEL_COLUMNS = [
    "distance_m", "time_s", "dt_s", "time_end_s", "speed_mps", "speed_kmh", "longitudinal_acceleration_mps2",
    "lateral_acceleration_mps2", "curvature_1pm", "gear", "engine_speed_radps",
    "engine_speed_rpm", "engine_torque_nm", "throttle", "engine_power_w", "tractive_force_n",
    "brake_force_n", "brake_power_w", "engine_brake_force_n", "friction_brake_front_n",
    "friction_brake_rear_n", "brake_pressure_front_pa", "brake_pressure_rear_pa",
    "front_axle_capacity_n", "rear_axle_capacity_n", "resistance_force_n", "cornering_limit_mps", "mode",
    "fuel_mass_flow_kgps", "fuel_used_kg", "aero_mode",
]
ZONE_COLUMNS = ["zone", "kind", "start_index", "end_index", "start_distance_m", "end_distance_m",
                "length_m", "entry_speed_mps", "entry_speed_kmh", "exit_speed_mps",
                "exit_speed_kmh"]
FAST = ["--step", "5", "--no-plots"]


def run(argv: list[str]) -> tuple[int, str, str]:
    """``cli.main(argv)`` in-process; returns (status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = cli.main(argv)
    return status, out.getvalue(), err.getvalue()


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` with its content."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def preset_text() -> str:
    return resources.files("hybridlap.vehicle.presets").joinpath("f1-2009.toml").read_text(
        encoding="utf-8")


def ellipse_csv(path: Path, nan_row: int | None = None) -> Path:
    """A racetrack-database style centreline (an ellipse), optionally with a NaN."""
    t = np.linspace(0.0, 2.0 * np.pi, 200, endpoint=False)
    rows = [f"{500 * np.cos(a):.3f},{300 * np.sin(a):.3f},5.0,5.0" for a in t]
    if nan_row is not None:
        rows[nan_row] = "nan,12.0,5.0,5.0"
    path.write_text("# x_m,y_m,w_tr_right_m,w_tr_left_m\n" + "\n".join(rows) + "\n")
    return path


# --------------------------------------------------------------------------- lap, default run

@pytest.fixture(scope="module")
def default_lap(tmp_path_factory):
    """``hybridlap lap --out DIR`` with every other option at its default."""
    out = tmp_path_factory.mktemp("lap") / "out"
    status, stdout, stderr = run(["lap", "--kers", "none", "--out", str(out)])
    assert status == 0, stderr
    return out, stdout, stderr


def test_lap_writes_all_outputs(default_lap):
    out, stdout, stderr = default_lap
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["channels.csv", "zones.csv", "summary.json"] + PLOTS)
    for name in PLOTS:
        data = (out / name).read_bytes()
        assert data[:8] == PNG_MAGIC, name
        assert len(data) > 20_000, name
    assert stderr == ""
    assert "lap time" in stdout and "Hybridlap Park" in stdout
    assert not list(out.parent.glob(".*partial*"))


def test_lap_table_shows_lap_time_as_minutes(default_lap):
    out, stdout, _ = default_lap
    summary = json.loads((out / "summary.json").read_text())
    shown = re.search(r"(\d):(\d\d\.\d\d\d)", stdout)
    assert shown
    assert abs(60 * int(shown.group(1)) + float(shown.group(2)) - summary["lap_time_s"]) <= 6e-4


def test_channels_csv_consistent_with_summary(default_lap):
    out, _, _ = default_lap
    summary = json.loads((out / "summary.json").read_text())
    ch = pd.read_csv(out / "channels.csv")
    assert list(ch.columns) == CHANNEL_COLUMNS
    n = round(summary["track_length_m"] / summary["segment_length_m"])
    assert len(ch) == n
    assert ch.notna().all().all()
    lap_time = ch["time_s"].iloc[-1] + ch["dt_s"].iloc[-1]
    assert lap_time == pytest.approx(summary["lap_time_s"], abs=1e-4)
    fuel = ch["fuel_used_kg"].iloc[-1] + (ch["fuel_mass_flow_kgps"] * ch["dt_s"]).iloc[-1]
    assert fuel == pytest.approx(summary["fuel_used_kg"], abs=1e-5)
    assert summary["fuel_used_l"] == pytest.approx(summary["fuel_used_kg"] / 0.75, abs=1e-4)
    np.testing.assert_allclose(ch["speed_kmh"], ch["speed_mps"] * 3.6)
    np.testing.assert_allclose(ch["engine_speed_rpm"], ch["engine_speed_radps"] * 30 / np.pi)
    assert ch["speed_kmh"].max() == pytest.approx(summary["max_speed_kmh"], abs=0.01)
    assert ch["speed_kmh"].min() == pytest.approx(summary["min_speed_kmh"], abs=0.01)
    assert np.all(np.diff(ch["distance_m"]) > 0)
    assert set(ch["gear"]) <= set(range(1, 8))


def test_zones_csv_consistent_with_summary(default_lap):
    out, _, _ = default_lap
    summary = json.loads((out / "summary.json").read_text())
    zones = pd.read_csv(out / "zones.csv")
    assert list(zones.columns) == ZONE_COLUMNS
    counts = zones["kind"].value_counts()
    assert counts["traction"] == summary["traction_zones"]
    assert counts["braking"] == summary["braking_zones"]
    assert zones["length_m"].sum() == pytest.approx(summary["track_length_m"], abs=0.01)


def test_summary_json_content(default_lap):
    out, _, _ = default_lap
    summary = json.loads((out / "summary.json").read_text())
    assert summary["car"] == "f1-2009"
    assert summary["track"] == "Hybridlap Park"
    assert summary["output_dir"] == str(out.absolute())
    assert summary["runtime_s"] > 0
    assert len(summary["sector_times_s"]) == 3
    assert sum(summary["sector_times_s"]) == pytest.approx(summary["lap_time_s"], abs=1e-3)


# --------------------------------------------------------------------------- --json

def test_json_stdout_is_one_object(tmp_path):
    out = tmp_path / "out"
    status, stdout, stderr = run(["lap", "--json", "--out", str(out), *FAST])
    assert status == 0, stderr
    data = json.loads(stdout)  # the whole of stdout is the one object
    assert isinstance(data, dict)
    for key in ("lap_time_s", "fuel_used_kg", "max_speed_kmh", "min_speed_kmh",
                "track_length_m", "runtime_s", "output_dir"):
        assert key in data
    assert stderr == ""
    assert data == json.loads((out / "summary.json").read_text())
    assert sorted(p.name for p in out.iterdir()) == ["channels.csv", "summary.json", "zones.csv"]


def test_json_verbose_logs_go_to_stderr(tmp_path):
    status, stdout, stderr = run(["-v", "lap", "--json", "--out", str(tmp_path / "o"), *FAST])
    assert status == 0
    json.loads(stdout)
    assert "Hybridlap Park" in stderr


def test_standing_start(tmp_path):
    status, stdout, _ = run(["lap", "--json", "--standing-start", "--out", str(tmp_path / "o"),
                             *FAST])
    assert status == 0
    data = json.loads(stdout)
    assert data["standing_start"] is True
    assert data["min_speed_kmh"] == pytest.approx(0.0, abs=1.0)


def test_csv_track(tmp_path):
    track = ellipse_csv(tmp_path / "ellipse.csv")
    status, stdout, _ = run(["lap", "--json", "--track", str(track), "--out",
                             str(tmp_path / "o"), *FAST])
    assert status == 0
    assert json.loads(stdout)["track_length_m"] > 2000


# --------------------------------------------------------------------------- errors

def _unknown_key_car(tmp_path: Path) -> Path:
    path = tmp_path / "extra.toml"
    path.write_text(preset_text().replace("[mass]\n", "[mass]\nspare_wheel_kg = 10.0\n", 1))
    return path


def _zero_mass_car(tmp_path: Path) -> Path:
    path = tmp_path / "zero.toml"
    text, n = re.subn(r"car_with_driver_kg\s*=\s*[0-9.]+", "car_with_driver_kg = 0.0",
                      preset_text())
    assert n == 1
    path.write_text(text)
    return path


BAD_INPUTS = {
    "track csv with NaN": (lambda p: ["--track", str(ellipse_csv(p / "bad.csv", 50))], "nan"),
    "car with unknown key": (lambda p: ["--car", str(_unknown_key_car(p))], "spare_wheel_kg"),
    "car with zero mass": (lambda p: ["--car", str(_zero_mass_car(p))], "car_with_driver_kg"),
    "negative step": (lambda p: ["--step", "-1"], "--step"),
    "nan step": (lambda p: ["--step", "nan"], "--step"),
    "negative bridges": (lambda p: ["--bridges", "-1"], "bridges"),
    "negative smoothing": (lambda p: ["--smoothing", "-0.5"], "smoothing"),
    "unknown car": (lambda p: ["--car", "no-such-car"], "no-such-car"),
    "unknown track": (lambda p: ["--track", "no-such-track"], "no-such-track"),
    "missing track file": (lambda p: ["--track", str(p / "missing.csv")], "no such file"),
}


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, case):
    make, needle = BAD_INPUTS[case]
    extra = make(tmp_path)
    before = snapshot(tmp_path)
    out = tmp_path / "results" / "lap"
    status, stdout, stderr = run(["lap", "--out", str(out), *extra])
    assert status == 2
    assert stdout == ""
    lines = stderr.splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("hybridlap: error: ")
    assert needle in lines[0]
    assert "Traceback" not in stderr
    assert not (tmp_path / "results").exists()
    assert snapshot(tmp_path) == before


def test_out_is_a_file(tmp_path):
    target = tmp_path / "file.txt"
    target.write_text("keep")
    status, _, stderr = run(["lap", "--out", str(target), *FAST])
    assert status == 2
    assert stderr.startswith("hybridlap: error: option --out")
    assert target.read_text() == "keep"


def test_existing_output_untouched_on_input_error(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "channels.csv").write_text("old run\n")
    (out / "notes.txt").write_text("mine\n")
    before = snapshot(tmp_path)
    status, _, stderr = run(["lap", "--out", str(out), "--step", "-1"])
    assert status == 2 and len(stderr.splitlines()) == 1
    assert snapshot(tmp_path) == before


def test_existing_output_untouched_when_writing_fails(tmp_path, monkeypatch):
    """An error while the files are being written leaves no partial output."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "channels.csv").write_text("old run\n")
    before = snapshot(tmp_path)

    def broken(lap):
        raise TrackError("plot: track: x: cannot be drawn")

    monkeypatch.setattr(plotting, "plot_fuel_map", broken)
    status, stdout, stderr = run(["lap", "--out", str(out), "--step", "5"])
    assert status == 2
    assert stdout == ""
    assert stderr == "hybridlap: error: plot: track: x: cannot be drawn\n"
    assert snapshot(tmp_path) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_bug_keeps_traceback(tmp_path, monkeypatch):
    def bug(lap):
        raise ZeroDivisionError("bug")

    monkeypatch.setattr(plotting, "plot_speed", bug)
    with pytest.raises(ZeroDivisionError):
        cli.main(["lap", "--out", str(tmp_path / "o"), "--step", "5"])
    assert list(tmp_path.iterdir()) == []


def test_rerun_replaces_own_files_and_keeps_others(tmp_path):
    out = tmp_path / "out"
    assert run(["lap", "--out", str(out), "--step", "5"])[0] == 0
    assert (out / "speed.png").is_file()
    (out / "notes.txt").write_text("mine\n")
    assert run(["lap", "--out", str(out), *FAST])[0] == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["channels.csv", "notes.txt", "summary.json", "zones.csv"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_usage_errors_exit_2():
    assert run(["no-such-command"])[0] == 2
    assert run([])[0] == 2
    assert run(["lap", "--step", "abc"])[0] == 2


def test_version():
    status, stdout, _ = run(["--version"])
    assert status == 0
    assert stdout.strip() == f"hybridlap {hybridlap.__version__}"


# --------------------------------------------------------------------------- listings

def test_tracks_lists_builtins():
    status, stdout, _ = run(["tracks"])
    assert status == 0
    for name in hybridlap.list_tracks():
        assert name in stdout
    assert "5.195" in stdout  # hybridlap-park length in km
    assert "CSV" in stdout


def test_cars_lists_builtins():
    status, stdout, _ = run(["cars"])
    assert status == 0
    for name in hybridlap.list_cars():
        assert name in stdout
    car = hybridlap.load_car("f1-2009")
    power, _ = cli.listings.peak_power(car)
    assert 500e3 < power < 650e3
    assert f"{power / 1000:.0f}" in stdout


# --------------------------------------------------------------------------- plotting

def test_bsfc_map_reproduces_car_map():
    """The plotted BSFC is the file's flow over T ω at the table's own nodes."""
    car = hybridlap.load_car("f1-2009")
    rpm, torque, bsfc = plotting.bsfc_map(car)
    fm = car.engine.fuel_map
    checked = 0
    for i, r in enumerate(fm.speed_rpm):
        for j, t in enumerate(fm.torque_nm):
            ri = int(np.argmin(abs(rpm - r)))
            tj = int(np.argmin(abs(torque - t)))
            if t > 0 and abs(rpm[ri] - r) < 1e-6 and abs(torque[tj] - t) < 1e-6:
                expected = fm.fuel_flow_gs[i][j] / (t * r * units.RPM) * 3.6e6
                assert bsfc[ri, tj] == pytest.approx(expected, rel=1e-9)
                checked += 1
    assert checked == len(fm.speed_rpm) * (len(fm.torque_nm) - 1)


def test_plots_are_figures(tmp_path):
    from matplotlib.figure import Figure

    car = hybridlap.load_car("f1-2009")
    lap = hybridlap.simulate_lap(car, hybridlap.load_track("oval", step=5.0),
                                 standing_start=True)
    for func in (plotting.plot_speed, plotting.plot_track_map, plotting.plot_gear_rpm,
                 plotting.plot_fuel_map):
        fig = func(lap)
        assert isinstance(fig, Figure)
        assert fig.axes[0].get_title()
        path = plotting.save(fig, tmp_path / f"{func.__name__}.png")
        assert path.read_bytes()[:8] == PNG_MAGIC


def test_warnings_of_a_run_are_printed_once_per_kind_at_its_end(capsys):
    """Without -v the CLI collects the hybridlap logger's warnings and prints them on
    stderr when the run ends: one line per kind (per message template), with a count of
    the others of that kind; nothing below WARNING."""
    import logging

    log = logging.getLogger("hybridlap")
    handler = cli.output.DeferredWarnings()
    log.addHandler(handler)
    try:
        for t in (1.5, 2.5, 3.5):
            log.warning("LTO: lap %.1f s", t)
        log.warning("another kind")
        log.info("not shown")
    finally:
        log.removeHandler(handler)
    handler.print_all()
    assert capsys.readouterr().err.splitlines() == [
        "hybridlap: warning: LTO: lap 1.5 s (and 2 more like it)",
        "hybridlap: warning: another kind"]
    handler.print_all()
    assert capsys.readouterr().err == ""


def test_format_lap_time():
    assert units.format_lap_time(91.0146) == "1:31.015"
    assert units.format_lap_time(59.9996) == "1:00.000"
    assert units.format_lap_time(5.25) == "0:05.250"


# --------------------------------------------------------------------------- KERS

def test_lap_kers_json_keys_and_channels(tmp_path):
    out = tmp_path / "out"
    status, stdout, stderr = run(["lap", "--kers", "E2", "--json", "--out", str(out), *FAST])
    assert status == 0, stderr
    assert stderr == ""
    data = json.loads(stdout)
    for key in KERS_KEYS:
        assert key in data, key
    assert data["kers"] == "E2" and data["rules"] == "fia-2009"
    assert data["car"] == "f1-2009+E2"
    assert 0 < data["kers_released_kj"] <= 400.0 + 1e-6
    assert data["kers_recovered_kj"] > 0
    assert data["kers_gain_s"] == pytest.approx(data["lap_time_no_kers_s"] - data["lap_time_s"],
                                                abs=2e-4)
    assert data == json.loads((out / "summary.json").read_text())
    ch = pd.read_csv(out / "channels.csv")
    assert list(ch.columns) == CHANNEL_COLUMNS + KERS_CHANNEL_COLUMNS
    assert ch.notna().all().all()
    assert ch["state_of_charge"].between(-1e-9, 1 + 1e-9).all()
    assert ch["kers_force_n"].max() > 0 and ch["kers_force_n"].min() < 0


def test_lap_kers_options_and_plots(tmp_path):
    out = tmp_path / "out"
    status, stdout, stderr = run(["lap", "--kers", "M1", "--rules", "fia-2014", "--plan",
                                  "everywhere", "--initial-soc", "0.5", "--step", "5",
                                  "--out", str(out)])
    assert status == 0, stderr
    assert "KERS released" in stdout and "M1" in stdout and "fia-2014" in stdout
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["channels.csv", "zones.csv", "summary.json"] + PLOTS + KERS_PLOTS + POWER_UNIT_PLOTS)
    for name in PLOTS + KERS_PLOTS + POWER_UNIT_PLOTS:
        assert (out / name).read_bytes()[:8] == PNG_MAGIC, name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["soc_start"] == pytest.approx(0.5)
    assert summary["plan"].startswith("everywhere")
    # a rerun without KERS removes the KERS plot
    assert run(["lap", "--kers", "none", "--out", str(out), "--step", "5"])[0] == 0
    assert not (out / "state_of_charge.png").exists()
    assert not (out / "energy_strategy.png").exists()
    assert (out / "braking_split.png").is_file()


def _broken_kers(tmp_path: Path) -> Path:
    text = resources.files("hybridlap.kers.presets.layouts").joinpath("E2.toml").read_text(
        encoding="utf-8")
    path = tmp_path / "broken.toml"
    text, n = re.subn(r"max_power_kw\s*=\s*[0-9.]+", "max_power_kw = -65.0", text)
    assert n == 1
    path.write_text(text)
    return path


KERS_BAD_INPUTS = {
    "rules without kers": (lambda p: ["--kers", "none", "--rules", "fia-2014"], "--rules"),
    "plan without kers": (lambda p: ["--kers", "none", "--plan", "longest:2"], "--plan"),
    "soc without kers": (lambda p: ["--kers", "none", "--initial-soc", "0.5"], "--initial-soc"),
    "setting of a kers without kers": (lambda p: ["--kers", "none", "--set",
                                                  "motor.max_power_kw=70"], "motor.max_power_kw"),
    "bad plan": (lambda p: ["--kers", "E2", "--plan", "fastest:3"], "fastest:3"),
    "bad plan number": (lambda p: ["--kers", "E2", "--plan", "longest:x"], "longest:x"),
    "missing plan csv": (lambda p: ["--kers", "E2", "--plan", str(p / "no.csv")], "no such file"),
    "soc above 1": (lambda p: ["--kers", "E2", "--initial-soc", "1.5"], "initial_soc"),
    "unknown kers": (lambda p: ["--kers", "E9"], "E9"),
    "unknown rules": (lambda p: ["--kers", "E2", "--rules", "fia-1999"], "fia-1999"),
    "broken kers toml": (lambda p: ["--kers", str(_broken_kers(p))], "max_power_kw"),
    "missing kers toml": (lambda p: ["--kers", str(p / "none.toml")], "none.toml"),
}


@pytest.mark.parametrize("case", list(KERS_BAD_INPUTS))
def test_kers_bad_input_is_one_line_and_writes_nothing(tmp_path, case):
    make, needle = KERS_BAD_INPUTS[case]
    extra = make(tmp_path)
    before = snapshot(tmp_path)
    out = tmp_path / "results" / "lap"
    status, stdout, stderr = run(["lap", "--out", str(out), "--step", "5", *extra])
    assert status == 2
    assert stdout == ""
    lines = stderr.splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("hybridlap: error: ")
    assert needle in lines[0]
    assert not (tmp_path / "results").exists()
    assert snapshot(tmp_path) == before


def test_kers_lists_builtins():
    status, stdout, _ = run(["kers"])
    assert status == 0
    from hybridlap.kers import list_kers, load_kers

    for name in list_kers():
        assert name in stdout
        assert f"{load_kers(name).usable_energy / 1e3:.0f}" in stdout
    assert "supercapacitor" in stdout and "flywheel" in stdout
    assert "added mass" in stdout


def test_rules_lists_builtins():
    status, stdout, _ = run(["rules"])
    assert status == 0
    from hybridlap.kers import list_rules

    for name in list_rules():
        assert name in stdout
    assert "60 kW (wheels)" in stdout and "400 kJ (wheels)" in stdout
    assert "120 kW (motor)" in stdout


def test_kers_plots_are_figures(tmp_path):
    from matplotlib.figure import Figure

    car = hybridlap.load_car("f1-2009")
    lap = hybridlap.simulate_lap(car, hybridlap.load_track("hybridlap-park", step=5.0), kers="E2")
    for func in (plotting.plot_speed, plotting.plot_state_of_charge, plotting.plot_braking_split):
        fig = func(lap)
        assert isinstance(fig, Figure)
        assert fig.axes[0].get_title()
        assert plotting.save(fig, tmp_path / f"{func.__name__}.png").read_bytes()[:8] == PNG_MAGIC
    no_kers = hybridlap.simulate_lap(car, hybridlap.load_track("oval", step=5.0))
    with pytest.raises(ValueError):
        plotting.plot_state_of_charge(no_kers)
    assert isinstance(plotting.plot_braking_split(no_kers), Figure)


# --------------------------------------------------------------------------- console script

def test_console_script_exit_status(tmp_path):
    exe = Path(sys.executable).parent / "hybridlap"
    assert exe.is_file()
    out = tmp_path / "out"
    bad = subprocess.run([str(exe), "lap", "--step", "-1", "--out", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2
    assert bad.stdout == ""
    assert bad.stderr.splitlines() == [
        "hybridlap: error: option --step: step: -1.0: outside the range 0.01 to 100 m (segment "
        "length, at most a tenth of the lap too)"]
    assert not out.exists()
    good = subprocess.run([str(exe), "lap", "--json", "--out", str(out), *FAST],
                          capture_output=True, text=True, timeout=120)
    assert good.returncode == 0, good.stderr
    assert json.loads(good.stdout)["lap_time_s"] > 0


def test_first_compilation_notice_is_printed_once_on_stderr(monkeypatch):
    """The first real compilation of a hybridlap kernel in a process calls the notice
    once, and main() prints it on stderr (never stdout, so --json stays clean); a kernel
    loaded from the cache never fires it (numba's compile event is not sent for a load).
    Checked with two fresh probe kernels in a 'hybridlap' module, uncached."""
    import numba

    from hybridlap import compilation

    probes = []
    for k in range(2):
        namespace = {"__name__": "hybridlap._notice_probe"}
        exec(f"def probe_{k}(x):\n    return x + {k}\n", namespace)
        probes.append(numba.njit(cache=False)(namespace[f"probe_{k}"]))
    monkeypatch.setattr(compilation.NOTICE, "compiled", 0)
    seen = []
    compilation.set_notice(seen.append)
    try:
        probes[0](1.0)
        probes[1](1.0)
    finally:
        compilation.set_notice(None)
    assert len(seen) == 1 and "compiling the numba kernels for the first time" in seen[0]
    assert "hybridlap compile" in seen[0] and "\n" not in seen[0]
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        cli._compile_notice(seen[0])
    assert err.getvalue() == f"hybridlap: {seen[0]}\n"


def test_compile_command_reports_every_kernel_group():
    status, out, err = run(["compile", "--json"])
    assert status == 0 and err == ""
    summary = json.loads(out)
    names = [s["name"] for s in summary["steps"]]
    assert names == ["lap", "KERS lap", "fuel consumption optimiser", "lap-time optimiser",
                     "energy optimiser", "stint DP", "race and pit stop optimiser",
                     "power flows and recoverable energy"]
    # the session compiled them all before the first test: now they are all loaded
    assert summary["kernels_compiled"] == 0
    assert summary["cache_dir"]
