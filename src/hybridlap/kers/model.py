"""KERS layouts and rule sets: typed, validated parameter models read from TOML.

Layouts (SAE 2008-01-2964, "KERS layouts")
-------------------------------------------
- **E1** ``position = "engine"``: motor-generator on the engine side of the
  gearbox; turns at ``speed_ratio`` times engine speed, its torque goes through
  the gearbox and shifts interrupt it.
- **E2** ``position = "gearbox_output"``: on the gearbox output or
  differential input, a fixed ``speed_ratio`` to the wheels.
- **E3** ``position = "half_shafts"``: ``count`` motor-generators on the rear
  half-shafts, each at ``speed_ratio`` times wheel speed.
- **M1** ``type = "flywheel"``: a flywheel coupled to the gearbox output by a
  CVT whose ratio range bounds when power can flow.

The 2014-2025 MGU-K layouts ``mguk-2019`` and ``mguk-2026`` are ``position =
"engine"`` too: the MGU-K is geared to the crankshaft at a fixed ratio, before
the main clutch, so it turns with the engine and drives through the gearbox.
Their store is a battery (:class:`Battery`).

Rules are data (:class:`Rules`): a power limit with the point where it is
measured (the wheels, the motor shaft, or the ERS-K's electrical DC power with a
fixed electrical-to-mechanical factor), a release limit per lap (``inf`` for
none), an optional recovery limit per lap (with an Overtake allowance on top),
an optional store window, an optional propulsion-power cap against speed at the
wheels, and for the power-unit eras: the deployment taper and the Overtake
taper against speed (electrical DC power), the MGU-K torque limit, the engine's
rev limit, the fuel mass or energy flow limit against engine speed, whether an
MGU-H may be fitted and may feed the MGU-K directly, the race fuel, refuelling,
the minimum mass, Straight Mode active aero with the rule that finds a
circuit's zones, and the power-reduction rate limits (an option). Values that
changed from season to season are tables of season to value, each valid from
that season on; ``season`` (or a name ``fia-2014:2019``) picks one.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, ClassVar, Literal, Union

from pydantic import Field, field_validator, model_validator

import numpy as np

from ..config import FieldProblem, StrictModel, locate, preset_names, read_toml, validate
from ..exceptions import VehicleError
from ..validation import RANGES, number_problem

Positive = Field(gt=0.0)
Efficiency = Field(gt=0.0, le=1.0)
Soc = Field(ge=0.0, le=1.0)


class SpeedPowerCap(StrictModel):
    """A cap on propulsion power that depends on speed (piecewise linear)."""

    speed_kmh: list[float] = Field(min_length=2)
    power_kw: list[float] = Field(min_length=2)

    @model_validator(mode="after")
    def _shape(self) -> "SpeedPowerCap":
        if len(self.speed_kmh) != len(self.power_kw):
            raise ValueError("speed_kmh and power_kw must have the same length")
        if any(b <= a for a, b in zip(self.speed_kmh, self.speed_kmh[1:])) or self.speed_kmh[0] < 0:
            raise ValueError("speed_kmh must be >= 0 and strictly increasing")
        if any(p < 0 for p in self.power_kw):
            raise ValueError("power_kw must be >= 0")
        return self


class _FlowLimit(StrictModel):
    """A fuel-flow limit against engine speed N [rpm]: ``slope · N + offset`` below
    ``below_rpm``, and never above the maximum (the maximum at and above
    ``below_rpm``)."""

    below_rpm: float = Positive

    _max_key: ClassVar[str] = ""
    _slope_key: ClassVar[str] = ""
    _offset_key: ClassVar[str] = ""

    def at_rpm(self, rpm):
        """The limit at engine speeds ``rpm`` [rpm], in the file's unit (kg/h or MJ/h)."""
        n = np.asarray(rpm, dtype=float)
        top = getattr(self, self._max_key)
        low = getattr(self, self._slope_key) * n + getattr(self, self._offset_key)
        return np.where(n < self.below_rpm, np.minimum(low, top), top)

    @model_validator(mode="after")
    def _positive_below(self):
        low = getattr(self, self._offset_key)
        if low <= 0.0:
            raise FieldProblem((self._offset_key,), low,
                               "the limit must be > 0 at 0 rpm (offset > 0)")
        return self


