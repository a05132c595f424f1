"""Tests of the basic calculations (Eqs. 1-5, Figs. 4 and 5) and of the recoverable energy."""

from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.integrate import quad

import hybridlap as hl
from hybridlap import cli
from hybridlap.analysis import (braking_manoeuvre, deceleration_power_split, drag_power,
                                harvest_efficiency, harvest_power_limit, max_braking_power,
                                normal_load, power_flows, recoverable_energy, rolling_power)
from hybridlap.analysis.power_flows import MANOEUVRE_COLUMNS, POWER_FLOW_COLUMNS
from hybridlap.exceptions import ConfigError
from hybridlap.kers import car_with_kers, load_kers, load_rules
from hybridlap.vehicle.pack import equivalent_masses

from helpers import DATABASE, G, RPM, Reference
from test_solver import braking_grips

pytestmark = pytest.mark.filterwarnings("error")

KMH = 1.0 / 3.6
V300, V100 = 300.0 * KMH, 100.0 * KMH
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def run(argv: list[str]) -> tuple[int, str, str]:
    """``cli.main(argv)`` in-process; returns (status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = cli.main(argv)
    return status, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def manoeuvres(car):
    """The Fig. 5 manoeuvres, 300 -> 100 km/h with E2 under fia-2009, by mu."""
    return {mu: braking_manoeuvre(car, "E2", "fia-2009", V300, V100, mu=mu) for mu in (1.35, 1.7)}


# --------------------------------------------------------------------------- Eqs. (1)-(5)

def test_eq1_drag_power():
    assert drag_power(80.0, 1.2, 1.0) == pytest.approx(0.5 * 1.2 * 1.0 * 80.0 ** 3, rel=1e-12)
    v = np.array([0.0, 10.0, 50.0, 90.0])
    np.testing.assert_allclose(drag_power(v, 1.225, 0.95), 0.5 * 1.225 * 0.95 * v ** 3,
                               rtol=1e-12)


def test_eq2_rolling_power():
    v = np.array([0.0, 20.0, 83.3])
    n = np.array([6000.0, 9000.0, 24000.0])
    np.testing.assert_allclose(rolling_power(v, n, 0.01, 1e-6), (0.01 + 1e-6 * v ** 2) * n * v,
                               rtol=1e-12)
    assert isinstance(rolling_power(30.0, 7000.0, 0.012, 2e-6), float)


def test_eq3_normal_load():
    m, rho, cla = 620.0, 1.2, 4.2
    for v in (0.0, 40.0, 83.3):
        assert normal_load(v, m, rho, cla) == pytest.approx(m * G + 0.5 * rho * cla * v * v,
                                                            rel=1e-12)
    v = np.linspace(0.0, 90.0, 7)
    np.testing.assert_allclose(normal_load(v, m, rho, cla), m * G + 0.5 * rho * cla * v ** 2,
                               rtol=1e-12)


def test_eq4_max_braking_power():
    assert max_braking_power(83.3, 24000.0, 1.7) == pytest.approx(1.7 * 24000.0 * 83.3)
    v = np.array([10.0, 50.0])
    np.testing.assert_allclose(max_braking_power(v, np.array([7e3, 1.5e4]), 1.35),
                               1.35 * np.array([7e3, 1.5e4]) * v)


def test_eq5_split_kers_and_engine_within_the_rear_room_then_friction():
    v, fb = 50.0, 20_000.0
    # a rear with room for all of it: engine braking, KERS, then the friction brakes
    out = deceleration_power_split(v, fb, 2000.0, 300.0, -100.0, 2500.0, 1200.0, 0.57)
    assert out["engine"] == pytest.approx(2500.0 * v)
    assert out["kers"] == pytest.approx(1200.0 * v)
    assert out["friction"] == pytest.approx((fb - 3700.0) * v)
    assert out["friction_front"] == pytest.approx(0.57 * out["friction"])
    assert out["total"] == pytest.approx((fb + 2000.0 + 300.0 - 100.0) * v)
    # a small braking force: the harvest takes it first, engine braking the rest
    small = deceleration_power_split(v, 1000.0, 0.0, 0.0, 0.0, 2500.0, 1200.0, 0.57)
    assert small["kers"] == pytest.approx(1000.0 * v)
    assert small["engine"] == 0.0 and small["friction"] == 0.0
    # a rear axle with little room: (1 - b) F + b (E + H) <= X_r, so E + H <= 1500 N here
    b, cap_r = 0.6, 0.4 * fb + 0.6 * 1500.0
    tight = deceleration_power_split(v, fb, 0.0, 0.0, 0.0, 2500.0, 1200.0, b, cap_r)
    assert tight["kers"] == pytest.approx(1200.0 * v)
    assert tight["engine"] == pytest.approx(300.0 * v)
    rear = tight["friction_rear"] / v + 1500.0
    assert rear == pytest.approx(cap_r, rel=1e-12)
    # brake-by-wire: the front keeps b F, the rear's share is harvest, engine, friction
    bbw = deceleration_power_split(v, fb, 0.0, 0.0, 0.0, 2500.0, 1200.0, b, cap_r, True)
    assert bbw["friction_front"] == pytest.approx(b * fb * v)
    assert bbw["kers"] + bbw["engine"] + bbw["friction_rear"] == pytest.approx((1 - b) * fb * v)
    assert bbw["kers"] == pytest.approx(1200.0 * v) and bbw["engine"] == pytest.approx(2500.0 * v)
    # vectorised
    arr = deceleration_power_split(np.array([10.0, 60.0]), np.array([5e3, 3e4]), 0.0, 0.0, 0.0,
                                   2000.0, 1000.0, 0.5)
    np.testing.assert_allclose(arr["total"], [5e4, 1.8e6])


# --------------------------------------------------------------------------- Fig. 4

def test_power_flows_table(car):
    ref = Reference(car_with_kers(car, load_kers("E2")))
    flows = power_flows(car, "E2", "fia-2009", np.array([0.0, 50.0, 150.0, 300.0]) * KMH)
    assert list(flows.columns) == list(POWER_FLOW_COLUMNS)
    assert flows.notna().all().all()
    for row in flows.itertuples(index=False):
        v = row.speed_mps
        n = ref.m * G + ref.downforce(v)
        assert row.normal_load_n == pytest.approx(n, rel=1e-9)
        assert row.drag_power_w == pytest.approx(ref.drag(v) * v, rel=1e-9, abs=1e-9)
        assert row.rolling_power_w == pytest.approx(ref.rolling(v, n) * v, rel=1e-9, abs=1e-9)
        # Eq. (4) with the load-sensitive mu at the mean tyre load (the axles' mean values)
        mu0, s = float(np.mean(ref.mu_b)), float(np.mean(ref.s))
        mu = max(mu0 * (1.0 + s * (n / 4 * float(np.mean([1 / x for x in ref.fz0])) - 1.0)),
                 0.2 * mu0)
        assert row.max_braking_power_w == pytest.approx(mu * n * v, rel=1e-9, abs=1e-9)
        assert row.kers_power_limit_w <= 60e3 + 1e-6
        # the tyres brake as hard as the brake system lets them (balance, engine braking,
        # each axle within its grip), which is at most Eq. (4)
        parts = row.engine_braking_power_w + row.kers_power_w + row.friction_brake_power_w
        gear = int(row.gear) - 1
        assert parts == pytest.approx(ref.straight_braking_force(v, gear) * v, rel=1e-7, abs=1e-6)
        assert parts <= row.max_braking_power_w * (1 + 1e-9) + 1e-9
        assert row.friction_brake_power_w >= 0.0
    top = flows.iloc[-1]
    assert top.kers_power_limit_w == pytest.approx(60e3)      # the rule limits at 300 km/h
    assert top.max_braking_power_w > 40 * top.kers_power_limit_w


def test_power_flows_mu_override_and_bad_input(car):
    lo = power_flows(car, "E2", speeds=[V300], mu=1.35)
    hi = power_flows(car, "E2", speeds=[V300], mu=1.7)
    assert lo["max_braking_power_w"].iloc[0] == pytest.approx(
        hi["max_braking_power_w"].iloc[0] * 1.35 / 1.7, rel=1e-9)
    with pytest.raises(ConfigError):
        power_flows(car, "E2", speeds=[-1.0])
    with pytest.raises(ConfigError):
        power_flows(car, None, "fia-2009", speeds=[10.0])


def test_harvest_efficiency_and_power_limit(car):
    e2, m1, e1 = load_kers("E2"), load_kers("M1"), load_kers("E1")
    assert harvest_efficiency(e2) == pytest.approx(0.97 * 0.93 * 0.97)
    assert harvest_efficiency(m1) == pytest.approx(m1.cvt.efficiency)
    assert harvest_efficiency(e1, car) == pytest.approx(0.98 * 0.93 * 0.97 * 0.92)
    assert harvest_power_limit(e2, load_rules("fia-2009")) == pytest.approx(60e3)
    assert harvest_power_limit(e2, load_rules("fia-2014")) == pytest.approx(120e3 / 0.97)


# --------------------------------------------------------------------------- Fig. 5

def _reference_run(car, mu):
    """solve_ivp of m_eq dv/dt = -(F_b,max + drag + rolling), independent of hybridlap."""
    braked = car.with_changes(tyre={"mu_braking": mu, "mu_lateral": mu})
    return Reference(car_with_kers(braked, load_kers("E2"))).braking_run(V300, V100)


@pytest.mark.parametrize("mu", [1.35, 1.7])
def test_manoeuvre_matches_solve_ivp(car, manoeuvres, mu):
    m = manoeuvres[mu]
    distance, duration = _reference_run(car, mu)
    assert m.duration == pytest.approx(duration, rel=5e-3)
    assert m.distance == pytest.approx(distance, rel=5e-3)
    h = m.history
    assert list(h.columns) == list(MANOEUVRE_COLUMNS)
    assert h["speed_mps"].iloc[0] == pytest.approx(V300)
    assert h["speed_end_mps"].iloc[-1] == pytest.approx(V100)
    assert np.all(np.diff(h["speed_mps"]) < 0)
    assert h["time_s"].iloc[-1] + h["dt_s"].iloc[-1] == pytest.approx(m.duration)


def _kinetic_energy_lost(car, v_from, v_to):
    """∫ m_eq(g(v)) v dv over the braking gears, from the car's file data (Eq. 6)."""
    kcar = car_with_kers(car, load_kers("E2"))
    meq = equivalent_masses(kcar)
    tau = np.asarray(kcar.gearbox.ratios) * kcar.gearbox.final_drive
    r, down = kcar.geometry.wheel_radius_m, kcar.gearbox.downshift_rpm * RPM
    rev = kcar.engine.rev_limit_rpm * RPM
    # gear g brakes from the higher of its downshift speed and the rev limit's speed in
    # the gear below (the driver shifts down as soon as the lower gear can take it)
    shifts = [max(down * r / tau[g], rev * r / tau[g - 1]) for g in range(1, tau.size)]

    def gear(v):
        for g in range(tau.size - 1, 0, -1):
            if v > shifts[g - 1]:
                return g
        return 0

    points = [v for v in shifts if v_to < v < v_from]
    return quad(lambda v: meq[gear(v)] * v, v_to, v_from, points=points or None, limit=200)[0]


