"""The power units of 2014-2025 and 2026 (issue 12, its data side): rule sets, the battery
store, the MGU-K layouts, the f1-2019 and f1-2026 cars and the Straight Mode zones.

Expected values are the regulations' formulas, written out here, and closed forms
recomputed from the files' own parameters; nothing is compared with an earlier output.
"""

from __future__ import annotations

import importlib.util
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

import hybridlap as hl
from helpers import DATABASE, RPM
from hybridlap.kers import load_kers, load_rules, pack_kers
from hybridlap.kers.pack import rules_record
from hybridlap.models.interp import interp_uniform, interp_uniform_2d
from hybridlap.models.kers import (STORE_BATTERY, STORE_SUPERCAPACITOR, store_loss,
                                   supercapacitor_loss, supercapacitor_voltage,
                                   terminal_energy_limit)
from hybridlap.track import straight_mode_zones, zone_mask
from hybridlap.units import KMH
from hybridlap.vehicle import pack_car
from test_cli import run

PRESETS = Path(hl.__file__).resolve().parent
GENERATOR = Path(__file__).resolve().parents[1] / "benchmarks" / "hybrid_fuel_maps.py"
RULES_DIR = PRESETS / "kers" / "presets" / "rules"
CARS_DIR = PRESETS / "vehicle" / "presets"
MONZA = DATABASE / "racelines" / "Monza.csv"
needs_database = pytest.mark.skipif(not MONZA.is_file(), reason="racetrack-database folder absent")


def generator():
    spec = importlib.util.spec_from_file_location("hybrid_fuel_maps", GENERATOR)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# =========================================================================== rule sets

@pytest.mark.parametrize("season, fuel, mass", [
    (2014, 100.0, 691.0), (2016, 100.0, 702.0), (2017, 105.0, 728.0), (2018, 105.0, 734.0),
    (2019, 110.0, 743.0), (2025, 110.0, 800.0)])
def test_fia_2014_values_by_season(season, fuel, mass):
    by_name = load_rules(f"fia-2014:{season}")
    by_argument = load_rules("fia-2014", season=season)
    assert by_name == by_argument and by_name.season == season
    assert by_name.label == f"fia-2014:{season}"
    assert by_name.race_fuel() == fuel and by_name.minimum_mass() == mass
    record = rules_record(by_name, 100.0)
    assert record.race_fuel == fuel and record.minimum_mass == mass


def test_fia_2014_power_unit_limits():
    r = load_rules("fia-2014")
    assert r.season == 2014                      # the file's default season
    assert (r.power_limit_kw, r.power_point) == (120.0, "motor")
    assert (r.release_limit_kj, r.release_point) == (4000.0, "store")
    assert (r.recovery_limit_kj, r.recovery_point) == (2000.0, "store")
    assert r.store_window_kj == 4000.0 and r.motor_torque_limit_nm == 200.0
    assert r.rev_limit_rpm == 15000.0 and r.mguh_allowed and r.mguh_to_mguk
    assert not r.refuelling_allowed and r.fuel_energy_flow_limit is None
    rec = rules_record(r, 100.0)
    assert rec.motor_torque_limit == 200.0 and rec.rev_limit == 15000.0 * RPM
    assert rec.mguh_allowed and rec.mguh_to_mguk and not rec.refuelling_allowed
    assert math.isinf(rec.power_limit_electrical) and rec.electrical_to_mechanical == 1.0


def test_fia_2026_power_unit_limits():
    r = load_rules("fia-2026")
    assert (r.power_limit_kw, r.power_point, r.electrical_to_mechanical) == (350.0, "electrical",
                                                                              0.97)
    assert math.isinf(r.release_limit_kj)                     # no deployment cap per lap
    assert r.recovery_limit_kj == 8500.0 and r.overtake_extra_recovery_kj == 500.0
    assert r.store_window_kj == 4000.0 and r.motor_torque_limit_nm == 500.0
    assert not r.mguh_allowed and not r.mguh_to_mguk and r.fuel_mass_flow_limit is None
    assert r.minimum_mass() == 768.0 and r.straight_mode.allowed and r.power_reduction is None
    rec = rules_record(r, 100.0)
    # the electrical limit as written, and its mechanical equivalent for today's kernel
    assert rec.power_limit_electrical == 350e3 and rec.electrical_to_mechanical == 0.97
    assert rec.power_limit == 350e3 * 0.97 and rec.power_at_motor
    assert rec.recovery_limit == 8.5e6 and rec.overtake_extra_recovery == 0.5e6
    assert math.isinf(rec.release_limit) and rec.straight_mode_allowed
    assert math.isinf(rec.power_reduction_rate) and rec.ers_power_floor == -math.inf


