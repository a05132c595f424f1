"""Tests of the fuel consumption optimiser (FCO, SAE 2008-01-2964, "Fuel consumption optimization").

The FCO is a backward dynamic programme with a linearly interpolated value
function on an energy grid that holds the start state, followed by a forward
rebuild of the policy from the exact state. It is checked against exhaustive
enumeration of every policy on small hand-built problems (the same
``step_state`` and ``segment_fuel`` dynamics, so any difference is the DP's
own: interpolation, or what its state leaves out), against a Lagrangian upper
bound on the attainable saving and under refinement of the grid on real
circuits, and through the invariants every FCO result must satisfy (fuel,
rules, store, lap time), recomputed here from the car, layout and rule files
and from the lap's own channels. Nothing is compared with an earlier output of
the optimiser.
"""

from __future__ import annotations

import functools
import itertools
import logging
import math
import re

import numpy as np
import pytest

import hybridlap as hl
from helpers import DATABASE, RPM
from hybridlap.kers import load_kers
from hybridlap.optimisers.fco import FCOProblem
from hybridlap.analysis.power_flows import harvest_efficiency
from hybridlap.optimisers.fco_kernel import (KIND_BRAKING, KIND_OTHER, KIND_TRACTION,
                                             SHORTFALL_PENALTY, FCOSegments,
                                             fco_dynamic_programme, segment_fuel, step_state)

CATALUNYA = DATABASE / "racelines" / "Catalunya.csv"
needs_catalunya = pytest.mark.skipif(not CATALUNYA.is_file(),
                                     reason="racetrack-database folder absent")



# =========================================================================== shared problems

@functools.cache
def track(name: str) -> hl.Track:
    """A built-in track or a database racing line (1 m step, the loader's default)."""
    if name == "Catalunya":
        if not CATALUNYA.is_file():
            pytest.skip("racetrack-database folder absent")
        return hl.load_track(CATALUNYA)
    return hl.load_track(name)


@functools.cache
def base_car() -> hl.Car:
    return hl.load_car("f1-2009")


@functools.cache
def solved(track_name: str, kers: str = "E2", rules: str = "fia-2009", energy_step: float = 4e3,
           bucket: str = "auto", charge_sustaining: bool = False,
           initial_soc: float | None = None):
    """(problem, result) of one FCO run, solved once per session.

    ``solve`` marks the result unsuccessful when the DP finds no feasible policy
    or when the re-evaluated fuel of the rebuilt policy differs from the DP's own
    account of it; that is an error here.
    """
    problem = FCOProblem(base_car(), track(track_name), kers=kers, rules=rules,
                         energy_step=energy_step, bucket=bucket,
                         charge_sustaining=charge_sustaining, initial_soc=initial_soc)
    result = problem.solve()
    assert result.success, result.message
    return problem, result


def saving(result) -> float:
    """Fuel saved by the FCO [kg]."""
    return result.fuel_no_kers - result.fuel_fco


# =========================================================================== 1. DP = enumeration

# Ten segments: three traction zones of two traction segments each, two braking
# zones and two coasting segments; 3^6 = 729 policies with three power levels.
KINDS = np.array([KIND_TRACTION, KIND_TRACTION, KIND_BRAKING, KIND_TRACTION, KIND_TRACTION,
                  KIND_OTHER, KIND_BRAKING, KIND_TRACTION, KIND_TRACTION, KIND_OTHER],
                 dtype=np.int64)
TRACTION = np.flatnonzero(KINDS == KIND_TRACTION)
SPEED = np.array([45.0, 52.0, 70.0, 38.0, 47.0, 60.0, 55.0, 30.0, 41.0, 50.0])     # [m/s]
OMEGA = np.array([1500.0, 1700.0, 1800.0, 1350.0, 1600.0, 1650.0, 1700.0, 1250.0, 1500.0,
                  1550.0])                                                          # [rad/s]
ENGINE_FORCE = np.array([6500.0, 3800.0, 0.0, 7200.0, 2600.0, 0.0, 0.0, 5400.0, 4800.0, 0.0])
GEARS = np.array([3, 4, 6, 2, 5, 6, 5, 1, 3, 4], dtype=np.int64)
POWER_LEVELS = 3


def kernel_car():
    """(car record, KERS record, torque per force) of f1-2009 with E2 under fia-2009."""
    problem = FCOProblem(base_car(), track("oval"))
    a = problem.arrays
    r = problem.car_k.geometry.wheel_radius_m
    tpf = r / (a.total_ratios[GEARS] * problem.car_k.gearbox.efficiency)
    return a, problem.kers_arrays.record, tpf


def ideal_machine(kers, eta: float, **changes):
    """``kers`` with a machine that never binds (no power, torque or speed limit), the
    efficiency ``eta`` between wheels and store both ways, and the rule power unlimited,
    so that each decision is exactly what the test asks for; ``changes`` to the record
    (``energy_min`` ...) and to its rules (``release_limit`` ...)."""
    rule_fields = set(kers.rules._fields)
    rules = kers.rules._replace(power_limit=math.inf,
                                **{k: v for k, v in changes.items() if k in rule_fields})
    return kers._replace(max_power=math.inf, max_torque=math.inf, max_speed=math.inf,
                         transmission_efficiency=eta, efficiency=np.ones(2), rules=rules,
                         **{k: v for k, v in changes.items() if k not in rule_fields})


def segments(case_f_max: np.ndarray, ds: float, tpf: np.ndarray,
             deploy_efficiency: np.ndarray) -> FCOSegments:
    """The hand-built segments: traction segments with their f_max (the machine never
    limits below it) and their store-to-wheels efficiency, braking segments that ask their
    f_max of the brakes (no engine braking, no rear limit)."""
    n = KINDS.size
    braking = KINDS == KIND_BRAKING
    return FCOSegments(
        kind=KINDS, dt=ds / SPEED, engine_speed=OMEGA, engine_force=ENGINE_FORCE,
        torque_per_force=tpf, f_max=np.where(KINDS == KIND_TRACTION, case_f_max, 0.0),
        v_entry=SPEED, v_eval=SPEED, gear=GEARS, machine_engine_speed=OMEGA,
        brake_force=np.where(braking, case_f_max, 0.0), engine_brake=np.zeros(n),
        rear_capacity=np.full(n, math.inf), deploy_efficiency=deploy_efficiency,
        machine_force=np.full(n, math.inf), machine_speed=OMEGA * 4.0)


