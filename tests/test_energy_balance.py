"""The energy balance of a power-unit lap (issue 12): fuel, ICE, MGU-K, MGU-H, store,
losses, kinetic and potential energy close within 0.1 % per lap, on real circuits under
random signed plans.

The kernel's channels give the quantities (node speeds, gear, tyre force, engine torque,
MGU-K force, MGU-H energy, store energy, brake forces); the physics terms are computed
here, independently, from the car's and the layout's file parameters: drag ½ ρ C_D A v²
and rolling resistance (f0 + K v²) N at the segment's evaluation speed (Straight Mode's
aero where the lap used it), gravity m g Δh from the track's elevation, the equivalent
mass of Eq. (6) from the inertias, the driveline, gear and machine efficiencies, the
battery's open-circuit voltage and I²R. Three balances, each within 0.1 % of its largest
term:

(a) the power unit at the tyres: Σ F_x ds = η_d W_ICE + W_K (signed) + W_extra − W_friction
    − W_engine braking, with W_ICE = ∫ T ω dt (ω at the segment's mean speed: a constant
    torque over a segment whose speed changes does T (ratio / r) ds of work);
(a') the store: ΔE = Σ (harvest terminal energy + MGU-H to the store) − Σ (deployment
    terminal energy not fed by the MGU-H) − I²R, the terminal energies W_K / (η_t η_e)
    out and W_K η_t η_e in, the MGU-H's energy its share of the ICE's power; and the fuel
    energy covers the ICE work plus the MGU-H's;
(b) the vehicle: Σ F_x ds = Σ ½ m_eq (v²_{i+1} − v²_i) + W_drag + W_rolling + m g Δh.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hybridlap as hl
from helpers import DATABASE, G, Reference, random_signed_request
from hybridlap.kers import load_kers
from hybridlap.kers.plan import power_plan
from hybridlap.solver.records import (KMODE_BRAKING, KMODE_DRIVE_HARVEST, KMODE_LIFT_COAST,
                                      MODE_BRAKING, MODE_COAST, MODE_TRACTION)

needs_database = pytest.mark.skipif(not (DATABASE / "racelines").is_dir(),
                                    reason="racetrack database not available")

TOLERANCE = 1e-3
"""The issue's 0.1 % of the balance's largest term."""


def _table(v, speed_kmh, values):
    return np.interp(v, np.asarray(speed_kmh, dtype=float) / 3.6, np.asarray(values, float))


def vehicle_terms(lap) -> dict:
    """Per-segment works [J] of the vehicle side, the physics computed here from the car
    file: tyre work F_x ds (the kernel's force), kinetic ½ m_eq Δv², drag, rolling
    resistance, potential m g Δh."""
    a, car, track = lap.arrays, lap.car, lap.track
    ref = Reference(car)
    ds = track.step
    v, ve = a.speed, a.eval_speed
    m = ref.m
    aero = car.aero
    cda = _table(ve, aero.speed_kmh, aero.drag_area_m2)
    cla = _table(ve, aero.speed_kmh, aero.lift_area_m2)
    straight = lap.aero_mode == 1
    if aero.straight_mode is not None and straight.any():
        sm = aero.straight_mode
        cda = np.where(straight, _table(ve, sm.speed_kmh, sm.drag_area_m2), cda)
        cla = np.where(straight, _table(ve, sm.speed_kmh, sm.lift_area_m2), cla)
    q = 0.5 * aero.air_density_kgm3 * ve * ve
    drag, downforce = q * cda, q * cla
    theta, phi = track.gradient, track.bank
    body = m * (G * np.cos(theta) * np.cos(phi) + ve * ve * track.curvature * np.sin(phi))
    rolling = ref.rolling(ve, body + downforce)
    dh = np.diff(track.elevation)
    meq = ref.segment_meq(v, a.gear, a.mode == MODE_BRAKING)
    return {"tyre": a.force * ds, "kinetic": 0.5 * meq * (v[1:] ** 2 - v[:-1] ** 2),
            "drag": drag * ds, "rolling": rolling * ds, "potential": m * G * dh,
            "resistance_kernel": a.resistance * ds}


def power_unit_terms(lap, layout) -> dict:
    """Per-segment energies [J] of the power unit and the brakes: the ICE's brake work,
    the MGU-K's work at the wheels by direction, its terminal energies, the MGU-H's,
    the friction and engine braking, the store's change and its I²R loss, the fuel's
    energy; the efficiencies from the car and ``layout`` files."""
    a, k, car, track = lap.arrays, lap.kers, lap.car, lap.track
    ref = Reference(car)
    ds = track.step
    v = a.speed
    n = track.n_segments
    dt = 2.0 * ds / (v[:-1] + v[1:])
    w_mean = 0.5 * (v[:-1] + v[1:]) * ref.tau[a.gear] / ref.r
    ice = a.engine_torque * w_mean * dt
    motor = layout.motor
    eta_t = motor.transmission_efficiency * (ref.eta if layout.position == "engine" else 1.0)
    eta_e = motor.efficiency * layout.controller.efficiency
    eta = eta_t * eta_e
    f = k.kers_force
    deploy = np.where(f > 0.0, f, 0.0) * ds
    harvest = np.where(f < 0.0, -f, 0.0) * ds
    eh = k.mguh_energy
    out_k = deploy / eta
    in_k = harvest * eta
    rules = lap.setup.rules
    direct = np.minimum(eh, out_k) if rules.mguh_to_mguk else np.zeros(n)
    net = in_k + eh - out_k              # through the store's terminals
    store = layout.store
    e = k.store_energy
    volt = store.open_circuit_voltage_empty_v + (
        store.open_circuit_voltage_full_v - store.open_circuit_voltage_empty_v) * (
        e[:-1] / (store.usable_energy_kj * 1e3))
    loss = (net / dt / volt) ** 2 * store.internal_resistance_ohm * dt
    extra = lap.setup.extra if lap.setup.extra is not None else np.zeros(n)
    lhv = car.engine.fuel_lower_heating_value_mjkg
    return {"ice": ice, "ice_entry": a.engine_torque * a.engine_speed * a.dt,
            "ice_at_wheels": ice * ref.eta, "deploy": deploy, "harvest": harvest,
            "extra": np.where(a.force > 0.0, extra, 0.0) * ds,
            "friction": (k.friction_front + k.friction_rear) * ds,
            "engine_braking": k.engine_brake_force * ds,
            "terminal_out": out_k, "terminal_in": in_k, "mguh": eh, "mguh_direct": direct,
            "i2r": loss, "store_change": np.diff(e),
            "fuel": a.fuel_mass_flow * dt * (lhv * 1e6 if lhv else np.nan),
            "mguh_share": (car.mguh.harvest_share if car.mguh is not None else 0.0,
                           car.mguh.max_power_kw * 1e3 if car.mguh is not None else 0.0),
            "dt": dt, "w_mean": w_mean}


def balances(lap, layout) -> dict:
    """The three balances of the lap: (residual, largest term) [J] each, and the terms."""
    veh = vehicle_terms(lap)
    pu = power_unit_terms(lap, layout)
    s = {key: float(np.sum(val)) for key, val in {**veh, **pu}.items()
         if isinstance(val, np.ndarray)}
    tyre = s["tyre"]
    # (a) the power unit and the brakes at the tyres
    wheels = (s["ice_at_wheels"] + s["deploy"] - s["harvest"] + s["extra"] - s["friction"]
              - s["engine_braking"])
    big_a = max(s["ice"], s["deploy"], s["harvest"], s["friction"], abs(tyre))
    # (a') the store
    store = s["terminal_in"] + s["mguh"] - s["terminal_out"] - s["i2r"]
    big_s = max(s["terminal_in"], s["mguh"], s["terminal_out"], abs(s["store_change"]))
    # (b) the vehicle
    gross_potential = float(np.sum(np.abs(veh["potential"])))
    vehicle = s["kinetic"] + s["drag"] + s["rolling"] + s["potential"]
    big_b = max(float(np.sum(np.where(veh["tyre"] > 0, veh["tyre"], 0.0))), s["drag"],
                gross_potential)
    return {"pu": (tyre - wheels, big_a), "store": (s["store_change"] - store, big_s),
            "vehicle": (tyre - vehicle, big_b), "sums": s, "veh": veh, "pu_terms": pu,
            "gross_potential": gross_potential}


def check_lap(lap, layout):
    """Assert the three balances and the per-segment relations they rest on."""
    b = balances(lap, layout)
    for name in ("pu", "store", "vehicle"):
        residual, big = b[name]
        assert abs(residual) <= TOLERANCE * big, (name, residual, big)
    veh, pu, a, k = b["veh"], b["pu_terms"], lap.arrays, lap.kers
    # the resistances computed here are the kernel's, segment by segment (m g Δh from the
    # elevation, which a piece transition's averaged gradient moves by ~1e-6 m)
    mine = veh["drag"] + veh["rolling"] + veh["potential"]
    assert np.allclose(mine, veh["resistance_kernel"], rtol=1e-9, atol=0.05)
    # the braking split: friction + engine braking + the MGU-K's harvest = −F_x ds, in
    # braking and in every lift-and-coast segment (with the MGU-K harvesting or not)
    km = k.kers_mode
    brk = (a.mode == MODE_BRAKING) & (a.force < 0.0)
    took = pu["friction"] + pu["engine_braking"] + np.where(
        (km == KMODE_BRAKING) | (km == KMODE_LIFT_COAST), pu["harvest"], 0.0)
    lc = lap.setup.plan.lift_coast
    lifted = (lc == 1) & (a.mode == MODE_COAST) if lc.size == a.mode.size else km < 0
    sel = brk | (km == KMODE_LIFT_COAST) | lifted
    assert np.allclose(took[sel], -veh["tyre"][sel], rtol=1e-9, atol=1e-6)
    # the MGU-H: its share of the ICE's power, at most its rating (less where the store was full)
    share, top = pu["mguh_share"]
    p_ice = a.engine_torque * pu["w_mean"]
    cap = np.minimum(share * np.maximum(p_ice, 0.0), top) * pu["dt"]
    # (the MGU-H harvests in traction and while the MGU-K harvests driving)
    tr = (a.mode == MODE_TRACTION) | (km == KMODE_DRIVE_HARVEST)
    assert np.all(pu["mguh"] <= cap * (1 + 1e-9) + 1e-9)
    full = k.store_energy[1:] >= lap.setup.arrays.record.energy_max * (1 - 1e-12)
    assert np.allclose(pu["mguh"][tr & ~full], cap[tr & ~full], rtol=1e-6, atol=1e-6)
    # the fuel covers the ICE's work and the MGU-H's energy, segment by segment
    fuel = pu["fuel"]
    assert np.all(pu["ice"] + pu["mguh"] <= fuel * (1 + 1e-9) + 1e-9)
    return b


def signed_plan(draw, n, ds):
    """A random signed plan: up to 8 pieces of power (±400 kW, ±inf, 0) per segment."""
    return power_plan(random_signed_request(draw, n), "random signed")


def lift_zones(draw, lap, ds):
    """Up to two lift-and-coast zones of up to 100 m before braking points of ``lap``
    (LapResult, the lap without a plan), over the traction runs that lead to them."""
    mode = lap.baseline.arrays.mode
    n = mode.size
    starts = np.flatnonzero((mode[1:] == MODE_BRAKING) & (mode[:-1] == MODE_TRACTION)) + 1
    starts = starts[lap.baseline.arrays.speed[starts] > 60.0]
    lift = np.zeros(n, dtype=np.int8)
    if starts.size == 0:
        return lift
    for b in draw(st.lists(st.sampled_from(list(starts)), max_size=2, unique=True)):
        j = b
        k = draw(st.integers(0, int(100.0 / ds)))
        while j > 0 and b - j < k and mode[j - 1] == MODE_TRACTION:
            j -= 1
        lift[j:b] = 1
    return lift


_CASES: dict = {}


def case(car_name, circuit, step=2.0):
    key = (car_name, circuit)
    if key not in _CASES:
        car = hl.load_car(car_name)
        if circuit == "kers-hill":
            track = hl.load_track(circuit, step=step)
        else:
            track = hl.load_track(DATABASE / "racelines" / f"{circuit}.csv", step=step)
        lap = hl.simulate_lap(car, track, plan="none")
        _CASES[key] = (car, track, load_kers(car.default_kers), lap)
    return _CASES[key]


@needs_database
@pytest.mark.parametrize("car_name, circuit", [("f1-2019", "Monza"), ("f1-2019", "Spa"),
                                               ("f1-2026", "Suzuka"), ("f1-2026", "Spielberg"),
                                               ("f1-2026", "kers-hill")])
@settings(max_examples=8, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=st.data())
def test_energy_balance_closes_for_random_signed_plans(car_name, circuit, data):
    car, track, layout, plain = case(car_name, circuit)
    plan = signed_plan(data.draw, track.n_segments, track.step)
    lift = lift_zones(data.draw, plain, track.step)
    if lift.any():
        plan = power_plan(plan.request, "random signed", lift)
    soc = data.draw(st.floats(0.0, 1.0))
    lap = hl.simulate_lap(car, track, plan=plan, initial_soc=soc)
    check_lap(lap, layout)


@needs_database
@pytest.mark.parametrize("car_name, circuit", [("f1-2019", "Monza"), ("f1-2026", "Monza"),
                                               ("f1-2026", "kers-hill")])
def test_energy_balance_of_the_default_plan(car_name, circuit):
    """The car's own layout and default plan: the balances close, every term is there
    (the MGU-H for f1-2019, the potential energy on the hill), and the lap's ICE work
    from the channels' torque at the segments' start speed differs from the mechanical
    one by the quadrature alone (T ω_start dt: first order in the speed change)."""
    car, track, layout, _ = case(car_name, circuit)
    lap = hl.simulate_lap(car, track)
    b = check_lap(lap, layout)
    s = b["sums"]
    assert s["deploy"] > 1e6 and s["harvest"] > 1e5 and s["ice"] > 5e6
    assert (s["mguh"] > 1e6) == (car_name == "f1-2019")
    assert (b["gross_potential"] > 1e5) == (circuit == "kers-hill")
    assert abs(s["potential"]) < 1e-6 * b["gross_potential"] + 1.0    # a closed lap
    # the start-speed quadrature undercounts an accelerating lap's ICE work, a little
    assert 0.0 < s["ice"] - s["ice_entry"] < 0.005 * s["ice"]


@needs_database
def test_the_balance_sees_a_wrong_term():
    """The balances can fail: a drag area 1 % high in the check, or a machine efficiency
    1 % off, breaks them."""
    car, track, layout, _ = case("f1-2019", "Monza")
    lap = hl.simulate_lap(car, track)
    worse = layout.model_copy(update={"controller": layout.controller.model_copy(
        update={"efficiency": layout.controller.efficiency * 0.99})})
    res_s, big_s = balances(lap, worse)["store"]
    assert abs(res_s) > TOLERANCE * big_s
    heavier = lap.car.with_changes(aero={"drag_area_m2": [x * 1.01 for x in
                                                         lap.car.aero.drag_area_m2]})
    res_v, big_v = balances(dataclasses.replace(lap, car=heavier), layout)["vehicle"]
    assert abs(res_v) > TOLERANCE * big_v
