"""The stint DP: N laps with the store's energy carried from lap to lap.

Each lap k of the stint has a *lap table* (:class:`LapTable`): on a grid of
store energies ``levels`` [J] (the same for every lap), ``times[i, j]`` is the
fastest time of the lap [s] that starts at ``levels[i]`` and ends at
``levels[j]`` (``inf`` where no lap does), at the lap's fuel mass and with the
lap's Overtake choice. The energy DP of a lap
(:class:`hybridlap.optimisers.energy.EnergyProblem`) gives such tables, and so
does the stand-in :class:`PowerPlanTables`.

Recursion (backward induction over laps, :mod:`.stint_kernel`)
------------------------------------------------------------
With ``T_k`` the table of lap k (k = 0 ... N-1) and ``C`` the end cost,

    V_N(j) = C(j) = 0 if the stint may end at level j, else inf,
    V_k(i) = min over j of  T_k(i, j) + V_{k+1}(j),

and the stint's least time is ``V_0(i0)`` from the start level ``i0``; the laps'
levels follow from the argmin of each stage. The end is *free* (``C = 0``
everywhere) or *fixed* at one level. The DP is exact on the grid: it equals the
enumeration of all M^(N-1) (fixed end) or M^N (free end) level sequences.

Discretisation and assumptions
------------------------------
- The state is the store energy alone, on the tables' grid; a lap that ends
  between two levels is the table's business (the lap DP works on the same grid).
- The fuel a lap burns does not depend on its energy use: lap k starts with
  ``fuel_mass - sum of the burns of laps 0 ... k-1`` [kg], the burn being the
  problem's ``fuel_per_lap`` or else the table's ``fuel_used`` (0 if neither). The
  tables are therefore built first, lap by lap forward in fuel, then the DP runs
  backward. (A lap's fuel burn does change with its energy use by some grams; a
  state that carries fuel too would make the DP two-dimensional.)
- Overtake laps (1-based lap numbers) use the table the provider gives with its
  ``overtake`` flag set, e.g. the 2026 Overtake allowance (0.5 MJ more recovery and
  the Overtake taper, ``fia-2026``).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..compilation import run_clock, run_time
from ..exceptions import ConfigError, InfeasibleError, input_error
from .stint_kernel import stint_backward, stint_forward

log = logging.getLogger("hybridlap")

SOURCE = "stint"
"""The source named in the stint's error messages."""
GRID_TOLERANCE = 1e-6
"""How far a start or end energy may be from a grid level, as a share of the grid step."""


@dataclass(frozen=True)
class LapTable:
    """The transition table of one lap.

    Attributes
    ----------
    levels : ndarray, shape (M,)
        Store energies [J], increasing.
    times : ndarray, shape (M, M)
        ``times[i, j]``: fastest lap [s] from ``levels[i]`` to ``levels[j]``; ``inf``
        infeasible.
    fuel_used : float, optional
        Fuel the lap burns [kg] (used when the problem has no ``fuel_per_lap``).
    """

    levels: np.ndarray
    times: np.ndarray
    fuel_used: float | None = None


