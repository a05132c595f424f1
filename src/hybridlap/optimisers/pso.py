"""Pit stop optimiser (PSO): the paper's brute force and an exact optimiser.

SAE 2008-01-2964, "Pit stop optimizer". A :class:`RaceProblem` holds a car, a
track, a KERS strategy (none, FCO or LTO) and the race settings; building it
builds the lap tables (the paper's step 1, :class:`hybridlap.race.RaceModel`).
:meth:`RaceProblem.solve` returns a :class:`RaceResult`:

``brute-force``
    The paper's method: every strategy with 1 and 2 stops (or the counts
    asked for) at every pair of laps, each stint fuelled to end at the
    minimum fuel, is raced lap by lap (:meth:`RaceModel.simulate`'s kernel)
    and its race time and race fuel (RFC) recorded. With compounds, every
    compound sequence too.
``exact``
    Dynamic programming over stints (:mod:`hybridlap.optimisers.pso_kernel`)
    for 0 to 4 stops at once: the global best and the best for each number of
    stops, with tyre compounds and the two-compound rule. It equals the brute
    force wherever both run (tested).

Fuel loads: by default every stint ends at the minimum fuel. More fuel on
board is never faster (the lap tables increase with the load; tested), so
carrying fuel can only pay by shortening a later refuelling: it costs about
0.035 s per kg per lap carried and saves 1/(ρ q) ≈ 0.11 s per kg at a
refuelling-limited stop (nothing at one set by the tyre change). Both methods
search the just-enough loads; ``reserve_step`` lets the exact method also
choose the fuel each stint ends with on a grid (on Catalunya, Monza and
Silverstone with the default rig it finds nothing better; with a slow rig it
does, tested).
"""

from __future__ import annotations

import copy
import itertools
import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..compilation import run_clock, run_time
from ..exceptions import ConfigError, InfeasibleError, input_error
from ..kers import DEFAULT_KERS, DEFAULT_RULES
from ..race.kernel import C_BURN, C_TIME
from ..race.model import RaceModel, Strategy
from ..race.pit import pit_in_loss, pit_out_loss
from ..validation import check_option, check_size
from ..track import Track
from ..vehicle import Car
from .pso_kernel import stint_dp

METHODS = ("brute-force", "exact")
"""The pit stop optimiser's methods (see the module)."""
MAX_STOPS = 4
"""Most stops the exact method searches."""


@dataclass(frozen=True)
class PSODefaults:
    """The pit stop optimiser's defaults, in one place: :meth:`RaceProblem.solve` and the
    ``hybridlap race`` options read them from here.

    Attributes
    ----------
    strategy : str
        KERS use on every flying lap (``"none"``, ``"fco"``, ``"lto"``).
    method : str
        One of :data:`METHODS`.
    brute_force_stops : tuple of int
        The stop counts the brute force races (the paper's 1- and 2-stop strategies).
    exact_stops : tuple of int
        The stop counts the exact method searches (0 to :data:`MAX_STOPS`).
    reserve_max : float
        With a reserve grid, the most fuel a stint may end with above the minimum [kg].
    """

    strategy: str = "none"
    method: str = "exact"
    brute_force_stops: tuple[int, ...] = (1, 2)
    exact_stops: tuple[int, ...] = tuple(range(MAX_STOPS + 1))
    reserve_max: float = 10.0


DEFAULTS = PSODefaults()


def default_stops(method: str) -> tuple[int, ...]:
    """The stop counts that ``method`` searches unless told otherwise."""
    return DEFAULTS.brute_force_stops if method == "brute-force" else DEFAULTS.exact_stops


