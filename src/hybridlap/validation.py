"""The one validation layer: physical ranges of every input, size ceilings, strict numbers.

Every number that reaches hybridlap, from a TOML file (car, KERS layout, rules,
race settings, track), a CSV file (track, profile, plan, telemetry), a command-line
option, a ``--set`` value or an API argument, passes the same three checks:

1. **Strict type.** A number must be a number: the text ``'605'``, ``true`` or a list
   where one number belongs is an error (:func:`check_value`); CSV cells are read by
   :func:`parse_number`, which accepts only plain decimal numbers (no ``1_000``, no
   ``0x10``, no ``nan``).
2. **Finite.** NaN and ±inf are errors, except in the few fields whose range says
   ``inf`` means "no limit" (the rules' ``release_limit_kj``, ``recovery_limit_kj``,
   ``store_window_kj``, ``motor_torque_limit_nm``, ``rev_limit_rpm`` and
   ``power_reduction.full_throttle_step_kw``).
3. **A documented physical range** (:data:`RANGES` for the parameter files,
   :data:`OPTION_RANGES` for options and API arguments). Outside it the error is one
   line naming the file, the field, the value and the range, for example::

       car.toml: mass.car_with_driver_kg: 1000000000.0: outside the range 300 to 1500 kg
       (a single-seater with its driver; the 2009 minimum is 605 kg)

The ranges are wide: they keep out what no racing car can be (a 1 kg car, a 90°
bank, a μ of 0.01 or 10 times a 2009 car's downforce), not what a team might try.
What passes them can still be implausible as a whole; :mod:`hybridlap.plausibility`
flags a lap whose results leave an envelope.

**Size ceilings** (:data:`CEILINGS`): the size of every array hybridlap allocates from
an input (segments of a lap, points of a CSV file, the FCO's and the race's DP grids,
the LTO's energy levels, the brute forces' counts) is estimated before the allocation;
over its ceiling the request is refused with a one-line error that says what to change
(:func:`check_size`).

Adding a field
--------------
A new numeric field of a parameter model (a subclass of
:class:`hybridlap.config.StrictModel`) needs a row in :data:`RANGES` under its model's
class name: ``"field_name": Range(low, high, "unit", "why, with a source")``. The test
``tests/test_validation.py::test_every_numeric_field_has_a_range`` names any field
without one, and ``docs/ranges.md`` (written by ``python -m hybridlap.validation``,
checked by the tests) lists them all. List fields take the range of each element.
"""

from __future__ import annotations

import math
import numbers
import re
from dataclasses import dataclass, replace

from .exceptions import ConfigError, HybridlapInputError, input_error

__all__ = ["Range", "RANGES", "OPTION_RANGES", "FISK", "Ceiling", "CEILINGS", "check_value",
           "check_option", "check_size", "parse_number", "number_problem", "range_problem",
           "ranges_markdown", "MODEL_ALIASES"]


@dataclass(frozen=True)
class Range:
    """The physical range of one input.

    Attributes
    ----------
    low, high : float
        The bounds, in the input's own unit (the unit of its key: ``_kg``, ``_kmh``...).
    unit : str
        That unit, for the message ("" for a pure number).
    why : str
        What the range rests on, in a few words (shown in the error).
    low_open, high_open : bool
        The bound itself is outside (``>`` instead of ``>=``).
    infinite : bool
        ``+inf`` is accepted and means "no limit".
    integer : bool
        The value must be a whole number (an ``int`` in TOML).
    """

    low: float
    high: float
    unit: str = ""
    why: str = ""
    low_open: bool = False
    high_open: bool = False
    infinite: bool = False
    integer: bool = False

    def describe(self) -> str:
        """``300 to 1500 kg``, ``> 0 to 1``."""
        lo = f"{'> ' if self.low_open else ''}{self.low:g}"
        hi = f"{'< ' if self.high_open else ''}{self.high:g}"
        unit = f" {self.unit}" if self.unit else ""
        return f"{lo} to {hi}{unit}" + (" (or inf: no limit)" if self.infinite else "")

    def contains(self, value: float) -> bool:
        if self.infinite and value == math.inf:
            return True
        above = value > self.low if self.low_open else value >= self.low
        below = value < self.high if self.high_open else value <= self.high
        return above and below


def _r(low, high, unit="", why="", **kw) -> Range:
    return Range(float(low), float(high), unit, why, **kw)


# --------------------------------------------------------------------------- the ranges
MU = _r(0.3, 4.0, "", "tyre friction coefficient: 0.3 (wet, worn) to 4 (a dragster's ~3, "
        "with room for studies that scale the f1-2009 slicks' ~1.9 by 1.6)")
EFFICIENCY = _r(0.5, 1.0, "", "a machine or transmission efficiency", low_open=False)
SOC = _r(0.0, 1.0, "", "state of charge: empty 0 to full 1")
RPM_TABLE = _r(0.0, 30000.0, "rpm", "engine speeds of racing engines (F1 2009: 18,000 rpm)")
PROBABILITY = _r(0.0, 1.0, "", "a probability")
AERO_BALANCE = _r(0.2, 0.8, "", "share of the downforce on the front axle")
AERO_SPEED = _r(0, 500, "km/h", "speeds of the aero table")
LIFT_AREA = _r(-1.0, 12.0, "m2", "downforce area Cl*A: F1 2009 ~4.4 m2, a 2017-2021 car ~5.5 m2 "
               "(Toet, Aeronautical Journal 117, 2013), f1-2026 up to 8.1; < 0 lifts")
