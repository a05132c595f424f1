"""Public lap simulation: checks its inputs, runs the kernel, wraps the result."""

from __future__ import annotations

import logging
from pathlib import Path
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
import pandas as pd

from ..compilation import compile_seconds, run_clock, run_time
from ..exceptions import ConfigError, InfeasibleError, input_error
from ..kers.pack import KersArrays
from ..kers.model import DEFAULT_RULES
from ..kers.plan import DEFAULT_PLAN, DeploymentPlan, parse_plan, traction_zones
from ..track import Track
from ..units import MS_TO_KMH
from ..vehicle import Car, pack_car
from ..vehicle.pack import with_mass
from ..zone_numbering import number_zones
from .channels import braking_channels, lap_channels, stuck_segment
from .passes import MAX_FLYING_PASSES, MAX_KERS_PASSES, kers_pass, merged_lap, resume_nodes
from .records import (NO_STRAIGHT, KMODE_BRAKING, KMODE_DEPLOY, KMODE_DRIVE_HARVEST, KMODE_LIFT_COAST,
                      MODE_TRACTION, MODE_BRAKING, MODE_COAST, NO_LIFT, STATUS_CANNOT_HOLD, STATUS_NOT_CONVERGED,
                      CarRecord, LapBuffers, PassStart, PlanRecord,
                      Reference,
                      channel_buffers, envelope_buffers, kers_buffers, lap_buffers)

log = logging.getLogger("hybridlap")


@dataclass
class LapArrays:
    """Raw kernel output of one lap, SI units. Nodes have N+1 entries, segments N."""

    speed: np.ndarray          # node speed [m/s]
    gear: np.ndarray           # segment gear index (0 = first)
    force: np.ndarray          # segment tyre longitudinal force [N], < 0 braking
    engine_force_available: np.ndarray  # [N]
    resistance: np.ndarray     # drag + rolling + gradient [N]
    mode: np.ndarray           # MODE_BRAKING / MODE_COAST / MODE_TRACTION
    cornering_limit: np.ndarray  # segment cornering speed limit [m/s]
    braking_envelope: np.ndarray  # node braking envelope [m/s]
    braking_eval_speed: np.ndarray  # segment speed at which the braking lap evaluated forces [m/s]
    eval_speed: np.ndarray     # segment speed at which the lap evaluated its forces [m/s]
    dt: np.ndarray             # segment time [s]
    longitudinal_acceleration: np.ndarray  # [m/s²]
    lateral_acceleration: np.ndarray       # [m/s²]
    engine_speed: np.ndarray   # [rad/s]
    engine_torque: np.ndarray  # [N·m]
    throttle: np.ndarray       # [-]
    fuel_mass_flow: np.ndarray  # [kg/s]
    passes: int
    lap_time: float            # [s]
    fuel_used: float           # [kg]
    envelope: object = field(default=None, repr=False)  # the Envelope record the lap rode
    car: object = field(default=None, repr=False)       # the CarRecord the lap was run with
    aero_mode: np.ndarray | None = None  # int8 per segment: 1 in Straight Mode


PACK_CACHE_LIMIT = 512
"""Records kept per car (one per mass asked for, and the car with each KERS fitted)."""


def _cached(car: Car, key: tuple, compute):
    """``compute()`` once per ``car`` and ``key``, kept on the car itself."""
    cache = car.kernel_records
    hit = cache.get(key)
    if hit is None:
        if len(cache) >= PACK_CACHE_LIMIT:
            cache.clear()
        hit = cache[key] = compute()
    return hit


def packed(car: Car, mass: float | None = None) -> CarRecord:
    """The kernels' record of ``car`` at ``mass`` [kg] (default its own), packed once."""
    base = _cached(car, ("pack", None), lambda: pack_car(car))
    if mass is None:
        return base
    return _cached(car, ("pack", float(mass)), lambda: with_mass(base, car, float(mass)))


def kers_car(car: Car, layout) -> Car:
    """``car`` with ``layout`` fitted (:func:`hybridlap.kers.car_with_kers`), once per pair."""
    from ..kers import car_with_kers

    return _cached(car, ("kers", layout.model_dump_json()), lambda: car_with_kers(car, layout))


def plan_record(track: Track, plan: DeploymentPlan | None = None,
                extra_force: np.ndarray | None = None,
                straight: np.ndarray | None = None) -> PlanRecord:
    """The kernels' plan: a KERS deployment plan, an extra traction force per segment and
    the Straight Mode zones (``straight``, (N,) 0/1, :func:`straight_zones`)."""
    n = track.n_segments
    extra = np.zeros(n) if extra_force is None else extra_force
    zone = NO_STRAIGHT if straight is None else np.ascontiguousarray(straight, dtype=np.int8)
    if plan is None:
        return PlanRecord(extra, np.zeros(0), np.zeros(0, dtype=np.int64), np.zeros(0), NO_LIFT,
                          zone)
    lift = plan.lift_coast if plan.lift_coast.shape[0] == n else NO_LIFT
    return PlanRecord(extra, plan.request, plan.budget_zone, plan.budget,
                      np.ascontiguousarray(lift, dtype=np.int8), zone)


