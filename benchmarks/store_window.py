"""Store windows and machine ratings over seeded random plans: the laps that break them.

Usage: python benchmarks/store_window.py [--seed 3] [--per-layout 50]

Runs, for each layout of ``tests/test_store_window.py`` (E1, E2, E3 and M1 on f1-2009
under fia-2009 or fia-2014, mguk-2019 on f1-2019, mguk-2026 on f1-2026), ``--per-layout``
random plans on random racing lines of the 25 circuits (the test's plan kinds: the
longest zones, zone shares, everywhere, signed power plans with lift-and-coast; a random
initial state of charge), checks every lap with the test's ``check`` (the window at every
node, the per-lap limits, the machine's rating at the entry and exit speed of every
segment) and prints, per layout and rule set, the laps run, the laps refused (a
lift-and-coast that stops the car) and the laps with each kind of violation, then the
laps with any violation and the largest excess over a power rating.
"""

from __future__ import annotations

import argparse
import collections
import math
import random
import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import test_store_window as t  # noqa: E402

from hybridlap.exceptions import InfeasibleError  # noqa: E402


def random_spec(rng: random.Random):
    """A plan spec as :func:`test_store_window.plans` draws them."""
    kind = rng.choice(["longest", "shares", "everywhere", "power"])
    if kind == "longest":
        return f"longest:{rng.randint(1, 20)}"
    if kind == "everywhere":
        return "everywhere"
    if kind == "shares":
        zones = rng.sample(range(1, 13), rng.randint(1, 6))
        raw = [rng.random() for _ in zones]
        scale = rng.uniform(0.2, 1.0) / sum(raw)
        return ("shares", tuple(zones), tuple(r * scale for r in raw))
    blocks = tuple((rng.uniform(20.0, 800.0),
                    rng.choice([rng.uniform(-2.0e5, 2.0e5), math.inf, -math.inf, 0.0]))
                   for _ in range(rng.randint(1, 30)))
    return ("power", blocks, (rng.choice([0.0, 0.3, 1.0]), rng.uniform(10.0, 150.0)))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--per-layout", type=int, default=50)
    args = ap.parse_args(argv)
    if len(t.RACELINES) < 25:
        print("the racetrack database was not found", file=sys.stderr)
        return 2
    rng = random.Random(args.seed)
    counts = collections.Counter()
    laps = bad = 0
    worst = 0.0
    for car_name, layout, rule_sets in t.CASES:
        for _ in range(args.per_layout):
            rules = rng.choice(rule_sets)
            index = rng.randrange(len(t.RACELINES))
            spec = random_spec(rng)
            soc = rng.choice([None, 0.0, 0.05, 0.5, 1.0])
            key = f"{layout}/{rules}"
            try:
                lap = t.run(car_name, layout, rules, index, spec, soc)
            except InfeasibleError:
                counts[key, "refused"] += 1
                continue
            laps += 1
            counts[key, "laps"] += 1
            problems = t.check(lap)
            bad += bool(problems)
            for p in problems:
                counts[key, re.sub(r"[-0-9.]+", "#", p.split(", worst")[0])] += 1
                m = re.search(r"over ([0-9.]+) kW .* worst ([0-9.]+) kW", p)
                if m:
                    worst = max(worst, float(m.group(2)) / float(m.group(1)) - 1.0)
    for (key, what), n in sorted(counts.items()):
        print(f"{key:22s} {what:70s} {n}")
    print(f"{bad} of {laps} laps break a window, a limit or a rating; "
          f"largest excess over a power rating {100.0 * worst:.2f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
