"""The power units in the lap kernel (issue 12): the MGU-K's taper and Overtake, the per-lap
limits and the store window, every way of harvesting (braking, super-clipping,
part-throttle, lift-and-coast, the MGU-H), Straight Mode and the signed plan CSV.

Expected values are closed forms (constant power on a straight, the taper's formula),
an independent integration (scipy's solve_ivp for a coast-down) and the rules' limits
themselves; the property tests draw random signed plans on real circuits.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import hybridlap as hl
from helpers import DATABASE, Reference, random_signed_request, write_drag_strip
from hybridlap.kers import load_rules
from hybridlap.kers.plan import DeploymentPlan, power_plan, read_power_csv, write_plan_csv
from hybridlap.models.kers import harvest_limit
from hybridlap.solver.records import (KMODE_BRAKING, KMODE_DEPLOY, KMODE_DRIVE_HARVEST,
                                      KMODE_LIFT_COAST, MODE_BRAKING, MODE_TRACTION)
from hybridlap.units import KMH
from test_cli import run

needs_database = pytest.mark.skipif(not (DATABASE / "racelines").is_dir(),
                                    reason="racetrack database not available")


def rel(a, b):
    return abs(a - b) / abs(b)


def ideal_2026(ratio: float = 0.2):
    """f1-2026 with no drag, no rolling resistance, no rotating inertia, no Straight Mode,
    an engine without torque either way, a short first gear (left at 15 m/s, so that
    the first gear's clutch slip is over) and a second of ``ratio``: only the MGU-K (and
    an extra force) moves the car. With ratio 0.2 the MGU-K's 500 N·m bind below 136 m/s."""
    car = hl.load_car("f1-2026")
    n_aero = len(car.aero.speed_kmh)
    n_eng = len(car.engine.speed_rpm)
    return car.with_changes(
        aero={"drag_area_m2": [0.0] * n_aero, "straight_mode": None},
        tyre={"rolling_f0": 0.0, "rolling_k_s2m2": 0.0},
        inertia={"wheels_kgm2": 0.0, "driveline_kgm2": 0.0, "engine_kgm2": 0.0},
        engine={"full_load_torque_nm": [0.0] * n_eng, "braking_torque_nm": [0.0] * n_eng},
        gearbox={"ratios": [10.0, ratio], "upshift_rpm": 12000.0, "downshift_rpm": 1.0})


@pytest.fixture(scope="module")
def strip(tmp_path_factory):
    folder = tmp_path_factory.mktemp("pu_strip")
    return hl.load_track(write_drag_strip(folder, straight=2500.0, radius=40.0), step=1.0)


def push_to(m, v0, n, ds, metres=200.0):
    """An extra force that brings a car of ``m`` [kg] from rest to ``v0`` [m/s] over the
    first ``metres`` (no resistance)."""
    k = int(round(metres / ds))
    push = np.zeros(n)
    push[:k] = m * v0 ** 2 / (2.0 * k * ds)
    return push, k


# ============================================================== closed forms

def test_constant_mguk_power_on_a_straight_gives_the_kinetic_energy(strip):
    """Only the MGU-K at a constant P at the wheels: m_eq v dv/dt = P, so v(s) = (v0³ + 3 P s /
    m_eq)^(1/3) from where it starts (m_eq of Eq. (6): the MGU-K's rotor), and the work
    P t is the kinetic energy gained."""
    car = ideal_2026()
    n, ds = strip.n_segments, strip.step
    p = 100e3
    v0 = 50.0
    push, k = push_to(800.0, v0, n, ds)             # about v0 [m/s]; the start is read below
    on, off = int(round(300.0 / ds)), int(round(1100.0 / ds))
    request = np.zeros(n)
    request[on:off] = p
    lap = hl.simulate_lap(car, strip, standing_start=True, plan=power_plan(request),
                          extra_traction_force=push, initial_soc=1.0)
    m = Reference(lap.car).meq[1]      # the MGU-K's rotor inertia in second gear, Eq. (6)
    assert np.all(lap.arrays.gear[on:off] == 1)
    v = lap.arrays.speed
    f = lap.kers.kers_force
    v0 = v[on]
    assert 40.0 < v0 < 60.0 and np.all(v[k:on + 1] == v0)      # nothing else moves the car
    assert np.all(f[on:off] > 0) and np.all(f[k:on] == 0)
    s = (np.arange(on, off + 1) - on) * ds
    closed = (v0 ** 3 + 3.0 * p * s / m) ** (1.0 / 3.0)
    assert np.max(np.abs(v[on:off + 1] / closed - 1.0)) < 1e-4
    dt = lap.arrays.dt[on:off]
    work = float(np.sum(f[on:off]) * ds)
    assert work == pytest.approx(p * dt.sum(), rel=1e-6)       # constant power: W = P t
    assert 0.5 * m * (v[off] ** 2 - v[on] ** 2) == pytest.approx(work, rel=1e-9)
    assert lap.summary()["deployed_mj"] == pytest.approx(work / 1e6, abs=1e-6)