def test_power_reduction_limits_as_an_option():
    """C5.12 is off by default; set it and the record carries it in SI."""
    over = hl.overrides.parse_settings([
        "rules.power_reduction.rate_kw_per_s=100", "rules.power_reduction.total_kw=600",
        "rules.power_reduction.ers_power_floor_kw=-250",
        "rules.power_reduction.full_throttle_step_kw=150",
        "rules.power_reduction.full_throttle_hold_s=1.0"])
    rec = rules_record(over.apply_rules(load_rules("fia-2026")), 100.0)
    assert (rec.power_reduction_rate, rec.power_reduction_total, rec.ers_power_floor,
            rec.full_throttle_step, rec.full_throttle_hold) == (100e3, 600e3, -250e3, 150e3, 1.0)


def test_fia_2009_is_unchanged_for_the_kernel():
    """The fields today's kernels read are what they were for fia-2009."""
    rec = rules_record(load_rules("fia-2009"), 100.0)
    assert (rec.power_limit, rec.power_at_motor, rec.release_limit, rec.release_at_store) == (
        60e3, False, 400e3, False)
    assert math.isinf(rec.recovery_limit) and rec.cap_inverse_step == 1.0
    assert np.all(np.isinf(rec.power_cap)) and np.all(np.isinf(rec.deployment_taper))
    assert np.all(np.isinf(rec.fuel_mass_flow_limit)) and rec.refuelling_allowed
    assert rec.minimum_mass == 605.0 and rec.rev_limit == 18000.0 * RPM


@pytest.mark.parametrize("rpm", [4000.0, 5000.0, 7123.4, 9999.9, 10500.0, 10501.0, 12000.0,
                                 15000.0])
def test_fuel_flow_limits_are_the_regulations_formulas(rpm):
    """TR 2014-2025: 100 kg/h, 0.009 N + 5.5 kg/h below 10,500 rpm; C5.2.3-4: 3000 MJ/h,
    0.27 N + 165 MJ/h below 10,500 rpm; in the rules and in the kernels' table."""
    mass = 100.0 if rpm >= 10500.0 else 0.009 * rpm + 5.5
    energy = 3000.0 if rpm >= 10500.0 else 0.27 * rpm + 165.0
    r14, r26 = load_rules("fia-2014"), load_rules("fia-2026")
    assert float(r14.fuel_mass_flow_limit.at_rpm(rpm)) == pytest.approx(mass, rel=1e-13)
    assert float(r26.fuel_energy_flow_limit.at_rpm(rpm)) == pytest.approx(energy, rel=1e-13)
    for r, key, want in ((r14, "fuel_mass_flow_limit", mass / 3600.0),
                         (r26, "fuel_energy_flow_limit", energy * 1e6 / 3600.0)):
        rec = rules_record(r, 100.0)
        got = interp_uniform(rpm * RPM, rec.fuel_limit_origin, rec.fuel_limit_inverse_step,
                             getattr(rec, key))
        assert got == pytest.approx(want, rel=1e-12), (key, rpm)
    assert np.all(np.isinf(rules_record(r14, 100.0).fuel_energy_flow_limit))
    assert np.all(np.isinf(rules_record(r26, 100.0).fuel_mass_flow_limit))


def taper(v_kmh: float) -> float:
    """C5.2.8 [kW]: 1800 − 5 v below 340 km/h, 6900 − 20 v to 345 km/h, 0 from 345."""
    if v_kmh < 340.0:
        return 1800.0 - 5.0 * v_kmh
    if v_kmh < 345.0:
        return 6900.0 - 20.0 * v_kmh
    return 0.0


def overtake(v_kmh: float) -> float:
    """C5.2.8, Overtake [kW]: 7100 − 20 v below 355 km/h, 0 from 355."""
    return 7100.0 - 20.0 * v_kmh if v_kmh < 355.0 else 0.0


@pytest.mark.parametrize("v_kmh", [0.0, 150.0, 290.0, 300.0, 312.7, 340.0, 342.0, 343.5, 345.0,
                                   350.0, 354.0, 355.0, 370.0])
def test_deployment_taper_and_overtake_meet_the_rule(v_kmh):
    """The taper at 290, 300 and 340 km/h is 1800 − 5 v exactly, and so is every segment, in
    the rules' table and in the kernels' record (the grid holds every breakpoint)."""
    r = load_rules("fia-2026")
    rec = rules_record(r, 120.0)
    v = v_kmh * KMH
    got_taper = interp_uniform(v, rec.taper_origin, rec.taper_inverse_step, rec.deployment_taper)
    got_overtake = interp_uniform(v, rec.taper_origin, rec.taper_inverse_step,
                                  rec.overtake_taper)
    assert got_taper == pytest.approx(taper(v_kmh) * 1e3, rel=1e-12, abs=1e-6)
    assert got_overtake == pytest.approx(overtake(v_kmh) * 1e3, rel=1e-12, abs=1e-6)
    table = float(np.interp(v_kmh, r.deployment_taper.speed_kmh, r.deployment_taper.power_kw))
    assert table == pytest.approx(taper(v_kmh), rel=1e-13, abs=1e-9)
    if v_kmh in (290.0, 300.0, 340.0):
        assert got_taper == pytest.approx((1800.0 - 5.0 * v_kmh) * 1e3, rel=1e-12)


