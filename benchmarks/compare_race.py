"""Race strategies without KERS, with the FCO and with the LTO, on three circuits.

    python benchmarks/compare_race.py [--circuits Catalunya,Monza,Silverstone]

For each racing line of the racetrack database: the exact optimiser's best
strategy (0-4 stops) for the Grand Prix distance (least whole laps over
305 km) and for the paper's 25-lap race, with no KERS, FCO and LTO (f1-2009 +
E2, fia-2009), their race-time and race-fuel differences, and the pit losses
of each best strategy with the exact pit-lap simulation and with the paper's
closed-form approximation. The paper (SAE 2008-01-2964) found LTO about 17 s
faster than no KERS and 14 s faster than FCO over 25 laps.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import hybridlap as hl
from hybridlap.optimisers.pso import RaceProblem

DATABASE = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "racetrack-database"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--circuits", default="Catalunya,Monza,Silverstone")
    args = ap.parse_args(argv)
    car = hl.load_car("f1-2009")
    for name in args.circuits.split(","):
        path = DATABASE / "racelines" / f"{name}.csv"
        if not path.is_file():
            print(f"compare_race: missing {path}", file=sys.stderr)
            return 1
        track = hl.load_track(path)
        problems = {}
        for strategy in ("none", "fco", "lto"):
            t0 = time.perf_counter()
            problems[strategy] = RaceProblem(car, track, strategy)
            print(f"{name}: {strategy} tables in {time.perf_counter() - t0:.1f} s", flush=True)
        for laps in (problems["none"].laps, 25):
            results = {s: p.with_laps(laps).solve("exact") for s, p in problems.items()}
            ref = results["none"]
            print(f"\n{name}, {laps} laps of {track.length / 1e3:.3f} km")
            print(f"  {'strategy':8s} {'best':44s} {'race time':>11s} {'vs none':>8s} "
                  f"{'vs FCO':>8s} {'fuel':>8s} {'vs none':>8s}  pit exact/approx [s]")
            for s, r in results.items():
                chk = r.pit_model_check
                print(f"  {s:8s} {r.best.describe():44s} {r.race_time:11.3f} "
                      f"{r.race_time - ref.race_time:+8.3f} "
                      f"{r.race_time - results['fco'].race_time:+8.3f} {r.race_fuel:8.3f} "
                      f"{r.race_fuel - ref.race_fuel:+8.3f}  {chk['exact_s']:.3f} / "
                      f"{chk['approximate_s']:.3f} ({chk['difference_s']:+.3f})")
        print(flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