def test_coast_down_with_constant_regen_force_matches_solve_ivp(strip):
    """Lift-and-coast on a straight with drag: the MGU-K harvests at its torque limit, a
    constant force F at the wheels, so m v dv/ds = -(F + ½ ρ C_D A v²); the kernel's speed
    at the end of the zone against scipy's solve_ivp of that equation."""
    base = ideal_2026()
    cda = 0.8
    car = base.with_changes(aero={"drag_area_m2": [cda] * len(base.aero.speed_kmh)})
    n, ds = strip.n_segments, strip.step
    m_guess = 800.0
    push, k = push_to(m_guess, 70.0, n, ds, metres=300.0)
    lift = np.zeros(n, dtype=np.int8)
    a, b = int(round(400.0 / ds)), int(round(600.0 / ds))
    lift[a:b] = 1
    plan = power_plan(np.zeros(n), "lift", lift)
    lap = hl.simulate_lap(car, strip, standing_start=True, plan=plan,
                          extra_traction_force=push, initial_soc=0.0)
    km = lap.kers.kers_mode
    assert np.all(km[a:b] == KMODE_LIFT_COAST)
    f = -lap.kers.kers_force[a:b]
    assert np.ptp(f) <= 1e-9 * f[0]                      # a constant force: torque-bound
    force = float(f[0])
    # the MGU-K's torque limit at the wheels, generating: T k / η_t
    rec = lap.setup.arrays.record
    assert np.all(lap.arrays.gear[a:b] == 1)
    per_torque = rec.speed_ratio * lap.car.gearbox.ratios[1] * lap.car.gearbox.final_drive \
        / lap.car.geometry.wheel_radius_m
    eta_t = rec.transmission_efficiency * lap.car.gearbox.efficiency
    assert force == pytest.approx(500.0 * per_torque / eta_t, rel=1e-12)
    m = Reference(lap.car).meq[1]
    rho = lap.car.aero.air_density_kgm3

    def rhs(s, y):
        return [-(force + 0.5 * rho * cda * y[0] ** 2) / (m * y[0])]

    v = lap.arrays.speed
    sol = solve_ivp(rhs, (0.0, (b - a) * ds), [v[a]], rtol=1e-11, atol=1e-11,
                    dense_output=True)
    s = np.arange(b - a + 1) * ds
    want = sol.sol(s)[0]
    assert np.max(np.abs(v[a:b + 1] / want - 1.0)) < 2e-5
    assert lap.energy_by_mode()["lift_coast"] == pytest.approx(force * (b - a) * ds, rel=1e-9)


@pytest.mark.parametrize("v_kmh, taper_kw", [(290.0, 350.0), (300.0, 300.0), (340.0, 100.0),
                                             (342.0, 60.0), (345.0, 0.0)])
def test_kernel_cap_is_the_taper_exactly(v_kmh, taper_kw):
    """The speed cap the kernel reads is C5.2.8's taper at the wheels, 1800 − 5 v below 340
    km/h and 6900 − 20 v to 345 (within 350 kW), exactly at 290, 300 and 340 km/h."""
    from hybridlap.kers import load_kers, pack_kers
    from hybridlap.models.interp import interp_uniform
    car = hl.load_car("f1-2026")
    kp = pack_kers(load_kers("mguk-2026"), load_rules("fia-2026"), car)
    r = kp.record.rules
    wheel = kp.record.transmission_efficiency * car.gearbox.efficiency * 0.97
    got = interp_uniform(v_kmh * KMH, r.cap_origin, r.cap_inverse_step, r.power_cap)
    assert got == pytest.approx(taper_kw * 1e3 * wheel, rel=1e-12, abs=1e-6)


