"""LTO: the KERS deployment over the traction zones that gives the fastest lap.

SAE 2008-01-2964, "Lap time optimization". Two solvers share one problem:

``method="brute-force"`` (the paper's reference)
    The traction zones are ordered by length and the ``zones`` longest kept.
    Every distribution of the lap's KERS energy over them in steps of
    ``energy_unit`` (a share of the lap limit) is simulated as a full KERS lap,
    deploying in each zone from its start at maximum power until its share is
    spent; the best is kept. With 8 zones and 10 % steps that is C(17, 7) =
    19,448 laps, run in parallel over the machine's cores.

``method="exact"``
    Chosen because the lap decomposes. A traction zone ends in a braking
    zone that brings the car back onto the braking envelope at the next apex,
    where its speed is the same whatever was deployed before; from there the
    lap is the same again. The time a zone saves therefore depends only on
    the energy it gets, and the lap's optimum is a sharing of the energy
    between zones: a dynamic programme over zones on each zone's
    time-against-energy curve (:func:`hybridlap.optimisers.lto_kernel.allocate`),
    here at ``resolution`` (1 kJ by default) over **all** the zones. Within a
    zone the deployment is bang-bang at maximum power from the zone start,
    which is what Pontryagin's principle gives for a time gain per joule that
    falls as the speed rises (about 1 / v³), except that it skips the segments
    where the engine alone already saturates the rear tyres: energy there
    only replaces engine force and buys no time.

    Zones are numbered as everywhere (:mod:`hybridlap.zone_numbering`): the
    straight cut by the start line of a flying lap is one zone, zone 1, whose
    run starts before the line and goes on after it with the energy left
    (:func:`zone_runs`; the plan books the two parts under two budgets,
    :func:`hybridlap.solver.lap.split_at_line`).

    The decomposition fails where a zone does not end on the envelope, so that
    the next zone's start speed depends on its deployment. The solver detects
    this by simulating the full lap with the
    allocation and comparing its time with the curves' prediction; where they
    differ it recomputes the curves of the zones whose start speed changed at
    the speeds of the simulated lap and allocates again, until the allocation
    repeats, keeping the fastest lap simulated. The store's state is checked
    by that full lap too (zones are run with the store at its initial
    energy).
"""

from __future__ import annotations

import dataclasses

import itertools
import logging
import math
import os
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..compilation import run_clock, run_time
from ..exceptions import ConfigError, input_error
from ..kers import DEFAULT_KERS, DEFAULT_RULES, load_kers, load_rules, pack_kers
from ..validation import check_option, check_size
from ..kers.plan import DeploymentPlan, zone_plan
from ..models.kers import machine_limit, rule_power_at_wheels
from ..solver.lap import (LapArrays, KersLapArrays, kers_car, packed, planning_zones,
                          plan_record, reference, run_kernel, run_kers_kernel)
from ..solver.records import kers_buffers, lap_buffers
from ..track import Track
from ..units import MS_TO_KMH
from ..vehicle import Car
from .lto_kernel import (ZoneCurves, ZoneRuns, allocate, kers_lap_time, plan_scratch,
                         zone_time_curves)

log = logging.getLogger("hybridlap")

METHODS = ("brute-force", "exact")
"""The LTO's solvers (see the module)."""

CHECK_TOLERANCE = 1e-4
"""How far the full-lap check of a solution may disagree before
:attr:`LTOResult.success` is False [s]: the exact method's lap against the time its
zone curves predict, the brute force's lap against the time its batch kernel gave.
(The 0.1 ms of the summary's lap times; on the 25 circuits of the racetrack
database the exact method with E2 agrees to 0.05 ms, and with M1, whose store
state the zone curves do not carry, it disagrees by 2.6-7.6 ms on eight.)"""
EXACT_ITERATIONS = 6
"""Most allocation rounds of the exact method (see the module)."""


