"""Tests of the lap-time optimiser (SAE 2008-01-2964, "Lap time optimization").

The optimiser is checked against independent searches rather than against
earlier outputs: the allocation dynamic programme against enumeration of every
allocation, the exact method against enumeration of every per-segment on/off
deployment on small constructed tracks (full KERS laps through
``LTOProblem.lap``) and against the brute force, and the paper's three
deployment findings against the simulator's own laps. Power and release are
recomputed from the lap arrays. Steps are coarse so that the file runs fast.
"""

from __future__ import annotations

import itertools
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hybridlap as hl
from helpers import DATABASE
from hybridlap.kers.plan import DeploymentPlan, power_plan
from hybridlap.optimisers import lto as lto_module
from hybridlap.optimisers.lto import LTOProblem, count_compositions
from hybridlap.optimisers.lto_kernel import allocate
from hybridlap.solver import records as L

PROPERTY = settings(max_examples=60, deadline=None, derandomize=True)
POWER_LIMIT = 60e3   # fia-2009 [W at the wheels]
RELEASE_LIMIT = 400e3  # fia-2009 [J at the wheels]


# --------------------------------------------------------------------------- inputs

def straight(length: float) -> str:
    return f'[[segment]]\ntype = "straight"\nlength_m = {length!r}\n'


def arc(radius: float, angle: float) -> str:
    return (f'[[segment]]\ntype = "arc"\nradius_m = {radius!r}\nangle_deg = {angle!r}\n'
            'direction = "left"\n')


def write_track(folder: Path, name: str, pieces: list[str]) -> Path:
    path = folder / f"{name}.toml"
    path.write_text(f'name = "{name}"\n' + "".join(pieces), encoding="utf-8")
    return path


def write_rules(folder: Path, power_kw: float = 60.0, release_kj: float = 400.0) -> str:
    """A rule set like fia-2009 (both limits at the wheels) with other limits."""
    path = folder / f"rules_{power_kw:g}kw_{release_kj:g}kj.toml"
    path.write_text(f'name = "test {power_kw:g} kW {release_kj:g} kJ"\n'
                    f"power_limit_kw = {float(power_kw)!r}\npower_point = \"wheels\"\n"
                    f"release_limit_kj = {float(release_kj)!r}\nrelease_point = \"wheels\"\n",
                    encoding="utf-8")
    return str(path)


# hairpin oval, the line on the braking straight: no traction zone is cut by it
HAIRPINS = [straight(40.0), arc(50.0, 180.0), straight(200.0), arc(50.0, 180.0),
            straight(160.0)]
# triangle, the line at the start of a straight: its traction zone is cut in two
TRIANGLE = 3 * [straight(150.0), arc(40.0, 120.0)]
# oval with two 600 m straights after 50 m hairpins (the line on the braking end)
OVAL = [straight(60.0), arc(50.0, 180.0), straight(600.0), arc(50.0, 180.0), straight(540.0)]


@pytest.fixture(autouse=True)
def fresh_brute_force_worker():
    """Work around the stale in-process brute-force cache (see
    :func:`test_serial_brute_force_on_a_second_track`), which otherwise crashes
    this process at the second track solved by brute force."""
    lto_module._WORKER.clear()
    yield
    lto_module._WORKER.clear()


@pytest.fixture(scope="module")
def problem(car):
    """Memoised ``LTOProblem`` of a built-in track: ``problem(name, step, **options)``."""
    cache: dict = {}

    def make(name: str, step: float, **options) -> LTOProblem:
        key = (name, step, tuple(sorted(options.items())))
        if key not in cache:
            cache[key] = LTOProblem(car, hl.load_track(name, step=step), workers=1, **options)
        return cache[key]
    return make


def zone_rows(p: LTOProblem) -> list[tuple[int, int, int]]:
    """(number, start segment, end segment) of each planning zone."""
    zt = p.zone_table
    return [(int(z), int(s), int(e)) for z, s, e in
            zip(zt["zone"], zt["start_index"], zt["end_index"])]