DRAG_AREA = _r(0.0, 3.0, "m2", "drag area Cd*A: F1 0.8-1.6 m2; 0 for closed-form checks")
FUEL_LHV = _r(15.0, 60.0, "MJ/kg", "fuels from methanol (20) to hydrogen-rich blends; "
              "petrol 43-44")
ENGINE_RPM_LIMIT = _r(3000, 25000, "rpm", "racing engines rev to 18,000-20,000 rpm")
SEASON = _r(1950, 2100, "", "an F1 season: the championship began in 1950; the built-in "
            "rule sets reach 2030", integer=True)
FISK_C = _r(1.0, 100.0, "", "shape c of the pit-stop draw: > 1 for a finite mean "
            "(Heilmeier et al.'s fit: 2.414); at 100 the draw is almost constant",
            low_open=True)
FISK_LOC = _r(-60.0, 60.0, "s", "location of the pit-stop draw (Heilmeier et al.'s fit: "
              "-0.153 s)", low_open=True, high_open=True)
FISK_SCALE = _r(0.0, 60.0, "s", "scale of the pit-stop draw (Heilmeier et al.'s fit: 0.737 s)",
                low_open=True, high_open=True)
FISK = (FISK_C, FISK_LOC, FISK_SCALE)
"""The ranges of the elements [c, loc, scale] of ``MonteCarloSettings.pit_stop_fisk``."""