class FuelMassFlowLimit(_FlowLimit):
    """``[fuel_mass_flow_limit]``: fuel mass flow limit [kg/h] against engine speed
    (2014-2025: 100 kg/h, and 0.009 N + 5.5 below 10,500 rpm)."""

    max_kgh: float = Positive
    slope_kgh_per_rpm: float = Field(ge=0.0)
    offset_kgh: float

    _max_key: ClassVar[str] = "max_kgh"
    _slope_key: ClassVar[str] = "slope_kgh_per_rpm"
    _offset_key: ClassVar[str] = "offset_kgh"

    def si(self, rpm):
        """The limit at ``rpm`` [rpm] in kg/s."""
        return self.at_rpm(rpm) / 3600.0


class FuelEnergyFlowLimit(_FlowLimit):
    """``[fuel_energy_flow_limit]``: fuel energy flow limit [MJ/h] against engine speed
    (2026: 3000 MJ/h, and 0.27 N + 165 below 10,500 rpm); the energy is the fuel's
    mass flow times its lower heating value."""

    max_mjh: float = Positive
    slope_mjh_per_rpm: float = Field(ge=0.0)
    offset_mjh: float

    _max_key: ClassVar[str] = "max_mjh"
    _slope_key: ClassVar[str] = "slope_mjh_per_rpm"
    _offset_key: ClassVar[str] = "offset_mjh"

    def si(self, rpm):
        """The limit at ``rpm`` [rpm] in W."""
        return self.at_rpm(rpm) * (1e6 / 3600.0)


class StraightModeRule(StrictModel):
    """``[straight_mode]``: active aero Straight Mode, usable only in the zones of a
    circuit. The FIA names each circuit's zones; for a circuit without its own, the
    zones are the stretches where the curvature stays within ``zone_max_curvature_1pm``
    [1/m] for at least ``zone_min_length_m`` [m]
    (:func:`hybridlap.track.straight_mode_zones`)."""

    allowed: bool = True
    zone_max_curvature_1pm: float = Positive
    zone_min_length_m: float = Positive

    def zones(self, track):
        """The zones of ``track`` by this rule (:func:`hybridlap.track.straight_mode_zones`;
        none when Straight Mode is not allowed)."""
        from ..track.zones import ZONE_COLUMNS, straight_mode_zones

        if not self.allowed:
            import pandas as pd
            return pd.DataFrame(columns=ZONE_COLUMNS)
        return straight_mode_zones(track, self.zone_max_curvature_1pm, self.zone_min_length_m)


class PowerReductionLimits(StrictModel):
    """``[power_reduction]``: the limits on reducing the driver's power demand (2026
    C5.12), an option: the fastest reduction [kW per s], the largest total reduction
    [kW], the lowest ERS-K electrical power while reducing [kW], the largest reduction
    at the start of a full-throttle period [kW] and how long it is held [s]. The lap
    kernel applies the first three (:func:`hybridlap.solver.passes.reduction_floor`);
    the last two are carried but read by no kernel."""

    rate_kw_per_s: float = Positive
    total_kw: float = Positive
    ers_power_floor_kw: float = Field(le=0.0)
    full_throttle_step_kw: float = Field(default=math.inf, gt=0.0)
    full_throttle_hold_s: float = Field(default=0.0, ge=0.0)


SeasonValue = Union[float, dict[str, float]]
"""A value that is the same every season (a number) or a table of season to value, each
valid from that season on (``{ 2014 = 100.0, 2017 = 105.0 }``)."""


SEASON_RANGES = {name: RANGES["Rules"][name] for name in ("race_fuel_kg", "minimum_mass_kg")}
"""Ranges of the per-season rule values, those of :data:`hybridlap.validation.RANGES`
``["Rules"]``: a number or every season of a table must lie within them."""