@dataclass
class RaceProblem:
    """The race to optimise (see the module).

    Parameters
    ----------
    car, track : Car, Track
    strategy : {"none", "fco", "lto"}
        KERS use on every flying lap.
    kers, rules : str or model
        KERS layout and rules.
    settings : RaceSettings or dict, optional
        Laps, tank, minimum fuel, pit stop and tyres
        (:mod:`hybridlap.race.settings`).
    progress : callable, optional
        Called with (label, count) while the tables are built.
    """

    car: Car
    track: Track
    strategy: str = DEFAULTS.strategy
    kers: object = DEFAULT_KERS
    rules: object = DEFAULT_RULES
    settings: object = None
    progress: object = field(default=None, repr=False)

    def __post_init__(self) -> None:
        t0 = run_clock()
        self.model = RaceModel(self.car, self.track, self.strategy, self.kers, self.rules,
                               self.settings, self.progress)
        self.table_runtime = run_time(t0)

    @property
    def laps(self) -> int:
        return self.model.laps

    def with_laps(self, laps: int) -> "RaceProblem":
        """This problem over ``laps`` laps, reusing its lap tables."""
        other = copy.copy(self)
        other.model = self.model.with_laps(laps)
        return other

    # ------------------------------------------------------------------ pieces
    def stint_arrays(self, reserve_step: float | None = None,
                     reserve_max: float = DEFAULTS.reserve_max) -> dict:
        """The arrays of :mod:`hybridlap.optimisers.pso_kernel` for end levels
        ``min_fuel + r * reserve_step`` up to ``reserve_max`` [kg] above it
        (just the minimum when ``reserve_step`` is None)."""
        m = self.model
        a = m.arrays
        n = m.laps
        levels = [0.0] if not reserve_step else list(
            np.arange(0.0, reserve_max + 1e-9, float(reserve_step)))
        end = np.array([m.min_fuel + x for x in levels])
        n_r = len(end)
        n_s = max(m.transition_laps, 1) + 1   # a stint starts on lap 1, on one of the first
        #                                     laps, or later
        times = np.full((n_s, n_r, n + 1), np.inf)
        start = np.full((n_s, n_r, n + 1), np.inf)
        loss_out = np.full((n_s, n_r, n + 1), np.inf)
        loss_in = np.full((n_s, n_r), np.inf)
        for r, e in enumerate(end):
            for j in range(n_s):
                need = m.stint_fuels(end_fuel=e, start_lap=j + 1)
                ok = np.isfinite(need) & (need <= m.tank + 1e-9)
                times[j, r] = np.where(ok, _stint_times(m, need, j + 1, e), np.inf)
                start[j, r] = np.where(ok, need, np.inf)
                loss_out[j, r] = np.where(ok, np.interp(np.where(ok, need, 0.0), a[9], a[10]),
                                          np.inf)
                # the in-lap: the last lap of a stint, on lap j + 1 of the race
                if ok[1]:
                    loss_in[j, r] = float(np.interp(need[1], a[7], a[8]))
        names = list(m.compounds)
        tyre = np.zeros((max(len(names), 1), n + 1))
        for j, name in enumerate(names):
            c = m.compounds[name]
            tyre[j, 1:] = np.cumsum(c.loss(np.arange(n)))
            if c.max_laps is not None:
                tyre[j, c.max_laps + 1:] = np.inf
        return {"end_fuel": end, "times": times, "start_fuel": start, "loss_in": loss_in,
                "loss_out": loss_out, "tyre": tyre, "compounds": names}

    # ------------------------------------------------------------------ solve
    def solve(self, method: str = DEFAULTS.method, stops=None, progress=None,
              reserve_step: float | None = None,
              reserve_max: float = DEFAULTS.reserve_max) -> "RaceResult":
        """Optimise the strategy; ``stops`` is the stop counts to search
        (default :func:`default_stops`: 1 and 2 for the brute force, 0 to 4 for the
        exact method).

        ``reserve_step`` [kg] lets the exact method also choose the fuel each
        stint ends with, on a grid of that step up to ``reserve_max`` [kg] above
        the minimum (default: every stint ends at the minimum, as the brute
        force's strategies do)."""
        if method not in METHODS:
            raise input_error(ConfigError, "race", "method", method,
                              f"must be one of {', '.join(METHODS)}")
        laps = self.laps
        if stops is None:
            stops = tuple(s for s in default_stops(method) if s < laps)
            if not stops:
                raise input_error(ConfigError, "race", "laps", laps,
                                  f"a race of {laps} lap{'s' if laps != 1 else ''} has no "
                                  "room for the brute force's 1- and 2-stop strategies; use "
                                  "--method exact (0 stops) or more laps")
        stops = tuple(sorted({int(s) for s in stops}))
        if any(s < 0 for s in stops) or (method == "exact" and max(stops) > MAX_STOPS):
            limit = MAX_STOPS if method == "exact" else laps - 1
            raise input_error(ConfigError, "race", "stops", list(stops),
                              f"must be within 0..{limit}")
        if any(s >= laps for s in stops):
            raise input_error(ConfigError, "race", "stops", max(stops),
                              f"a race of {laps} lap{'s' if laps != 1 else ''} can stop at "
                              f"most {laps - 1} times (at the end of a lap but the last)")
        t0 = run_clock()
        if method == "brute-force":
            self._check_brute_force(stops)
            table = self._brute_force(stops, progress)
        else:
            if reserve_step is not None:
                reserve_step = check_option(reserve_step, "reserve_step", "race",
                                            "reserve_step")
            self._check_exact(stops, reserve_step, reserve_max)
            table = self._exact(stops, reserve_step, reserve_max)
        runtime = run_time(t0)
        return RaceResult.from_table(self, method, stops, table, runtime)

    def _check_brute_force(self, stops) -> None:
        """The size ceiling of the brute force (:data:`hybridlap.validation.CEILINGS`), before
        it starts."""
        n_c = len(self.model.compounds)
        total = sum(math.comb(self.laps - 1, k) * (n_c ** (k + 1) if n_c else 1) for k in stops)
        check_size("race_strategies", total, "race", f"{self.laps} laps, stops {list(stops)}")

    def _check_exact(self, stops, reserve_step, reserve_max) -> None:
        """The size ceilings of the stint DP (:data:`hybridlap.validation.CEILINGS`), before
        its arrays are allocated."""
        n_r = 1 if not reserve_step else int(reserve_max / reserve_step) + 1
        n_c = max(len(self.model.compounds), 1)
        k = max(stops)
        cells = (k + 1) * (self.laps + 1) * n_r * (1 << n_c)
        detail = (f"{k + 1} stop counts x {self.laps + 1} laps x {n_r} fuel levels x "
                  f"{1 << n_c} compound sets")
        check_size("race_cells", cells, "race", detail)
        check_size("race_work", max(k, 1) * self.laps ** 2 * n_r ** 2 * n_c * (1 << n_c),
                   "race", detail)

    def _sequences(self, k: int):
        names = list(self.model.compounds)
        if not names:
            return [()]
        seqs = itertools.product(names, repeat=k + 1)
        if self.model.settings.two_compounds:
            return [s for s in seqs if len(set(s)) >= 2]
        return list(seqs)

    def _brute_force(self, stops, progress) -> pd.DataFrame:
        m = self.model
        rows = []
        sequences = {k: self._sequences(k) for k in stops}
        total = sum(math.comb(m.laps - 1, k) * len(sequences[k]) for k in stops)
        done = 0
        for k in stops:
            seqs = sequences[k]
            for laps in itertools.combinations(range(1, m.laps), k):
                base = m.minimal_strategy(laps)
                for seq in seqs:
                    strategy = Strategy(base.stop_laps, base.fuel_loads_kg, seq)
                    rows.append(self._evaluate(strategy))
                    done += 1
                if progress is not None and (done % 256 == 0 or done == total):
                    progress(done, total)
        return pd.DataFrame(rows)

    def _evaluate(self, strategy: Strategy) -> dict:
        m = self.model
        row = {"stops": strategy.stops, "stop_laps": strategy.stop_laps,
               "fuel_loads_kg": strategy.fuel_loads_kg, "compounds": strategy.compounds}
        reason = ""
        if not all(np.isfinite(strategy.fuel_loads_kg)) or strategy.fuel_loads_kg[0] > m.tank:
            reason = "a stint's fuel does not fit in the tank"
        else:
            try:
                m._check(strategy)
                status, out = m.run(strategy)
                if status != 0:
                    reason = m.infeasible_reason(strategy, status, out)
            except InfeasibleError as exc:
                reason = str(exc)
        if reason:
            row.update(race_time_s=np.inf, race_fuel_kg=np.nan, feasible=False, reason=reason)
        else:
            row.update(race_time_s=float(out[:, C_TIME].sum()),
                       race_fuel_kg=float(out[:, C_BURN].sum()),
                       feasible=True, reason="")
        return row

    def _exact(self, stops, reserve_step=None,
               reserve_max=DEFAULTS.reserve_max) -> pd.DataFrame:
        m = self.model
        s = self.stint_arrays(reserve_step, reserve_max)
        k_max = max(stops)
        n_c = s["tyre"].shape[0]
        n_r = len(s["end_fuel"])
        value = np.empty((k_max + 1, m.laps + 1, n_r, 1 << n_c))
        parent = np.empty((k_max + 1, m.laps + 1, n_r, 1 << n_c, 4), dtype=np.int64)
        stint_dp(m.laps, k_max, s["end_fuel"], s["times"], s["start_fuel"], s["tyre"],
                 s["loss_in"], s["loss_out"], m.limits, value, parent)
        need = 2 if m.settings.two_compounds else 1
        rows = []
        for k in stops:
            masks = [mm for mm in range(1 << n_c) if bin(mm).count("1") >= need]
            best = min(masks, key=lambda mm: value[k, m.laps, 0, mm])
            if not np.isfinite(value[k, m.laps, 0, best]):
                rows.append({"stops": k, "stop_laps": (), "fuel_loads_kg": (), "compounds": (),
                             "race_time_s": np.inf, "race_fuel_kg": np.nan, "feasible": False,
                             "reason": f"no {k}-stop strategy fits the {m.tank:g} kg tank"})
                continue
            laps, levels, seq = _walk_back(parent, k, m.laps, best)
            names = s["compounds"]
            strategy = m.strategy_with_reserves(
                laps, [s["end_fuel"][r] for r in levels],
                tuple(names[c] for c in seq) if names else ())
            row = self._evaluate(strategy)
            row["dp_race_time_s"] = float(value[k, m.laps, 0, best])
            rows.append(row)
        return pd.DataFrame(rows)


