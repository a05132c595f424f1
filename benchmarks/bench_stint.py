"""Stint benchmark: the stint DP over 20 laps on an 81-level store grid.

    python benchmarks/bench_stint.py           # 20 laps, 81 levels, synthetic tables
    python benchmarks/bench_stint.py --real    # and the stand-in tables of the real kernel

Prints the DP time (after the lap tables, as issue 13's acceptance line counts it:
<= 5 s), the best of ``--repeat`` runs after a warm-up that compiles the kernel or
loads it from its cache. The synthetic tables are a smooth lap time against the
energy a lap spends (deploying saves time with diminishing returns, harvesting
costs it), different per lap, so the DP has no shortcut. ``--real`` builds the
tables from the real lap kernel with
:class:`hybridlap.optimisers.plan_tables.PowerPlanTables` (f1-2026, mguk-2026,
fia-2026 on the KERS study oval; the table time is printed apart) and solves the
same stint on them.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import hybridlap as hl
from hybridlap.optimisers.stint import LapTable, StintProblem


def synthetic_tables(laps: int, levels: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Per lap, t(i, j) = t0 - g (1 - exp(-spent / e0)) for spending, + c |spent| for
    harvesting [s], with lap-to-lap noise; a net gain above 8.5 MJ is infeasible."""
    rng = np.random.default_rng(seed)
    grid = np.linspace(0.0, 4e6, levels)
    spent = grid[:, None] - grid[None, :]                  # [J], > 0 deploy, < 0 harvest
    times = np.empty((laps, levels, levels))
    for k in range(laps):
        t0, g, e0, c = 90.0 - 0.05 * k, rng.uniform(1.5, 2.5), 2e6, rng.uniform(0.1, 0.3) / 1e6
        t = np.where(spent >= 0, t0 - g * (1.0 - np.exp(-spent / e0)), t0 - c * spent)
        times[k] = t + rng.normal(0.0, 1e-3, t.shape)
    return grid, times


def time_dp(problem: StintProblem, repeat: int) -> tuple[float, float, float]:
    """The best DP time of ``repeat`` solves [s], the best whole solve (with getting and
    checking the tables) [s] and the stint's total [s]."""
    best, wall, total = np.inf, np.inf, np.nan
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = problem.solve()
        wall = min(wall, time.perf_counter() - t0)
        best, total = min(best, result.runtime), result.total_time
    return best, wall, total


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--laps", type=int, default=20)
    ap.add_argument("--levels", type=int, default=81)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--real", action="store_true", help="also on the real kernel's tables")
    args = ap.parse_args(argv)
    print(f"hybridlap {hl.__version__} stint benchmark, {os.cpu_count()} cores, "
          f"{args.laps} laps, {args.levels} levels")
    grid, times = synthetic_tables(args.laps, args.levels)
    tables = [LapTable(grid, times[k]) for k in range(args.laps)]
    provider = lambda k, fuel, overtake: tables[k]        # noqa: E731
    StintProblem(2, provider, grid[40 % args.levels]).solve()    # warm-up: compile or load
    for end in (None, grid[args.levels // 2]):
        problem = StintProblem(args.laps, provider, grid[args.levels // 2], end_energy=end)
        dp, wall, total = time_dp(problem, args.repeat)
        label = "free end" if end is None else f"end at {end / 1e6:g} MJ"
        print(f"synthetic tables, {label}: stint DP {dp * 1e3:.3f} ms (solve with the "
              f"table checks {wall * 1e3:.3f} ms), total {total:.3f} s")
    if args.real:
        from hybridlap.optimisers.plan_tables import PowerPlanTables

        pt = PowerPlanTables(hl.load_car("f1-2026"), hl.load_track("kers-oval"),
                             "mguk-2026", "fia-2026", levels=args.levels, fuel_step=5.0)
        problem = StintProblem(args.laps, pt, pt.grid[args.levels // 2],
                               end_energy=pt.grid[args.levels // 2], fuel_mass=30.0,
                               overtake_laps=[args.laps // 2])
        t0 = time.perf_counter()
        first = problem.solve()
        print(f"real-kernel tables ({len(pt.cache)} tables of {args.levels} x "
              f"{len(pt.requests)} laps): {time.perf_counter() - t0:.1f} s")
        dp, wall, total = time_dp(problem, args.repeat)
        print(f"real-kernel tables (cached), end at start: stint DP {dp * 1e3:.3f} ms "
              f"(solve {wall * 1e3:.3f} ms), total {total:.3f} s")
        assert total == first.total_time
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