def straight_zones(car: Car, rules, track: Track) -> np.ndarray | None:
    """The Straight Mode zone flags of ``track`` (N, int8) for ``car`` under ``rules``
    (a Rules): None unless the car has Straight Mode aero and the rules allow it in the
    circuit's zones (``[straight_mode]``, :func:`hybridlap.track.straight_mode_zones`)."""
    from ..track import zone_mask

    if car.aero.straight_mode is None or rules is None:
        return None
    rule = getattr(rules, "straight_mode", None)
    if rule is None or not rule.allowed:
        return None
    mask = zone_mask(track, rule.zones(track))
    return mask.astype(np.int8) if mask.any() else None


def _place(track: Track, i: int) -> str:
    """Where segment ``i`` is, for an error message."""
    i = int(min(max(i, 0), track.n_segments - 1))
    return (f"at {track.distance[i]:.1f} m (segment {i}; curvature {track.curvature[i]:.4g} 1/m, "
            f"bank {np.degrees(track.bank[i]):.1f} deg, gradient "
            f"{100.0 * np.tan(track.gradient[i]):.1f} %)")


def check_lap(track: Track, env, speed: np.ndarray, passes: int, lap_time: float, fuel: float,
              first: int = 0, what: str = "lap", lift: np.ndarray = NO_LIFT) -> None:
    """Raise :class:`~hybridlap.exceptions.InfeasibleError` when a lap could not be
    driven or one of the kernel's iterations did not end: a segment the car cannot
    hold even at rest, a car that does not move, an iteration that did not converge,
    a flying lap that did not close. One line, naming the cause and the place."""
    code, seg = int(env.status[0]), int(env.status[1])
    source = track.source or track.name
    if code == STATUS_CANNOT_HOLD:
        raise InfeasibleError(f"{source}: {what}: {_place(track, seg)}: the car cannot hold "
                              "the road there even at rest (its grip is less than the slope "
                              "or bank asks); no lap time")
    stuck = stuck_segment(speed, int(first))
    if stuck >= 0 and lift.shape[0] == track.n_segments and lift[max(stuck - 1, 0)] == 1:
        raise InfeasibleError(f"{source}: {what}: {_place(track, stuck)}: the plan's "
                              "lift-and-coast brings the car to rest there (engine braking and "
                              "the harvest with the throttle closed); shorten or move the zone")
    if stuck >= 0:
        raise InfeasibleError(f"{source}: {what}: {_place(track, stuck)}: the car cannot move "
                              "there (its engine and tyres give no net force at rest against "
                              "the gradient and resistances); no lap time")
    if code == STATUS_NOT_CONVERGED:
        raise InfeasibleError(f"{source}: {what}: {_place(track, seg)}: the braking limit's "
                              "iteration did not converge; no lap time")
    if passes < 0:
        limit = MAX_KERS_PASSES if what == "KERS lap" else MAX_FLYING_PASSES
        raise InfeasibleError(f"{source}: {what}: the flying lap did not close in {limit} "
                              "passes (it does not end at the speed it started with); no lap "
                              "time")
    if not (np.isfinite(lap_time) and np.isfinite(fuel)):
        raise InfeasibleError(f"{source}: {what}: an iteration of the kernel did not converge "
                              f"(lap time {lap_time}, fuel {fuel}); no lap time")


def _lap_arrays(car: CarRecord, track: Track, extra_force: np.ndarray, out, env,
                passes: int, first: int = 0, what: str = "lap",
                lift: np.ndarray = NO_LIFT) -> LapArrays:
    ch = channel_buffers(track.n_segments)
    lap_time, fuel = lap_channels(track.kernel_record, car, extra_force, out, ch)
    check_lap(track, env, out.speed, passes, lap_time, fuel, first, what, lift)
    return LapArrays(out.speed, out.gear, out.force, out.engine_force_available, out.resistance,
                     out.mode, env.segment_limit, env.speed, env.eval_speed, out.eval_speed,
                     ch.dt, ch.longitudinal_acceleration, ch.lateral_acceleration,
                     ch.engine_speed, ch.engine_torque, ch.throttle, ch.fuel_mass_flow,
                     int(passes), float(lap_time), float(fuel), env, car, out.aero_mode)


def run_kernel(car: CarRecord, track: Track, standing_start: bool = False,
               extra_force: np.ndarray | None = None, start_speed: float | None = None,
               start_node: int = 0, node_cap: np.ndarray | None = None,
               straight: np.ndarray | None = None) -> LapArrays:
    """Run the four passes of a lap without KERS on a packed car; no validation (fast path).

    ``start_speed`` [m/s] at ``start_node`` runs one pass from there instead of
    the flying lap (``standing_start`` is 0 at node 0); the nodes before it
    hold the start speed and no force. ``node_cap`` (N+1) adds node speed caps
    [m/s], for example a pit lane's limit. ``straight`` (N, 0/1): the Straight Mode
    zones (:func:`straight_zones`).
    """
    n = track.n_segments
    plan = plan_record(track, None, extra_force, straight)
    if standing_start:
        start_speed, start_node = 0.0, 0
    speed = -1.0 if start_speed is None else float(start_speed)
    caps = np.empty(0) if node_cap is None else np.asarray(node_cap, dtype=float)
    out = lap_buffers(n)
    if start_node > 0:
        out.speed[:start_node + 1] = speed
        for a in (out.gear, out.force, out.engine_force_available, out.resistance,
                  out.eval_speed):
            a[:start_node] = 0
        out.mode[:start_node] = MODE_COAST
    env = envelope_buffers(n)
    flags = np.empty((2, n + 1), dtype=np.int8)
    start = PassStart(int(start_node), speed, -1, flags[0, :0])
    passes = merged_lap(track.kernel_record, car, plan, start, caps, env, out, flags)
    return _lap_arrays(car, track, plan.extra_force, out, env, passes, start_node)


