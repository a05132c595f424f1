"""Baseline energy strategies for the hybrid eras, each a real plan driven by the lap kernel.

These are the rules of thumb that drivers and the earlier tools use, to set beside the
optimum (issue 13, item 4). Each is a per-segment signed power request and, for one of
them, lift-and-coast flags (:func:`hybridlap.kers.plan.power_plan`), so that
``hybridlap lap --plan FILE`` replays it (:func:`hybridlap.kers.plan.write_plan_csv`).
Braking regenerates as much as allowed in every strategy (the kernel always does).

The strategies (:data:`STRATEGIES`), on the merged lap without deployment:

``FCFB``
    TUM's first come first boost (Heilmeier et al., laptime-simulation): deploy at the
    most allowed power from the line on, in lap order, until the strategy's energy is
    spent; harvest only under braking.
``LS``
    TUM's lowest speed: deploy on the traction segments of lowest speed first.
``LBP``
    TUM's longest to braking point: deploy where the time left to the next braking
    point is longest first.
``corner-exit``
    Deploy from the start of every traction zone (:func:`hybridlap.solver.lap.planning_zones`,
    numbered as everywhere, :mod:`hybridlap.zone_numbering`) for the same distance in
    each; harvest only under braking.
``lift-coast``
    A fixed lift-and-coast rule: before every braking point from above
    ``from_kmh`` (the long straights), lift ``lift_m`` metres before the point
    where the car, coasting and harvesting, meets its braking envelope (the lift's
    start is moved until the coasting distance the kernel drives is the one asked for,
    to a segment); deployment at corner exits as ``corner-exit``.
``superclip``
    A fixed super-clipping rule: from ``superclip_m`` metres before the same braking
    points (those of the merged lap) until the car brakes, harvest as much as allowed
    at full throttle (a cut of the drive); deployment at corner exits as ``corner-exit``.

Each strategy has one scalar, what its deployment covers: the length of the ordered
list of segments it deploys on (FCFB, LS, LBP; the last one at a fraction of the power
so that the scalar is continuous) or the distance from each zone's start (corner-exit,
lift-coast, superclip), in metres. The **mode** fixes it:

``qualifying``
    The lap starts at ``soc_start`` and may end anywhere in the window: the scalar is
    the smallest with which the lap spends everything it can (the store ends within
    ``tolerance`` of its bottom, or the per-lap release limit is reached), so that the
    strategy's ranking, not the lap order, decides where the energy goes.
``sustaining``
    The lap ends with the store where it started: the scalar is solved (false position
    with the Illinois step, on full laps) until the end differs from the start by at
    most ``tolerance`` (1 kJ).

:func:`hybrid_baselines` returns the table, one row per strategy, with each plan.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import pandas as pd

from ..exceptions import ConfigError, InfeasibleError, input_error
from ..kers.plan import DeploymentPlan, power_plan
from ..solver.lap import LapResult, lap_zones, planning_zones, simulate_lap
from ..solver.records import KMODE_DRIVE_HARVEST, MODE_COAST, MODE_TRACTION
from ..track import Track
from ..vehicle import Car, load_car
from ..zone_numbering import zone_segments
from .heuristics import time_to_braking

MODES = ("qualifying", "sustaining")
"""The lap's energy condition (see the module)."""
STRATEGIES = ("FCFB", "LS", "LBP", "corner-exit", "lift-coast", "superclip")
"""The baselines, in the table's order."""
SOC_START = {"qualifying": 1.0, "sustaining": 0.5}
"""The state of charge [0-1] a lap starts at unless told: a qualifying lap with the store
full, a sustaining lap in the middle of the window."""
TOLERANCE = 1e3
"""How close the lap's end must come to its target [J]: the start's energy (sustaining),
the window's bottom or the release limit (qualifying)."""
LIFT_M = 100.0
"""The lift-and-coast rule's lift before each braking point [m]."""
SUPERCLIP_M = 100.0
"""The super-clipping rule's distance before each braking point [m]."""
FROM_KMH = 250.0
"""The lift-and-coast and super-clipping rules harvest before the braking points from
above this speed [km/h] (those at the end of the long straights)."""
MAX_EVALUATIONS = 60
"""Most steps of the search for one strategy's scalar (each a full lap, or a few for
the lift-and-coast rule)."""
LIFT_ROUNDS = 8
"""Most laps the lift-and-coast rule takes to place its lifts for one scalar."""