RANGES: dict[str, dict[str, Range]] = {
    # ---------------------------------------------------------------- car (vehicle/model.py)
    "Mass": {
        "car_with_driver_kg": _r(300, 1500, "kg", "a single-seater with its driver; the 2009 "
                                 "minimum is 605 kg (FIA TR 2009 art. 4.1)"),
        "fuel_kg": _r(0, 300, "kg", "fuel on board: up to a 1980s 220 l tank"),
        "fuel_tank_kg": _r(1, 300, "kg", "tank capacity: up to a 1980s 220 l tank"),
        "ballast_kg": _r(0, 300, "kg", "ballast, below the car's own mass"),
    },
    "Geometry": {
        "wheelbase_m": _r(1.5, 5.0, "m", "single-seater wheelbases are 2.5-3.7 m"),
        "cg_height_m": _r(0.1, 1.5, "m", "centre of gravity above the ground; ~0.3 m in F1"),
        "front_weight_fraction": _r(0.2, 0.8, "", "static weight on the front axle"),
        "wheel_radius_m": _r(0.2, 0.6, "m", "rolling radius; F1 tyres 0.33 m"),
        "track_front_m": _r(1.0, 3.5, "m", "track width; F1 cars are at most 1.8-2.0 m wide, "
                             "studies of load transfer go to 3 m"),
        "track_rear_m": _r(1.0, 3.5, "m", "track width; F1 cars are at most 1.8-2.0 m wide, "
                            "studies of load transfer go to 3 m"),
        "roll_stiffness_front": _r(0.1, 0.9, "", "front share of the lateral load transfer"),
    },
    "Aero": {
        "air_density_kgm3": _r(0.7, 1.4, "kg/m3", "air at the circuits: Mexico City's "
                               "2,240 m ~0.95, sea level in the cold ~1.3 (ISO 2533)"),
        "front_balance": AERO_BALANCE,
        "speed_kmh": AERO_SPEED,
        "lift_area_m2": LIFT_AREA,
        "drag_area_m2": DRAG_AREA,
    },
    "StraightModeAero": {       # [aero.straight_mode]: the 2026 low-drag set, as [aero]
        "front_balance": AERO_BALANCE,
        "speed_kmh": AERO_SPEED,
        "lift_area_m2": LIFT_AREA,
        "drag_area_m2": DRAG_AREA,
        "switch_time_s": _r(0.0, 1.0, "s", "time the wings take to change mode: the DRS "
                            "flap's at most 0.4 s (TR 2025 art. 3.10.10(g)); f1-2026 0.4 s"),
    },
    "Tyre": {
        "mu_lateral": MU, "mu_traction": MU, "mu_braking": MU,
        "load_sensitivity": _r(-0.5, 0.2, "", "change of mu per nominal load; racing tyres "
                               "lose grip with load, ~-0.1 (Milliken & Milliken 1995 ch. 2)"),
        "nominal_load_n": _r(500, 20000, "N", "per tyre, about its static load"),
        "rolling_f0": _r(0.0, 0.05, "", "rolling resistance coefficient f0 of Eq. (2); "
                         "radial tyres ~0.01 (Wong 2008 sec. 1.2)"),
        "rolling_k_s2m2": _r(0.0, 1e-4, "s2/m2", "speed term K of Eq. (2)"),
    },
    "Inertia": {
        "wheels_kgm2": _r(0.0, 20.0, "kg m2", "four wheels with tyres and discs (~1 kg m2 each)"),
        "driveline_kgm2": _r(0.0, 2.0, "kg m2", "differential and shafts"),
        "engine_kgm2": _r(0.0, 2.0, "kg m2", "crank, flywheel and clutch"),
    },
    "WillansFuelMap": {
        "indicated_efficiency": _r(0.1, 0.6, "", "indicated efficiency of a combustion engine "
                                   "(Heywood 1988 ch. 5)"),
        "friction_torque_nm": _r(0.0, 300.0, "N m", "friction torque at rest"),
        "friction_torque_per_krpm_nm": _r(0.0, 30.0, "N m", "friction torque per 1000 rpm"),
        "lower_heating_value_mjkg": FUEL_LHV,
        "overrun_fuel_flow_gs": _r(0.0, 20.0, "g/s", "fuel flow on the overrun"),
    },
    "FlowTableFuelMap": {
        "speed_rpm": _r(0.0, 30000.0, "rpm", "engine speeds of the fuel map"),
        "torque_nm": _r(0.0, 2000.0, "N m", "brake torques of the fuel map"),
        "fuel_flow_gs": _r(0.0, 1000.0, "g/s", "fuel flow: a 2009 V8 burns ~45 g/s at full "
                          "load; fuel-map studies scale it up to ~5 times"),
        "overrun_fuel_flow_gs": _r(0.0, 20.0, "g/s", "fuel flow on the overrun"),
    },
    "Engine": {
        "rev_limit_rpm": ENGINE_RPM_LIMIT,
        "launch_rpm": _r(500, 25000, "rpm", "clutch-slip launch speed"),
        "speed_rpm": RPM_TABLE,
        "full_load_torque_nm": _r(0.0, 2000.0, "N m", "engine torque: an F1 V8 ~300 N m"),
        "braking_torque_nm": _r(0.0, 500.0, "N m", "engine-braking torque (a magnitude)"),
        "fuel_lower_heating_value_mjkg": replace(
            FUEL_LHV, why="the fuel's, as the fuel map's lower_heating_value_mjkg: "
            "methanol 20, petrol 43-44 (f1-2019, f1-2026: 43)"),
    },
    "Gearbox": {
        "ratios": _r(0.1, 20.0, "", "gear ratios (f1-2026's top gear 0.2)"),
        "final_drive": _r(1.0, 10.0, "", "final drive ratio"),
        "efficiency": EFFICIENCY,
        "shift_time_s": _r(0.0, 0.5, "s", "torque interruption of a shift: seamless 0-0.03 s, "
                           "a manual 0.2-0.5 s"),
        "upshift_rpm": _r(1000, 25000, "rpm", "engine speed of an upshift"),
        "downshift_rpm": _r(0, 25000, "rpm", "engine speed of a downshift (near 0: never, as test cars do)"),
    },
    "Brakes": {
        "balance_front": _r(0.3, 0.85, "", "front share of the friction brakes"),
        "kers_balance_shift": _r(0.0, 0.25, "", "forward shift of the balance with KERS"),
        "max_torque_front_nm": _r(300, 10000, "N m", "brake torque per front wheel; F1 ~3-4 kN m"),
        "max_torque_rear_nm": _r(300, 10000, "N m", "brake torque per rear wheel"),
        "disc_effective_radius_front_m": _r(0.05, 0.3, "m", "pad centre radius; F1 discs are "
                                            "at most 278 mm across"),
        "disc_effective_radius_rear_m": _r(0.05, 0.3, "m", "pad centre radius"),
        "pad_friction": _r(0.1, 1.0, "", "pad friction coefficient: carbon 0.5-0.6"),
        "piston_area_front_m2": _r(1e-4, 2e-2, "m2", "caliper piston area, one side"),
        "piston_area_rear_m2": _r(1e-4, 2e-2, "m2", "caliper piston area, one side"),
    },
    "Mguh": {
        "harvest_share": _r(0.0, 0.5, "", "MGU-H electrical power over the engine's brake "
                            "power: f1-2019 0.08 (44 kW of 549 kW); a 46 % engine loses 1.17 "
                            "times its brake power, about half of it in the exhaust, whose "
                            "turbine drives the compressor too"),
        "max_power_kw": _r(1, 1000, "kW", "MGU-H machine rating, not limited by the rules "
                           "(f1-2019: 90 kW); as the MGU-K's machine power"),
        "max_speed_rpm": _r(10000, 300000, "rpm", "turbocharger shaft speed: 125,000 rpm at "
                            "most in 2014-2025 (TR 2014 art. 5.1); small road turbochargers "
                            "reach ~250,000 rpm"),
    },
    # ---------------------------------------------------------------- KERS (kers/model.py)
    "SpeedPowerCap": {
        "speed_kmh": _r(0, 500, "km/h", "speeds of the power cap"),
        "power_kw": _r(0, 10000, "kW", "propulsion power cap; a value far above the "
                       "machine's rating (fia-2026's 7,100 kW) caps nothing"),
    },
    "Rules": {
        "power_limit_kw": _r(1, 1000, "kW", "KERS/ERS power: 60 kW in 2009, 120 kW MGU-K in "
                             "2014, 350 kW in 2026"),
        "release_limit_kj": _r(1, 50000, "kJ", "energy released per lap: 400 kJ in 2009, "
                               "4 MJ in 2014, none (inf) in 2026", infinite=True),
        "recovery_limit_kj": _r(1, 50000, "kJ", "energy recovered per lap", infinite=True),
        "store_window_kj": _r(1, 50000, "kJ", "store state-of-charge window", infinite=True),
        "motor_torque_limit_nm": _r(1, 10000, "N m", "the rules' MGU-K torque limit (inf: none)",
                                    infinite=True),
        "electrical_to_mechanical": _r(0.5, 1.0, "", "the rules' fixed factor from the ERS-K's "
                                       "electrical to its mechanical power, an efficiency: "
                                       "0.97 in 2026 (C5.2.21)"),
        "overtake_extra_recovery_kj": _r(0, 50000, "kJ", "recovery allowed on top with "
                                         "Overtake: 500 kJ in 2026; as recovery_limit_kj"),
        "rev_limit_rpm": replace(ENGINE_RPM_LIMIT, why="the rules' engine speed limit: "
                                 "18,000 rpm in 2009, 15,000 rpm from 2014 (inf: none)",
                                 infinite=True),
        "race_fuel_kg": _r(1, 300, "kg", "fuel a race may use: 100-110 kg in 2014-2025 (FIA "
                           "SR); as Mass.fuel_tank_kg (each season of a table too)"),
        "minimum_mass_kg": _r(300, 1500, "kg", "car with driver, without fuel: 605 kg (2009) "
                              "to 800 kg (2025); as Mass.car_with_driver_kg (each season too)"),
        "season": SEASON,
        "seasons": SEASON,
    },
    "FuelMassFlowLimit": {      # [fuel_mass_flow_limit]: slope * rpm + offset, at most max
        "max_kgh": _r(1, 1000, "kg/h", "fuel mass flow limit: 100 kg/h in 2014-2025 (FIA TR, "
                      "fia-2014.toml); a 2009 V8 burns ~160 kg/h (45 g/s) at full load"),
        "below_rpm": _r(1000, 25000, "rpm", "engine speed from which the maximum holds: "
                        "10,500 rpm in 2014-2026; within a racing engine's speeds"),
        "slope_kgh_per_rpm": _r(0, 0.1, "kg/h/rpm", "rise of the limit with engine speed: "
                                "0.009 in 2014-2025 (the 100 kg/h at 10,500 rpm); 0.1 "
                                "reaches 1000 kg/h by 10,000 rpm"),
        "offset_kgh": _r(0, 1000, "kg/h", "the limit at 0 rpm: 5.5 kg/h in 2014-2025; > 0 so "
                         "that the engine can idle", low_open=True),
    },
    "FuelEnergyFlowLimit": {    # [fuel_energy_flow_limit]: the same in fuel energy
        "max_mjh": _r(40, 45000, "MJ/h", "fuel energy flow limit: 3000 MJ/h in 2026 (C5.2.3), "
                      "~70 kg/h of 43 MJ/kg fuel; the mass flow range times petrol's 43 MJ/kg"),
        "below_rpm": _r(1000, 25000, "rpm", "engine speed from which the maximum holds: "
                        "10,500 rpm in 2014-2026; within a racing engine's speeds"),
        "slope_mjh_per_rpm": _r(0, 5, "MJ/h/rpm", "rise of the limit with engine speed: 0.27 "
                                "in 2026 (C5.2.4); the mass flow's 0.1 times 43 MJ/kg, "
                                "rounded up"),
        "offset_mjh": _r(0, 45000, "MJ/h", "the limit at 0 rpm: 165 MJ/h in 2026; > 0 so that "
                         "the engine can idle", low_open=True),
    },
    "StraightModeRule": {       # [straight_mode]: the zones of a circuit without its own
        "zone_max_curvature_1pm": _r(0, 0.02, "1/m", "curvature up to which a stretch counts "
                                     "as straight: fia-2026 0.0025 (radius 400 m); 0.02 is a "
                                     "50 m radius, a corner", low_open=True),
        "zone_min_length_m": _r(10, 5000, "m", "shortest zone: fia-2026 250 m; the longest "
                                "straights of the calendar are ~2.2 km (Baku)"),
    },
    "PowerReductionLimits": {   # [power_reduction]: 2026 C5.12, an option
        "rate_kw_per_s": _r(1, 10000, "kW/s", "fastest fall of the power demand: 50-100 kW/s "
                            "(C5.12.6); 10,000 kW/s takes 350 kW away in 35 ms"),
        "total_kw": _r(1, 2000, "kW", "largest total reduction: 600 kW (C5.12.6); a whole 2026 "
                       "power unit (~400 kW engine and 350 kW ERS-K) is under 1000 kW"),
        "ers_power_floor_kw": _r(-1000, 0, "kW", "lowest ERS-K electrical power while "
                                 "reducing: -250 kW (C5.12.6); the rules' power limits are at "
                                 "most 1000 kW"),
        "full_throttle_step_kw": _r(1, 2000, "kW", "largest reduction at the start of full "
                                    "throttle: 150 kW (C5.12.4), as total_kw (inf: none)",
                                    infinite=True),
        "full_throttle_hold_s": _r(0, 10, "s", "how long that step is held: 1 s (C5.12.4)"),
    },
    "EfficiencyMap": {
        "speed_rpm": _r(0, 200000, "rpm", "motor speeds of the efficiency map"),
        "efficiency": _r(0.3, 1.0, "", "motor-generator efficiency"),
    },
    "Motor": {
        "count": _r(1, 4, "", "motor-generators (one per driven wheel at most)", integer=True),
        "speed_ratio": _r(0.1, 50.0, "", "motor speed over its shaft's (engine, wheel)"),
        "max_power_kw": _r(1, 1000, "kW", "machine power"),
        "max_torque_nm": _r(1, 2000, "N m", "machine torque"),
        "max_speed_rpm": _r(1000, 200000, "rpm", "machine speed"),
        "rotor_inertia_kgm2": _r(0.0, 1.0, "kg m2", "rotor inertia (a 60 kW rotor ~0.003)"),
        "efficiency": EFFICIENCY,
        "transmission_efficiency": EFFICIENCY,
    },
    "Controller": {"efficiency": EFFICIENCY},
    "Supercapacitor": {
        "capacitance_f": _r(0.01, 1000, "F", "capacitance of the pack (a 500 kJ pack at "
                            "600 V: 3.7 F)"),
        "voltage_max_v": _r(10, 2000, "V", "pack voltage"),
        "voltage_min_v": _r(1, 2000, "V", "pack voltage at the bottom of the window"),
        "internal_resistance_ohm": _r(0.0, 10.0, "ohm", "internal resistance"),
        "initial_soc": SOC,
    },
    "Battery": {
        "usable_energy_kj": _r(10, 200000, "kJ", "usable window: the 2014-2026 ES 4 MJ (sized "
                               "to the rules' window); a Formula E pack's ~50 kWh is 180 MJ"),
        "open_circuit_voltage_full_v": _r(10, 2000, "V", "pack voltage, full: mguk-2019 800 V, "
                                          "mguk-2026 900 V (~200-225 cells of 4 V); as the "
                                          "supercapacitor's"),
        "open_circuit_voltage_empty_v": _r(10, 2000, "V", "pack voltage at the bottom of the "
                                           "window: 700-790 V (3.5 V a cell)"),
        "internal_resistance_ohm": _r(0.0, 1.0, "ohm", "internal resistance: 0.05-0.10 ohm "
                                      "(~0.5 mohm a cell); at 1 ohm a 120 kW, 800 V pack "
                                      "loses ~20 % (I^2 R, I = 150 A)"),
        "initial_soc": SOC,
    },
    "ElectricLayout": {
        "added_mass_kg": _r(0, 200, "kg", "mass of the KERS (2009 units 25-35 kg)"),
    },
    "Flywheel": {
        "inertia_kgm2": _r(1e-4, 1.0, "kg m2", "flywheel inertia (Flybrid: 0.026)"),
        "max_speed_rpm": _r(1000, 200000, "rpm", "flywheel speed (Flybrid: 64,500 rpm)"),
        "min_speed_rpm": _r(0, 200000, "rpm", "flywheel speed at the bottom of the window"),
        "spin_loss_torque_nm": _r(0.0, 5.0, "N m", "bearing drag"),
        "spin_loss_torque_per_rads": _r(0.0, 1e-2, "N m s", "windage per rad/s"),
        "initial_soc": SOC,
    },
    "Cvt": {
        "ratio_min": _r(0.05, 20, "", "CVT ratio"),
        "ratio_max": _r(0.05, 20, "", "CVT ratio"),
        "gear_ratio": _r(0.1, 50, "", "fixed step-up to the CVT"),
        "efficiency": EFFICIENCY,
        "max_power_kw": _r(1, 1000, "kW", "CVT power"),
        "driveline_inertia_kgm2": _r(0.0, 1.0, "kg m2", "gears and variator discs"),
    },
    "FlywheelLayout": {
        "added_mass_kg": _r(0, 200, "kg", "mass of the KERS (Flybrid: 25 kg)"),
    },
    # ---------------------------------------------------------------- race (race/settings.py)
    "TyreCompound": {
        "offset_s": _r(-5.0, 30.0, "s", "lap time of a compound from new against the "
                       "reference: a few seconds either way"),
        "degradation_s_per_lap": _r(0.0, 5.0, "s", "lap time lost per lap of tyre age"),
        "degradation_s_per_lap2": _r(0.0, 1.0, "s", "lap time lost per lap of age squared"),
        "max_laps": _r(1, 500, "", "a compound's life in laps", integer=True),
    },
    "RaceSettings": {
        "laps": _r(1, 500, "", "race laps (the Indianapolis 500 has 200)", integer=True),
        "race_distance_km": _r(1, 2000, "km", "race distance (a Grand Prix: 305 km)"),
        "tank_kg": _r(1, 300, "kg", "fuel tank capacity"),
        "min_fuel_kg": _r(0, 50, "kg", "fuel left at every lap's end"),
        "refuel_rate_l_s": _r(0.1, 50, "l/s", "refuelling rig flow (the FIA rig: 12.1 l/s)"),
        "fuel_density_kg_l": _r(0.6, 0.9, "kg/l", "fuel density (F1 petrol 0.72-0.775)"),
        "tyre_change_s": _r(0, 120, "s", "stationary time of a tyre change"),
        "stop_allowance_s": _r(0, 120, "s", "jacks and release"),
        "pit_speed_kmh": _r(20, 200, "km/h", "pit-lane speed limit (80-100 km/h)"),
    },
    "MonteCarloSettings": {     # [monte_carlo]; the defaults' sources: race/montecarlo_settings.py
        "sc_probability_start_lap": replace(PROBABILITY, why="P(an SC starts on lap 1): "
                                            "0.258 (Heilmeier et al., Appl. Sci. 10, 4229, "
                                            "2020)"),
        "sc_probability_racing_lap": replace(PROBABILITY, why="P(an SC starts on a later lap): "
                                             "0.0078 (Heilmeier et al. 2020)"),
        "sc_length_probabilities": replace(PROBABILITY, why="P(an SC lasts 1, 2, ... laps), "
                                           "each; they sum to 1"),
        "vsc_probability_start_lap": replace(PROBABILITY, why="P(a VSC starts on lap 1): "
                                             "0.0057"),
        "vsc_probability_racing_lap": replace(PROBABILITY, why="P(a VSC starts on a later "
                                              "lap): 0.0057"),
        "vsc_length_probabilities": replace(PROBABILITY, why="P(a VSC lasts 1, 2, ... laps), "
                                            "each; they sum to 1"),
        "sc_lap_factor": _r(1, 3, "", "slowest lap under the SC over the flying lap: 1.6 "
                            "(TUMFTM race-simulation, Catalunya 2019: ~+60 %); never faster "
                            "than green, 3 takes a 90 s lap to 4.5 min"),
        "vsc_lap_factor": _r(1, 3, "", "the same under a VSC: 1.4 (~+40 %)"),
        "sc_pit_loss_factor": _r(0, 1, "", "pit loss under the SC over green: 0.414 "
                                 "(Catalunya 2019); the field slows, so a stop costs less"),
        "vsc_pit_loss_factor": _r(0, 1, "", "pit loss under a VSC over green: 0.527"),
        "sc_fuel_factor": _r(0, 1, "", "fuel of a lap under the SC over a green lap's: 0.25"),
        "vsc_fuel_factor": _r(0, 1, "", "fuel of a lap under a VSC over a green lap's: 0.5"),
        "lap_time_sigma_s": _r(0, 10, "s", "standard deviation of a green lap's time: 0.625 s, "
                               "Heilmeier et al.'s average driver; 10 s is ~10 % of a lap"),
        "pit_stop_fisk": _r(-60, 100, "", "[c, loc s, scale s] of the pit-stop draw, each: c "
                            "> 1 to 100, loc -60 to 60 s, scale > 0 to 60 s (each checked "
                            "too); Heilmeier et al.'s fit 2.414, -0.153, 0.737"),
        "failure_probability": replace(PROBABILITY, why="P(the car fails in a race): 0.04-0.23 "
                                       "for 2014-2019 teams; 0 by default"),
        "sc_gap_s": _r(0, 5, "s", "gap per place behind the SC when it ends: 0.8 s (TUMFTM "
                       "race-simulation); the sporting rules' ten car lengths are ~1-1.5 s "
                       "at SC pace"),
        "react_within_laps": _r(0, 500, "", "laps before a planned stop within which the car "
                                "pits under the SC; at most a race's 500 laps", integer=True),
    },
    # ---------------------------------------------------------------- tracks (track/*.py)
    "TrackFile": {
        "start_heading_deg": _r(-360, 360, "deg", "heading of the first piece"),
        "width_m": _r(3, 60, "m", "track width (F1 circuits 12-15 m)"),
        "sector_ends_m": _r(0, 100000, "m", "sector end distances"),
    },
    "TrackPiece": {
        "length_m": _r(0.01, 100000, "m", "length of a piece"),
        "radius_m": _r(5, 100000, "m", "arc radius: the tightest F1 hairpins are ~10 m"),
        "angle_deg": _r(0, 3600, "deg", "turning angle of an arc", low_open=True),
        "gradient_pct": _r(-30, 30, "%", "road gradient: Eau Rouge is ~17 %"),
        "bank_deg": _r(-45, 45, "deg", "road bank: Daytona's is 31 deg"),
    },
    "PitLaneFile": {
        "entry_m": _r(0, 100000, "m", "lap distance of the pit entry", low_open=True),
        "exit_m": _r(0, 100000, "m", "lap distance of the pit exit", low_open=True),
        "length_m": _r(10, 5000, "m", "pit-lane length"),
        "speed_limit_kmh": _r(20, 200, "km/h", "pit-lane speed limit (80-100 km/h)"),
        "box_m": _r(0, 5000, "m", "distance from the pit entry to the box"),
    },
    "TrackCSV": {
        "x_m": _r(-1e6, 1e6, "m", "circuit coordinates"),
        "y_m": _r(-1e6, 1e6, "m", "circuit coordinates"),
        "w_tr_right_m": _r(0, 100, "m", "distance to the track edge"),
        "w_tr_left_m": _r(0, 100, "m", "distance to the track edge"),
        "distance_m": _r(0, 100000, "m", "distance along the lap"),
        "elevation_m": _r(-500, 9000, "m", "elevation"),
        "bank_deg": _r(-45, 45, "deg", "road bank: Daytona's is 31 deg"),
    },
    "Track": {
        "length": _r(100, 100000, "m", "lap length: the Nordschleife is 20.8 km, Le Mans 13.6 km"),
    },
    # ---------------------------------------------------------------- other files
    "PlanCSV": {
        "distance_m": _r(0, 100000, "m", "distance along the lap"),
        "power_kw": _r(-10000, 10000, "kW", "requested machine power, signed: > 0 deploys, "
                       "< 0 harvests (the rules and the machine cap it); inf / -inf: as much "
                       "as allowed"),
        "budget_kj": _r(0, 100000, "kJ", "a zone budget's energy at the rule's release point"),
    },
    "TelemetryCSV": {
        "distance": _r(0, 100000, "m", "distance along the lap"),
        "speed": _r(0, 150, "m/s", "measured speed (540 km/h)"),
        "throttle": _r(0, 1, "", "throttle 0-1 (Fast-F1: 0-100 %)"),
        "brake": _r(0, 1, "", "brake flag"),
        "gear": _r(0, 12, "", "gear"),
    },
}
"""The physical range of every numeric field of the parameter files, by model class name
and field name (the TOML key). List fields give each element's range."""