@dataclass
class KersLapArrays:
    """KERS channels of a lap (SI units); nodes N+1, segments N."""

    kers_force: np.ndarray       # at the wheels [N]: > 0 deploying, < 0 harvesting
    store_energy: np.ndarray     # absolute stored energy at the nodes [J]
    engine_brake_force: np.ndarray  # [N]
    friction_front: np.ndarray   # front friction brake force [N]
    friction_rear: np.ndarray    # rear friction brake force [N]
    front_capacity: np.ndarray   # front axle braking grip in braking segments [N]
    rear_capacity: np.ndarray    # rear axle braking grip in braking segments [N]
    released: float              # released this lap, at the rule's point [J]
    recovered: float             # recovered this lap, at the rule's point [J]
    passes: int
    kers_mode: np.ndarray | None = None       # KMODE_* per segment
    part_throttle_force: np.ndarray | None = None  # part-throttle share of a driving harvest [N]
    clipped: np.ndarray | None = None         # int8: 1 where the plan's request was clipped
    mguh_energy: np.ndarray | None = None     # electrical energy the MGU-H gave per segment [J]
    zone_spent: np.ndarray | None = None      # energy released under each plan budget [J]


def run_kers_kernel(car: CarRecord, track: Track, base: LapArrays, kers: KersArrays,
                    plan: DeploymentPlan, initial_energy: float,
                    extra_force: np.ndarray | None = None, periodic: bool = True,
                    start_node: int = 0, straight: np.ndarray | None = None
                    ) -> tuple[LapArrays, KersLapArrays]:
    """The fifth pass (KERS) on a merged lap ``base`` of the same car; no validation.

    The pass starts at ``start_node`` at the merged lap's speed there (the
    nodes before it keep the merged lap's values and no KERS force)."""
    n = track.n_segments
    if plan.line_split:
        return split_at_line(car, track, base, kers, plan, initial_energy, extra_force,
                             periodic, start_node, straight)[1:]
    record = plan_record(track, plan, extra_force, straight)
    out = lap_buffers(n)
    kout = kers_buffers(n, record.budget.shape[0])
    if start_node > 0:
        for mine, theirs in ((out.speed, base.speed), (out.gear, base.gear),
                             (out.force, base.force),
                             (out.engine_force_available, base.engine_force_available),
                             (out.resistance, base.resistance), (out.mode, base.mode),
                             (out.eval_speed, base.eval_speed)):
            mine[:start_node] = theirs[:start_node]
        kout.store_energy[:start_node] = initial_energy
    state = kers.initial_state()._replace(energy=float(initial_energy))
    start = PassStart(int(start_node), float(base.speed[start_node]), -1,
                      np.zeros(0, dtype=np.int8))
    request = record.request
    if kers.record.rules.mguh_allowed and car.mguh_share > 0.0:
        # the MGU-H harvests wherever the engine drives: no driving segment is copied
        request = np.where(base.mode == MODE_TRACTION, 1.0, request)
    passes, end = kers_pass(track.kernel_record, car, kers.record, record, start, bool(periodic),
                            state, base.envelope, out, kout,
                            reference(base, request, record.lift_coast))
    driving = (kout.kers_mode == KMODE_DEPLOY) | (kout.kers_mode == KMODE_DRIVE_HARVEST)
    deploy = record.extra_force + np.where(driving, kout.kers_force, 0.0)
    lap = _lap_arrays(car, track, deploy, out, base.envelope, passes, start_node, "KERS lap",
                      record.lift_coast)
    ka = KersLapArrays(kout.kers_force, kout.store_energy, kout.engine_brake_force,
                       kout.friction_front, kout.friction_rear, kout.front_capacity,
                       kout.rear_capacity,
                       float(end.released), float(end.recovered), int(passes),
                       kout.kers_mode, kout.part_throttle_force, kout.clipped,
                       kout.mguh_energy, kout.zone_spent.copy())
    return lap, ka


def split_at_line(car: CarRecord, track: Track, base: LapArrays, kers: KersArrays,
                  plan: DeploymentPlan, initial_energy: float,
                  extra_force: np.ndarray | None = None, periodic: bool = True,
                  start_node: int = 0, straight: np.ndarray | None = None
                  ) -> tuple[DeploymentPlan, LapArrays, KersLapArrays]:
    """Drive a plan with a zone over the start line (:attr:`DeploymentPlan.line_split`):
    the zone deploys from its start, before the line, until its budget is spent, and
    goes on after the line with what is left. The lap is driven with nothing after the
    line; what the part before the line released [J] stays its budget and the rest, if
    any, becomes the budget after the line, and the lap is driven again. (Deployment
    after the line, which ends in braking, does not change the speeds before it.)

    The arguments are :func:`run_kers_kernel`'s. Returns the plan as driven (its
    ``line_split`` empty, which :func:`run_kers_kernel` drives to the same lap) and the
    lap's arrays; a plan without ``line_split`` is driven as it is."""
    if not plan.line_split:
        return (plan, *run_kers_kernel(car, track, base, kers, plan, initial_energy,
                                       extra_force, periodic, start_node, straight))
    before, after = plan.line_split
    budget = plan.budget.copy()
    budget[after] = 0.0
    plan = replace(plan, budget=budget, line_split=())
    lap, ka = run_kers_kernel(car, track, base, kers, plan, initial_energy, extra_force,
                              periodic, start_node, straight)
    spent = min(float(ka.zone_spent[before]), float(budget[before]))
    if spent >= budget[before]:
        return plan, lap, ka
    budget = budget.copy()
    budget[after] = budget[before] - spent
    budget[before] = spent
    plan = replace(plan, budget=budget)
    return (plan, *run_kers_kernel(car, track, base, kers, plan, initial_energy, extra_force,
                                   periodic, start_node, straight))


