"""Lap tables against the fuel on board, step 1 of the paper's pit stop optimiser.

SAE 2008-01-2964, "Pit stop optimizer": the race is built lap by lap from a
table of lap time and lap fuel against the fuel on board, for the chosen KERS
strategy (none, FCO or LTO), instead of simulating every lap of every
strategy.

The lap time is not smooth in the mass everywhere at the millisecond level:
a gear shift that moves past a braking point, or a touch of the braking
envelope that comes and goes, makes a small step (0.5-15 ms). So a table is
built adaptively: from ``points`` equal fuel loads, every interval is split
while the lap at its midpoint differs from the straight line between its ends
by more than ``tolerance`` (lap time [s]; the fuel is checked to
``fuel_tolerance`` of itself). Intervals narrower than ``min_width`` [kg] are
not split further; those that still fail hold a step, and are listed in
:attr:`LapTable.steps`. Between nodes the table interpolates linearly, so
away from the steps it agrees with direct simulation to about the tolerance.

**The store is carried from lap to lap.** A KERS strategy's lap ends with the
store where its deployment left it, and the next lap starts from there. At
every fuel load the table therefore holds the strategy's *periodic* lap, the
one that starts with the store in the state it ends in (found by driving the
lap again and again from the race's initial state, :func:`carried_laps`), and
the laps of the race before it as their differences from it
(``extra_time_j``, ``extra_fuel_j``, ``extra_kers_j`` for lap j; at most
:data:`TRANSITION_LAPS`): lap 1 starts from the layout's initial state, lap 2
from where lap 1 ended at the same load, and so on. With a 2009 store (400
kJ released a lap from 500 kJ) the LTO's plan empties it within the lap, so
the state the lap ends in no longer depends on the state it started in and the
sequence reaches its periodic lap by lap 3; a 4 MJ battery that the plan
drains by a few hundred kJ a lap takes tens of laps. The FCO is solved
charge-sustaining (it ends the lap at least as full as it started) from the
state it starts in, so from a full store it stays full.
"""

from __future__ import annotations

import logging
from collections import deque
from dataclasses import dataclass, field
from typing import Callable, Iterable

import numpy as np

from ..exceptions import ConfigError, input_error
from ..kers import DEFAULT_KERS, DEFAULT_RULES
from ..solver.lap import kers_car, packed, run_kernel
from ..track import Track
from ..vehicle import Car

log = logging.getLogger("hybridlap")

STRATEGIES = ("none", "fco", "lto")
CHANGE_MIN_WIDTH = 0.5        # narrowest interval of a KERS strategy's change table [kg]
CHANGE_MAX_EVALUATIONS = 64   # optimiser runs at most for that table
TRANSITION_LAPS = 40          # most laps of the race tabulated on their own before the periodic lap
STATE_TOLERANCE = 1e-4        # store energy change [share of the usable energy] taken as periodic


def transition_keys(laps: int = TRANSITION_LAPS) -> list[str]:
    """The table quantities of the first ``laps`` laps of the race against the periodic
    lap: ``extra_time_j`` [s], ``extra_fuel_j`` [kg], ``extra_kers_j`` [J]."""
    return [f"extra_{q}_{j}" for j in range(1, laps + 1) for q in ("time", "fuel", "kers")]


def carried_laps(lap_from: Callable[[float], tuple], energy: float, usable: float,
                 laps: int = TRANSITION_LAPS, label: str = "lap") -> dict:
    """The laps a policy drives in a row, the store carried from each into the next.

    ``lap_from(e)`` drives one lap from the store energy ``e`` [J] and returns (lap
    time [s], fuel [kg], energy released [J], store energy at its end [J]). The first
    lap starts from ``energy`` [J], each later one from where the one before ended,
    until a lap ends where it started (within :data:`STATE_TOLERANCE` of ``usable``
    [J]), at most ``laps`` + 1 laps: that is the periodic lap. Returns its
    ``lap_time``, ``lap_fuel`` and ``kers_released``, its start energy ``periodic_energy`` [J], and for the first
    ``laps`` laps their differences from it (:func:`transition_keys`; zero once the
    sequence is periodic). Logs a warning when no periodic lap is reached within
    ``laps`` + 1 laps (the last lap is then taken).
    """
    runs, starts = [], []
    e = float(energy)
    for _ in range(laps + 1):
        r = lap_from(e)
        runs.append(r)
        starts.append(e)
        if abs(r[3] - e) <= STATE_TOLERANCE * usable:
            break
        e = float(r[3])
    else:
        log.warning("race: %s: the store has not settled after %d laps in a row (it moves "
                    "%.3g J a lap); the last lap is taken as periodic", label,
                    laps + 1, runs[-1][3] - starts[-1])
    per = runs[-1]
    out = {"lap_time": float(per[0]), "lap_fuel": float(per[1]), "kers_released": float(per[2])}
    for j in range(laps):
        r = runs[j] if j < len(runs) else per
        out[f"extra_time_{j + 1}"] = float(r[0] - per[0])
        out[f"extra_fuel_{j + 1}"] = float(r[1] - per[1])
        out[f"extra_kers_{j + 1}"] = float(r[2] - per[2])
    out["periodic_energy"] = starts[-1]
    return out