def test_taper_joins_the_wheel_cap_of_the_layout():
    """For today's kernel the taper becomes a cap at the wheels: electrical power × 0.97 ×
    the layout's transmission (its gear and, on the engine side, the gearbox)."""
    car, layout = hl.load_car("f1-2026"), load_kers("mguk-2026")
    rec = pack_kers(layout, load_rules("fia-2026"), car).record.rules
    eta = layout.motor.transmission_efficiency * car.gearbox.efficiency * 0.97
    for v_kmh in (200.0, 290.0, 300.0, 341.0, 346.0):
        cap = interp_uniform(v_kmh * KMH, rec.cap_origin, rec.cap_inverse_step, rec.power_cap)
        assert cap == pytest.approx(taper(v_kmh) * 1e3 * eta, rel=1e-12, abs=1e-6)


def test_mguk_torque_limit_bounds_the_machine():
    car = hl.load_car("f1-2019")
    big = load_kers("mguk-2019").model_copy(update={"motor": load_kers("mguk-2019").motor
                                                    .model_copy(update={"max_torque_nm": 350.0})})
    assert pack_kers(big, load_rules("fia-2014:2019"), car).record.max_torque == 200.0
    assert pack_kers(big, load_rules("fia-2009"), car).record.max_torque == 350.0


RULES_2014 = (RULES_DIR / "fia-2014.toml").read_text(encoding="utf-8")
RULES_2026 = (RULES_DIR / "fia-2026.toml").read_text(encoding="utf-8")
BAD_RULES = {
    # case: (text, words the one-line message must contain)
    "season before the set": (RULES_2014.replace("season = 2014", "season = 2011"),
                              ["season", "2011", "2014-2025"]),
    "negative race fuel": (RULES_2014.replace("2014 = 100.0,", "2014 = -100.0,"),
                           ["race_fuel_kg.2014", "-100", "outside the range 1 to 300 kg"]),
    "season key not a year": (RULES_2014.replace("2017 = 105.0", "later = 105.0"),
                              ["race_fuel_kg.later", "season"]),
    "seasonal value without a season": (RULES_2014.replace("season = 2014 ", "# season "),
                                        ["season", "missing"]),
    "negative fuel flow": (RULES_2014.replace("max_kgh = 100.0", "max_kgh = -100.0"),
                           ["fuel_mass_flow_limit.max_kgh", "-100"]),
    "zero offset": (RULES_2014.replace("offset_kgh = 5.5", "offset_kgh = 0.0"),
                    ["fuel_mass_flow_limit.offset_kgh", "0.0"]),
    "electrical without factor": (RULES_2026.replace("electrical_to_mechanical = 0.97",
                                                     "# none"),
                                  ["electrical_to_mechanical", "power_point"]),
    "factor above one": (RULES_2026.replace("electrical_to_mechanical = 0.97",
                                            "electrical_to_mechanical = 1.03"),
                         ["electrical_to_mechanical", "1.03"]),
    "mguh to mguk without mguh": (RULES_2014.replace("mguh_allowed = true", "mguh_allowed = false"),
                                  ["mguh_to_mguk", "mguh_allowed"]),
    "both fuel limits": (RULES_2026 + "\n[fuel_mass_flow_limit]\nmax_kgh = 100.0\n"
                         "below_rpm = 10500.0\nslope_kgh_per_rpm = 0.009\noffset_kgh = 5.5\n",
                         ["fuel_energy_flow_limit", "not both"]),
    "taper not increasing": (RULES_2026.replace("speed_kmh = [0.0, 340.0, 345.0, 400.0]",
                                                "speed_kmh = [0.0, 345.0, 340.0, 400.0]"),
                             ["deployment_taper", "increasing"]),
    "negative torque limit": (RULES_2026.replace("motor_torque_limit_nm = 500.0",
                                                 "motor_torque_limit_nm = -500.0"),
                              ["motor_torque_limit_nm", "-500"]),
    "unknown key": (RULES_2026.replace("[straight_mode]", "[straight_mode]\nwidth_m = 3.0"),
                    ["straight_mode.width_m", "unknown key"]),
}


@pytest.mark.parametrize("case", sorted(BAD_RULES))
def test_bad_rules_give_one_line_errors(tmp_path, case):
    text, words = BAD_RULES[case]
    assert text not in (RULES_2014, RULES_2026)
    path = tmp_path / "bad_rules.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(hl.VehicleError) as caught:
        load_rules(path)
    message = str(caught.value)
    assert "\n" not in message and message.startswith(f"{path}: "), message
    for word in words:
        assert word in message, f"{word!r} not in {message!r}"