@needs_database
def test_deployment_meets_the_taper_at_290_300_340_on_monza():
    """On Monza's straights the f1-2026 deploys at full power: wherever the taper binds,
    the segment's power (F times its mean speed) is the taper at the segment's highest
    speed, never above it, and it passes 290, 300 and 340 km/h at the taper."""
    car = hl.load_car("f1-2026")
    lap = hl.simulate_lap(car, hl.load_track(DATABASE / "racelines" / "Monza.csv", step=1.0),
                          plan="everywhere", initial_soc=1.0)
    r = lap.setup.arrays.record.rules
    from hybridlap.models.interp import interp_uniform
    v = lap.arrays.speed
    f = lap.kers.kers_force
    dep = f > 0
    top = np.maximum(v[:-1], v[1:])
    cap = np.array([interp_uniform(x, r.cap_origin, r.cap_inverse_step, r.power_cap)
                    for x in top])
    p = f * 0.5 * (v[:-1] + v[1:])
    assert np.all(p[dep] <= cap[dep] * (1 + 1e-9) + 1e-6)
    kmh = top * 3.6
    eta_t = lap.setup.arrays.record.transmission_efficiency * \
        lap.setup.car_arrays.driveline_efficiency
    allowed = np.minimum(cap, r.power_limit * eta_t)     # the taper within the 350 kW
    for mark in (290.0, 300.0, 340.0):
        near = dep & (np.abs(kmh - mark) < 1.0)
        assert near.any(), (mark, v.max() * 3.6)
        # the cap is taken at the predicted exit speed, a hair above the one run: below
        # the cap by at most 20 W (the taper's 20 kW per km/h over 0.001 km/h)
        gap = allowed[near] - p[near]
        assert np.all(gap >= -1e-6) and np.max(gap) < 20.0, (mark, np.max(gap))


def test_overtake_allows_its_taper_and_extra_recovery():
    """Overtake (``--set overtake=true``): 7100 − 20 v below 355 km/h, and 0.5 MJ more."""
    from hybridlap.kers import load_kers, pack_kers
    from hybridlap.models.interp import interp_uniform
    car = hl.load_car("f1-2026")
    plain = load_rules("fia-2026")
    over = plain.model_copy(update={"overtake": True})
    for rules, v_kmh, kw in ((plain, 340.0, 100.0), (over, 340.0, 300.0), (over, 350.0, 100.0),
                             (over, 352.0, 60.0), (over, 355.0, 0.0)):
        kp = pack_kers(load_kers("mguk-2026"), rules, car)
        r = kp.record.rules
        wheel = kp.record.transmission_efficiency * car.gearbox.efficiency * 0.97
        got = interp_uniform(v_kmh * KMH, r.cap_origin, r.cap_inverse_step, r.power_cap)
        assert got == pytest.approx(kw * 1e3 * wheel, rel=1e-12)
    assert pack_kers(load_kers("mguk-2026"), over, car).record.rules.recovery_limit == \
        pytest.approx(9.0e6)


# ============================================================== properties over random plans

def _limits(lap):
    """Every rule and hardware limit checked on a finished lap."""
    st_ = lap.setup
    rec = st_.arrays.record
    r = rec.rules
    car = st_.car_arrays
    k = lap.kers
    v = lap.arrays.speed
    f = k.kers_force
    g = lap.arrays.gear
    ds = lap.track.step
    tol = 1e-9
    # the store window at every node
    assert k.store_energy.min() >= rec.energy_min - 1e-6
    assert k.store_energy.max() <= rec.energy_max * (1 + tol) + 1e-6
    # per-lap limits
    assert k.released <= r.release_limit * (1 + tol) + 1e-6
    assert k.recovered <= r.recovery_limit * (1 + tol) + 1e-6
    # power against speed and torque, per segment
    eta_t = rec.transmission_efficiency * car.driveline_efficiency
    top = np.maximum(v[:-1], v[1:])
    mean = 0.5 * (v[:-1] + v[1:])
    from hybridlap.models.interp import interp_uniform
    cap = np.array([interp_uniform(x, r.cap_origin, r.cap_inverse_step, r.power_cap)
                    for x in top])
    dep = f > 0
    p = f * mean
    assert np.all(p[dep] <= np.minimum(cap[dep], r.power_limit * eta_t) * (1 + tol) + 1e-6)
    har = f < 0
    # a harvest's power at the segment's highest speed, at the motor: F v η_t
    assert np.all(-f[har] * top[har] * eta_t <= r.power_limit * (1 + tol) + 1e-6)
    per_torque = rec.speed_ratio * car.total_ratios[g] * car.inverse_wheel_radius
    torque = np.where(dep, f / (per_torque * eta_t), -f * eta_t / per_torque)
    assert np.all(torque <= rec.max_torque * (1 + tol) + 1e-9)
    assert math.isinf(r.motor_torque_limit) or rec.max_torque <= r.motor_torque_limit
    # the MGU-H within its power limit
    if k.mguh_energy is not None and np.any(k.mguh_energy > 0):
        assert np.all(k.mguh_energy / lap.arrays.dt <= car.mguh_max_power * (1 + tol))


