"""The energy-management optimiser (hybridlap.optimisers.energy): proofs and checks.

* the programme equals exhaustive enumeration, on random tables with every rule it
  keeps (store window, released and recovered limits, braking harvest cut at a full
  store) and on the candidate tables of real laps;
* the optimum is never slower than any per-segment plan of a brute force over blocks
  of traction segments (deploy, nothing or harvest in each);
* with fia-2009 it gives the exact LTO's lap;
* the rule limits, the store window and the machine ratings hold at every segment of
  its laps (the checks of test_store_window);
* ``hybridlap lto --mode`` gives the summary fields, and ``hybridlap lap --plan`` replays
  its plan to the same lap time (1e-9 s).
"""

from __future__ import annotations

import contextlib
import io
import itertools
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hybridlap as hl
from hybridlap import cli
from hybridlap.kers.plan import power_plan, read_power_csv
from hybridlap.optimisers.energy import EnergyProblem
from hybridlap.optimisers.energy_kernel import allocate_energy
from hybridlap.optimisers.lto import LTOProblem
from hybridlap.solver.records import MODE_TRACTION

from helpers import DATABASE
from test_store_window import check

def run_cli(argv: list[str]) -> SimpleNamespace:
    """``hybridlap`` in-process: its exit status, stdout and stderr."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = cli.main(argv)
        except SystemExit as exc:
            status = exc.code
    return SimpleNamespace(returncode=status, stdout=out.getvalue(), stderr=err.getvalue())


SMALL = dict(unit=400e3, state_unit=200e3, clip_points=2, lift_points=1)
"""A coarse grid, so that the candidate tables can be enumerated."""


def enumerate_best(times, moves, limits, start, final):
    """The fastest sequence of candidates by trying them all, with the programme's
    rules written out independently: (time, end level)."""
    S, Q, R = (int(x) for x in limits)
    best, where = math.inf, -1
    options = [np.flatnonzero(np.isfinite(times[p])) for p in range(times.shape[0])]
    for combo in itertools.product(*options):
        s, q, r, t = start, 0, 0, 0.0
        ok = True
        for p, c in enumerate(combo):
            ds, lo, hi, qd, rd, drive = (int(x) for x in moves[p, c])
            if s + lo < 0 or (Q > 1 and q + qd > Q - 1):
                ok = False
                break
            q = q + qd if Q > 1 else 0
            s2, r2 = s + ds, (r + rd if R > 1 else 0)
            if drive:
                if s + hi > S - 1 or s2 > S - 1 or r2 > R - 1:
                    ok = False
                    break
            else:
                spill = max(0, s2 - (S - 1))
                s2 -= spill
                if R > 1:
                    r2 -= spill
                    if r2 > R - 1:
                        s2 -= r2 - (R - 1)
                        r2 = R - 1
                if s2 < 0:
                    ok = False
                    break
            s, r, t = s2, r2, t + times[p, c]
        if ok and (final < 0 or s == final) and t < best:
            best, where = t, s
    return best, where


@st.composite
def tables(draw):
    parts = draw(st.integers(1, 4))
    count = draw(st.integers(1, 5))
    S, Q, R = draw(st.integers(2, 7)), draw(st.sampled_from([1, 3, 6])), draw(
        st.sampled_from([1, 4, 8]))
    times = np.array(draw(st.lists(st.floats(0.5, 3.0), min_size=parts * count,
                                   max_size=parts * count))).reshape(parts, count)
    times[np.array(draw(st.lists(st.booleans(), min_size=parts * count,
                                 max_size=parts * count))).reshape(parts, count)
          & (np.arange(count) > 0)] = np.inf
    moves = np.zeros((parts, count, 6), dtype=np.int64)
    for p in range(parts):
        for c in range(count):
            ds = draw(st.integers(-S, S))
            lo = min(0, ds, -draw(st.integers(0, S)))
            hi = max(0, ds, draw(st.integers(0, 2)))
            moves[p, c] = (ds, lo, hi, draw(st.integers(0, max(1, Q))),
                           draw(st.integers(0, max(1, R))), draw(st.integers(0, 1)))
    start = draw(st.integers(0, S - 1))
    final = draw(st.sampled_from([-1, start, draw(st.integers(0, S - 1))]))
    return times, moves, np.array([S, Q, R], dtype=np.int64), start, final


@settings(max_examples=300, derandomize=True, database=None, deadline=None)
@given(tables())
def test_programme_equals_enumeration_on_random_tables(case):
    times, moves, limits, start, final = case
    choice = np.zeros((times.shape[0], 2), dtype=np.int64)
    t, end = allocate_energy(times, moves, limits, start, final, choice, False)
    expected, _ = enumerate_best(times, moves, limits, start, final)
    if math.isinf(expected):
        assert end == -1 and math.isinf(t)
        return
    assert t == pytest.approx(expected, abs=1e-12)
    # the choice it reports is a sequence with that time
    picked = sum(times[p, choice[p, 0]] for p in range(times.shape[0]))
    assert picked == pytest.approx(t, abs=1e-12)


@pytest.fixture(scope="module")
def car26():
    return hl.load_car("f1-2026")


@pytest.mark.parametrize("track_name", ["kers-oval", "kers-hill"])
@pytest.mark.parametrize("mode", ["qualifying", "sustaining"])
def test_programme_equals_enumeration_on_real_candidates(car26, track_name, mode):
    tr = hl.load_track(track_name)
    p = EnergyProblem(car26, tr, mode=mode, **SMALL)
    c, _ = p.candidates()
    times, moves = p.moves(c)
    levels = range(0, int(p.limits[0]), 4) if mode == "sustaining" else [p.level(1.0)]
    for layout in p.layouts:
        for s0 in levels:
            choice = np.zeros((layout.size, 2), dtype=np.int64)
            final = s0 if mode == "sustaining" else -1
            t, _ = allocate_energy(times[layout], moves[layout], p.limits, s0, final, choice,
                                   False)
            expected, _ = enumerate_best(times[layout], moves[layout], p.limits, s0, final)
            assert t == pytest.approx(expected, abs=1e-12) or (math.isinf(t)
                                                              and math.isinf(expected))


def block_plans(base, blocks: int):
    """Every plan that asks, in each of ``blocks`` equal runs of the merged lap's traction
    segments, for full deployment, nothing or full harvesting while driving."""
    traction = np.flatnonzero(base.arrays.mode == MODE_TRACTION)
    groups = np.array_split(traction, blocks)
    n = base.arrays.mode.shape[0]
    for levels in itertools.product((np.inf, 0.0, -np.inf), repeat=blocks):
        request = np.zeros(n)
        for g, level in zip(groups, levels):
            request[g] = level
        yield power_plan(request, "block plan")


@pytest.mark.parametrize("track_name", ["kers-oval", "kers-hill"])
def test_qualifying_optimum_beats_every_block_plan(car26, track_name):
    tr = hl.load_track(track_name)
    result = EnergyProblem(car26, tr, mode="qualifying").solve()
    base = hl.simulate_lap(car26, tr, kers="none")
    fastest = math.inf
    for plan in block_plans(base, 6):
        lap = hl.simulate_lap(car26, tr, plan=plan, initial_soc=1.0)
        fastest = min(fastest, lap.lap_time)
    assert result.lap_time <= fastest + 1e-9, (result.lap_time, fastest)


RACELINES = DATABASE / "racelines"


@pytest.mark.skipif(not (RACELINES / "Catalunya.csv").exists(),
                    reason="racetrack database not found")
def test_fia_2009_gives_the_exact_lto_lap():
    car = hl.load_car("f1-2009")
    tr = hl.load_track(RACELINES / "Catalunya.csv")
    lto = LTOProblem(car, tr, kers="E2", rules="fia-2009", resolution=5e3).solve("exact")
    energy = EnergyProblem(car, tr, kers="E2", rules="fia-2009", unit=5e3, state_unit=5e3,
                           clip_points=0, lift_points=0, harvest_spare=False).solve()
    assert abs(energy.lap_time - lto.lap_time) <= 1e-3
    # with harvesting offered too it is no slower
    offered = EnergyProblem(car, tr, kers="E2", rules="fia-2009", unit=5e3, state_unit=5e3,
                            clip_points=2, lift_points=1).solve()
    assert offered.lap_time <= lto.lap_time + 1e-3


CASES = [("f1-2026", None, None, "kers-oval", 1.0), ("f1-2026", None, None, "kers-hill", 0.6),
         ("f1-2019", None, None, "kers-oval", 0.8), ("f1-2026", None, None, "Spielberg", 0.3),
         ("f1-2019", None, None, "Monza", 0.5)]


@pytest.mark.parametrize("mode", ["qualifying", "sustaining"])
@pytest.mark.parametrize("car_name,kers,rules,track_name,soc", CASES)
def test_rule_limits_hold_at_every_segment(car_name, kers, rules, track_name, soc, mode):
    if track_name[0].isupper():
        path = RACELINES / f"{track_name}.csv"
        if not path.exists():
            pytest.skip("racetrack database not found")
        tr = hl.load_track(path, step=4.0)
    else:
        tr = hl.load_track(track_name)
    result = EnergyProblem(hl.load_car(car_name), tr, kers=kers, rules=rules, mode=mode,
                           soc_start=soc).solve()
    assert check(result.lap) == []
    if mode == "sustaining":
        # where every budget is saturated, a surplus of less than a grid unit is left
        surplus = result.soc_end_j - result.soc_start_j
        assert -1.0 <= surplus <= result.problem.state_unit
    else:
        assert result.soc_start_j == pytest.approx(soc * result.problem.window, abs=1e-6)


def test_cli_mode_summary_and_plan_replay(tmp_path):
    out = tmp_path / "e"
    proc = run_cli(["lto", "--car", "f1-2026", "--track", "kers-oval", "--mode", "sustaining",
                    "--out", str(out), "--json", "--no-plots"])
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    for key in ("lap_time_s", "deployed_mj", "harvested_mj", "harvested_by_mode_mj",
                "superclip_m", "lift_coast_m", "soc_start_mj", "soc_end_mj",
                "marginal_s_per_mj", "runtime_s"):
        assert key in summary
    assert summary["soc_end_mj"] == pytest.approx(summary["soc_start_mj"], abs=1e-3)
    replay = run_cli(["lap", "--car", "f1-2026", "--track", "kers-oval", "--plan",
                      str(out / "plan.csv"), "--initial-soc", repr(summary["initial_soc"]),
                      "--out", str(tmp_path / "lap"), "--json", "--no-plots"])
    assert replay.returncode == 0, replay.stderr
    lap = json.loads(replay.stdout)
    tr = hl.load_track("kers-oval")
    again = hl.simulate_lap(hl.load_car("f1-2026"), tr,
                            plan=read_power_csv(out / "plan.csv", tr.distance),
                            initial_soc=summary["initial_soc"])
    assert abs(again.lap_time - summary["lap_time_s"]) <= 1e-6      # the summary rounds to 1 us
    assert abs(lap["lap_time_s"] - round(again.lap_time, 4)) <= 1e-9 or \
        abs(lap["lap_time_s"] - again.lap_time) <= 1e-9


def test_plan_csv_budget_columns_round_trip(car26, tmp_path):
    tr = hl.load_track("kers-oval")
    result = EnergyProblem(car26, tr, mode="qualifying", **SMALL).solve()
    path = result.write_plan(tmp_path / "plan.csv")
    back = read_power_csv(path, tr.distance)
    assert np.array_equal(back.request, result.plan.request)
    assert np.array_equal(back.budget_zone, result.plan.budget_zone)
    # the budgets with segments (a trailing budget without any is not written)
    used = np.unique(result.plan.budget_zone[result.plan.budget_zone >= 0])
    assert np.allclose(back.budget[used], result.plan.budget[used], rtol=1e-15, atol=0)
    assert back.skip_saturated == result.plan.skip_saturated
    lap = hl.simulate_lap(car26, tr, plan=back, initial_soc=result.soc_start)
    assert abs(lap.lap_time - result.lap_time) <= 1e-9


def test_bad_mode_is_one_line_exit_2(tmp_path):
    proc = run_cli(["lto", "--car", "f1-2026", "--track", "kers-oval", "--mode", "race",
                    "--out", str(tmp_path / "x")])
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "mode" in proc.stderr
    assert not (tmp_path / "x").exists()


def test_lap_table_rows_are_the_programme_and_the_stint_carries_the_store(car26):
    from hybridlap.optimisers.energy import energy_stint

    tr = hl.load_track("kers-oval")
    p = EnergyProblem(car26, tr, mode="qualifying", **SMALL)
    c, _ = p.candidates()
    table = p.lap_table(6, c)
    times, moves = p.moves(c)
    for i, energy in enumerate(table.levels):
        s0 = int(round(energy / p.state_unit))
        best = math.inf
        for layout in p.layouts:
            choice = np.zeros((layout.size, 2), dtype=np.int64)
            t, _ = allocate_energy(times[layout], moves[layout], p.limits, s0, -1, choice, False)
            best = min(best, t)
        # the programme ends on its own grid; the table only on its levels
        assert np.min(table.times[i]) >= best - 1e-12
    result, _ = energy_stint(car26, tr, 3, soc_start=0.5, sustain=True, levels=6, **SMALL)
    assert result.end_energy[-1] == result.start_energy[0]
    assert np.all(result.start_energy[1:] == result.end_energy[:-1])
    assert result.total_time == pytest.approx(float(np.sum(result.lap_times)), abs=1e-9)


def test_harvesting_the_engines_spare_force_costs_no_time(car26):
    """A deployment plan with ``harvest_spare``: where the engine alone saturates the rear
    tyres, the MGU-K takes the force they do not take; the lap is the same to the bit
    while the store stays inside its window, and the store gains that energy."""
    import dataclasses

    tr = hl.load_track("kers-hill")
    result = EnergyProblem(car26, tr, mode="qualifying", soc_start=0.2, **SMALL).solve()
    # a third of each budget, so that neither lap runs the store dry
    small = dataclasses.replace(result.plan, budget=result.plan.budget / 3)
    plain = dataclasses.replace(small, harvest_spare=False)
    spare = dataclasses.replace(small, harvest_spare=True)
    a = hl.simulate_lap(car26, tr, plan=plain, initial_soc=0.2)
    b = hl.simulate_lap(car26, tr, plan=spare, initial_soc=0.2)
    gained = b.energy_by_mode()["part_throttle"] - a.energy_by_mode()["part_throttle"]
    assert gained > 10e3                                  # it harvests [J at the wheels]
    assert np.min(a.kers.store_energy) > result.problem.energy_min
    assert np.all(np.asarray(b.kers.store_energy) >= np.asarray(a.kers.store_energy) - 1e-6)
    if np.max(b.kers.store_energy) < result.problem.energy_max - 1.0:
        assert b.lap_time == a.lap_time