def exact_case(bucket_store: bool):
    """A problem whose decisions move the state by whole multiples of ΔE = 5 kJ.

    No I²R loss, η = 0.5 both ways, a store of round numbers and integer forces, so that
    every state and every clipping by the store or the release limit is exact in floating
    point; the grid then has 5 levels (0 … 4 ΔE), as the issue asks.
    """
    car, kers, tpf = kernel_car()
    step, ds = 5000.0, 5.0
    e_max = 1e6
    f_max = np.zeros(KINDS.size)
    if bucket_store:
        # store window 4 ΔE; a traction decision draws 0, 1 or 2 ΔE (f_max ds / η = 2 or 4 ΔE),
        # a braking segment puts back ΔE if there is room
        kers = ideal_machine(kers, 0.5, resistance=0.0, energy_max=e_max,
                             energy_min=e_max - 4 * step, release_limit=1e9,
                             release_at_store=False, recovery_limit=math.inf)
        f_max[TRACTION] = [1000.0, 2000.0, 1000.0, 1000.0, 2000.0, 1000.0]
        f_max[KINDS == KIND_BRAKING] = 2000.0
        energy0 = kers.energy_min + 2 * step
    else:
        # release limit 4 ΔE at the wheels; a decision releases 0, 1 or 2 ΔE (f_max ds = 2 or 4 ΔE)
        kers = ideal_machine(kers, 0.5, resistance=0.0, energy_max=e_max,
                             energy_min=e_max - 20 * step, release_limit=4 * step,
                             release_at_store=False, recovery_limit=math.inf)
        f_max[TRACTION] = [2000.0, 4000.0, 2000.0, 2000.0, 4000.0, 2000.0]
        f_max[KINDS == KIND_BRAKING] = 2000.0
        energy0 = kers.energy_min + 10 * step
    return dict(car=car, kers=kers, ds=ds, seg=segments(f_max, ds, tpf, np.full(KINDS.size, 0.5)),
                f_max=f_max, energy0=energy0, step=step, bucket_store=bucket_store)


def generic_case(bucket_store: bool):
    """The real E2 supercapacitor (I²R loss, real efficiencies) with a smaller window and
    release limit so that both bind; nothing is a multiple of ΔE = 50 kJ (4 levels, from
    the start state's residue 17 kJ up)."""
    car, kers, tpf = kernel_car()
    step, ds = 50e3, 10.0
    kers = kers._replace(energy_min=kers.energy_max - 3 * step,
                         rules=kers.rules._replace(release_limit=3 * step))
    f_max = np.zeros(KINDS.size)
    f_max[TRACTION] = [2950.0, 3700.0, 1830.0, 2470.0, 2600.0, 3300.0]
    f_max[KINDS == KIND_BRAKING] = [3100.0, 2200.0]
    eta = np.array([0.872, 0.861, 0.868, 0.875, 0.858, 1.0, 0.866, 0.879, 0.870, 1.0])
    return dict(car=car, kers=kers, ds=ds, seg=segments(f_max, ds, tpf, eta), f_max=f_max,
                energy0=kers.energy_min + 117e3, step=step, bucket_store=bucket_store)


def run_dp(case: dict, sustain: bool = False, energy_step: float | None = None):
    """(V_0, fuel of the rebuilt policy, state levels, forces of the rebuilt policy)."""
    out = np.zeros(KINDS.size)
    value0, fuel, levels, _ = fco_dynamic_programme(
        case["car"], case["kers"], case["seg"], case["ds"], case["energy0"], POWER_LEVELS,
        case["step"] if energy_step is None else energy_step, case["bucket_store"], sustain,
        out)
    return value0, fuel, levels, out


def replay(case: dict, requests) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
    """Fuel per segment [kg], final store energy [J], forces used [N] and the store energy
    at the nodes [J] of per-segment requests, through ``step_state`` and ``segment_fuel``
    in the DP's order of operations."""
    e, r, c = case["energy0"], 0.0, 0.0
    seg = case["seg"]
    costs = np.zeros(KINDS.size)
    used = np.zeros(KINDS.size)
    path = np.full(KINDS.size + 1, e)
    for i, kind in enumerate(KINDS):
        request = requests[i] if kind == KIND_TRACTION else 0.0
        u, e, r, c = step_state(case["car"], case["kers"], seg, i, case["ds"], request, e, r, c)
        used[i] = u
        fk = u if (kind == KIND_TRACTION and u > 0.0) else 0.0
        costs[i] = segment_fuel(case["car"], OMEGA[i], ENGINE_FORCE[i], fk, seg.torque_per_force[i],
                                seg.dt[i])
        path[i + 1] = e
    return costs, e, used, path


def forward_fuel(costs: np.ndarray) -> float:
    """Σ c_i from the first segment on: the order in which the rebuild adds the fuel."""
    total = 0.0
    for c in costs:
        total = total + float(c)
    return total


def backward_value(costs: np.ndarray, terminal: float) -> float:
    """c_0 + (c_1 + (… + (c_N−1 + V_N))): the order in which the Bellman recursion adds it."""
    value = terminal
    for c in costs[::-1]:
        value = float(c) + value
    return value