def zone_at(p: LTOProblem, distance: float) -> int:
    """Number of the planning zone that covers the lap distance [m]."""
    i = int(distance / p.track.step)
    for z, s, e in zone_rows(p):
        if s <= i < e or (e <= s and (i >= s or i < e)):
            return z
    raise AssertionError(f"no traction zone at {distance} m")


def one_line(exc: pytest.ExceptionInfo) -> str:
    text = str(exc.value)
    assert "\n" not in text
    return text


# --------------------------------------------------------------------------- 1. allocation

@st.composite
def gain_tables(draw):
    zones = draw(st.integers(1, 4))
    units = draw(st.integers(0, 6))
    value = st.one_of(st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False),
                      st.integers(-3, 3).map(float))      # integers make ties
    gain = np.array([[draw(value) for _ in range(units + 1)] for _ in range(zones)])
    total = draw(st.integers(0, 8))                      # may exceed the table's units
    return gain, total


@PROPERTY
@given(gain_tables())
def test_allocation_dp_equals_enumeration_of_every_allocation(case):
    """``allocate`` returns the best of all allocations e_z <= U with sum <= total,
    to the last bit, and the units it returns achieve that value."""
    gain, total = case
    nz, umax = gain.shape[0], gain.shape[1] - 1
    best = -math.inf
    for units in itertools.product(range(min(umax, total) + 1), repeat=nz):
        if sum(units) <= total:
            s = 0.0
            for z, u in enumerate(units):
                s += gain[z, u]
            best = max(best, s)
    out = np.full(nz, -1, dtype=np.int64)
    value = allocate(gain, total, out)
    assert value == best
    assert out.min() >= 0 and out.max() <= umax and out.sum() <= total
    s = 0.0
    for z, u in enumerate(out):
        s += gain[z, u]
    assert s == value


# --------------------------------------------------------------------------- 2. exact vs all plans

def grid_tolerance(result) -> float:
    """What the exact method's energy grid can cost [s].

    Rounding each zone's energy of the continuous optimum down to the grid
    loses at most one grid unit per zone, worth at most that zone's largest
    one-unit time saving on its own curve; summed over the zones.
    """
    times = result.zone_curves[0]
    if times.shape[1] < 2:
        return 0.0
    return float(np.sum(np.max(np.maximum(times[:, :-1] - times[:, 1:], 0.0), axis=1)))


@pytest.mark.parametrize("layout", ["hairpins", "triangle"])
def test_exact_not_slower_than_every_on_off_deployment(car, tmp_path, layout):
    """Exhaustive search over per-segment on/off deployment at maximum power.

    Small tracks at a 40 m step, so that 2^k plans over the k traction
    segments are feasible, with a 60 kJ release limit so that energy is
    scarce (a segment at 60 kW uses up to ~50 kJ). Each plan asks for
    unlimited power on its "on" segments and nothing elsewhere; the kernel
    deploys at the maximum the rules, machine and tyres allow until the lap's
    release is spent. The exact method (100 J grid) must be at least as fast
    as the best of them, within :func:`grid_tolerance`.

    On ``triangle`` the line cuts a traction zone, and the best on/off plan
    deploys only on the first segment after the line, which holds an upshift
    while the engine alone saturates the rear tyres: there the E2 machine, on
    the gearbox output, fills the upshift's torque gap. The exact method's
    tyre-aware deployment fills such gaps too (and only them in a saturated
    segment), so it must find at least that gain.
    """
    pieces = {"hairpins": HAIRPINS, "triangle": TRIANGLE}[layout]
    track = hl.load_track(write_track(tmp_path, layout, pieces), step=40.0)
    p = LTOProblem(car, track, rules=write_rules(tmp_path, release_kj=60.0), resolution=100.0,
                   workers=1)
    n = track.n_segments
    rows = zone_rows(p)
    cut = rows[0][2] <= rows[0][1]          # zone 1 runs over the line
    assert cut == (layout == "triangle")
    segments = np.flatnonzero(p.base.mode != L.MODE_BRAKING)
    k = segments.size
    assert 10 <= k <= 16
    best_time, best_on, best_released = math.inf, None, 0.0
    for mask in range(1 << k):
        on = segments[[(mask >> j) & 1 == 1 for j in range(k)]]
        request = np.zeros(n)
        request[on] = np.inf
        lap, ka = p.lap(power_plan(request))
        assert ka.released <= 60e3 * (1 + 1e-12)
        if lap.lap_time < best_time:
            best_time, best_on, best_released = lap.lap_time, on, ka.released
    assert best_time < p.base.lap_time          # KERS does save time here
    exact = p.solve("exact")
    tol = grid_tolerance(exact) + 1e-9
    assert exact.lap_time <= best_time + tol, (
        f"{layout}: exact {exact.lap_time:.6f} s (released {exact.kers.released:.0f} J) is "
        f"{exact.lap_time - best_time:.6f} s slower than the best on/off plan "
        f"{best_time:.6f} s (segments {best_on.tolist()}, {best_released:.0f} J); "
        f"no KERS {p.base.lap_time:.6f} s; tolerance {tol:.2e} s")