MODEL_ALIASES = {"AxleTyre": "Tyre"}
"""Models whose fields take the ranges of another model's (``[tyre.front]`` those of
``[tyre]``)."""

OPTION_RANGES: dict[str, Range] = {
    # lap and track options
    "step": _r(0.01, 100, "m", "segment length, at most a tenth of the lap too"),
    "smoothing": _r(0, 5, "m", "RMS tolerance of the spline fit; more cuts the corners"),
    "bridges": _r(0, 10, "", "places where the circuit crosses itself", integer=True),
    "initial_soc": SOC,
    "mass": _r(300, 2000, "kg", "total mass of the car with driver and fuel"),
    "telemetry_offset": _r(0, 5000, "m", "largest shift of the telemetry searched"),
    "mini_sectors": _r(1, 1000, "", "mini-sectors of a comparison", integer=True),
    # FCO (the CLI's kJ; the API's energy_step is in J)
    "energy_step": _r(0.05, 100, "kJ", "the FCO's state grid step"),
    "energy_step_j": _r(50, 1e5, "J", "the FCO's state grid step"),
    "power_levels": _r(2, 201, "", "the FCO's decision levels", integer=True),
    # LTO
    "zones": _r(1, 30, "", "zones of the brute force", integer=True),
    "energy_unit": _r(0, 100, "%", "share of the lap energy per brute-force step",
                      low_open=True),
    "energy_unit_share": _r(0, 1, "", "share of the lap energy per brute-force step",
                            low_open=True),
    "resolution": _r(0.05, 100, "kJ", "the LTO's energy grid"),
    "resolution_j": _r(50, 1e5, "J", "the LTO's energy grid"),
    "workers": _r(1, 256, "", "worker processes", integer=True),
    # race
    "laps": _r(1, 500, "", "race laps", integer=True),
    "stops": _r(0, 10, "", "pit stops searched", integer=True),
    "tank": _r(1, 300, "kg", "fuel tank capacity"),
    "min_fuel": _r(0, 50, "kg", "fuel left at every lap's end"),
    "pit_speed": _r(20, 200, "km/h", "pit-lane speed limit"),
    "reserve_step": _r(0.01, 10, "kg", "the race DP's fuel grid"),
}
"""The range of every numeric command-line option (named without ``--``, ``-`` as ``_``)
and of the API arguments of the same meaning."""


