"""Basic calculations of SAE 2008-01-2964: power flows in braking (Eqs. 1-5, Figs. 4 and 5).

The paper sizes a KERS from the power that flows while a Formula 1 car brakes
on a straight:

* Eq. (1) aerodynamic drag power ``P_d = ½ ρ C_D A v³``;
* Eq. (2) rolling resistance power ``P_r = (f0 + K v²) N v``;
* Eq. (3) vertical load on the tyres ``N = m g + ½ ρ C_L A v²``;
* Eq. (4) largest braking power the tyres allow ``P_b,max = μ N v``;
* Eq. (5) the deceleration power ``m_eq a v`` is the sum of drag, rolling
  resistance, gradient, engine braking, KERS harvesting and friction-brake
  power, the tyre share being split engine braking first, then KERS, then the
  friction brakes (Fig. 1 of the paper).

:func:`power_flows` evaluates them against speed for a straight-line maximum
braking (Fig. 4); :func:`braking_manoeuvre` integrates a maximum braking from
one speed to another (Fig. 5: 300 to 100 km/h at μ = 1.35 and 1.7) and books
the energy that goes into each sink and into the KERS store.

The formulas are built on the numba model functions of :mod:`hybridlap.models`
(scalar floats), vectorised here with :func:`numpy.vectorize`, and on the lap
kernel's own braking limit, engine braking and KERS energy model
(:mod:`hybridlap.solver.braking`, :mod:`hybridlap.models.kers`). Car-level
quantities use the car exactly as the lap kernel does: speed-dependent aero
tables, load-sensitive friction at the mean tyre load (the effective μ of
Eq. (4)), the braking gear and the equivalent mass of Eq. (6) per gear,
closed-throttle engine braking through the driveline, and the KERS machine,
rule and store limits. The manoeuvre of Fig. 5 is run by the lap kernel
itself, on a straight that ends at the final speed: its braking, its
braking-system split and its harvest are the lap's. SI units throughout
unless a name says otherwise.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..exceptions import ConfigError, input_error
from ..models.aero import downforce, drag
from ..models.interp import interp_uniform_pair
from ..models.kers import (braking_split, electrical_efficiency, machine_limit,
                           rule_power_at_wheels)
from ..models.loads import body_normal_load
from ..models.powertrain import braking_gear, engine_speed
from ..models.resistance import GRAVITY, rolling_resistance
from ..models.tyre import friction_coefficient
from ..solver.braking import braking_capacities, braking_force_limit, engine_brake_force
from ..solver.records import MODE_BRAKING
from ..units import KMH, MS_TO_KMH
from ..vehicle import Car, pack_car
from ..vehicle.model import AXLES

__all__ = ["drag_power", "rolling_power", "normal_load", "max_braking_power",
           "deceleration_power_split", "power_flows", "braking_manoeuvre", "BrakingManoeuvre",
           "harvest_efficiency", "harvest_power_limit", "MANOEUVRE_COLUMNS", "POWER_FLOW_COLUMNS",
           "FIG5_MU", "FIG5_SPEEDS_KMH"]

log = logging.getLogger("hybridlap")

FIG5_MU = (1.35, 1.7)
"""Friction coefficients of the braking manoeuvres of Fig. 5 of SAE 2008-01-2964."""
FIG5_SPEEDS_KMH = (300.0, 100.0)
"""Entry and exit speeds of the Fig. 5 manoeuvres [km/h]."""


def _vectorised(func, n_out: int = 1):
    """``func`` (a scalar numba function) applied elementwise to array arguments."""
    return np.vectorize(func, otypes=[float] * n_out)


def _out(value):
    """A 0-d result as a float, arrays unchanged."""
    arr = np.asarray(value, dtype=float)
    return float(arr) if arr.ndim == 0 else arr


_drag = _vectorised(drag)
_downforce = _vectorised(downforce)
_rolling = _vectorised(rolling_resistance)
_body_load = _vectorised(body_normal_load)
_split = _vectorised(braking_split, 4)


# =========================================================================== Eqs. (1)-(5)

def drag_power(speed, air_density, drag_area):
    """Aerodynamic drag power, Eq. (1): ``P_d = ½ ρ C_D A v³``.

    Parameters
    ----------
    speed : float or array_like
        Vehicle speed v [m/s] (still air).
    air_density : float or array_like
        ρ [kg/m³].
    drag_area : float or array_like
        Drag coefficient times frontal area C_D A [m²].

    Returns
    -------
    float or ndarray
        P_d [W].
    """
    v = np.asarray(speed, dtype=float)
    return _out(_drag(v, air_density, drag_area) * v)


def rolling_power(speed, normal_load, f0, k):
    """Rolling resistance power, Eq. (2): ``P_r = (f0 + K v²) N v``.

    Parameters
    ----------
    speed : float or array_like
        v [m/s].
    normal_load : float or array_like
        Total vertical load on the tyres N, downforce included [N] (Eq. 3).
    f0 : float
        Rolling resistance coefficient at rest [-].
    k : float
        Speed coefficient K [s²/m²].

    Returns
    -------
    float or ndarray
        P_r [W].
    """
    v = np.asarray(speed, dtype=float)
    return _out(_rolling(v, normal_load, f0, k) * v)


def normal_load(speed, mass, air_density, lift_area):
    """Vertical load on the tyres on a flat straight, Eq. (3): ``N = m g + ½ ρ C_L A v²``.

    Parameters
    ----------
    speed : float or array_like
        v [m/s].
    mass : float
        Vehicle mass m [kg].
    air_density : float
        ρ [kg/m³].
    lift_area : float or array_like
        Downforce coefficient times reference area C_L A [m²] (positive down).

    Returns
    -------
    float or ndarray
        N [N].
    """
    v = np.asarray(speed, dtype=float)
    return _out(_body_load(mass, v, 0.0, GRAVITY) + _downforce(v, air_density, lift_area))


def max_braking_power(speed, normal_load, mu):
    """Largest braking power the tyres can transmit, Eq. (4): ``P_b,max = μ N v``.

    Parameters
    ----------
    speed : float or array_like
        v [m/s].
    normal_load : float or array_like
        N [N] (Eq. 3).
    mu : float or array_like
        Longitudinal (braking) friction coefficient μ [-]; with load-sensitive
        tyres the effective value at the load (see :func:`power_flows`).

    Returns
    -------
    float or ndarray
        P_b,max [W].
    """
    return _out(np.asarray(mu, dtype=float) * np.asarray(normal_load, dtype=float)
                * np.asarray(speed, dtype=float))


def deceleration_power_split(speed, brake_force, drag_force, rolling_force, gradient_force_n,
                             engine_brake_force, kers_capacity, balance_front=0.5,
                             rear_capacity=np.inf, brake_by_wire=False) -> dict:
    """Split of the deceleration power, Eq. (5).

    ``m_eq a v = P_d + P_r + P_g + P_e + P_k + P_f``: the road resistances
    (drag, rolling resistance, gradient) decelerate the car by themselves;
    the tyre braking force ``F_b`` is shared by the braking-system model
    (:func:`hybridlap.models.kers.braking_split`): KERS up to its capacity and
    engine braking, within the rear axle's room, then the friction brakes,
    split front/rear by the brake balance.

    Parameters
    ----------
    speed : float or array_like
        v [m/s].
    brake_force : float or array_like
        Tyre braking force F_b [N] (≥ 0).
    drag_force, rolling_force, gradient_force_n : float or array_like
        Resistances [N] (gradient > 0 uphill).
    engine_brake_force : float or array_like
        Closed-throttle engine braking available at the wheels [N].
    kers_capacity : float or array_like
        Largest harvesting force the KERS can take [N].
    balance_front : float
        Brake balance, front share [-].
    rear_capacity : float or array_like
        Rear axle braking grip [N]; inf (the paper's model) leaves room on the
        rear for all of engine braking and KERS.
    brake_by_wire : bool
        The balance holds the whole braking force.

    Returns
    -------
    dict of float or ndarray
        ``drag``, ``rolling``, ``gradient``, ``engine``, ``kers``,
        ``friction_front``, ``friction_rear``, ``friction`` and ``total``
        (= m_eq a v) powers [W].
    """
    v = np.asarray(speed, dtype=float)
    fb = np.asarray(brake_force, dtype=float)
    e, k, f, r = _split(fb, engine_brake_force, kers_capacity, balance_front, rear_capacity,
                        brake_by_wire)
    out = {
        "drag": np.asarray(drag_force, dtype=float) * v,
        "rolling": np.asarray(rolling_force, dtype=float) * v,
        "gradient": np.asarray(gradient_force_n, dtype=float) * v,
        "engine": e * v,
        "kers": k * v,
        "friction_front": f * v,
        "friction_rear": r * v,
    }
    out["friction"] = out["friction_front"] + out["friction_rear"]
    out["total"] = (out["drag"] + out["rolling"] + out["gradient"] + out["engine"] + out["kers"]
                    + out["friction"])
    return {key: _out(val) for key, val in out.items()}


# =========================================================================== the car

def _resolve(kers, rules):
    """(layout or None, rules or None) from names, paths or loaded objects."""
    from ..kers import DEFAULT_RULES, load_kers, load_rules

    if kers is None:
        if rules is not None:
            raise input_error(ConfigError, "analysis", "rules", getattr(rules, "name", rules),
                              "rules need a KERS layout")
        return None, None
    layout = load_kers(kers) if isinstance(kers, (str, Path)) else kers
    rule_set = load_rules(DEFAULT_RULES if rules is None else rules) if (
        rules is None or isinstance(rules, (str, Path))) else rules
    return layout, rule_set


def harvest_efficiency(layout, car: Car | None = None) -> float:
    """Efficiency from the wheels into the KERS store terminals while harvesting [-].

    η_t η_e: the gears between machine and wheels (for E1 also the car's
    gearbox, when ``car`` is given) times the motor-generator and controller
    (1 for a flywheel, whose CVT efficiency is its η_t). Store losses (the
    supercapacitor's I²R, the flywheel's spin losses) come on top.
    """
    from ..kers import ElectricLayout

    if isinstance(layout, ElectricLayout):
        m = layout.motor
        eta = m.transmission_efficiency * m.efficiency * layout.controller.efficiency
        if layout.position == "engine" and car is not None:
            eta *= car.gearbox.efficiency
        return float(eta)
    return float(layout.cvt.efficiency)


def harvest_power_limit(layout, rules, car: Car | None = None) -> float:
    """The rule power limit while harvesting, expressed at the wheels [W].

    A limit measured at the wheels applies as it is; one measured at the
    motor allows ``P / η_t`` at the wheels, since the gears between wheels and
    machine lose ``1 − η_t`` of the wheel power on its way in.
    """
    from ..kers import ElectricLayout

    power = float(rules.power_limit_kw) * 1e3
    if rules.power_point != "motor":
        return power
    if isinstance(layout, ElectricLayout):
        eta_t = layout.motor.transmission_efficiency
        if layout.position == "engine" and car is not None:
            eta_t *= car.gearbox.efficiency
    else:
        eta_t = layout.cvt.efficiency
    return power / eta_t


def _with_mu(car: Car, mu: float) -> Car:
    """``car`` with the braking and lateral friction coefficient ``mu`` on both axles
    (load sensitivities and traction kept)."""
    axles = {name: {**getattr(car.tyre, name).model_dump(), "mu_braking": None,
                    "mu_lateral": None} for name in AXLES}
    return car.with_changes(tyre={"mu_braking": mu, "mu_lateral": mu, **axles})


class _Vehicle:
    """The car (with its KERS fitted) as the lap kernel sees it, evaluated on a flat straight."""

    def __init__(self, car: Car, kers=None, rules=None, mu: float | None = None,
                 initial_soc: float | None = None) -> None:
        from ..kers import car_with_kers, pack_kers

        if mu is not None:
            if not (math.isfinite(mu) and mu > 0.0):
                raise input_error(ConfigError, "analysis", "mu", mu, "must be a finite number > 0")
            car = _with_mu(car, float(mu))
        self.layout, self.rules = _resolve(kers, rules)
        if self.layout is not None:
            car = car_with_kers(car, self.layout)
        self.car = car
        self.record = pack_car(car)
        self.kers = None
        if self.layout is not None:
            self.kers = pack_kers(self.layout, self.rules, car, initial_soc)
        self.mass = self.record.mass
        self.radius = self.record.wheel_radius

    # ---- loads and resistances
    def aero_areas(self, v: float) -> tuple[float, float]:
        """C_L A and C_D A at ``v`` [m²]."""
        r = self.record
        return interp_uniform_pair(v, r.aero_origin, r.aero_inverse_step, r.lift_area,
                                   r.drag_area)

    def loads(self, v: float) -> tuple[float, float, float, float]:
        """Body load m g, downforce, drag and rolling resistance at ``v`` [N]."""
        r = self.record
        cla, cda = self.aero_areas(v)
        nb = body_normal_load(self.mass, v, 0.0, GRAVITY)
        fz = downforce(v, r.air_density, cla)
        fd = drag(v, r.air_density, cda)
        fr = rolling_resistance(v, nb + fz, r.rolling_f0, r.rolling_k)
        return nb, fz, fd, fr

    def mu_effective(self, n: float) -> float:
        """Braking friction coefficient of Eq. (4) at the mean tyre load N/4, the
        axles' mean coefficients [-]."""
        r = self.record
        return friction_coefficient(float(np.mean(r.mu_braking)), float(np.mean(r.load_sensitivity)),
                                    float(np.mean(r.inverse_nominal_load)), 0.25 * n)

    def tyre_brake_force(self, v: float, g: int, nb: float, fz: float, resist: float) -> float:
        """Largest tyre braking force on a straight [N] (the lap kernel's brake system
        limit, :func:`hybridlap.solver.braking.braking_force_limit`)."""
        return braking_force_limit(0.0, nb, fz, resist, self.engine_brake_force(v, g), g,
                                   self.record, 0.0)

    def gear(self, v: float) -> int:
        r = self.record
        return braking_gear(v, r.braking_road_speed)

    def engine_brake_force(self, v: float, g: int) -> float:
        """Closed-throttle engine braking at the wheels in gear ``g`` [N]
        (:func:`hybridlap.solver.braking.engine_brake_force`)."""
        return engine_brake_force(v, g, self.record)

    def rear_capacity(self, g: int, nb: float, fz: float, brake_force: float,
                      resist: float) -> float:
        """Rear axle braking grip with the forward load transfer of the braking [N]
        (:func:`hybridlap.solver.braking.braking_capacities`)."""
        return braking_capacities(0.0, nb, fz, self.record, g, brake_force, resist)[1]

    # ---- KERS
    def kers_machine(self, v: float, g: int, energy: float) -> tuple[float, float, float]:
        """Harvesting limits of the KERS at ``v`` in gear ``g``
        (:func:`hybridlap.models.kers.machine_limit`).

        Returns
        -------
        machine_force : float
            Largest harvesting force of the machine at the wheels (motor torque,
            power and speed limits; the CVT ratio range for a flywheel) [N].
        rule_power : float
            The rule power limit expressed at the wheels [W].
        efficiency : float
            Wheels to store terminals, η_t η_e [-].
        """
        k = self.kers.record
        tau = self.record.total_ratios[g]
        w_engine = engine_speed(v, tau, self.record.inverse_wheel_radius)
        force, omega_m, eta_t = machine_limit(v, g, w_engine, self.record, k, energy, False)
        rule = rule_power_at_wheels(k, eta_t, False)
        return force, rule, eta_t * electrical_efficiency(k, omega_m)


# =========================================================================== Fig. 4

POWER_FLOW_COLUMNS = {
    "speed_mps": "speed [m/s]",
    "speed_kmh": "speed [km/h]",
    "gear": "braking gear (1 = first)",
    "equivalent_mass_kg": "equivalent mass of Eq. (6) in that gear [kg]",
    "normal_load_n": "vertical load on the tyres N, Eq. (3) [N]",
    "friction_coefficient": "effective braking μ at the mean tyre load [-]",
    "drag_power_w": "drag power, Eq. (1) [W]",
    "rolling_power_w": "rolling resistance power, Eq. (2) [W]",
    "max_braking_power_w": "largest tyre braking power μ N v, Eq. (4) [W]",
    "engine_braking_power_w": "closed-throttle engine braking power [W]",
    "kers_rule_power_w": "rule power limit at the wheels [W]",
    "kers_machine_power_w": "machine (motor or CVT) harvesting limit at the wheels [W]",
    "kers_power_limit_w": "KERS harvesting power limit at the wheels, the smaller of the two [W]",
    "kers_power_w": "KERS harvesting power in a maximum braking, Eq. (5) [W]",
    "friction_brake_power_w": "friction-brake power in a maximum braking, Eq. (5) [W]",
    "deceleration_power_w": "total deceleration power m_eq a v, Eq. (5) [W]",
    "deceleration_mps2": "deceleration in a maximum braking [m/s²]",
}
"""Columns of :func:`power_flows` and what they hold."""


def power_flows(car: Car, kers=None, rules=None, speeds=None, mu: float | None = None,
                soc: float = 0.5) -> pd.DataFrame:
    """Power flows against speed in a straight-line maximum braking (Fig. 4 of the paper).

    At each speed the tyres brake at their limit (Eq. 4 with the
    load-sensitive μ at the load of Eq. 3); drag (Eq. 1) and rolling
    resistance (Eq. 2) add to it; the tyre share is split by Eq. (5) into
    engine braking (in the braking gear), KERS harvesting (the smaller of the
    rule power and the machine's limit at that speed) and the friction brakes.

    Parameters
    ----------
    car : Car
        The car; the KERS mass and inertia are added when a layout is given.
    kers : str, path or layout, optional
        KERS layout (``"E2"``...); None for a car without KERS.
    rules : str, path or Rules, optional
        Rule set, default ``"fia-2009"`` with a KERS.
    speeds : array_like, optional
        Speeds [m/s]; default 0 to 350 km/h every 1 km/h.
    mu : float, optional
        Tyre friction coefficient; replaces the car's ``mu_braking`` and
        ``mu_lateral`` (load sensitivity kept).
    soc : float
        Store state of charge for the flywheel's CVT range [-] (electrical
        stores do not depend on it).

    Returns
    -------
    DataFrame
        One row per speed, see :data:`POWER_FLOW_COLUMNS`.
    """
    if speeds is None:
        speeds = np.arange(0.0, 350.0 + 1e-9, 1.0) * KMH
    speeds = np.atleast_1d(np.asarray(speeds, dtype=float))
    if speeds.ndim != 1 or not np.all(np.isfinite(speeds)) or np.any(speeds < 0.0):
        raise input_error(ConfigError, "power_flows", "speeds", speeds.tolist()[:3],
                          "must be finite speeds >= 0 [m/s]")
    if not 0.0 <= soc <= 1.0:
        raise input_error(ConfigError, "power_flows", "soc", soc, "must be between 0 and 1")
    veh = _Vehicle(car, kers, rules, mu)
    rows = []
    energy = veh.kers.energy_at(soc) if veh.kers is not None else 0.0
    for v in speeds:
        v = float(v)
        g = veh.gear(v)
        meq = float(veh.record.equivalent_mass[g])
        nb, fz, fd, fr = veh.loads(v)
        n = nb + fz
        mu_eff = veh.mu_effective(n)
        fb = veh.tyre_brake_force(v, g, nb, fz, fd + fr)
        fe = veh.engine_brake_force(v, g)
        if veh.kers is not None and v > 0.0:
            machine, rule, _ = veh.kers_machine(v, g, energy)
            fk_cap = min(machine, rule / v)
            machine_p, rule_p = machine * v, rule
        else:
            fk_cap, machine_p, rule_p = 0.0, 0.0, 0.0
        split = deceleration_power_split(v, fb, fd, fr, 0.0, fe, fk_cap,
                                         veh.record.brake_front,
                                         veh.rear_capacity(g, nb, fz, fb, fd + fr),
                                         veh.record.brake_by_wire)
        rows.append({
            "speed_mps": v,
            "speed_kmh": v * MS_TO_KMH,
            "gear": g + 1,
            "equivalent_mass_kg": meq,
            "normal_load_n": n,
            "friction_coefficient": mu_eff,
            "drag_power_w": fd * v,
            "rolling_power_w": fr * v,
            "max_braking_power_w": max_braking_power(v, n, mu_eff),
            "engine_braking_power_w": split["engine"],
            "kers_rule_power_w": rule_p,
            "kers_machine_power_w": machine_p,
            "kers_power_limit_w": min(rule_p, machine_p),
            "kers_power_w": split["kers"],
            "friction_brake_power_w": split["friction"],
            "deceleration_power_w": split["total"],
            "deceleration_mps2": (fb + fd + fr) / meq,
        })
    return pd.DataFrame(rows, columns=list(POWER_FLOW_COLUMNS))


# =========================================================================== Fig. 5

MANOEUVRE_COLUMNS = {
    "time_s": "time at the start of the step [s]",
    "dt_s": "duration of the step [s]",
    "distance_m": "distance at the start of the step [m]",
    "ds_m": "length of the step [m]",
    "speed_mps": "speed at the start of the step [m/s]",
    "speed_kmh": "speed at the start of the step [km/h]",
    "speed_end_mps": "speed at the end of the step [m/s]",
    "gear": "braking gear (1 = first)",
    "equivalent_mass_kg": "equivalent mass of Eq. (6) [kg]",
    "brake_force_n": "tyre braking force at the friction limit [N]",
    "drag_force_n": "aerodynamic drag [N]",
    "rolling_force_n": "rolling resistance [N]",
    "engine_brake_force_n": "engine braking at the wheels [N]",
    "kers_force_n": "KERS harvesting force at the wheels (> 0 harvesting) [N]",
    "friction_brake_front_n": "front friction brakes [N]",
    "friction_brake_rear_n": "rear friction brakes [N]",
    "rear_axle_capacity_n": "rear axle braking limit with load transfer [N]",
    "deceleration_mps2": "deceleration [m/s²]",
    "kers_power_w": "KERS harvesting power at the wheels, step mean [W]",
    "kers_energy_wheels_j": "KERS energy at the wheels up to the end of the step [J]",
    "kers_energy_store_j": "energy into the store up to the end of the step (net of store losses) [J]",
    "store_energy_j": "stored energy, absolute, at the end of the step [J]",
}
"""Columns of :attr:`BrakingManoeuvre.history` (a step is a segment of the lap kernel); forces
are evaluated at the speed the lap kernel's braking lap evaluated them at."""


@dataclass
class BrakingManoeuvre:
    """A straight-line maximum braking and where its energy went.

    Attributes
    ----------
    mu : float
        Tyre friction coefficient used [-].
    v_start, v_end : float
        [m/s].
    duration : float
        [s].
    distance : float
        [m].
    mean_brake_force : float
        Time-averaged tyre braking force [N].
    mean_deceleration : float
        (v_start − v_end) / duration [m/s²].
    kinetic_energy : float
        Kinetic energy lost, ∫ m_eq v dv with m_eq of the gear in use [J].
    drag_work, rolling_work, engine_work, kers_work, friction_work : float
        Work of each sink [J]; ``kers_work`` is the energy recovered at the wheels.
    stored : float
        Net energy into the store, after its efficiency and losses [J].
    history : DataFrame
        One row per segment of the lap kernel, see :data:`MANOEUVRE_COLUMNS`.
    track : Track
        The straight the lap kernel braked on (its segments :data:`MARGIN` … N-1
        are the manoeuvre).
    """

    car: str
    kers: str | None
    rules: str | None
    mu: float
    v_start: float
    v_end: float
    duration: float
    distance: float
    mean_brake_force: float
    mean_deceleration: float
    kinetic_energy: float
    drag_work: float
    rolling_work: float
    engine_work: float
    kers_work: float
    friction_work: float
    stored: float
    history: pd.DataFrame = field(repr=False)
    track: object = field(default=None, repr=False)

    @property
    def recovered(self) -> float:
        """Energy recovered at the wheels [J] (``kers_work``)."""
        return self.kers_work

    def summary(self) -> dict:
        """The headline figures in the CLI's JSON units."""
        return {
            "mu": self.mu,
            "v_start_kmh": round(self.v_start * MS_TO_KMH, 3),
            "v_end_kmh": round(self.v_end * MS_TO_KMH, 3),
            "duration_s": round(self.duration, 4),
            "distance_m": round(self.distance, 3),
            "mean_brake_force_kn": round(self.mean_brake_force / 1e3, 4),
            "mean_deceleration_g": round(self.mean_deceleration / GRAVITY, 4),
            "kinetic_energy_kj": round(self.kinetic_energy / 1e3, 3),
            "drag_kj": round(self.drag_work / 1e3, 3),
            "rolling_kj": round(self.rolling_work / 1e3, 3),
            "engine_braking_kj": round(self.engine_work / 1e3, 3),
            "friction_brakes_kj": round(self.friction_work / 1e3, 3),
            "recovered_wheels_kj": round(self.kers_work / 1e3, 3),
            "recovered_store_kj": round(self.stored / 1e3, 3),
        }


MARGIN = 2
"""Segments of the manoeuvre's straight before the manoeuvre starts."""


def _straight(n: int, ds: float):
    """A flat straight of ``n`` segments of ``ds`` [m], as a track of the lap kernel."""
    from ..track import Track

    d = ds * np.arange(n + 1)
    zeros = np.zeros(n)
    return Track(name="braking straight", source="builtin:braking-straight", distance=d,
                 curvature=zeros, gradient=zeros, bank=zeros, x=d, y=np.zeros(n + 1),
                 elevation=np.zeros(n + 1), sector_ends=(float(d[-1]),))


def _end_caps(n: int, v_end: float) -> np.ndarray:
    """Node caps of the straight: none, except ``v_end`` [m/s] at its end (node 0 = node n)."""
    caps = np.full(n + 1, np.inf)
    caps[0] = caps[n] = v_end
    return caps


def _braking_distance(record, track, v_start: float, v_end: float) -> float:
    """Distance [m] before the end of ``track`` at which the lap kernel's braking envelope
    onto ``v_end`` passes ``v_start`` (v² is linear in distance within a segment), or inf
    when the straight is too short."""
    from ..solver.braking import braking_envelope
    from ..solver.cornering import cornering_limits
    from ..solver.records import envelope_buffers

    n = track.n_segments
    env = envelope_buffers(n)
    cornering_limits(track.kernel_record, record, env.segment_limit, env.node_cap)
    env.node_cap[:] = np.minimum(env.node_cap, _end_caps(n, v_end))
    braking_envelope(track.kernel_record, record, env)
    vb = env.speed
    above = np.flatnonzero(vb[1:n] >= v_start)
    if above.size == 0:
        return math.inf
    m = int(above[-1]) + 1               # the last node, counted from the start, at or above v_start
    hi, lo = vb[m] ** 2, vb[m + 1] ** 2
    frac = (v_start ** 2 - lo) / (hi - lo) if hi > lo else 1.0
    return (n - (m + 1) + frac) * track.step


def braking_manoeuvre(car: Car, kers=None, rules=None, v_start: float = FIG5_SPEEDS_KMH[0] * KMH,
                      v_end: float = FIG5_SPEEDS_KMH[1] * KMH, mu: float | None = None,
                      step: float = 0.05,
                      initial_soc: float = 0.0) -> BrakingManoeuvre:
    """Straight-line maximum braking from ``v_start`` to ``v_end`` (Fig. 5 of the paper).

    The lap kernel runs it: a flat straight of segments of about ``step``
    ends at ``v_end``, and its reverse braking lap (the friction limit, drag,
    rolling resistance, the downshifts and each gear's equivalent mass) gives
    the speed against distance. The segment length is adjusted (a few
    iterations) so that a node falls where the envelope passes ``v_start``;
    the manoeuvre is then the KERS lap's forward pass from that node, so that
    each segment's braking-system split (engine braking first, then KERS,
    then the friction brakes by the balance) and the store's gain are the
    lap's own (:func:`hybridlap.models.kers.harvest`), flywheel spin losses
    included.

    Parameters
    ----------
    car : Car
    kers : str, path or layout, optional
        KERS layout; None for no KERS.
    rules : str, path or Rules, optional
        Default ``"fia-2009"`` with a KERS.
    v_start, v_end : float
        Entry and exit speeds [m/s], ``v_start > v_end > 0``.
    mu : float, optional
        Tyre friction coefficient; replaces ``mu_braking`` and ``mu_lateral``.
    step : float
        Segment length, about [m] (between 1 mm and 10 m).
    initial_soc : float
        Store state of charge at the start [-]; default 0, an empty store, so
        that the store's room does not limit the harvest.

    Returns
    -------
    BrakingManoeuvre
    """
    from ..solver.lap import braking_split_of, run_kernel, run_kers_kernel

    for name, value in (("v_start", v_start), ("v_end", v_end), ("step", step)):
        if not (math.isfinite(value) and value > 0.0):
            raise input_error(ConfigError, "braking_manoeuvre", name, value,
                              "must be a finite number > 0")
    if v_end >= v_start:
        raise input_error(ConfigError, "braking_manoeuvre", "v_end", v_end,
                          f"must be below v_start ({v_start:g} m/s)")
    if not 1e-3 <= step <= 10.0:
        raise input_error(ConfigError, "braking_manoeuvre", "step", step,
                          "must be between 0.001 and 10 m")
    if not 0.0 <= initial_soc <= 1.0:
        raise input_error(ConfigError, "braking_manoeuvre", "initial_soc", initial_soc,
                          "must be between 0 and 1")
    veh = _Vehicle(car, kers, rules, mu, initial_soc)
    record = veh.record
    # a straight long enough at 0.2 g, then the segment length that puts a node on v_start
    length = (v_start ** 2 - v_end ** 2) / (2.0 * 0.2 * GRAVITY) + 10.0 * step
    n = max(int(math.ceil(length / step)), 4)
    distance = _braking_distance(record, _straight(n, length / n), v_start, v_end)
    if not math.isfinite(distance):
        raise input_error(ConfigError, "braking_manoeuvre", "mu", mu,
                          f"the car cannot brake from {v_start * MS_TO_KMH:g} to {v_end * MS_TO_KMH:g} km/h "
                          f"in {length:.0f} m")
    # the manoeuvre is the last k segments of a straight of k + MARGIN segments
    k = max(int(round(distance / step)), 1)
    for _ in range(30):
        new = _braking_distance(record, _straight(k + MARGIN, distance / k), v_start, v_end)
        converged = abs(new - distance) <= 1e-13 * distance
        distance = new
        if converged:
            break
    track = _straight(k + MARGIN, distance / k)
    caps = _end_caps(k + MARGIN, v_end)
    base = run_kernel(record, track, node_cap=caps)
    base = run_kernel(record, track, start_speed=float(base.braking_envelope[MARGIN]),
                      start_node=MARGIN, node_cap=caps)
    if veh.kers is not None:
        from ..kers.plan import no_plan

        lap, ka = run_kers_kernel(record, track, base, veh.kers, no_plan(track.n_segments),
                                  veh.kers.initial_energy, periodic=False, start_node=MARGIN)
        store = ka.store_energy
    else:
        lap, ka = base, braking_split_of(record, track, base)
        store = np.zeros(track.n_segments + 1)
    return _manoeuvre_result(veh, mu, track, lap, ka, store)


def _manoeuvre_result(veh, mu, track, lap, ka, store) -> BrakingManoeuvre:
    """The manoeuvre's history and energy sums from its segments MARGIN … N-1 (all braking)."""
    from ..solver.braking import braking_meq

    seg = np.arange(MARGIN, track.n_segments)
    if not np.all(lap.mode[seg] == MODE_BRAKING):
        raise RuntimeError("braking_manoeuvre: the straight did not brake all the way")
    v0, v1 = lap.speed[seg], lap.speed[seg + 1]
    ds = float(track.step)
    dt = 2.0 * ds / (v0 + v1)
    meq = np.array([braking_meq(b, a, veh.record) for a, b in zip(v0, v1)])
    loads = np.array([veh.loads(float(v)) for v in lap.eval_speed[seg]])
    fd, fr = loads[:, 2], loads[:, 3]
    fb = -lap.force[seg]
    harvest = np.maximum(-ka.kers_force[seg], 0.0)
    work = harvest * ds
    t0 = np.concatenate(([0.0], np.cumsum(dt)[:-1]))
    rows = {
        "time_s": t0, "dt_s": dt, "distance_m": ds * np.arange(seg.size), "ds_m": np.full(seg.size, ds),
        "speed_mps": v0, "speed_kmh": v0 * MS_TO_KMH, "speed_end_mps": v1, "gear": lap.gear[seg] + 1,
        "equivalent_mass_kg": meq, "brake_force_n": fb, "drag_force_n": fd, "rolling_force_n": fr,
        "engine_brake_force_n": ka.engine_brake_force[seg], "kers_force_n": harvest,
        "friction_brake_front_n": ka.friction_front[seg],
        "friction_brake_rear_n": ka.friction_rear[seg],
        "rear_axle_capacity_n": ka.rear_capacity[seg],
        "deceleration_mps2": (v0 * v0 - v1 * v1) / (2.0 * ds),
        "kers_power_w": work / dt, "kers_energy_wheels_j": np.cumsum(work),
        "kers_energy_store_j": store[seg + 1] - store[MARGIN], "store_energy_j": store[seg + 1],
    }
    hist = pd.DataFrame(rows, columns=list(MANOEUVRE_COLUMNS))
    duration = float(dt.sum())

    def work_of(col):
        return float(np.sum(hist[col].to_numpy() * ds))

    friction = work_of("friction_brake_front_n") + work_of("friction_brake_rear_n")
    result = BrakingManoeuvre(
        car=veh.car.name, kers=None if veh.layout is None else veh.layout.name,
        rules=None if veh.rules is None else veh.rules.name,
        mu=float(veh.car.tyre.axle("front")["mu_braking"]), v_start=float(v0[0]), v_end=float(v1[-1]),
        duration=duration, distance=ds * seg.size,
        mean_brake_force=float(np.sum(fb * dt) / duration),
        mean_deceleration=float((v0[0] - v1[-1]) / duration),
        kinetic_energy=float(np.sum(0.5 * meq * (v0 * v0 - v1 * v1))),
        drag_work=work_of("drag_force_n"), rolling_work=work_of("rolling_force_n"),
        engine_work=work_of("engine_brake_force_n"), kers_work=work_of("kers_force_n"),
        friction_work=friction, stored=float(store[-1] - store[MARGIN]), history=hist,
        track=track)
    log.debug("braking %.0f->%.0f km/h at mu %.2f: %.3f s, %.1f m, %.1f kJ at the wheels",
              result.v_start * MS_TO_KMH, result.v_end * MS_TO_KMH, result.mu, duration, result.distance,
              result.kers_work / 1e3)
    return result