def _stint_times(model: RaceModel, need: np.ndarray, start_lap: int,
                 end_fuel: float) -> np.ndarray:
    """Time [s] of a stint of r = 0..laps laps starting on lap ``start_lap`` with
    ``need[r]`` [kg] (:meth:`RaceModel.stint_fuels` for it, ending at ``end_fuel``): each
    lap at its own fuel, with the standing start and the first laps' transition
    (:mod:`hybridlap.race.kernel`), without tyres and pit losses."""
    a = model.arrays
    k = model.transition_laps
    n = need.shape[0] - 1
    later = model.stint_fuels(end_fuel=end_fuel, start_lap=max(k, 1) + 1)
    ok = np.isfinite(later)
    # a settled stint of q laps: its laps start with later[q], later[q - 1], ..., later[1]
    t_lap = np.where(ok, np.interp(np.where(ok, later, 0.0), a[0], a[1]), np.inf)
    settled = np.concatenate(([0.0], np.cumsum(t_lap[1:])))
    if start_lap > max(k, 1):
        return settled
    r = np.arange(n + 1)
    # the laps of the stint up to the last of the first laps (lap 1 is one of them)
    special = np.minimum(r, max(k, 1) - start_lap + 1)
    fuel = np.where(np.isfinite(need), need, 0.0).astype(float)
    total = np.zeros(n + 1)
    for o in range(int(special.max(initial=0))):
        lap = start_lap + o
        on = o < special
        burn = np.interp(fuel, a[0], a[2])
        t = np.interp(fuel, a[0], a[1])
        if lap == 1:
            t = t + np.interp(fuel, a[4], a[5])
            burn = burn + np.interp(fuel, a[4], a[6])
        if lap <= k:
            t = t + np.interp(fuel, a[0], a[12][lap - 1])
            burn = burn + np.interp(fuel, a[0], a[13][lap - 1])
        total = np.where(on, total + t, total)
        fuel = np.where(on, fuel - burn, fuel)
    out = np.where(np.isfinite(need), total + settled[r - special], np.inf)
    out[0] = 0.0
    return out