@pytest.mark.parametrize("mu", [1.35, 1.7])
def test_manoeuvre_conserves_energy(car, manoeuvres, mu):
    m = manoeuvres[mu]
    sinks = m.drag_work + m.rolling_work + m.engine_work + m.kers_work + m.friction_work
    ke = _kinetic_energy_lost(car, V300, V100)
    assert sinks == pytest.approx(ke, rel=5e-3)
    assert m.kinetic_energy == pytest.approx(ke, rel=5e-3)
    assert min(m.drag_work, m.rolling_work, m.engine_work, m.kers_work, m.friction_work) > 0
    # the store gets less than the wheels: efficiency and I²R losses
    eta = harvest_efficiency(load_kers("E2"))
    assert 0.9 * eta * m.kers_work < m.stored < eta * m.kers_work


def test_manoeuvre_kers_within_limits(manoeuvres):
    for m in manoeuvres.values():
        h = m.history
        assert h["kers_power_w"].max() <= 60e3 * (1 + 1e-9)
        assert m.kers_work <= 60e3 * m.duration * (1 + 1e-9)
        total = (h["engine_brake_force_n"] + h["kers_force_n"] + h["friction_brake_front_n"]
                 + h["friction_brake_rear_n"])
        np.testing.assert_allclose(total, h["brake_force_n"], rtol=1e-12)