def _season_table(name: str, value) -> None:
    """Check a season value: a number, or a table with season keys (4-digit years), each
    a finite number within the field's range (:data:`SEASON_RANGES`)."""
    rng = SEASON_RANGES.get(name)

    def check(path, v):
        problem = number_problem(v, rng)
        if problem:
            raise FieldProblem(path, v, problem)

    if not isinstance(value, dict):
        check((), value)         # the path is below the field the validator checks
        return
    if not value:
        raise FieldProblem((), value, "a table of seasons needs at least one season")
    for key, v in value.items():
        if not (isinstance(key, str) and key.isdigit() and len(key) == 4):
            raise FieldProblem((key,), v, "keys must be seasons (years, e.g. 2019)")
        check((key,), v)


def season_value(value, season: int | None) -> float | None:
    """A :data:`SeasonValue` for ``season``: the number, or the table's entry of the latest
    season at or before ``season`` (None before the table's first season)."""
    if value is None or not isinstance(value, dict):
        return value
    if season is None:
        return None
    known = sorted(int(k) for k in value)
    chosen = [k for k in known if k <= season]
    return float(value[str(chosen[-1])]) if chosen else None


class Rules(StrictModel):
    """A KERS/ERS rule set. Energies per lap; ``inf`` where a limit is absent.

    Units are those of the keys (kW, kJ, N·m, rpm, kg, kg/h, MJ/h, km/h); the
    kernels' form (SI) is :func:`hybridlap.kers.pack.rules_record`. Every field
    after ``speed_power_cap`` is optional, and a rule set without them (fia-2009)
    is what it was.

    ``power_point`` is where ``power_limit_kw`` is measured: ``"wheels"``,
    ``"motor"`` (the motor shaft) or ``"electrical"`` (the ERS-K's electrical DC
    power at its control unit, either way; the mechanical power is
    ``electrical_to_mechanical`` times it, a fixed factor that the rules set).
    ``deployment_taper`` and ``overtake_taper`` are caps on the electrical DC
    power used to propel the car against speed (linear between their points,
    held past the last); ``speed_power_cap`` is a cap at the wheels.
    ``race_fuel_kg`` and ``minimum_mass_kg`` (car with driver, without fuel) may
    be tables of season to value (:data:`SeasonValue`), which ``season`` resolves
    (:meth:`race_fuel`, :meth:`minimum_mass`); ``seasons`` is the first and last
    season the rule set covers. ``overtake = true`` (``--set overtake=true``) runs the
    lap with Overtake selected: ``overtake_taper`` instead of ``deployment_taper`` and
    ``overtake_extra_recovery_kj`` on top of the recovery limit.
    """

    name: str
    description: str = ""
    seasons: tuple[int, int] | None = None
    season: int | None = None
    power_limit_kw: float = Positive
    power_point: Literal["wheels", "motor", "electrical"]
    electrical_to_mechanical: float | None = Field(default=None, gt=0.0, le=1.0)
    release_limit_kj: float = Positive
    release_point: Literal["wheels", "store"]
    recovery_limit_kj: float = Field(default=math.inf, gt=0.0)
    recovery_point: Literal["wheels", "store"] = "store"
    overtake_extra_recovery_kj: float = Field(default=0.0, ge=0.0)
    store_window_kj: float = Field(default=math.inf, gt=0.0)
    speed_power_cap: SpeedPowerCap | None = None
    deployment_taper: SpeedPowerCap | None = None
    overtake_taper: SpeedPowerCap | None = None
    overtake: bool = False
    motor_torque_limit_nm: float = Field(default=math.inf, gt=0.0)
    rev_limit_rpm: float = Field(default=math.inf, gt=0.0)
    fuel_mass_flow_limit: FuelMassFlowLimit | None = None
    fuel_energy_flow_limit: FuelEnergyFlowLimit | None = None
    mguh_allowed: bool = False
    mguh_to_mguk: bool = False
    race_fuel_kg: SeasonValue | None = None
    refuelling_allowed: bool = True
    minimum_mass_kg: SeasonValue | None = None
    straight_mode: StraightModeRule | None = None
    power_reduction: PowerReductionLimits | None = None
    source: str = Field(default="", exclude=True)

    @field_validator("race_fuel_kg", "minimum_mass_kg", mode="before")
    @classmethod
    def _season_values(cls, v, info):
        if v is not None and not isinstance(v, bool):
            _season_table(info.field_name, v)
        return v

    @model_validator(mode="after")
    def _consistent(self) -> "Rules":
        if (self.power_point == "electrical") != (self.electrical_to_mechanical is not None):
            raise FieldProblem(("electrical_to_mechanical",), self.electrical_to_mechanical,
                               "is needed exactly when power_point is 'electrical' (the "
                               "fixed factor from the ERS-K's electrical to mechanical power)")
        if self.fuel_mass_flow_limit is not None and self.fuel_energy_flow_limit is not None:
            raise FieldProblem(("fuel_energy_flow_limit",), "both given",
                               "give a fuel mass flow limit or a fuel energy flow limit, not both")
        if self.overtake and self.overtake_taper is None:
            raise FieldProblem(("overtake",), True, "needs an overtake_taper")
        if self.mguh_to_mguk and not self.mguh_allowed:
            raise FieldProblem(("mguh_to_mguk",), True, "needs mguh_allowed = true")
        if self.seasons is not None:
            first, last = self.seasons
            if not (1950 <= first <= last):
                raise FieldProblem(("seasons",), list(self.seasons),
                                   "must be [first, last] seasons, first <= last")
        seasonal = [k for k in ("race_fuel_kg", "minimum_mass_kg")
                    if isinstance(getattr(self, k), dict)]
        if seasonal and self.season is None:
            raise FieldProblem(("season",), "(missing)",
                               f"{seasonal[0]} changes with the season: give season "
                               f"(or the name {self.name}:YEAR)")
        if self.season is not None:
            if self.seasons is not None and not (self.seasons[0] <= self.season
                                                 <= self.seasons[1]):
                raise FieldProblem(("season",), self.season,
                                   f"{self.name} covers the seasons {self.seasons[0]}-"
                                   f"{self.seasons[1]}")
            for key in seasonal:
                if season_value(getattr(self, key), self.season) is None:
                    first = min(int(k) for k in getattr(self, key))
                    raise FieldProblem(("season",), self.season,
                                       f"{key} starts with the season {first}")
        return self

    def race_fuel(self) -> float | None:
        """The race fuel of the season [kg] (None: no limit)."""
        return season_value(self.race_fuel_kg, self.season)

    def minimum_mass(self) -> float | None:
        """The minimum mass of the season, car with driver without fuel [kg] (None: none)."""
        return season_value(self.minimum_mass_kg, self.season)

    @property
    def label(self) -> str:
        """The name with its season, ``fia-2014:2019`` (the name alone without a season)."""
        return self.name if self.season is None else f"{self.name}:{self.season}"