def test_a_season_outside_the_set_is_a_one_line_error_in_the_cli(tmp_path):
    status, out, err = run(["lap", "--car", "f1-2019", "--rules", "fia-2014:2031", "--step", "5",
                            "--no-plots", "--out", str(tmp_path / "o")])
    assert status == 2 and out == ""
    assert err.strip().count("\n") == 0 and "season: 2031" in err and "2014-2025" in err


# =========================================================================== the battery

def battery_record(name: str = "mguk-2019", rules: str = "fia-2014:2019"):
    layout = load_kers(name)
    return layout, pack_kers(layout, load_rules(rules), hl.load_car("f1-2019")).record


@pytest.mark.parametrize("soc", [0.0, 0.25, 0.5, 1.0])
@pytest.mark.parametrize("power", [1e3, 50e3, 120e3, -120e3])
def test_battery_loss_is_i2r_at_the_open_circuit_voltage(soc, power):
    """store_loss = (P / V)² R with V linear in the energy of the window (closed form)."""
    layout, rec = battery_record()
    st = layout.store
    assert rec.store == STORE_BATTERY and rec.energy_min == 0.0
    assert rec.energy_max == st.usable_energy_kj * 1e3
    energy = soc * st.usable_energy_kj * 1e3
    volt = st.open_circuit_voltage_empty_v + soc * (st.open_circuit_voltage_full_v
                                                    - st.open_circuit_voltage_empty_v)
    want = (power / volt) ** 2 * st.internal_resistance_ohm
    assert store_loss(rec, energy, power) == pytest.approx(want, rel=1e-12)


def test_constant_voltage_battery(tmp_path):
    text = (PRESETS / "kers" / "presets" / "layouts" / "mguk-2019.toml").read_text()
    text = text.replace("open_circuit_voltage_empty_v = 700.0", "open_circuit_voltage_empty_v = 800.0")
    path = tmp_path / "flat.toml"
    path.write_text(text, encoding="utf-8")
    rec = pack_kers(load_kers(path), load_rules("fia-2014"), hl.load_car("f1-2019")).record
    assert rec.voltage_per_energy == 0.0
    for energy in (0.0, 1e6, 4e6):
        assert store_loss(rec, energy, 80e3) == pytest.approx((80e3 / 800.0) ** 2 * 0.1, rel=1e-12)


def test_battery_draw_limit_is_the_root_of_its_i2r_loss():
    """A draw that would empty the window: E + c E² = E_avail, c = R / (V² dt)."""
    _, rec = battery_record()
    energy, dt = 10e3, 0.01
    volt = rec.voltage_empty + rec.voltage_per_energy * energy
    c = rec.resistance / (volt * volt * dt)
    got, limited = terminal_energy_limit(rec, energy, 2.0 * energy, dt)
    assert limited and got == pytest.approx((math.sqrt(1.0 + 4.0 * c * energy) - 1.0) / (2 * c),
                                            rel=1e-12)
    assert got + c * got * got == pytest.approx(energy, rel=1e-12)


def test_supercapacitor_loss_is_the_same_function_as_before():
    """The supercapacitor branch of store_loss is the I²R of its own voltage, bit for bit."""
    layout = load_kers("E2")
    rec = pack_kers(layout, load_rules("fia-2009"), hl.load_car("f1-2009")).record
    assert rec.store == STORE_SUPERCAPACITOR
    for energy in (1e5, 3e5, rec.energy_max):
        for power in (1e3, 6e4):
            assert store_loss(rec, energy, power) == supercapacitor_loss(
                power, supercapacitor_voltage(energy, rec.capacitance), rec.resistance)