def test_exact_not_beaten_by_moving_energy_into_an_upshift(problem):
    """Hybridlap Park at 2 m: the exact plan, plus deployment in one segment where
    the lap without KERS upshifts, paid for by the zone with the most energy.

    Each such plan is a feasible deployment of the same lap energy, and the
    energy moved is rounded up to whole 100 J grid units, so every zone's
    energy stays on the exact method's grid: the exact optimum must not be
    slower than any of them by more than the 1 µs to which the method itself
    checks its curves against the lap. The candidates are the segments of the
    1st-to-2nd upshifts after the slow corners, where E2 fills the shift's
    torque gap while the engine alone saturates the rear tyres; the exact
    method's tyre-aware deployment fills those gaps itself.
    """
    p = problem("hybridlap-park", 2.0, resolution=100.0)
    exact = p.solve("exact")
    _, ka = p.lap(exact.plan, smart=True)
    deployed = ka.kers_force > 0.0
    base = p.base
    n = p.track.n_segments
    upshift = np.zeros(n, dtype=bool)
    upshift[:-1] = (base.gear[1:] > base.gear[:-1]) & (base.mode[:-1] == L.MODE_TRACTION)
    donor = int(np.argmax(exact.plan.budget))
    tol = 1e-6
    worst = (0.0, None)
    for s in np.flatnonzero(upshift & ~deployed & (exact.plan.budget_zone >= 0)):
        alone = np.zeros(n)
        alone[s] = np.inf
        energy = math.ceil(p.lap(power_plan(alone))[1].released / p.resolution) * p.resolution
        request = np.where(deployed, np.inf, 0.0)
        request[s] = np.inf
        budget = exact.plan.budget.copy()
        budget[exact.plan.budget_zone[s]] += energy
        budget[donor] -= energy
        lap, k2 = p.lap(DeploymentPlan(request, exact.plan.budget_zone, budget, "moved"))
        assert k2.released <= RELEASE_LIMIT * (1 + 1e-12)
        if exact.lap_time - lap.lap_time > worst[0]:
            worst = (exact.lap_time - lap.lap_time, (int(s), lap.lap_time, energy))
    assert worst[0] <= tol, (
        f"exact {exact.lap_time:.6f} s; moving {worst[1][2]:.0f} J into the upshift segment "
        f"{worst[1][0]} gives {worst[1][1]:.6f} s ({worst[0] * 1e3:.2f} ms faster; tolerance "
        f"{tol:.0e} s)")


def test_e1_torque_is_interrupted_by_an_upshift(problem):
    """E1 sits on the engine side of the gearbox: shifts interrupt its torque
    (hybridlap.kers.model). In a segment where the lap without KERS upshifts
    while the engine alone saturates the rear tyres, E1 can add nothing
    before the shift (the tyres are saturated) and nothing during it (its
    torque is cut with the engine's), so deploying there alone must not make
    the lap faster. The kernel removes only the engine's share of the force at
    an upshift inside a segment, so E1 fills the gap like E2. The 0.1 ms
    allowed is for the segment-averaged forces around the shift point; the
    physics gives no gain.
    """
    p = problem("two-straights", 2.0, kers="E1")
    base = p.base
    n = p.track.n_segments
    # (saturated on both sides of the shift: the segment splits at the shift point,
    # and in the higher gear after the cut the tyres may have room again)
    saturated = base.force < base.engine_force_available
    saturated_upshift = np.flatnonzero((base.gear[1:] > base.gear[:-1])
                                       & (base.mode[:-1] == L.MODE_TRACTION)
                                       & saturated[:-1] & saturated[1:])
    assert saturated_upshift.size
    gains = []
    for s in saturated_upshift:
        request = np.zeros(n)
        request[s] = np.inf
        lap, ka = p.lap(power_plan(request))
        gains.append((base.lap_time - lap.lap_time, int(s), ka.released))
    gain, s, released = max(gains)
    assert gain <= 1e-4, (f"E1 deploying {released:.0f} J only in upshift segment {s} saves "
                          f"{gain * 1e3:.3f} ms")