def reference(base: LapArrays, request: np.ndarray, lift: np.ndarray = NO_LIFT) -> Reference:
    """The merged lap ``base`` as a KERS pass with the power ``request`` [W] per segment
    and the lift-and-coast flags ``lift`` may copy it
    (:func:`hybridlap.solver.passes.resume_nodes`)."""
    lap = lap_buffers_of(base)
    resume = np.empty(base.speed.shape[0], dtype=np.int64)
    resume_nodes(lap, base.envelope.joined, request, lift, resume)
    return Reference(lap, resume)


def lap_buffers_of(lap: LapArrays) -> LapBuffers:
    """The kernels' view of a finished lap (its envelope flags are not kept)."""
    aero = lap.aero_mode if lap.aero_mode is not None else np.zeros(lap.mode.shape[0],
                                                                    dtype=np.int8)
    return LapBuffers(lap.speed, lap.gear, lap.force, lap.engine_force_available,
                      lap.resistance, lap.mode, np.zeros(lap.speed.shape[0], dtype=np.int8),
                      lap.eval_speed, aero)


def braking_split_of(car: CarRecord, track: Track, lap: LapArrays) -> KersLapArrays:
    """Engine braking and front/rear friction brakes of a lap without KERS."""
    n = track.n_segments
    kout = kers_buffers(n)
    braking_channels(track.kernel_record, car, lap_buffers_of(lap), kout)
    return KersLapArrays(np.zeros(n), np.zeros(n + 1), kout.engine_brake_force,
                         kout.friction_front, kout.friction_rear, kout.front_capacity,
                         kout.rear_capacity, 0.0, 0.0, 0)


FULL_THROTTLE = 1.0 - 1e-9
"""Throttle [-] from which a segment counts as full throttle (a zone's being real,
:mod:`hybridlap.zone_numbering`)."""


def find_zones(mode: np.ndarray, distance: np.ndarray, speed: np.ndarray,
               periodic: bool, throttle: np.ndarray) -> pd.DataFrame:
    """Traction and braking zones of a lap, numbered: :func:`hybridlap.zone_numbering.number_zones`
    on the kernel's per-segment ``mode`` and ``throttle`` [-] (a braking zone is a run
    of braking segments, a traction zone a run of the others; on a flying lap a zone
    over the line is one zone; a traction run shorter than
    :data:`~hybridlap.zone_numbering.MIN_ZONE_LENGTH` never at full throttle is part
    of the braking zone around it).

    Returns
    -------
    DataFrame
        One row per zone, in lap order from the line: ``zone`` (1-based, per kind),
        ``kind`` ("traction"/"braking"), ``start_index``, ``end_index`` (exclusive;
        smaller than the start when the zone runs over the line), ``start_distance``
        [m], ``end_distance`` [m], ``length`` [m], ``entry_speed`` [m/s],
        ``exit_speed`` [m/s].
    """
    braking = np.asarray(mode) == MODE_BRAKING
    full = ~braking & (np.asarray(throttle) >= FULL_THROTTLE)
    return number_zones(braking, full, distance, speed, periodic)


def lap_zones(lap: LapArrays, track: Track, periodic: bool) -> pd.DataFrame:
    """:func:`find_zones` of a kernel lap."""
    return find_zones(lap.mode, track.distance, lap.speed, periodic, lap.throttle)


@dataclass
class KersSetup:
    """What a KERS lap was run with."""

    layout: object               # ElectricLayout | FlywheelLayout
    rules: object                # Rules
    arrays: KersArrays
    plan: DeploymentPlan
    initial_energy: float        # [J]
    car_arrays: CarRecord | None = None   # the car with its KERS, packed
    base: LapArrays | None = None         # its merged lap without KERS
    extra: np.ndarray | None = None
    straight: np.ndarray | None = None    # Straight Mode zones (N, 0/1) or None


@dataclass(frozen=True)
class RepeatedLaps:
    """A KERS plan driven for several laps in a row, the store carried over.

    Attributes
    ----------
    released, recovered : ndarray
        Per lap, at the rule's points [J].
    soc_start, soc_end : ndarray
        State of charge at the start and end of each lap [-].
    lap_time : ndarray
        [s].
    sustaining : bool
        Whether every lap could release what the first did (the plan can be
        repeated lap after lap without running the store down).
    """

    released: np.ndarray
    recovered: np.ndarray
    soc_start: np.ndarray
    soc_end: np.ndarray
    lap_time: np.ndarray
    sustaining: bool


