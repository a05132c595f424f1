"""Public lap simulation: checks its inputs, runs the kernel, wraps the result."""

from __future__ import annotations

import logging
import weakref
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import pandas as pd

from ..exceptions import ConfigError, input_error
from ..track import Track
from ..vehicle import Car, CarArrays, pack_car
from . import layout as L
from .kernel import lap_channels, road_factor_array, simulate_lap_kernel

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


_ROAD_CACHE: dict[int, tuple[weakref.ref, np.ndarray]] = {}


def road_factors_of(track: Track) -> np.ndarray:
    """The (5, N) road-factor array of ``track``, computed once per track object."""
    key = id(track)
    hit = _ROAD_CACHE.get(key)
    if hit is not None and hit[0]() is track:
        return hit[1]
    road = road_factor_array(track.curvature, track.gradient, track.bank)
    _ROAD_CACHE[key] = (weakref.ref(track, lambda _ref, k=key: _ROAD_CACHE.pop(k, None)), road)
    return road


_PACK_CACHE: dict[tuple[int, float | None], tuple[weakref.ref, CarArrays]] = {}


def packed(car: Car, mass: float | None = None) -> CarArrays:
    """The kernel arrays of ``car`` at ``mass`` [kg], packed once per car object."""
    key = (id(car), None if mass is None else float(mass))
    hit = _PACK_CACHE.get(key)
    if hit is not None and hit[0]() is car:
        return hit[1]
    arrays = pack_car(car, mass)
    if len(_PACK_CACHE) > 256:
        _PACK_CACHE.clear()
    _PACK_CACHE[key] = (weakref.ref(car, lambda _ref, k=key: _PACK_CACHE.pop(k, None)), arrays)
    return arrays


def run_kernel(arrays: CarArrays, track: Track, standing_start: bool = False,
               extra_force: np.ndarray | None = None) -> LapArrays:
    """Run the lap kernel on packed car arrays; no validation (internal, fast path)."""
    n = track.n_segments
    if extra_force is None:
        extra_force = np.zeros(n)
    v = np.empty(n + 1)
    gear = np.empty(n, dtype=np.int64)
    fx = np.empty(n)
    favail = np.empty(n)
    resist = np.empty(n)
    mode = np.empty(n, dtype=np.int8)
    vlim = np.empty(n)
    vb = np.empty(n + 1)
    work = np.empty((2, n + 1), dtype=np.int8)
    ds = track.step
    road = road_factors_of(track)
    p = tuple(arrays.p)    # a tuple lets numba keep the parameters in registers
    passes = simulate_lap_kernel(ds, road, p,
                                 arrays.lift_area, arrays.drag_area, arrays.torque,
                                 arrays.total_ratios, arrays.equivalent_mass, extra_force,
                                 standing_start, v, gear, fx, favail, resist, mode, vlim, vb, work)
    dt = np.empty(n)
    ax = np.empty(n)
    ay = np.empty(n)
    w = np.empty(n)
    tq = np.empty(n)
    thr = np.empty(n)
    flow = np.empty(n)
    lap_time, fuel = lap_channels(ds, road, p, arrays.fuel_flow,
                                  arrays.total_ratios, extra_force, v, gear, fx, favail,
                                  dt, ax, ay, w, tq, thr, flow)
    return LapArrays(v, gear, fx, favail, resist, mode, vlim, vb, dt, ax, ay, w, tq, thr, flow,
                     int(passes), float(lap_time), float(fuel))