def test_higher_mu_brakes_shorter(manoeuvres):
    lo, hi = manoeuvres[1.35], manoeuvres[1.7]
    assert hi.duration < lo.duration
    assert hi.distance < lo.distance
    assert hi.mean_brake_force > lo.mean_brake_force
    assert hi.kers_work < lo.kers_work        # less time at the 60 kW limit


def test_manoeuvre_without_kers_and_full_store(car):
    bare = braking_manoeuvre(car, None, None, V300, V100, mu=1.7, step=0.2)
    assert bare.kers_work == 0.0 and bare.stored == 0.0 and bare.kers is None
    full = braking_manoeuvre(car, "E2", "fia-2009", V300, V100, mu=1.7, step=0.2,
                             initial_soc=1.0)
    assert full.kers_work == pytest.approx(0.0, abs=1e-6)
    flywheel = braking_manoeuvre(car, "M1", "fia-2009", V300, V100, mu=1.7, step=0.2)
    assert 0.0 < flywheel.stored < flywheel.kers_work


def test_manoeuvre_bad_input(car):
    with pytest.raises(ConfigError):
        braking_manoeuvre(car, "E2", None, V100, V300, mu=1.7)
    with pytest.raises(ConfigError):
        braking_manoeuvre(car, "E2", None, V300, V100, mu=0.0)
    with pytest.raises(ConfigError):
        braking_manoeuvre(car, "E2", None, V300, V100, mu=1.7, step=-1.0)