def test_battery_store_balance_closes_over_a_lap():
    """Rebuild the battery node by node from the KERS force, η, the MGU-H's energy and
    the I²R loss at its open-circuit voltage: it must give the lap's store energies.

    The store sees the net flow through its terminals: the MGU-H's energy less the
    MGU-K's draw (the MGU-H feeds the MGU-K first under fia-2014), its loss at that
    net power; a braking harvest gains η of the wheel work less its loss."""
    car = hl.load_car("f1-2019")
    lap = hl.simulate_lap(car, hl.load_track("hybridlap-park", step=2.0), plan="everywhere")
    layout = lap.setup.layout
    assert layout.name == "mguk-2019" and lap.setup.rules.label == "fia-2014:2019"
    st = layout.store
    eta = (layout.motor.transmission_efficiency * lap.car.gearbox.efficiency
           * layout.motor.efficiency * layout.controller.efficiency)
    v = lap.arrays.speed
    f = lap.kers.kers_force
    eh = lap.kers.mguh_energy
    ds = lap.track.step
    dt = 2.0 * ds / (v[:-1] + v[1:])
    e = lap.kers.store_energy
    top = st.usable_energy_kj * 1e3
    k = (st.open_circuit_voltage_full_v - st.open_circuit_voltage_empty_v) / top
    assert np.any(f > 0) and np.any(f < 0) and np.any(eh > 0)
    assert np.all(eh[f < 0] == 0.0)                  # no MGU-H while braking
    for i in range(f.size):
        volt = st.open_circuit_voltage_empty_v + k * e[i]
        if f[i] < 0:
            terminal = -f[i] * ds * eta
            loss = (terminal / dt[i] / volt) ** 2 * st.internal_resistance_ohm * dt[i]
            want = e[i] + max(terminal - loss, 0.0)
        else:
            net = eh[i] - f[i] * ds / eta
            loss = (net / dt[i] / volt) ** 2 * st.internal_resistance_ohm * dt[i]
            want = min(e[i] + net - loss, top)
        assert e[i + 1] == pytest.approx(want, rel=1e-9, abs=1e-6), i
    assert e.min() >= -1e-6 and e.max() <= top * (1 + 1e-12)


BAD_BATTERY = {
    "voltages crossed": ("open_circuit_voltage_empty_v = 700.0",
                         "open_circuit_voltage_empty_v = 900.0",
                         ["store.open_circuit_voltage_empty_v", "900", "open_circuit_voltage_full_v"]),
    "negative resistance": ("internal_resistance_ohm = 0.10", "internal_resistance_ohm = -0.1",
                            ["store.internal_resistance_ohm", "-0.1"]),
    "no window": ("usable_energy_kj = 4000.0", "usable_energy_kj = 0.0",
                  ["store.usable_energy_kj", "0.0"]),
    "unknown kind": ('kind = "battery"', 'kind = "fuel-cell"', ["store.kind", "fuel-cell"]),
}


@pytest.mark.parametrize("case", sorted(BAD_BATTERY))
def test_bad_battery_gives_one_line_errors(tmp_path, case):
    old, new, words = BAD_BATTERY[case]
    text = (PRESETS / "kers" / "presets" / "layouts" / "mguk-2019.toml").read_text()
    assert old in text
    path = tmp_path / "bad_layout.toml"
    path.write_text(text.replace(old, new), encoding="utf-8")
    with pytest.raises(hl.VehicleError) as caught:
        load_kers(path)
    message = str(caught.value)
    assert "\n" not in message and message.startswith(f"{path}: "), message
    for word in words:
        assert word in message, f"{word!r} not in {message!r}"


# =========================================================================== MGU-K layouts

@pytest.mark.parametrize("name, rules, power, torque", [
    ("mguk-2019", "fia-2014:2019", 120e3, 200.0), ("mguk-2026", "fia-2026", 350e3, 500.0)])
def test_mguk_layouts(name, rules, power, torque):
    layout = load_kers(name)
    assert layout.position == "engine" and layout.store.kind == "battery"
    car = hl.load_car("f1-2019" if name == "mguk-2019" else "f1-2026")
    rec = pack_kers(layout, load_rules(rules), car).record
    assert rec.max_power == power and rec.max_torque == torque
    # the MGU-K stays under its speed limit up to the engine's rev limit
    assert car.engine.rev_limit_rpm * layout.motor.speed_ratio <= layout.motor.max_speed_rpm
    # the window: the layout's own and the rules' 4 MJ
    assert rec.energy_max - rec.energy_min == 4e6


# =========================================================================== cars

@pytest.mark.parametrize("name, layout, rules, minimum", [
    ("f1-2019", "mguk-2019", "fia-2014:2019", 743.0), ("f1-2026", "mguk-2026", "fia-2026", 768.0)])
def test_cars_carry_their_power_units(name, layout, rules, minimum):
    car = hl.load_car(name)
    assert (car.default_kers, car.default_rules) == (layout, rules)
    assert len(car.gearbox.ratios) == 8 and car.brakes.brake_by_wire
    r = load_rules(rules)
    assert car.engine.rev_limit_rpm <= r.rev_limit_rpm
    # with its ERS fitted (replacing ballast) the car is at the season's minimum mass
    from hybridlap.kers import car_with_kers
    fitted = car_with_kers(car, load_kers(layout))
    assert fitted.mass.car_with_driver_kg == r.minimum_mass() == minimum


def test_the_car_default_wins_and_none_runs_without():
    car = hl.load_car("f1-2019")
    t = hl.load_track("hybridlap-park", step=5.0)
    own = hl.simulate_lap(car, t)
    assert own.has_kers and own.setup.layout.name == "mguk-2019"
    assert own.setup.rules.label == "fia-2014:2019"
    for none in ("none", False):
        bare = hl.simulate_lap(car, t, kers=none)
        assert not bare.has_kers
    e2 = hl.simulate_lap(car, t, kers="E2")
    assert e2.setup.layout.name == "E2" and e2.setup.rules.label == "fia-2014:2019"
    assert not hl.simulate_lap(hl.load_car("f1-2009"), t).has_kers      # f1-2009 as before


