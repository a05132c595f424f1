"""The race, lap by lap: fuel burn, a standing start, pit stops and tyres.

A race of N laps (:func:`race_laps`) is driven with a :class:`Strategy`: the
laps at whose end the car stops, the fuel at the start and the fuel added at
each stop, and optionally a tyre compound per stint. Every lap is taken at its
own fuel load from the lap tables (:mod:`hybridlap.race.lap_table`):

* lap time and fuel of the flying lap for the KERS strategy (none, FCO, LTO),
  the store carried from lap to lap: the periodic lap, and what each of the
  first laps adds to it as the store settles from the layout's initial state (the pit laps carry the
  store too: they drive the flying lap's deployment);
* lap 1 starts from rest: the standing lap's extra time and fuel against the
  flying lap, from the car without deployment;
* a stop at the end of lap k adds Δin at lap k's fuel, the stationary time for
  the fuel added, and Δout at lap k + 1's fuel (:mod:`hybridlap.race.pit`);
* for a KERS strategy the standing start and the pit sides are those of the
  KERS car without deployment;
* tyres: ``offset + a·age + b·age²`` per lap with the stint's compound (age 0
  on the first lap of a stint; every stop changes the tyres).

The fuel at the end of every lap must stay at or above ``min_fuel_kg``, and
the fuel after a stop at or below the tank; :meth:`RaceModel.simulate`
raises :class:`hybridlap.InfeasibleError` naming the lap otherwise.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..exceptions import ConfigError, InfeasibleError, input_error
from ..kers import DEFAULT_KERS, DEFAULT_RULES
from ..solver.lap import kers_car, packed, run_kernel
from ..track import Track
from ..vehicle import Car
from .lap_table import STRATEGIES, LapTable, build_lap_table, refine_table
from .pit import pit_geometry, pit_in_loss, pit_out_loss
from .kernel import (C_ADDED, C_BURN, C_FLY, C_FUEL, C_IN, C_KERS, C_OUT, C_STAND, C_STAT,
                     C_TIME, C_TYRE, N_COLUMNS, race_kernel, stationary_time, stint_fuels)
from .settings import RaceSettings, race_settings


def race_laps(track: Track, settings: RaceSettings) -> int:
    """Laps of the race: ``settings.laps``, or the least whole number of laps
    that exceeds ``race_distance_km`` (2009 Sporting Regulations, art. 5.3), counted
    on the real circuit's length where it is known
    (:func:`hybridlap.track.search.reference_length`: the database layouts are
    shorter than the real circuits), else on the track's own length."""
    if settings.laps is not None:
        return int(settings.laps)
    from ..track.search import reference_length

    length = reference_length(track) or track.length
    return int(math.floor(settings.race_distance_km * 1e3 / length)) + 1


@dataclass(frozen=True)
class Strategy:
    """A race strategy.

    Attributes
    ----------
    stop_laps : tuple of int
        Laps (1-based, increasing) at whose end the car stops.
    fuel_loads_kg : tuple of float
        Fuel at the start, then the fuel added at each stop [kg].
    compounds : tuple of str
        Tyre compound of each stint (empty without a tyre model).
    """

    stop_laps: tuple[int, ...]
    fuel_loads_kg: tuple[float, ...]
    compounds: tuple[str, ...] = ()

    @property
    def stops(self) -> int:
        return len(self.stop_laps)

    def describe(self) -> str:
        laps = "-".join(str(s) for s in self.stop_laps) or "no stop"
        fuel = "/".join(f"{f:.1f}" for f in self.fuel_loads_kg)
        tyres = f", {'-'.join(self.compounds)}" if self.compounds else ""
        return f"{self.stops} stop{'s' if self.stops != 1 else ''} ({laps}), {fuel} kg{tyres}"


@dataclass
class RaceTables:
    """The tables a race is built from (see the module)."""

    flying: LapTable
    standing: LapTable
    pit_in: LapTable
    pit_out: LapTable


