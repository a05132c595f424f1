"""Lap-simulation benchmark: f1-2009 on the Catalunya racing line.

Times the public ``simulate_lap`` and the bare kernel path ``run_kernel`` (car
arrays packed once, as the optimisers use it), then the kernel at several
segment lengths. A plain script, not a test::

    python benchmarks/bench_lap.py            # 200 repetitions
    python benchmarks/bench_lap.py --quick    # 20 repetitions
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numba
import numpy as np
from rich.console import Console
from rich.markup import escape
from rich.table import Table

import hybridlap as hl
from hybridlap.kers import car_with_kers, load_kers, load_rules, pack_kers
from hybridlap.solver import layout as L
from hybridlap.solver.lap import planning_zones, resolve_plan, run_kernel, run_kers_kernel
from hybridlap.vehicle import pack_car

DATABASE = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "racetrack-database"
CATALUNYA = DATABASE / "racelines" / "Catalunya.csv"


def timings(func, repetitions: int) -> np.ndarray:
    """Wall time of each call [s]."""
    out = np.empty(repetitions)
    for k in range(repetitions):
        t0 = time.perf_counter()
        func()
        out[k] = time.perf_counter() - t0
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="20 repetitions instead of 200")
    parser.add_argument("-n", "--repetitions", type=int, default=None,
                        help="repetitions per measurement (default 200, 20 with --quick)")
    args = parser.parse_args(argv)
    reps = args.repetitions or (20 if args.quick else 200)
    if reps < 1:
        parser.error("--repetitions must be >= 1")

    if not CATALUNYA.is_file():
        print(f"bench_lap: the Catalunya racing line is missing: {CATALUNYA} "
              "(the racetrack-database folder must sit in shared/data next to the repository)",
              file=sys.stderr)
        return 1

    console = Console(highlight=False, width=110, soft_wrap=True)
    car = hl.load_car("f1-2009")
    track = hl.load_track(CATALUNYA, step=1.0)
    arrays = pack_car(car)

    t0 = time.perf_counter()
    lap = hl.simulate_lap(car, track)          # warm-up: numba compile or cache load
    run_kernel(arrays, track)
    warmup = time.perf_counter() - t0

    console.print(f"[bold]hybridlap {hl.__version__} lap benchmark[/bold]")
    console.print(f"machine   : {platform.machine()} {platform.processor() or '(processor n/a)'}, "
                  f"{platform.system()} {platform.release()}")
    console.print(f"python    : {platform.python_implementation()} {platform.python_version()}, "
                  f"numpy {np.__version__}, numba {numba.__version__}")
    console.print(f"cpus      : os.cpu_count() = {os.cpu_count()}, "
                  f"numba NUMBA_NUM_THREADS = {numba.config.NUMBA_NUM_THREADS} "
                  "(the lap kernels are single-threaded)")
    console.print(f"case      : {car.name} on {track.name} racing line, {track.n_segments} segments "
                  f"of {track.step:.4f} m, flying lap {lap.lap_time:.3f} s")
    console.print(f"warm-up   : {warmup * 1e3:.0f} ms (compile or load from the numba cache)")
    console.print(f"repeats   : {reps}")

    cases = [
        ("run_kernel(pack_car(car) once, track)", lambda: run_kernel(arrays, track)),
        ("simulate_lap(car, track)", lambda: hl.simulate_lap(car, track)),
        ("simulate_lap(...).channels DataFrame", lambda: hl.simulate_lap(car, track).channels),
    ]
    table = Table(title="Flying lap, Catalunya racing line, 1 m step")
    for col in ("path", "median [ms]", "p10 [ms]", "p90 [ms]", "laps/s"):
        table.add_column(escape(col), justify="left" if col == "path" else "right")
    for label, func in cases:
        t = timings(func, reps) * 1e3
        p10, med, p90 = np.percentile(t, [10, 50, 90])
        table.add_row(label, f"{med:.3f}", f"{p10:.3f}", f"{p90:.3f}", f"{1e3 / med:.0f}")
    console.print(table)

    # The KERS lap (f1-2009 + E2 under fia-2009, the default plan): the four passes
    # of the car with its KERS, then the fifth pass; and the fifth pass alone on
    # the prepared lap, as the deployment optimisers call it.
    layout, rules = load_kers("E2"), load_rules("fia-2009")
    car_k = car_with_kers(car, layout)
    arrays_k = pack_car(car_k)
    kers = pack_kers(layout, rules, car_k)
    base = run_kernel(arrays_k, track)
    plan = resolve_plan(None, planning_zones(base, track), track, kers.kp[L.R_RELEASE])

    def kers_lap():
        b = run_kernel(arrays_k, track)
        return run_kers_kernel(arrays_k, track, b, kers, plan.request, plan.budget_zone,
                               plan.budget, kers.initial_energy)

    def fifth_pass():
        return run_kers_kernel(arrays_k, track, base, kers, plan.request, plan.budget_zone,
                               plan.budget, kers.initial_energy)

    k_lap, k_arr = kers_lap()
    kt = Table(title=f"KERS lap, E2 under fia-2009, plan '{plan.description}'")
    for col in ("path", "median [ms]", "p10 [ms]", "p90 [ms]", "laps/s"):
        kt.add_column(escape(col), justify="left" if col == "path" else "right")
    for label, func in (("KERS lap: four passes + fifth pass", kers_lap),
                        ("fifth pass alone (prepared lap)", fifth_pass),
                        ("simulate_lap(car, track, kers='E2') (+ baseline, reference)",
                         lambda: hl.simulate_lap(car, track, kers="E2"))):
        t = timings(func, reps) * 1e3
        p10, med, p90 = np.percentile(t, [10, 50, 90])
        kt.add_row(label, f"{med:.3f}", f"{p10:.3f}", f"{p90:.3f}", f"{1e3 / med:.0f}")
    console.print(kt)
    console.print(f"KERS lap {k_lap.lap_time:.3f} s vs {base.lap_time:.3f} s without "
                  f"(gain {base.lap_time - k_lap.lap_time:.3f} s), released "
                  f"{k_arr.released / 1e3:.1f} kJ, recovered {k_arr.recovered / 1e3:.1f} kJ")

    steps = Table(title="run_kernel by segment length (median)")
    for col in ("step [m]", "segments", "median [ms]", "us/segment", "laps/s", "lap time [s]"):
        steps.add_column(escape(col), justify="right")
    for step in (0.5, 1.0, 5.0):
        tr = hl.load_track(CATALUNYA, step=step)
        result = run_kernel(arrays, tr)
        med = float(np.median(timings(lambda tr=tr: run_kernel(arrays, tr), reps))) * 1e3
        steps.add_row(f"{tr.step:.4f}", str(tr.n_segments), f"{med:.3f}",
                      f"{med * 1e3 / tr.n_segments:.3f}", f"{1e3 / med:.0f}",
                      f"{result.lap_time:.3f}")
    console.print(steps)
    return 0


if __name__ == "__main__":
    sys.exit(main())
