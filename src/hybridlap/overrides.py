"""Settings changed by name: ``--set key=value`` in the dotted names of the TOML files.

A setting names a value of one of four parameter sets by the path of its key in
that set's TOML file, for example::

    geometry.cg_height_m=0.28          # the car (f1-2009.toml: [geometry] cg_height_m)
    mass.car_with_driver_kg=610        # the car
    motor.max_power_kw=70              # the KERS layout (E2.toml: [motor] max_power_kw)
    release_limit_kj=500               # the rules (fia-2009.toml)
    laps=30                            # the race settings (--settings FILE)
    aero.drag_area_m2=[1.0,1.0,1.0,1.0,1.0]

The set is found from the first key (``mass``, ``geometry``, ``aero``, ``tyre``, ``mguh``,
``inertia``, ``engine``, ``gearbox``, ``brakes``: the car; ``motor``,
``controller``, ``store``, ``flywheel``, ``cvt``, ``added_mass_kg``,
``position``: the KERS layout; the keys of a rules file: the rules; the keys of
a race settings file: the race); a prefix ``car.``, ``kers.``, ``rules.`` or
``race.`` names it outright (needed only for ``name`` and ``description``).
The value is read as a TOML value (numbers, ``true``, ``[1, 2]``, ``"text"``); a
bare word that is not TOML is taken as text (``pit_model=approximate``).

The changed set is validated as its file is, with the same one-line errors
(``option --set: geometry.cg_height_m: -1: outside the range 0.1 to 1.5 m (...)``);
an unknown key is an error. For the car the change is
:meth:`hybridlap.Car.with_changes`.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field

from .exceptions import ConfigError, VehicleError, input_error

__all__ = ["Setting", "Overrides", "parse_settings", "TARGETS", "SOURCE"]

SOURCE = "option --set"
"""The source named in the errors of a setting."""

TARGETS = ("car", "kers", "rules", "race")
"""The parameter sets a setting can change."""

_CAR_KEYS = ("mass", "geometry", "aero", "tyre", "inertia", "engine", "gearbox", "brakes", "mguh")
_KERS_KEYS = ("type", "position", "added_mass_kg", "motor", "controller", "store", "flywheel",
              "cvt")


def _rules_keys() -> tuple[str, ...]:
    from .kers.model import Rules

    return tuple(k for k in Rules.model_fields if k not in ("name", "description", "source"))


def _race_keys() -> tuple[str, ...]:
    from .race.settings import RaceSettings

    return tuple(RaceSettings.model_fields)


@dataclass(frozen=True)
class Setting:
    """One ``key=value``: the parameter set, the key path in it and the parsed value."""

    text: str                  # as given
    target: str                # one of TARGETS
    path: tuple[str, ...]      # key path within the target's file
    value: object

    @property
    def name(self) -> str:
        """The dotted key within its file (without a target prefix)."""
        return ".".join(self.path)


def _value(text: str):
    """A TOML value, or the text itself when it is not one (a bare word)."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text.strip()


def _target(path: list[str], text: str) -> tuple[str, list[str]]:
    head = path[0]
    if head in TARGETS and len(path) > 1:
        return head, path[1:]
    for target, keys in (("car", _CAR_KEYS), ("kers", _KERS_KEYS), ("rules", _rules_keys()),
                         ("race", _race_keys())):
        if head in keys:
            return target, path
    raise input_error(ConfigError, SOURCE, ".".join(path), text,
                      "unknown setting; a name starts with a car section (" + ", ".join(_CAR_KEYS)
                      + "), a KERS layout key (" + ", ".join(_KERS_KEYS[1:])
                      + "), a rules key, a race settings key, or car./kers./rules./race.")


def parse_settings(items) -> "Overrides":
    """The :class:`Overrides` of ``--set`` items ``key=value`` (strings).

    Raises
    ------
    ConfigError
        One line for an item without ``=``, an empty key or an unknown first key.
    """
    settings = []
    for item in items or ():
        key, sep, raw = str(item).partition("=")
        key = key.strip()
        if not sep or not key or not raw.strip():
            raise input_error(ConfigError, SOURCE, key or "(no key)", item,
                              "must be key=value, for example geometry.cg_height_m=0.28")
        path = [p.strip() for p in key.split(".")]
        if any(not p for p in path):
            raise input_error(ConfigError, SOURCE, key, item, "has an empty part in its name")
        target, path = _target(path, raw)
        settings.append(Setting(str(item), target, tuple(path), _value(raw)))
    return Overrides(tuple(settings))


