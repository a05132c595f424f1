"""The energy balance of a power-unit lap, term by term (issue 12).

Runs each car's own layout, rules and default plan on three circuits and prints the lap's
energies [MJ] and the three balances' residuals relative to their largest terms, with
the independent physics of ``tests/test_energy_balance.py`` (which asserts them within
0.1 % under random signed plans)::

    python benchmarks/energy_balance.py
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

import hybridlap as hl  # noqa: E402
from test_energy_balance import DATABASE, balances  # noqa: E402
from hybridlap.kers import load_kers  # noqa: E402

CASES = [("f1-2019", "Monza"), ("f1-2019", "Spa"), ("f1-2019", "Suzuka"),
         ("f1-2026", "Monza"), ("f1-2026", "Spa"), ("f1-2026", "Suzuka"),
         ("f1-2026", "kers-hill")]


def main() -> None:
    keys = ("fuel", "ice", "deploy", "harvest", "mguh", "i2r", "store_change", "friction",
            "engine_braking", "drag", "rolling", "kinetic")
    print("car      circuit    " + " ".join(f"{k[:9]:>9}" for k in keys)
          + "  gross_pot  pu_res  store_res  veh_res")
    for car_name, circuit in CASES:
        car = hl.load_car(car_name)
        src = circuit if circuit == "kers-hill" else DATABASE / "racelines" / f"{circuit}.csv"
        track = hl.load_track(src, step=2.0)
        lap = hl.simulate_lap(car, track)
        b = balances(lap, load_kers(car.default_kers))
        s = b["sums"]
        res = [b[k][0] / b[k][1] for k in ("pu", "store", "vehicle")]
        print(f"{car_name:8} {circuit:10} " + " ".join(f"{s[k] / 1e6:9.4f}" for k in keys)
              + f"  {b['gross_potential'] / 1e6:9.4f}  " + "  ".join(f"{r:8.1e}" for r in res))


if __name__ == "__main__":
    main()