def enumerate_all(case: dict, sustain: bool = False) -> list[dict]:
    """Every one of the 3^6 policies: its fuel (added forwards), its value in the DP's sense
    (added backwards, with the terminal cost of a charge-sustaining shortfall), whether it
    ends at least as full as it started, and its forces."""
    out = []
    for js in itertools.product(range(POWER_LEVELS), repeat=TRACTION.size):
        req = np.zeros(KINDS.size)
        for i, j in zip(TRACTION, js):
            req[i] = case["f_max"][i] * j / (POWER_LEVELS - 1)
        costs, e_end, used, path = replay(case, req)
        short = case["energy0"] - e_end
        terminal = SHORTFALL_PENALTY * short if sustain and short > 0.0 else 0.0
        out.append(dict(fuel=forward_fuel(costs), value=backward_value(costs, terminal),
                        feasible=not sustain or e_end >= case["energy0"] - 1e-6, used=used,
                        e_end=e_end, lowest=path.min(), highest=path.max()))
    return out


def feasible_fuels(policies: list[dict]) -> np.ndarray:
    return np.array([q["fuel"] if q["feasible"] else math.inf for q in policies])


# (bucket_store, sustain). The released-energy state holds no store energy, so the DP cannot
# steer the store back to its start charge on it; that pair is tested through FCOProblem in
# test_released_state_with_charge_sustaining_is_refused_or_solved.
EXACT_CASES = [(False, False), (True, False), (True, True)]
EXACT_IDS = ["released", "store", "store-charge-sustaining"]


@pytest.mark.parametrize("bucket_store,sustain", EXACT_CASES, ids=EXACT_IDS)
def test_dp_equals_exhaustive_enumeration_when_decisions_move_whole_steps(bucket_store, sustain):
    """Every state reached is a grid point, so the interpolation is exact and so is the DP:
    its V_0 is the least value of all policies (added in its own backward order, bit for
    bit) and the rebuilt policy burns the least fuel of all (added forwards, bit for bit)."""
    case = exact_case(bucket_store)
    value0, fuel, levels, force = run_dp(case, sustain)
    # the grid runs from the start state's residue (0) to the top of the range, 4 ΔE: five levels
    assert levels == 5
    policies = enumerate_all(case, sustain)
    fuels = feasible_fuels(policies)
    # the problem is not trivial: the limits bind, the policies differ and the best one is
    # neither all-off (the first) nor all-full (the last)
    assert len({q["fuel"] for q in policies}) > 20 and np.isfinite(fuels).sum() > 1
    assert 0 < int(fuels.argmin()) < fuels.size - 1
    assert value0 == min(q["value"] for q in policies)
    assert fuel == fuels.min()
    # the rebuilt policy, replayed, burns exactly the fuel the DP reports for it
    costs, energy_end, used, _ = replay(case, force)
    assert forward_fuel(costs) == fuel
    np.testing.assert_array_equal(used, force)
    if sustain:
        assert energy_end >= case["energy0"] - 1e-6


@pytest.mark.parametrize("bucket_store,sustain", EXACT_CASES, ids=EXACT_IDS)
def test_dp_is_a_real_policy_and_never_beats_enumeration_in_general(bucket_store, sustain):
    """Off the grid points the interpolated V is an approximation, so the rebuilt policy
    need not be the best (at ΔE = 50 kJ it is 1.8 % (released), 7.9 % (store) and 2.1 %
    (store, charge-sustaining) above the enumerated least fuel), but it is one of the
    policies: its fuel is one of theirs, it replays to that fuel and it keeps the store."""
    case = generic_case(bucket_store)
    value0, fuel, levels, force = run_dp(case, sustain)
    assert levels == 4 and math.isfinite(value0)
    policies = enumerate_all(case, sustain)
    fuels = feasible_fuels(policies)
    assert math.isfinite(fuel) and fuel >= fuels.min()
    assert fuel in {q["fuel"] for q in policies if q["feasible"]}
    costs, energy_end, used, _ = replay(case, force)
    assert forward_fuel(costs) == fuel
    np.testing.assert_array_equal(used, force)
    if sustain:
        assert energy_end >= case["energy0"] - 1e-6


def test_released_dp_converges_to_enumeration_when_the_store_does_not_bind():
    """The released-energy state is exact only where the store never binds (the design's
    assumption). With a store window of 20 ΔE, half full, that holds in the general case,
    and the rebuilt policy must reach the enumerated least fuel as ΔE falls (with
    f1-2009's flow table, whose enrichment makes the costs nonlinear in the force, it
    does from ΔE/32 on; required here from ΔE/32 to within 0.1 % of the saving)."""
    case = generic_case(False)
    step = case["step"]
    case["kers"] = case["kers"]._replace(energy_min=case["kers"].energy_max - 20 * step)
    case["energy0"] = case["kers"].energy_min + 10 * step + 17e3
    policies = enumerate_all(case)
    fuels = feasible_fuels(policies)
    best, no_kers = fuels.min(), policies[0]["fuel"]
    # the store indeed never binds: every policy's store stays strictly inside its window
    k = case["kers"]
    assert all(k.energy_min < q["lowest"] and q["highest"] < k.energy_max for q in policies)
    gaps = {}
    for k in range(9):
        fuel = run_dp(case, energy_step=step / 2 ** k)[1]
        assert fuel >= best
        gaps[step / 2 ** k] = (fuel - best) / (no_kers - best)
    late = {s: g for s, g in gaps.items() if s <= step / 32}
    assert max(late.values()) < 1e-3, {s: f"{100 * g:.3f} %" for s, g in gaps.items()}


# =========================================================================== 2. the energy grid