def _fixed_lap(lap_time: float, fuel: float, laps: int = TRANSITION_LAPS) -> dict:
    """A lap that no store state changes (no deployment): its own periodic lap."""
    out = {"lap_time": float(lap_time), "lap_fuel": float(fuel), "kers_released": 0.0}
    out.update(dict.fromkeys(transition_keys(laps), 0.0))
    return out


def replay_from(problem, plan) -> Callable[[float], tuple]:
    """``lap_from`` of :func:`carried_laps` for an :class:`~hybridlap.optimisers.lto.LTOProblem`'s
    car and mass driving ``plan`` (with its ``skip_saturated`` choice, as
    :func:`hybridlap.simulate_lap` does) from a given store energy [J]."""
    from ..solver.lap import run_kers_kernel

    k = problem.smart_arrays if plan.skip_saturated else problem.kers_arrays

    def lap(energy: float) -> tuple:
        laps, ka = run_kers_kernel(problem.arrays, problem.track, problem.base, k, plan, energy)
        return laps.lap_time, laps.fuel_used, ka.released, float(ka.store_energy[-1])
    return lap


def fco_from(car: Car, track: Track, kers, rules, mass: float) -> Callable[[float], tuple]:
    """``lap_from`` of :func:`carried_laps` for the FCO: the charge-sustaining FCO
    (:class:`~hybridlap.optimisers.fco.FCOProblem` with ``charge_sustaining=True``) from a
    given store energy [J] at ``mass`` [kg, without KERS]. Where no charge-sustaining
    policy exists (an M1 flywheel that starts full spins down after the last braking
    zone, and nothing lifts it above full), the lap is driven without deployment: the
    FCO keeps the lap of the KERS car, so that lap's time and fuel, with the store it
    leaves. The state of charge given to the FCO is held within 0-1 (an emptied M1
    flywheel ends a little below 0, its spin losses going on)."""
    from ..optimisers.fco import FCOProblem

    store = FCOProblem(car, track, kers=kers, rules=rules, mass=mass).kers_arrays

    def lap(energy: float) -> tuple:
        soc = float(np.clip(store.soc(energy), 0.0, 1.0))
        problem = FCOProblem(car, track, kers=kers, rules=rules, mass=mass, initial_soc=soc,
                             charge_sustaining=True)
        result = problem.solve()
        if result.feasible:
            ev = result.evaluation
        else:
            ev = problem.evaluate(np.zeros(track.n_segments))
            log.info("race: FCO at %.3f kg: no charge-sustaining deployment from SOC %.4f; "
                     "the lap without deployment", mass, soc)
        return ev["lap_time"], ev["fuel"], ev["released"], float(ev["store_energy"][-1])
    return lap


def strategy_laps(car: Car, track: Track, fuel: float, strategy: str = "none",
                  kers=DEFAULT_KERS, rules=DEFAULT_RULES) -> dict:
    """The strategy's laps with ``fuel`` [kg] on board, the store carried from lap to lap
    from the layout's initial state (:func:`carried_laps`): the periodic lap's
    ``lap_time`` [s], ``lap_fuel`` [kg] and ``kers_released`` [J], and the first laps'
    differences from it.

    ``none`` is the car without KERS; ``fco`` keeps the lap of the KERS car
    without KERS and burns the charge-sustaining FCO's fuel (:func:`fco_from`);
    ``lto`` drives the LTO's plan, the exact lap-time optimum of the KERS car from
    the layout's initial state at this load, on every lap.
    """
    mass = car.mass.car_with_driver_kg + fuel
    if strategy == "none":
        lap = run_kernel(packed(car, mass), track)
        return _fixed_lap(lap.lap_time, lap.fuel_used)
    if strategy == "fco":
        from ..optimisers.fco import FCOProblem

        k = FCOProblem(car, track, kers=kers, rules=rules, mass=mass).kers_arrays
        return carried_laps(fco_from(car, track, kers, rules, mass), k.initial_energy,
                            k.usable_energy, label=f"FCO at {fuel:g} kg")
    if strategy == "lto":
        from ..optimisers.lto import LTOProblem

        problem = LTOProblem(car, track, kers=kers, rules=rules, mass=mass, workers=1)
        plan = problem.solve("exact").plan
        k = problem.kers_arrays
        return carried_laps(replay_from(problem, plan), k.initial_energy, k.usable_energy,
                            label=f"LTO at {fuel:g} kg")
    raise input_error(ConfigError, "race", "strategy", strategy,
                      f"must be one of {', '.join(STRATEGIES)}")


