"""Convert a KERS layout and a rule set into the kernels' record (:class:`KersRecord`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..solver.records import (POSITION_ENGINE, POSITION_GEARBOX_OUTPUT, POSITION_HALF_SHAFTS,
                              STORE_BATTERY, STORE_FLYWHEEL, STORE_SUPERCAPACITOR, KersRecord,
                              KersState, RulesRecord)
from ..units import KMH, RPM
from ..vehicle.model import Car
from ..vehicle.pack import grid_step
from .model import Battery, ElectricLayout, FlywheelLayout, Rules

CAP_DV = 1.0
"""Speed power-cap table spacing [m/s] of a rule set without speed tables."""
TABLE_DKMH = 1.0
"""Largest spacing of the speed tables [km/h] (the rules' unit) when a rule set has a
speed power cap or a taper: the grid holds each table's breakpoints, so that the
kernels' linear interpolation is the rule's, exactly."""
FUEL_LIMIT_DRPM = 100.0
"""Largest spacing of the fuel-flow limit table [rpm]; the grid holds its knee."""


@dataclass(frozen=True)
class KersArrays:
    """A KERS as the kernels see it, with the start of its lap.

    Attributes
    ----------
    record : KersRecord
        The unit and its rules (:class:`hybridlap.solver.records.KersRecord`).
    initial_energy : float
        Stored energy at the start of the lap [J].
    usable_energy : float
        Size of the usable window [J].
    """

    record: KersRecord
    initial_energy: float
    usable_energy: float

    def energy_at(self, soc: float) -> float:
        """Absolute stored energy at a state of charge in [0, 1] [J]."""
        r = self.record
        return r.energy_min + soc * (r.energy_max - r.energy_min)

    def usable(self, energy: np.ndarray | float) -> np.ndarray | float:
        """Usable energy [J] of an absolute stored energy [J]: what lies above the
        window's bottom, 0 below it (where only a flywheel goes, coasting below its
        usable window as its spin losses go on: :func:`hybridlap.models.kers.spin_down`)."""
        return np.maximum(np.asarray(energy) - self.record.energy_min, 0.0)

    def soc(self, energy: np.ndarray | float) -> np.ndarray | float:
        """State of charge [-] of an absolute stored energy [J]: the usable energy over
        the window (0 for a flywheel below its usable window)."""
        r = self.record
        return self.usable(energy) / (r.energy_max - r.energy_min)

    def initial_state(self) -> KersState:
        """The state the lap starts in: the initial energy, nothing released or recovered."""
        return KersState(float(self.initial_energy), 0.0, 0.0)

    def with_options(self, **changes) -> "KersArrays":
        """The same KERS with fields of its record changed (for example
        ``skip_saturated=True``)."""
        return KersArrays(self.record._replace(**changes), self.initial_energy,
                          self.usable_energy)


def _speed_tables(rules: Rules) -> list:
    return [t for t in (rules.speed_power_cap, rules.deployment_taper, rules.overtake_taper)
            if t is not None]


def speed_grid(rules: Rules, v_max: float) -> tuple[np.ndarray, float]:
    """The speed grid of a rule set's speed tables, up to at least ``v_max`` [m/s]:
    nodes [m/s] and spacing [m/s]. Every :data:`CAP_DV` without tables; with tables, in
    whole steps of at most :data:`TABLE_DKMH` that hold every breakpoint."""
    tables = _speed_tables(rules)
    if not tables:
        return np.arange(0.0, v_max + CAP_DV, CAP_DV), CAP_DV
    points = np.concatenate([[0.0]] + [np.asarray(t.speed_kmh, float) for t in tables])
    dkmh = grid_step(points, TABLE_DKMH)
    top = max(v_max * 3.6, float(points.max()))
    nodes = dkmh * np.arange(int(np.ceil(top / dkmh)) + 2)
    return nodes * KMH, dkmh * KMH


def _sample(table, grid: np.ndarray) -> np.ndarray:
    """A speed table (km/h, kW) sampled on ``grid`` [m/s], in W; inf without a table."""
    if table is None:
        return np.full(grid.size, np.inf)
    return np.interp(grid, np.asarray(table.speed_kmh) * KMH, np.asarray(table.power_kw) * 1e3)


def fuel_limit_tables(rules: Rules, rpm_max: float = 20000.0):
    """The fuel mass and energy flow limits against engine speed, on a uniform grid from
    0 to at least ``rpm_max`` [rpm] that holds the knee: (origin [rad/s], spacing
    [rad/s], mass flow limit [kg/s], energy flow limit [W]), inf where a limit is
    absent."""
    limits = [x for x in (rules.fuel_mass_flow_limit, rules.fuel_energy_flow_limit)
              if x is not None]
    knees = [0.0] + [x.below_rpm for x in limits]
    drpm = grid_step(np.asarray(knees), FUEL_LIMIT_DRPM)
    top = max(rpm_max, max(knees))
    rpm = drpm * np.arange(int(np.ceil(top / drpm)) + 2)
    mass = (rules.fuel_mass_flow_limit.si(rpm) if rules.fuel_mass_flow_limit is not None
            else np.full(rpm.size, np.inf))
    energy = (rules.fuel_energy_flow_limit.si(rpm) if rules.fuel_energy_flow_limit is not None
              else np.full(rpm.size, np.inf))
    return 0.0, drpm * RPM, np.ascontiguousarray(mass), np.ascontiguousarray(energy)


def rules_record(rules: Rules, v_max: float, wheel_per_electrical: float | None = None
                 ) -> RulesRecord:
    """The kernels' record of a rule set, with its speed tables sampled up to ``v_max``
    [m/s] (:func:`speed_grid`).

    The fields today's kernels read carry what they can enforce: a power limit on
    the ERS-K's electrical power (``power_point = "electrical"``) becomes the
    mechanical limit at the motor, ``electrical_to_mechanical`` times it (exact
    for deployment, 3 % low for a harvest at 0.97, whose mechanical limit is the
    electrical one over the factor); with ``wheel_per_electrical`` [-], the wheel
    power per electrical DC power of the layout (its η_t times the factor), the
    deployment taper (the Overtake taper when ``rules.overtake``) joins ``power_cap``
    at the wheels, and Overtake's extra recovery joins ``recovery_limit``. The new fields hold the
    rules as written (electrical power, torque, speeds, fuel flow; SI).
    """
    grid, dv = speed_grid(rules, v_max)
    cap = _sample(rules.speed_power_cap, grid)
    taper = _sample(rules.deployment_taper, grid)
    overtake = _sample(rules.overtake_taper, grid)
    used = overtake if (rules.overtake and rules.overtake_taper is not None) else taper
    if wheel_per_electrical is not None and rules.deployment_taper is not None:
        cap = np.minimum(cap, used * wheel_per_electrical)
    recovery = rules.recovery_limit_kj * 1e3 + (
        rules.overtake_extra_recovery_kj * 1e3 if rules.overtake else 0.0)
    factor = rules.electrical_to_mechanical or 1.0
    electrical = rules.power_point == "electrical"
    power = rules.power_limit_kw * 1e3
    f0, df, mass_limit, energy_limit = fuel_limit_tables(rules)
    pr = rules.power_reduction
    minimum = rules.minimum_mass()
    fuel = rules.race_fuel()
    sm = rules.straight_mode
    return RulesRecord(
        power_limit=power * factor if electrical else power,
        power_at_motor=rules.power_point != "wheels",
        release_limit=rules.release_limit_kj * 1e3, release_at_store=rules.release_point == "store",
        recovery_limit=recovery,
        recovery_at_store=rules.recovery_point == "store",
        cap_origin=0.0, cap_inverse_step=1.0 / dv, power_cap=np.ascontiguousarray(cap),
        power_limit_electrical=power if electrical else np.inf,
        electrical_to_mechanical=float(factor),
        motor_torque_limit=float(rules.motor_torque_limit_nm),
        rev_limit=float(rules.rev_limit_rpm * RPM),
        taper_origin=0.0, taper_inverse_step=1.0 / dv,
        deployment_taper=np.ascontiguousarray(taper), overtake_taper=np.ascontiguousarray(overtake),
        overtake_extra_recovery=rules.overtake_extra_recovery_kj * 1e3,
        fuel_limit_origin=f0, fuel_limit_inverse_step=1.0 / df,
        fuel_mass_flow_limit=mass_limit, fuel_energy_flow_limit=energy_limit,
        mguh_allowed=bool(rules.mguh_allowed), mguh_to_mguk=bool(rules.mguh_to_mguk),
        minimum_mass=0.0 if minimum is None else float(minimum),
        race_fuel=np.inf if fuel is None else float(fuel),
        refuelling_allowed=bool(rules.refuelling_allowed),
        straight_mode_allowed=bool(sm is not None and sm.allowed),
        power_reduction_rate=np.inf if pr is None else pr.rate_kw_per_s * 1e3,
        power_reduction_total=np.inf if pr is None else pr.total_kw * 1e3,
        ers_power_floor=-np.inf if pr is None else pr.ers_power_floor_kw * 1e3,
        full_throttle_step=np.inf if pr is None else pr.full_throttle_step_kw * 1e3,
        full_throttle_hold=0.0 if pr is None else float(pr.full_throttle_hold_s))


def pack_kers(layout: ElectricLayout | FlywheelLayout, rules: Rules, car: Car,
              initial_soc: float | None = None) -> KersArrays:
    """Build the kernel form of ``layout`` under ``rules`` fitted to ``car``.

    ``initial_soc`` [0-1] overrides the layout's initial state of charge. The
    harvest always keeps the rear axle within its braking grip (the
    braking-system model, :func:`hybridlap.models.kers.braking_split`).
    """
    v_max = max(1.3 * car.top_speed_at_rev_limit(), 50.0)
    if isinstance(layout, ElectricLayout):
        eta_t = layout.motor.transmission_efficiency * (
            car.gearbox.efficiency if layout.position == "engine" else 1.0)
        rule_part = rules_record(rules, v_max,
                                 wheel_per_electrical=eta_t * (rules.electrical_to_mechanical or 1.0))
    else:
        rule_part = rules_record(rules, v_max)
    common = {"skip_saturated": False, "harvest_spare": False, "rules": rule_part}
    if isinstance(layout, ElectricLayout):
        m, st = layout.motor, layout.store
        max_speed = m.max_speed_rpm * RPM
        if m.efficiency_map is None:
            eff = np.full(2, m.efficiency * layout.controller.efficiency)
            eff_step = 1.0 / (max_speed + 1.0)
        else:
            # motor efficiency map times the controller's, on a uniform grid with the
            # map's breakpoints on it (held at its ends)
            rpm = np.asarray(m.efficiency_map.speed_rpm, dtype=float)
            step = grid_step(np.concatenate(([0.0], rpm)), 100.0)
            grid = step * np.arange(int(np.ceil(max(rpm[-1], m.max_speed_rpm) / step)) + 2)
            eff = np.interp(grid, rpm, np.asarray(m.efficiency_map.efficiency)) * \
                layout.controller.efficiency
            eff_step = 1.0 / (step * RPM)
        if isinstance(st, Battery):
            # absolute energy 0 at the bottom of the battery's own window
            e_hi, e_lo = st.usable_energy, 0.0
            store = dict(store=STORE_BATTERY, capacitance=0.0,
                         voltage_empty=float(st.open_circuit_voltage_empty_v),
                         voltage_per_energy=float((st.open_circuit_voltage_full_v
                                                   - st.open_circuit_voltage_empty_v)
                                                  / st.usable_energy))
        else:
            e_hi = 0.5 * st.capacitance_f * st.voltage_max_v ** 2
            e_lo = 0.5 * st.capacitance_f * st.voltage_min_v ** 2
            store = dict(store=STORE_SUPERCAPACITOR, capacitance=float(st.capacitance_f),
                         voltage_empty=0.0, voltage_per_energy=0.0)
        # the rules' MGU-K torque limit bounds the machine's (per machine: the limit is
        # of the MGU-K, and every layout that has one has one machine)
        torque = min(float(m.max_torque_nm * m.count), float(rules.motor_torque_limit_nm))
        record = dict(
            position={"engine": POSITION_ENGINE, "gearbox_output": POSITION_GEARBOX_OUTPUT,
                      "half_shafts": POSITION_HALF_SHAFTS}[layout.position],
            speed_ratio=float(m.speed_ratio), max_power=m.max_power_kw * 1e3 * m.count,
            max_torque=torque, max_speed=max_speed,
            transmission_efficiency=float(m.transmission_efficiency),
            resistance=float(st.internal_resistance_ohm), **store,
            flywheel_inertia=0.0, spin_loss_torque=0.0, spin_loss_per_speed=0.0,
            cvt_ratio_min=0.0, cvt_ratio_max=0.0,
            efficiency_origin=0.0, efficiency_inverse_step=float(eff_step),
            efficiency=np.ascontiguousarray(eff, dtype=float))
        soc0 = st.initial_soc
    else:
        f, c = layout.flywheel, layout.cvt
        e_hi = 0.5 * f.inertia_kgm2 * (f.max_speed_rpm * RPM) ** 2
        e_lo = 0.5 * f.inertia_kgm2 * (f.min_speed_rpm * RPM) ** 2
        record = dict(
            store=STORE_FLYWHEEL, position=POSITION_GEARBOX_OUTPUT,
            speed_ratio=car.gearbox.final_drive * c.gear_ratio, max_power=c.max_power_kw * 1e3,
            max_torque=math.inf, max_speed=math.inf,
            transmission_efficiency=float(c.efficiency), capacitance=0.0, resistance=0.0,
            voltage_empty=0.0, voltage_per_energy=0.0,
            flywheel_inertia=float(f.inertia_kgm2), spin_loss_torque=float(f.spin_loss_torque_nm),
            spin_loss_per_speed=float(f.spin_loss_torque_per_rads),
            cvt_ratio_min=float(c.ratio_min), cvt_ratio_max=float(c.ratio_max),
            efficiency_origin=0.0, efficiency_inverse_step=1.0, efficiency=np.ones(2))
        soc0 = f.initial_soc
    window = rules.store_window_kj * 1e3
    e_lo = max(e_lo, e_hi - window)
    kers = KersRecord(energy_max=float(e_hi), energy_min=float(e_lo), **record, **common)
    soc = soc0 if initial_soc is None else float(initial_soc)
    return KersArrays(record=kers, initial_energy=e_lo + soc * (e_hi - e_lo),
                      usable_energy=e_hi - e_lo)


def car_with_kers(car: Car, layout: ElectricLayout | FlywheelLayout) -> Car:
    """The car with the KERS fitted: its added mass and the inertia of its rotating parts.

    The KERS mass replaces ballast first (``mass.ballast_kg`` of the car), as
    the 2009 cars did to stay at the minimum mass; only the rest is added.
    The rotor inertias enter the equivalent mass of Eq. (6) at their ratio: E1
    at engine speed (``speed_ratio`` times), E2 at ``speed_ratio`` times wheel
    speed (referred to the final-drive input), E3 at ``speed_ratio`` times
    wheel speed for each motor, M1 through the CVT's fixed gears (its flywheel
    is the store, decoupled by the CVT, not a rigid inertia). Without
    brake-by-wire the brake balance moves ``brakes.kers_balance_shift``
    forward, to make room on the rear axle for the harvest.
    """
    j = car.inertia
    wheels, driveline, engine = j.wheels_kgm2, j.driveline_kgm2, j.engine_kgm2
    if isinstance(layout, ElectricLayout):
        m = layout.motor
        rotor = m.rotor_inertia_kgm2 * m.count
        if layout.position == "engine":
            engine += rotor * m.speed_ratio ** 2
        elif layout.position == "gearbox_output":
            driveline += rotor * (m.speed_ratio / car.gearbox.final_drive) ** 2
        else:
            wheels += rotor * m.speed_ratio ** 2
    else:
        driveline += layout.cvt.driveline_inertia_kgm2
    added = max(0.0, layout.added_mass_kg - car.mass.ballast_kg)
    ballast = max(0.0, car.mass.ballast_kg - layout.added_mass_kg)
    b = car.brakes
    balance = b.balance_front if b.brake_by_wire else min(b.balance_front + b.kers_balance_shift,
                                                          0.95)
    return car.with_changes(
        name=f"{car.name}+{layout.name}",
        mass={"car_with_driver_kg": car.mass.car_with_driver_kg + added, "ballast_kg": ballast},
        inertia={"wheels_kgm2": wheels, "driveline_kgm2": driveline, "engine_kgm2": engine},
        brakes={"balance_front": balance, "kers_balance_shift": 0.0})