@dataclass
class LapResult:
    """A simulated lap.

    Attributes
    ----------
    lap_time : float
        [s].
    fuel_used : float
        [kg].
    sector_times : list of float
        [s], one per sector of the track.
    arrays : LapArrays
        The raw kernel output.
    kers : KersLapArrays
        KERS and braking-system channels (engine braking and friction brakes
        only, when no KERS is fitted).
    setup : KersSetup or None
        The KERS layout, rules and plan, when a KERS is fitted.
    baseline : LapResult or None
        With KERS: the same car (KERS mass included) with KERS switched off.
    reference : LapResult or None
        With KERS: the car without the KERS hardware.
    runtime : float
        Wall time of the simulation without numba's compilation [s].
    compile_time : float
        Wall time numba spent during the call compiling kernels (the first run)
        or loading them from its disk cache (the first call of a process) [s].
    """

    car: Car
    track: Track
    standing_start: bool
    arrays: LapArrays
    kers: KersLapArrays | None = None
    setup: KersSetup | None = None
    baseline: "LapResult | None" = None
    reference: "LapResult | None" = None
    runtime: float = 0.0
    compile_time: float = 0.0

    @property
    def lap_time(self) -> float:
        return self.arrays.lap_time

    @property
    def fuel_used(self) -> float:
        return self.arrays.fuel_used

    @property
    def has_kers(self) -> bool:
        return self.setup is not None

    @cached_property
    def time(self) -> np.ndarray:
        """Elapsed time at each node [s] (N+1)."""
        return np.concatenate(([0.0], np.cumsum(self.arrays.dt)))

    @cached_property
    def sector_times(self) -> list[float]:
        ends = np.asarray(self.track.sector_ends, dtype=float)
        t_end = np.interp(ends, self.track.distance, self.time)
        return [float(x) for x in np.diff(np.concatenate(([0.0], t_end)))]

    @property
    def max_speed(self) -> float:
        """[m/s]."""
        return float(self.arrays.speed.max())

    @property
    def min_speed(self) -> float:
        """[m/s], over the lap (a standing lap starts from rest)."""
        return float(self.arrays.speed.min())

    @property
    def average_speed(self) -> float:
        """[m/s]."""
        return self.track.length / self.lap_time

    @cached_property
    def zones(self) -> pd.DataFrame:
        """Traction and braking zones, see :func:`find_zones`."""
        return lap_zones(self.arrays, self.track, periodic=not self.standing_start)

    @cached_property
    def implausible(self) -> list[str]:
        """The ways this lap leaves the plausibility envelope
        (:func:`hybridlap.plausibility.implausible`); [] for a plausible lap."""
        from ..plausibility import implausible

        a = self.arrays
        return implausible(a.speed, a.longitudinal_acceleration, a.lateral_acceleration,
                           self.fuel_used, self.track.length)

    @cached_property
    def braking(self) -> KersLapArrays:
        """The braking-system channels (from the KERS pass, or computed for a lap without)."""
        if self.kers is not None:
            return self.kers
        return braking_split_of(self.arrays.car, self.track, self.arrays)

    @property
    def state_of_charge(self) -> np.ndarray | None:
        """Store state of charge at the nodes [-], when a KERS is fitted."""
        if self.setup is None:
            return None
        return self.setup.arrays.soc(self.kers.store_energy)

    @property
    def charge_sustaining(self) -> bool | None:
        """Whether the store ends the lap at least as full as it started."""
        if self.setup is None:
            return None
        e = self.kers.store_energy
        return bool(e[-1] >= e[0] - 1e-9 * self.setup.arrays.usable_energy)

    def repeated(self, laps: int = 5) -> RepeatedLaps:
        """Drive this lap's KERS plan for ``laps`` laps in a row (flying laps), the
        store carried from each lap into the next; see :class:`RepeatedLaps`."""
        if self.setup is None or self.setup.base is None:
            raise input_error(ConfigError, "repeated", "kers", None, "the lap has no KERS")
        if laps < 1:
            raise input_error(ConfigError, "repeated", "laps", laps, "must be >= 1")
        st = self.setup
        energy = st.initial_energy
        out = {k: [] for k in ("released", "recovered", "soc_start", "soc_end", "lap_time")}
        for _ in range(laps):
            lap, ka = run_kers_kernel(st.car_arrays, self.track, st.base, st.arrays, st.plan,
                                      energy, st.extra, straight=st.straight)
            out["released"].append(ka.released)
            out["recovered"].append(ka.recovered)
            out["soc_start"].append(float(st.arrays.soc(energy)))
            energy = float(ka.store_energy[-1])
            out["soc_end"].append(float(st.arrays.soc(energy)))
            out["lap_time"].append(lap.lap_time)
        rel = np.asarray(out["released"])
        sustaining = bool(np.all(rel >= rel[0] * (1.0 - 1e-6) - 1e-3))
        return RepeatedLaps(rel, np.asarray(out["recovered"]), np.asarray(out["soc_start"]),
                            np.asarray(out["soc_end"]), np.asarray(out["lap_time"]), sustaining)

    @cached_property
    def channels(self) -> pd.DataFrame:
        """One row per segment, values at the segment's start, SI units."""
        a = self.arrays
        n = self.track.n_segments
        v = a.speed[:n]
        brake_force = np.where(a.force < 0.0, -a.force, 0.0)
        engine_power = a.engine_torque * a.engine_speed
        cum_fuel = np.concatenate(([0.0], np.cumsum(a.fuel_mass_flow * a.dt)))[:n]
        b = self.braking
        pf, pr = brake_pressures(self.car, b.friction_front, b.friction_rear)
        data = {
            "distance": self.track.distance[:n],
            "time": self.time[:n],
            "dt": a.dt,
            "speed": v,
            "longitudinal_acceleration": a.longitudinal_acceleration,
            "lateral_acceleration": a.lateral_acceleration,
            "curvature": self.track.curvature,
            "gear": a.gear + 1,
            "engine_speed": a.engine_speed,
            "engine_torque": a.engine_torque,
            "throttle": a.throttle,
            "engine_power": engine_power,
            "tractive_force": np.where(a.force > 0.0, a.force, 0.0),
            "brake_force": brake_force,
            "brake_power": brake_force * v,
            "engine_brake_force": b.engine_brake_force,
            "friction_brake_front": b.friction_front,
            "friction_brake_rear": b.friction_rear,
            "brake_pressure_front": pf,
            "brake_pressure_rear": pr,
            "front_axle_capacity": b.front_capacity,
            "rear_axle_capacity": b.rear_capacity,
            "resistance_force": a.resistance,
            "cornering_limit": a.cornering_limit,
            "mode": a.mode,
            "fuel_mass_flow": a.fuel_mass_flow,
            "fuel_used": cum_fuel,
        }
        lhv = a.car.fuel_heating_value
        if np.isfinite(lhv):
            data["fuel_energy_flow"] = a.fuel_mass_flow * lhv
        data["aero_mode"] = self.aero_mode
        if self.setup is not None:
            k = self.kers
            data["kers_force"] = k.kers_force
            data["kers_power"] = k.kers_force * 0.5 * (a.speed[:n] + a.speed[1:])
            data["kers_mode"] = (k.kers_mode if k.kers_mode is not None
                                 else np.zeros(n, dtype=np.int8))
            data["kers_clipped"] = (k.clipped if k.clipped is not None
                                    else np.zeros(n, dtype=np.int8))
            data["mguh_power"] = (k.mguh_energy / a.dt if k.mguh_energy is not None
                                  else np.zeros(n))
            data["store_energy"] = k.store_energy[:n]
            data["state_of_charge"] = self.state_of_charge[:n]
        return pd.DataFrame(data)

    @property
    def aero_mode(self) -> np.ndarray:
        """The aero mode per segment (int8): 0 Corner Mode (the car's only one, without
        Straight Mode), 1 Straight Mode."""
        mode = getattr(self.arrays, "aero_mode", None)
        n = self.track.n_segments
        return np.zeros(n, dtype=np.int8) if mode is None else np.asarray(mode, dtype=np.int8)

    def energy_by_mode(self) -> dict:
        """The lap's KERS energies [J]: ``deployed`` (work at the wheels), the harvest by
        mode at the wheels (``braking``, ``superclip``: the cut of the drive,
        ``part_throttle``: the engine's force beyond the drive demand,
        ``lift_coast``), ``mguh`` (the MGU-H's electrical energy) and their sum
        ``harvested``; zeros without KERS."""
        out = dict.fromkeys(("deployed", "braking", "superclip", "part_throttle",
                             "lift_coast", "mguh", "harvested"), 0.0)
        if self.setup is None:
            return out
        k = self.kers
        ds = self.track.step
        f = np.asarray(k.kers_force)
        mode = (np.asarray(k.kers_mode) if k.kers_mode is not None
                else np.where(f < 0.0, KMODE_BRAKING, np.where(f > 0.0, KMODE_DEPLOY, 0)))
        take = np.where(f < 0.0, -f, 0.0) * ds
        part = (np.asarray(k.part_throttle_force) * ds if k.part_throttle_force is not None
                else np.zeros_like(f))
        out["deployed"] = float(np.sum(np.where(f > 0.0, f, 0.0)) * ds)
        out["braking"] = float(take[mode == KMODE_BRAKING].sum())
        drive = mode == KMODE_DRIVE_HARVEST
        out["part_throttle"] = float(part[drive].sum())
        out["superclip"] = float((take - part)[drive].sum())
        out["lift_coast"] = float(take[mode == KMODE_LIFT_COAST].sum())
        out["mguh"] = float(np.sum(k.mguh_energy)) if k.mguh_energy is not None else 0.0
        out["harvested"] = sum(out[m] for m in ("braking", "superclip", "part_throttle",
                                                "lift_coast", "mguh"))
        return out

    def to_frame(self) -> pd.DataFrame:
        """The channels as ``channels.csv`` has them: unit-suffixed columns, km/h and rpm
        beside SI (:func:`hybridlap.tables.channels_frame`)."""
        from ..tables import channels_frame
        return channels_frame(self)

    def zone_frame(self) -> pd.DataFrame:
        """The zones as ``zones.csv`` has them (:func:`hybridlap.tables.zones_frame`)."""
        from ..tables import zones_frame
        return zones_frame(self)

    def summary(self) -> dict:
        """The lap's headline figures, in the CLI's JSON units."""
        out = {
            "car": self.car.name,
            "track": self.track.name,
            "standing_start": self.standing_start,
            "lap_time_s": round(self.lap_time, 4),
            "fuel_used_kg": round(self.fuel_used, 5),
            **({"fuel_energy_mj": round(self.fuel_used * self.arrays.car.fuel_heating_value
                                        / 1e6, 4)}
               if np.isfinite(self.arrays.car.fuel_heating_value) else {}),
            "max_speed_kmh": round(self.max_speed * MS_TO_KMH, 2),
            "min_speed_kmh": round(self.min_speed * MS_TO_KMH, 2),
            "average_speed_kmh": round(self.average_speed * MS_TO_KMH, 2),
            "track_length_m": round(self.track.length, 3),
            "segment_length_m": round(self.track.step, 6),
            "sector_times_s": [round(t, 4) for t in self.sector_times],
            "traction_zones": int((self.zones["kind"] == "traction").sum()),
            "braking_zones": int((self.zones["kind"] == "braking").sum()),
            "implausible": list(self.implausible),
        }
        if self.setup is not None:
            k, st = self.kers, self.setup
            soc = self.state_of_charge
            out.update({
                "kers": st.layout.name,
                "rules": st.rules.name,
                "rules_season": getattr(st.rules, "season", None),
                "plan": st.plan.description,
                "kers_released_kj": round(k.released / 1e3, 3),
                "kers_recovered_kj": round(k.recovered / 1e3, 3),
                "lap_time_no_kers_s": round(self.baseline.lap_time, 4),
                "kers_gain_s": round(self.baseline.lap_time - self.lap_time, 4),
                "lap_time_without_kers_hardware_s": round(self.reference.lap_time, 4),
                "net_gain_s": round(self.reference.lap_time - self.lap_time, 4),
                "fuel_used_no_kers_kg": round(self.baseline.fuel_used, 5),
                "soc_start": round(float(soc[0]), 5),
                "soc_end": round(float(soc[-1]), 5),
                "soc_start_mj": round(float(st.arrays.usable(k.store_energy[0])) / 1e6, 6),
                "soc_end_mj": round(float(st.arrays.usable(k.store_energy[-1])) / 1e6, 6),
                "clipped_m": round(float(np.sum(k.clipped)) * self.track.step
                                   if k.clipped is not None else 0.0, 3),
                "charge_sustaining": self.charge_sustaining,
            })
            e = self.energy_by_mode()
            out["deployed_mj"] = round(e["deployed"] / 1e6, 6)
            out["harvested_mj"] = round(e["harvested"] / 1e6, 6)
            for m in ("braking", "superclip", "lift_coast", "part_throttle", "mguh"):
                out[f"harvested_{m}_mj"] = round(e[m] / 1e6, 6)
            if not self.standing_start and st.base is not None:
                rep = self.repeated(5)
                out["sustainable_over_5_laps"] = rep.sustaining
                out["soc_end_after_5_laps"] = round(float(rep.soc_end[-1]), 5)
        return out