def strategy_lap(car: Car, track: Track, fuel: float, strategy: str = "none",
                 kers=DEFAULT_KERS, rules=DEFAULT_RULES) -> tuple[float, float, float]:
    """The strategy's periodic lap with ``fuel`` [kg] on board (the store carried from
    lap to lap, :func:`strategy_laps`): (lap time [s], fuel burned [kg], KERS energy
    released [J])."""
    r = strategy_laps(car, track, fuel, strategy, kers, rules)
    return r["lap_time"], r["lap_fuel"], r["kers_released"]


@dataclass
class LapTable:
    """Quantities of a lap against the fuel on board at its start, linear between nodes.

    Attributes
    ----------
    name : str
        What the table holds (``"flying lap, lto"``, ``"pit in"``, ...).
    fuel : ndarray
        Fuel on board [kg], increasing.
    values : dict of str -> ndarray
        The tabulated quantities at those loads (SI units: s, kg, J).
    tolerance : float
        Midpoint tolerance of the first quantity [s].
    steps : list of (float, float)
        Intervals [kg] at the narrowest width that still failed the midpoint
        check: the quantity steps inside them.
    evaluations : int
        Laps simulated to build the table.
    """

    name: str
    fuel: np.ndarray
    values: dict
    tolerance: float
    steps: list = field(default_factory=list)
    evaluations: int = 0

    def at(self, quantity: str, fuel):
        """``quantity`` at ``fuel`` [kg] (scalar or array), linear between nodes."""
        f = self._check(fuel)
        out = np.interp(f, self.fuel, self.values[quantity])
        return float(out) if np.ndim(out) == 0 else out

    def lap_time_at(self, fuel):
        """Lap time [s] with ``fuel`` [kg] on board."""
        return self.at("lap_time", fuel)

    def lap_fuel_at(self, fuel):
        """Fuel burned over the lap [kg] with ``fuel`` [kg] on board."""
        return self.at("lap_fuel", fuel)

    @property
    def lap_time(self) -> np.ndarray:
        return self.values["lap_time"]

    @property
    def lap_fuel(self) -> np.ndarray:
        return self.values["lap_fuel"]

    @property
    def kers_released(self) -> np.ndarray:
        return self.values["kers_released"]

    @property
    def transition_laps(self) -> int:
        """How many first laps of the race differ from the periodic lap anywhere in the
        table (the ``extra_*_j`` quantities, zero beyond)."""
        k = 0
        for j in range(1, TRANSITION_LAPS + 1):
            if any(np.any(self.values.get(f"extra_{q}_{j}", 0.0) != 0.0)
                   for q in ("time", "fuel", "kers")):
                k = j
        return k

    def transition(self, quantity: str) -> np.ndarray:
        """(transition laps, nodes): ``extra_<quantity>_j`` of the first laps [s, kg, J]."""
        n = self.fuel.shape[0]
        rows = [self.values[f"extra_{quantity}_{j}"] for j in range(1, self.transition_laps + 1)]
        return np.array(rows, dtype=float).reshape(len(rows), n)

    def _check(self, fuel):
        f = np.asarray(fuel, dtype=float)
        lo, hi = self.fuel[0], self.fuel[-1]
        if np.any(f < lo - 1e-9) or np.any(f > hi + 1e-9):
            bad = float(np.min(f)) if np.any(f < lo - 1e-9) else float(np.max(f))
            raise input_error(ConfigError, f"lap table ({self.name})", "fuel", round(bad, 6),
                              f"outside the table's {lo:g}-{hi:g} kg")
        return np.clip(f, lo, hi)

    def frame(self):
        """The nodes as a pandas DataFrame (fuel_kg and each quantity; of the first laps'
        ``extra_*_j``, those of the :attr:`transition_laps` only)."""
        import pandas as pd

        k = self.transition_laps
        keep = {key: v for key, v in self.values.items()
                if not key.startswith("extra_") or int(key.rsplit("_", 1)[1]) <= k}
        return pd.DataFrame({"fuel_kg": self.fuel, **keep})


