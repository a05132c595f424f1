"""Race benchmark: the pit stop optimiser on a 66-lap race at the Catalunya racing line.

    python benchmarks/bench_race.py            # none, plus the FCO and LTO strategies
    python benchmarks/bench_race.py --quick    # the strategy without KERS only

Prints the runtimes the acceptance lines name, each after a warm-up of the
numba kernels (compiled or loaded from their cache) on a short race:

* building the lap tables (flying lap, standing start, pit in and out) and
  the paper's brute force over every 1- and 2-stop strategy, together;
* the exact optimiser over 0 to 4 stops (tables built);
* with the full run, the same for the FCO and LTO strategies.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import hybridlap as hl
from hybridlap.optimisers.pso import RaceProblem

DATABASE = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "racetrack-database"
CATALUNYA = DATABASE / "racelines" / "Catalunya.csv"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the strategy without KERS only")
    args = ap.parse_args(argv)
    if not CATALUNYA.is_file():
        print(f"bench_race: missing {CATALUNYA}", file=sys.stderr)
        return 1
    car = hl.load_car("f1-2009")
    track = hl.load_track(CATALUNYA, step=1.0)
    print(f"hybridlap {hl.__version__} race benchmark, {os.cpu_count()} cores, "
          f"{track.name} racing line, {track.n_segments} segments, 66 laps")
    warm = RaceProblem(car, hl.load_track("two-straights", step=2.0), "none",
                       settings={"laps": 12, "tank_kg": 9.0})
    warm.solve("brute-force")
    warm.solve("exact")
    for strategy in (("none",) if args.quick else ("none", "fco", "lto")):
        t0 = time.perf_counter()
        problem = RaceProblem(car, track, strategy, settings={"laps": 66})
        t_tables = time.perf_counter() - t0
        bf = problem.solve("brute-force")
        t_bf = time.perf_counter() - t0
        t1 = time.perf_counter()
        ex = problem.solve("exact")
        t_ex = time.perf_counter() - t1
        tables = problem.model.tables
        print(f"{strategy:>4}: tables {t_tables:.2f} s ({tables.flying.evaluations} flying-lap "
              f"evaluations, {len(tables.flying.fuel)} nodes); brute force 1+2 stops "
              f"({len(bf.strategies)} strategies) {bf.runtime:.3f} s; tables + brute force "
              f"{t_bf:.2f} s; exact 0-4 stops {t_ex:.3f} s")
        print(f"      best {ex.best.describe()}: {ex.race_time:.3f} s, "
              f"{ex.race_fuel:.2f} kg; brute force {bf.race_time:.3f} s "
              f"(difference {bf.race_time - ex.race_time:+.2e} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