def _store_balance(lap):
    """The store's energy over the lap rebuilt segment by segment from the wheel forces,
    the machine's efficiency, the MGU-H's energy and the I²R loss: the kernel's store
    must close within 0.1 % of the energy that went through it."""
    from hybridlap.models.kers import store_loss
    from hybridlap.solver.kers_step import harvest_efficiency
    st_ = lap.setup
    rec = st_.arrays.record
    car = st_.car_arrays
    k = lap.kers
    a = lap.arrays
    v = a.speed
    f = k.kers_force
    e = k.store_energy
    ds = lap.track.step
    dt = a.dt
    eh = k.mguh_energy
    through = 0.0
    rebuilt = float(e[0])
    for i in range(f.size):
        ve = a.eval_speed[i]
        w = ve * car.total_ratios[a.gear[i]] * car.inverse_wheel_radius
        if f[i] > 0:
            wd = v[i] * car.total_ratios[a.gear[i]] * car.inverse_wheel_radius
            eta = harvest_efficiency(v[i], a.gear[i], wd, car, rec, e[i])
            net = eh[i] - f[i] * ds / eta
            step = net - store_loss(rec, e[i], abs(net) / dt[i]) * dt[i]
        else:
            step = 0.0
            en = e[i]
            term = 0.0
            if f[i] < 0:
                eta = harvest_efficiency(ve, a.gear[i], w, car, rec, en)
                term = -f[i] * ds * eta
                step += max(term - store_loss(rec, en, term / dt[i]) * dt[i], 0.0)
            if eh[i] > 0:        # one flow through the terminals with a driving harvest
                inflow = term + eh[i]
                step = min(en + inflow - store_loss(rec, en, inflow / dt[i]) * dt[i],
                           rec.energy_max) - e[i]
        through += abs(step)
        rebuilt = min(rebuilt + step, rec.energy_max)
    change = float(e[-1] - e[0])
    assert abs((rebuilt - float(e[0])) - change) <= 1e-3 * max(through, 1.0), \
        (rebuilt - e[0], change, through)


def _mechanical_balance(lap):
    """Per segment m_eq (v_{i+1}² − v_i²)/2 = (F_x − R) ds (m_eq of the gear from the car's
    inertias, the braking gears' mix through a downshift), and F_x split into the engine,
    the MGU-K and the brakes: in braking engine braking + friction + harvest = −F_x; in a
    lift-and-coast segment engine braking + harvest = −F_x; driving, the engine's force
    F_x − F_K within 0 (to 0.1 % of F_x) and its full-load force; over the lap the works close within 0.1 %."""
    a, k = lap.arrays, lap.kers
    ds = lap.track.step
    v = a.speed
    braking = a.mode == MODE_BRAKING
    meq = Reference(lap.car).segment_meq(v, a.gear, braking)
    lhs = 0.5 * meq * (v[1:] ** 2 - v[:-1] ** 2)
    rhs = (a.force - a.resistance) * ds
    tol = 1e-9 * (np.abs(a.force) + np.abs(a.resistance)) * ds + 1e-12 * meq * v[1:] ** 2
    assert np.all(np.abs(lhs - rhs) <= tol), int(np.argmax(np.abs(lhs - rhs) - tol))
    km = k.kers_mode
    f = k.kers_force
    lift = km == KMODE_LIFT_COAST
    brakes = k.engine_brake_force + k.friction_front + k.friction_rear
    # a braking-mode segment whose tyre force is a touch of drive (drag slows more than
    # the envelope asks) is driven: main's split test counts it so too
    braking = braking & (a.force < 0.0)
    split = np.where(braking, brakes - f, 0.0)
    assert np.allclose(split[braking], -a.force[braking], rtol=1e-9, atol=1e-6)
    assert np.allclose(k.engine_brake_force[lift] - f[lift], -a.force[lift], rtol=1e-9,
                       atol=1e-6)
    drive = ~braking & ~lift
    engine = np.where(drive, a.force - f, 0.0)
    # (an upshift split inside a segment where the MGU-K takes all the grip leaves the
    # engine's mean force a few newtons below zero: within 0.1 % of the tyre force)
    tr = drive & (a.mode == MODE_TRACTION)
    assert np.all(engine[tr] >= -1e-3 * np.abs(a.force[tr]) - 1e-6)
    extra = lap.setup.extra if lap.setup.extra is not None else np.zeros_like(engine)
    assert np.all(engine[tr] <= (a.engine_force_available[tr] + extra[tr]) * (1 + 1e-9) + 1e-6)
    work_in = (engine.sum() + np.where(f > 0, f, 0.0).sum()) * ds
    work_out = (np.where(braking, brakes, 0.0).sum() + k.engine_brake_force[lift].sum()
                + np.where(f < 0, -f, 0.0).sum() + a.resistance.sum()) * ds
    kinetic = lhs.sum()
    assert abs(work_in - work_out - kinetic) <= 1e-3 * (work_in + work_out)