def refine_table(name: str, fun: Callable[[float], dict], fuel_min: float, fuel_max: float,
                 points: int = 9, tolerance: float = 2.5e-4, fuel_tolerance: float = 5e-5,
                 min_width: float = 2e-3, max_evaluations: int = 2000,
                 progress: Callable[[int], None] | None = None,
                 breaks: Iterable[float] = ()) -> LapTable:
    """Tabulate ``fun(fuel) -> {quantity: value}`` adaptively (see the module).

    The first quantity is checked to ``tolerance`` (absolute) and a quantity
    named ``lap_fuel``, if present, to ``fuel_tolerance`` of itself. ``breaks``
    [kg] are nodes besides the ``points`` equal ones (both sides of a known
    step, so that no interval of the table straddles it).
    """
    if int(points) != points or points < 2:
        raise input_error(ConfigError, "race", "table points", points, "must be an integer >= 2")
    if not (0.0 <= fuel_min < fuel_max):
        raise input_error(ConfigError, "race", "fuel range", (fuel_min, fuel_max),
                          "needs 0 <= fuel_min < fuel_max")
    xs = sorted(set(np.linspace(fuel_min, fuel_max, int(points))) |
                {float(x) for x in breaks if fuel_min < x < fuel_max})
    rows = {}
    evals = 0

    def get(x):
        nonlocal evals
        if x not in rows:
            rows[x] = fun(float(x))
            evals += 1
            if progress is not None:
                progress(evals)
        return rows[x]

    for x in xs:
        get(x)
    first = next(iter(rows[xs[0]]))
    # breadth first: within ``max_evaluations`` the widest intervals are refined first, over
    # the whole range (the points evaluated are the same whatever the order when the
    # budget is not reached)
    queue = deque(zip(xs[:-1], xs[1:]))
    steps = []
    while queue and evals < max_evaluations:
        a, b = queue.popleft()
        if b - a <= min_width:
            continue
        m = 0.5 * (a + b)
        ra, rb, rm = get(a), get(b), get(m)
        bad = abs(rm[first] - 0.5 * (ra[first] + rb[first])) > tolerance
        if "lap_fuel" in rm:
            bad |= abs(rm["lap_fuel"] - 0.5 * (ra["lap_fuel"] + rb["lap_fuel"])) > (
                fuel_tolerance * abs(rm["lap_fuel"]))
        if bad:
            if 0.5 * (b - a) <= min_width:
                steps.append((a, b))
            queue.extend([(a, m), (m, b)])
    fuel = np.array(sorted(rows))
    values = {k: np.array([rows[x][k] for x in fuel]) for k in rows[xs[0]]}
    return LapTable(name, fuel, values, tolerance, _merge(steps), evals)


def _merge(steps: list) -> list:
    out: list = []
    for a, b in sorted(steps):
        if out and a <= out[-1][1] + 1e-12:
            out[-1] = (out[-1][0], max(out[-1][1], b))
        else:
            out.append((a, b))
    return out


TABLE_KEYS = ("lap_time", "lap_fuel", "kers_released", *transition_keys())
"""The quantities of a KERS strategy's flying-lap table (the periodic lap's first)."""


def _table_row(laps: dict) -> dict:
    return {k: laps[k] for k in TABLE_KEYS}


def _kers_car_lap(car_k: Car, track: Track) -> Callable[[float], dict]:
    """The lap of the KERS car without deployment at a fuel load (the FCO's lap)."""
    dry = car_k.mass.car_with_driver_kg

    def lap(fuel: float) -> dict:
        arrays = run_kernel(packed(car_k, dry + fuel), track)
        return _fixed_lap(arrays.lap_time, arrays.fuel_used)
    return lap


@dataclass
class _Replay:
    """What :func:`replay_from` reads of an LTO problem, at another fuel load."""

    arrays: object
    track: Track
    base: object
    kers_arrays: object
    smart_arrays: object


