"""The energy optimiser (hybridlap.optimisers.energy) on real circuits, against the baselines.

Usage: python benchmarks/energy_dp.py [--step 1.0] [--circuits Catalunya,Monza,Spa]
       [--repeat 3] [--no-baselines]

For f1-2026 (mguk-2026, fia-2026) in qualifying (a full store at the start) and
sustaining mode, and f1-2019 (mguk-2019, fia-2014) sustaining: the lap time, the energy
deployed and harvested by mode at the wheels [MJ], the super-clipping and lift-and-coast
distances [m], the store at the start and the end [MJ above the window's bottom], the
marginal value of energy [s/MJ], the optimiser's runtime (the fastest of ``--repeat``
solves, after a first one that compiles or loads the kernels) and each baseline's lap
time minus the optimum's (hybridlap.optimisers.hybrid_baselines, from the same start).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import hybridlap as hl
from hybridlap.optimisers.energy import EnergyProblem

DATABASE = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "racetrack-database"
RUNS = (("f1-2026", "qualifying"), ("f1-2026", "sustaining"), ("f1-2019", "sustaining"))


def solve(car, track, mode, repeat):
    """The result and the fastest of ``repeat`` solve times [s]."""
    result = EnergyProblem(car, track, mode=mode).solve()
    best = result.runtime
    for _ in range(repeat - 1):
        t0 = time.perf_counter()
        again = EnergyProblem(car, track, mode=mode).solve()
        best = min(best, time.perf_counter() - t0)
        assert again.lap_time == result.lap_time
    return result, best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--step", type=float, default=1.0)
    ap.add_argument("--circuits", default="Catalunya,Monza,Spa")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-baselines", action="store_true")
    args = ap.parse_args()
    for name in args.circuits.split(","):
        track = hl.load_track(DATABASE / "racelines" / f"{name}.csv", step=args.step)
        for car_name, mode in RUNS:
            car = hl.load_car(car_name)
            result, runtime = solve(car, track, mode, args.repeat)
            s = result.summary()
            by = s["harvested_by_mode_mj"]
            print(f"{name:10s} {car_name} {mode:10s} lap {s['lap_time_s']:.3f} s "
                  f"(no deployment {s['lap_time_no_kers_s']:.3f}, programme "
                  f"{s['predicted_lap_time_s']:.3f}) deployed {s['deployed_mj']:.3f} MJ, "
                  f"harvested {s['harvested_mj']:.3f} (braking {by['braking']:.3f}, "
                  f"super-clip {by['superclip']:.3f}, part-throttle {by['part_throttle']:.3f}, "
                  f"lift {by['lift_coast']:.3f}, MGU-H {by['mguh']:.3f}); super-clip "
                  f"{s['superclip_m']:.0f} m, lift {s['lift_coast_m']:.0f} m; store "
                  f"{s['soc_start_mj']:.3f} -> {s['soc_end_mj']:.3f} MJ; marginal "
                  f"{s['marginal_s_per_mj']:.3f} s/MJ; runtime {runtime:.3f} s "
                  f"({s['part_runs']} part runs, {s['rounds']} rounds)", flush=True)
            if args.no_baselines:
                continue
            from hybridlap.optimisers.hybrid_baselines import hybrid_baselines

            table = hybrid_baselines(car, track, mode=mode, soc_start=result.soc_start)
            gaps = ", ".join(f"{r['name']} {r['lap_time_s'] - result.lap_time:+.3f}"
                             for _, r in table.iterrows())
            print(f"{'':10s} baselines minus the optimum [s]: {gaps}", flush=True)


if __name__ == "__main__":
    main()
