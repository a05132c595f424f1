"""Lap tables against direct simulation at random fuel loads, on three circuits.

    python benchmarks/table_accuracy.py [--circuits Catalunya,Monza,Silverstone]

For each racing line and KERS strategy (none, FCO, LTO) it builds the race's
flying-lap table (:func:`hybridlap.race.build_lap_table`) and compares it with
a direct simulation at random loads from 0 to 110 kg (60 without KERS, 15 with
FCO or LTO, seed 7), away from the table's located steps; it prints the table
size, its located steps, the build time and the largest lap-time and
lap-fuel errors.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import hybridlap as hl
from hybridlap.race.lap_table import build_lap_table, strategy_lap

DATABASE = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "racetrack-database"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--circuits", default="Catalunya,Monza,Silverstone")
    args = ap.parse_args(argv)
    car = hl.load_car("f1-2009")
    for name in args.circuits.split(","):
        path = DATABASE / "racelines" / f"{name}.csv"
        if not path.is_file():
            print(f"table_accuracy: missing {path}", file=sys.stderr)
            return 1
        track = hl.load_track(path)
        for strategy, count in (("none", 60), ("fco", 15), ("lto", 15)):
            t0 = time.perf_counter()
            table = build_lap_table(car, track, strategy)
            built = time.perf_counter() - t0
            rng = np.random.default_rng(7)
            loads = [f for f in rng.uniform(0.0, 110.0, count)
                     if not any(a <= f <= b for a, b in table.steps)]
            dt, df = [], []
            for f in loads:
                t, fuel, _ = strategy_lap(car, track, f, strategy)
                dt.append(abs(table.lap_time_at(f) - t))
                df.append(abs(table.lap_fuel_at(f) - fuel) / fuel)
            print(f"{name:12s} {strategy:4s} nodes {len(table.fuel):4d} steps "
                  f"{len(table.steps):2d} built in {built:5.1f} s; {len(loads)} loads: lap time "
                  f"max {1e3 * max(dt):.3f} ms, mean {1e3 * float(np.mean(dt)):.3f} ms; lap fuel "
                  f"max {100 * max(df):.4f} %", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