def test_cli_uses_the_car_default_unless_told(tmp_path):
    base = ["lap", "--step", "5", "--no-plots", "--json"]
    status, out, _ = run(base + ["--car", "f1-2019", "--out", str(tmp_path / "a")])
    assert status == 0
    summary = json.loads(out)
    assert summary["kers"] == "mguk-2019" and summary["rules"] == "fia-2014"
    assert summary["rules_season"] == 2019
    status, out, _ = run(base + ["--car", "f1-2019", "--kers", "none", "--out", str(tmp_path / "b")])
    assert status == 0 and "kers" not in json.loads(out)
    status, out, _ = run(base + ["--out", str(tmp_path / "c")])            # f1-2009: E2
    assert status == 0 and json.loads(out)["kers"] == "E2"
    assert json.loads(out)["rules"] == "fia-2009"


@pytest.mark.parametrize("name", ["f1-2019", "f1-2026"])
def test_full_load_fuel_flow_never_exceeds_the_rules(name):
    """At every rpm of the engine's range (1 rpm apart), the kernel's full-load torque and
    its fuel table give a flow within the rules' limit (mass, or energy over the LHV)."""
    car = hl.load_car(name)
    rec = pack_car(car)
    rules = load_rules(car.default_rules)
    heating = car.engine.fuel_lower_heating_value_mjkg * 1e6
    rpm = np.arange(car.engine.launch_rpm, car.engine.rev_limit_rpm + 0.5, 1.0)
    omega = rpm * RPM
    torque = np.array([interp_uniform(w, rec.engine_origin, rec.engine_inverse_step,
                                      rec.full_load_torque) for w in omega])
    flow = np.array([interp_uniform_2d(w, t, rec.fuel_speed_origin, rec.fuel_speed_inverse_step,
                                       rec.fuel_torque_origin, rec.fuel_torque_inverse_step,
                                       rec.fuel_flow) for w, t in zip(omega, torque)])
    if rules.fuel_mass_flow_limit is not None:
        limit = rules.fuel_mass_flow_limit.si(rpm)
    else:
        limit = rules.fuel_energy_flow_limit.si(rpm) / heating
    assert np.all(flow <= limit), (rpm[np.argmax(flow - limit)], (flow - limit).max())
    # and it is at the limit within 0.2 %: the engine uses the fuel the rules allow
    assert np.all(flow >= limit * 0.998)


def test_energy_flow_limit_gives_the_power_the_efficiency_implies():
    """2026: P_ICE = η_b · 3000 MJ/h at 10,500 rpm, η_b the cited 0.48 (400 kW); above the
    knee P = η_ig · EF − T_f ω at every speed (closed form, the generator's model)."""
    gen = generator()
    rules = load_rules("fia-2026")
    eta_b = gen.value("f1-2026", "brake_efficiency")
    ef = 3000e6 / 3600.0
    w = 10500.0 * RPM
    exact = float(gen.exact_full_load("f1-2026", rules, [10500.0])[0])
    assert exact * w == pytest.approx(eta_b * ef, rel=1e-12)
    assert eta_b * ef == pytest.approx(400e3, rel=1e-12)
    f0 = gen.value("f1-2026", "friction_torque_nm")
    k = gen.value("f1-2026", "friction_torque_per_krpm_nm") / 1000.0
    eta_i = gen.indicated_efficiency("f1-2026", rules)
    assert eta_i == pytest.approx(eta_b + (f0 + k * 10500.0) * w / ef, rel=1e-12)
    for n in (4000.0, 8000.0, 11000.0, 14000.0):
        energy = (3000.0 if n >= 10500.0 else 0.27 * n + 165.0) * 1e6 / 3600.0
        want = eta_i * energy - (f0 + k * n) * n * RPM
        got = float(gen.exact_full_load("f1-2026", rules, [n])[0]) * n * RPM
        assert got == pytest.approx(want, rel=1e-12)
    # the car's file: its torque at 10,500 rpm gives that power within its rounding, never above
    car = hl.load_car("f1-2026")
    power = float(np.interp(10500.0, car.engine.speed_rpm, car.engine.full_load_torque_nm)) * w
    assert 0.998 * eta_b * ef <= power <= eta_b * ef


@pytest.mark.parametrize("name", ["f1-2019", "f1-2026"])
def test_presets_engine_is_the_generators_output(name):
    gen = generator()
    text = gen.section(name, gen.build(name))
    preset = (CARS_DIR / f"{name}.toml").read_text(encoding="utf-8")
    assert text in preset