@dataclass(frozen=True)
class LTODefaults:
    """The LTO's defaults, in one place: :class:`LTOProblem`, :meth:`LTOProblem.solve`
    and the ``hybridlap lto`` options read them from here.

    Attributes
    ----------
    method : str
        The solver, one of :data:`METHODS`.
    zones : int
        Brute force: how many of the longest traction zones share the energy.
    energy_unit : float
        Brute force: the energy step as a share of the lap limit (0.1: 10 %).
    resolution : float
        Exact method: the energy grid [J].
    """

    method: str = "exact"
    zones: int = 8
    energy_unit: float = 0.1
    resolution: float = 1e3


DEFAULTS = LTODefaults()


def compositions(total: int, parts: int):
    """Every way to write ``total`` as an ordered sum of ``parts`` integers ≥ 0."""
    for bars in itertools.combinations(range(total + parts - 1), parts - 1):
        prev = -1
        out = []
        for b in bars:
            out.append(b - prev - 1)
            prev = b
        out.append(total + parts - 1 - prev - 1)
        yield tuple(out)


def count_compositions(total: int, parts: int) -> int:
    """C(total + parts − 1, parts − 1)."""
    return math.comb(total + parts - 1, parts - 1)


@dataclass
class LTOProblem:
    """Fastest-lap KERS deployment.

    Parameters
    ----------
    car, track : Car, Track
    kers, rules : str or loaded objects
        Default :data:`hybridlap.kers.DEFAULT_KERS` and
        :data:`hybridlap.kers.DEFAULT_RULES` (``"E2"`` and ``"fia-2009"``).
    zones : int
        Brute force: how many of the longest traction zones to use (default
        ``DEFAULTS.zones``, 8).
    energy_unit : float
        Brute force: the energy step as a share of the lap limit (default
        ``DEFAULTS.energy_unit``, 0.1).
    resolution : float
        Exact method: the energy grid [J] (default ``DEFAULTS.resolution``, 1 kJ).
    initial_soc : float, optional
        Store state of charge at the start [0-1].
    workers : int, optional
        Processes for the brute force (default: the machine's cores).
    mass : float, optional
        Total vehicle mass without KERS [kg], as in :func:`hybridlap.simulate_lap`.
    """

    car: Car
    track: Track
    kers: object = DEFAULT_KERS
    rules: object = DEFAULT_RULES
    zones: int = DEFAULTS.zones
    energy_unit: float = DEFAULTS.energy_unit
    resolution: float = DEFAULTS.resolution
    initial_soc: float | None = None
    workers: int | None = None
    mass: float | None = None

    def __post_init__(self) -> None:
        if int(self.zones) != self.zones or self.zones < 1:
            raise input_error(ConfigError, "LTO", "zones", self.zones, "must be an integer >= 1")
        steps = 1.0 / self.energy_unit if self.energy_unit > 0 else math.inf
        if not (0 < self.energy_unit <= 1) or abs(steps - round(steps)) > 1e-9:
            raise input_error(ConfigError, "LTO", "energy_unit", self.energy_unit,
                              "must divide 1 (e.g. 0.1 for 10 %)")
        if not (np.isfinite(self.resolution) and self.resolution > 0):
            raise input_error(ConfigError, "LTO", "resolution", self.resolution, "must be > 0")
        check_option(self.resolution, "resolution_j", "LTO", "resolution")
        if self.initial_soc is not None:
            check_option(self.initial_soc, "initial_soc", "LTO")
        if self.workers is not None:
            check_option(self.workers, "workers", "LTO")
        self.layout = load_kers(self.kers) if isinstance(self.kers, str) else self.kers
        self.rule_set = load_rules(self.rules) if isinstance(self.rules, str) else self.rules
        self.car_k = kers_car(self.car, self.layout)
        if self.mass is not None and not (np.isfinite(self.mass) and self.mass > 0):
            raise input_error(ConfigError, "LTO", "mass", self.mass, "must be > 0")
        # the KERS replaces ballast first, so an explicit mass moves by what the car file does
        mass_k = None if self.mass is None else (
            self.mass + self.car_k.mass.car_with_driver_kg - self.car.mass.car_with_driver_kg)
        self.arrays = packed(self.car_k, mass_k)
        self.kers_arrays = pack_kers(self.layout, self.rule_set, self.car_k, self.initial_soc)
        self.smart_arrays = self.kers_arrays.with_options(skip_saturated=True)
        self.base = run_kernel(self.arrays, self.track)
        self.zone_table = planning_zones(self.base, self.track)
        if self.zone_table.empty:
            raise input_error(ConfigError, "LTO", "track", self.track.name, "has no traction zone")
        self.lap_energy = float(self.kers_arrays.record.rules.release_limit)
        if not math.isfinite(self.lap_energy):
            self.lap_energy = self.kers_arrays.usable_energy

    def deploy_power(self) -> float:
        """The rule power limit at the wheels while deploying [W] (the heuristics' power)."""
        k = self.kers_arrays
        _, _, eta_t = machine_limit(1.0, 0, 0.0, self.arrays, k.record, k.initial_energy, True)
        return float(rule_power_at_wheels(k.record, eta_t, True))

    # ------------------------------------------------------------------ evaluation
    def lap(self, plan: DeploymentPlan, smart: bool | None = None
            ) -> tuple[LapArrays, KersLapArrays]:
        """Simulate the KERS lap of a plan on this problem: with the plan's
        ``skip_saturated`` choice, as :func:`hybridlap.simulate_lap` does, unless
        ``smart`` says otherwise."""
        skip = plan.skip_saturated if smart is None else smart
        k = self.smart_arrays if skip else self.kers_arrays
        return run_kers_kernel(self.arrays, self.track, self.base, k, plan, k.initial_energy)

    def shares_plan(self, zone_numbers: list[int], shares: list[float]) -> DeploymentPlan:
        return zone_plan(self.zone_table, self.track.n_segments, zone_numbers, shares,
                         self.lap_energy)

    def longest_zones(self, count: int) -> list[int]:
        """The ``count`` longest traction zones, by their 1-based numbers, longest first."""
        z = self.zone_table.sort_values("length", ascending=False).head(count)
        return [int(x) for x in z["zone"]]

    # ------------------------------------------------------------------ solve
    def solve(self, method: str = DEFAULTS.method, progress=None) -> "LTOResult":
        """Solve with ``method`` ``"brute-force"`` or ``"exact"`` (default ``DEFAULTS.method``).

        ``progress``: optional callable ``(done, total)`` for progress reports.

        The result's ``success`` is False, with a ``message`` and a warning on the
        ``hybridlap`` logger, when its full-lap check disagrees by more than
        :data:`CHECK_TOLERANCE` (exact: the lap with the allocation against its zone
        curves' prediction, the decomposition having failed; brute force: the lap of
        the best split against the batch kernel's time for it) or when no deployment
        gave a finite lap time (the result is then the lap without deployment).
        """
        if method == "brute-force":
            check_size("lto_laps", count_compositions(int(round(1.0 / self.energy_unit)),
                                                      min(int(self.zones), len(self.zone_table))),
                       "LTO", f"{self.zones} zones in steps of {self.energy_unit:.0%}")
            return self._brute_force(progress)
        if method == "exact":
            check_size("lto_levels", self.lap_energy / self.resolution, "LTO",
                       f"{self.lap_energy / 1e3:g} kJ at {self.resolution / 1e3:g} kJ")
            return self._exact()
        raise input_error(ConfigError, "LTO", "method", method,
                          "must be 'brute-force' or 'exact'")

    def _brute_force(self, progress) -> "LTOResult":
        t0 = run_clock()
        numbers = self.longest_zones(int(self.zones))
        steps = int(round(1.0 / self.energy_unit))
        total = count_compositions(steps, len(numbers))
        workers = self.workers or os.cpu_count() or 1
        best_time, best_parts = math.inf, None
        done = 0
        for parts, lap_time in _run_brute_force(self, numbers, steps, workers):
            done += 1
            if lap_time < best_time:
                best_time, best_parts = lap_time, parts
            if progress is not None and (done % 256 == 0 or done == total):
                progress(done, total)
        template, args = "", ()
        if best_parts is None:
            # nothing finite: report the lap without deployment, flagged
            best_parts = (0,) * len(numbers)
            template, args = ("LTO brute force: none of the %d splits gave a finite lap time",
                              (total,))
        shares = [p / steps for p in best_parts]
        plan = self.shares_plan(numbers, shares)
        lap, ka = self.lap(plan)
        if not template and not abs(lap.lap_time - best_time) <= CHECK_TOLERANCE:
            template = ("LTO brute force: the full lap of the best split took %.6f s, the "
                        "batch kernel gave %.6f s")
            args = (lap.lap_time, best_time)
        runtime = run_time(t0)
        return _result(self, template, args, "brute-force", plan, lap, ka,
                       laps_simulated=total + 1, runtime=runtime, zone_numbers=numbers,
                       zone_energy=[s * self.lap_energy for s in shares])

    def _exact(self) -> "LTOResult":
        t0 = run_clock()
        zt = self.zone_table
        n = self.track.n_segments
        starts, ends, stops, fs, fe, fstop = zone_runs(zt, n)
        unit = float(self.resolution)
        units_total = int(math.floor(self.lap_energy / unit + 1e-9))
        speeds = self.base.speed[starts].copy()
        a, k = self.arrays, self.smart_arrays
        nz = starts.size
        scratch_plan = plan_scratch(n)
        scratch = (lap_buffers(n), kers_buffers(n, 1))
        times = np.zeros((nz, units_total + 1))
        released = np.zeros((nz, units_total + 1))
        first = np.zeros((nz, units_total + 1))
        runs = 0
        computed_speed = np.full(nz, np.nan)
        best = None
        seen = set()
        numbers = [int(z) for z in zt["zone"]]
        for iteration in range(EXACT_ITERATIONS):
            todo = np.flatnonzero(~np.isclose(speeds, computed_speed, rtol=0.0, atol=1e-9))
            if todo.size:
                t_part = np.zeros((todo.size, units_total + 1))
                r_part = np.zeros((todo.size, units_total + 1))
                f_part = np.zeros((todo.size, units_total + 1))
                runs += zone_time_curves(
                    self.track.kernel_record, a, k.record, scratch_plan, k.initial_energy,
                    (self.base.envelope, scratch[0], scratch[1]),
                    ZoneRuns(starts[todo], ends[todo], stops[todo], fs[todo], fe[todo],
                             fstop[todo], speeds[todo]),
                    unit, units_total, ZoneCurves(t_part, r_part, f_part))
                times[todo], released[todo], first[todo] = t_part, r_part, f_part
                computed_speed[todo] = speeds[todo]
            gain = times[:, :1] - times
            units = np.zeros(nz, dtype=np.int64)
            predicted = allocate(gain, units_total, units)
            key = tuple(int(u) for u in units)
            energy = units * unit
            shares = list(energy / self.lap_energy)
            plan = dataclasses.replace(
                zone_plan(zt, n, numbers, shares, self.lap_energy, "exact allocation"),
                skip_saturated=True)
            lap, ka = self.lap(plan)
            if best is None or lap.lap_time < best[1].lap_time:
                best = (plan, lap, ka, energy.copy(), predicted)
            mismatch = (self.base.lap_time - predicted) - lap.lap_time
            log.debug("LTO exact iteration %d: predicted %.6f s, lap %.6f s", iteration,
                      self.base.lap_time - predicted, lap.lap_time)
            if abs(mismatch) < 1e-6 or key in seen:
                break
            seen.add(key)
            speeds = lap.speed[starts].copy()
        plan, lap, ka, energy, predicted = best
        expected = self.base.lap_time - predicted
        template, args = "", ()
        if not (math.isfinite(lap.lap_time) and math.isfinite(expected)):
            template, args = ("LTO exact: no allocation gave a finite lap time (lap %s s, "
                              "predicted %s s)", (lap.lap_time, expected))
        elif not abs(lap.lap_time - expected) <= CHECK_TOLERANCE:
            template = ("LTO exact: the full lap with the allocation took %.6f s, its zone "
                        "curves predicted %.6f s (%+.2f ms); the allocation may not be optimal")
            args = (lap.lap_time, expected, (lap.lap_time - expected) * 1e3)
        runtime = run_time(t0)
        return _result(self, template, args, "exact", plan, lap, ka,
                       laps_simulated=iteration + 1, runtime=runtime, zone_numbers=numbers,
                       zone_energy=[float(e) for e in energy], zone_runs=runs,
                       predicted_gain=float(predicted), zone_curves=(times, released))


