"""The hybrid-era baseline strategies (FCFB, LS, LBP, corner-exit, lift-and-coast,
super-clipping) on three circuits: lap time, energy by mode, distances.

Usage: python benchmarks/hybrid_baselines.py [--step 1.0] [--lift 100] [--clip 100]

f1-2026 (mguk-2026, fia-2026) on Catalunya, Monza and Spa in qualifying (the store full
at the start, :func:`hybridlap.optimisers.hybrid_baselines.hybrid_baselines`) and
sustaining mode (from half the window, ending there to 1 kJ), and f1-2019 (mguk-2019,
fia-2014) sustaining on the same circuits. Energies in MJ at the wheels, the store's
usable energy (above the window's bottom) at the start and the end.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import hybridlap as hl
from hybridlap.optimisers.hybrid_baselines import hybrid_baselines

DATABASE = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "racetrack-database"
CIRCUITS = ("Catalunya", "Monza", "Spa")
RUNS = (("f1-2026", "mguk-2026", "fia-2026", "qualifying"),
        ("f1-2026", "mguk-2026", "fia-2026", "sustaining"),
        ("f1-2019", "mguk-2019", "fia-2014", "sustaining"))
COLUMNS = (("lap_time_s", "lap [s]", 8, 3), ("deployed_mj", "deploy", 6, 3),
           ("harvested_braking_mj", "brake", 6, 3), ("harvested_superclip_mj", "sclip", 6, 3),
           ("harvested_lift_coast_mj", "l&c", 6, 3), ("harvested_mguh_mj", "MGU-H", 6, 3),
           ("soc_start_mj", "SOC0", 5, 3), ("soc_end_mj", "SOC1", 5, 3),
           ("superclip_m", "sclip m", 7, 0), ("lift_coast_m", "l&c m", 6, 0),
           ("laps", "laps", 4, 0))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--step", type=float, default=1.0)
    ap.add_argument("--lift", type=float, default=100.0, help="the lift rule's lift [m]")
    ap.add_argument("--clip", type=float, default=100.0,
                    help="the super-clipping rule's distance [m]")
    args = ap.parse_args()
    head = " ".join(f"{label:>{w}}" for _, label, w, _ in COLUMNS)
    for circuit in CIRCUITS:
        track = hl.load_track(DATABASE / "racelines" / f"{circuit}.csv", step=args.step)
        for car, kers, rules, mode in RUNS:
            t0 = time.perf_counter()
            df = hybrid_baselines(car, track, kers, rules, mode, lift_m=args.lift,
                                  superclip_m=args.clip)
            took = time.perf_counter() - t0
            print(f"\n{circuit}, {car} ({kers}, {rules}), {mode}: no deployment "
                  f"{df.attrs['no_deployment_lap_s']:.3f} s; {took:.1f} s for the table")
            print(f"{'strategy':<12} {head}  on target")
            for row in df.itertuples():
                cells = " ".join(f"{getattr(row, c):>{w}.{d}f}" for c, _, w, d in COLUMNS)
                print(f"{row.name:<12} {cells}  {row.on_target}")


if __name__ == "__main__":
    main()