def _random_plan(draw, n, ds, braking_starts):
    request = random_signed_request(draw, n)
    mode, starts = braking_starts
    lift = np.zeros(n, dtype=np.int8)
    for b in draw(st.lists(st.sampled_from(list(starts)), max_size=3, unique=True)):
        lift |= lift_before(mode, [b], draw(st.integers(0, int(150 / ds))), n)
    return power_plan(request, "random", lift)


_CASES = {}


def _case(car_name, circuit, step=2.0):
    key = (car_name, circuit)
    if key not in _CASES:
        car = hl.load_car(car_name)
        track = hl.load_track(DATABASE / "racelines" / f"{circuit}.csv", step=step)
        lap = hl.simulate_lap(car, track, plan="none")
        mode = lap.baseline.arrays.mode
        starts = np.flatnonzero((mode[1:] == MODE_BRAKING) & (mode[:-1] != MODE_BRAKING)) + 1
        fast = starts[lap.baseline.arrays.speed[starts] > 60.0]      # braking from 216 km/h on
        _CASES[key] = (car, track, starts, fast, mode)
    return _CASES[key][:3]


def lift_before(mode, starts, k, n):
    """Lift-and-coast flags: up to ``k`` segments before each braking start, over the
    traction run that leads to it only (a lift through a corner may stop the car)."""
    lift = np.zeros(n, dtype=np.int8)
    for b in starts:
        j = b
        while j > 0 and b - j < k and mode[j - 1] == MODE_TRACTION:
            j -= 1
        lift[j:b] = 1
    return lift


@needs_database
@pytest.mark.parametrize("car_name, circuit", [("f1-2026", "Suzuka"), ("f1-2019", "Monza"),
                                               ("f1-2026", "Spielberg")])
@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture,
                                 HealthCheck.too_slow])
@given(data=st.data())
def test_random_signed_plans_never_exceed_a_limit_and_balance(car_name, circuit, data):
    car, track, starts = _case(car_name, circuit)
    mode = _CASES[(car_name, circuit)][4]
    plan = _random_plan(data.draw, track.n_segments, track.step, (mode, starts))
    soc = data.draw(st.floats(0.0, 1.0))
    lap = hl.simulate_lap(car, track, plan=plan, initial_soc=soc)
    _limits(lap)
    _store_balance(lap)
    _mechanical_balance(lap)
    s = lap.summary()
    parts = sum(s[f"harvested_{m}_mj"] for m in ("braking", "superclip", "lift_coast",
                                                  "part_throttle", "mguh"))
    assert s["harvested_mj"] == pytest.approx(parts, abs=5e-6)
    assert s["clipped_m"] >= 0.0


# ============================================================== C5.12 power reduction