# --------------------------------------------------------------------------- 3. vs brute force

MONZA = DATABASE / "racelines" / "Monza.csv"


@pytest.mark.parametrize("name,step,zones", [
    ("hybridlap-park", 2.0, 4), ("two-straights", 2.0, 3),
    pytest.param(str(MONZA), 5.0, 3, marks=pytest.mark.skipif(
        not MONZA.is_file(), reason="racetrack-database folder absent"), id="Monza")])
def test_exact_never_slower_than_brute_force(problem, name, step, zones):
    """Same discretisation: the brute force's 25 % shares are whole multiples of
    the exact method's 1 kJ grid."""
    p = problem(name, step, zones=zones, energy_unit=0.25)
    brute = p.solve("brute-force")
    exact = p.solve("exact")
    assert exact.lap_time <= brute.lap_time + 1e-9, (exact.lap_time, brute.lap_time)
    assert brute.lap_time < p.base.lap_time


@pytest.mark.parametrize("name,step", [
    ("hybridlap-park", 2.0),
    pytest.param(str(MONZA), 1.0, marks=pytest.mark.skipif(
        not MONZA.is_file(), reason="racetrack-database folder absent"), id="Monza")])
def test_the_exact_plan_replays_its_lap(car, problem, name, step):
    """simulate_lap(plan=lto.plan) gives the LTO's lap to 1e-9 s: the plan carries the
    within-zone choice (no deployment where the engine alone saturates the tyres) that
    the optimiser's check lap used. (It gave 1:24.006 for the LTO's 1:23.855 at Monza.)"""
    p = problem(name, step)
    exact = p.solve("exact")
    assert exact.plan.skip_saturated
    replay = hl.simulate_lap(car, p.track, kers="E2", rules="fia-2009", plan=exact.plan)
    assert replay.lap_time == pytest.approx(exact.lap_time, abs=1e-9)
    assert replay.kers.released == pytest.approx(exact.kers.released, rel=1e-12)


# --------------------------------------------------------------------------- 4. the paper's findings

def test_activate_from_the_first_point_where_energy_buys_time(car, tmp_path):
    """Finding (a): activate at the start of the traction zone.

    On an oval with two 600 m straights after 50 m hairpins, 50 % of the
    energy per zone. The simulator's traction zone starts at the hairpin
    entry: the car then runs on the cornering limit through the arc and
    leaves it with the engine alone saturating the rear tyres, and energy
    deployed there only replaces engine force. So deploying from the zone
    start is slower than from the first segment at full throttle (engine
    force not limited by the tyres), and from there on the paper's finding
    holds: every later start (2-320 m) is slower. The exact method's
    ``smart`` deployment from the zone start is at least as fast as a plain
    deployment from that first point (it also fills upshift torque cuts
    inside saturated segments before it).
    """
    track = hl.load_track(write_track(tmp_path, "oval", OVAL), step=2.0)
    p = LTOProblem(car, track, workers=1)
    n = track.n_segments
    half = p.shares_plan([1, 2], [0.5, 0.5])
    base = p.base
    firsts = []
    for _, s, e in zone_rows(p):
        full = np.flatnonzero(np.isclose(base.force[s:e], base.engine_force_available[s:e],
                                         rtol=1e-9, atol=0.0))
        firsts.append((s, s + int(full[0]), e))
    assert all(f - s >= 50 for s, f, _ in firsts)     # ~100 m and more of useless start

    def from_offset(d: int) -> float:
        request = np.zeros(n)
        for s, f, e in firsts:
            request[max(f + d, s):e] = np.inf
        lap, ka = p.lap(DeploymentPlan(request, half.budget_zone, half.budget, f"{d}"))
        return lap.lap_time

    at_first = from_offset(0)
    at_zone_start = p.lap(half)[0].lap_time
    assert at_zone_start > at_first + 1e-3
    smart = p.lap(half, smart=True)[0].lap_time
    assert smart <= at_first + 1e-9
    later = {d * 2.0: from_offset(d) for d in (1, 2, 3, 4, 5, 8, 10, 15, 20, 40, 80, 160)}
    # a few metres after the first full-throttle segment the rear tyres may still be
    # close to their limit (the deployment is then partly lost): the exact method's
    # smart deployment beats every start, and every start 20 m or more later is slower
    assert min(later.values()) >= smart - 1e-9, (smart, later)
    assert min(t for d, t in later.items() if d >= 20.0) >= at_first, (at_first, later)
    times = [later[d] for d in (20.0, 40.0, 80.0, 160.0, 320.0)]
    assert all(b > a for a, b in zip(times, times[1:]))