@dataclass(frozen=True)
class Ceiling:
    """A size ceiling: the largest count of something hybridlap allocates from an input."""

    limit: float
    what: str
    change: str


CEILINGS: dict[str, Ceiling] = {
    "segments": Ceiling(400_000, "segments of a lap",
                        "use a larger --step (the lap length over 400,000)"),
    "csv_points": Ceiling(200_000, "points of a circuit CSV file", "thin the file's points"),
    "track_pieces": Ceiling(100_000, "pieces of a TOML track", "join pieces"),
    "telemetry_samples": Ceiling(2_000_000, "samples of a telemetry file", "thin the file"),
    "plan_rows": Ceiling(1_000_000, "rows of a plan CSV file", "thin the file"),
    "fco_cells": Ceiling(5e7, "cells of the FCO's value table (segments x state levels)",
                         "use a larger --energy-step or --step"),
    "fco_evaluations": Ceiling(2e9, "FCO evaluations (segments x states x power levels)",
                               "use a larger --energy-step or --step, or fewer --power-levels"),
    "lto_levels": Ceiling(20_000, "energy levels of the LTO's zone curves",
                          "use a larger --resolution"),
    "lto_laps": Ceiling(2_000_000, "laps of the LTO brute force",
                        "use fewer --zones or a larger --energy-unit"),
    "race_cells": Ceiling(5e7, "cells of the race DP (stops x laps x fuel levels x "
                          "compound sets)", "use a larger --reserve-step or fewer --stops"),
    "race_work": Ceiling(5e10, "steps of the race DP (stops x laps^2 x fuel levels^2 x "
                         "compounds)", "use a larger --reserve-step or fewer --stops or laps"),
    "race_strategies": Ceiling(2_000_000, "strategies of the race brute force",
                               "use fewer --stops or --method exact"),
    "compare_laps": Ceiling(50, "laps of a comparison", "compare fewer laps"),
}
"""The size ceilings, by name (:func:`check_size`)."""