def _walk_back(parent, k, n, mask):
    """(stop laps, end level of each stint, compound of each stint) of the DP's best."""
    laps, levels, seq = [], [0], []
    r = 0
    while True:
        prev, prev_r, prev_mask, c = parent[k, n, r, mask]
        seq.append(int(c))
        if k == 0:
            break
        laps.append(int(prev))
        levels.append(int(prev_r))
        k, n, r, mask = k - 1, int(prev), int(prev_r), int(prev_mask)
    return tuple(reversed(laps)), tuple(reversed(levels)), tuple(reversed(seq))


@dataclass
class RaceResult:
    """The best strategies found.

    Attributes
    ----------
    best : Strategy
        The fastest feasible strategy over the stop counts searched.
    race_time, race_fuel : float
        Its race time [s] and race fuel (RFC) [kg].
    by_stops : DataFrame
        The best strategy for each number of stops (infeasible counts marked).
    strategies : DataFrame
        Every strategy evaluated (brute force), or ``by_stops`` (exact).
    laps : DataFrame
        The best strategy lap by lap (:meth:`RaceModel.simulate`).
    pit_model_check : dict
        The best strategy's pit losses with the exact and the approximate
        pit-lap model, and their difference [s].
    runtime, table_runtime : float
        Optimiser and lap-table times [s].
    """

    problem: RaceProblem
    method: str
    stops_searched: tuple
    best: Strategy
    race_time: float
    race_fuel: float
    by_stops: pd.DataFrame
    strategies: pd.DataFrame
    laps: pd.DataFrame
    pit_model_check: dict
    runtime: float
    table_runtime: float

    @classmethod
    def from_table(cls, problem: RaceProblem, method: str, stops, table: pd.DataFrame,
                   runtime: float) -> "RaceResult":
        m = problem.model
        feasible = table[table["feasible"]]
        if feasible.empty:
            raise InfeasibleError(why_infeasible(problem, stops, table))
        rows = []
        for k in stops:
            part = table[table["stops"] == k]
            ok = part[part["feasible"]]
            if ok.empty:
                first = part.iloc[0] if len(part) else None
                rows.append({"stops": k, "stop_laps": (), "fuel_loads_kg": (), "compounds": (),
                             "race_time_s": np.inf, "race_fuel_kg": np.nan, "feasible": False,
                             "reason": "" if first is None else first["reason"]})
            else:
                rows.append(ok.loc[ok["race_time_s"].idxmin()].to_dict())
        by_stops = pd.DataFrame(rows)
        top = feasible.loc[feasible["race_time_s"].idxmin()]
        best = Strategy(tuple(top["stop_laps"]), tuple(top["fuel_loads_kg"]),
                        tuple(top["compounds"]))
        laps = m.simulate(best)
        summary = m.summary(laps)
        return cls(problem, method, tuple(stops), best, summary["race_time_s"],
                   summary["race_fuel_kg"], by_stops, table, laps, _pit_check(m, laps), runtime,
                   problem.table_runtime)

    def summary(self) -> dict:
        p, m = self.problem, self.problem.model
        best = {int(r.stops): ({"stop_laps": list(r.stop_laps),
                                "fuel_loads_kg": [round(f, 3) for f in r.fuel_loads_kg],
                                "compounds": list(r.compounds),
                                "race_time_s": round(float(r.race_time_s), 3),
                                "race_fuel_kg": round(float(r.race_fuel_kg), 3)}
                               if r.feasible else None)
                for r in self.by_stops.itertuples()}
        return {
            "car": p.car.name, "track": p.track.name, "strategy": p.strategy,
            "kers": None if p.strategy == "none" else str(getattr(p.kers, "name", p.kers)),
            "method": self.method, "laps": m.laps, "stops": self.best.stops,
            "stop_laps": list(self.best.stop_laps),
            "fuel_loads_kg": [round(f, 3) for f in self.best.fuel_loads_kg],
            "compounds": list(self.best.compounds),
            "race_time_s": round(self.race_time, 3), "race_fuel_kg": round(self.race_fuel, 3),
            "best_by_stops": {str(k): v for k, v in best.items()},
            "infeasible_stops": {str(int(r.stops)): str(r.reason)
                                 for r in self.by_stops.itertuples() if not r.feasible},
            "strategies_evaluated": int(len(self.strategies)),
            "strategies_infeasible": int((~self.strategies["feasible"].astype(bool)).sum()),
            "pit_model_check": {k: round(v, 3) for k, v in self.pit_model_check.items()},
            "runtime_s": round(self.runtime, 4), "table_runtime_s": round(self.table_runtime, 3),
        }

    def to_frame(self) -> pd.DataFrame:
        """The best strategy lap by lap (``hybridlap race``'s ``race_laps.csv``): a copy
        of :attr:`laps`."""
        return self.laps.copy()

    def strategies_frame(self) -> pd.DataFrame:
        """Every feasible strategy evaluated, for a CSV file (``strategies.csv``):
        :attr:`strategies` with the stop laps, fuel loads and compounds as text
        (:func:`strategy_text`). An infeasible strategy has no race time, and a CSV file
        holds no NaN or inf: those are counted in the summary
        (``strategies_infeasible``), with their reasons in :attr:`strategies`."""
        return strategy_text(_feasible_rows(self.strategies))

    def by_stops_frame(self) -> pd.DataFrame:
        """The best strategy for each number of stops that has a feasible one, for a CSV
        file (``best_by_stops.csv``): :attr:`by_stops` through :func:`strategy_text`; the
        others are the summary's ``infeasible_stops``, with their reasons."""
        return strategy_text(_feasible_rows(self.by_stops))

    def lap_table_frame(self) -> pd.DataFrame:
        """The flying lap's table against the fuel on board (``lap_table.csv``): fuel [kg],
        the periodic lap's time [s], fuel [kg] and KERS energy released [J] (the store
        carried from lap to lap), and what each of the race's first laps adds to them
        while the store settles (``extra_time_j`` [s], ``extra_fuel_j`` [kg],
        ``extra_kers_j`` [J]; none without KERS)."""
        return self.problem.model.tables.flying.frame()

    def plot(self) -> list:
        """The result's figures (see :mod:`hybridlap.plotting`)."""
        from ..plotting import plot_race_laps, plot_race_strategies
        figs = [plot_race_laps(self)]
        if self.method == "brute-force":
            figs.extend(plot_race_strategies(self))
        return figs