class EfficiencyMap(StrictModel):
    """Motor-generator efficiency against motor speed (linear between points)."""

    speed_rpm: list[float] = Field(min_length=2)
    efficiency: list[float] = Field(min_length=2)

    @field_validator("speed_rpm")
    @classmethod
    def _speed(cls, v: list[float]) -> list[float]:
        if v[0] < 0 or any(b <= a for a, b in zip(v, v[1:])):
            raise ValueError("speed_rpm must be >= 0 and strictly increasing")
        return v

    @field_validator("efficiency")
    @classmethod
    def _values(cls, v: list[float], info) -> list[float]:
        if any(not 0.0 < x <= 1.0 for x in v):
            raise ValueError("efficiency values must be in (0, 1]")
        speed = info.data.get("speed_rpm")
        if speed is not None and len(v) != len(speed):
            raise ValueError(f"has {len(v)} values but speed_rpm has {len(speed)}")
        return v


class Motor(StrictModel):
    """A motor-generator; ``efficiency`` is a constant or ``efficiency_map`` a map."""

    count: int = Field(ge=1, le=4)
    speed_ratio: float = Positive
    max_power_kw: float = Positive
    max_torque_nm: float = Positive
    max_speed_rpm: float = Positive
    rotor_inertia_kgm2: float = Field(ge=0.0)
    efficiency: float | None = Field(default=None, gt=0.0, le=1.0)
    efficiency_map: EfficiencyMap | None = None
    transmission_efficiency: float = Efficiency

    @model_validator(mode="after")
    def _one_efficiency(self) -> "Motor":
        if (self.efficiency is None) == (self.efficiency_map is None):
            raise ValueError("give exactly one of efficiency and efficiency_map")
        return self