BAD_CARS = {
    "straight mode table": ("f1-2026", "drag_area_m2 = [0.66, 0.66, 0.66, 0.67, 0.67]",
                            "drag_area_m2 = [0.66, 0.66]",
                            ["aero.straight_mode.drag_area_m2", "speed_kmh"]),
    "switching time": ("f1-2026", "switch_time_s = 0.4", "switch_time_s = -0.4",
                       ["aero.straight_mode.switch_time_s", "-0.4"]),
    "mguh share": ("f1-2019", "harvest_share = 0.08", "harvest_share = 1.5",
                   ["mguh.harvest_share", "1.5"]),
    "heating value": ("f1-2019", "fuel_lower_heating_value_mjkg = 43.0",
                      "fuel_lower_heating_value_mjkg = -43.0",
                      ["engine.fuel_lower_heating_value_mjkg", "-43"]),
    "unknown mguh key": ("f1-2019", "\n[mguh]\n", "\n[mguh]\nboost_bar = 4.0\n",
                         ["mguh.boost_bar", "unknown key"]),
}


@pytest.mark.parametrize("case", sorted(BAD_CARS))
def test_bad_car_values_give_one_line_errors(tmp_path, case):
    name, old, new, words = BAD_CARS[case]
    text = (CARS_DIR / f"{name}.toml").read_text(encoding="utf-8")
    assert old in text
    path = tmp_path / "bad_car.toml"
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    with pytest.raises(hl.VehicleError) as caught:
        hl.load_car(path)
    message = str(caught.value)
    assert "\n" not in message and message.startswith(f"{path}: "), message
    for word in words:
        assert word in message, f"{word!r} not in {message!r}"


def test_straight_mode_aero_is_packed_on_the_corner_grid():
    car = hl.load_car("f1-2026")
    rec = pack_car(car)
    sm = car.aero.straight_mode
    assert rec.straight_mode and rec.aero_switch_time == sm.switch_time_s
    assert rec.straight_aero_front == sm.front_balance and rec.aero_front == car.aero.front_balance
    for kmh in (0.0, 55.5, 100.0, 250.0, 360.0, 400.0):
        v = kmh * KMH
        for table, points, values in ((rec.lift_area, car.aero.speed_kmh, car.aero.lift_area_m2),
                                      (rec.drag_area, car.aero.speed_kmh, car.aero.drag_area_m2),
                                      (rec.straight_lift_area, sm.speed_kmh, sm.lift_area_m2),
                                      (rec.straight_drag_area, sm.speed_kmh, sm.drag_area_m2)):
            got = interp_uniform(v, rec.aero_origin, rec.aero_inverse_step, table)
            assert got == pytest.approx(float(np.interp(kmh, points, values)), rel=1e-12)
    plain = pack_car(hl.load_car("f1-2009"))
    assert not plain.straight_mode and plain.straight_lift_area is plain.lift_area


def test_mguh_is_packed():
    rec = pack_car(hl.load_car("f1-2019"))
    assert rec.mguh_share == 0.08 and rec.mguh_max_power == 90e3
    assert rec.fuel_heating_value == 43e6
    assert pack_car(hl.load_car("f1-2009")).mguh_share == 0.0
    assert math.isnan(pack_car(hl.load_car("f1-2009")).fuel_heating_value)


# =========================================================================== Straight Mode zones

def write_track(folder: Path, pieces: list[tuple]) -> Path:
    """A TOML track of ``("s", length)`` straights and ``("a", radius, angle[, direction])``
    arcs (left unless told)."""
    text = ['name = "zones"']
    for p in pieces:
        if p[0] == "s":
            text.append(f'[[segment]]\ntype = "straight"\nlength_m = {p[1]!r}')
        else:
            direction = p[3] if len(p) > 3 else "left"
            text.append(f'[[segment]]\ntype = "arc"\nradius_m = {p[1]!r}\nangle_deg = {p[2]!r}\n'
                        f'direction = "{direction}"')
    path = folder / "zones.toml"
    path.write_text("\n".join(text) + "\n", encoding="utf-8")
    return path