def _feasible_rows(table: pd.DataFrame) -> pd.DataFrame:
    return table[table["feasible"].astype(bool)].reset_index(drop=True)


def why_infeasible(problem: RaceProblem, stops, table: pd.DataFrame) -> str:
    """The one line of a race without a feasible strategy, naming the value that makes it
    so: a tank that does not hold a lap's fuel above the reserve, more laps than the stops
    searched can fuel, tyres whose lives cannot cover the race, else the strategies' own
    reasons."""
    m = problem.model
    lap_fuel = float(np.min(m.tables.flying.lap_fuel))
    usable = m.tank - m.min_fuel
    laps_per_tank = int(math.floor(usable / lap_fuel + 1e-9)) if lap_fuel > 0 else m.laps
    if laps_per_tank < 1:
        return (f"race: tank_kg: {m.tank:g}: holds {usable:.2f} kg above the {m.min_fuel:g} kg "
                f"reserve (min_fuel_kg), less than one lap's fuel ({lap_fuel:.3f} kg): no "
                "strategy can start; use a larger --tank or a smaller --min-fuel")
    need = int(math.ceil(m.laps / laps_per_tank)) - 1
    if need > max(stops):
        return (f"race: laps: {m.laps}: a {m.tank:g} kg tank holds {laps_per_tank} laps of "
                f"{lap_fuel:.3f} kg above the {m.min_fuel:g} kg reserve, so the race needs at "
                f"least {need} stop{'s' if need != 1 else ''}; searched {list(stops)} (--stops; the exact method "
                f"searches at most {MAX_STOPS})")
    lives = [c.max_laps for c in m.compounds.values()]
    if lives and all(x is not None for x in lives) and (max(stops) + 1) * max(lives) < m.laps:
        return (f"race: compounds.max_laps: {max(lives)}: {max(stops) + 1} stints of at most "
                f"{max(lives)} laps cannot cover {m.laps} laps; searched {list(stops)} stops")
    reasons = "; ".join(sorted(set(str(r) for r in table["reason"] if r))[:3])
    return f"race: no feasible strategy with {list(stops)} stops ({reasons})"