def brake_pressures(car: Car, front_force: np.ndarray, rear_force: np.ndarray):
    """Front and rear hydraulic brake pressures [Pa] from the axle friction forces [N].

    Each wheel's brake torque T = F_axle / 2 · R comes from two pad faces:
    T = 2 μ_pad p A r_eff, so p = T / (2 μ_pad A r_eff).
    """
    b, r = car.brakes, car.geometry.wheel_radius_m
    tf = 0.5 * np.asarray(front_force) * r
    tr = 0.5 * np.asarray(rear_force) * r
    pf = tf / (2.0 * b.pad_friction * b.piston_area_front_m2 * b.disc_effective_radius_front_m)
    pr = tr / (2.0 * b.pad_friction * b.piston_area_rear_m2 * b.disc_effective_radius_rear_m)
    return pf, pr


def _check_extra(extra: np.ndarray | None, n: int) -> np.ndarray | None:
    if extra is None:
        return None
    extra = np.ascontiguousarray(extra, dtype=float)
    if extra.shape != (n,):
        raise input_error(ConfigError, "simulate_lap", "extra_traction_force", extra.shape,
                          f"must have shape ({n},)")
    if not np.all(np.isfinite(extra)) or np.any(extra < 0):
        raise input_error(ConfigError, "simulate_lap", "extra_traction_force", "values",
                          "must be finite and >= 0")
    return extra


