"""Stand-in lap tables for the stint DP from the real lap kernel.

Until the lap energy DP (:class:`hybridlap.optimisers.energy.EnergyProblem`)
gives the fastest lap between two store levels, :class:`PowerPlanTables` gives
a table of the same form from a small family of *constant signed power plans*
(:func:`hybridlap.kers.plan.power_plan`): the same MGU-K request at the wheels on
every segment, from full harvest while driving (``-inf``) to full deployment
(``+inf``), braking regeneration on top as the kernel does it. Each plan is
simulated (:func:`hybridlap.simulate_lap`) from each level of the grid, at the
lap's fuel mass, and

    times[i, j] = min over the plans p whose lap from levels[i] ends with at
                  least levels[j] of that lap's time,

so ``times`` is non-decreasing in ``j``: energy left above ``levels[j]`` is
written off (not carried into the next lap). A lap the kernel cannot close
(:class:`hybridlap.InfeasibleError`) is left out, logged as a warning and listed
in :attr:`PowerPlanTables.failed`. It is a feasible, not an optimal,
lap between two levels; it is a stand-in for tests, benchmarks and the race.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from ..exceptions import ConfigError, InfeasibleError, input_error
from ..kers import DEFAULT_RULES, load_kers, load_rules, pack_kers
from ..kers.plan import power_plan
from ..solver.lap import default_kers_and_rules, kers_car, simulate_lap
from ..track import Track
from ..vehicle import Car
from .stint import LapTable

log = logging.getLogger("hybridlap")

DEFAULT_REQUESTS = (-math.inf, -200e3, -100e3, 0.0, 100e3, 200e3, math.inf)
"""The constant MGU-K requests at the wheels of the plan family [W]."""


@dataclass
class PowerPlanTables:
    """A lap-table provider ``(lap_index, fuel_mass_kg, overtake) -> LapTable`` from the
    real lap kernel (see the module).

    Parameters
    ----------
    car, track : Car, Track
    kers, rules : str or loaded objects, optional
        Default the car's own (f1-2026: mguk-2026 and fia-2026).
    levels : int
        Levels of the grid over the store window (M ≥ 2), bottom to top [J].
    requests : tuple of float
        The constant requests of the plan family [W] (> 0 deploy, < 0 harvest).
    fuel_step : float
        Tables are built at the fuel mass rounded to this step [kg] and reused.
    """

    car: Car
    track: Track
    kers: object = None
    rules: object = None
    levels: int = 9
    requests: tuple = DEFAULT_REQUESTS
    fuel_step: float = 0.5
    cache: dict = field(default_factory=dict, repr=False)
    failed: list = field(default_factory=list, repr=False)

    def __post_init__(self) -> None:
        if int(self.levels) != self.levels or self.levels < 2:
            raise input_error(ConfigError, "plan tables", "levels", self.levels,
                              "must be an integer >= 2")
        if not (math.isfinite(self.fuel_step) and self.fuel_step > 0):
            raise input_error(ConfigError, "plan tables", "fuel_step", self.fuel_step,
                              "must be > 0 [kg]")
        kers, rules = default_kers_and_rules(self.car, self.kers, self.rules)
        if kers is None:
            raise input_error(ConfigError, "plan tables", "kers", None, "the car needs a KERS")
        rules = DEFAULT_RULES if rules is None else rules
        self.layout = load_kers(kers) if isinstance(kers, str) else kers
        self.rule_set = load_rules(rules) if isinstance(rules, str) else rules
        packed = pack_kers(self.layout, self.rule_set, kers_car(self.car, self.layout), None)
        e_lo, e_hi = packed.record.energy_min, packed.record.energy_max
        self.grid = np.linspace(e_lo, e_hi, int(self.levels))
        self.socs = (self.grid - e_lo) / (e_hi - e_lo)

    def rules_for(self, overtake: bool):
        """The rule set, with Overtake selected when ``overtake``."""
        if not overtake:
            return self.rule_set
        if self.rule_set.overtake_taper is None:
            raise input_error(ConfigError, "plan tables", "rules", self.rule_set.name,
                              "has no Overtake (overtake_taper)")
        return self.rule_set.model_copy(update={"overtake": True})

    def lap(self, level: int, request: int, fuel_mass_kg: float, overtake: bool = False):
        """The lap of plan ``requests[request]`` from ``grid[level]`` (a LapResult)."""
        n = self.track.n_segments
        return simulate_lap(self.car, self.track, kers=self.layout,
                            rules=self.rules_for(overtake),
                            plan=power_plan(np.full(n, float(self.requests[request]))),
                            initial_soc=float(self.socs[level]),
                            mass=self.car.mass.car_with_driver_kg + float(fuel_mass_kg))

    def fuel_grid(self, fuel_mass_kg: float) -> float:
        """The fuel mass the tables are built at for ``fuel_mass_kg``: rounded to
        ``fuel_step`` [kg]."""
        return round(fuel_mass_kg / self.fuel_step) * self.fuel_step

    def runs(self, fuel_mass_kg: float, overtake: bool) -> dict:
        """Every plan from every level: lap ``time`` [s], ``end`` energy [J] and ``fuel``
        [kg], (M, P) each, at ``fuel_mass_kg`` rounded to ``fuel_step``."""
        key = (round(fuel_mass_kg / self.fuel_step), bool(overtake))
        if key not in self.cache:
            fuel = self.fuel_grid(fuel_mass_kg)
            m, p = self.grid.size, len(self.requests)
            out = {"time": np.empty((m, p)), "end": np.empty((m, p)), "fuel": np.empty((m, p)),
                   "fuel_mass": fuel}
            for i in range(m):
                for r in range(p):
                    try:
                        lap = self.lap(i, r, fuel, overtake)
                    except InfeasibleError as exc:
                        # a lap the kernel cannot close is no lap: the plan is not offered
                        log.warning("plan tables: level %d, request %g W, fuel %g kg%s: %s",
                                    i, self.requests[r], fuel,
                                    ", Overtake" if overtake else "", exc)
                        self.failed.append((i, r, fuel, bool(overtake)))
                        out["time"][i, r], out["end"][i, r], out["fuel"][i, r] = (
                            math.inf, -math.inf, 0.0)
                        continue
                    out["time"][i, r] = lap.lap_time
                    out["end"][i, r] = lap.kers.store_energy[-1]
                    out["fuel"][i, r] = lap.fuel_used
            self.cache[key] = out
        return self.cache[key]

    def table(self, fuel_mass_kg: float, overtake: bool = False
              ) -> tuple[LapTable, np.ndarray]:
        """The lap table and, per (i, j), the index of the plan it takes (-1: none)."""
        runs = self.runs(fuel_mass_kg, overtake)
        if "table" not in runs:
            tol = 1e-6 * (self.grid[1] - self.grid[0])
            # (M, P, M): plan p from level i ends at or above level j
            reach = runs["end"][:, :, None] >= self.grid[None, None, :] - tol
            candidates = np.where(reach & np.isfinite(runs["time"])[:, :, None],
                                  runs["time"][:, :, None], math.inf)
            choice = np.argmin(candidates, axis=1)
            times = np.take_along_axis(candidates, choice[:, None, :], axis=1)[:, 0, :]
            choice[~np.isfinite(times)] = -1
            used = choice >= 0
            rows = np.nonzero(used)[0]
            fuel = float(np.max(runs["fuel"][rows, choice[used]])) if rows.size else 0.0
            runs["table"] = (LapTable(self.grid.copy(), times, fuel), choice)
        return runs["table"]

    def __call__(self, lap_index: int, fuel_mass_kg: float, overtake: bool = False) -> LapTable:
        return self.table(fuel_mass_kg, overtake)[0]