def as_lap_table(value: object, what: str) -> LapTable:
    """A :class:`LapTable` from a table or a tuple ``(levels, times[, fuel_used])``,
    checked; ``what`` names it in the error ("lap 3 table")."""
    if isinstance(value, LapTable):
        levels, times, fuel = value.levels, value.times, value.fuel_used
    elif isinstance(value, tuple) and len(value) in (2, 3):
        levels, times = value[0], value[1]
        fuel = value[2] if len(value) == 3 else None
    else:
        raise input_error(ConfigError, SOURCE, what, type(value).__name__,
                          "must be a LapTable or a tuple (levels, times[, fuel_used])")
    levels = np.ascontiguousarray(levels, dtype=float)
    times = np.ascontiguousarray(times, dtype=float)
    m = levels.size
    if levels.ndim != 1 or m < 1 or not np.all(np.isfinite(levels)) or np.any(np.diff(levels) <= 0):
        raise input_error(ConfigError, SOURCE, f"{what} levels", levels,
                          "must be finite and increasing")
    if times.shape != (m, m):
        raise input_error(ConfigError, SOURCE, f"{what} times", times.shape,
                          f"must be ({m}, {m}) for {m} levels")
    if np.any(np.isnan(times)) or np.any(times <= 0) or np.any(np.isneginf(times)):
        raise input_error(ConfigError, SOURCE, f"{what} times", "values",
                          "must be > 0 (inf where infeasible), not NaN")
    if fuel is not None:
        fuel = float(fuel)
        if not (math.isfinite(fuel) and fuel >= 0):
            raise input_error(ConfigError, SOURCE, f"{what} fuel_used", fuel, "must be >= 0 [kg]")
    return LapTable(levels, times, fuel)


LapProvider = Callable[[int, float, bool], object]
"""``provider(lap_index, fuel_mass_kg, overtake)``: the table of lap ``lap_index``
(0-based) at the fuel mass at its start [kg], with Overtake or not."""


def _provider(lap_tables: object) -> LapProvider:
    """A provider from a callable, one :class:`LapTable` for every lap, or a mapping with
    the tables ``"normal"`` and (for Overtake laps) ``"overtake"``."""
    if callable(lap_tables):
        return lap_tables
    if isinstance(lap_tables, Mapping):
        unknown = set(lap_tables) - {"normal", "overtake"}
        if unknown or "normal" not in lap_tables:
            raise input_error(ConfigError, SOURCE, "lap_tables", sorted(lap_tables),
                              "a mapping needs 'normal' and may have 'overtake', nothing else")

        def by_class(lap_index: int, fuel_mass_kg: float, overtake: bool) -> object:
            if overtake and "overtake" not in lap_tables:
                raise input_error(ConfigError, SOURCE, "lap_tables", sorted(lap_tables),
                                  "Overtake laps need an 'overtake' table")
            return lap_tables["overtake" if overtake else "normal"]
        return by_class
    return lambda lap_index, fuel_mass_kg, overtake: lap_tables


def grid_index(levels: np.ndarray, energy: float, field_name: str) -> int:
    """The index of the level ``energy`` [J] is on (to :data:`GRID_TOLERANCE` of a step)."""
    if isinstance(energy, bool) or not (isinstance(energy, (int, float, np.integer, np.floating))
                                        and math.isfinite(energy)):
        raise input_error(ConfigError, SOURCE, field_name, energy, "must be a finite energy [J]")
    i = int(np.argmin(np.abs(levels - energy)))
    step = float(np.min(np.diff(levels))) if levels.size > 1 else 1.0
    if abs(levels[i] - energy) > GRID_TOLERANCE * step:
        raise input_error(ConfigError, SOURCE, field_name, f"{energy:g} J",
                          f"is not a level of the lap tables ({levels[0]:g}-{levels[-1]:g} J, "
                          f"{levels.size} levels)")
    return i