# --------------------------------------------------------------------------- the checks
def is_number(value) -> bool:
    """A real number that is not a bool (numpy numbers included)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and type(
        value).__name__ != "bool_"


def number_problem(value, rng: Range | None = None) -> str | None:
    """What is wrong with ``value`` as a number of range ``rng``, or None."""
    if isinstance(value, str):
        return f"must be a number, not the text {value!r}"
    if isinstance(value, bool) or type(value).__name__ == "bool_":
        return "must be a number, not true/false"
    if isinstance(value, (list, tuple, dict)):
        return f"must be a number, not a {'table' if isinstance(value, dict) else 'list'}"
    if not is_number(value):
        return f"must be a number, not {type(value).__name__}"
    x = float(value)
    if math.isnan(x):
        return "must be a finite number, not NaN"
    if math.isinf(x) and not (rng is not None and rng.infinite and x > 0):
        return "must be a finite number" + (" (inf only where it means no limit)"
                                            if rng is not None and rng.infinite else "")
    if rng is not None and rng.integer and (not isinstance(value, numbers.Integral)
                                            and not float(value).is_integer()):
        return "must be a whole number"
    return range_problem(x, rng)


def range_problem(value: float, rng: Range | None) -> str | None:
    """``outside the range ...`` when ``value`` is outside ``rng``, else None."""
    if rng is None or rng.contains(value):
        return None
    why = f" ({rng.why})" if rng.why else ""
    if rng.low == 0.0 and not rng.low_open and value < 0.0:
        return f"must be >= 0: outside the range {rng.describe()}{why}"
    return f"outside the range {rng.describe()}{why}"


def check_value(value, rng: Range | None, source: object, field: str,
                error_cls: type[HybridlapInputError] = ConfigError):
    """``value`` as a float (an int for an integer range), or a one-line error
    ``source: field: value: problem``."""
    problem = number_problem(value, rng)
    if problem:
        raise input_error(error_cls, source, field, value, problem)
    if rng is not None and rng.integer:
        return int(value)
    return float(value)


def check_option(value, name: str, source: str | None = None, field: str | None = None,
                 error_cls: type[HybridlapInputError] = ConfigError):
    """An option or API argument against :data:`OPTION_RANGES` ``[name]``; the error names
    ``option --name`` (or ``source``) and the field ``name`` (or ``field``)."""
    field = field or name
    return check_value(value, OPTION_RANGES[name],
                       source or f"option --{field.replace('_', '-')}", field, error_cls)


def check_size(name: str, count: float, source: object = "size", detail: str = "",
               error_cls: type[HybridlapInputError] = ConfigError) -> None:
    """A one-line error when ``count`` is over the ceiling ``CEILINGS[name]``, before the
    allocation it would take; the message says what to change."""
    ceiling = CEILINGS[name]
    if not (count <= ceiling.limit):
        extra = f" ({detail})" if detail else ""
        raise input_error(error_cls, source, name, f"{count:.4g}",
                          f"{ceiling.what}{extra}: over the ceiling of {ceiling.limit:,.0f}; "
                          f"{ceiling.change}")


_NUMBER = re.compile(r"^[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?$")


def parse_number(text: str) -> float | None:
    """A CSV cell as a finite float, or None: only plain decimal numbers (``-3203.116``,
    ``1e-3``); Python's ``1_000``, ``nan``, ``inf`` and overflowing ``1e400`` are not."""
    t = text.strip()
    if not _NUMBER.match(t):
        return None
    value = float(t)
    return value if math.isfinite(value) else None