def test_power_reduction_rate_limits_the_fall_of_the_mguk_power(strip):
    """C5.12.6 as an option: where the plan ends a deployment at full throttle and asks
    for super-clipping, the MGU-K's power at the wheels falls at the set rate (100 kW/s),
    segment by segment (P_i = P_{i-1} - rate dt_{i-1}), then holds at the ERS-K floor
    (here -10 kW electrical, -10 kW / (η_t η_e) at the wheels); without the option it
    drops at once. The car has only a constant 150 N·m engine and the MGU-K (no drag),
    in its top gear throughout, so nothing else changes the power."""
    base = ideal_2026()
    car = base.with_changes(engine={"full_load_torque_nm": [150.0] * len(base.engine.speed_rpm)})
    n, ds = strip.n_segments, strip.step
    push, _ = push_to(800.0, 50.0, n, ds)
    on, off, end = int(round(300 / ds)), int(round(800 / ds)), int(round(2000 / ds))
    req = np.zeros(n)
    req[on:off] = 200e3
    req[off:end] = -np.inf
    plain = load_rules("fia-2026")
    over = hl.overrides.parse_settings([
        "rules.power_reduction.rate_kw_per_s=100", "rules.power_reduction.total_kw=600",
        "rules.power_reduction.ers_power_floor_kw=-10"])
    laps = [hl.simulate_lap(car, strip, standing_start=True, plan=power_plan(req),
                            extra_traction_force=push, initial_soc=1.0, rules=r)
            for r in (plain, over.apply_rules(plain))]
    powers = []
    for lap in laps:
        v = lap.arrays.speed
        powers.append(lap.kers.kers_force * 0.5 * (v[:-1] + v[1:]))
        assert np.all(lap.arrays.gear[on:end] == 1)
    p_off, p_on = powers
    dt = laps[1].arrays.dt
    assert p_off[off - 1] > 150e3 and p_off[off] < 0.0         # off: at once
    assert np.array_equal(p_off[:off], p_on[:off])
    eta = 0.96 * 0.985 * 0.98 * car.gearbox.efficiency         # mguk-2026's η_e and η_t
    hold = -10e3 / eta
    rate = 100e3
    falls = (p_on[off:end] - p_on[off - 1:end - 1]) / dt[off - 1:end - 1]
    ramp = off + np.flatnonzero(falls > -0.5 * rate)[0]         # where the fall stops
    # the fall is the rate, to 1e-4 while deploying (its force sized on the predicted
    # mean speed) and 1e-3 while harvesting; the last step lands on the floor
    fall, drive = falls[:ramp - off - 1], p_on[off:ramp - 1] >= 0.0
    assert ramp - off > 100 and drive.sum() > 100
    assert np.allclose(fall[drive], -rate, rtol=1e-4)
    assert np.allclose(fall[~drive], -rate, rtol=1e-3)
    assert np.all(falls >= -rate * (1 + 1e-4))                  # never faster
    # 2 s per 200 kW: the ramp's time is its drop over the rate
    assert dt[off - 1:ramp - 1].sum() == pytest.approx((p_on[off - 1] - p_on[ramp - 1]) / rate,
                                                       rel=1e-4)
    # (a harvest's force is sized on the mean speed without it: its power is within 1e-3)
    assert np.allclose(p_on[ramp:end], hold, rtol=1e-3)
    assert np.all(p_on[ramp:end] >= hold * (1 + 1e-9))          # never beyond the floor
    assert p_off[off:end].min() < 1.5 * hold                   # the engine allows more


# ============================================================== lift-and-coast

@needs_database
def test_zero_length_lift_and_coast_is_bit_identical():
    """A plan with a lift-and-coast array of zeros runs the same lap, bit for bit."""
    car, track, _ = _case("f1-2026", "Suzuka")
    n = track.n_segments
    req = np.full(n, np.inf)
    plain = hl.simulate_lap(car, track, plan=power_plan(req))
    zero = DeploymentPlan(req, np.full(n, -1, dtype=np.int64), np.zeros(0), "zero lift",
                          lift_coast=np.zeros(n, dtype=np.int8))
    lap = hl.simulate_lap(car, track, plan=zero)
    for name in ("speed", "force", "gear", "mode", "dt"):
        assert np.array_equal(getattr(lap.arrays, name), getattr(plain.arrays, name)), name
    assert np.array_equal(lap.kers.store_energy, plain.kers.store_energy)
    assert lap.lap_time == plain.lap_time


@needs_database
@pytest.mark.parametrize("car_name, circuit", [("f1-2026", "Suzuka"), ("f1-2019", "Monza")])
def test_longer_lift_and_coast_never_shortens_the_lap(car_name, circuit):
    """Lift-and-coast before every braking point from above 216 km/h of a lap without
    deployment: a longer
    zone never gives a shorter lap, and never a smaller lift-and-coast harvest until the
    MGU-K's per-lap recovery binds."""
    car, track, starts = _case(car_name, circuit)
    n = track.n_segments
    fast, mode = _CASES[(car_name, circuit)][3:5]
    times, harvest, recovered = [], [], []
    for metres in (0, 20, 50, 100, 150, 200):
        lift = lift_before(mode, fast, int(round(metres / track.step)), n)
        lap = hl.simulate_lap(car, track, plan=power_plan(np.zeros(n), "lift", lift),
                              initial_soc=0.0)
        times.append(lap.lap_time)
        harvest.append(lap.energy_by_mode()["lift_coast"])
        recovered.append(lap.kers.recovered)
    assert all(b >= a - 1e-9 for a, b in zip(times, times[1:])), times
    limit = lap.setup.arrays.record.rules.recovery_limit
    for j in range(1, len(times)):
        if recovered[j] < limit * (1 - 1e-6):
            assert harvest[j] >= harvest[j - 1] - 1e-6, (j, harvest)
    assert harvest[-1] > 0.0 and times[-1] > times[0]