def test_zones_of_straights_and_arcs_are_exact(tmp_path):
    """A stadium whose straights hold an S-bend of two 1000 m radius arcs (left 10°, right
    10°): 200 m, the S-bend, 300 m, a 50 m hairpin, and back the same way. Radius 1000 m is
    straight by the 400 m rule, so each straight with its S-bend is one zone; by a 1500 m rule
    the S-bends are curved, and only the 300 m pieces are long enough (the 200 m ones are not)."""
    sbend = [("a", 1000.0, 10.0, "left"), ("a", 1000.0, 10.0, "right")]
    pieces = ([("s", 200.0)] + sbend + [("s", 300.0), ("a", 50.0, 180.0), ("s", 300.0)] + sbend
              + [("s", 200.0), ("a", 50.0, 180.0)])
    track = hl.load_track(write_track(tmp_path, pieces), step=0.5)
    side = 200.0 + 2000.0 * math.radians(10.0) + 300.0
    hairpin = 50.0 * math.pi
    zones = straight_mode_zones(track, 1.0 / 400.0, 250.0)
    assert len(zones) == 2
    assert zones["start_m"].tolist() == pytest.approx([0.0, side + hairpin], abs=0.5)
    assert zones["length_m"].tolist() == pytest.approx([side, side], abs=0.5)
    tight = straight_mode_zones(track, 1.0 / 1500.0, 250.0)
    assert tight["length_m"].tolist() == pytest.approx([300.0, 300.0], abs=0.5)
    assert tight["start_m"].tolist() == pytest.approx([side - 300.0, side + hairpin], abs=0.5)
    mask = zone_mask(track, zones)
    assert mask.sum() * track.step == pytest.approx(zones["length_m"].sum(), abs=1e-9)
    # a rule that takes the hairpins too: the whole lap is one zone
    whole = straight_mode_zones(track, 1.0 / 40.0, 250.0)
    assert len(whole) == 1 and whole["length_m"].iloc[0] == pytest.approx(track.length)


def test_a_zone_across_the_start_line_is_one_zone(tmp_path):
    pieces = [("s", 300.0), ("a", 50.0, 180.0), ("s", 700.0), ("a", 50.0, 180.0), ("s", 400.0)]
    track = hl.load_track(write_track(tmp_path, pieces), step=1.0)
    zones = straight_mode_zones(track, 1.0 / 400.0, 250.0)
    lengths = sorted(zones["length_m"].round(3))
    assert lengths == pytest.approx([700.0, 700.0], abs=1.0)      # 400 + 300 across the line
    across = zones[zones["end_m"] < zones["start_m"]]
    assert len(across) == 1
    assert across["start_m"].iloc[0] == pytest.approx(track.length - 400.0, abs=1.0)
    assert across["end_m"].iloc[0] == pytest.approx(300.0, abs=1.0)


@needs_database
def test_zones_of_a_database_circuit_obey_the_rule():
    track = hl.load_track(MONZA, step=1.0)
    rule = load_rules("fia-2026").straight_mode
    zones = rule.zones(track)
    kappa = np.abs(np.asarray(track.curvature))
    mask = zone_mask(track, zones)
    assert len(zones) >= 3 and (zones["length_m"] >= rule.zone_min_length_m).all()
    assert np.all(kappa[mask] <= rule.zone_max_curvature_1pm)
    # maximal: the segment before each zone and the one after it are curved
    n = track.n_segments
    for i0, i1 in zip(zones["start_index"], zones["end_index"]):
        assert kappa[(i0 - 1) % n] > rule.zone_max_curvature_1pm
        assert kappa[i1 % n] > rule.zone_max_curvature_1pm
    # the longest is the main straight, across the line
    longest = zones.loc[zones["length_m"].idxmax()]
    assert longest["end_m"] < longest["start_m"] and longest["length_m"] > 1000.0


@pytest.mark.parametrize("bad", [0.0, -1.0, math.inf, math.nan])
def test_zone_rule_needs_positive_numbers(bad):
    track = hl.load_track("oval", step=5.0)
    with pytest.raises(hl.TrackError) as caught:
        straight_mode_zones(track, bad, 250.0)
    assert "max_curvature" in str(caught.value) and "\n" not in str(caught.value)


# =========================================================================== listings

def test_listings_show_the_new_sets():
    status, out, _ = run(["rules", "--json"])
    assert status == 0
    rules = {r["name"]: r for r in json.loads(out)["rules"]}
    assert {"fia-2009", "fia-2014", "fia-2026"} <= rules.keys()
    assert rules["fia-2026"]["power_point"] == "electrical"
    assert rules["fia-2026"]["release_limit_kj"] is None
    assert rules["fia-2014"]["seasons"] == [2014, 2025]
    assert rules["fia-2014"]["fuel_flow_limit"] == "100 kg/h (0.009 N + 5.5 below 10,500 rpm)"
    status, out, _ = run(["cars", "--json"])
    cars = {c["name"]: c for c in json.loads(out)["cars"]}
    assert cars["f1-2019"]["default_kers"] == "mguk-2019"
    assert cars["f1-2026"]["default_rules"] == "fia-2026" and cars["f1-2009"]["default_kers"] is None
    status, out, _ = run(["kers", "--json"])
    layouts = {k["name"]: k for k in json.loads(out)["kers"]}
    assert layouts["mguk-2026"]["type"] == "electric, battery"
    assert layouts["mguk-2019"]["usable_energy_kj"] == 4000.0
    for command in ("rules", "cars", "kers"):
        status, out, _ = run([command])
        assert status == 0 and "2026" in out