def _assign(data: dict, setting: Setting) -> dict:
    node = data
    for depth, key in enumerate(setting.path[:-1]):
        child = node.get(key)
        if child is None:
            child = node[key] = {}
        if not isinstance(child, dict):
            raise input_error(ConfigError, SOURCE, ".".join(setting.path[:depth + 1]),
                              child, f"is a value, not a table: {setting.name} cannot be set")
        node = child
    node[setting.path[-1]] = setting.value
    return data


@dataclass(frozen=True)
class Overrides:
    """The settings of a command line, by parameter set; empty when there are none."""

    settings: tuple[Setting, ...] = field(default=())

    def __bool__(self) -> bool:
        return bool(self.settings)

    def targets(self) -> set[str]:
        """The parameter sets changed."""
        return {s.target for s in self.settings}

    def of(self, target: str) -> tuple[Setting, ...]:
        return tuple(s for s in self.settings if s.target == target)

    def record(self) -> dict:
        """The settings for the outputs' metadata: ``{"car.geometry.cg_height_m": 0.28}``."""
        return {f"{s.target}.{s.name}": s.value for s in self.settings}

    def describe(self) -> str:
        """``geometry.cg_height_m=0.28, laps=30`` (as given)."""
        return ", ".join(s.text for s in self.settings)

    def check(self, allowed, command: str) -> None:
        """A one-line ConfigError for a setting of a parameter set ``command`` does not use."""
        for s in self.settings:
            if s.target not in allowed:
                takes = ", ".join(allowed) if allowed else "no settings"
                raise input_error(ConfigError, SOURCE, s.name, s.value,
                                  f"hybridlap {command} does not use the {s.target} settings "
                                  f"(it takes: {takes})")

    def _apply(self, model, target: str, classes, error_cls):
        from .config import validate

        settings = self.of(target)
        if not settings:
            return model
        data = model.model_dump()
        for s in settings:
            _assign(data, s)
        cls = classes(data) if callable(classes) and not isinstance(classes, type) else classes
        out = validate(cls, data, SOURCE, error_cls)
        return out.model_copy(update={"source": getattr(model, "source", "")})

    def apply_car(self, car):
        """``car`` with the car settings (:meth:`hybridlap.Car.with_changes`), validated."""
        settings = self.of("car")
        if not settings:
            return car
        sections: dict = {}
        data = car.model_dump()
        for s in settings:
            _assign(data, s)
            sections[s.path[0]] = data[s.path[0]]
        from .config import validate
        from .vehicle.model import Car

        # validated as a whole, so that the error names the key as the file does
        validate(Car, data, SOURCE, VehicleError)
        return car.with_changes(**sections)

    def apply_kers(self, layout):
        """``layout`` with the KERS layout settings, validated; an error without a layout."""
        from .kers.model import ElectricLayout, FlywheelLayout

        if layout is None:
            if self.of("kers"):
                s = self.of("kers")[0]
                raise input_error(ConfigError, SOURCE, s.name, s.value,
                                  "needs a KERS layout (not --kers none)")
            return None
        return self._apply(layout, "kers", lambda d: ElectricLayout if d.get("type") == "electric"
                           else FlywheelLayout, VehicleError)

    def apply_rules(self, rules):
        """``rules`` with the rules settings, validated; an error without a KERS."""
        from .kers.model import Rules

        if rules is None:
            if self.of("rules"):
                s = self.of("rules")[0]
                raise input_error(ConfigError, SOURCE, s.name, s.value,
                                  "needs a KERS layout (not --kers none)")
            return None
        return self._apply(rules, "rules", Rules, VehicleError)

    def race_values(self, values: dict) -> dict:
        """``values`` (a race settings dict) with the race settings."""
        out = dict(values)
        for s in self.of("race"):
            _assign(out, s)
        return out