class Controller(StrictModel):
    efficiency: float = Efficiency


class Supercapacitor(StrictModel):
    kind: Literal["supercapacitor"]
    capacitance_f: float = Positive
    voltage_max_v: float = Positive
    voltage_min_v: float = Positive
    internal_resistance_ohm: float = Field(ge=0.0)
    initial_soc: float = Soc

    @model_validator(mode="after")
    def _window(self) -> "Supercapacitor":
        if self.voltage_min_v >= self.voltage_max_v:
            raise ValueError("voltage_min_v must be below voltage_max_v")
        return self

    @property
    def usable_energy(self) -> float:
        """½ C (Vmax² − Vmin²) [J]."""
        return 0.5 * self.capacitance_f * (self.voltage_max_v ** 2 - self.voltage_min_v ** 2)


class Battery(StrictModel):
    """An energy-based battery store, ``kind = "battery"``.

    Its usable window holds ``usable_energy_kj``; the open-circuit voltage is
    linear in the energy in the window, from ``open_circuit_voltage_empty_v`` with
    the window empty to ``open_circuit_voltage_full_v`` full (equal values: a
    constant voltage); the internal resistance loses I²R with I = P / V at the
    terminal power P (:func:`hybridlap.models.kers.store_loss`).
    """

    kind: Literal["battery"]
    usable_energy_kj: float = Positive
    open_circuit_voltage_full_v: float = Positive
    open_circuit_voltage_empty_v: float = Positive
    internal_resistance_ohm: float = Field(ge=0.0)
    initial_soc: float = Soc

    @model_validator(mode="after")
    def _voltages(self) -> "Battery":
        if self.open_circuit_voltage_empty_v > self.open_circuit_voltage_full_v:
            raise FieldProblem(("open_circuit_voltage_empty_v",),
                               self.open_circuit_voltage_empty_v,
                               "must not be above open_circuit_voltage_full_v")
        return self

    @property
    def usable_energy(self) -> float:
        """[J]."""
        return self.usable_energy_kj * 1e3


ElectricStore = Annotated[Union[Supercapacitor, Battery], Field(discriminator="kind")]
"""The store of an electrical layout: a supercapacitor or a battery, by its ``kind``."""


class ElectricLayout(StrictModel):
    """Layouts E1, E2, E3, mguk-2019, mguk-2026: motor-generator(s), controller and a
    supercapacitor or battery."""

    name: str
    description: str = ""
    type: Literal["electric"]
    position: Literal["engine", "gearbox_output", "half_shafts"]
    added_mass_kg: float = Field(ge=0.0)
    motor: Motor
    controller: Controller
    store: ElectricStore
    source: str = Field(default="", exclude=True)

    @property
    def usable_energy(self) -> float:
        """[J]."""
        return self.store.usable_energy

    @property
    def initial_soc(self) -> float:
        return self.store.initial_soc


class Flywheel(StrictModel):
    inertia_kgm2: float = Positive
    max_speed_rpm: float = Positive
    min_speed_rpm: float = Field(ge=0.0)
    spin_loss_torque_nm: float = Field(ge=0.0)
    spin_loss_torque_per_rads: float = Field(ge=0.0)
    initial_soc: float = Soc

    @model_validator(mode="after")
    def _window(self) -> "Flywheel":
        if self.min_speed_rpm >= self.max_speed_rpm:
            raise ValueError("min_speed_rpm must be below max_speed_rpm")
        return self


