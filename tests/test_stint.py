"""The stint DP (hybridlap.optimisers.stint): against exhaustive enumeration of every
level sequence on small random grids, free and fixed end, Overtake laps, the fuel mass
carried into the tables, the errors, and once end to end on the real lap kernel
(f1-2026 with mguk-2026 under fia-2026 on the KERS study oval)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import hybridlap as hl
from hybridlap.exceptions import ConfigError, InfeasibleError
from hybridlap.optimisers.plan_tables import PowerPlanTables
from hybridlap.optimisers.stint import LapTable, StintProblem, solve_stint


def random_tables(rng, laps, m, infeasible=0.25):
    """``laps`` random (m, m) tables [s] with a share of infeasible entries, on a 1 MJ grid."""
    levels = np.arange(m) * 1e6
    times = rng.uniform(30.0, 40.0, (laps, m, m))
    times[rng.random((laps, m, m)) < infeasible] = math.inf
    return levels, times


def enumerate_best(times, start, end=None):
    """The least total over every level sequence (brute force), and its path; inf, None
    when none is finite."""
    laps, m = times.shape[0], times.shape[1]
    best, best_path = math.inf, None
    for middle in itertools.product(range(m), repeat=laps - 1):
        for last in (range(m) if end is None else (end,)):
            path = (start, *middle, last)
            total = sum(times[k, path[k], path[k + 1]] for k in range(laps))
            if total < best:
                best, best_path = total, path
    return best, best_path


def per_lap(levels, times):
    """A provider that gives lap k its own table."""
    return lambda k, fuel, overtake: (levels, times[k])


CASES = [(laps, m, seed) for laps in (1, 2, 3, 4) for m in (2, 3, 5) for seed in range(6)]


@pytest.mark.parametrize("laps,m,seed", CASES)
@pytest.mark.parametrize("fixed_end", [False, True])
def test_dp_equals_enumeration(laps, m, seed, fixed_end):
    rng = np.random.default_rng(1000 * laps + 10 * m + seed)
    levels, times = random_tables(rng, laps, m)
    start = int(rng.integers(m))
    end = int(rng.integers(m)) if fixed_end else None
    best, path = enumerate_best(times, start, end)
    problem = StintProblem(laps, per_lap(levels, times), start_energy=levels[start],
                           end_energy=None if end is None else levels[end])
    if not math.isfinite(best):
        with pytest.raises(InfeasibleError, match="end_energy"):
            problem.solve()
        return
    result = problem.solve()
    assert result.total_time == pytest.approx(best, rel=0, abs=1e-9)
    # random continuous times: the optimum is unique, the DP's path is the enumeration's
    assert tuple(result.path) == path
    assert result.start_energy[0] == levels[start]
    if end is not None:
        assert result.end_energy[-1] == levels[end]
    np.testing.assert_array_equal(result.start_energy[1:], result.end_energy[:-1])
    k = np.arange(laps)
    np.testing.assert_array_equal(result.lap_times, times[k, result.path[:-1], result.path[1:]])


def test_enumeration_cases_are_mostly_feasible_and_some_not():
    """The random cases above test both branches: most have a finite optimum, some none."""
    finite = 0
    for laps, m, seed in CASES:
        rng = np.random.default_rng(1000 * laps + 10 * m + seed)
        levels, times = random_tables(rng, laps, m)
        start = int(rng.integers(m))
        end = int(rng.integers(m))
        finite += math.isfinite(enumerate_best(times, start, end)[0])
    assert len(CASES) // 2 < finite < len(CASES)


def test_free_end_is_the_best_fixed_end():
    rng = np.random.default_rng(7)
    levels, times = random_tables(rng, 5, 6, infeasible=0.1)
    provider = per_lap(levels, times)
    free = solve_stint(5, provider, levels[2])
    fixed = []
    for j in range(6):
        try:
            fixed.append(solve_stint(5, provider, levels[2], end_energy=levels[j]).total_time)
        except InfeasibleError:
            fixed.append(math.inf)
    assert free.total_time == pytest.approx(min(fixed), abs=1e-12)
    assert free.end_energy[-1] == levels[int(np.argmin(fixed))]


def test_linear_table_closed_form():
    """t(i, j) = a - b (e_i - e_j) [s], b > 0 (each joule spent saves b): every path costs
    N a - b (e_0 - e_N), so the free end empties the store and the fixed end costs exactly
    the closed form."""
    levels = np.linspace(0.0, 4e6, 9)
    a, b = 90.0, 0.25e-6
    times = a - b * (levels[:, None] - levels[None, :])
    free = solve_stint(6, LapTable(levels, times), levels[4])
    assert free.total_time == pytest.approx(6 * a - b * (levels[4] - levels[0]), abs=1e-9)
    assert free.end_energy[-1] == levels[0]
    fixed = solve_stint(6, LapTable(levels, times), levels[4], end_energy=levels[8])
    assert fixed.total_time == pytest.approx(6 * a - b * (levels[4] - levels[8]), abs=1e-9)


def test_overtake_laps_use_the_overtake_table():
    rng = np.random.default_rng(3)
    levels, normal = random_tables(rng, 1, 4, infeasible=0.0)
    _, overtake = random_tables(rng, 1, 4, infeasible=0.0)
    laps, chosen = 5, (2, 4)
    calls = []

    def provider(k, fuel, flag):
        calls.append((k, flag))
        return LapTable(levels, overtake[0] if flag else normal[0])

    result = solve_stint(laps, provider, levels[1], end_energy=levels[1], overtake_laps=chosen)
    assert calls == [(k, k + 1 in chosen) for k in range(laps)]
    stacked = np.stack([overtake[0] if k + 1 in chosen else normal[0] for k in range(laps)])
    best, path = enumerate_best(stacked, 1, 1)
    assert result.total_time == pytest.approx(best, abs=1e-9)
    assert tuple(result.path) == path
    assert list(result.to_frame()["overtake"]) == [k + 1 in chosen for k in range(laps)]
    # the mapping form gives the same stint
    mapped = solve_stint(laps, {"normal": LapTable(levels, normal[0]),
                                "overtake": LapTable(levels, overtake[0])},
                         levels[1], end_energy=levels[1], overtake_laps=chosen)
    assert mapped.total_time == result.total_time


def test_fuel_mass_falls_by_each_laps_burn():
    levels = np.array([0.0, 1e6])
    times = np.full((2, 2), 80.0)
    seen = []

    def provider(k, fuel, flag):
        seen.append(fuel)
        return LapTable(levels, times, fuel_used=1.25)

    by_table = solve_stint(4, provider, 0.0, fuel_mass=10.0)
    assert seen == pytest.approx([10.0, 8.75, 7.5, 6.25])
    np.testing.assert_allclose(by_table.fuel_mass, [10.0, 8.75, 7.5, 6.25])
    seen.clear()
    solve_stint(4, provider, 0.0, fuel_mass=10.0, fuel_per_lap=2.0)  # the parameter wins
    assert seen == pytest.approx([10.0, 8.0, 6.0, 4.0])
    frame = by_table.to_frame()
    assert list(frame.columns) == ["lap", "overtake", "fuel_mass_kg", "start_energy_j",
                                   "end_energy_j", "lap_time_s", "total_time_s"]
    assert frame["total_time_s"].iloc[-1] == pytest.approx(320.0)
    with pytest.raises(InfeasibleError, match="fuel_mass: 3 kg: runs out on lap 3"):
        solve_stint(4, provider, 0.0, fuel_mass=3.0)


@pytest.mark.parametrize("options,match", [
    ({"start_energy": 0.5e6}, r"^stint: start_energy: 500000 J: is not a level"),
    ({"end_energy": 2.5e6}, r"^stint: end_energy: 2.5e\+06 J: is not a level"),
    ({"overtake_laps": [4]}, r"^stint: overtake_laps: \[4\]: must be distinct lap numbers 1-3"),
    ({"overtake_laps": [2.5]}, r"^stint: overtake_laps: \[2.5\]: must be distinct lap numbers"),
    ({"overtake_laps": [2, 2]}, r"^stint: overtake_laps: \[2, 2\]: must be distinct lap numbers"),
    ({"start_energy": math.nan}, r"^stint: start_energy: nan: must be a finite energy"),
    ({"laps": 0}, r"^stint: laps: 0: must be an integer >= 1"),
    ({"fuel_mass": -1.0}, r"^stint: fuel_mass: -1.0: must be >= 0"),
    ({"lap_tables": (np.arange(3) * 1e6, np.ones((3, 2)))},
     r"^stint: lap 1 table times: \(3, 2\): must be \(3, 3\)"),
    ({"lap_tables": (np.array([0.0, 2e6, 1e6]), np.ones((3, 3)))},
     r"^stint: lap 1 table levels: .*must be finite and increasing"),
    ({"lap_tables": (np.arange(3) * 1e6, np.full((3, 3), np.nan))},
     r"^stint: lap 1 table times: values: must be > 0"),
    ({"lap_tables": {"normal": (np.arange(3) * 1e6, np.ones((3, 3)))}, "overtake_laps": [2]},
     r"^stint: lap_tables: \['normal'\]: Overtake laps need an 'overtake' table"),
    ({"lap_tables": lambda k, f, o: (np.arange(3 + k) * 1e6, np.ones((3 + k, 3 + k)))},
     r"^stint: lap 2 table levels: .*must be the levels of lap 1's table"),
])
def test_bad_input_is_one_line_config_error(options, match):
    args = {"laps": 3, "lap_tables": (np.arange(3) * 1e6, np.ones((3, 3))),
            "start_energy": 1e6, **options}
    with pytest.raises(ConfigError, match=match) as info:
        StintProblem(**args).solve()
    assert "\n" not in str(info.value)


def test_unreachable_end_is_infeasible():
    """Each lap can only lose one level: from 1 MJ, 2 laps cannot end at 3 MJ."""
    levels = np.arange(4) * 1e6
    times = np.where(np.subtract.outer(np.arange(4), np.arange(4)) == 1, 80.0, math.inf)
    with pytest.raises(InfeasibleError,
                       match=r"^stint: end_energy: 3e\+06 J: no sequence of 2 feasible laps "
                             r"reaches it from 1e\+06 J$"):
        solve_stint(2, LapTable(levels, times), 1e6, end_energy=3e6)
    # and the free end from 1 MJ cannot last 2 laps (the store is empty after one)
    with pytest.raises(InfeasibleError, match="end_energy: any level"):
        solve_stint(2, LapTable(levels, times), 1e6)
    assert solve_stint(2, LapTable(levels, times), 3e6).end_energy[-1] == 1e6


# ---------------------------------------------------------------------- the real kernel
@pytest.fixture(scope="module")
def plan_tables():
    car = hl.load_car("f1-2026")
    return PowerPlanTables(car, hl.load_track("kers-oval"), "mguk-2026", "fia-2026",
                           levels=5, fuel_step=1.0)


def test_real_kernel_stint(plan_tables):
    """A 3-lap stint from 2 MJ back to 2 MJ, Overtake on lap 2, 20 kg of fuel burning what
    the tables say: the DP equals enumeration over the real tables, and each lap it picks,
    simulated again from its grid level at its fuel mass (on the tables' 1 kg grid), takes
    the table's time and leaves at least the level the DP carries on."""
    pt = plan_tables
    result = solve_stint(3, pt, 2e6, end_energy=2e6, overtake_laps=[2], fuel_mass=20.0)
    tables = [pt.table(m, k == 1) for k, m in enumerate(result.fuel_mass)]
    stacked = np.stack([t.times for t, _ in tables])
    best, path = enumerate_best(stacked, 2, 2)
    assert math.isfinite(best)
    assert result.total_time == pytest.approx(best, abs=1e-9)
    assert result.fuel_mass[0] == 20.0
    assert np.all(np.diff(result.fuel_mass) < -0.3)      # ~0.6 kg a lap on the oval
    for k in range(3):
        i, j = result.path[k], result.path[k + 1]
        plan = tables[k][1][i, j]
        lap = pt.lap(i, plan, pt.fuel_grid(result.fuel_mass[k]), overtake=(k == 1))
        assert lap.lap_time == pytest.approx(result.lap_times[k], abs=1e-9)
        assert lap.kers.store_energy[-1] >= pt.grid[j] - 1e-6


def test_real_kernel_tables_follow_the_physics(plan_tables):
    """More fuel is slower on every feasible transition; a full store at the start is never
    slower than an empty one for the same end level; the times do not fall as the
    required end level rises (the table's construction)."""
    light = plan_tables.table(5.0)[0].times
    heavy = plan_tables.table(40.0)[0].times
    ok = np.isfinite(light) & np.isfinite(heavy)
    assert ok.sum() >= 15
    assert np.all(heavy[ok] > light[ok])
    assert np.all(np.diff(light, axis=1)[np.isfinite(light[:, 1:])] >= 0)
    full = light[-1]
    assert np.all(full[np.isfinite(full)] <= light[0][np.isfinite(full)] + 1e-9)


def test_a_lap_the_kernel_cannot_close_is_left_out(plan_tables, monkeypatch, caplog):
    """A lap that raises InfeasibleError is no plan for its level: the table takes the
    other plans (or inf) and lists the lap in ``failed``."""
    pt = PowerPlanTables(plan_tables.car, plan_tables.track, "mguk-2026", "fia-2026",
                         levels=3, requests=(0.0, math.inf), fuel_step=1.0)
    real = pt.lap

    def flaky(level, request, fuel, overtake=False):
        if level == 2 and request == 1:
            raise InfeasibleError("the flying lap did not close")
        return real(level, request, fuel, overtake)

    monkeypatch.setattr(pt, "lap", flaky)
    table, choice = pt.table(10.0)
    assert pt.failed == [(2, 1, 10.0, False)]
    assert "did not close" in caplog.text
    assert np.all(choice[2] != 1)               # the full store: only the zero request
    assert np.all(choice[:2, 0] == 1)           # elsewhere full deployment is the fastest
    assert table.times[2, 0] == pytest.approx(real(2, 0, 10.0).lap_time, abs=1e-12)
