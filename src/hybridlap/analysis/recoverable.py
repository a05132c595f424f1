"""Braking energy per lap that a KERS could recover (SAE 2008-01-2964, "Basic calculations").

The paper argues from the braking energy of a lap: the 2009 rules allowed
400 kJ released per lap at 60 kW, and a KERS can only recover, in each
braking zone, what the tyres brake beyond engine braking and no more than its
power limit. :func:`recoverable_energy` books, over the braking segments of a
simulated lap (one without KERS deployment, so that its braking is what the
car's grip dictates),

* the braking energy at the tyres ``Σ F_b ds`` (no power limit),
* the engine-braking energy ``Σ F_e ds``,
* the energy a KERS recovers at the wheels, and into its store,

where the KERS is the lap kernel's own energy model
(:func:`hybridlap.models.kers.harvest`, through
:func:`hybridlap.solver.channels.harvest_channels`): either an ideal machine
that takes ``min(P_limit / v, F_b − F_e)`` in every braking segment (entered
at speed v, with a store that never fills and a given efficiency), or a real
KERS layout under its rules.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..exceptions import ConfigError, input_error
from ..kers.pack import KersArrays
from ..solver.channels import harvest_channels
from ..solver.records import (MODE_BRAKING, POSITION_GEARBOX_OUTPUT, STORE_SUPERCAPACITOR,
                              KersRecord, RulesRecord, kers_buffers)
from ..units import MS_TO_KMH

__all__ = ["RecoverableEnergy", "recoverable_energy", "ideal_kers", "ZONE_COLUMNS"]

log = logging.getLogger("hybridlap")

ZONE_COLUMNS = ["zone", "start_distance_m", "end_distance_m", "entry_speed_kmh",
                "exit_speed_kmh", "duration_s", "peak_brake_power_kw", "braking_energy_kj",
                "engine_braking_energy_kj", "recoverable_energy_kj"]
"""Columns of :attr:`RecoverableEnergy.zones`."""


@dataclass
class RecoverableEnergy:
    """The braking energy of one lap and what a KERS could take of it.

    Attributes
    ----------
    track : str
    length : float
        Lap length [m].
    lap_time : float
        [s].
    power_limit : float
        KERS power limit at the wheels [W].
    efficiency : float or None
        Wheels-to-store efficiency used for ``recoverable_store`` [-].
    braking_energy : float
        Tyre braking energy per lap, Σ F_b ds [J].
    engine_braking_energy : float
        Σ F_e ds [J].
    recoverable_wheels : float
        What the KERS recovers at the wheels [J]; for the ideal KERS
        Σ min(P_limit / v, F_b − F_e) ds.
    recoverable_store : float or None
        What reaches the store [J]: ``efficiency · recoverable_wheels`` for the
        ideal KERS when an efficiency is given, the store's gain for a real one.
    braking_time : float
        Time spent braking [s].
    zones : DataFrame
        One row per braking zone, see :data:`ZONE_COLUMNS`.
    """

    track: str
    length: float
    lap_time: float
    power_limit: float
    efficiency: float | None
    braking_energy: float
    engine_braking_energy: float
    recoverable_wheels: float
    recoverable_store: float | None
    braking_time: float
    zones: pd.DataFrame = field(repr=False)

    def summary(self) -> dict:
        """The headline figures in kJ, km and s."""
        return {
            "track": self.track,
            "length_km": round(self.length / 1e3, 4),
            "lap_time_s": round(self.lap_time, 4),
            "braking_zones": int(len(self.zones)),
            "braking_time_s": round(self.braking_time, 4),
            "braking_energy_kj": round(self.braking_energy / 1e3, 3),
            "engine_braking_energy_kj": round(self.engine_braking_energy / 1e3, 3),
            "power_limit_kw": round(self.power_limit / 1e3, 3),
            "recoverable_wheels_kj": round(self.recoverable_wheels / 1e3, 3),
            "recoverable_store_kj": (None if self.recoverable_store is None
                                     else round(self.recoverable_store / 1e3, 3)),
            "harvest_efficiency": self.efficiency,
        }


def ideal_kers(power_limit_w: float, efficiency: float = 1.0) -> KersArrays:
    """An ideal KERS for the recoverable-energy bound: no machine limit, a store that
    never fills and has no loss, efficiency ``efficiency`` [-] from the wheels into the
    store, the power limit ``power_limit_w`` [W] at the wheels and no per-lap limit."""
    rules = RulesRecord(power_limit=float(power_limit_w), power_at_motor=False,
                        release_limit=math.inf, release_at_store=False,
                        recovery_limit=math.inf, recovery_at_store=False,
                        cap_origin=0.0, cap_inverse_step=1.0, power_cap=np.full(2, math.inf),
                        power_limit_electrical=math.inf, electrical_to_mechanical=1.0,
                        motor_torque_limit=math.inf, rev_limit=math.inf, taper_origin=0.0,
                        taper_inverse_step=1.0, deployment_taper=np.full(2, math.inf),
                        overtake_taper=np.full(2, math.inf), overtake_extra_recovery=0.0,
                        fuel_limit_origin=0.0, fuel_limit_inverse_step=1.0,
                        fuel_mass_flow_limit=np.full(2, math.inf),
                        fuel_energy_flow_limit=np.full(2, math.inf), mguh_allowed=False,
                        mguh_to_mguk=False, minimum_mass=0.0, race_fuel=math.inf,
                        refuelling_allowed=True, straight_mode_allowed=False,
                        power_reduction_rate=math.inf, power_reduction_total=math.inf,
                        ers_power_floor=-math.inf, full_throttle_step=math.inf,
                        full_throttle_hold=0.0)
    record = KersRecord(
        store=STORE_SUPERCAPACITOR, position=POSITION_GEARBOX_OUTPUT, speed_ratio=1.0,
        max_power=math.inf, max_torque=math.inf, max_speed=math.inf, transmission_efficiency=1.0,
        capacitance=1.0, resistance=0.0, voltage_empty=0.0, voltage_per_energy=0.0,
        energy_max=math.inf, energy_min=0.0,
        flywheel_inertia=0.0, spin_loss_torque=0.0, spin_loss_per_speed=0.0, cvt_ratio_min=0.0,
        cvt_ratio_max=0.0, efficiency_origin=0.0, efficiency_inverse_step=1.0,
        efficiency=np.full(2, float(efficiency)),
        skip_saturated=False, harvest_spare=False, rules=rules)
    return KersArrays(record, 0.0, math.inf)


def recoverable_energy(lap, power_limit_w: float | None = None, efficiency: float | None = None,
                       kers=None, rules=None, initial_soc: float = 0.0) -> RecoverableEnergy:
    """Energy per lap that a KERS could recover over the braking segments of ``lap``.

    With ``power_limit_w``: an ideal KERS at that power limit at the wheels
    (:func:`ideal_kers`), whose recovery is ``Σ min(P_limit / v, room) ds``
    with v each segment's entry speed and room what the braking-system model
    leaves the harvest on the rear axle
    (:func:`hybridlap.models.kers.braking_split`). With ``kers`` (and ``rules``): that
    layout, fitted to ``lap``'s car, from ``initial_soc``, with its machine,
    store and rule limits. Both run the lap kernel's harvest
    (:func:`hybridlap.solver.channels.harvest_channels`).

    Parameters
    ----------
    lap : hybridlap.LapResult
        A simulated lap, normally without KERS (its braking channels are then
        those of the car at its grip limit).
    power_limit_w : float, optional
        KERS harvesting power limit at the wheels [W], > 0 (``inf`` for none).
    efficiency : float, optional
        Wheels-to-store efficiency in (0, 1] of the ideal KERS (see
        :func:`hybridlap.analysis.power_flows.harvest_efficiency`); gives
        ``recoverable_store``.
    kers, rules : str, path or loaded objects, optional
        A real KERS layout and rule set instead of the ideal KERS.
    initial_soc : float
        The real KERS's state of charge at the start of the lap [-].

    Returns
    -------
    RecoverableEnergy
    """
    from ..kers import load_kers, load_rules, pack_kers
    from ..solver.lap import lap_buffers_of

    if kers is None:
        if power_limit_w is None or not (power_limit_w > 0.0) or math.isnan(power_limit_w):
            raise input_error(ConfigError, "recoverable_energy", "power_limit_w", power_limit_w,
                              "must be > 0")
        if efficiency is not None and not (0.0 < efficiency <= 1.0):
            raise input_error(ConfigError, "recoverable_energy", "efficiency", efficiency,
                              "must be in (0, 1]")
        unit = ideal_kers(power_limit_w, 1.0 if efficiency is None else efficiency)
        limit = float(power_limit_w)
    else:
        layout = load_kers(kers) if isinstance(kers, (str, Path)) else kers
        rule_set = load_rules("fia-2009" if rules is None else rules) if (
            rules is None or isinstance(rules, (str, Path))) else rules
        unit = pack_kers(layout, rule_set, lap.car, initial_soc)
        limit = float(unit.record.rules.power_limit)
    a = lap.arrays
    n = lap.track.n_segments
    ds = float(lap.track.step)
    car = a.car
    out = kers_buffers(n)
    end = harvest_channels(lap.track.kernel_record, car, unit.record, lap_buffers_of(a),
                           unit.initial_state(), out)
    dt = np.asarray(a.dt, dtype=float)
    braking = np.asarray(a.mode) == MODE_BRAKING
    fb = np.where(braking, np.maximum(-np.asarray(a.force, dtype=float), 0.0), 0.0)
    fe = np.where(braking, out.engine_brake_force, 0.0)
    pb = fb * (ds / dt)
    e_brake = fb * ds
    e_engine = fe * ds
    e_rec = np.maximum(-out.kers_force, 0.0) * ds
    gained = np.diff(out.store_energy)

    rows = []
    bz = lap.zones[lap.zones["kind"] == "braking"].reset_index(drop=True)
    for k, z in enumerate(bz.itertuples(index=False), start=1):
        s, e = int(z.start_index), int(z.end_index)
        idx = np.arange(s, e) if e > s else np.concatenate((np.arange(s, n), np.arange(0, e)))
        rows.append({
            "zone": k,
            "start_distance_m": float(z.start_distance),
            "end_distance_m": float(z.end_distance),
            "entry_speed_kmh": float(z.entry_speed) * MS_TO_KMH,
            "exit_speed_kmh": float(z.exit_speed) * MS_TO_KMH,
            "duration_s": float(dt[idx].sum()),
            "peak_brake_power_kw": float(pb[idx].max() / 1e3) if idx.size else 0.0,
            "braking_energy_kj": float(e_brake[idx].sum() / 1e3),
            "engine_braking_energy_kj": float(e_engine[idx].sum() / 1e3),
            "recoverable_energy_kj": float(e_rec[idx].sum() / 1e3),
        })
    zones = pd.DataFrame(rows, columns=ZONE_COLUMNS)
    rec = float(e_rec.sum())
    stored = float(end.energy - unit.initial_energy) if kers is not None else (
        None if efficiency is None else float(np.sum(gained[braking])))
    result = RecoverableEnergy(
        track=lap.track.name, length=float(lap.track.length), lap_time=float(lap.lap_time),
        power_limit=limit, efficiency=efficiency,
        braking_energy=float(e_brake.sum()), engine_braking_energy=float(e_engine.sum()),
        recoverable_wheels=rec, recoverable_store=stored,
        braking_time=float(dt[braking].sum()), zones=zones)
    log.debug("%s: braking %.1f kJ, recoverable %.1f kJ at %.0f kW", result.track,
              result.braking_energy / 1e3, rec / 1e3, limit / 1e3)
    return result