def zone_runs(zones: pd.DataFrame, n: int) -> tuple[np.ndarray, ...]:
    """The exact method's run of each traction zone of ``zones`` (in their order):
    ``starts``, ``ends`` (the zone's segments), ``stops`` (the node the run ends at: the
    next zone's start, the apex after the zone's braking; ``n`` or -1 for the lap's end)
    and, for the zone over the start line, its part after the line ``follow_start``,
    ``follow_end`` and that part's ``follow_stop`` (-1 for the other zones)."""
    starts = zones["start_index"].to_numpy(np.int64).copy()
    ends = zones["end_index"].to_numpy(np.int64).copy()
    count = starts.size
    stops = np.append(starts[1:], n).astype(np.int64)
    fs = np.full(count, -1, dtype=np.int64)
    fe = np.full(count, -1, dtype=np.int64)
    fstop = np.full(count, -1, dtype=np.int64)
    if count and ends[0] <= starts[0]:
        # the straight over the line: its run goes on after the line from node 0
        fs[0], fe[0], fstop[0] = 0, ends[0], stops[0]
        ends[0], stops[0] = n, -1
        stops[-1] = starts[0] if count > 1 else -1
    return starts, ends, stops, fs, fe, fstop


def _result(problem: LTOProblem, template: str, args: tuple, *fields, **options) -> "LTOResult":
    """An :class:`LTOResult`; with a failure ``template % args`` it is unsuccessful and the
    failure is logged as a warning."""
    if template:
        log.warning(template, *args)
    return LTOResult(problem, *fields, success=not template,
                     message=template % args if template else "", **options)