class Cvt(StrictModel):
    ratio_min: float = Positive
    ratio_max: float = Positive
    gear_ratio: float = Positive
    efficiency: float = Efficiency
    max_power_kw: float = Positive
    driveline_inertia_kgm2: float = Field(ge=0.0)

    @model_validator(mode="after")
    def _range(self) -> "Cvt":
        if self.ratio_min >= self.ratio_max:
            raise ValueError("ratio_min must be below ratio_max")
        return self


class FlywheelLayout(StrictModel):
    """Layout M1: flywheel and CVT on the gearbox output."""

    name: str
    description: str = ""
    type: Literal["flywheel"]
    position: Literal["gearbox_output"]
    added_mass_kg: float = Field(ge=0.0)
    flywheel: Flywheel
    cvt: Cvt
    source: str = Field(default="", exclude=True)

    @property
    def usable_energy(self) -> float:
        """½ I (ω_max² − ω_min²) [J]."""
        w = 2.0 * math.pi / 60.0
        f = self.flywheel
        return 0.5 * f.inertia_kgm2 * ((f.max_speed_rpm * w) ** 2 - (f.min_speed_rpm * w) ** 2)

    @property
    def initial_soc(self) -> float:
        return self.flywheel.initial_soc


KersLayout = Annotated[Union[ElectricLayout, FlywheelLayout], Field(discriminator="type")]


LAYOUTS = "hybridlap.kers.presets.layouts"
RULES = "hybridlap.kers.presets.rules"

DEFAULT_KERS = "E2"
"""The layout the optimisers, the studies, the race and the CLI use unless told otherwise
(SAE 2008-01-2964's electrical layout at the gearbox output)."""
DEFAULT_RULES = "fia-2009"
"""The rule set used when a KERS is fitted and no rules are given (60 kW, 400 kJ per lap)."""


def list_kers() -> list[str]:
    """Names of the built-in KERS layouts."""
    return preset_names(LAYOUTS)


def list_rules() -> list[str]:
    """Names of the built-in rule sets."""
    return preset_names(RULES)


def load_kers(name_or_path: str | Path) -> ElectricLayout | FlywheelLayout:
    """Load a built-in KERS layout (``E1``, ``E2``, ``E3``, ``M1``) or a layout TOML file.

    Raises
    ------
    VehicleError
        One line naming the file, the field and the value.
    """
    resource, source = locate(name_or_path, LAYOUTS, "kers", VehicleError)
    data = read_toml(resource, source, VehicleError)
    data.setdefault("name", Path(str(name_or_path)).stem)
    if data.get("type") not in ("electric", "flywheel"):
        from ..exceptions import input_error
        raise input_error(VehicleError, source, "type", data.get("type", "(missing)"),
                          "must be 'electric' or 'flywheel'")
    cls = ElectricLayout if data["type"] == "electric" else FlywheelLayout
    layout = validate(cls, data, source, VehicleError)
    return layout.model_copy(update={"source": source})


def split_season(name_or_path: str | Path) -> tuple[str | Path, int | None]:
    """``"fia-2014:2019"`` -> ``("fia-2014", 2019)``; a name or path without a season
    suffix is returned as it is, with None."""
    if isinstance(name_or_path, Path):
        return name_or_path, None
    text = str(name_or_path)
    head, sep, tail = text.rpartition(":")
    if sep and head and tail.isdigit() and len(tail) == 4:
        return head, int(tail)
    return text, None


def load_rules(name_or_path: str | Path, season: int | None = None) -> Rules:
    """Load a built-in rule set (``fia-2009``, ``fia-2014``, ``fia-2026``) or a rules TOML
    file.

    A season picks the per-season values: ``season=2019`` or the name
    ``"fia-2014:2019"``; without one, the file's own ``season``.

    Raises
    ------
    VehicleError
        One line naming the file, the field and the value.
    """
    name_or_path, suffix = split_season(name_or_path)
    resource, source = locate(name_or_path, RULES, "rules", VehicleError)
    data = read_toml(resource, source, VehicleError)
    data.setdefault("name", Path(str(name_or_path)).stem)
    chosen = season if season is not None else suffix
    if chosen is not None:
        data["season"] = chosen
    rules = validate(Rules, data, source, VehicleError)
    return rules.model_copy(update={"source": source})