class RaceModel:
    """A car, a track, a KERS strategy and the race settings, with their tables.

    Parameters
    ----------
    car, track : Car, Track
    strategy : {"none", "fco", "lto"}
        KERS use on every flying lap.
    kers, rules : str or model
        KERS layout and rules (ignored for ``none``).
    settings : RaceSettings or dict
        See :mod:`hybridlap.race.settings`.
    progress : callable, optional
        Called with (label, laps simulated) while the tables are built.
    """

    def __init__(self, car: Car, track: Track, strategy: str = "none", kers=DEFAULT_KERS,
                 rules=DEFAULT_RULES, settings: RaceSettings | dict | None = None, progress=None):
        if strategy not in STRATEGIES:
            raise input_error(ConfigError, "race", "strategy", strategy,
                              f"must be one of {', '.join(STRATEGIES)}")
        self.car, self.track, self.strategy = car, track, strategy
        self.kers, self.rules = kers, rules
        self.settings = race_settings(settings)
        s = self.settings
        self.laps = race_laps(track, s)
        self.tank = float(car.mass.fuel_tank_kg if s.tank_kg is None else s.tank_kg)
        self.min_fuel = float(s.min_fuel_kg)
        if self.min_fuel >= self.tank:
            raise input_error(ConfigError, "race", "min_fuel_kg", self.min_fuel,
                              f"must be below the tank ({self.tank:g} kg)")
        self.geometry = pit_geometry(track, s)
        if strategy == "none":
            self.race_car = car
        else:
            from ..kers import load_kers

            self.race_car = kers_car(car, load_kers(kers) if isinstance(kers, str) else kers)
        self.compounds = {c.name: c for c in s.compounds}
        self.tables = self._build_tables(progress)
        self._arrays: tuple | None = None
        self._stint_fuels: dict = {}

    def with_laps(self, laps: int) -> "RaceModel":
        """The same car, track, strategy and tables for a race of ``laps`` laps."""
        if int(laps) != laps or laps < 1:
            raise input_error(ConfigError, "race", "laps", laps, "must be an integer >= 1")
        other = copy.copy(self)
        other.laps = int(laps)
        other.settings = self.settings.model_copy(update={"laps": int(laps)})
        other._stint_fuels = {}
        return other

    # ------------------------------------------------------------------ tables
    def mass(self, fuel: float) -> float:
        """Vehicle mass [kg] of the race car with ``fuel`` [kg] on board."""
        return self.race_car.mass.car_with_driver_kg + float(fuel)

    def _build_tables(self, progress) -> RaceTables:
        def report(label):
            return None if progress is None else (lambda k: progress(label, k))

        flying = build_lap_table(self.car, self.track, self.strategy, self.kers, self.rules,
                                 fuel_max=self.tank, progress=report("flying lap"))
        car, track, g, method = self.race_car, self.track, self.geometry, self.settings.pit_model

        def standing(fuel):
            arrays = packed(car, self.mass(fuel))
            lap0 = run_kernel(arrays, track, standing_start=True)
            lap = run_kernel(arrays, track)
            return {"extra_time": lap0.lap_time - lap.lap_time,
                    "extra_fuel": lap0.fuel_used - lap.fuel_used}

        stand = refine_table("standing start", standing, 0.0, self.tank,
                             progress=report("standing start"))
        p_in = refine_table("pit in", lambda f: {"loss": pit_in_loss(car, track, g, self.mass(f),
                                                                      method)},
                            0.0, self.tank, progress=report("pit in"))
        p_out = refine_table("pit out", lambda f: {"loss": pit_out_loss(car, track, g,
                                                                         self.mass(f), method)},
                             0.0, self.tank, progress=report("pit out"))
        return RaceTables(flying, stand, p_in, p_out)

    # ------------------------------------------------------------------ per lap
    @property
    def arrays(self) -> tuple:
        """The tables as the kernel takes them (see :mod:`hybridlap.race.kernel`)."""
        if self._arrays is None:
            t = self.tables
            self._arrays = (t.flying.fuel, t.flying.lap_time, t.flying.lap_fuel,
                            t.flying.kers_released, t.standing.fuel,
                            t.standing.values["extra_time"], t.standing.values["extra_fuel"],
                            t.pit_in.fuel, t.pit_in.values["loss"], t.pit_out.fuel,
                            t.pit_out.values["loss"],
                            self.settings.limits(self.tank, self.min_fuel),
                            t.flying.transition("time"), t.flying.transition("fuel"),
                            t.flying.transition("kers"))
        return self._arrays

    @property
    def transition_laps(self) -> int:
        """Laps at the start of the race before the store settles to its periodic lap
        (:attr:`LapTable.transition_laps` of the flying lap)."""
        return self.tables.flying.transition_laps

    @property
    def limits(self) -> np.ndarray:
        """The kernel's ``limits`` (:meth:`RaceSettings.limits`)."""
        return self.arrays[11]

    def stationary(self, added):
        """Stationary time [s] of a stop that adds ``added`` [kg]."""
        return float(stationary_time(float(added), self.limits))

    def stint_fuels(self, first: bool = False, end_fuel: float | None = None,
                    start_lap: int | None = None) -> np.ndarray:
        """Fuel [kg] a stint of r = 0..laps laps needs at its start to end with
        ``end_fuel`` (default the minimum); it starts on lap ``start_lap`` (1-based),
        default lap 1 when ``first`` (from rest), else a lap after the first laps of
        the race (whose store has settled); ``inf`` where it would not fit in the
        tank. Computed once per (start lap, end fuel) and read-only."""
        end = self.min_fuel if end_fuel is None else float(end_fuel)
        settled = max(self.transition_laps, 1) + 1
        start = 1 if first else (settled if start_lap is None else int(start_lap))
        start = min(max(start, 1), settled)
        key = (start, end)
        cache = self._stint_fuels
        if key not in cache:
            a = self.arrays
            out = np.empty(self.laps + 1)
            stint_fuels(self.laps, end, start, a[0], a[2], a[4], a[6], a[13], self.tank, out)
            out.flags.writeable = False
            cache[key] = out
        return cache[key]

    def minimal_strategy(self, stop_laps, compounds=()) -> Strategy:
        """The strategy with these stops whose every stint ends at the minimum fuel."""
        return self.strategy_with_reserves(stop_laps, [self.min_fuel] * (len(stop_laps) + 1),
                                           compounds)

    def strategy_with_reserves(self, stop_laps, end_fuels, compounds=()) -> Strategy:
        """The strategy with these stops whose stints end with ``end_fuels`` [kg]
        (one per stint; the last at the minimum for the least fuel)."""
        stops = tuple(int(x) for x in stop_laps)
        self._check_stops(stops)
        bounds = (0,) + stops + (self.laps,)
        if len(end_fuels) != len(bounds) - 1:
            raise input_error(ConfigError, "race", "end_fuels", list(end_fuels),
                              f"needs {len(bounds) - 1} values (one per stint)")
        loads = []
        for j, (a, b) in enumerate(zip(bounds, bounds[1:])):
            need = float(self.stint_fuels(end_fuel=end_fuels[j], start_lap=a + 1)[b - a])
            loads.append(need if j == 0 else need - float(end_fuels[j - 1]))
        return Strategy(stops, tuple(loads), tuple(compounds))

    def tyre_array(self, strategy: Strategy) -> np.ndarray:
        """(stints, 3) tyre-loss coefficients of the strategy's compounds."""
        out = np.zeros((strategy.stops + 1, 3))
        for j, name in enumerate(strategy.compounds):
            c = self.compounds[name]
            out[j] = (c.offset_s, c.degradation_s_per_lap, c.degradation_s_per_lap2)
        return out

    # ------------------------------------------------------------------ the race
    def run(self, strategy: Strategy) -> tuple[int, np.ndarray]:
        """(status, laps) from :func:`hybridlap.race.kernel.race_kernel`, unchecked."""
        out = np.zeros((self.laps, N_COLUMNS))
        status = race_kernel(self.laps, np.asarray(strategy.stop_laps, dtype=np.int64),
                             np.asarray(strategy.fuel_loads_kg, dtype=float),
                             self.tyre_array(strategy), *self.arrays, out)
        return int(status), out

    def simulate(self, strategy: Strategy) -> pd.DataFrame:
        """The race lap by lap (see the module); raises :class:`InfeasibleError` if the
        strategy runs below the minimum fuel, overfills the tank or wears a tyre
        past its life."""
        self._check(strategy)
        status, out = self.run(strategy)
        if status != 0:
            raise InfeasibleError(self.infeasible_reason(strategy, status, out))
        frame = pd.DataFrame({
            "lap": np.arange(1, self.laps + 1), "fuel_start_kg": out[:, C_FUEL],
            "mass_kg": self.race_car.mass.car_with_driver_kg + out[:, C_FUEL],
            "lap_time_s": out[:, C_TIME], "flying_lap_s": out[:, C_FLY],
            "standing_start_s": out[:, C_STAND], "tyre_loss_s": out[:, C_TYRE],
            "pit_in_s": out[:, C_IN], "stationary_s": out[:, C_STAT],
            "pit_out_s": out[:, C_OUT], "fuel_used_kg": out[:, C_BURN],
            "fuel_end_kg": out[:, C_FUEL] - out[:, C_BURN], "fuel_added_kg": out[:, C_ADDED],
            "kers_released_kj": out[:, C_KERS] / 1e3})
        stops = np.asarray(strategy.stop_laps, dtype=int)
        frame["pit"] = frame["lap"].isin(stops)
        frame["stint"] = 1 + np.searchsorted(stops, frame["lap"].to_numpy(), side="left")
        frame["compound"] = [strategy.compounds[s - 1] if strategy.compounds else "-"
                             for s in frame["stint"]]
        starts = np.concatenate(([1], stops + 1))
        frame["tyre_age"] = frame["lap"] - starts[frame["stint"] - 1]
        frame["race_time_s"] = frame["lap_time_s"].cumsum()
        return frame

    def infeasible_reason(self, strategy: Strategy, status: int, out: np.ndarray) -> str:
        what = f"race: strategy {strategy.describe()}"
        if status < 0:
            lap = -status
            end = out[lap - 1, C_FUEL] - out[lap - 1, C_BURN] if lap > 1 else float("nan")
            return (f"{what} runs dry on lap {lap}: it would end below the "
                    f"{self.min_fuel:g} kg minimum" + (f" ({end:.2f} kg)" if lap > 1 else ""))
        if status >= 2000:
            return f"{what}: lap {status - 2000} would start outside 0-{self.tank:g} kg of fuel"
        return f"{what}: the stop after lap {status - 1000} overfills the {self.tank:g} kg tank"

    def _check_stops(self, laps) -> None:
        if any(b <= a for a, b in zip(laps, laps[1:])) or (laps and not (
                1 <= laps[0] and laps[-1] < self.laps)):
            raise input_error(ConfigError, "race", "stop_laps", list(laps),
                              f"must increase within 1..{self.laps - 1}")

    def _check(self, strategy: Strategy) -> None:
        k = len(strategy.stop_laps)
        if len(strategy.fuel_loads_kg) != k + 1:
            raise input_error(ConfigError, "race", "fuel_loads_kg", list(strategy.fuel_loads_kg),
                              f"needs {k + 1} values (start, then one per stop)")
        if any(f < 0 for f in strategy.fuel_loads_kg):
            raise input_error(ConfigError, "race", "fuel_loads_kg", list(strategy.fuel_loads_kg),
                              "must be >= 0")
        self._check_stops(strategy.stop_laps)
        if self.compounds:
            if len(strategy.compounds) != k + 1:
                raise input_error(ConfigError, "race", "compounds", list(strategy.compounds),
                                  f"needs {k + 1} names (one per stint)")
            for c in strategy.compounds:
                if c not in self.compounds:
                    raise input_error(ConfigError, "race", "compound", c,
                                      f"unknown; known: {', '.join(self.compounds)}")
            bounds = (0,) + tuple(strategy.stop_laps) + (self.laps,)
            for j, (a, b) in enumerate(zip(bounds, bounds[1:])):
                life = self.compounds[strategy.compounds[j]].max_laps
                if life is not None and b - a > life:
                    raise InfeasibleError(f"race: strategy {strategy.describe()}: stint {j + 1} "
                                          f"runs {b - a} laps on {strategy.compounds[j]} tyres, "
                                          f"whose life is {life} laps")
        elif strategy.compounds:
            raise input_error(ConfigError, "race", "compounds", list(strategy.compounds),
                              "given but the settings define no compounds")

    @staticmethod
    def summary(frame: pd.DataFrame) -> dict:
        """Race time [s] and race fuel (RFC) [kg] of a simulated race."""
        return {"race_time_s": float(frame["lap_time_s"].sum()),
                "race_fuel_kg": float(frame["fuel_used_kg"].sum())}


__all__ = ["RaceModel", "RaceTables", "Strategy", "race_laps"]