def dual_bound(problem: FCOProblem, levels: int = 21) -> float:
    """Lagrangian upper bound on the fuel the FCO can save [kg].

    Relaxes the store (window, losses, harvest) and keeps only the release
    limit at the wheels: max Σ s_i(F) s.t. Σ F ds ≤ E_release over the DP's
    decision grid; any multiplier λ ≥ 0 gives the bound Σ max_j (s_ij − λ e_ij) + λ E.
    """
    s, b, a = problem.segments, problem.base, problem.arrays
    ds = problem.track.step
    idx = np.flatnonzero((s.kind == KIND_TRACTION) & (s.f_max > 0.0))
    sav = np.empty((idx.size, levels))
    energy = np.empty((idx.size, levels))
    for n, i in enumerate(idx):
        args = (b.engine_speed[i], s.engine_force[i])
        c0 = segment_fuel(a, *args, 0.0, s.torque_per_force[i], b.dt[i])
        for j in range(levels):
            f = s.f_max[i] * j / (levels - 1)        # the DP's own rounding of its levels
            sav[n, j] = c0 - segment_fuel(a, *args, f, s.torque_per_force[i], b.dt[i])
            energy[n, j] = f * ds
    limit = problem.kers_arrays.record.rules.release_limit

    def dual(lam: float) -> float:
        return float((sav - lam * energy).max(axis=1).sum() + lam * limit)

    # the dual is convex in λ: a coarse scan, then a fine one around its best point
    lams = np.logspace(-10, -5, 201)
    k = int(np.argmin([dual(x) for x in lams]))
    fine = np.linspace(lams[max(k - 1, 0)], lams[min(k + 1, lams.size - 1)], 401)
    return min(dual(0.0), min(dual(x) for x in fine))


STEPS = [20e3, 10e3, 5e3, 2.5e3, 1.25e3, 625.0]
WORSEN_TOL = 5e-4
"""Largest rise of the fuel allowed on halving ΔE, as a share of the saving: the grids are
nested (the start state is at 0 on every one), but the interpolated V is not a bound, so
a finer grid's rebuilt policy is not bound to be better; any rise above this is reported."""


def refinement_table(runs) -> str:
    return "; ".join(f"{s / 1e3:g} kJ: {r.fuel_fco:.7f} kg ({r.saving_pct:.4f} %)"
                     for s, r in zip(STEPS, runs))


@pytest.mark.parametrize("name", [pytest.param("Catalunya", marks=needs_catalunya),
                                  "hybridlap-park"])
def test_refining_the_energy_grid_never_worsens_and_converges(name):
    """ΔE from 20 kJ down to 0.625 kJ: the last two refinements must agree to 0.1 % of the
    saving (the issue's acceptance line) and no halving may raise the fuel by more than
    WORSEN_TOL of the saving."""
    runs = [solved(name, energy_step=step)[1] for step in STEPS]
    fuels = [r.fuel_fco for r in runs]
    table = refinement_table(runs)
    worse = [(STEPS[k + 1], fuels[k + 1] - fuels[k]) for k in range(len(fuels) - 1)
             if fuels[k + 1] - fuels[k] > WORSEN_TOL * saving(runs[k])]
    last = abs(saving(runs[-1]) - saving(runs[-2])) / saving(runs[-1])
    assert not worse, f"{name}: halving ΔE raised the fuel at {worse} (step J, kg); {table}"
    assert last < 1e-3, (f"{name}: the last refinement changes the saving by "
                         f"{100 * last:.3f} % (> 0.1 %); {table}")


@pytest.mark.parametrize("name", [pytest.param("Catalunya", marks=needs_catalunya),
                                  "hybridlap-park"])
def test_dp_never_saves_more_than_the_lagrangian_bound(name):
    problem, _ = solved(name)
    bound = dual_bound(problem)
    for step in STEPS:
        r = solved(name, energy_step=step)[1]
        # 1e-7 kg: the release limit may clip one decision between two grid levels
        assert saving(r) <= bound + 1e-7, (step, saving(r), bound)


@pytest.mark.parametrize("name", [pytest.param("Catalunya", marks=needs_catalunya),
                                  "hybridlap-park"])
def test_default_grid_gets_close_to_the_attainable_saving(name):
    """At the default 4 kJ / 21 levels the FCO should find nearly all that can be saved.

    The attainable saving lies between a fine released-energy grid's result
    (a real policy) and the Lagrangian bound (nothing can beat it)."""
    problem, result = solved(name)
    fine = solved(name, energy_step=312.5, bucket="released")[1]
    bound = dual_bound(problem)
    assert saving(fine) <= bound + 1e-7
    assert saving(result) >= 0.98 * saving(fine), (
        f"{name}: default FCO saves {saving(result):.5f} kg ({result.saving_pct:.3f} %), "
        f"a 312.5 J released grid {saving(fine):.5f} kg ({fine.saving_pct:.3f} %), "
        f"bound {bound:.5f} kg")


@pytest.mark.parametrize("name", [pytest.param("Catalunya", marks=needs_catalunya),
                                  "hybridlap-park", "two-straights"])
def test_more_initial_charge_never_costs_fuel(name):
    """A supercapacitor that starts fuller can follow any policy of an emptier one: with the
    same requests its store stays at least as full (a harvest limited by the room ends full,
    higher voltage means lower I²R loss), so every deployment the emptier one makes is
    available to it under the same release limit, and it never burns more. Compared in one
    state (bucket="store") so that like is compared with like."""
    socs = [0.0, 0.5, 1.0]
    runs = [solved(name, bucket="store", initial_soc=soc)[1] for soc in socs]
    table = "; ".join(f"SOC {soc:g}: {r.fuel_fco:.7f} kg ({r.saving_pct:.4f} %)"
                      for soc, r in zip(socs, runs))
    worse = [(socs[k + 1], runs[k + 1].fuel_fco - runs[k].fuel_fco) for k in range(len(runs) - 1)
             if runs[k + 1].fuel_fco > runs[k].fuel_fco + 1e-12]
    assert not worse, f"{name}: a fuller start burns more at {worse} (SOC, kg); {table}"


# =========================================================================== 3. invariants