# ---------------------------------------------------------------------- brute force workers
_WORKER: dict = {}


def _worker_init(problem_state: tuple) -> None:
    _WORKER.clear()
    _WORKER["state"] = problem_state


def _evaluate_batch(batch: list[tuple[int, ...]]) -> list[tuple[tuple[int, ...], float]]:
    arrays, track, base, k, plan, steps, lap_energy, split = _WORKER["state"]
    n = track.n_segments
    if _WORKER.get("track") is not track:
        _WORKER["scratch"] = (lap_buffers(n), kers_buffers(n, plan.budget.shape[0]),
                              reference(base, plan.request))
        _WORKER["track"] = track
    out_lap, out_kers, ref = _WORKER["scratch"]
    record = track.kernel_record
    state0 = k.initial_state()
    out = []
    budget = plan.budget
    for parts in batch:
        for j, p in enumerate(parts):
            budget[j] = p / steps * lap_energy
        t = kers_lap_time(record, arrays, k.record, plan, float(base.speed[0]), state0,
                          base.envelope, out_lap, out_kers, ref)
        if split:
            # the zone over the line, as split_at_line shares it: the part after the line
            # gets what the part before it did not spend
            before, after = split
            spent = min(float(out_kers.zone_spent[before]), float(budget[before]))
            if spent < budget[before]:
                budget[after], budget[before] = budget[before] - spent, spent
                t = kers_lap_time(record, arrays, k.record, plan, float(base.speed[0]), state0,
                                  base.envelope, out_lap, out_kers, ref)
                budget[after] = 0.0
        out.append((parts, t))
    return out