def strategy_text(table: pd.DataFrame) -> pd.DataFrame:
    """A copy of a strategy table with its tuple columns (``stop_laps``, ``fuel_loads_kg``
    [kg, 3 decimals], ``compounds``) as space-separated text, for a CSV file."""
    out = table.copy()
    for col in ("stop_laps", "fuel_loads_kg", "compounds"):
        if col in out:
            out[col] = [" ".join(f"{x:.3f}" if isinstance(x, float) else str(x) for x in v)
                        or "-" for v in out[col]]
    if "reason" in out and not (out["reason"].astype(str) != "").any():
        out = out.drop(columns="reason")       # every row feasible: no reason to give
    return out


def compare_strategies(results: dict) -> pd.DataFrame:
    """The paper's Figs. 21-22 as a table: the best strategy of each KERS strategy's race.

    Parameters
    ----------
    results : dict of str -> RaceResult
        Keyed by KERS strategy; the differences are against ``"none"``.

    Returns
    -------
    DataFrame
        One row per strategy: ``strategy``, ``stops``, ``stop_laps``,
        ``fuel_loads_kg``, ``race_time_s``, ``race_fuel_kg``,
        ``race_time_vs_none_s`` [s] and ``race_fuel_vs_none_kg`` [kg].
    """
    ref = results["none"]
    return pd.DataFrame([{
        "strategy": n, "stops": r.best.stops, "stop_laps": r.best.stop_laps,
        "fuel_loads_kg": r.best.fuel_loads_kg, "race_time_s": r.race_time,
        "race_fuel_kg": r.race_fuel, "race_time_vs_none_s": r.race_time - ref.race_time,
        "race_fuel_vs_none_kg": r.race_fuel - ref.race_fuel} for n, r in results.items()])


def _pit_check(model: RaceModel, laps: pd.DataFrame) -> dict:
    """Pit losses of a raced strategy by both pit-lap models [s]."""
    car, track, g = model.race_car, model.track, model.geometry
    dry = car.mass.car_with_driver_kg
    out = {"exact_s": 0.0, "approximate_s": 0.0}
    stops = laps.index[laps["pit"]].tolist()
    for i in stops:
        m_in = dry + float(laps.at[i, "fuel_start_kg"])
        m_out = dry + float(laps.at[i + 1, "fuel_start_kg"])
        for method, key in (("exact", "exact_s"), ("approximate", "approximate_s")):
            out[key] += (pit_in_loss(car, track, g, m_in, method)
                         + pit_out_loss(car, track, g, m_out, method))
    out["difference_s"] = out["approximate_s"] - out["exact_s"]
    out["stops"] = float(len(stops))
    return out


__all__ = ["RaceProblem", "RaceResult", "METHODS", "MAX_STOPS", "DEFAULTS", "PSODefaults",
           "default_stops", "strategy_text", "compare_strategies"]