# --------------------------------------------------------------------------- recoverable

@pytest.fixture(scope="module")
def park_lap(car):
    track = hl.load_track("hybridlap-park", step=5.0)
    return hl.simulate_lap(car_with_kers(car, load_kers("E2")), track)


def test_recoverable_bounds(park_lap):
    rec = recoverable_energy(park_lap, 60e3, harvest_efficiency(load_kers("E2")))
    assert 0.0 < rec.recoverable_wheels <= rec.braking_energy
    assert rec.recoverable_wheels <= 60e3 * rec.braking_time * (1 + 1e-12)
    assert rec.recoverable_store == pytest.approx(rec.recoverable_wheels * 0.97 * 0.93 * 0.97)
    assert rec.braking_energy > rec.engine_braking_energy > 0.0
    assert rec.zones["recoverable_energy_kj"].sum() == pytest.approx(rec.recoverable_wheels / 1e3)
    assert rec.zones["braking_energy_kj"].sum() == pytest.approx(rec.braking_energy / 1e3)
    assert len(rec.zones) == int((park_lap.zones["kind"] == "braking").sum())
    # the braking energy is the tyre force times the distance over the braking segments
    ch = park_lap.channels
    braking = ch["mode"] == -1
    assert rec.braking_energy == pytest.approx(
        float((ch["brake_force"][braking] * park_lap.track.step).sum()), rel=1e-9)
    json.dumps(rec.summary(), allow_nan=False)


def test_recoverable_limits(park_lap):
    unlimited = recoverable_energy(park_lap, math.inf)
    # with no power limit the harvest takes the rear axle's room in every braking
    # segment, (X_r - (1 - b) F) / b within [0, F], X_r the rear's braking grip
    a = park_lap.arrays
    braking = a.mode == -1
    brake, _, cap_r = braking_grips(Reference(park_lap.car), park_lap.track, park_lap,
                                    a.eval_speed)
    b = park_lap.car.brakes.balance_front
    room = np.clip((cap_r - (1.0 - b) * brake) / b, 0.0, brake)
    assert unlimited.recoverable_wheels == pytest.approx(
        float(np.sum(room[braking]) * park_lap.track.step), rel=1e-7)
    assert unlimited.recoverable_store is None
    small = recoverable_energy(park_lap, 1e3)   # nearly every braking segment brakes harder
    # the limit holds all through each segment: F <= P / v at its entry (highest) speed, so
    # the recovery is P times the sum of ds / v_entry, a little less than P times the time
    a = park_lap.arrays
    braking = a.mode == -1
    at_limit = 1e3 * float(np.sum(park_lap.track.step / a.speed[:-1][braking]))
    assert 0.98 * at_limit < small.recoverable_wheels <= at_limit * (1 + 1e-12)
    assert at_limit < 1e3 * small.braking_time
    rising = [recoverable_energy(park_lap, p).recoverable_wheels for p in (30e3, 60e3, 120e3)]
    assert rising == sorted(rising)
    with pytest.raises(ConfigError):
        recoverable_energy(park_lap, 0.0)
    with pytest.raises(ConfigError):
        recoverable_energy(park_lap, 60e3, efficiency=1.5)


# --------------------------------------------------------------------------- CLI

def test_cli_power_flows(tmp_path):
    out = tmp_path / "pf"
    status, stdout, stderr = run(["power-flows", "--out", str(out), "--json"])
    assert status == 0, stderr
    data = json.loads(stdout)
    assert isinstance(data, dict)
    assert data["kers"] == "E2" and data["rules"] == "fia-2009"
    assert [m["mu"] for m in data["manoeuvres"]] == [1.35, 1.7]
    assert data["manoeuvres"][1]["duration_s"] < data["manoeuvres"][0]["duration_s"]
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(["power_flows.csv", "fig4_power_flows.png", "fig5_braking.png",
                            "braking_manoeuvre_mu1.35.csv", "braking_manoeuvre_mu1.70.csv",
                            "summary.json"])
    for name in ("fig4_power_flows.png", "fig5_braking.png"):
        assert (out / name).read_bytes()[:8] == PNG_MAGIC
    flows = pd.read_csv(out / "power_flows.csv")
    assert flows["speed_kmh"].max() == pytest.approx(350.0)
    assert json.loads((out / "summary.json").read_text()) == data
    # the table
    status, stdout, _ = run(["power-flows", "--out", str(out), "--no-plots", "--kers", "M1"])
    assert status == 0
    assert "1.35" in stdout and "1.70" in stdout and "recovered" in stdout