def reference_flow(car: hl.Car, omega: np.ndarray, torque: np.ndarray,
                   driving: np.ndarray) -> np.ndarray:
    """Fuel flow [kg/s] from the car file's fuel map, written out independently.

    A flow table (``kind = "flow-table"``) is interpolated bilinearly in
    (rpm, torque), held at its edges; a Willans line is its closed form
    (T + T_f0 + k n) ω / (η_i H). Where the lap is ``driving`` (the engine has
    force to give) the throttle is open, down to zero torque with the KERS
    carrying all of it: the map's flow at zero torque, the engine's friction
    fuel; elsewhere (braking, coasting) the throttle is closed: the overrun flow.
    """
    fm = car.engine.fuel_map
    out = np.empty(omega.size)
    for k, (w, t, d) in enumerate(zip(omega, torque, driving)):
        t = max(t, 0.0)
        if not d:
            out[k] = fm.overrun_fuel_flow_gs * 1e-3
        elif fm.kind == "willans":
            friction = fm.friction_torque_nm + fm.friction_torque_per_krpm_nm * w / RPM / 1000.0
            out[k] = (t + friction) * w / (fm.indicated_efficiency
                                           * fm.lower_heating_value_mjkg * 1e6)
        else:
            rpm_grid, tq = np.asarray(fm.speed_rpm), np.asarray(fm.torque_nm)
            table = np.asarray(fm.fuel_flow_gs, dtype=float) * 1e-3
            rpm = min(max(w / RPM, rpm_grid[0]), rpm_grid[-1])
            col = np.array([np.interp(rpm, rpm_grid, table[:, m]) for m in range(tq.size)])
            out[k] = np.interp(t, tq, col)
    return out


CONFIGS = [("E2", "fia-2009"), ("M1", "fia-2009"), ("E2", "fia-2014")]
TRACKS = [pytest.param("Catalunya", marks=needs_catalunya), "hybridlap-park", "two-straights"]


@pytest.mark.parametrize("name", TRACKS)
@pytest.mark.parametrize("kers,rules", CONFIGS, ids=["-".join(c) for c in CONFIGS])
def test_fco_keeps_limits_speed_and_fuel_accounting(name, kers, rules):
    problem, r = solved(name, kers=kers, rules=rules)
    s, b, trk = problem.segments, problem.base, problem.track
    ds, n = trk.step, trk.n_segments
    layout = load_kers(kers)
    f = r.kers_force
    dep, harv = np.maximum(f, 0.0), np.maximum(-f, 0.0)
    vm = 0.5 * (b.speed[:-1] + b.speed[1:])
    dt = 2.0 * ds / (b.speed[:-1] + b.speed[1:])
    # fuel never above the lap without KERS; same speed profile, same lap time
    assert r.fuel_fco <= r.fuel_no_kers
    assert r.lap_time == pytest.approx(r.lap_time_no_kers, rel=1e-12, abs=0.0)
    assert r.lap_time_no_kers == pytest.approx(dt.sum(), rel=1e-12)
    # KERS deploys only in traction, never more than the engine gave; harvests only in braking
    assert np.all(dep[s.kind != KIND_TRACTION] == 0.0)
    assert np.all(harv[s.kind != KIND_BRAKING] == 0.0)
    assert np.all(dep <= s.engine_force * (1 + 1e-12))
    assert np.all(dep <= np.maximum(b.force, 0.0) * (1 + 1e-12))
    if rules == "fia-2009":
        # 60 kW in and out and 400 kJ out per lap, at the driven wheels
        assert np.all(np.abs(f) * vm <= 60e3 * (1 + 1e-9))
        assert (dep * ds).sum() <= 400e3 * (1 + 1e-9)
        assert r.evaluation["released"] == pytest.approx((dep * ds).sum(), rel=1e-9)
    else:
        # 120 kW at the MGU-K shaft, 4 MJ out of and 2 MJ into the store per lap, with the
        # layout file's efficiencies (E2: a constant motor and controller efficiency)
        eta_t = layout.motor.transmission_efficiency
        eta = harvest_efficiency(layout)
        assert np.all(dep * vm / eta_t <= 120e3 * (1 + 1e-9))
        assert np.all(harv * vm * eta_t <= 120e3 * (1 + 1e-9))
        out_store = (dep * ds / eta).sum()
        into_store = (harv * ds * eta).sum()
        assert out_store <= 4e6 and into_store <= 2e6
        assert r.evaluation["released"] == pytest.approx(out_store, rel=1e-9)
        assert r.evaluation["recovered"] == pytest.approx(into_store, rel=1e-9)
    soc = r.state_of_charge
    assert soc.size == n + 1 and np.all(soc <= 1.0 + 1e-9)
    if layout.type == "flywheel":
        # a flywheel spins down below its window by itself (at most its spin loss at full
        # speed over the lap), but the KERS deploys only from inside the window
        fw = layout.flywheel
        w_max = fw.max_speed_rpm * RPM
        spin = (fw.spin_loss_torque_nm + fw.spin_loss_torque_per_rads * w_max) * w_max
        window = problem.kers_arrays.usable_energy
        assert np.all(soc >= -spin * r.lap_time / window)
        assert np.all(soc[:-1][dep > 0] >= -1e-9)
    else:
        assert np.all(soc >= -1e-9)
    # the fuel from the channels: flow x dt, and the flow from the car file's fuel map
    ch = r.channels
    assert (ch["fuel_mass_flow_fco"].to_numpy() * dt).sum() == pytest.approx(r.fuel_fco,
                                                                              rel=1e-12)
    # (a segment that brakes or coasts onto the envelope but is slowed by the resistances
    # more than it needs keeps the little engine force it burns for: not a KERS segment)
    engine = np.where(s.kind == KIND_TRACTION, s.engine_force - dep, s.engine_force)
    torque = engine * s.torque_per_force
    np.testing.assert_allclose(ch["engine_torque_fco"].to_numpy(), torque, rtol=1e-9, atol=1e-9)
    flow = reference_flow(problem.car_k, ch["engine_speed"].to_numpy(), torque, b.force > 0.0)
    assert (flow * dt).sum() == pytest.approx(r.fuel_fco, rel=1e-9)


@pytest.mark.parametrize("name", TRACKS)
@pytest.mark.parametrize("kers,rules", [("E2", "fia-2009"), ("E2", "fia-2014")],
                         ids=["E2-fia-2009", "E2-fia-2014"])