@dataclass
class Setting:
    """What every strategy of one call shares: the car, the rules and the merged lap."""

    car: Car
    track: Track
    kers: object
    rules: object
    soc_start: float
    none: LapResult = field(init=False)      # the lap without deployment (braking harvest)
    laps: int = field(init=False, default=0)  # full laps driven

    def __post_init__(self) -> None:
        self.none = self.lap(power_plan(np.zeros(self.track.n_segments), "no deployment"))
        self.base = self.none.setup.base
        self.zones = planning_zones(self.base, self.track)
        self.power_hi = float(self.none.setup.arrays.record.rules.power_limit)

    def lap(self, plan: DeploymentPlan) -> LapResult:
        """``plan`` driven by :func:`hybridlap.simulate_lap` from the start's state."""
        self.laps += 1
        return simulate_lap(self.car, self.track, kers=self.kers, rules=self.rules, plan=plan,
                            initial_soc=self.soc_start)


def ordered_request(order: np.ndarray, x: float, n: int, power: float) -> np.ndarray:
    """Per segment the power request [W]: ``inf`` on the first ``floor(x)`` segments of
    ``order``, ``power`` [W] times the fraction of ``x`` on the next, 0 elsewhere."""
    request = np.zeros(n)
    k = int(np.floor(x))
    request[order[:k]] = np.inf
    if k < order.size and x > k:
        request[order[k]] = (x - k) * power
    return request


def zone_request(zones: pd.DataFrame, x: float, n: int, power: float,
                 skip: np.ndarray | None = None) -> np.ndarray:
    """Per segment the power request [W]: :func:`ordered_request` of ``x`` segments from
    the start of every traction zone of ``zones``; none where ``skip`` (N, bool) is set."""
    request = np.zeros(n)
    for s, e in zip(zones["start_index"], zones["end_index"]):
        seg = zone_segments(int(s), int(e), n)
        if skip is not None:
            seg = seg[~skip[seg]]
        request = np.maximum(request, ordered_request(seg, x, n, power))
    return request


def traction_segments(base) -> np.ndarray:
    """The segments where the merged lap drives (traction with a positive tyre force)."""
    return np.flatnonzero((base.mode == MODE_TRACTION) & (base.force > 0.0))