def _lto_reference(car: Car, car_k: Car, track: Track, kers, rules,
                   fuel: float) -> Callable[[float], dict]:
    """The KERS laps, at any fuel load, with the LTO's optimum plan at ``fuel`` [kg],
    the store carried (:func:`carried_laps`): they share the optimum's gear shifts,
    envelope touches and the zones where the store runs empty, so the change left to
    interpolate (the re-optimised plan's) is small and smooth."""
    from ..optimisers.lto import LTOProblem

    reference = LTOProblem(car, track, kers=kers, rules=rules,
                           mass=car.mass.car_with_driver_kg + fuel, workers=1)
    plan = reference.solve("exact").plan
    k = reference.kers_arrays               # (the KERS arrays do not depend on the mass)
    dry = car_k.mass.car_with_driver_kg

    def lap(fuel: float) -> dict:
        # = the plan on LTOProblem(car, track, mass=...) without rebuilding the problem:
        # the KERS car at this fuel, its lap, the fifth pass
        arrays = packed(car_k, dry + fuel)
        problem = _Replay(arrays, track, run_kernel(arrays, track), k, reference.smart_arrays)
        return _table_row(carried_laps(replay_from(problem, plan), k.initial_energy,
                                       k.usable_energy, label=f"LTO reference at {fuel:g} kg"))
    return lap


def build_lap_table(car: Car, track: Track, strategy: str = "none", kers=DEFAULT_KERS,
                    rules=DEFAULT_RULES, points: int = 9, fuel_max: float | None = None,
                    fuel_min: float = 0.0, tolerance: float = 2.5e-4,
                    max_evaluations: int = 2000, progress=None) -> LapTable:
    """The flying lap of the strategy against the fuel on board, from ``fuel_min``
    to ``fuel_max`` [kg] (default the tank); see :func:`refine_table`. It holds
    :data:`TABLE_KEYS`: the periodic lap, the store carried from lap to lap, and the
    first laps of the race against it (:func:`strategy_laps`; zero without KERS).

    For ``fco`` the table is refined on the (cheap) lap of the KERS car without
    deployment, the FCO's own lap, and for ``lto`` on the KERS lap with the
    optimum plan at half the fuel range; the strategy's change to it
    (the FCO's fuel saving; the LTO's time gain and fuel change) is computed at
    ``points`` equal loads, refined the same way (down to
    :data:`CHANGE_MIN_WIDTH`, within :data:`CHANGE_MAX_EVALUATIONS` optimiser runs)
    and interpolated linearly onto the nodes: it varies smoothly with the mass.
    """
    if strategy not in STRATEGIES:
        raise input_error(ConfigError, "race", "strategy", strategy,
                          f"must be one of {', '.join(STRATEGIES)}")
    top = car.mass.fuel_tank_kg if fuel_max is None else float(fuel_max)
    name = f"flying lap, {strategy}"
    if strategy == "none":
        def lap(fuel: float) -> dict:
            return _table_row(strategy_laps(car, track, fuel))

        return refine_table(name, lap, fuel_min, top, points, tolerance,
                            max_evaluations=max_evaluations, progress=progress)
    from ..kers import load_kers

    car_k = kers_car(car, load_kers(kers) if isinstance(kers, str) else kers)
    cheap = (_lto_reference(car, car_k, track, kers, rules, 0.5 * (fuel_min + top))
             if strategy == "lto" else _kers_car_lap(car_k, track))
    table = refine_table(name, cheap, fuel_min, top, points, tolerance,
                         max_evaluations=max_evaluations, progress=progress)

    def change(fuel: float) -> dict:
        exact = strategy_laps(car, track, fuel, strategy, kers, rules)
        ref = cheap(fuel)
        return {f"d_{k}": exact[k] - ref[k] for k in TABLE_KEYS}

    done = table.evaluations
    # the reference's steps (its plan's discrete events at some loads: a gear held before
    # a braking point, a zone where the store runs empty) are not the optimum's, so the
    # change steps there too: it is evaluated on both sides of each, and interpolated
    # between them only
    breaks = [x for step in table.steps for x in step]
    corr = refine_table(f"{name}, change", change, fuel_min, top, points, tolerance,
                        min_width=CHANGE_MIN_WIDTH,
                        max_evaluations=CHANGE_MAX_EVALUATIONS + len(breaks),
                        progress=None if progress is None else (lambda k: progress(done + k)),
                        breaks=breaks)
    table.evaluations += corr.evaluations
    for key in TABLE_KEYS:
        table.values[key] = table.values[key] + np.interp(table.fuel, corr.fuel,
                                                          corr.values[f"d_{key}"])
    return table