def _run_brute_force(problem: LTOProblem, numbers: list[int], steps: int, workers: int):
    """Yield (parts, lap time) for every composition; in parallel when workers > 1."""
    shares = problem.shares_plan(numbers, [0.0] * len(numbers))
    plan = plan_record(problem.track, shares)._replace(budget=shares.budget.copy())
    state = (problem.arrays, problem.track, problem.base, problem.kers_arrays, plan, steps,
             problem.lap_energy, shares.line_split)
    comps = compositions(steps, len(numbers))
    batch_size = 256

    def batches():
        while True:
            chunk = list(itertools.islice(comps, batch_size))
            if not chunk:
                return
            yield chunk

    if workers <= 1:
        _worker_init(state)
        for chunk in batches():
            yield from _evaluate_batch(chunk)
        return
    import multiprocessing as mp
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else mp.get_context()
    with ctx.Pool(workers, initializer=_worker_init, initargs=(state,)) as pool:
        for result in pool.imap_unordered(_evaluate_batch, batches()):
            yield from result


@dataclass
class LTOResult:
    """The fastest deployment found.

    Attributes
    ----------
    lap_time, lap_time_no_kers, gain : float
        [s].
    plan : DeploymentPlan
        The deployment.
    zone_table : DataFrame
        The paper's Chart 1: zone, KERS energy [J] and share, start speed
        [m/s], length [m], for the zones that get energy.
    laps_simulated : int
        Full laps simulated (exact: allocation iterations; its zone runs are
        counted in ``zone_runs``).
    runtime : float
        [s].
    success : bool
        The full-lap check agrees with the solver to :data:`CHECK_TOLERANCE` and
        some deployment gave a finite lap time (see :meth:`LTOProblem.solve`).
    message : str
        Why ``success`` is False ("" otherwise).
    """

    problem: LTOProblem
    method: str
    plan: DeploymentPlan
    lap: LapArrays
    kers: KersLapArrays
    laps_simulated: int
    runtime: float
    zone_numbers: list[int]
    zone_energy: list[float]
    zone_runs: int = 0
    predicted_gain: float | None = None
    zone_curves: tuple | None = None
    success: bool = field(default=True)
    message: str = ""

    @property
    def lap_time(self) -> float:
        return self.lap.lap_time

    @property
    def lap_time_no_kers(self) -> float:
        return self.problem.base.lap_time

    @property
    def gain(self) -> float:
        return self.lap_time_no_kers - self.lap_time

    @property
    def zone_table(self) -> pd.DataFrame:
        zt = self.problem.zone_table.set_index("zone")
        rows = []
        for z, e in zip(self.zone_numbers, self.zone_energy):
            if e <= 0:
                continue
            r = zt.loc[z]
            rows.append({"zone": z, "kers_energy_j": e,
                         "kers_energy_pct": 100.0 * e / self.problem.lap_energy,
                         "start_distance_m": float(r["start_distance"]),
                         "start_speed_mps": float(r["entry_speed"]),
                         "length_m": float(r["length"])})
        return pd.DataFrame(rows, columns=["zone", "kers_energy_j", "kers_energy_pct",
                                           "start_distance_m", "start_speed_mps", "length_m"])

    @property
    def channels(self) -> pd.DataFrame:
        """Per segment: distance, speed with and without KERS [m/s], KERS power at the
        wheels [W] and the store's state of charge [-]."""
        p = self.problem
        n = p.track.n_segments
        v = self.lap.speed
        return pd.DataFrame({
            "distance": p.track.distance[:n],
            "speed": v[:n],
            "speed_no_kers": p.base.speed[:n],
            "kers_power": self.kers.kers_force * 0.5 * (v[:-1] + v[1:]),
            "state_of_charge": p.kers_arrays.soc(self.kers.store_energy[:n]),
        })

    def to_frame(self) -> pd.DataFrame:
        """The lap as a table (``hybridlap lto``'s ``lto_channels.csv``): per segment, values
        at its start: time with and without KERS [s], the segment's time [s], speeds with
        and without KERS [m/s and km/h], KERS force [N] and power at the wheels [W]
        (segment means), store energy [J] and state of charge [-]."""
        p = self.problem
        n = p.track.n_segments
        lap, base, k = self.lap, p.base, self.kers
        dt = np.asarray(lap.dt, dtype=float)
        force = np.asarray(k.kers_force, dtype=float)
        store = np.asarray(k.store_energy, dtype=float)
        return pd.DataFrame({
            "distance_m": p.track.distance[:n],
            "time_s": np.concatenate(([0.0], np.cumsum(dt)[:-1])),
            "time_no_kers_s": np.concatenate(([0.0], np.cumsum(base.dt)[:-1])),
            "dt_s": dt,
            "speed_mps": lap.speed[:n],
            "speed_kmh": lap.speed[:n] * MS_TO_KMH,
            "speed_no_kers_mps": base.speed[:n],
            "speed_no_kers_kmh": base.speed[:n] * MS_TO_KMH,
            "kers_force_n": force,
            "kers_power_w": force * p.track.step / dt,
            "store_energy_j": store[:n],
            "state_of_charge": p.kers_arrays.soc(store[:n]),
        })

    def zone_frame(self) -> pd.DataFrame:
        """The paper's Chart 1 as a table (``hybridlap lto``'s ``zones.csv``): the zones
        that get energy, with their share [%] and energy [kJ], start speed [km/h],
        length [m] and start distance [m]."""
        zt = self.zone_table
        out = zt[["zone", "kers_energy_pct"]].copy()
        out["kers_energy_kj"] = zt["kers_energy_j"] / 1e3
        out["start_speed_kmh"] = zt["start_speed_mps"] * MS_TO_KMH
        out["length_m"] = zt["length_m"]
        out["start_distance_m"] = zt["start_distance_m"]
        return out

    def compare_heuristics(self, exact: "LTOResult | None" = None) -> pd.DataFrame:
        """This result against the FCFB, LS and LBP rules of thumb and the exact optimum
        (see :func:`hybridlap.optimisers.heuristics.compare_heuristics`); ``exact``
        defaults to this result if it is exact, else the problem is solved exactly."""
        from .heuristics import compare_heuristics

        if exact is None:
            exact = self if self.method == "exact" else self.problem.solve("exact")
        return compare_heuristics(self.problem, self, exact)

    def plot(self):
        """KERS power and speed along the lap with the zone table, as a Figure."""
        from ..plotting import plot_lto
        return plot_lto(self)

    def summary(self) -> dict:
        p = self.problem
        return {
            "car": p.car_k.name, "track": p.track.name, "kers": p.layout.name,
            "rules": p.rule_set.name, "method": self.method,
            "lap_time_s": round(self.lap_time, 4),
            "lap_time_no_kers_s": round(self.lap_time_no_kers, 4),
            "gain_s": round(self.gain, 4),
            "kers_released_kj": round(self.kers.released / 1e3, 3),
            "laps_simulated": int(self.laps_simulated),
            "zone_runs": int(self.zone_runs),
            "runtime_s": round(self.runtime, 4),
            "zone_energy_kj": {str(z): round(e / 1e3, 3)
                               for z, e in zip(self.zone_numbers, self.zone_energy) if e > 0},
        }