def test_charge_sustaining_ends_fuller_and_costs_fuel(name, kers, rules):
    """From half full both runs use the store state (``auto``: the store cannot cover the
    release, and charge sustaining needs it), so like is compared with like: the sustained
    policy is a policy of the free problem too, and may not burn less."""
    free = solved(name, kers=kers, rules=rules, initial_soc=0.5)[1]
    held = solved(name, kers=kers, rules=rules, initial_soc=0.5, charge_sustaining=True)[1]
    assert free.summary()["state"] == held.summary()["state"] == "store"
    soc = held.state_of_charge
    assert soc[-1] >= soc[0] - 1e-9
    assert held.fuel_fco >= free.fuel_fco, (
        f"{name} {rules}: charge-sustaining {held.fuel_fco:.7f} kg "
        f"({held.saving_pct:.4f} %) < free {free.fuel_fco:.7f} kg ({free.saving_pct:.4f} %)")
    assert held.fuel_fco <= held.fuel_no_kers


@pytest.mark.parametrize("name", [pytest.param("Catalunya", marks=needs_catalunya),
                                  "two-straights"])
@pytest.mark.parametrize("rules", ["fia-2009", "fia-2014"])
def test_charge_sustaining_is_feasible_from_a_full_store(name, rules):
    """A supercapacitor has no idle loss: with no deployment a full store ends full, so a
    charge-sustaining FCO from a full store always has a feasible policy, and the solver
    must find one (with the shortfall as a terminal cost the value function stays finite
    near the boundary). It ends at least as full, and burns at least what the free FCO
    from the same start does."""
    free = solved(name, rules=rules, initial_soc=1.0)[1]
    held = solved(name, rules=rules, initial_soc=1.0, charge_sustaining=True)[1]
    summary = held.summary()
    assert summary["soc_start"] == 1.0
    assert held.state_of_charge[-1] >= held.state_of_charge[0] - 1e-9
    assert free.fuel_fco <= held.fuel_fco <= held.fuel_no_kers, (
        f"{name} {rules}: free {free.fuel_fco:.7f} kg ({free.summary()['state']} state), "
        f"charge-sustaining {held.fuel_fco:.7f} kg, no KERS {held.fuel_no_kers:.7f} kg")


def test_released_state_with_charge_sustaining_is_refused_or_solved():
    """The released-energy state holds no store energy, so the DP cannot steer the store
    back to its start charge on it. Asked for both (``bucket="released"``,
    ``charge_sustaining=True``), the FCO must either refuse the pair with a one-line
    ConfigError or return a charge-sustaining result: doing nothing is feasible on this
    lap from a full store, so an infeasible result (whose message advises a finer energy
    step) is wrong whatever the step."""
    try:
        problem = FCOProblem(base_car(), track("two-straights"), bucket="released",
                             charge_sustaining=True, initial_soc=1.0)
    except hl.ConfigError as err:
        assert "\n" not in str(err) and "bucket" in str(err)
        return
    for step in (4e3, 1e3):
        problem.energy_step = step
        r = problem.solve()
        if not r.feasible:
            pytest.fail(f"bucket='released' with charge sustaining at ΔE = {step:g} J: "
                        f"{r.message}")
        assert r.state_of_charge[-1] >= r.state_of_charge[0] - 1e-9


# ---------------------------------------------------------------- friction fuel at zero torque

def test_segment_fuel_at_zero_engine_torque_is_the_maps_friction_fuel():
    """A traction segment whose force the KERS carries entirely keeps its throttle open: the
    engine turns at ω with zero brake torque and burns its friction fuel, the map's flow at
    zero torque (the table's first column), not the overrun flow of a closed throttle.
    Checked on f1-2009 (fuel cut-off: overrun 0) and on the same car with a 5 g/s overrun
    flow, which must change the braking segment only. 1e-9: the reference interpolates
    the file's table, the kernel its resampling on a grid that holds the file's nodes."""
    base = base_car()
    fm = base.engine.fuel_map
    heavy = base.with_changes(engine={"fuel_map": {**fm.model_dump(),
                                                   "overrun_fuel_flow_gs": 5.0}})
    omega = np.array([900.0, 1250.0, 1500.0, 1700.0, 1850.0])            # [rad/s]
    force = np.array([600.0, 1800.0, 3500.0, 5200.0, 7000.0])            # [N]
    dt = 0.02
    friction = {}
    for car in (base, heavy):
        problem = FCOProblem(car, track("oval"))
        a = problem.arrays
        tpf = problem.car_k.geometry.wheel_radius_m / (a.total_ratios[4]
                                                       * problem.car_k.gearbox.efficiency)
        ref = reference_flow(problem.car_k, omega, np.zeros(omega.size), np.ones(omega.size, bool))
        got = np.array([segment_fuel(a, w, f, f, tpf, dt) / dt for w, f in zip(omega, force)])
        np.testing.assert_allclose(got, ref, rtol=1e-9)
        assert np.all(got > 0.0)
        # KERS offered beyond the engine force leaves the engine at zero torque, no lower
        beyond = [segment_fuel(a, w, f, 1.5 * f, tpf, dt) / dt for w, f in zip(omega, force)]
        np.testing.assert_array_equal(beyond, got)
        # with no engine force (braking, coasting) the throttle is closed: the overrun flow
        overrun = car.engine.fuel_map.overrun_fuel_flow_gs * 1e-3
        assert segment_fuel(a, omega[2], 0.0, 0.0, tpf, dt) / dt == overrun
        friction[car.engine.fuel_map.overrun_fuel_flow_gs] = got
    np.testing.assert_array_equal(friction[0.0], friction[5.0])
    assert np.all(friction[0.0] != 5e-3)