@dataclass
class StintProblem:
    """The fastest stint of ``laps`` laps with the store carried from lap to lap.

    Parameters
    ----------
    laps : int
        Laps in the stint (N ≥ 1).
    lap_tables : callable, LapTable or mapping
        ``provider(lap_index, fuel_mass_kg, overtake)`` returning a :class:`LapTable` or
        ``(levels, times[, fuel_used])`` (lap_index 0-based, fuel mass [kg] at the lap's
        start); or one table for every lap; or ``{"normal": table, "overtake": table}``.
    start_energy : float
        Store energy at the start of lap 1 [J], a level of the tables.
    end_energy : float, optional
        Store energy required at the end of the last lap [J], a level of the tables;
        None (default): free.
    overtake_laps : sequence of int
        Lap numbers (1-based) run with Overtake (the provider's ``overtake`` flag).
    fuel_mass : float
        Fuel on board at the start of lap 1 [kg] (default 0: tables that ignore it).
    fuel_per_lap : float, optional
        Fuel each lap burns [kg]; default each table's ``fuel_used`` (0 if it has none).
    """

    laps: int
    lap_tables: object
    start_energy: float
    end_energy: float | None = None
    overtake_laps: Sequence[int] = ()
    fuel_mass: float = 0.0
    fuel_per_lap: float | None = None

    def __post_init__(self) -> None:
        if isinstance(self.laps, bool) or int(self.laps) != self.laps or self.laps < 1:
            raise input_error(ConfigError, SOURCE, "laps", self.laps, "must be an integer >= 1")
        self.laps = int(self.laps)
        given = list(self.overtake_laps)
        whole = all(isinstance(x, (int, np.integer)) and not isinstance(x, bool) for x in given)
        laps = sorted(set(int(x) for x in given)) if whole else []
        if not whole or len(laps) != len(given) or any(x < 1 or x > self.laps for x in laps):
            raise input_error(ConfigError, SOURCE, "overtake_laps", list(self.overtake_laps),
                              f"must be distinct lap numbers 1-{self.laps}")
        self.overtake = np.zeros(self.laps, dtype=bool)
        self.overtake[[x - 1 for x in laps]] = True
        for name in ("fuel_mass", "fuel_per_lap"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v >= 0):
                raise input_error(ConfigError, SOURCE, name, v, "must be >= 0 [kg]")
        self.provider = _provider(self.lap_tables)

    def tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Every lap's table, forward in fuel: ``levels`` (M,) [J], ``times`` (N, M, M)
        [s], the fuel mass at each lap's start (N,) and each lap's burn (N,) [kg]."""
        fuel = float(self.fuel_mass)
        levels, times = None, None
        mass, burn = np.zeros(self.laps), np.zeros(self.laps)
        for k in range(self.laps):
            what = f"lap {k + 1} table"
            table = as_lap_table(self.provider(k, fuel, bool(self.overtake[k])), what)
            if levels is None:
                levels = table.levels
                times = np.empty((self.laps, levels.size, levels.size))
            elif table.levels.shape != levels.shape or not np.allclose(
                    table.levels, levels, rtol=0.0, atol=GRID_TOLERANCE * _step(levels)):
                raise input_error(ConfigError, SOURCE, f"{what} levels", table.levels,
                                  "must be the levels of lap 1's table")
            times[k] = table.times
            mass[k] = fuel
            burn[k] = self.fuel_per_lap if self.fuel_per_lap is not None else (
                table.fuel_used or 0.0)
            fuel -= burn[k]
            if fuel < -1e-9:
                raise InfeasibleError(
                    f"{SOURCE}: fuel_mass: {self.fuel_mass:g} kg: runs out on lap {k + 1} "
                    f"(burn {burn[k]:g} kg on that lap)")
        return levels, times, mass, burn

    def solve(self) -> "StintResult":
        """Build the tables and run the DP.

        Raises
        ------
        ConfigError
            A table, the start or the end energy is invalid (one line).
        InfeasibleError
            No sequence of finite laps links the start to the end (or the fuel runs out).
        """
        t0 = run_clock()
        levels, times, mass, burn = self.tables()
        table_time = run_time(t0)
        t1 = run_clock()
        start = grid_index(levels, self.start_energy, "start_energy")
        end_cost = np.zeros(levels.size)
        if self.end_energy is not None:
            end_cost[:] = math.inf
            end_cost[grid_index(levels, self.end_energy, "end_energy")] = 0.0
        value, path = solve_levels(times, end_cost, start)
        runtime = run_time(t1)
        if not math.isfinite(value[0, start]):
            end = "any level" if self.end_energy is None else f"{self.end_energy:g} J"
            raise InfeasibleError(
                f"{SOURCE}: end_energy: {end}: no sequence of {self.laps} feasible laps "
                f"reaches it from {self.start_energy:g} J")
        lap_times = times[np.arange(self.laps), path[:-1], path[1:]]
        log.debug("stint DP: %d laps, %d levels, %.6f s in %.3f ms", self.laps, levels.size,
                  value[0, start], runtime * 1e3)
        return StintResult(self, levels, path, lap_times, mass, burn, value,
                           table_time=table_time, runtime=runtime)


def _step(levels: np.ndarray) -> float:
    return float(np.min(np.diff(levels))) if levels.size > 1 else 1.0


def solve_levels(times: np.ndarray, end_cost: np.ndarray, start: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The DP on plain arrays: the value function (N + 1, M) [s] and the level path
    (N + 1,) from ``start`` (the argmin path; meaningless where the value is inf)."""
    laps, m = times.shape[0], times.shape[1]
    value = np.empty((laps + 1, m))
    choice = np.empty((laps, m), dtype=np.int64)
    stint_backward(np.ascontiguousarray(times, dtype=float),
                   np.ascontiguousarray(end_cost, dtype=float), value, choice)
    path = np.zeros(laps + 1, dtype=np.int64)
    if math.isfinite(value[0, start]):
        stint_forward(choice, start, path)
    return value, path