def planning_zones(lap: LapArrays, track: Track, periodic: bool = True) -> pd.DataFrame:
    """Traction zones of a merged lap for deployment planning: the traction rows of its
    :func:`lap_zones`, with their numbers (on a flying lap, ``periodic``, a zone over
    the line is one zone)."""
    return traction_zones(lap_zones(lap, track, periodic))


def resolve_plan(plan, zones: pd.DataFrame, track: Track, lap_energy: float) -> DeploymentPlan:
    """A plan from a :class:`DeploymentPlan`, a plan string, or None (``longest:3``)."""
    n = track.n_segments
    if plan is None:
        plan = DEFAULT_PLAN
    if isinstance(plan, DeploymentPlan):
        if plan.request.shape != (n,):
            raise input_error(ConfigError, "plan", "request", plan.request.shape,
                              f"must have shape ({n},) for this track and step")
        return plan
    if isinstance(plan, str):
        return parse_plan(plan, zones, n, track.distance, lap_energy)
    raise TypeError(f"plan must be a DeploymentPlan, a string or None, not {type(plan).__name__}")


NO_KERS = "none"
"""The ``kers`` of a lap without KERS, also for a car that carries a default layout."""


def default_kers_and_rules(car: Car, kers=None, rules=None):
    """The KERS layout and rule set a lap of ``car`` uses: ``kers`` (None: the car's
    ``default_kers``, else no KERS; ``"none"`` or False: no KERS) and ``rules`` (None:
    the car's ``default_rules``, else None, which :func:`simulate_lap` reads as
    :data:`~hybridlap.kers.DEFAULT_RULES`). Returns ``(kers, rules)``, kers None for
    a lap without KERS."""
    if kers is False or (isinstance(kers, str) and kers.strip().lower() == NO_KERS):
        return None, rules
    if kers is None and car.default_kers is not None:
        kers = car.default_kers
    if kers is not None and rules is None and car.default_rules is not None:
        rules = car.default_rules
    return kers, rules