def test_release_at_maximum_power(problem, tmp_path):
    """Finding (b): a lower power cap never gives a faster lap, for the same plan
    with smart deployment and for the exact method's optimum.

    With the paper's plain deployment (from the zone start until its share is
    spent) the simulator refutes it when a zone starts where the engine
    alone saturates the tyres: there KERS energy only replaces engine force,
    and a higher cap spends more of it there. On two-straights, half the
    energy on each straight, 60 kW releases the same 400 kJ as 40 kW and is
    slower.
    """
    laps = {}
    for kw in (20.0, 40.0, 60.0):
        p = problem("two-straights", 2.0, rules=write_rules(tmp_path, power_kw=kw))
        main, back = zone_at(p, 100.0), zone_at(p, 1200.0)
        plan = p.shares_plan([main, back], [0.5, 0.5])
        plain, kp = p.lap(plan)
        smart, ks = p.lap(plan, smart=True)
        worst = np.max(np.maximum(ks.kers_force, 0.0) * 0.5 * (smart.speed[:-1] + smart.speed[1:]))
        assert worst <= kw * 1e3 * (1 + 1e-9)
        laps[kw] = (plain.lap_time, kp.released, smart.lap_time, p.solve("exact").lap_time)
    for low, high in ((20.0, 40.0), (40.0, 60.0)):
        assert laps[low][2] >= laps[high][2], laps     # smart
        assert laps[low][3] >= laps[high][3], laps     # exact
    assert laps[40.0][1] == pytest.approx(RELEASE_LIMIT) == laps[60.0][1]
    assert laps[60.0][0] > laps[40.0][0], laps         # plain: refuted


def test_prefer_the_zone_after_the_slower_corner(problem):
    """Finding (c): on two-straights (equal straights after a R 40 m and a
    R 120 m turn) all the energy on the straight after the slow turn beats
    all of it on the one after the fast turn, deployed as the exact method
    does (smart: where it buys speed). Deployed plainly from the zone start,
    much of it goes into the slow turn's exit, where the rear tyres are at
    their limit (finding (a)), and the fast turn's straight wins."""
    p = problem("two-straights", 2.0)
    main, back = zone_at(p, 100.0), zone_at(p, 1200.0)
    entry = p.zone_table.set_index("zone")["entry_speed"]
    assert entry[back] < entry[main] - 20.0
    t_back = p.lap(p.shares_plan([back], [1.0]), smart=True)[0].lap_time
    t_main = p.lap(p.shares_plan([main], [1.0]), smart=True)[0].lap_time
    assert t_back < t_main, (t_back, t_main)
    plain = p.lap(p.shares_plan([back], [1.0]))[0].lap_time
    assert t_back < plain - 1e-3        # the plain deployment wastes part of it


# --------------------------------------------------------------------------- 5. rules and store