def _ellipse(path: Path, a: float, b: float) -> Path:
    t = np.linspace(0.0, 2.0 * np.pi, 240, endpoint=False)
    path.write_text("# x_m,y_m,w_tr_right_m,w_tr_left_m\n" + "\n".join(
        f"{a * np.cos(x):.3f},{b * np.sin(x):.3f},5.0,5.0" for x in t) + "\n")
    return path


@pytest.fixture
def small_database(tmp_path):
    folder = tmp_path / "db" / "racelines"
    folder.mkdir(parents=True)
    _ellipse(folder / "Wide.csv", 900.0, 250.0)
    _ellipse(folder / "Narrow.csv", 600.0, 150.0)
    return tmp_path / "db"


def test_cli_recoverable_on_a_database(tmp_path, small_database):
    out = tmp_path / "rec"
    status, stdout, stderr = run(["recoverable", "--database", str(small_database), "--step", "5",
                                  "--out", str(out), "--json"])
    assert status == 0, stderr
    assert stderr == ""         # no progress bar when stderr is not a terminal
    data = json.loads(stdout)
    assert [c["circuit"] for c in data["circuits"]] == sorted(
        ["Wide", "Narrow"], key=lambda n: -next(c["recoverable_wheels_kj"]
                                               for c in data["circuits"] if c["circuit"] == n))
    for c in data["circuits"]:
        assert 0 < c["recoverable_wheels_kj"] <= c["braking_energy_kj"]
        assert c["recoverable_wheels_kj"] <= 60.0 * c["braking_time_s"] + 1e-6
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["recoverable_energy.csv", "recoverable_zones.csv", "recoverable_energy.png",
         "summary.json"])
    table = pd.read_csv(out / "recoverable_energy.csv")
    assert list(table["circuit"]) == [c["circuit"] for c in data["circuits"]]
    status, stdout, _ = run(["recoverable", "--database", str(small_database), "--step", "5",
                             "--tracks", "narrow", "--out", str(out), "--no-plots"])
    assert status == 0
    assert "Narrow" in stdout and "Wide" not in stdout
    assert not (out / "recoverable_energy.png").exists()      # stale plot removed


@pytest.mark.parametrize("argv, needle", [
    (["--database", "{tmp}/missing"], "no such folder"),
    (["--tracks", "Nowhere"], "Nowhere"),
    (["--step", "-5"], "--step"),
    (["--rules", "no-such-rules"], "no-such-rules"),
])
def test_cli_recoverable_errors(tmp_path, small_database, monkeypatch, argv, needle):
    monkeypatch.setenv("HYBRIDLAP_DATABASE", str(small_database))
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    out = tmp_path / "results" / "rec"
    status, stdout, stderr = run(["recoverable", "--out", str(out), *argv])
    assert status == 2
    assert stdout == ""
    lines = stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("hybridlap: error: ")
    assert needle in lines[0]
    assert not (tmp_path / "results").exists()


def test_cli_recoverable_without_database(tmp_path, monkeypatch):
    monkeypatch.setattr(cli.recoverable, "default_database", lambda: None)
    monkeypatch.delenv("HYBRIDLAP_DATABASE", raising=False)
    status, _, stderr = run(["recoverable", "--out", str(tmp_path / "o")])
    assert status == 2
    assert stderr.startswith("hybridlap: error: option --database") and len(
        stderr.splitlines()) == 1


@pytest.mark.skipif(not DATABASE.is_dir(), reason="racetrack-database folder absent")
def test_cli_recoverable_real_circuits_with_a_bridge(tmp_path):
    status, stdout, stderr = run(["recoverable", "--database", str(DATABASE), "--tracks",
                                  "Suzuka,Monza", "--step", "5", "--no-plots",
                                  "--out", str(tmp_path / "o"), "--json"])
    assert status == 0, stderr
    data = json.loads(stdout)
    by_name = {c["circuit"]: c for c in data["circuits"]}
    assert by_name["Suzuka"]["bridges"] == 1 and by_name["Monza"]["bridges"] == 0
    for c in by_name.values():
        assert 300.0 < c["recoverable_wheels_kj"] < 60.0 * c["braking_time_s"] + 1e-6