def test_evaluate_charges_friction_fuel_where_kers_carries_all_the_force():
    """FCOProblem.evaluate (the lap's channels) and the DP's ``segment_fuel`` agree on a
    policy that gives the KERS all of a traction segment's force on the first traction
    segments where the rules and the machine allow it: there the engine torque is zero and
    the flow is the map's friction fuel at the segment's engine speed, not the overrun
    flow (0 on f1-2009), and the lap's fuel is the DP's sum of segment fuels."""
    problem = FCOProblem(base_car(), track("hybridlap-park"))
    s, b, a = problem.segments, problem.base, problem.arrays
    ds = problem.track.step
    carried = np.flatnonzero((s.kind == KIND_TRACTION) & (s.engine_force > 0.0)
                             & (s.f_max >= s.engine_force))
    # a few of them, well inside the release limit and the store's energy
    chosen = carried[np.cumsum(s.engine_force[carried] * ds) <= 50e3][:40]
    assert chosen.size >= 10
    force = np.zeros(problem.track.n_segments)
    force[chosen] = s.engine_force[chosen]
    ev = problem.evaluate(force)
    np.testing.assert_array_equal(ev["kers_force"][chosen], force[chosen])
    np.testing.assert_array_equal(ev["engine_torque"][chosen], 0.0)
    flow = ev["fuel_mass_flow"][chosen]
    ref = reference_flow(problem.car_k, ev["engine_speed"][chosen], np.zeros(chosen.size),
                         np.ones(chosen.size, bool))
    np.testing.assert_allclose(flow, ref, rtol=1e-9)
    assert np.all(flow > 10.0 * a.overrun_fuel_flow + 1e-4)
    dp = [segment_fuel(a, b.engine_speed[i], s.engine_force[i], max(ev["kers_force"][i], 0.0),
                       s.torque_per_force[i], b.dt[i])
          for i in range(problem.track.n_segments)]
    np.testing.assert_allclose(flow * b.dt[chosen], np.array(dp)[chosen], rtol=1e-12)
    assert ev["fuel"] == pytest.approx(math.fsum(dp), rel=1e-12)


@pytest.mark.parametrize("name", [pytest.param("Catalunya", marks=needs_catalunya),
                                  "hybridlap-park"])
def test_engine_at_zero_brake_torque_still_burns_its_friction_fuel(name):
    """On the FCO's own policy: where the KERS supplies all of a traction segment's force,
    the engine still turns at ω with zero brake torque and burns the map's T → 0⁺ flow.
    With fuel cut-off instead it would brake the car by its closed-throttle torque, which
    nothing supplies, and the kept speed profile would be wrong. (At the default grid the
    FCO carries no segment's force entirely on these laps, so this guards the channels of
    its own result; the zero-torque case itself is the test above.)"""
    problem, r = solved(name)
    s, ch = problem.segments, r.channels
    traction = np.flatnonzero(s.kind == KIND_TRACTION)
    omega = ch["engine_speed"].to_numpy()[traction]
    idle = reference_flow(problem.car_k, omega, np.zeros(traction.size),
                          np.ones(traction.size, bool))
    flow = ch["fuel_mass_flow_fco"].to_numpy()[traction]
    short = flow < idle * (1 - 1e-9)
    dt = problem.base.dt[traction]
    assert not short.any(), (
        f"{name}: {short.sum()} traction segments at zero engine torque burn the overrun "
        f"flow, crediting {((idle - flow)[short] * dt[short]).sum():.5f} kg of the "
        f"{saving(r):.5f} kg saving")


# =========================================================================== 4. fuel-map shape

MAP_RPM = [4000.0, 6000.0, 8000.0, 10000.0, 12000.0, 14000.0, 16000.0, 18000.0]
MAP_TORQUE = [0.0, 5.0, 10.0, 25.0, 50.0, 75.0, 100.0, 150.0, 200.0, 250.0, 300.0, 350.0]
LOW_TORQUE = 150.0     # [N·m]
SHAPES = {
    # fuel flow ∝ ω g(T) [N·m]: BSFC = 250 g/kWh · g(T)/T
    # BSFC rising steeply with torque: ṁ ∝ T + T⁴/150³, marginal 1 + 4 (T/150)³
    "rising-marginal": lambda t: t * (1.0 + (t / 150.0) ** 3),
    # constant BSFC: ṁ ∝ T, constant marginal and no closed-throttle step
    "constant-marginal": lambda t: t,
    # BSFC falling as 1/√T: ṁ ∝ √T, marginal falling with torque
    "falling-marginal": lambda t: math.sqrt(150.0 * t),
}


@functools.cache
def map_run(shape: str):
    table = [[250.0 * SHAPES[shape](t) * rpm * RPM / 3.6e6 for t in MAP_TORQUE]
             for rpm in MAP_RPM]                                               # [g/s]
    car = base_car().with_changes(engine={"fuel_map": {
        "kind": "flow-table", "speed_rpm": MAP_RPM, "torque_nm": MAP_TORQUE,
        "fuel_flow_gs": table, "overrun_fuel_flow_gs": 0.0}})
    problem = FCOProblem(car, track("hybridlap-park"))
    return problem, problem.solve()


def low_torque_share(problem, result) -> float:
    """Share of the KERS energy deployed where the engine torque without KERS < LOW_TORQUE."""
    e = np.maximum(result.kers_force, 0.0) * problem.track.step
    return float(e[problem.base.engine_torque < LOW_TORQUE].sum() / e.sum())


def ordered_policy(problem, high_first: bool) -> np.ndarray:
    """Full KERS force on traction segments in order of engine torque, up to 400 kJ."""
    s, torque = problem.segments, problem.base.engine_torque
    idx = np.flatnonzero((s.kind == KIND_TRACTION) & (s.f_max > 0.0))
    idx = idx[np.argsort(torque[idx])[::-1 if high_first else 1]]
    energy = np.cumsum(s.f_max[idx] * problem.track.step)
    force = np.zeros(problem.track.n_segments)
    chosen = idx[energy <= 400e3]
    force[chosen] = s.f_max[chosen]
    return force