# --------------------------------------------------------------------------- the docs
def ranges_markdown() -> str:
    """The ranges and ceilings as the Markdown of ``docs/ranges.md``."""
    lines = ["# Validated ranges and size ceilings", "",
             "Written by `python -m hybridlap.validation` from `src/hybridlap/validation.py`",
             "(the one place they are defined); `tests/test_validation.py` checks that this",
             "file is up to date. Every number outside its range is refused with a one-line",
             "error naming the file, the field, the value and the range.", ""]
    for model, fields in RANGES.items():
        lines += [f"## {model}", "", "| field | range | why |", "|---|---|---|"]
        for name, rng in fields.items():
            lines.append(f"| `{name}` | {rng.describe()} | {rng.why} |")
        lines.append("")
    lines += ["## Options and API arguments", "", "| option | range | why |", "|---|---|---|"]
    for name, rng in OPTION_RANGES.items():
        lines.append(f"| `{name}` | {rng.describe()} | {rng.why} |")
    lines += ["", "## Size ceilings", "", "| ceiling | limit | of | to stay under it |",
              "|---|---|---|---|"]
    for name, c in CEILINGS.items():
        lines.append(f"| `{name}` | {c.limit:,.0f} | {c.what} | {c.change} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":      # python -m hybridlap.validation > docs/ranges.md
    print(ranges_markdown(), end="")
