"""The paper's KERS deployment studies (SAE 2008-01-2964, "Lap time optimization").

Each function returns a pandas DataFrame (SI columns, plus km/h where a
report wants it) that the CLI prints, saves and plots:

- :func:`activation_point` — lap time against the distance from the zone start
  to the activation point, 50 % of the energy in each straight of an oval
  (Fig. 13);
- :func:`power_rate` — lap time against the deployment power at equal energy;
- :func:`initial_speed` — the same energy on two equal straights with different
  entry speeds: speed profiles and the time difference (Fig. 14, Eq. 8);
- :func:`gradient` — uphill against downhill deployment (Fig. 15);
- :func:`zone_analysis` — the exact optimum's energy per zone on a circuit with
  zone length and entry speed (Chart 1 and Fig. 16);
- :func:`fco_grid` — the FCO's accuracy against runtime for several state-grid
  steps (Fig. 8, "Fuel consumption optimization").

The activation and power studies report two deployments: the paper's (from
the activation point at the given power, also where the rear tyres are
already at their limit, so the engine throttles back and the energy buys no
time) and the tyre-aware one (the same, skipping those segments).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd

from ..kers import DEFAULT_KERS, DEFAULT_RULES
from ..kers.plan import DeploymentPlan, zone_plan
from ..track import Track, load_track
from ..units import MS_TO_KMH
from ..vehicle import Car
from ..zone_numbering import zone_segments
from .fco import DEFAULTS as FCO_DEFAULTS
from .fco import FCOProblem
from .lto import LTOProblem

STUDY_TRACKS = {"activation": "kers-oval", "power": "kers-oval",
                "initial-speed": "two-straights", "gradient": "kers-hill"}
"""The built-in track each constructed-track study runs on unless given one."""
FCO_GRID_STEPS = (40e3, 20e3, 10e3, 5e3, 4e3, 2e3, 1e3)
"""State-grid steps ΔE of the FCO grid study unless told otherwise [J], coarsest first."""


def _zone_offset_plan(problem: LTOProblem, zones: list[int], shares: list[float],
                      offsets: list[float]) -> DeploymentPlan:
    """Deploy in each zone from ``offset`` [m] after its start until its share is spent."""
    return zone_plan(problem.zone_table, problem.track.n_segments, zones, shares,
                     problem.lap_energy, "offset activation", offsets=offsets,
                     step=problem.track.step)


def _straights(problem: LTOProblem, count: int) -> list[int]:
    """The ``count`` longest zones in lap order (the straights of a constructed track)."""
    return sorted(problem.longest_zones(count))


def activation_point(car: Car, track: Track | None = None, kers=DEFAULT_KERS,
                     rules=DEFAULT_RULES, offsets: np.ndarray | None = None) -> pd.DataFrame:
    """Lap time against the activation distance from each straight's start (Fig. 13).

    50 % of the lap energy in each of the two straights of an oval (built-in
    ``kers-oval`` unless ``track`` is given), activation ``offset`` [m] after the
    zone start, then maximum power until the share is spent.
    """
    track = track or load_track(STUDY_TRACKS["activation"])
    problem = LTOProblem(car, track, kers=kers, rules=rules)
    zones = _straights(problem, 2)
    if offsets is None:
        offsets = np.linspace(0.0, 600.0, 13)
    rows = []
    for off in offsets:
        plan = _zone_offset_plan(problem, zones, [0.5, 0.5], [float(off)] * 2)
        lap, ka = problem.lap(plan)
        smart, _ = problem.lap(dataclasses.replace(plan, skip_saturated=True))
        rows.append({"activation_offset_m": float(off), "lap_time_s": lap.lap_time,
                     "released_kj": ka.released / 1e3,
                     "gain_s": problem.base.lap_time - lap.lap_time,
                     "lap_time_tyre_aware_s": smart.lap_time,
                     "gain_tyre_aware_s": problem.base.lap_time - smart.lap_time})
    return pd.DataFrame(rows)


def power_rate(car: Car, track: Track | None = None, kers=DEFAULT_KERS, rules=DEFAULT_RULES,
               powers_kw: np.ndarray | None = None) -> pd.DataFrame:
    """Lap time against the deployment power at equal energy (the lap limit).

    The rule power limit is varied; the plan deploys in the two longest zones
    from their start, 50 % each.
    """
    from ..kers import load_rules

    track = track or load_track(STUDY_TRACKS["power"])
    base_rules = load_rules(rules) if isinstance(rules, str) else rules
    if powers_kw is None:
        powers_kw = np.array([10.0, 15.0, 20.0, 30.0, 40.0, 50.0, 60.0])
    rows = []
    for pk in powers_kw:
        r = base_rules.model_copy(update={"power_limit_kw": float(pk)})
        problem = LTOProblem(car, track, kers=kers, rules=r)
        zones = _straights(problem, 2)
        plan = problem.shares_plan(zones, [0.5, 0.5])
        lap, ka = problem.lap(plan)
        smart, _ = problem.lap(dataclasses.replace(plan, skip_saturated=True))
        rows.append({"power_kw": float(pk), "lap_time_s": lap.lap_time,
                     "released_kj": ka.released / 1e3,
                     "gain_s": problem.base.lap_time - lap.lap_time,
                     "lap_time_tyre_aware_s": smart.lap_time,
                     "gain_tyre_aware_s": problem.base.lap_time - smart.lap_time})
    return pd.DataFrame(rows)


def initial_speed(car: Car, track: Track | None = None, kers=DEFAULT_KERS,
                  rules=DEFAULT_RULES) -> tuple[pd.DataFrame, pd.DataFrame]:
    """All the energy on one of two equal straights with different entry speeds (Fig. 14).

    Returns the summary (one row per choice: zone, entry speed, lap time, gain
    and the speed gain Eq. (8) predicts for the released energy at the entry
    speed, Δv = sqrt(v0² + 2 ΔE / m_eq) − v0) and the speed profiles.
    """
    track = track or load_track(STUDY_TRACKS["initial-speed"])
    problem = LTOProblem(car, track, kers=kers, rules=rules)
    zones = _straights(problem, 2)
    zt = problem.zone_table.set_index("zone")
    rows, profiles = [], {"distance_m": track.distance,
                          "speed_no_kers_mps": problem.base.speed}
    m_eq = float(problem.arrays.equivalent_mass[-1])
    for z in zones:
        lap, ka = problem.lap(problem.shares_plan([z], [1.0]))
        v0 = float(zt.loc[z, "entry_speed"])
        dv = np.sqrt(v0 ** 2 + 2.0 * ka.released / m_eq) - v0
        rows.append({"zone": z, "entry_speed_kmh": v0 * MS_TO_KMH, "length_m": float(zt.loc[z, "length"]),
                     "lap_time_s": lap.lap_time, "gain_s": problem.base.lap_time - lap.lap_time,
                     "released_kj": ka.released / 1e3, "eq8_speed_gain_kmh": dv * MS_TO_KMH})
        profiles[f"speed_zone{z}_mps"] = lap.speed
    return pd.DataFrame(rows), pd.DataFrame(profiles)


def gradient(car: Car, track: Track | None = None, kers=DEFAULT_KERS,
             rules=DEFAULT_RULES) -> pd.DataFrame:
    """Uphill against downhill deployment on the built-in ``kers-hill`` (Fig. 15)."""
    track = track or load_track(STUDY_TRACKS["gradient"])
    problem = LTOProblem(car, track, kers=kers, rules=rules)
    zones = _straights(problem, 2)
    zt = problem.zone_table.set_index("zone")
    rows = []
    for z in zones:
        segments = zone_segments(int(zt.loc[z, "start_index"]), int(zt.loc[z, "end_index"]),
                                 track.n_segments)
        slope = float(np.mean(track.gradient[segments]))
        lap, ka = problem.lap(problem.shares_plan([z], [1.0]))
        rows.append({"zone": z, "mean_gradient_pct": 100.0 * np.tan(slope),
                     "entry_speed_kmh": float(zt.loc[z, "entry_speed"]) * MS_TO_KMH,
                     "lap_time_s": lap.lap_time, "gain_s": problem.base.lap_time - lap.lap_time,
                     "released_kj": ka.released / 1e3})
    return pd.DataFrame(rows)


def zone_analysis(car: Car, track: Track, kers=DEFAULT_KERS,
                  rules=DEFAULT_RULES, problem: LTOProblem | None = None) -> pd.DataFrame:
    """The exact optimum's energy per traction zone with its length and entry speed
    (the paper's Chart 1 and Fig. 16), every zone of the LTO's numbering
    (:mod:`hybridlap.zone_numbering`); ``problem``, if given, is the LTO problem to
    solve (``car``, ``track``, ``kers`` and ``rules`` are then its own)."""
    if problem is None:
        problem = LTOProblem(car, track, kers=kers, rules=rules)
    result = problem.solve("exact")
    zt = problem.zone_table.set_index("zone")
    energy = dict(zip(result.zone_numbers, result.zone_energy))
    rows = []
    for z in zt.index:
        rows.append({"zone": int(z), "start_distance_m": float(zt.loc[z, "start_distance"]),
                     "length_m": float(zt.loc[z, "length"]),
                     "entry_speed_kmh": float(zt.loc[z, "entry_speed"]) * MS_TO_KMH,
                     "kers_energy_kj": energy.get(int(z), 0.0) / 1e3,
                     "kers_energy_pct": 100.0 * energy.get(int(z), 0.0) / problem.lap_energy})
    out = pd.DataFrame(rows)
    out.attrs["lap_time_s"] = result.lap_time
    out.attrs["lap_time_no_kers_s"] = result.lap_time_no_kers
    return out


def fco_grid(car: Car, track: Track, kers=DEFAULT_KERS, rules=DEFAULT_RULES,
             energy_steps=FCO_GRID_STEPS, power_levels: int = FCO_DEFAULTS.power_levels,
             progress=None) -> pd.DataFrame:
    """FCO accuracy against runtime for several state-grid steps (the paper's Fig. 8).

    One FCO run per step with the FCO's other defaults; the error is against
    the finest step.

    Parameters
    ----------
    car, track : Car, Track
    kers, rules : str or loaded objects
    energy_steps : iterable of float
        State-grid steps ΔE [J]; repeated steps are run once.
    power_levels : int
        KERS force levels per segment.
    progress : callable, optional
        ``progress(done, total)``, called after each run.

    Returns
    -------
    DataFrame
        One row per step, coarsest first: ``energy_step_kj``, ``state_levels``,
        ``states_evaluated``, ``fuel_fco_kg``, ``fuel_no_kers_kg``, ``saving_pct``,
        ``runtime_s`` [s], and against the finest step ``fuel_error_g``,
        ``fuel_error_pct`` and ``saving_error_pts``.
    """
    steps = sorted(set(float(s) for s in energy_steps), reverse=True)
    rows = []
    for i, step in enumerate(steps, start=1):
        r = FCOProblem(car, track, kers=kers, rules=rules, energy_step=step,
                       power_levels=power_levels).solve().raise_if_infeasible()
        rows.append({"energy_step_kj": step / 1e3, "state_levels": int(r.levels),
                     "states_evaluated": int(r.evaluated), "fuel_fco_kg": r.fuel_fco,
                     "fuel_no_kers_kg": r.fuel_no_kers, "saving_pct": r.saving_pct,
                     "runtime_s": r.runtime})
        if progress is not None:
            progress(i, len(steps))
    table = pd.DataFrame(rows)
    ref = float(table["fuel_fco_kg"].iloc[-1])
    ref_saving = float(table["saving_pct"].iloc[-1])
    table["fuel_error_g"] = (table["fuel_fco_kg"] - ref) * 1e3
    table["fuel_error_pct"] = (table["fuel_fco_kg"] - ref) / ref * 100.0
    table["saving_error_pts"] = table["saving_pct"] - ref_saving
    return table