@dataclass
class StintResult:
    """The fastest stint.

    Attributes
    ----------
    levels : ndarray (M,)
        The grid [J].
    path : ndarray of int (N + 1,)
        The level at the start of each lap and, last, at the end.
    lap_times : ndarray (N,)
        [s].
    fuel_mass, fuel_used : ndarray (N,)
        Fuel at each lap's start and burnt in it [kg].
    value : ndarray (N + 1, M)
        Least time from lap k at level i to the end [s].
    table_time, runtime : float
        Building the tables, and the DP [s] (without compilation).
    """

    problem: StintProblem
    levels: np.ndarray
    path: np.ndarray
    lap_times: np.ndarray
    fuel_mass: np.ndarray
    fuel_used: np.ndarray
    value: np.ndarray
    table_time: float = 0.0
    runtime: float = 0.0
    success: bool = field(default=True)

    @property
    def total_time(self) -> float:
        """[s]."""
        return float(np.sum(self.lap_times))

    @property
    def start_energy(self) -> np.ndarray:
        """Store energy at each lap's start [J]."""
        return self.levels[self.path[:-1]]

    @property
    def end_energy(self) -> np.ndarray:
        """Store energy at each lap's end [J]."""
        return self.levels[self.path[1:]]

    def to_frame(self) -> pd.DataFrame:
        """Per lap: lap number, Overtake, fuel at the start [kg], store energy at the start
        and the end [J], lap time and time at the lap's end [s]."""
        return pd.DataFrame({
            "lap": np.arange(1, self.lap_times.size + 1),
            "overtake": self.problem.overtake.copy(),
            "fuel_mass_kg": self.fuel_mass,
            "start_energy_j": self.start_energy,
            "end_energy_j": self.end_energy,
            "lap_time_s": self.lap_times,
            "total_time_s": np.cumsum(self.lap_times),
        })

    def summary(self) -> dict:
        return {
            "laps": int(self.lap_times.size), "levels": int(self.levels.size),
            "total_time_s": round(self.total_time, 4),
            "start_energy_mj": round(float(self.start_energy[0]) / 1e6, 4),
            "end_energy_mj": round(float(self.end_energy[-1]) / 1e6, 4),
            "overtake_laps": [int(k) + 1 for k in np.flatnonzero(self.problem.overtake)],
            "table_time_s": round(self.table_time, 4), "runtime_s": round(self.runtime, 6),
        }


def solve_stint(laps: int, lap_tables: object, start_energy: float, **options) -> StintResult:
    """One call: ``StintProblem(laps, lap_tables, start_energy, **options).solve()``."""
    return StintProblem(laps, lap_tables, start_energy, **options).solve()
