"""Lap table against fuel mass, step 1 of the paper's pit stop optimiser.

SAE 2008-01-2964, "Pit stop optimizer": the race is built lap by lap from a
table of lap time and lap fuel against the fuel on board, for the chosen KERS
strategy (none, FCO or LTO). Laps are simulated at ``points`` fuel loads from
empty to a full tank and interpolated with a cubic spline in between; the
lap time is smooth in the mass, and the tests check the spline against direct
simulation within 1 ms.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline

from ..exceptions import ConfigError, input_error
from ..solver.lap import packed, run_kernel
from ..track import Track
from ..vehicle import Car

STRATEGIES = ("none", "fco", "lto")


def strategy_lap(car: Car, track: Track, fuel: float, strategy: str = "none", kers="E2",
                 rules="fia-2009") -> tuple[float, float, float]:
    """One flying lap with ``fuel`` [kg] on board: (lap time [s], fuel burned [kg],
    KERS energy released [J]) for the strategy.

    ``none`` is the car without KERS; ``fco`` keeps the lap of the KERS car
    without KERS and burns the FCO's fuel; ``lto`` is the exact lap-time
    optimum of the KERS car.
    """
    mass = car.mass.car_with_driver_kg + fuel
    if strategy == "none":
        lap = run_kernel(packed(car, mass), track)
        return lap.lap_time, lap.fuel_used, 0.0
    if strategy == "fco":
        from ..optimisers.fco import FCOProblem
        result = FCOProblem(car, track, kers=kers, rules=rules, mass=mass).solve()
        return result.lap_time, result.fuel_fco, float(result.evaluation["released"])
    if strategy == "lto":
        from ..optimisers.lto import LTOProblem
        result = LTOProblem(car, track, kers=kers, rules=rules, mass=mass, workers=1).solve("exact")
        return result.lap_time, result.lap.fuel_used, result.kers.released
    raise input_error(ConfigError, "race", "strategy", strategy,
                      f"must be one of {', '.join(STRATEGIES)}")


@dataclass(frozen=True)
class LapTable:
    """Lap time, lap fuel and KERS energy against the fuel on board at the lap's start.

    Attributes
    ----------
    fuel : ndarray
        Fuel on board [kg], increasing.
    lap_time, lap_fuel, kers_released : ndarray
        [s], [kg], [J] at those loads.
    """

    strategy: str
    fuel: np.ndarray
    lap_time: np.ndarray
    lap_fuel: np.ndarray
    kers_released: np.ndarray
    _splines: dict = field(default_factory=dict, repr=False, compare=False)

    def _spline(self, name: str) -> CubicSpline:
        if name not in self._splines:
            self._splines[name] = CubicSpline(self.fuel, getattr(self, name))
        return self._splines[name]

    def lap_time_at(self, fuel: float | np.ndarray) -> float | np.ndarray:
        """Flying lap time [s] with ``fuel`` [kg] on board (within the table's range)."""
        return self._spline("lap_time")(self._check(fuel))

    def lap_fuel_at(self, fuel: float | np.ndarray) -> float | np.ndarray:
        """Fuel burned over the lap [kg] with ``fuel`` [kg] on board."""
        return self._spline("lap_fuel")(self._check(fuel))

    def _check(self, fuel):
        f = np.asarray(fuel, dtype=float)
        if np.any(f < self.fuel[0] - 1e-9) or np.any(f > self.fuel[-1] + 1e-9):
            raise input_error(ConfigError, "lap table", "fuel", float(np.min(f)) if np.any(
                f < self.fuel[0]) else float(np.max(f)),
                f"outside the table's {self.fuel[0]:g}-{self.fuel[-1]:g} kg")
        return f


def build_lap_table(car: Car, track: Track, strategy: str = "none", kers="E2",
                    rules="fia-2009", points: int = 12, fuel_max: float | None = None,
                    fuel_min: float = 0.0) -> LapTable:
    """Simulate the strategy's lap at ``points`` fuel loads from ``fuel_min`` to
    ``fuel_max`` [kg] (default the tank) and return the table."""
    if strategy not in STRATEGIES:
        raise input_error(ConfigError, "race", "strategy", strategy,
                          f"must be one of {', '.join(STRATEGIES)}")
    if int(points) != points or points < 4:
        raise input_error(ConfigError, "race", "table points", points, "must be an integer >= 4")
    top = car.mass.fuel_tank_kg if fuel_max is None else float(fuel_max)
    if not (0.0 <= fuel_min < top):
        raise input_error(ConfigError, "race", "fuel range", (fuel_min, top),
                          "needs 0 <= fuel_min < fuel_max")
    fuel = np.linspace(fuel_min, top, int(points))
    rows = np.array([strategy_lap(car, track, float(f), strategy, kers, rules) for f in fuel])
    return LapTable(strategy, fuel, rows[:, 0].copy(), rows[:, 1].copy(), rows[:, 2].copy())