@pytest.mark.parametrize("name", ["hybridlap-park", "two-straights"])
def test_rules_and_store_respected(problem, name):
    p = problem(name, 2.0, zones=3, energy_unit=0.25)
    store = p.layout.store
    e_min = 0.5 * store.capacitance_f * store.voltage_min_v ** 2
    e_max = 0.5 * store.capacitance_f * store.voltage_max_v ** 2
    for method, smart in (("exact", True), ("brute-force", False)):
        result = p.solve(method)
        lap, ka = p.lap(result.plan, smart=smart)
        assert lap.lap_time == result.lap_time
        deploy = np.maximum(ka.kers_force, 0.0)
        assert ka.released <= RELEASE_LIMIT * (1 + 1e-12)
        assert np.sum(deploy) * p.track.step <= RELEASE_LIMIT * (1 + 1e-9)
        power = deploy * 0.5 * (lap.speed[:-1] + lap.speed[1:])
        assert power.max() <= POWER_LIMIT * (1 + 1e-9), (method, power.max())
        assert ka.store_energy.min() >= e_min * (1 - 1e-9)
        assert ka.store_energy.max() <= e_max * (1 + 1e-9)
        assert result.gain == pytest.approx(result.lap_time_no_kers - result.lap_time)
        assert result.zone_table["kers_energy_j"].sum() <= RELEASE_LIMIT * (1 + 1e-9)


def test_zone_table_numbering_and_the_cut_zone(problem):
    """Zones numbered from 1 in lap order from the line; two-straights starts on its
    main straight, so that straight is one zone, zone 1, from before the line to after
    it (hybridlap.zone_numbering)."""
    p = problem("two-straights", 2.0)
    rows = zone_rows(p)
    n = p.track.n_segments
    assert [z for z, _, _ in rows] == list(range(1, len(rows) + 1))
    assert rows[0][2] < rows[0][1]                       # over the line
    assert all(s < e for _, s, e in rows[1:])
    assert rows[0][2] <= rows[1][1]
    assert all(a[2] <= b[1] for a, b in zip(rows[1:], rows[2:]))
    assert rows[-1][2] <= rows[0][1] < n
    assert zone_at(p, 0.0) == 1 and zone_at(p, p.track.length - 1.0) == 1


# --------------------------------------------------------------------------- 6. bad options

@pytest.mark.parametrize("option,value", [("zones", 0), ("zones", -2), ("zones", 2.5),
                                          ("energy_unit", 0.3), ("energy_unit", 0.0),
                                          ("energy_unit", 1.5), ("resolution", 0.0),
                                          ("resolution", -1e3), ("resolution", math.nan)])
def test_bad_options(car, option, value):
    track = hl.load_track("two-straights", step=5.0)
    with pytest.raises(hl.ConfigError) as exc:
        LTOProblem(car, track, workers=1, **{option: value})
    text = one_line(exc)
    assert re.search(rf"\b{option}\b", text) and str(value) in text, text


def test_unknown_method(problem):
    with pytest.raises(hl.ConfigError) as exc:
        problem("two-straights", 5.0).solve("genetic")
    text = one_line(exc)
    assert "method" in text and "genetic" in text


# --------------------------------------------------------------------------- 7. counting

def test_brute_force_counts_laps(problem):
    assert count_compositions(10, 8) == math.comb(17, 7) == 19448
    p = problem("two-straights", 5.0, zones=3, energy_unit=0.25)
    result = p.solve("brute-force")
    assert result.laps_simulated == math.comb(6, 2) + 1 == 16
    assert sum(result.zone_energy) == pytest.approx(RELEASE_LIMIT)


SECOND_TRACK = """
import hybridlap as hl
from hybridlap.optimisers.lto import LTOProblem
car = hl.load_car("f1-2009")
for name in ("hybridlap-park", "two-straights"):
    p = LTOProblem(car, hl.load_track(name, step=5.0), zones=3, energy_unit=0.25, workers=1)
    r = p.solve("brute-force")
    print(name, repr(r.lap_time), list(r.plan.shares), flush=True)
"""