@dataclass
class LiftZones:
    """The lift-and-coast rule's braking points and where each lift starts.

    ``braking`` (K,) the first segment of each braking zone lifted for, ``end`` (K,) its
    end (exclusive), ``earliest`` (K,) the first segment of the traction zone before it,
    ``start`` (K,) the lift's first segment (all lap indices), ``target`` the lift's
    length in segments."""

    braking: np.ndarray
    end: np.ndarray
    earliest: np.ndarray
    start: np.ndarray
    target: int
    bracket: list = field(default_factory=list)   # per lift [(lead, coasted) short, long]

    def flags(self, n: int) -> np.ndarray:
        """Per segment 1 from each lift's start to the end of its braking zone."""
        lift = np.zeros(n, dtype=np.int8)
        for s, e in zip(self.start, self.end):
            lift[zone_segments(int(s), int(e), n)] = 1
        return lift

    def coasted(self, mode: np.ndarray) -> np.ndarray:
        """Per lift the segments coasted from its start until the car brakes [-]."""
        n = mode.shape[0]
        out = np.zeros(self.start.size, dtype=np.int64)
        for k, (s, e) in enumerate(zip(self.start, self.end)):
            seg = zone_segments(int(s), int(e), n)
            brake = np.flatnonzero(mode[seg] != MODE_COAST)
            out[k] = seg.size if brake.size == 0 else brake[0]
        return out

    def lead(self, n: int) -> np.ndarray:
        """Per lift the segments from its start to its braking point of the merged lap."""
        return (self.braking - self.start) % n

    def search(self, mode: np.ndarray) -> bool:
        """Place the lifts again after a lap of lap modes ``mode``: per lift, the segments
        it coasted against its lead (from its start to the merged lap's braking point) are
        kept as a bracket of the lead that coasts ``target`` segments (coasting is longer
        the longer the lead), and the next lead is a step towards the target or the
        bracket's middle.
        Returns whether another lap is needed (some lift neither on target nor settled
        between two neighbouring leads)."""
        n = mode.shape[0]
        coasted, lead = self.coasted(mode), self.lead(n)
        again = False
        for k in range(self.start.size):
            c, d = int(coasted[k]), int(lead[k])
            lo, hi = self.bracket[k]
            if c < self.target:
                lo = (d, c) if lo is None or d > lo[0] else lo
            elif c > self.target:
                hi = (d, c) if hi is None or d < hi[0] else hi
            self.bracket[k] = [lo, hi]
            room = (int(self.braking[k]) - int(self.earliest[k])) % n
            if c == self.target or (lo is not None and hi is not None and hi[0] - lo[0] <= 1):
                best = min((p for p in (lo, hi, (d, c)) if p is not None),
                           key=lambda p: (abs(p[1] - self.target), -p[0]))
                self.start[k] = (int(self.braking[k]) - best[0]) % n
                again = again or best[0] != d
                continue
            if lo is not None and hi is not None:
                nxt = (lo[0] + hi[0]) // 2
            else:
                over = c - self.target          # (coasting grows by 1-3 segments a segment)
                nxt = d - max(over // 2, 1) if over > 0 else d - over
            nxt = min(max(nxt, 0), room)
            if nxt == d:
                continue
            self.start[k] = (int(self.braking[k]) - nxt) % n
            again = True
        return again

    def reset(self) -> None:
        """Forget the brackets (a new deployment: the coasting changes)."""
        self.bracket = [[None, None] for _ in range(self.start.size)]


def lift_zones(base, track: Track, lift_m: float, from_kmh: float) -> LiftZones:
    """The braking zones of the merged lap ``base`` entered from above ``from_kmh`` [km/h]
    after a traction zone, with lifts of ``lift_m`` [m] placed before them (at most the
    traction zone's length less a segment)."""
    table = lap_zones(base, track, periodic=True)
    n = track.n_segments
    target = int(round(lift_m / track.step))
    rows = []
    for j in range(len(table)):
        z, before = table.iloc[j], table.iloc[j - 1]
        if z["kind"] != "braking" or before["kind"] != "traction" or len(table) < 2:
            continue
        if z["entry_speed"] * 3.6 <= from_kmh:
            continue
        b, earliest = int(z["start_index"]), int(before["start_index"]) + 1
        room = (b - earliest) % n
        rows.append((b, int(z["end_index"]), earliest, (b - min(target, room)) % n))
    arr = np.array(rows, dtype=np.int64).reshape(-1, 4)
    zones = LiftZones(arr[:, 0], arr[:, 1], arr[:, 2], arr[:, 3].copy(), target)
    zones.reset()
    return zones


@dataclass
class Strategy:
    """A baseline: its name, what it does, and its plan for a value of its scalar.

    ``drive(x)`` returns the plan for scalar ``x`` (from 0 to ``x_max``) and its lap;
    ``scalar`` names the scalar and its unit; ``braking_only`` whether it harvests under
    braking only."""

    name: str
    description: str
    scalar: str
    x_max: float
    drive: Callable[[float], tuple[DeploymentPlan, LapResult]]
    braking_only: bool = True
    step: float = 1.0                         # metres per unit of x, for the table


def _ordered(setting: Setting, name: str, text: str, order: np.ndarray) -> Strategy:
    n = setting.track.n_segments

    def drive(x: float):
        plan = power_plan(ordered_request(order, x, n, setting.power_hi), f"{name}: {text}")
        return plan, setting.lap(plan)

    return Strategy(name, text, "deploy_m (the ranked segments' length)", float(order.size),
                    drive, step=setting.track.step)


def fcfb(setting: Setting) -> Strategy:
    """First come first boost: every segment in lap order from the line."""
    return _ordered(setting, "FCFB", "first come first boost, in lap order from the line",
                    np.arange(setting.track.n_segments))


def lowest_speed(setting: Setting) -> Strategy:
    """The traction segments of the merged lap, slowest first."""
    base = setting.base
    idx = traction_segments(base)
    order = idx[np.argsort(base.speed[idx], kind="stable")]
    return _ordered(setting, "LS", "lowest speed first", order)


def longest_to_braking(setting: Setting) -> Strategy:
    """The traction segments of the merged lap, the longest time to braking first."""
    base = setting.base
    idx = traction_segments(base)
    order = idx[np.argsort(-time_to_braking(base)[idx], kind="stable")]
    return _ordered(setting, "LBP", "longest time to the braking point first", order)


def _zone_span(setting: Setting) -> float:
    n = setting.track.n_segments
    return float(max(zone_segments(int(s), int(e), n).size
                     for s, e in zip(setting.zones["start_index"], setting.zones["end_index"])))


def corner_exit(setting: Setting) -> Strategy:
    """The same distance from the start of every traction zone."""
    n = setting.track.n_segments
    text = "deploy from every corner exit, the same distance in each"

    def drive(x: float):
        plan = power_plan(zone_request(setting.zones, x, n, setting.power_hi),
                          f"corner-exit: {text} ({x * setting.track.step:.1f} m)")
        return plan, setting.lap(plan)

    return Strategy("corner-exit", text, "deploy_m (from each zone start)", _zone_span(setting),
                    drive, step=setting.track.step)


def lift_coast(setting: Setting, lift_m: float = LIFT_M,
               from_kmh: float = FROM_KMH) -> Strategy:
    """Lift ``lift_m`` [m] before each braking point from above ``from_kmh`` [km/h], as the
    kernel drives it, and deploy from every corner exit."""
    n = setting.track.n_segments
    lifts = lift_zones(setting.base, setting.track, lift_m, from_kmh)
    text = (f"lift {lift_m:g} m before each braking point from above {from_kmh:g} km/h, "
            "deploy from every corner exit")

    def drive(x: float):
        lifts.reset()
        for _ in range(LIFT_ROUNDS):
            lift = lifts.flags(n)
            request = zone_request(setting.zones, x, n, setting.power_hi, skip=lift == 1)
            plan = power_plan(request, f"lift-coast: {text} ({x * setting.track.step:.1f} m)",
                              lift)
            lap = setting.lap(plan)
            if not lifts.search(lap.arrays.mode):
                break
        return plan, lap

    return Strategy("lift-coast", text, "deploy_m (from each zone start)", _zone_span(setting),
                    drive, braking_only=False, step=setting.track.step)


def superclip(setting: Setting, clip_m: float = SUPERCLIP_M,
              from_kmh: float = FROM_KMH) -> Strategy:
    """Super-clip (harvest as much as allowed at full throttle, a cut of the drive) from
    ``clip_m`` [m] before each braking point from above ``from_kmh`` [km/h] of the merged
    lap until the car brakes, and deploy from every corner exit."""
    n = setting.track.n_segments
    clip = lift_zones(setting.base, setting.track, clip_m, from_kmh).flags(n) == 1
    text = (f"super-clip from {clip_m:g} m before each braking point from above "
            f"{from_kmh:g} km/h, deploy from every corner exit")

    def drive(x: float):
        request = zone_request(setting.zones, x, n, setting.power_hi, skip=clip)
        request[clip] = -np.inf
        plan = power_plan(request, f"superclip: {text} ({x * setting.track.step:.1f} m)")
        return plan, setting.lap(plan)

    return Strategy("superclip", text, "deploy_m (from each zone start)", _zone_span(setting),
                    drive, braking_only=False, step=setting.track.step)


BUILDERS = {"FCFB": fcfb, "LS": lowest_speed, "LBP": longest_to_braking,
            "corner-exit": corner_exit, "lift-coast": lift_coast, "superclip": superclip}


def _lap_energy(lap: LapResult) -> tuple[float, float, float]:
    """Usable energy at the lap's start and end [J] and what its release limit leaves [J]."""
    ka, arrays = lap.kers, lap.setup.arrays
    start = float(arrays.usable(ka.store_energy[0]))
    end = float(arrays.usable(ka.store_energy[-1]))
    room = float(arrays.record.rules.release_limit) - float(ka.released)
    return start, end, room


def miss(lap: LapResult, mode: str) -> float:
    """How far the lap is from its mode's target [J], decreasing as it deploys more:
    sustaining, the end's usable energy less the start's; qualifying, what it could
    still spend (the end's usable energy or the release limit's room, the smaller)."""
    start, end, room = _lap_energy(lap)
    return end - start if mode == "sustaining" else min(end, room)


NUDGES = (1e-3, -1e-3, 1e-2, -1e-2, 0.1, -0.1, 0.5, -0.5)
"""Changes of a scalar [-, in its segments] tried when the kernel cannot close the
flying lap of a plan (:func:`drive_near`)."""


def drive_near(strategy: Strategy, x: float):
    """``(x, *strategy.drive(x))``; where the kernel's flying lap does not close (seen
    with a qualifying lap whose store runs empty just where a change of the lap's start
    speed moves it: the passes then alternate), the plan of a scalar :data:`NUDGES`
    away (within 0 and ``x_max``) with that scalar: another real plan, whose lap is
    reported as it is."""
    error = None
    for dx in (0.0,) + NUDGES:
        y = min(max(x + dx, 0.0), strategy.x_max)
        try:
            return (y, *strategy.drive(y))
        except InfeasibleError as exc:
            error = exc
    raise error


def solve(strategy: Strategy, mode: str, tolerance: float):
    """The strategy's scalar for ``mode`` (see the module), bracketed by 0 and ``x_max``.

    Sustaining: false position with the Illinois step on :func:`miss` until the end is
    within ``tolerance`` of the start. Qualifying: bisection until what is left to
    spend is at most ``tolerance`` and above a thousandth of it (an empty store's is 0
    to rounding, 1e-11 J): just before the point from which asking
    for more changes the plan (more segments asked for, in lap order) but no longer the
    energy spent. Returns ``(x, plan, lap)`` of the lap that met the target or, where
    the target lies outside the bracket, of the end that comes nearest; ``x`` is the
    scalar the lap was driven with (:func:`drive_near`)."""

    def g(x):
        y, plan, lap = drive_near(strategy, x)
        return miss(lap, mode), (y, plan, lap)

    lo, hi = 0.0, strategy.x_max
    glo, at_lo = g(lo)
    if glo <= (0.0 if mode == "sustaining" else tolerance):
        return at_lo
    ghi, at_hi = g(hi)
    if ghi >= 0.0 if mode == "sustaining" else ghi > tolerance:
        return at_hi
    if mode == "sustaining":
        return _illinois(g, (lo, glo), (hi, ghi, at_hi), tolerance, strategy.x_max)
    for _ in range(MAX_EVALUATIONS):
        if hi - lo <= 1e-6:
            break
        x = 0.5 * (lo + hi)
        gx, at_x = g(x)
        if 1e-3 * tolerance < gx <= tolerance:
            return at_x
        if gx > tolerance:
            lo = x
        else:
            hi, at_hi = x, at_x
    return at_hi


def _illinois(g, low, high, tolerance: float, span: float):
    """False position with the Illinois step on ``g`` (decreasing; returns the value and
    what to report) from ``low`` = (x, g) with g > 0 and ``high`` = (x, g, report) with
    g < 0 until |g| ≤ ``tolerance``; the report of the smallest |g| driven."""
    (lo, glo), (hi, ghi, at_hi) = low, high
    best, best_g = at_hi, ghi
    side = 0
    for _ in range(MAX_EVALUATIONS):
        if hi - lo <= 1e-9 * max(span, 1.0):
            break
        x = hi - ghi * (hi - lo) / (ghi - glo)
        if not lo < x < hi:
            x = 0.5 * (lo + hi)
        gx, at_x = g(x)
        if abs(gx) < abs(best_g):
            best, best_g = at_x, gx
        if abs(gx) <= tolerance:
            break
        if gx > 0.0:
            lo, glo = x, gx
            ghi = ghi * 0.5 if side == 1 else ghi
            side = 1
        else:
            hi, ghi = x, gx
            glo = glo * 0.5 if side == -1 else glo
            side = -1
    return best


def lifted_segments(lift: np.ndarray, mode: np.ndarray) -> np.ndarray:
    """Per lift-and-coast zone of the flags ``lift`` (N, 0/1; empty for none), the segments
    the lap (its modes ``mode``, N) coasted from the zone's start until it braked."""
    n = mode.shape[0]
    if lift.shape[0] != n or not lift.any():
        return np.zeros(0, dtype=np.int64)
    flag = lift.astype(bool)
    starts = np.flatnonzero(flag & ~np.roll(flag, 1))
    out = np.zeros(starts.size, dtype=np.int64)
    for k, s in enumerate(starts):
        j = s
        while flag[j % n] and mode[j % n] == MODE_COAST and out[k] < n:
            out[k] += 1
            j += 1
    return out


def lap_row(lap: LapResult) -> dict:
    """The table's energy and distance columns of a KERS lap (energies [MJ] at the wheels
    from :meth:`~hybridlap.solver.lap.LapResult.energy_by_mode`, released and recovered
    at the rules' points, the store's usable energy, distances [m])."""
    e = lap.energy_by_mode()
    ka = lap.kers
    ds = lap.track.step
    start, end, _ = _lap_energy(lap)
    part = ka.part_throttle_force if ka.part_throttle_force is not None else 0.0
    clip = (ka.kers_mode == KMODE_DRIVE_HARVEST) & (-ka.kers_force - part > 0.0)
    plan = lap.setup.plan
    row = {"lap_time_s": lap.lap_time, "deployed_mj": e["deployed"] / 1e6,
           "harvested_mj": e["harvested"] / 1e6}
    for m in ("braking", "superclip", "lift_coast", "part_throttle", "mguh"):
        row[f"harvested_{m}_mj"] = e[m] / 1e6
    row.update({"released_mj": ka.released / 1e6, "recovered_mj": ka.recovered / 1e6,
                "soc_start_mj": start / 1e6, "soc_end_mj": end / 1e6,
                "superclip_m": float(np.count_nonzero(clip)) * ds,
                "lift_coast_m": float(lifted_segments(plan.lift_coast, lap.arrays.mode).sum())
                * ds})
    return row


def check_arguments(mode: str, soc_start, tolerance: float, strategies) -> float:
    """The start's state of charge [0-1] (the mode's default for None); a one-line
    :class:`~hybridlap.exceptions.ConfigError` for a bad argument."""
    where = "hybrid_baselines"
    if mode not in MODES:
        raise input_error(ConfigError, where, "mode", mode, "must be qualifying or sustaining")
    soc = SOC_START[mode] if soc_start is None else soc_start
    if not (isinstance(soc, (int, float)) and 0.0 <= soc <= 1.0):
        raise input_error(ConfigError, where, "soc_start", soc_start, "must be from 0 to 1")
    if not (isinstance(tolerance, (int, float)) and 0.0 < tolerance < np.inf):
        raise input_error(ConfigError, where, "tolerance", tolerance, "must be > 0 [J]")
    for name in strategies:
        if name not in BUILDERS:
            raise input_error(ConfigError, where, "strategies", name,
                              f"no such strategy ({', '.join(STRATEGIES)})")
    return float(soc)


def hybrid_baselines(car, track: Track, kers=None, rules=None, mode: str = "qualifying",
                     soc_start: float | None = None, *, tolerance: float = TOLERANCE,
                     lift_m: float = LIFT_M, superclip_m: float = SUPERCLIP_M,
                     from_kmh: float = FROM_KMH,
                     strategies=STRATEGIES) -> pd.DataFrame:
    """The baselines (:data:`STRATEGIES`) of ``car`` on ``track`` in ``mode``.

    Parameters
    ----------
    car : Car or str
        The car or its name (``"f1-2026"``, ``"f1-2019"``).
    track : Track
    kers, rules : str or loaded objects, optional
        As :func:`hybridlap.simulate_lap` (default the car's own: ``mguk-2026`` and
        ``fia-2026`` for f1-2026, ``mguk-2019`` and ``fia-2014`` for f1-2019).
    mode : str
        ``"qualifying"`` or ``"sustaining"`` (see the module).
    soc_start : float, optional
        State of charge at the start [0-1 of the window]; default :data:`SOC_START`.
    tolerance : float
        How close the end must come to the mode's target [J].
    lift_m, superclip_m, from_kmh : float
        The lift-and-coast rule's lift [m], the super-clipping rule's distance [m], and
        the speed [km/h] from which a braking point gets them.
    strategies : sequence of str
        Which baselines, by name.

    Returns
    -------
    DataFrame
        One row per strategy: ``name``, ``description``, ``mode``, ``lap_time_s``,
        ``deployed_mj`` and ``harvested_mj`` (at the wheels), ``harvested_<mode>_mj`` for
        braking, superclip, lift_coast, part_throttle and mguh, ``released_mj`` and
        ``recovered_mj`` (at the rules' points), ``soc_start_mj`` and ``soc_end_mj``
        (usable energy in the store), ``superclip_m`` and ``lift_coast_m`` (where the
        kernel super-clipped, lifted and coasted), ``scalar`` (its value),
        ``scalar_max`` (its largest: deployment on every segment the strategy may use),
        ``scalar_name``, ``on_target`` (whether the end met the mode's target; where
        not, even ``scalar_max`` could not spend the store: a lift-and-coast rule
        harvesting more than its corner exits can deploy from a full store),
        ``laps`` (full laps driven to find it), ``plan`` (the
        :class:`~hybridlap.kers.plan.DeploymentPlan`, for ``simulate_lap(...,
        plan=row.plan, initial_soc=soc_start)`` or :func:`~hybridlap.kers.plan.write_plan_csv`).
        ``attrs`` holds ``soc_start`` [0-1], ``mode`` and ``no_deployment_lap_s``.
    """
    soc = check_arguments(mode, soc_start, tolerance, strategies)
    car = load_car(car) if isinstance(car, str) else car
    setting = Setting(car, track, kers, rules, soc)
    rows = []
    for name in strategies:
        build = BUILDERS[name]
        extra = {"lift-coast": (lift_m, from_kmh), "superclip": (superclip_m, from_kmh)}
        strategy = build(setting, *extra.get(name, ()))
        before = setting.laps
        x, plan, lap = solve(strategy, mode, tolerance)
        laps = setting.laps - before
        left = miss(lap, mode)
        hit = abs(left) <= tolerance if mode == "sustaining" else left <= tolerance
        rows.append({"name": name, "description": strategy.description, "mode": mode,
                     **lap_row(lap), "scalar": x * strategy.step,
                     "scalar_max": strategy.x_max * strategy.step,
                     "scalar_name": strategy.scalar, "on_target": bool(hit),
                     "braking_only": strategy.braking_only, "laps": laps, "plan": plan})
    table = pd.DataFrame(rows)
    table.attrs.update({"soc_start": soc, "mode": mode,
                        "no_deployment_lap_s": setting.none.lap_time})
    return table