def simulate_lap(car: Car, track: Track, standing_start: bool = False, kers=None, rules=None,
                 plan=None, initial_soc: float | None = None,
                 extra_traction_force: np.ndarray | None = None,
                 mass: float | None = None) -> LapResult:
    """Simulate one lap of ``car`` on ``track``, optionally with KERS.

    Parameters
    ----------
    car : Car
        From :func:`hybridlap.load_car`.
    track : Track
        From :func:`hybridlap.load_track`.
    standing_start : bool
        A lap from rest instead of a flying lap.
    kers : str, path, layout or False, optional
        A KERS layout (``"E1"``, ``"E2"``, ``"E3"``, ``"M1"``, ``"mguk-2019"``,
        ``"mguk-2026"``, a TOML path, or a loaded layout). Its mass and inertia are
        added to the car. Default the car's ``default_kers`` (f1-2019 and f1-2026
        carry theirs), else none; ``"none"`` or False for a lap without KERS.
    rules : str, path or Rules, optional
        The rule set (a name may carry its season, ``"fia-2014:2019"``), default the
        car's ``default_rules``, else :data:`~hybridlap.kers.DEFAULT_RULES`
        (``"fia-2009"``), when a KERS is fitted.
    plan : str or DeploymentPlan, optional
        The deployment plan, see :func:`hybridlap.kers.plan.parse_plan`;
        default ``"longest:3"``.
    initial_soc : float, optional
        State of charge at the start of the lap [0-1]; default the layout's.
    extra_traction_force : ndarray, shape (N,), optional
        Extra traction force per segment [N], inside the tyre limit.
    mass : float, optional
        Total vehicle mass without KERS [kg]; defaults to the car's mass with its fuel.

    Returns
    -------
    LapResult
    """

    from ..kers import load_kers, load_rules, pack_kers

    if not isinstance(car, Car):
        raise TypeError(f"car must be a hybridlap Car, not {type(car).__name__}")
    if not isinstance(track, Track):
        raise TypeError(f"track must be a hybridlap Track, not {type(track).__name__}")
    n = track.n_segments
    extra = _check_extra(extra_traction_force, n)
    if mass is not None and not (np.isfinite(mass) and mass > 0):
        raise input_error(ConfigError, "simulate_lap", "mass", mass, "must be > 0")
    if initial_soc is not None and not (0.0 <= initial_soc <= 1.0):
        raise input_error(ConfigError, "simulate_lap", "initial_soc", initial_soc,
                          "must be between 0 and 1")
    kers, rules = default_kers_and_rules(car, kers, rules)
    if kers is None and (rules is not None or plan is not None):
        raise input_error(ConfigError, "simulate_lap", "kers", None,
                          "rules and plan need a KERS layout")
    t0 = run_clock()
    if kers is None:
        arrays = run_kernel(packed(car, mass), track, standing_start, extra)
        runtime = run_time(t0)
        log.debug("lap %s on %s: %.3f s in %.2f ms", car.name, track.name, arrays.lap_time,
                  runtime * 1e3)
        return LapResult(car, track, standing_start, arrays, runtime=runtime,
                         compile_time=compile_seconds() - t0[1])

    layout = load_kers(kers) if isinstance(kers, (str, Path)) else kers
    rule_set = load_rules(DEFAULT_RULES if rules is None else rules) if (
        rules is None or isinstance(rules, (str, Path))) else rules
    car_k = kers_car(car, layout)
    # the KERS replaces ballast first (car_with_kers); an explicit mass moves by the same amount
    mass_k = None if mass is None else (
        mass + car_k.mass.car_with_driver_kg - car.mass.car_with_driver_kg)
    arrays_k = packed(car_k, mass_k)
    straight = straight_zones(car_k, rule_set, track)
    base = run_kernel(arrays_k, track, standing_start, extra, straight=straight)
    zones = planning_zones(base, track, periodic=not standing_start)
    kp = pack_kers(layout, rule_set, car_k, initial_soc)
    deploy_plan = resolve_plan(plan, zones, track, kp.record.rules.release_limit)
    if deploy_plan.skip_saturated:
        kp = kp.with_options(skip_saturated=True, harvest_spare=deploy_plan.harvest_spare)
    deploy_plan, lap, ka = split_at_line(arrays_k, track, base, kp, deploy_plan,
                                         kp.initial_energy, extra,
                                         periodic=not standing_start, straight=straight)
    reference = run_kernel(packed(car, mass), track, standing_start, extra, straight=straight)
    runtime = run_time(t0)
    setup = KersSetup(layout, rule_set, kp, deploy_plan, kp.initial_energy, arrays_k, base, extra,
                      straight)
    return LapResult(car_k, track, standing_start, lap, ka, setup,
                     baseline=LapResult(car_k, track, standing_start, base),
                     reference=LapResult(car, track, standing_start, reference), runtime=runtime,
                     compile_time=compile_seconds() - t0[1])
