"""Energy management: deployment and harvesting chosen together, for the fastest lap.

The LTO (:mod:`hybridlap.optimisers.lto`) answers the 2009 question, where to spend the
energy that braking gives for free. Under the 2014 and 2026 rules harvesting costs time
(super-clipping on a straight, lift-and-coast before a corner), deployment is limited by
a speed taper, the store has a window and recharge a per-lap cap. This optimiser keeps
the LTO's decomposition: a traction zone ends in a braking zone that puts the car back
on the braking envelope at the next apex, whatever it did before, so a lap is a chain
of *parts* (a zone's run from its start to that apex; the zone over the line is two
parts, after and before the line). Each part's candidates (see
:mod:`hybridlap.optimisers.energy_kernel`) are a deployment budget on a grid of
``unit`` joules, from the zone's start at full power (skipping the segments where the
engine alone saturates the rear tyres, where energy buys no time, and harvesting there
instead the engine's force the tyres do not take), followed by nothing,
super-clipping or lift-and-coast from one of a few points up to the braking point;
braking regenerates first and for free. A dynamic programme over the parts, with the
stored energy and, where the rules limit them per lap, the released and the recovered
energy as its state, chooses one candidate per part.

Modes: ``qualifying`` starts at ``soc_start`` (default a full store) and may end
anywhere in the window; ``sustaining`` ends where it started (with ``soc_start`` None
the start is chosen too, on a grid of tenths of the window).

Every allocation is checked by a full lap of the kernel. Where the check disagrees
with the programme's prediction (a part that did not end on the envelope, the line
zone's speed at the line, the grid's rounding), the parts whose start speed changed
are run again at the simulated lap's speeds and the programme solved again, keeping
the fastest lap simulated. In sustaining mode the last step moves one deployment
budget until the lap ends within ``SUSTAIN_TOLERANCE`` of its start. The result's
plan (per segment: the power request, the lift-and-coast flags and the budget it deploys
under, with each budget's energy) is written as a plan CSV that ``hybridlap lap --plan
FILE`` replays to the same lap time.

Assumptions (what "exact" is exact under): the parts decouple at the envelope; within
a part the policy is one of the family above on its grids (``unit``, ``clip_points``,
``lift_points``); the parts are run from the top of a window widened upwards, which does
not bind in a run, with a battery's losses at the stored energy the last simulated lap
reached the part with (the window's middle at first) (the programme applies the window and the per-lap limits).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import logging

import numpy as np
import pandas as pd

from ..compilation import run_clock, run_time
from ..exceptions import ConfigError, input_error
from ..kers import DEFAULT_KERS, DEFAULT_RULES
from ..kers.plan import DeploymentPlan, write_plan_csv
from ..solver.lap import (LapResult, planning_zones, plan_record, run_kernel, run_kers_kernel,
                          simulate_lap, straight_zones)
from ..models.kers import STORE_BATTERY
from ..solver.records import (KMODE_BRAKING, KMODE_DRIVE_HARVEST, KMODE_LIFT_COAST,
                              kers_buffers, lap_buffers)
from ..track import Track
from ..units import MS_TO_KMH
from ..vehicle import Car
from .energy_kernel import (VARIANT_CLIP, VARIANT_LIFT, VARIANT_NONE, Candidates, Parts,
                            Variants, allocate_energy, end_costs, part_candidates)
from .lto import LTOProblem, zone_runs
from .lto_kernel import plan_scratch

log = logging.getLogger("hybridlap")

MODES = ("qualifying", "sustaining")
"""The lap modes (see the module)."""
ITERATIONS = 5
"""Most rounds of candidates and programme (see the module)."""
SUSTAIN_TOLERANCE = 1.0
"""How far a sustaining lap may end from its start [J]."""
LINE_CLASSES = 5
"""Qualifying: speeds at the line the part after it is run from at first (spread over the
end speeds of the part before it; see :meth:`EnergyProblem._split_programme`)."""
MARGINAL_UNITS = 5
"""Grid units over which :meth:`EnergyResult.marginal_value` takes its difference."""
ENERGY_TOLERANCE = math.inf
"""A part is run again when the simulated lap reaches it with a stored energy this far
from the one its candidates were run at [J] (a battery's losses depend on it); by default
never: on Catalunya (f1-2026, qualifying) running them again at 100 kJ gave the same
lap at twice the runs."""
CHECK_TOLERANCE = 0.05
"""How far the full lap may be from the programme's prediction before the result says so
[s] (``success`` False, with a warning): the store's grid, the battery's losses at the
store's energy and the speed at the line move the laps by up to about 30 ms on the
circuits of ``benchmarks/energy_dp.py``."""


@dataclass(frozen=True)
class EnergyDefaults:
    """The energy optimiser's defaults (the ``hybridlap lto --mode`` options read them).

    Attributes
    ----------
    mode : str
        One of :data:`MODES`.
    unit : float
        Deployment budget grid [J], and the grid of the released and recovered energy
        in the programme's state.
    state_unit : float
        The programme's grid of stored energy [J].
    clip_points, lift_points : int
        Super-clipping starts (spread evenly over each traction run) and lift-and-coast
        starts (over its last ``lift_share``) per part.
    lift_share : float
        Share of a traction run the longest lift-and-coast covers [-].
    """

    mode: str = "qualifying"
    unit: float = 100e3
    state_unit: float = 20e3
    clip_points: int = 4
    lift_points: int = 3
    lift_share: float = 0.5


DEFAULTS = EnergyDefaults()


@dataclass
class EnergyProblem:
    """Fastest lap with deployment and harvesting chosen together.

    Parameters
    ----------
    car, track : Car, Track
    kers, rules : str or loaded objects, optional
        Default the car's ``default_kers`` and ``default_rules`` (``f1-2026``:
        ``mguk-2026`` and ``fia-2026``), else E2 and fia-2009.
    mode : str
        ``"qualifying"`` or ``"sustaining"`` (see the module).
    soc_start : float, optional
        State of charge at the start [0-1]; qualifying default 1, sustaining default
        chosen by the optimiser.
    unit, state_unit : float
        Energy grids [J] (see :class:`EnergyDefaults`).
    clip_points, lift_points : int
        Harvest starts per part (see :class:`EnergyDefaults`).
    mass : float, optional
        Total vehicle mass without KERS [kg] (fuel load), as in
        :func:`hybridlap.simulate_lap`.
    energy_tolerance : float
        See :data:`ENERGY_TOLERANCE` [J].
    harvest_spare : bool
        Where a deployment region's engine alone saturates the rear tyres, harvest the
        engine's force they do not take (part-throttle harvesting: no time lost, fuel
        spent); False deploys nothing there and harvests nothing (the 2009 LTO's choice).
    """

    car: Car
    track: Track
    kers: object = None
    rules: object = None
    mode: str = DEFAULTS.mode
    soc_start: float | None = None
    unit: float = DEFAULTS.unit
    state_unit: float = DEFAULTS.state_unit
    clip_points: int = DEFAULTS.clip_points
    lift_points: int = DEFAULTS.lift_points
    mass: float | None = None
    energy_tolerance: float = ENERGY_TOLERANCE
    harvest_spare: bool = True

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise input_error(ConfigError, "energy optimiser", "mode", self.mode,
                              "must be 'qualifying' or 'sustaining'")
        for name in ("unit", "state_unit"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 1e3):
                raise input_error(ConfigError, "energy optimiser", name, value,
                                  "must be at least 1000 J")
        for name in ("clip_points", "lift_points"):
            value = getattr(self, name)
            if int(value) != value or not 0 <= value <= 50:
                raise input_error(ConfigError, "energy optimiser", name, value,
                                  "must be an integer from 0 to 50")
        if self.soc_start is not None and not (0.0 <= self.soc_start <= 1.0):
            raise input_error(ConfigError, "energy optimiser", "soc_start", self.soc_start,
                              "must be from 0 to 1")
        kers = self.kers or self.car.default_kers or DEFAULT_KERS
        rules = self.rules or self.car.default_rules or DEFAULT_RULES
        soc = self.soc_start if self.soc_start is not None else (
            1.0 if self.mode == "qualifying" else 0.5)
        self.lto = LTOProblem(self.car, self.track, kers=kers, rules=rules, initial_soc=soc,
                              mass=self.mass)
        # the lap the plan replays drives in Straight Mode where the rules allow it
        # (simulate_lap), so the merged lap, its zones and every run here do too
        lto = self.lto
        self.straight = straight_zones(lto.car_k, lto.rule_set, self.track)
        self.base = run_kernel(lto.arrays, self.track, straight=self.straight)
        self.zone_table = planning_zones(self.base, self.track)
        k = self.lto.kers_arrays.record
        self.energy_min, self.energy_max = float(k.energy_min), float(k.energy_max)
        self.window = self.energy_max - self.energy_min
        if not self.window > 0:
            raise input_error(ConfigError, "energy optimiser", "kers", self.lto.layout.name,
                              "has no usable store window")
        # the zone over the line as one part over it, first (a periodic lap may start
        # anywhere); qualifying also as two parts, after the line first and before it last
        self.parts, self.layouts = _parts(self.zone_table, self.track.n_segments,
                                          self.base.speed, split=self.mode == "qualifying")
        self.variants = _variants(self.parts, int(self.clip_points), int(self.lift_points),
                                  DEFAULTS.lift_share)
        rules_rec = k.rules
        self.units_max = int(math.floor(min(self.window, rules_rec.release_limit)
                                        / self.unit + 1e-9))
        self.limits = np.array([
            int(round(self.window / self.state_unit)) + 1,
            _levels(rules_rec.release_limit, self.unit),
            _levels(rules_rec.recovery_limit, self.unit)], dtype=np.int64)

    # ------------------------------------------------------------------ candidates
    def candidates(self, speeds: np.ndarray | None = None, todo=None,
                   into: Candidates | None = None, energy: np.ndarray | None = None
                   ) -> tuple[Candidates, int]:
        """Run the candidates of the parts ``todo`` (default all) from ``speeds`` (default
        the merged lap's at each part's start) and the stored ``energy`` [J] (default the
        window's top); fills ``into`` or a new table."""
        p, v = self.parts, self.variants
        if speeds is not None:
            p = p._replace(start_speeds=np.asarray(speeds, dtype=float))
        shape = (p.starts.size, v.kind.shape[1], self.units_max + 1)
        c = into or Candidates(np.zeros(shape, np.int8), *(np.full(shape, np.inf)
                                                          for _ in range(11)))
        todo = np.arange(p.starts.size) if todo is None else np.asarray(todo, dtype=np.int64)
        n = self.track.n_segments
        plan = plan_record(self.track, None, None, self.straight)
        plan = plan_scratch(n, 2)._replace(lift_coast=np.zeros(n, dtype=np.int8),
                                        straight_zone=plan.straight_zone)
        k = self.lto.smart_arrays
        # every run starts at the window's top, which is widened up by its size so that
        # it never binds in a run (the programme applies the window); a battery's voltage
        # is shifted so that the run's losses are those at the part's reference energy
        # ``energy`` [J] (default the window's middle)
        wide = k.record._replace(energy_max=self.energy_max + self.window,
                                 harvest_spare=bool(self.harvest_spare))
        if energy is None:
            energy = np.full(p.starts.size, 0.5 * (self.energy_min + self.energy_max))
        scratch = (self.base.envelope, lap_buffers(n), kers_buffers(n, 2))
        runs = 0
        for j in todo:
            record = wide
            if wide.store == STORE_BATTERY:
                record = wide._replace(voltage_empty=wide.voltage_empty + wide.voltage_per_energy
                                       * (float(energy[j]) - self.energy_max))
            runs += part_candidates(self.track.kernel_record, self.lto.arrays, record, plan,
                                    self.energy_max, scratch, p, v, float(self.unit),
                                    self.units_max, np.array([j], dtype=np.int64), c)
        return c, runs

    def moves(self, c: Candidates) -> tuple[np.ndarray, np.ndarray]:
        """The programme's tables: candidate times (P, C) and moves (P, C, 6), the store's
        in ``state_unit`` (its lowest and highest on the way rounded outwards), the
        released and recovered energy in ``unit`` (rounded up, so that the lap keeps to
        the per-lap limits the programme keeps to)."""
        valid = c.valid.reshape(c.valid.shape[0], -1) == 1
        times = np.where(valid, c.time.reshape(valid.shape), np.inf)
        moves = np.zeros(valid.shape + (6,), dtype=np.int64)
        cols = [(c.store_change, self.state_unit, np.rint), (c.store_low, self.state_unit, np.floor),
                (c.store_high, self.state_unit, np.ceil), (c.released, self.unit, np.ceil),
                (c.recovered, self.unit, np.ceil)]
        for j, (a, u, rounding) in enumerate(cols):
            a = np.where(valid, a.reshape(valid.shape), 0.0) / u
            if rounding is np.ceil:
                a = a - 1e-6        # a budget's exact multiple stays itself
            elif rounding is np.floor:
                a = a + 1e-6
            moves[:, :, j] = rounding(a).astype(np.int64)
        kinds = np.repeat(self.variants.kind[:, :, None], c.valid.shape[2], axis=2)
        moves[:, :, 5] = (kinds.reshape(valid.shape) != VARIANT_NONE).astype(np.int64)
        return times, moves

    def level(self, soc: float) -> int:
        """The store grid level of a state of charge [0-1]."""
        return min(int(round(soc * self.window / self.state_unit)), int(self.limits[0]) - 1)

    def solve(self, progress=None) -> "EnergyResult":
        """Solve (see the module); ``progress`` is an optional callable ``(done, total)``."""
        t0 = run_clock()
        c, runs = self.candidates()
        speeds = self.parts.start_speeds.copy()
        energy = np.full(speeds.size, 0.5 * (self.energy_min + self.energy_max))
        self._classes = {}
        split = self.layouts[1] if len(self.layouts) > 1 else None
        if split is not None:
            b = split[-1]
            vb = c.end_speed[b][c.valid[b] == 1]
            for v in np.linspace(vb.min(), vb.max(), LINE_CLASSES):
                runs += self._line_class(float(v), split[0])
        best = None
        for iteration in range(ITERATIONS):
            times, moves = self.moves(c)
            round_best = None
            for layout in self.layouts:
                if layout is split:
                    soc, predicted, choice, level = self._split_programme(times, moves, c,
                                                                          layout)
                else:
                    soc, predicted, choice, level = self._programme(times, moves, c, layout)
                if choice is None:
                    continue
                plan = self.budget_plan(c, choice)
                lap, ka = self._budget_lap(plan, soc)
                found = (choice, soc, lap, ka, predicted, plan, level, layout)
                if round_best is None or lap.lap_time < round_best[2].lap_time:
                    round_best = found
            if progress is not None:
                progress(iteration + 1, ITERATIONS)
            if round_best is None:
                break
            if best is None or round_best[2].lap_time < best[2].lap_time:
                best = round_best
            lap, ka, predicted = round_best[2], round_best[3], round_best[4]
            new = _part_speeds(self.parts, lap.speed)
            store = np.asarray(ka.store_energy)[self.parts.starts]
            moved = np.flatnonzero((np.abs(new - speeds) > 1e-6)
                                   | (np.abs(store - energy) > self.energy_tolerance))
            if moved.size == 0 or abs(lap.lap_time - predicted) < 1e-6:
                break
            if split is not None and split[0] in moved:
                # the run after the line: a class at the lap's speed at the line
                moved = moved[moved != split[0]]
                if all(abs(v - new[split[0]]) > 1e-6 for v in self._classes):
                    runs += self._line_class(float(new[split[0]]), split[0])
            speeds[moved] = new[moved]
            energy[moved] = store[moved]
            if moved.size:
                c, more = self.candidates(speeds, moved, c, energy)
                runs += more
        if best is None:
            raise input_error(ConfigError, "energy optimiser", "mode", self.mode,
                              "no allocation keeps the store inside its window on this lap")
        choice, soc, lap, ka, predicted, plan, level, layout = best
        if self.mode == "sustaining":
            plan, lap, ka = self._sustain(plan, soc, lap, ka)
        result = self._result(c, choice, soc, predicted, plan, runs, iteration + 1)
        result.start_level, result.layout = level, layout
        result.runtime = run_time(t0)
        return result

    def lap_table(self, levels: int = 21, c: Candidates | None = None):
        """The lap's time against the store at its start and its end, for the stint DP
        (:mod:`hybridlap.optimisers.stint`): a :class:`~hybridlap.optimisers.stint.LapTable`
        on ``levels`` store levels spread over the window [J above its bottom], each entry
        the programme's fastest lap (over every layout that runs from line to line) from
        level i to level j exactly (``inf`` where none), with the merged lap's fuel use.
        The entries are the programme's times; the lap at each is not simulated."""
        from .stint import LapTable

        if self.mode != "qualifying":
            raise input_error(ConfigError, "energy optimiser", "mode", self.mode,
                              "lap tables run from line to line: build them in qualifying mode")
        if c is None:
            c, _ = self.candidates()
        times, moves = self.moves(c)
        top = int(self.limits[0]) - 1
        grid = np.unique(np.rint(np.linspace(0, top, max(2, int(levels)))).astype(np.int64))
        table = np.full((grid.size, grid.size), np.inf)
        ends = np.empty(top + 1)
        for layout in self.layouts:
            for i, s0 in enumerate(grid):
                end_costs(times[layout], moves[layout], self.limits, int(s0), ends)
                table[i] = np.minimum(table[i], ends[grid])
        return LapTable(grid * self.state_unit, table, float(self.base.fuel_used))

    # ------------------------------------------------------------------ steps
    def _programme(self, times, moves, c, layout):
        """The programme from the problem's start (sustaining without a start: the best of
        a grid of tenths of the window): (state of charge at the line [0-1], lap time [s],
        choice per part (-1 for the parts not in ``layout``, the parts in driving order
        the programme runs over), the programme's start level), or (None, inf, None, -1)
        when nothing is feasible.

        Sustaining, the first part runs over the line, so the programme starts at the
        apex before it; the state of charge at the line is the start's plus what that
        part's run stored up to the line; with a given start, the apex's level is moved
        (twice at most) until the line's is the one asked for."""
        if self.mode == "sustaining" and self.soc_start is None:
            starts = sorted({self.level(x / 10) for x in range(11)})
        else:
            starts = [self.level(self.lto.kers_arrays.soc(self.lto.kers_arrays.initial_energy))]
        best = (None, math.inf, None, -1)
        over = bool(self.parts.follow_starts[layout[0]] >= 0)
        for target in starts:
            s0 = target
            for _ in range(3 if over and self.soc_start is not None else 1):
                local = np.zeros((layout.size, 2), dtype=np.int64)
                final = s0 if self.mode == "sustaining" else -1
                t, end = allocate_energy(times[layout], moves[layout], self.limits, s0, final,
                                         local, False)
                if end < 0:
                    break
                choice = np.full((self.parts.starts.size, 2), -1, dtype=np.int64)
                choice[layout] = local
                # periodic (sustaining): the first part's run before the line is the lap's
                # end, so the line sits inside it; qualifying starts at the line
                line = s0 * self.state_unit + (self._line_store(c, choice, layout[0])
                                               if self.mode == "sustaining" else 0.0)
                shift = target - int(round(line / self.state_unit))
                if shift == 0 or not 0 <= s0 + shift < self.limits[0]:
                    break
                s0 += shift
            if end >= 0 and t < best[1]:
                best = (min(1.0, max(0.0, line / self.window)), t, choice, s0)
        return best

    def _line_class(self, speed: float, a: int) -> int:
        """Run the candidates of the part after the line, ``a``, from ``speed`` [m/s] at
        the line, and keep its rows of the programme's tables as that speed's class;
        returns the runs."""
        speeds = self.parts.start_speeds.copy()
        speeds[a] = speed
        c, runs = self.candidates(speeds, [a])
        times, moves = self.moves(c)
        self._classes[speed] = (times[a].copy(), moves[a].copy())
        return runs

    def _split_programme(self, times, moves, c, layout):
        """The programme over the layout with the zone over the line as two parts: the run
        after the line starts at the speed the run before it (the lap's last part) ends
        with. For each class of that speed (:data:`LINE_CLASSES`, and each speed a
        simulated lap reached the line at), the part after the line takes the class's
        table and the last part only its candidates that end nearest that class."""
        a, b = layout[0], layout[-1]
        centres = np.array(sorted(self._classes))
        nearest = np.argmin(np.abs(c.end_speed[b].reshape(-1)[:, None] - centres[None, :]),
                            axis=1)
        best = (None, math.inf, None, -1)
        for j, v in enumerate(centres):
            t2, m2 = times.copy(), moves.copy()
            t2[a], m2[a] = self._classes[float(v)]
            t2[b] = np.where(nearest == j, times[b], np.inf)
            found = self._programme(t2, m2, c, layout)
            if found[2] is not None and found[1] < best[1]:
                best = found
        return best

    def _line_store(self, c: Candidates, choice: np.ndarray, p: int) -> float:
        """What part ``p``'s chosen run stored up to the line [J] (0 unless it runs over
        the line)."""
        if self.parts.follow_starts[p] < 0:
            return 0.0
        v, k = divmod(int(choice[p, 0]), c.valid.shape[2])
        return float(c.line_store[p, v, k])

    def budget_plan(self, c: Candidates, choice: np.ndarray) -> DeploymentPlan:
        """The plan of a choice of candidates: a budget per part (a part over the line
        has two, before and after it, shared as its run shared them)."""
        n = self.track.n_segments
        request = np.zeros(n)
        zone = np.full(n, -1, dtype=np.int64)
        lift = np.zeros(n, dtype=np.int8)
        parts = self.parts
        budget = np.zeros(2 * parts.starts.size)
        nk = c.valid.shape[2]
        for p, (ci, _) in enumerate(choice):
            if ci < 0:
                continue
            v, k = divmod(int(ci), nk)
            cut, kind = int(self.variants.cut[p, v]), int(self.variants.kind[p, v])
            segments = _traction_segments(parts, p)
            first = int(parts.ends[p] - parts.starts[p])
            before = segments[:cut][:first]
            after = segments[:cut][first:]
            request[segments[:cut]] = np.inf
            zone[before], zone[after] = 2 * p, 2 * p + 1
            total = k * self.unit
            if parts.follow_starts[p] >= 0:
                spent = min(total, float(c.line_released[p, v, k]))
                budget[2 * p], budget[2 * p + 1] = spent, total - spent
            else:
                budget[2 * p] = total
            if kind == VARIANT_CLIP:
                request[segments[cut:]] = -np.inf
            elif kind == VARIANT_LIFT:
                lift[segments[cut:]] = 1
        return DeploymentPlan(request, zone, budget, "energy optimiser (budgets)",
                              lift_coast=lift if lift.any() else np.zeros(0, dtype=np.int8),
                              skip_saturated=True, harvest_spare=bool(self.harvest_spare))

    def _kers_arrays(self, soc: float):
        from ..kers import pack_kers
        p = self.lto
        return pack_kers(p.layout, p.rule_set, p.car_k, soc)

    def _budget_lap(self, plan: DeploymentPlan, soc: float):
        k = self._kers_arrays(soc).with_options(skip_saturated=True,
                                                harvest_spare=bool(self.harvest_spare))
        return run_kers_kernel(self.lto.arrays, self.track, self.base, k, plan,
                               k.initial_energy, straight=self.straight)

    def _sustain(self, plan, soc, lap, ka):
        """Move the deployment budgets (secant, one at a time, the largest first) until
        the lap ends where it started, within ``SUSTAIN_TOLERANCE``: a lap short of energy
        deploys less in a budget that deployed; a lap with energy over deploys more in a
        budget that was spent in full. A surplus that no budget can take (every one
        saturated by the machine, the taper or the per-lap limits) is left: the lap
        then ends above its start by at most the programme's grid unit."""
        e0 = float(self._kers_arrays(soc).initial_energy)
        error = float(ka.store_energy[-1]) - e0
        for p in np.argsort(-plan.budget):
            if abs(error) <= SUSTAIN_TOLERANCE:
                break
            spent = float(ka.zone_spent[p])
            if not (spent > 0.0 if error < 0 else spent >= plan.budget[p] - 1.0):
                continue
            b0, f0 = spent, error
            b1 = max(0.0, b0 + error)
            for _ in range(8):
                budget = plan.budget.copy()
                budget[p] = b1
                trial = dataclasses.replace(plan, budget=budget)
                lap1, ka1 = self._budget_lap(trial, soc)
                f1 = float(ka1.store_energy[-1]) - e0
                if abs(f1) < abs(error) or (f1 >= 0 > error):
                    plan, lap, ka, error = trial, lap1, ka1, f1
                if abs(f1) <= SUSTAIN_TOLERANCE or f1 == f0 or b1 == b0:
                    break
                b0, f0, b1 = b1, f1, max(0.0, b1 - f1 * (b1 - b0) / (f1 - f0))
        return plan, lap, ka

    def _result(self, c, choice, soc, predicted, plan, runs, rounds) -> "EnergyResult":
        """The result: the plan's lap as :func:`hybridlap.simulate_lap` drives it (what
        ``hybridlap lap --plan`` replays)."""
        p = self.lto
        plan = dataclasses.replace(plan, description=f"energy optimiser ({self.mode})")
        lap = simulate_lap(self.car, self.track, kers=p.layout, rules=p.rule_set, plan=plan,
                           initial_soc=soc, mass=self.mass)
        result = EnergyResult(self, plan, lap, soc, float(predicted), choice, c, runs, rounds)
        gap = lap.lap_time - float(predicted)
        if not abs(gap) <= CHECK_TOLERANCE:
            result.success = False
            result.message = (f"the full lap took {lap.lap_time:.6f} s, the programme predicted "
                              f"{float(predicted):.6f} s ({gap * 1e3:+.1f} ms): the parts did not "
                              "decouple as assumed; the lap is a feasible plan, maybe not the "
                              "optimum")
            log.warning("energy optimiser: %s", result.message)
        return result


def _levels(limit: float, unit: float) -> int:
    """Grid levels of a per-lap limit [J] (1: no limit)."""
    return int(math.floor(limit / unit + 1e-9)) + 1 if math.isfinite(limit) else 1


def _parts(zones: pd.DataFrame, n: int, speed: np.ndarray, split: bool
           ) -> tuple[Parts, list[np.ndarray]]:
    """The lap's parts (see the module) and the layouts the programme runs over (part
    indices in driving order): the zone over the line as one part over it, first, and,
    with ``split``, also as two parts, after the line first and before it last."""
    starts, ends, stops, fs, fe, fstop = zone_runs(zones, n)
    rows = []
    for z in range(starts.size):
        if fs[z] >= 0:
            rows.append(("over", -1, int(starts[z]), n, -1, int(fs[z]), int(fe[z]),
                         int(fstop[z])))
            if split:
                rows.append(("after", 0, int(fs[z]), int(fe[z]), int(fstop[z]), -1, -1, -1))
                rows.append(("before", n, int(starts[z]), n, -1, -1, -1, -1))
        else:
            rows.append(("", int(starts[z]), int(starts[z]), int(ends[z]), int(stops[z]),
                         -1, -1, -1))
    first = min(r[2] if r[5] < 0 else r[5] for r in rows if r[0] != "after")
    if first > 0:
        # the lap starts in the braking zone before the first traction zone: a part with
        # no traction run, from the line to that zone's start
        rows.append(("", 0, 0, 0, first, -1, -1, -1))
    rows.sort(key=lambda r: r[1])
    a = np.array([r[2:] for r in rows], dtype=np.int64).reshape(-1, 6)
    parts = Parts(*(a[:, j].copy() for j in range(6)), speed[a[:, 0]].astype(float))
    kinds = [r[0] for r in rows]
    layouts = [np.array([i for i, k in enumerate(kinds) if k in ("", "over")], dtype=np.int64)]
    if "after" in kinds:
        layouts.append(np.array([i for i, k in enumerate(kinds) if k in ("", "after", "before")],
                                dtype=np.int64))
    return parts, layouts


def _part_segments(parts: Parts, p: int, n: int) -> np.ndarray:
    """The segments of part ``p``'s run, from its start to where it stops."""
    stop = n if parts.stops[p] < 0 else int(parts.stops[p])
    seg = np.arange(parts.starts[p], stop)
    if parts.follow_starts[p] >= 0:
        seg = np.concatenate((seg, np.arange(parts.follow_starts[p], parts.follow_stops[p])))
    return seg


def _traction_segments(parts: Parts, p: int) -> np.ndarray:
    """The segments of part ``p``'s traction run, in driving order."""
    seg = np.arange(parts.starts[p], parts.ends[p])
    if parts.follow_starts[p] >= 0:
        seg = np.concatenate((seg, np.arange(parts.follow_starts[p], parts.follow_ends[p])))
    return seg


def _part_speeds(parts: Parts, speed: np.ndarray) -> np.ndarray:
    return np.asarray(speed, dtype=float)[parts.starts]


def _variants(parts: Parts, clip_points: int, lift_points: int, lift_share: float) -> Variants:
    """Per part: nothing after the deployment, super-clipping from ``clip_points`` starts
    spread over the traction run, lift-and-coast from ``lift_points`` over its last
    ``lift_share`` (none on a run that ends at the line, which has no braking point).
    Cuts are positions along the traction run [segments from its start]."""
    count = 1 + clip_points + lift_points
    kind = np.full((parts.starts.size, count), -1, dtype=np.int64)
    cut = np.zeros_like(kind)
    for p in range(parts.starts.size):
        length = int(_traction_segments(parts, p).size)
        kind[p, 0], cut[p, 0] = VARIANT_NONE, length
        seen = set()
        for j in range(1, clip_points + 1):
            x = length - int(round(j * length / clip_points))
            if 0 <= x < length and x not in seen:
                seen.add(x)
                kind[p, j], cut[p, j] = VARIANT_CLIP, x
        if parts.stops[p] < 0 and parts.follow_starts[p] < 0:
            continue
        seen = set()
        for j in range(1, lift_points + 1):
            x = length - int(round(j * lift_share * length / lift_points))
            if 0 <= x < length and x not in seen:
                seen.add(x)
                kind[p, clip_points + j], cut[p, clip_points + j] = VARIANT_LIFT, x
    return Variants(kind, cut)


@dataclass
class EnergyResult:
    """The fastest lap found (see :class:`EnergyProblem`).

    Attributes
    ----------
    plan : DeploymentPlan
        Per segment, the power request, the lift-and-coast flags and the budget (one per
        part, two for a part over the line), with the budgets' energy: what the lap
        replays.
    lap : LapResult
        That lap, simulated by :func:`hybridlap.simulate_lap`.
    soc_start : float
        State of charge at the start [0-1].
    predicted : float
        The programme's lap time [s].
    runs : int
        Part runs made; ``rounds``: candidate-programme rounds.
    runtime : float
        [s].
    """

    problem: EnergyProblem
    plan: DeploymentPlan
    lap: LapResult
    soc_start: float
    predicted: float
    choice: np.ndarray
    candidates: Candidates
    runs: int
    rounds: int
    runtime: float = 0.0
    start_level: int = 0
    message: str = ""
    layout: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    success: bool = field(default=True)

    @property
    def lap_time(self) -> float:
        return float(self.lap.lap_time)

    def energies(self) -> dict:
        """The lap's energies [J]: ``deployed``, ``harvested`` and by mode
        (:meth:`hybridlap.solver.lap.LapResult.energy_by_mode`)."""
        return self.lap.energy_by_mode()

    @property
    def soc_start_j(self) -> float:
        return float(self.lap.kers.store_energy[0]) - self.problem.energy_min

    @property
    def soc_end_j(self) -> float:
        return float(self.lap.kers.store_energy[-1]) - self.problem.energy_min

    def distances(self) -> dict:
        """Super-clipping and lift-and-coast distances of the lap [m]."""
        mode = np.asarray(self.lap.kers.kers_mode)
        ds = self.problem.track.step
        return {"superclip": float(np.count_nonzero(mode == KMODE_DRIVE_HARVEST) * ds),
                "lift_coast": float(np.count_nonzero(mode == KMODE_LIFT_COAST) * ds)}

    def marginal_value(self) -> float:
        """The lap's marginal value of energy [s/MJ], by the programme: the time saved per
        MJ of stored energy, over ``MARGINAL_UNITS`` grid units (qualifying: that much
        more at the start; sustaining: the lap allowed to end that much lower than it
        started)."""
        p = self.problem
        times, moves = p.moves(self.candidates)
        times, moves = times[self.layout], moves[self.layout]
        s0, m = self.start_level, MARGINAL_UNITS
        choice = np.zeros((self.layout.size, 2), dtype=np.int64)
        if p.mode == "sustaining":
            t0, _ = allocate_energy(times, moves, p.limits, s0, s0, choice, True)
            t1, _ = allocate_energy(times, moves, p.limits, s0, max(0, s0 - m), choice, True)
            units = s0 - max(0, s0 - m)
        else:
            low, high = max(0, s0 - m), min(int(p.limits[0]) - 1, s0 + m)
            if high == low:
                return math.nan
            t0, _ = allocate_energy(times, moves, p.limits, low, -1, choice, False)
            t1, _ = allocate_energy(times, moves, p.limits, high, -1, choice, False)
            units = high - low
        if not (math.isfinite(t0) and math.isfinite(t1)) or units == 0:
            return math.nan
        return float((t0 - t1) / (units * p.state_unit) * 1e6)

    def zone_frame(self) -> pd.DataFrame:
        """Per part: zone number, start distance [m], net store energy [MJ], deployed and
        harvested by mode at the wheels [MJ], super-clip and lift distances [m], the time
        gained against no deployment and no harvest in the part [s] and the part's
        marginal value of energy [s/MJ] (the next grid unit of its deployment)."""
        p = self.problem
        track = p.track
        n = track.n_segments
        ka = self.lap.kers
        f = np.asarray(ka.kers_force)
        mode = np.asarray(ka.kers_mode)
        part = np.asarray(ka.part_throttle_force) if ka.part_throttle_force is not None \
            else np.zeros(n)
        take = np.where(f < 0.0, -f, 0.0) * track.step
        store = np.asarray(ka.store_energy)
        c = self.candidates
        nk = c.valid.shape[2]
        numbers = _part_zone_numbers(p)
        rows = []
        for j in self.layout:
            seg = _part_segments(p.parts, int(j), n)
            s = int(p.parts.starts[j])
            e = int(seg[-1]) + 1 if seg.size else s
            ci = int(self.choice[j, 0])
            v, k = divmod(ci, nk)
            t_none = c.time[j, 0, 0]
            # the next unit of deployment, 0 where the part deploys no more
            slope = 0.0
            if k + 1 < nk and c.valid[j, v, k + 1]:
                slope = (c.time[j, v, k] - c.time[j, v, k + 1]) / p.unit * 1e6
            rows.append({
                "zone": numbers[j], "start_distance_m": float(track.distance[s]),
                "net_mj": float(store[e] - store[s]) / 1e6 if p.parts.follow_starts[j] < 0
                else float(store[e] - store[0] + store[n] - store[s]) / 1e6,
                "deployed_mj": float(np.sum(np.where(f[seg] > 0, f[seg], 0.0)) * track.step / 1e6),
                "braking_mj": float(take[seg][mode[seg] == KMODE_BRAKING].sum() / 1e6),
                "superclip_mj": float((take[seg] - part[seg] * track.step)
                                      [mode[seg] == KMODE_DRIVE_HARVEST].sum() / 1e6),
                "part_throttle_mj": float((part[seg] * track.step)
                                          [mode[seg] == KMODE_DRIVE_HARVEST].sum() / 1e6),
                "lift_coast_mj": float(take[seg][mode[seg] == KMODE_LIFT_COAST].sum() / 1e6),
                "superclip_m": float(np.count_nonzero(mode[seg] == KMODE_DRIVE_HARVEST)
                                     * track.step),
                "lift_coast_m": float(np.count_nonzero(mode[seg] == KMODE_LIFT_COAST)
                                      * track.step),
                "time_gained_s": float(t_none - c.time[j, v, k]),
                "marginal_s_per_mj": float(slope),
            })
        return pd.DataFrame(rows)

    def to_frame(self) -> pd.DataFrame:
        """Per segment: distance [m], speed [m/s, km/h], KERS power at the wheels [W],
        stored energy above the window's bottom [MJ] and state of charge [-]."""
        p = self.problem
        n = p.track.n_segments
        lap, ka = self.lap.arrays, self.lap.kers
        dt = np.asarray(lap.dt, dtype=float)
        store = np.asarray(ka.store_energy, dtype=float)[:n] - p.energy_min
        return pd.DataFrame({
            "distance_m": p.track.distance[:n],
            "speed_mps": lap.speed[:n], "speed_kmh": lap.speed[:n] * MS_TO_KMH,
            "kers_power_w": np.asarray(ka.kers_force) * p.track.step / dt,
            "kers_mode": np.asarray(ka.kers_mode),
            "lift_coast": (np.zeros(n, dtype=np.int8) if self.plan.lift_coast.shape[0] != n
                           else self.plan.lift_coast),
            "store_mj": store / 1e6, "state_of_charge": store / p.window,
        })

    def write_plan(self, path) -> object:
        """Write the plan as a plan CSV that ``hybridlap lap --plan`` replays."""
        return write_plan_csv(self.plan, self.problem.track.distance, path)

    def summary(self) -> dict:
        p = self.problem
        e = self.energies()
        d = self.distances()
        return {
            "car": p.lto.car_k.name, "track": p.track.name, "kers": p.lto.layout.name,
            "rules": p.lto.rule_set.name, "mode": p.mode, "method": "energy-dp",
            "lap_time_s": round(self.lap_time, 6),
            "lap_time_no_kers_s": round(p.base.lap_time, 6),
            "predicted_lap_time_s": round(self.predicted, 6),
            "deployed_mj": round(e["deployed"] / 1e6, 4),
            "harvested_mj": round(e["harvested"] / 1e6, 4),
            "harvested_by_mode_mj": {m: round(e[m] / 1e6, 4) for m in
                                     ("braking", "superclip", "part_throttle", "lift_coast",
                                      "mguh")},
            "superclip_m": d["superclip"], "lift_coast_m": d["lift_coast"],
            "soc_start_mj": round(self.soc_start_j / 1e6, 4),
            "soc_end_mj": round(self.soc_end_j / 1e6, 4),
            "marginal_s_per_mj": round(self.marginal_value(), 4),
            "success": bool(self.success), "message": self.message,
            "unit_kj": p.unit / 1e3, "part_runs": int(self.runs), "rounds": int(self.rounds),
            "runtime_s": round(self.runtime, 4),
        }


def _part_zone_numbers(p: EnergyProblem) -> list[int]:
    """The zone number (:mod:`hybridlap.zone_numbering`) of each part."""
    zt = p.zone_table
    number = {}
    for z, s, e in zip(zt["zone"], zt["start_index"], zt["end_index"]):
        number[int(s)] = int(z)
        if e <= s:
            number[0] = int(z)
    return [number.get(int(s), -1) for s in p.parts.starts]


FUEL_CLASSES = 3
"""Fuel masses a stint's lap tables are built at (each lap takes the nearest)."""


def energy_stint(car: Car, track: Track, laps: int, kers=None, rules=None,
                 soc_start: float = 1.0, sustain: bool = False, fuel_classes: int = FUEL_CLASSES,
                 levels: int = 21, state_unit: float = 100e3, **options):
    """The fastest stint of ``laps`` flying laps with the store carried from lap to lap:
    the stint DP (:mod:`hybridlap.optimisers.stint`) over the energy optimiser's lap
    tables (:meth:`EnergyProblem.lap_table`), built at ``fuel_classes`` fuel masses from
    the car's fuel load down to what is left after the stint (the merged lap's fuel use
    per lap). ``soc_start`` [0-1] is the store at the start (rounded to the tables'
    levels); ``sustain`` ends the stint there, else it ends anywhere. ``options`` go to
    :class:`EnergyProblem` (the tables' store grid ``state_unit`` [J] is coarser than a
    lap's by default, for speed). Returns ``(StintResult, table time [s])``."""
    from .stint import StintProblem

    fuel0 = float(car.mass.fuel_kg)
    dry = float(car.mass.car_with_driver_kg)
    options["state_unit"] = state_unit
    probe = EnergyProblem(car, track, kers=kers, rules=rules, mode="qualifying",
                          mass=dry + fuel0, **options)
    burn = float(probe.base.fuel_used)
    fuels = np.linspace(fuel0, max(0.0, fuel0 - burn * (laps - 1)), max(1, int(fuel_classes)))
    t0 = time.perf_counter()
    tables = {}
    for fuel in fuels:
        problem = probe if fuel == fuel0 else EnergyProblem(
            car, track, kers=kers, rules=rules, mode="qualifying", mass=dry + float(fuel),
            **options)
        tables[float(fuel)] = problem.lap_table(levels)
    table_time = time.perf_counter() - t0
    grid = tables[float(fuels[0])].levels
    start = float(grid[int(np.argmin(np.abs(grid - soc_start * probe.window)))])

    def provider(lap: int, fuel_mass: float, overtake: bool):
        nearest = min(tables, key=lambda f: abs(f - fuel_mass))
        return tables[nearest]

    result = StintProblem(laps, provider, start, end_energy=start if sustain else None,
                          fuel_mass=fuel0, fuel_per_lap=burn).solve()
    return result, table_time
