"""Optimiser benchmark: FCO and LTO of f1-2009 + E2 under fia-2009 on the Catalunya racing line.

    python benchmarks/bench_optimisers.py            # full: FCO 100 levels/21 powers, LTO both
    python benchmarks/bench_optimisers.py --quick    # the LTO brute force on 4 zones only

Prints the runtimes the acceptance lines name: FCO with 100 energy levels
(4 kJ over 400 kJ) and 21 power levels; LTO brute force with 8 zones at 10 %
(19,448 laps) on all cores; the exact LTO. Each is run once after a warm-up
of the numba kernels (compiled or loaded from their cache).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import hybridlap as hl
from hybridlap.optimisers.fco import FCOProblem
from hybridlap.optimisers.lto import LTOProblem, count_compositions

DATABASE = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "racetrack-database"
CATALUNYA = DATABASE / "racelines" / "Catalunya.csv"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="brute force on 4 zones only")
    args = ap.parse_args(argv)
    if not CATALUNYA.is_file():
        print(f"bench_optimisers: missing {CATALUNYA}", file=sys.stderr)
        return 1
    car = hl.load_car("f1-2009")
    track = hl.load_track(CATALUNYA, step=1.0)
    print(f"hybridlap {hl.__version__} optimiser benchmark, {os.cpu_count()} cores, "
          f"{track.name} racing line, {track.n_segments} segments")

    FCOProblem(car, track, energy_step=20e3, power_levels=3).solve()       # warm-up
    t0 = time.perf_counter()
    fco = FCOProblem(car, track, energy_step=4e3, power_levels=21).solve()
    t_fco = time.perf_counter() - t0
    s = fco.summary()
    print(f"FCO  100 energy levels x 21 power levels: {t_fco:.3f} s (DP {s['runtime_s']:.3f} s), "
          f"fuel {s['fuel_no_kers_kg']:.4f} -> {s['fuel_fco_kg']:.4f} kg, "
          f"saving {s['saving_pct']:.2f} %")

    problem = LTOProblem(car, track)
    problem.solve("exact")                                                 # warm-up
    t0 = time.perf_counter()
    exact = problem.solve("exact")
    t_exact = time.perf_counter() - t0
    print(f"LTO  exact over {len(problem.zone_table)} zones at 1 kJ: {t_exact:.3f} s, "
          f"lap {exact.lap_time:.4f} s (no KERS {exact.lap_time_no_kers:.4f} s, "
          f"gain {exact.gain:.4f} s)")

    zones = 4 if args.quick else 8
    bf_problem = LTOProblem(car, track, zones=zones, energy_unit=0.1)
    laps = count_compositions(10, zones)
    t0 = time.perf_counter()
    bf = bf_problem.solve("brute-force")
    t_bf = time.perf_counter() - t0
    print(f"LTO  brute force, {zones} zones at 10 % ({laps} laps) on {os.cpu_count()} cores: "
          f"{t_bf:.2f} s ({t_bf / laps * 1e3:.3f} ms per lap), lap {bf.lap_time:.4f} s, "
          f"gain {bf.gain:.4f} s; exact - brute force = {exact.lap_time - bf.lap_time:+.4f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