# ============================================================== modes, MGU-H, Straight Mode

@needs_database
def test_each_mode_harvests_where_the_plan_asks():
    """Super-clipping at full throttle cuts the drive; part-throttle harvesting where the
    engine has force the tyres cannot take; lift-and-coast before braking; braking
    regeneration in braking; the clipped distance where the plan asked too much."""
    car, track, starts = _case("f1-2026", "Suzuka")
    n = track.n_segments
    req = np.full(n, -50e3)                      # a mild harvest everywhere it drives
    lift = np.zeros(n, dtype=np.int8)
    lift[starts[0] - 20:starts[0]] = 1
    lap = hl.simulate_lap(car, track, plan=power_plan(req, "harvest", lift), initial_soc=0.0)
    e = lap.energy_by_mode()
    km = lap.kers.kers_mode
    assert e["superclip"] > 0 and e["part_throttle"] > 0 and e["lift_coast"] > 0
    assert e["braking"] > 0 and e["deployed"] == 0.0 and e["mguh"] == 0.0
    assert np.all(lap.arrays.mode[km == KMODE_BRAKING] == MODE_BRAKING)
    assert np.all(lap.arrays.mode[km == KMODE_DRIVE_HARVEST] == MODE_TRACTION)
    big = hl.simulate_lap(car, track, plan=power_plan(np.full(n, -2000e3)), initial_soc=0.0)
    assert big.summary()["clipped_m"] > 0.0
    # harvesting costs lap time against the same lap without it
    none = hl.simulate_lap(car, track, plan="none", initial_soc=0.0)
    assert lap.lap_time > none.lap_time


@needs_database
def test_mguh_feeds_the_mguk_past_the_store_limit():
    """f1-2019 under fia-2014: the MGU-H gives its share of the engine's power (at most its
    limit) while the engine drives, none in braking; it feeds the MGU-K directly, so the
    MGU-K deploys more than the 4 MJ the store may give, which the kernel keeps to."""
    car, track, _ = _case("f1-2019", "Monza")
    lap = hl.simulate_lap(car, track, plan="everywhere", initial_soc=1.0)
    k, a = lap.kers, lap.arrays
    rec = lap.setup.car_arrays
    eh = k.mguh_energy
    assert np.all(eh[a.mode != MODE_TRACTION] == 0.0) and eh.sum() > 1e6
    v = a.speed
    p_engine = (a.force - np.where(k.kers_force > 0, k.kers_force, 0.0)) * 0.5 * (
        v[:-1] + v[1:]) / rec.driveline_efficiency
    want = np.minimum(rec.mguh_share * np.maximum(p_engine, 0.0), rec.mguh_max_power)
    on = eh > 0
    assert np.allclose(eh[on] / a.dt[on], want[on], rtol=1e-9)
    r = lap.setup.arrays.record.rules
    assert k.released <= r.release_limit * (1 + 1e-9)
    assert lap.energy_by_mode()["deployed"] > r.release_limit


@needs_database
def test_straight_mode_switches_in_the_zones_after_the_switching_time():
    """Straight Mode only inside the circuit's zones, never in the switching time after a
    zone's start, never braking; it makes the lap faster than Corner Mode throughout."""
    car, track, _ = _case("f1-2026", "Suzuka")
    lap = hl.simulate_lap(car, track, plan="everywhere")
    rules = lap.setup.rules
    from hybridlap.track import zone_mask
    mask = zone_mask(track, rules.straight_mode.zones(track))
    aero = lap.aero_mode.astype(bool)
    assert aero.any() and not np.any(aero & ~mask)
    assert not np.any(aero & (lap.arrays.mode == MODE_BRAKING))
    t = lap.time
    switch = car.aero.straight_mode.switch_time_s
    starts = np.flatnonzero(mask & ~np.roll(mask, 1))
    for s0 in starts:
        j = s0
        while mask[j % track.n_segments] and (t[j] - t[s0] if j >= s0 else 0) < switch - 1e-9:
            assert not aero[j % track.n_segments]
            j += 1
    off = rules.model_copy(update={"straight_mode": rules.straight_mode.model_copy(
        update={"allowed": False})})
    corner = hl.simulate_lap(car, track, rules=off, plan="everywhere")
    assert not corner.aero_mode.any()
    assert lap.lap_time < corner.lap_time - 0.2


# ============================================================== plan CSV and the CLI