def test_kers_follows_the_marginal_consumption_not_the_specific_consumption():
    """Where the FCO puts the KERS energy depends on the shape of the fuel map.

    KERS replaces engine torque at an unchanged engine speed, so segment i
    saves ṁ(ω_i, T_i) − ṁ(ω_i, T_i − ΔT_i): what matters is the marginal
    consumption ∂ṁ/∂T, not the specific consumption BSFC = ṁ/(T ω). On the
    three constructed maps (same car, same lap, hybridlap-park):

    - marginal rising with torque (BSFC rising steeply at high torque): the DP
      puts its energy into full-load segments and leaves every segment below
      150 N·m at zero KERS;
    - constant marginal (constant BSFC, ṁ ∝ T ω): every joule at the wheels
      saves BSFC/η_gearbox, so the DP, the high-torque-first policy and the
      low-torque-first policy save the same fuel (to the 2 v_i/(v_i + v_i+1)
      factor of the segment's mean speed);
    - marginal falling with torque: the DP moves most of its energy below 150 N·m.

    The paper says that its map's specific consumption falls as torque rises
    and that the KERS is then kept off at low torque. BSFC falling with torque
    alone does not imply that: a Willans map (the f1-2009-willans car's) has
    BSFC falling with torque and a constant marginal, for which the DP is
    indifferent. What keeps KERS off at low torque is a marginal consumption
    that rises with torque, which this test shows the FCO honours.
    """
    rising, constant, falling = (map_run(k) for k in SHAPES)
    assert low_torque_share(*rising) < 1e-3
    assert low_torque_share(*falling) > 0.5
    for problem, result in (rising, constant):
        high = problem.evaluate(ordered_policy(problem, True))
        low = problem.evaluate(ordered_policy(problem, False))
        assert high["released"] == pytest.approx(low["released"], rel=0.01)
        gains = [result.fuel_no_kers - x for x in (result.fuel_fco, high["fuel"], low["fuel"])]
        if problem is constant[0]:
            assert max(gains) / min(gains) < 1.02, gains
        else:
            assert gains[1] > 3.0 * gains[2] and gains[0] >= 0.99 * gains[1], gains


# =========================================================================== 5. options

@pytest.mark.parametrize("option,value", [
    ("energy_step", 0.0), ("energy_step", -4e3), ("energy_step", math.nan),
    ("power_levels", 1), ("power_levels", 0), ("power_levels", 2.5),
    ("bucket", "energy"), ("bucket", "Store"),
])
def test_bad_options_raise_one_line_config_errors(option, value):
    with pytest.raises(hl.ConfigError) as err:
        FCOProblem(base_car(), track("oval"), **{option: value})
    message = str(err.value)
    assert "\n" not in message
    assert option in message and re.search(re.escape(str(value)), message), message


def test_fco_at_another_mass_keeps_that_masss_lap():
    """With ``mass`` the FCO keeps the speed profile of the lap at that mass: its lap time
    is the KERS car's lap without KERS at the same total mass."""
    car = base_car()
    tr = track("two-straights")
    heavy = car.total_mass + 40.0
    result = FCOProblem(car, tr, mass=heavy, energy_step=20e3, power_levels=5).solve()
    lap = hl.simulate_lap(car, tr, kers="E2", mass=heavy)
    assert result.lap_time == pytest.approx(lap.baseline.lap_time, rel=1e-12)
    assert result.lap_time > FCOProblem(car, tr, energy_step=20e3, power_levels=5).solve().lap_time


# =========================================================================== 6. success

def test_unreachable_charge_sustaining_gives_an_unsuccessful_result(caplog):
    """An M1 flywheel that starts full cannot end the lap full: nothing lifts a flywheel
    above full, and over the segments after the last braking one before the line it only
    spins down. So a charge-sustaining FCO from a full flywheel has no feasible policy:
    ``solve`` returns a result with ``success`` and ``feasible`` False that says why, once,
    as a warning on the ``hybridlap`` logger, and ``raise_if_infeasible`` raises. The same
    problem without charge sustaining is a success."""
    options = {"kers": "M1", "initial_soc": 1.0, "energy_step": 20e3, "power_levels": 3}
    problem = FCOProblem(base_car(), track("two-straights"), charge_sustaining=True, **options)
    kind = problem.segments.kind
    assert np.flatnonzero(kind == KIND_BRAKING)[-1] < kind.size - 1   # (the premise)
    with caplog.at_level(logging.WARNING, logger="hybridlap"):
        result = problem.solve()
    assert result.success is False and result.feasible is False
    assert "charge-sustaining" in result.message
    warned = [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]
    assert warned == [result.message]
    assert result.state_of_charge[-1] < result.state_of_charge[0]
    with pytest.raises(hl.InfeasibleError, match="charge-sustaining"):
        result.raise_if_infeasible()
    free = FCOProblem(base_car(), track("two-straights"), **options).solve()
    assert free.success and free.feasible and free.message == ""
    assert free.raise_if_infeasible() is free


@pytest.mark.parametrize("bias, success", [(1e-6, False), (1e-11, True)])
def test_fuel_check_disagreement_gives_an_unsuccessful_result(monkeypatch, caplog, bias,
                                                              success):
    """``solve`` re-evaluates the DP's policy on the lap channels; a re-evaluated fuel that
    differs from the DP's own account by more than ``FUEL_CHECK_RTOL`` (1e-9 of it) makes
    the result unsuccessful, with a warning. Forced here by biasing the channel fuel
    (the DP is untouched): 1 ppm is caught, 1e-11 is within the tolerance."""
    from hybridlap.optimisers import fco as fco_module

    problem = FCOProblem(base_car(), track("two-straights"), energy_step=20e3, power_levels=3)
    assert problem.solve().success
    real = fco_module.lap_channels

    def biased(*args):
        lap_time, fuel = real(*args)
        return lap_time, fuel * (1.0 + bias)

    monkeypatch.setattr(fco_module, "lap_channels", biased)
    with caplog.at_level(logging.WARNING, logger="hybridlap"):
        result = problem.solve()
    assert result.feasible
    assert result.success is success
    warned = [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]
    if success:
        assert result.message == "" and warned == []
    else:
        assert result.message.startswith("FCO: re-evaluated fuel") and warned == [result.message]
        assert result.raise_if_infeasible() is result     # feasible: a warning, not an error