def test_serial_brute_force_on_a_second_track(problem):
    """Two brute-force solves with ``workers=1`` in one process, on different
    tracks, must give each track's own result.

    ``_evaluate_batch`` keeps its scratch arrays and the road factors in the
    module-level ``_WORKER`` dict from the first problem it ran and reuses
    them for every later problem in the process, so the second track is
    simulated on the first track's road (here out of bounds: a crash).
    """
    expected = []
    for name in ("hybridlap-park", "two-straights"):
        lto_module._WORKER.clear()
        r = problem(name, 5.0, zones=3, energy_unit=0.25).solve("brute-force")
        expected.append(f"{name} {r.lap_time!r} {list(r.plan.shares)}")
    run = subprocess.run([sys.executable, "-c", SECOND_TRACK], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, (f"exit {run.returncode}; stdout {run.stdout!r}; "
                                 f"stderr ends {run.stderr[-300:]!r}")
    assert run.stdout.split("\n")[:2] == expected


def test_lto_at_another_mass(car):
    """A heavier car laps slower and KERS still helps it (the race's lap table needs this)."""
    tr = hl.load_track("two-straights", step=5.0)
    light = LTOProblem(car, tr, workers=1).solve("exact")
    heavy = LTOProblem(car, tr, workers=1, mass=car.total_mass + 40.0).solve("exact")
    assert heavy.lap_time_no_kers > light.lap_time_no_kers
    assert heavy.lap_time < heavy.lap_time_no_kers
    with pytest.raises(hl.ConfigError):
        LTOProblem(car, tr, mass=-1.0)


# --------------------------------------------------------------------------- success

def test_exact_full_lap_check_flags_a_flywheel_whose_state_the_curves_miss(problem, caplog):
    """The exact method's zone curves run every zone from the store's initial energy. A
    supercapacitor (E2) deploys the same from any charge, and on Hybridlap Park the full lap
    with the allocation agrees with the curves' prediction: success. An M1 flywheel's power
    window and spin losses depend on its speed, which the curves leave at the start value:
    on the same lap the full lap differs from their prediction by milliseconds, so the
    optimality the decomposition promises is not certified: success False, with the two
    times in the message and a warning. The lap returned is still a lap of its plan."""
    e2 = problem("hybridlap-park", 5.0).solve("exact")
    assert e2.success and e2.message == ""
    assert abs(e2.lap_time - (e2.lap_time_no_kers - e2.predicted_gain)) <= (
        lto_module.CHECK_TOLERANCE)
    p = problem("hybridlap-park", 5.0, kers="M1")
    with caplog.at_level("WARNING", logger="hybridlap"):
        m1 = p.solve("exact")
    predicted = m1.lap_time_no_kers - m1.predicted_gain
    assert abs(m1.lap_time - predicted) > lto_module.CHECK_TOLERANCE
    assert m1.success is False
    assert "zone curves predicted" in m1.message and f"{m1.lap_time:.6f}" in m1.message
    assert [r.getMessage() for r in caplog.records if r.levelno >= 30] == [m1.message]
    assert p.lap(m1.plan, smart=True)[0].lap_time == m1.lap_time


def test_brute_force_with_no_finite_lap_is_unsuccessful(problem, monkeypatch):
    """When every split gives a non-finite lap time the brute force has nothing to keep:
    the result is the lap without deployment, with success False."""
    p = problem("two-straights", 5.0, zones=2, energy_unit=0.5)
    monkeypatch.setattr(lto_module, "kers_lap_time", lambda *args: math.inf)
    result = p.solve("brute-force")
    assert result.success is False and "finite lap time" in result.message
    assert result.zone_energy == [0.0, 0.0] and result.kers.released == 0.0


def test_brute_force_full_lap_check(problem, monkeypatch):
    """The brute force re-simulates its best split as a full KERS lap; that lap must take
    the time the batch kernel gave it. Unbiased they agree (success); a batch kernel 10 ms
    optimistic is caught (success False, both times in the message)."""
    p = problem("two-straights", 5.0, zones=2, energy_unit=0.5)
    honest = p.solve("brute-force")
    assert honest.success and honest.message == ""
    real = lto_module.kers_lap_time
    monkeypatch.setattr(lto_module, "kers_lap_time", lambda *args: real(*args) - 0.01)
    biased = p.solve("brute-force")
    assert biased.lap_time == honest.lap_time
    assert biased.success is False and "batch kernel" in biased.message
    assert f"{honest.lap_time - 0.01:.6f}" in biased.message