def find_zones(mode: np.ndarray, distance: np.ndarray, speed: np.ndarray,
               periodic: bool) -> pd.DataFrame:
    """Traction and braking zones of a lap.

    A braking zone is a run of braking segments; a traction zone is a run of
    the others (full or part throttle, and the coasting of a gear shift). On a
    flying lap a zone that runs over the line is one zone.

    Returns
    -------
    DataFrame
        One row per zone, in lap order: ``kind`` ("traction"/"braking"),
        ``start_index``, ``end_index`` (exclusive; smaller than the start when
        the zone runs over the line), ``start_distance`` [m], ``end_distance``
        [m], ``length`` [m], ``entry_speed`` [m/s], ``exit_speed`` [m/s].
    """
    n = mode.shape[0]
    braking = mode == L.MODE_BRAKING
    change = np.flatnonzero(braking[1:] != braking[:-1]) + 1
    starts = np.concatenate(([0], change))
    ends = np.concatenate((change, [n]))
    runs = [[int(s), int(e), bool(braking[s])] for s, e in zip(starts, ends)]
    if periodic and len(runs) > 1 and runs[0][2] == runs[-1][2]:
        first = runs.pop(0)
        runs[-1][1] = first[1]
    length_total = float(distance[-1])
    rows = []
    for s, e, is_brake in runs:
        start_d = float(distance[s])
        end_d = float(distance[e])
        length = end_d - start_d if e > s else length_total - start_d + end_d
        rows.append({"kind": "braking" if is_brake else "traction", "start_index": s,
                     "end_index": e, "start_distance": start_d, "end_distance": end_d,
                     "length": length, "entry_speed": float(speed[s]),
                     "exit_speed": float(speed[e])})
    return pd.DataFrame(rows, columns=["kind", "start_index", "end_index", "start_distance",
                                       "end_distance", "length", "entry_speed", "exit_speed"])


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
    """

    car: Car
    track: Track
    standing_start: bool
    arrays: LapArrays
    runtime: float = 0.0
    extra: dict = field(default_factory=dict)

    @property
    def lap_time(self) -> float:
        return self.arrays.lap_time

    @property
    def fuel_used(self) -> float:
        return self.arrays.fuel_used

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
        return find_zones(self.arrays.mode, self.track.distance, self.arrays.speed,
                          periodic=not self.standing_start)

    @cached_property
    def channels(self) -> pd.DataFrame:
        """One row per segment, values at the segment's start, SI units."""
        a = self.arrays
        n = self.track.n_segments
        v = a.speed[:n]
        brake_force = np.where(a.force < 0.0, -a.force, 0.0)
        engine_power = a.engine_torque * a.engine_speed
        cum_fuel = np.concatenate(([0.0], np.cumsum(a.fuel_mass_flow * a.dt)))[:n]
        return pd.DataFrame({
            "distance": self.track.distance[:n],
            "time": self.time[:n],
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
            "resistance_force": a.resistance,
            "cornering_limit": a.cornering_limit,
            "mode": a.mode,
            "fuel_mass_flow": a.fuel_mass_flow,
            "fuel_used": cum_fuel,
        })

    def summary(self) -> dict:
        """The lap's headline figures, in the CLI's JSON units."""
        return {
            "car": self.car.name,
            "track": self.track.name,
            "standing_start": self.standing_start,
            "lap_time_s": round(self.lap_time, 4),
            "fuel_used_kg": round(self.fuel_used, 5),
            "max_speed_kmh": round(self.max_speed * 3.6, 2),
            "min_speed_kmh": round(self.min_speed * 3.6, 2),
            "average_speed_kmh": round(self.average_speed * 3.6, 2),
            "track_length_m": round(self.track.length, 3),
            "segment_length_m": round(self.track.step, 6),
            "sector_times_s": [round(t, 4) for t in self.sector_times],
            "traction_zones": int((self.zones["kind"] == "traction").sum()),
            "braking_zones": int((self.zones["kind"] == "braking").sum()),
        }


def simulate_lap(car: Car, track: Track, standing_start: bool = False,
                 extra_traction_force: np.ndarray | None = None,
                 mass: float | None = None) -> LapResult:
    """Simulate one lap of ``car`` on ``track``.

    Parameters
    ----------
    car : Car
        From :func:`hybridlap.load_car`.
    track : Track
        From :func:`hybridlap.load_track`.
    standing_start : bool
        A lap from rest instead of a flying lap.
    extra_traction_force : ndarray, shape (N,), optional
        Extra traction force per segment [N] (for example KERS), inside the
        tyre limit.
    mass : float, optional
        Total vehicle mass [kg]; defaults to the car's mass with its fuel.

    Returns
    -------
    LapResult
    """
    import time as _time

    if not isinstance(car, Car):
        raise TypeError(f"car must be a hybridlap Car, not {type(car).__name__}")
    if not isinstance(track, Track):
        raise TypeError(f"track must be a hybridlap Track, not {type(track).__name__}")
    n = track.n_segments
    if extra_traction_force is not None:
        extra_traction_force = np.ascontiguousarray(extra_traction_force, dtype=float)
        if extra_traction_force.shape != (n,):
            raise input_error(ConfigError, "simulate_lap", "extra_traction_force",
                              extra_traction_force.shape, f"must have shape ({n},)")
        if not np.all(np.isfinite(extra_traction_force)) or np.any(extra_traction_force < 0):
            raise input_error(ConfigError, "simulate_lap", "extra_traction_force",
                              "values", "must be finite and >= 0")
    if mass is not None and not (np.isfinite(mass) and mass > 0):
        raise input_error(ConfigError, "simulate_lap", "mass", mass, "must be > 0")
    t0 = _time.perf_counter()
    arrays = run_kernel(packed(car, mass), track, standing_start, extra_traction_force)
    runtime = _time.perf_counter() - t0
    log.debug("lap %s on %s: %.3f s in %.2f ms", car.name, track.name, arrays.lap_time,
              runtime * 1e3)
    return LapResult(car, track, standing_start, arrays, runtime)