def test_plan_csv_round_trip(tmp_path):
    track = hl.load_track("hybridlap-park", step=2.0)
    n = track.n_segments
    rng = np.random.default_rng(3)
    req = np.repeat(rng.choice([-300e3, -1e3, 0.0, 120e3, np.inf, -np.inf], 40), n // 40 + 1)[:n]
    lift = np.zeros(n, dtype=np.int8)
    lift[100:130] = 1
    plan = power_plan(req, "r", lift)
    path = write_plan_csv(plan, track.distance, tmp_path / "plan.csv")
    back = read_power_csv(path, track.distance)
    assert np.array_equal(back.request, plan.request)
    assert np.array_equal(back.lift_coast, plan.lift_coast)


BAD_PLANS = {
    "text power": ("distance_m,power_kw\n0,abc\n", ["power_kw", "abc"]),
    "lift not 0/1": ("distance_m,power_kw,lift_coast\n0,10,2\n", ["lift_coast", "2"]),
    "no distance": ("distance,power_kw\n0,1\n", ["distance_m", "missing"]),
    "decreasing": ("distance_m,power_kw\n5,1\n3,2\n", ["distance_m", "increase"]),
    "empty": ("distance_m,power_kw\n", ["rows"]),
}


@pytest.mark.parametrize("case", sorted(BAD_PLANS))
def test_bad_plan_csv_is_a_one_line_error(tmp_path, case):
    text, words = BAD_PLANS[case]
    path = tmp_path / "plan.csv"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    status, _, err = run(["lap", "--car", "f1-2026", "--rules", "fia-2026", "--plan", str(path),
                          "--out", str(out)])
    assert status == 2
    line = err.strip().splitlines()
    assert len(line) == 1 and str(path) in line[0]
    for w in words:
        assert w in line[0], line[0]
    assert not out.exists()


def test_cli_lap_with_a_signed_plan(tmp_path):
    track = hl.load_track("hybridlap-park", step=2.0)
    path = tmp_path / "plan.csv"
    path.write_text("distance_m,power_kw,lift_coast\n0,inf,0\n300,-120,0\n500,inf,0\n"
                    "900,0,1\n950,inf,0\n", encoding="utf-8")
    out = tmp_path / "out"
    status, _, err = run(["lap", "--car", "f1-2026", "--rules", "fia-2026", "--plan", str(path),
                          "--out", str(out), "--json"])
    assert status == 0, err
    s = json.loads((out / "summary.json").read_text())
    for key in ("deployed_mj", "harvested_mj", "harvested_braking_mj", "harvested_superclip_mj",
                "harvested_lift_coast_mj", "harvested_part_throttle_mj", "harvested_mguh_mj",
                "soc_start_mj", "soc_end_mj", "clipped_m", "fuel_used_kg", "fuel_energy_mj"):
        assert key in s, key
    assert s["harvested_superclip_mj"] + s["harvested_part_throttle_mj"] > 0
    lhv = hl.load_car("f1-2026").engine.fuel_lower_heating_value_mjkg
    assert s["fuel_energy_mj"] == pytest.approx(s["fuel_used_kg"] * lhv, rel=1e-3)
    import pandas as pd
    ch = pd.read_csv(out / "channels.csv")
    for col in ("state_of_charge", "kers_power_w", "kers_mode", "mguh_power_w",
                "fuel_energy_flow_w", "aero_mode"):
        assert col in ch.columns, col
    assert (out / "energy_strategy.png").is_file() and (out / "energy_balance.png").is_file()
    assert track.n_segments > 0


def test_cli_overtake_setting_raises_the_taper(tmp_path):
    """``--set overtake=true`` runs the lap with Overtake: above 335 km/h the plain taper
    allows 1800 − 5v = 125 kW or less, Overtake's 7100 − 20v the whole 350 kW there; the
    channels show the MGU-K's power at the wheels within each."""
    if not (DATABASE / "racelines").is_dir():
        pytest.skip("racetrack database not available")
    import pandas as pd
    top = {}
    for label, extra in (("plain", []), ("overtake", ["--set", "overtake=true"])):
        folder = tmp_path / label
        status, _, err = run(["lap", "--car", "f1-2026", "--track",
                              str(DATABASE / "racelines" / "Monza.csv"), "--step", "2",
                              "--plan", "everywhere", "--initial-soc", "1", "--no-plots",
                              "--out", str(folder), *extra])
        assert status == 0, err
        ch = pd.read_csv(folder / "channels.csv")
        fast = ch["speed_kmh"] > 335.0
        assert fast.sum() > 10
        top[label] = float(ch.loc[fast, "kers_power_w"].max())
    assert top["plain"] <= 125e3 * 0.97 * (1 + 1e-9)
    assert top["overtake"] > 1.5 * top["plain"]
